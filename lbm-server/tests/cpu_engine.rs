//! The f32 CPU engine (`--backend cpu`) against the f64 oracle (`--backend reference`), the
//! same generic engine in two precisions, on the cases of gpu_vs_cpu.rs. Tolerance 2e-5 of
//! the field scale, as for the GPU (~200 f32 ulps: round-off grows with the steps, a wrong
//! index or coefficient gives O(1) errors).

mod common;
use common::agreement::*;
use lbm_server::backend::{make_solver, Backend};
use lbm_server::lattice::LatticeKind;
use lbm_server::physics::params::{Collision, ViscosityBlend};
use lbm_server::solver::Solver;

fn pair(s: &lbm_server::grid::Setup) -> (Box<dyn Solver>, Box<dyn Solver>) {
    (make_solver(s, Backend::Cpu).expect("cpu engine"), make_solver(s, Backend::Reference).expect("reference"))
}

fn compare(what: &str, s: &lbm_server::grid::Setup, steps: u64) {
    let (mut a, mut b) = pair(s);
    a.advance(steps).expect("advance");
    b.advance(steps).expect("advance");
    assert_agree(what, a.as_mut(), b.as_mut(), 2e-5);
}

#[test]
fn every_lattice_pair_and_collision_agrees() {
    use LatticeKind::*;
    for (lg, lh, c, b) in [
        (D3Q19, D3Q7, Collision::Trt, ViscosityBlend::LinearTau),
        (D3Q19, D3Q7, Collision::Bgk, ViscosityBlend::InverseTau),
        (D3Q27, D3Q15, Collision::Trt, ViscosityBlend::LinearDynamic),
        (D3Q15, D3Q7, Collision::Bgk, ViscosityBlend::LinearTau),
        (D3Q19, D3Q19, Collision::Trt, ViscosityBlend::InverseTau),
        (D3Q27, D3Q27, Collision::Bgk, ViscosityBlend::LinearTau),
    ] {
        compare(&format!("{lg:?}/{lh:?} {c:?} {b:?}"), &setup(lg, lh, c, b), 151);
    }
}

#[test]
fn grain_with_curved_wetting_agrees() {
    compare("grain", &grain_setup(), 151);
}

#[test]
fn moving_grains_and_loads_agree() {
    let (s, _) = moving_setup();
    let (mut a, mut b) = pair(&s);
    assert_moving_agree("moving grains", a.as_mut(), b.as_mut(), 2e-5);
}
