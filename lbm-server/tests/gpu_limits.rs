//! Grids the adapter cannot hold are refused before anything is allocated, with a message
//! that says what exceeded which limit and what to change.

use lbm_server::bench::drop_setup;
use lbm_server::gpu::{shared_context, GpuSolver};
use lbm_server::lattice::LatticeKind;

#[test]
fn population_larger_than_a_binding_is_refused() {
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let s = drop_setup(16, LatticeKind::D3Q19, LatticeKind::D3Q7);
    // A binding cap below one population (16^3 x 4 bytes) stands in for a too-large grid.
    let err = GpuSolver::with_binding_limit(ctx, &s, 1000).err().expect("must refuse");
    let msg = err.to_string();
    assert!(msg.contains("4096 nodes") && msg.contains("max storage binding of 1000 bytes"), "{msg}");
    assert!(msg.contains("larger dx"), "the message says what to change: {msg}");
}

#[test]
fn over_memory_budget_is_refused() {
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    let s = drop_setup(24, LatticeKind::D3Q19, LatticeKind::D3Q7);
    let plan = GpuSolver::plan(&ctx, &s).expect("small grid plans");
    let err = plan.check_budget(plan.device_bytes - 1, false).expect_err("budget below need");
    assert!(err.to_string().contains("GiB of GPU memory"), "{err}");
    assert!(plan.check_budget(plan.device_bytes, false).is_ok());
}

#[test]
fn phase_lattice_must_be_a_subset_of_the_hydrodynamic_one() {
    let ctx = shared_context().expect("GPU adapter (lavapipe in CI)");
    // D3Q19 has edge directions that D3Q15 lacks.
    let s = drop_setup(8, LatticeKind::D3Q15, LatticeKind::D3Q19);
    let err = GpuSolver::new(ctx, &s).err().expect("must refuse");
    assert!(err.to_string().contains("D3Q19 direction must also be a D3Q15 direction"), "{err}");
}
