//! GPU kernels (f32) against the CPU reference (f64) on small grids.
//!
//! Reference: `cpu::CpuSolver`, the readable f64 implementation of the same update. Both
//! start from the same `Setup`; after hundreds of steps their fields must agree to f32
//! round-off. The tolerance (2e-5 relative to the field scale, measured 2e-7..1.3e-6) is ~200 f32 ulps:
//! round-off grows with the step count, a wrong index or coefficient gives O(1) errors.
//! The setups cover walls with wetting, an inner solid block, a spherical grain with curved
//! wetting, body forces, density ratio 100,
//! both collision operators, all lattices, odd and even step counts (both AA parities), and
//! populations split across several storage bindings.

use lbm_server::cpu::CpuSolver;
use lbm_server::gpu::{shared_context, GpuSolver};
use lbm_server::grid::{profile, Dims, Setup};
use lbm_server::lattice::LatticeKind;
use lbm_server::physics::params::{Collision, LatticeParams, ViscosityBlend};
use lbm_server::solver::{Fields, Solver};

fn setup(lg: LatticeKind, lh: LatticeKind, collision: Collision, blend: ViscosityBlend) -> Setup {
    let dims = Dims::new(18, 14, 12);
    let params = LatticeParams {
        lattice_g: lg,
        lattice_h: lh,
        collision,
        blend,
        rho_l: 1.0,
        rho_g: 0.01,
        tau_l: 0.7,
        tau_g: 0.9,
        mobility: 0.05,
        width: 4.0,
        sigma: 0.01,
        accel: [0.0, 0.0, -2e-6],
        force_density: [1e-6, 0.0, 0.0],
        contact_angles: vec![(60f64).to_radians(), (120f64).to_radians()],
    };
    let mut phi = vec![0.0; dims.count()];
    let mut flags = vec![0u32; dims.count()];
    for k in 0..dims.count() {
        let [x, y, z] = dims.coords(k);
        let (xf, yf, zf) = (x as f64, y as f64, z as f64);
        let d = ((xf - 7.0).powi(2) + (yf - 6.5).powi(2) + (zf - 3.0).powi(2)).sqrt();
        phi[k] = profile(4.5 - d, 4.0);
        if z == 0 || z == dims.nz - 1 {
            flags[k] = 1;
        }
        if (13..=15).contains(&x) && (4..=8).contains(&y) && (3..=5).contains(&z) {
            flags[k] = 2;
        }
    }
    let mut s = Setup::new(dims, params, phi);
    s.flags = flags;
    s
}

fn max_diff(a: &Fields, b: &Fields) -> (f64, f64, f64) {
    let (mut dphi, mut dp, mut du) = (0f64, 0f64, 0f64);
    for k in 0..a.dims.count() {
        dphi = dphi.max((a.phi[k] - b.phi[k]).abs());
        dp = dp.max((a.pressure[k] - b.pressure[k]).abs());
        for c in 0..3 {
            du = du.max((a.velocity[k][c] - b.velocity[k][c]).abs());
        }
    }
    (dphi, dp, du)
}

fn scale(f: &Fields) -> (f64, f64) {
    let p = f.pressure.iter().fold(0f64, |m, v| m.max(v.abs()));
    let u = f.velocity.iter().fold(0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()).max(v[2].abs()));
    (p, u)
}

fn compare(s: &Setup, steps: u64, cap: u64) {
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let mut gpu = GpuSolver::with_binding_limit(ctx, s, cap).expect("gpu solver");
    let mut cpu = CpuSolver::new(s);
    gpu.advance(steps).expect("gpu advance");
    cpu.advance(steps).expect("cpu advance");
    let (fg, fc) = (gpu.fields().expect("gpu fields"), cpu.fields().expect("cpu fields"));
    let (dphi, dp, du) = max_diff(&fg, &fc);
    let (ps, us) = scale(&fc);
    println!(
        "{:?}/{:?} {:?} {:?} steps {steps} chunks g{} h{}: |dphi| {dphi:.2e}, |dp|/p {:.2e}, |du|/u {:.2e} (u scale {us:.2e})",
        s.params.lattice_g,
        s.params.lattice_h,
        s.params.collision,
        s.params.blend,
        gpu.memory_plan().g_chunks,
        gpu.memory_plan().h_chunks,
        dp / ps,
        du / us
    );
    assert!(us > 1e-6, "the test flow must move (u scale {us})");
    assert!(dphi < 2e-5, "phi differs by {dphi}");
    assert!(dp / ps < 2e-5, "pressure differs by {dp} (scale {ps})");
    assert!(du / us < 2e-5, "velocity differs by {du} (scale {us})");
    // Diagnostics: the GPU reduction against the host reduction of the CPU fields.
    let (dg, dc) = (gpu.diagnostics().expect("gpu diag"), cpu.diagnostics().expect("cpu diag"));
    assert_eq!(dg.fluid_nodes, dc.fluid_nodes);
    assert!((dg.water_volume - dc.water_volume).abs() / dc.water_volume < 1e-5, "{} vs {}", dg.water_volume, dc.water_volume);
    assert!((dg.max_speed - dc.max_speed).abs() / dc.max_speed < 1e-3);
    assert!((dg.kinetic_energy - dc.kinetic_energy).abs() / dc.kinetic_energy < 1e-3);
    assert_eq!(dg.nonfinite, 0);
}

#[test]
fn d3q19_d3q7_trt_agrees() {
    compare(&setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::LinearTau), 301, u64::MAX);
}

#[test]
fn d3q19_d3q7_bgk_agrees_even_steps() {
    compare(&setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Bgk, ViscosityBlend::InverseTau), 200, u64::MAX);
}

#[test]
fn d3q27_d3q15_agrees() {
    compare(&setup(LatticeKind::D3Q27, LatticeKind::D3Q15, Collision::Trt, ViscosityBlend::LinearDynamic), 121, u64::MAX);
}

#[test]
fn grain_with_curved_wetting_agrees() {
    // A spherical grain (its own contact angle, 30 deg) dipping into the top of the drop:
    // exercises the true-normal probe and the fluid-only trilinear interpolation.
    let mut s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::InverseTau);
    s.params.contact_angles.push(30f64.to_radians());
    lbm_server::particles::paint(&mut s, &[lbm_server::particles::Sphere::new([7.3, 6.4, 8.1], 2.6, 2)]);
    assert!(s.owner.iter().any(|&o| o == 1));
    compare(&s, 151, u64::MAX);
}

#[test]
fn chunked_bindings_agree() {
    // Cap bindings at 5 populations' worth: g (19) splits into 4 chunks, h (7) into 2.
    let s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::LinearTau);
    let cap = 5 * 4 * s.dims.count() as u64;
    compare(&s, 101, cap);
}

#[test]
fn one_direction_per_binding_agrees() {
    // Cap bindings at one population: 19 + 7 chunks, 32 storage buffers and the uniform one.
    // That is more than wgpu 30's default combined buffer limit (28), which lavapipe hits
    // above ~290^3 (128 MiB bindings): the device must be asked for the adapter's own limit,
    // and a grid beyond it refused by the memory plan with its message, never by a wgpu
    // validation error while the kernels are built (found with a 320^3 grid of 3,750 grains).
    let s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::LinearTau);
    let cap = 4 * s.dims.count() as u64;
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let fits = ctx.report.max_storage_buffers_per_shader_stage >= 32 && ctx.report.max_buffers_per_shader_stage >= 33;
    println!("adapter: {}", ctx.report);
    // The plan decides; `compare` then builds the solver (its kernels included) or fails.
    match GpuSolver::plan_with_binding_limit(&ctx, &s, cap) {
        Ok(plan) => {
            assert_eq!((plan.g_chunks, plan.h_chunks), (19, 7));
            compare(&s, 61, cap);
        }
        Err(e) => {
            assert!(!fits, "the adapter holds 33 buffers per stage, yet the solver was refused: {e}");
            assert!(e.to_string().contains("storage buffers per kernel"), "refused without the plan's message: {e}");
        }
    }
}

#[test]
fn moving_grains_and_loads_agree() {
    // Two grains in the drop's edge, one translating and spinning (repainted several times:
    // 1.3 lu in 64 steps, with covered and uncovered nodes), one fixed. Checks the moving
    // bounce-back (both AA parities), the refill, the water books and the per-grain loads.
    use lbm_server::particles::Sphere;
    let mut s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::InverseTau);
    s.params.contact_angles.push(30f64.to_radians());
    let mut a = Sphere::new([6.3, 6.4, 7.4], 2.6, 2);
    a.velocity = [0.02, 0.006, 0.0];
    a.omega = [0.0, 0.004, 0.01];
    let b = Sphere::new([3.5, 9.0, 4.5], 2.0, 0);
    lbm_server::particles::paint(&mut s, &[a, b]);
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let mut gpu = GpuSolver::new(ctx, &s).expect("gpu solver");
    let mut cpu = CpuSolver::new(&s);
    // New states every second step: the GPU repaints on the natural (even-step) layout and
    // defers a repaint asked for after an odd step; here both apply it at once.
    for _ in 0..32 {
        for c in 0..3 {
            a.centre[c] += 2.0 * a.velocity[c];
        }
        gpu.set_grains(&[a, b]).expect("gpu grains");
        cpu.set_grains(&[a, b]).expect("cpu grains");
        gpu.advance(2).expect("gpu advance");
        cpu.advance(2).expect("cpu advance");
    }
    let (fg, fc) = (gpu.fields().expect("gpu fields"), cpu.fields().expect("cpu fields"));
    assert_eq!(fg.flags, fc.flags, "solid maps differ");
    let (dphi, dp, du) = max_diff(&fg, &fc);
    let (ps, us) = scale(&fc);
    println!("moving grains: |dphi| {dphi:.2e}, |dp|/p {:.2e}, |du|/u {:.2e}", dp / ps, du / us);
    assert!(dphi < 2e-5 && dp / ps < 2e-5 && du / us < 2e-5);
    let (dg, dc) = (gpu.diagnostics().expect("gpu diag"), cpu.diagnostics().expect("cpu diag"));
    println!("books: covered {} / {}, uncovered {} / {}", dg.water_covered, dc.water_covered, dg.water_uncovered, dc.water_uncovered);
    assert!(dc.water_covered > 0.0 && dc.water_uncovered > 0.0, "the moving grain must cover and uncover water");
    // f32 sums of O(1) values: ~1e-7 relative.
    assert!((dg.water_covered - dc.water_covered).abs() < 1e-5 * dc.water_covered);
    assert!((dg.water_uncovered - dc.water_uncovered).abs() < 1e-5 * dc.water_uncovered);
    assert!((dg.conserved_water() - dc.conserved_water()).abs() / dc.conserved_water() < 1e-5);
    let (lg, lc) = (gpu.grain_loads().expect("gpu loads"), cpu.grain_loads().expect("cpu loads"));
    for (g, (x, y)) in lg.iter().zip(&lc).enumerate() {
        let scale = 2.0 * std::f64::consts::PI * s.params.sigma * s.grains[g].radius;
        for (name, u, v) in [
            ("force", x.force, y.force),
            ("fluid force", x.force_fluid, y.force_fluid),
            ("korteweg force", x.force_korteweg, y.force_korteweg),
            ("torque", x.torque, y.torque),
        ] {
            let d = (0..3).map(|c| (u[c] - v[c]).abs()).fold(0.0, f64::max);
            println!("grain {g} {name}: gpu {u:?} cpu {v:?}");
            // f32 sums over ~500 links: 1e-5 of the capillary scale 2 pi gamma R.
            assert!(d < 1e-5 * scale, "grain {g} {name}: gpu {u:?} cpu {v:?}");
        }
        assert!((x.wetted_fraction - y.wetted_fraction).abs() < 1e-4);
        assert!((x.contact_line_length - y.contact_line_length).abs() < 1e-3 * y.contact_line_length.max(1.0));
        assert!((x.area - y.area).abs() < 1e-4 * y.area);
    }
}
