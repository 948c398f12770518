//! GPU kernels (f32) against the CPU reference (f64) on small grids.
//!
//! Reference: the CPU engine in f64 (`--backend reference`), the same update. Both
//! start from the same `Setup`; after hundreds of steps their fields must agree to f32
//! round-off. The tolerance (2e-5 relative to the field scale, measured 2e-7..1.3e-6) is ~200 f32 ulps:
//! round-off grows with the step count, a wrong index or coefficient gives O(1) errors.
//! The setups cover walls with wetting, an inner solid block, a spherical grain with curved
//! wetting, body forces, density ratio 100,
//! both collision operators, all lattices, odd and even step counts (both AA parities), and
//! populations split across several storage bindings.

mod common;
use common::agreement::{grain_setup, max_diff, moving_setup, scale, setup};
use lbm_server::backend::{make_solver, Backend};
use lbm_server::gpu::{shared_context, GpuSolver};
use lbm_server::grid::Setup;
use lbm_server::lattice::LatticeKind;
use lbm_server::physics::params::{Collision, ViscosityBlend};
use lbm_server::solver::Solver;

fn reference(s: &Setup) -> Box<dyn Solver> {
    make_solver(s, Backend::Reference).expect("the f64 reference")
}

fn compare(s: &Setup, steps: u64, cap: u64) {
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let mut gpu = GpuSolver::with_binding_limit(ctx, s, cap).expect("gpu solver");
    let mut cpu = reference(s);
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
    compare(&grain_setup(), 151, u64::MAX);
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
    // Two grains in the drop's edge, one translating and spinning (repainted several times,
    // with covered and uncovered nodes), one fixed: the moving bounce-back (both AA
    // parities), the refill, the water books and the per-grain loads. New states every
    // second step: the GPU repaints on the natural (even-step) layout and defers a repaint
    // asked for after an odd step; here both apply it at once.
    let (s, _) = moving_setup();
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let mut gpu = GpuSolver::new(ctx, &s).expect("gpu solver");
    let mut cpu = reference(&s);
    common::agreement::assert_moving_agree("gpu moving grains", &mut gpu, cpu.as_mut(), 2e-5);
}
