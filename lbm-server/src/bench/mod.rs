//! `lbm-server bench`: throughput per grid size and lattice choice, against the roofline.
//!
//! Each case is a static drop at density ratio 1000 in a periodic cube (every node is fluid,
//! so nothing is skipped), or with `packed` the same drop in a packed bed of fixed grains.
//! MLUPS = fluid nodes x steps / wall time after a warm-up. The roofline is the measured
//! copy bandwidth (device buffer-to-buffer on the GPU, host memory on the CPU; read +
//! write) divided by the bytes each node moves per step; on the CPU also the flops each
//! node costs against the measured peak.

pub mod bridge;
pub mod host;
pub mod laplace;
pub mod stability;
pub mod water;

use crate::backend::{make_solver, Backend};
use crate::gpu::{shared_context, GpuSolver};
use crate::grid::{profile, Dims, Setup, FLUID};
use crate::lattice::LatticeKind;
use crate::physics::params::{Collision, LatticeParams};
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
    pub fluid_nodes: usize,
    pub bytes_per_node_step: u64,
    /// Floating-point operations per fluid node and step (CPU engine: counted from its
    /// kernel; None on the GPU).
    pub flops_per_node_step: Option<u64>,
    /// Achieved over measured peak flops (CPU engine).
    pub peak_fraction: Option<f64>,
    /// Achieved bandwidth (bytes per node-step x node updates per second), GB/s.
    pub achieved_gbs: f64,
    /// Achieved over measured copy bandwidth.
    pub roofline_fraction: f64,
    /// Packed bed only: what the coupling adds to a step for these grains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub grain_work: Option<GrainWork>,
}

/// The per-grain work of a coupled step on the packed bed, each part the mean of repeated
/// calls (milliseconds), beside one fluid step: the loads (eq. 7) of grains at rest and of
/// moving grains, one move under the repaint tolerance (new kinematics: the links'
/// bounce-back terms rebased, the wetting probes of the moved grains re-planned), and one
/// water analysis.
#[derive(Clone, Debug, Serialize)]
pub struct GrainWork {
    pub grains: usize,
    pub boundary_links: usize,
    pub step_ms: f64,
    pub loads_at_rest_ms: f64,
    pub loads_moving_ms: f64,
    pub move_ms: f64,
    /// One water analysis as the served session does it (`water::analysis`): the saturated
    /// bed is one cluster.
    pub analysis_ms: f64,
    /// Moving loads over one fluid step.
    pub loads_share: f64,
}

/// Time the grain work of `s` (a packed bed whose grains are painted, `boundary_links`
/// links from its fluid nodes into them): `reps` calls each.
fn grain_work(s: &mut dyn Solver, width: f64, boundary_links: usize, step_ms: f64, reps: usize) -> anyhow::Result<GrainWork> {
    let rest: Vec<_> = s.grains().to_vec();
    let timed = |s: &mut dyn Solver, f: &dyn Fn(&mut dyn Solver, usize) -> anyhow::Result<()>| -> anyhow::Result<f64> {
        f(s, 0)?;
        let t = Instant::now();
        for k in 1..=reps {
            f(s, k)?;
        }
        Ok(t.elapsed().as_secs_f64() * 1e3 / reps as f64)
    };
    let loads = |s: &mut dyn Solver, _: usize| s.grain_loads().map(|_| ());
    let loads_at_rest_ms = timed(s, &loads)?;
    // Every grain moving (1e-4 lu/step, 1e-5 rad/step), displaced back and forth by 0.01 lu:
    // the link geometry stays, the kinematics change at every call.
    let moved = |k: usize| -> Vec<crate::particles::Sphere> {
        let d = if k.is_multiple_of(2) { 0.01 } else { -0.01 };
        rest.iter()
            .map(|g| {
                let mut g = *g;
                g.centre[0] += d;
                g.velocity = [1e-4 * (1.0 + d), -2e-4, 0.5e-4];
                g.omega = [1e-5, 0.0, -1e-5 * (1.0 + d)];
                g
            })
            .collect()
    };
    let move_ms = timed(s, &|s, k| s.set_grains(&moved(k)))?;
    // Loads are sampled after a step (server::session), when the links have the new kinematics.
    s.advance(1)?;
    let loads_moving_ms = timed(s, &loads)?;
    s.set_grains(&rest)?;
    // Once: at 350^3 an analysis reads back and labels 43 M nodes.
    let t = Instant::now();
    let (clusters, _) = water::analysis(s, width)?;
    let analysis_ms = t.elapsed().as_secs_f64() * 1e3;
    anyhow::ensure!(clusters == 1, "the saturated bed holds {clusters} water clusters");
    Ok(GrainWork {
        grains: rest.len(),
        boundary_links,
        step_ms,
        loads_at_rest_ms,
        loads_moving_ms,
        move_ms,
        analysis_ms,
        loads_share: loads_moving_ms / step_ms,
    })
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub backend: String,
    pub threads: usize,
    pub adapter: String,
    pub copy_bandwidth_gbs: f64,
    pub peak_gflops: Option<f64>,
    pub cases: Vec<BenchCase>,
}

/// The benchmarks' fluid: TRT, density ratio 1000, tau 0.8 in both phases, W = 4,
/// M = 0.05, gamma = 1e-3, no wetting solids.
pub fn drop_params(lg: LatticeKind, lh: LatticeKind) -> LatticeParams {
    LatticeParams { lattice_g: lg, lattice_h: lh, collision: Collision::Trt, sigma: 1e-3, ..LatticeParams::reference() }
}

pub fn drop_setup(n: usize, lg: LatticeKind, lh: LatticeKind) -> Setup {
    let dims = Dims::new(n, n, n);
    let params = drop_params(lg, lh);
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

/// A packed bed of `grains` fixed grains, saturated with water: the first `grains` sites of a
/// cubic array of m^3 (m = the cube root, rounded up) overlapping grains of radius 0.55 n / m,
/// every other one pushed off-centre; 64 (m = 4) is porosity 0.37. For what skipping solid
/// nodes saves, and with m^3 ~ 3,750 at n = 350 the paper's grain count and radius (~12 lu).
/// (The drop of `drop_setup` cut by the grains is not an equilibrium and blows up at density
/// ratio 1000; the cost of a step does not depend on the values.)
pub fn packed_setup(n: usize, grains: usize, lg: LatticeKind, lh: LatticeKind) -> Setup {
    use crate::particles::{paint, Sphere};
    let mut s = drop_setup(n, lg, lh);
    s.phi.fill(1.0);
    s.params.contact_angles = vec![40f64.to_radians()];
    let m = packed_side(grains);
    let a = n as f64 / m as f64;
    let r = packed_radius(n, grains);
    let mut spheres = Vec::with_capacity(grains);
    'fill: for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                if spheres.len() == grains {
                    break 'fill;
                }
                let shift = if (i + j + k).is_multiple_of(2) { 0.1 * a } else { -0.1 * a };
                spheres.push(Sphere::new([(i as f64 + 0.5) * a + shift, (j as f64 + 0.5) * a, (k as f64 + 0.5) * a - shift], r, 0));
            }
        }
    }
    paint(&mut s, &spheres);
    s
}

/// Grains per side of `packed_setup`'s array.
fn packed_side(grains: usize) -> usize {
    (1..).find(|m| m * m * m >= grains).expect("a cube holds any count")
}

/// The grain radius of `packed_setup` (lu): 0.55 of the array's spacing.
fn packed_radius(n: usize, grains: usize) -> f64 {
    0.55 * n as f64 / packed_side(grains) as f64
}

/// Links from fluid nodes into grains in the hydrodynamic lattice.
fn boundary_links(s: &Setup) -> usize {
    let e = crate::lattice::Lattice::new(s.params.lattice_g).e;
    let solid = |k: usize| s.flags[k] != FLUID && s.owner[k] > 0;
    (0..s.dims.count()).filter(|&k| s.flags[k] == FLUID).map(|k| e.iter().filter(|&&d| solid(s.dims.neighbour(k, d))).count()).sum()
}

/// Run the benchmark on `backend`; `steps` per case (after `steps / 5` warm-up steps).
pub fn run_bench(
    sizes: &[usize],
    lattices: &[(LatticeKind, LatticeKind)],
    steps: u64,
    backend: Backend,
    packed: Option<usize>,
) -> anyhow::Result<BenchReport> {
    let backend = backend.resolve().0;
    let gpu = backend == Backend::Gpu;
    let (adapter, bw, peak) = if gpu {
        let ctx = shared_context()?;
        (format!("{}", ctx.report), copy_bandwidth_gbs(&ctx), None)
    } else {
        ("host CPU".to_string(), host::copy_bandwidth_gbs(), Some(host::peak_gflops()))
    };
    if let Some(grains) = packed {
        for &n in sizes {
            let r = packed_radius(n, grains);
            anyhow::ensure!(
                r >= 3.0,
                "--packed-grains {grains} at {n}^3: grains of radius {r:.1} lu (at least 3 lu; fewer grains or a larger grid)"
            );
        }
    }
    let mut cases = Vec::new();
    let mut name = String::new();
    for &(lg, lh) in lattices {
        for &n in sizes {
            let setup = match packed {
                Some(grains) => packed_setup(n, grains, lg, lh),
                None => drop_setup(n, lg, lh),
            };
            let (mut s, bpn): (Box<dyn Solver>, u64) = if gpu {
                let s = GpuSolver::new(shared_context()?, &setup)?;
                let b = s.memory_plan().bytes_per_node_step();
                (Box::new(s), b)
            } else {
                (
                    make_solver(&setup, backend)?,
                    crate::cpu::traffic_per_node_step(&setup.params, if backend == Backend::Reference { 8 } else { 4 }),
                )
            };
            name = s.backend();
            s.advance((steps / 5).max(2))?;
            let t = Instant::now();
            s.advance(steps)?;
            let seconds = t.elapsed().as_secs_f64();
            let d = s.diagnostics()?;
            anyhow::ensure!(d.nonfinite == 0, "bench case {n}^3 {lg:?}/{lh:?} went non-finite");
            let step_ms = seconds * 1e3 / steps as f64;
            let grain_work = match packed {
                Some(_) => Some(grain_work(s.as_mut(), setup.params.width, boundary_links(&setup), step_ms, 10)?),
                None => None,
            };
            let nodes = setup.dims.count();
            let fluid = setup.fluid_count();
            let mlups = fluid as f64 * steps as f64 / seconds / 1e6;
            let achieved = mlups * 1e6 * bpn as f64 / 1e9;
            let flops = (!gpu).then(|| crate::cpu::flops_per_node_step(&setup.params));
            cases.push(BenchCase {
                n,
                nodes,
                lattice_g: lg,
                lattice_h: lh,
                steps,
                seconds,
                mlups,
                fluid_nodes: fluid,
                bytes_per_node_step: bpn,
                flops_per_node_step: flops,
                peak_fraction: flops.zip(peak).map(|(f, p)| mlups * 1e6 * f as f64 / 1e9 / p),
                achieved_gbs: achieved,
                roofline_fraction: achieved / bw,
                grain_work,
            });
        }
    }
    Ok(BenchReport { backend: name, threads: rayon::current_num_threads(), adapter, copy_bandwidth_gbs: bw, peak_gflops: peak, cases })
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "backend: {} ({} threads), {}", self.backend, self.threads, self.adapter)?;
        write!(f, "measured copy bandwidth: {:.1} GB/s", self.copy_bandwidth_gbs)?;
        match self.peak_gflops {
            Some(p) => writeln!(f, ", peak {p:.0} GFLOP/s (f32 FMA)")?,
            None => writeln!(f)?,
        }
        writeln!(
            f,
            "{:>6} {:>11} {:>7} {:>6} {:>8} {:>9} {:>10} {:>9} {:>10} {:>7}",
            "grid", "fluid", "g", "h", "steps", "MLUPS", "B/node", "roofline", "flop/node", "peak"
        )?;
        for c in &self.cases {
            let (fl, pk) = match (c.flops_per_node_step, c.peak_fraction) {
                (Some(x), Some(p)) => (x.to_string(), format!("{:.1}%", 100.0 * p)),
                _ => ("-".to_string(), "-".to_string()),
            };
            writeln!(
                f,
                "{:>5}^3 {:>11} {:>7} {:>6} {:>8} {:>9.2} {:>10} {:>8.1}% {:>10} {:>7}",
                c.n,
                c.fluid_nodes,
                c.lattice_g.name(),
                c.lattice_h.name(),
                c.steps,
                c.mlups,
                c.bytes_per_node_step,
                100.0 * c.roofline_fraction,
                fl,
                pk
            )?;
        }
        for c in &self.cases {
            if let Some(w) = &c.grain_work {
                writeln!(
                    f,
                    "{:>5}^3 {} grains, {} links: step {:.2} ms, loads {:.2} ms at rest / {:.2} ms moving ({:.0} % of a step), move {:.2} ms, analysis {:.1} ms",
                    c.n,
                    w.grains,
                    w.boundary_links,
                    w.step_ms,
                    w.loads_at_rest_ms,
                    w.loads_moving_ms,
                    100.0 * w.loads_share,
                    w.move_ms,
                    w.analysis_ms
                )?;
            }
        }
        Ok(())
    }
}
