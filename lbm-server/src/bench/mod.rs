//! `lbm-server bench`: throughput per grid size and lattice choice, against the roofline.
//!
//! Each case is a static drop at density ratio 1000 in a periodic cube (every node is fluid,
//! so nothing is skipped). MLUPS = nodes x steps / wall time after a warm-up. The roofline
//! is the measured device copy bandwidth (a large buffer-to-buffer copy, read + write)
//! divided by the bytes each node moves per step.

pub mod bridge;
pub mod water;

use crate::gpu::{shared_context, GpuSolver};
use crate::grid::{profile, Dims, Setup};
use crate::lattice::LatticeKind;
use crate::physics::params::{Collision, LatticeParams, ViscosityBlend};
use crate::solver::Solver;
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct BenchCase {
    pub n: usize,
    pub nodes: usize,
    pub lattice_g: LatticeKind,
    pub lattice_h: LatticeKind,
    pub steps: u64,
    pub seconds: f64,
    pub mlups: f64,
    pub bytes_per_node_step: u64,
    /// Achieved bandwidth (bytes per node-step x node updates per second), GB/s.
    pub achieved_gbs: f64,
    /// Achieved over measured copy bandwidth.
    pub roofline_fraction: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub adapter: String,
    pub copy_bandwidth_gbs: f64,
    pub cases: Vec<BenchCase>,
}

pub fn drop_setup(n: usize, lg: LatticeKind, lh: LatticeKind) -> Setup {
    let dims = Dims::new(n, n, n);
    let params = LatticeParams {
        lattice_g: lg,
        lattice_h: lh,
        collision: Collision::Trt,
        blend: ViscosityBlend::LinearTau,
        rho_l: 1.0,
        rho_g: 0.001,
        tau_l: 0.8,
        tau_g: 0.8,
        mobility: 0.05,
        width: 4.0,
        sigma: 1e-3,
        accel: [0.0; 3],
        force_density: [0.0; 3],
        contact_angles: vec![],
    };
    let c = n as f64 / 2.0;
    let r = n as f64 / 4.0;
    let phi = (0..dims.count())
        .map(|k| {
            let [x, y, z] = dims.coords(k);
            let d = ((x as f64 - c).powi(2) + (y as f64 - c).powi(2) + (z as f64 - c).powi(2)).sqrt();
            profile(r - d, 4.0)
        })
        .collect();
    Setup::new(dims, params, phi)
}

/// Device copy bandwidth in GB/s (bytes read + written per second).
pub fn copy_bandwidth_gbs(ctx: &crate::gpu::GpuContext) -> f64 {
    let size: u64 = (64u64 << 20).min(ctx.limits.max_buffer_size);
    let mk = || {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("bench copy"),
            size,
            usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let (a, b) = (mk(), mk());
    let run = |reps: u32| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        for _ in 0..reps {
            enc.copy_buffer_to_buffer(&a, 0, &b, 0, size);
        }
        ctx.queue.submit([enc.finish()]);
        let _ = ctx.device.poll(wgpu::PollType::Wait { submission_index: None, timeout: None });
    };
    run(2);
    let reps = 10;
    let t = Instant::now();
    run(reps);
    2.0 * size as f64 * reps as f64 / t.elapsed().as_secs_f64() / 1e9
}

/// Run the benchmark; `steps` per case (after `steps / 5` warm-up steps).
pub fn run_bench(sizes: &[usize], lattices: &[(LatticeKind, LatticeKind)], steps: u64) -> anyhow::Result<BenchReport> {
    let ctx = shared_context()?;
    let bw = copy_bandwidth_gbs(&ctx);
    let mut cases = Vec::new();
    for &(lg, lh) in lattices {
        for &n in sizes {
            let setup = drop_setup(n, lg, lh);
            let mut s = GpuSolver::new(ctx.clone(), &setup)?;
            s.advance((steps / 5).max(2))?;
            let t = Instant::now();
            s.advance(steps)?;
            let seconds = t.elapsed().as_secs_f64();
            let d = s.diagnostics()?;
            anyhow::ensure!(d.nonfinite == 0, "bench case {n}^3 {lg:?}/{lh:?} went non-finite");
            let nodes = setup.dims.count();
            let mlups = nodes as f64 * steps as f64 / seconds / 1e6;
            let bpn = s.memory_plan().bytes_per_node_step();
            let achieved = mlups * 1e6 * bpn as f64 / 1e9;
            cases.push(BenchCase {
                n,
                nodes,
                lattice_g: lg,
                lattice_h: lh,
                steps,
                seconds,
                mlups,
                bytes_per_node_step: bpn,
                achieved_gbs: achieved,
                roofline_fraction: achieved / bw,
            });
        }
    }
    Ok(BenchReport { adapter: format!("{}", ctx.report), copy_bandwidth_gbs: bw, cases })
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "adapter: {}", self.adapter)?;
        writeln!(f, "measured copy bandwidth: {:.1} GB/s", self.copy_bandwidth_gbs)?;
        writeln!(f, "{:>6} {:>11} {:>7} {:>6} {:>8} {:>9} {:>10} {:>9}", "grid", "nodes", "g", "h", "steps", "MLUPS", "B/node", "roofline")?;
        for c in &self.cases {
            writeln!(
                f,
                "{:>5}^3 {:>11} {:>7} {:>6} {:>8} {:>9.2} {:>10} {:>8.1}%",
                c.n,
                c.nodes,
                c.lattice_g.name(),
                c.lattice_h.name(),
                c.steps,
                c.mlups,
                c.bytes_per_node_step,
                100.0 * c.roofline_fraction
            )?;
        }
        Ok(())
    }
}
