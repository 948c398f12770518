mod common;
use common::agreement::*;
use lbm_server::cpu::legacy::CpuSolver;
use lbm_server::lattice::LatticeKind;
use lbm_server::physics::params::{Collision, ViscosityBlend};
use lbm_server::solver::{make_solver, Backend, Solver};

#[test]
fn legacy_static() {
    use LatticeKind::*;
    for (lg, lh, c, b) in [
        (D3Q19, D3Q7, Collision::Trt, ViscosityBlend::LinearTau),
        (D3Q27, D3Q15, Collision::Bgk, ViscosityBlend::LinearDynamic),
    ] {
        let s = setup(lg, lh, c, b);
        let mut a = make_solver(&s, Backend::Reference).unwrap();
        let mut r = CpuSolver::new(&s);
        a.advance(101).unwrap();
        r.advance(101).unwrap();
        assert_agree("legacy", a.as_mut(), &mut r, 1e-10);
    }
    let s = grain_setup();
    let mut a = make_solver(&s, Backend::Reference).unwrap();
    let mut r = CpuSolver::new(&s);
    a.advance(101).unwrap();
    r.advance(101).unwrap();
    assert_agree("legacy grain", a.as_mut(), &mut r, 1e-10);
}

#[test]
fn legacy_moving() {
    let (s, _) = moving_setup();
    let mut a = make_solver(&s, Backend::Reference).unwrap();
    let mut r = CpuSolver::new(&s);
    assert_moving_agree("legacy moving", a.as_mut(), &mut r, 1e-10);
}

#[test]
fn legacy_shift() {
    let s = grain_setup();
    let mut a = make_solver(&s, Backend::Reference).unwrap();
    let mut r = CpuSolver::new(&s);
    a.advance(20).unwrap();
    r.advance(20).unwrap();
    let x = a.shift_interface(0.3).unwrap();
    let y = r.shift_interface(0.3).unwrap();
    assert!((x - y).abs() < 1e-10 * y.abs(), "{x} {y}");
    a.advance(30).unwrap();
    r.advance(30).unwrap();
    assert_agree("legacy shift", a.as_mut(), &mut r, 1e-10);
}
