//! Evaporation and condensation by interface shift (paper eqs. 8-9, process::shift), and
//! the relaxation after it (process::relax).
//!
//! - One (sub-)shift of a drop by dxi changes its water by dxi times the interface area
//!   A = sum (4/W) phi (1 - phi) (to 1e-3: f32 reductions), and A is the sphere's 4 pi R^2
//!   within 5 % (R the equimolar radius, 10 and 9.3 lu; measured -2.9 %, -3.5 %: R_e of a
//!   tanh profile exceeds the phi = 1/2 radius by ~(pi^2/12)(W/2)^2 / R, 1.1 % at R = 10). A whole shift of dxi = +-1, 0.5 lu in sub-shifts
//!   (process::shift) moves the equimolar radius by dxi within 5 %, leaves the flow below
//!   2e-3 lu/step, and the relaxation after it keeps the water to 1e-5 relative.
//! - GPU and CPU apply the same shift (phi within 1e-5 after the shift and 20 steps).
//! - In a packing of fixed grains, Sr falls with every evaporation shift and rises with
//!   every condensation shift, and each relaxation conserves the water to 1e-5 relative.

mod common;
use common::drive::{relax, shift, Criterion};
use common::*;
use lbm_server::analysis::water::water_state;
use lbm_server::backend::{make_solver, Backend};
use lbm_server::grid::{profile, Dims, Setup};
use lbm_server::particles::{paint, Sphere};
use lbm_server::process::relax::interface_area;
use lbm_server::process::shift::SUB_SHIFT_LU;
use lbm_server::solver::Solver;
use std::f64::consts::PI;

fn equimolar_radius(s: &mut dyn Solver) -> f64 {
    let v = s.diagnostics().expect("diagnostics").water_volume;
    (3.0 * v / (4.0 * PI)).cbrt()
}

#[test]
fn one_shift_moves_a_drop_surface_by_dxi() {
    let (n, r) = (32, 10.0);
    let p = params(1000.0);
    let setup = sphere_setup(Dims::new(n, n, n), p.clone(), [n as f64 / 2.0; 3], r, true);
    let mut s = solver(&setup);
    s.advance(200).expect("advance");
    let mut rows = Vec::new();
    for dxi in [-1.0, 1.0, 0.5] {
        // One sub-shift: the water added is the interface area times the shift.
        let re = equimolar_radius(s.as_mut());
        let area = interface_area(&s.fields().expect("fields"), p.width);
        let d = SUB_SHIFT_LU.copysign(dxi);
        let added = s.shift_interface(d).expect("shift_interface");
        let sphere = 4.0 * PI * re * re * d;
        println!("sub-shift {d:+}: R_e {re:.3}, added {added:.3} lu^3, area*dxi {:.3}, 4 pi R^2 dxi {sphere:.3}", area * d);
        assert!((added / (area * d) - 1.0).abs() < 1e-3, "the shift added {added}, area * dxi is {}", area * d);
        assert!((added / sphere - 1.0).abs() < 0.05, "the shift added {added}, 4 pi R^2 dxi is {sphere}");
        // The rest of dxi in sub-shifts, then relaxation: the surface has moved by dxi.
        shift(s.as_mut(), dxi - d).expect("shift");
        let booked = s.diagnostics().expect("diagnostics").conserved_water();
        s.advance(300).expect("advance");
        let dg = s.diagnostics().expect("diagnostics");
        let drift = dg.conserved_water() / booked - 1.0;
        let moved = equimolar_radius(s.as_mut()) - re;
        println!("  shift {dxi:+}, 300 steps: R_e moved {moved:+.4} lu, max |u| {:.1e}, drift {drift:.2e}", dg.max_speed);
        assert!(drift.abs() < 1e-5, "relaxation changed the water by {drift:.2e}");
        assert!((moved - dxi).abs() < 0.05 * dxi.abs(), "R_e moved by {moved}, the shift was {dxi}");
        assert!(dg.max_speed < 2e-3, "flow not at rest after the shift: {}", dg.max_speed);
        rows.push(vec![dxi, re, added, area * d, sphere, moved]);
    }
    write_csv(
        "shift_drop.csv",
        "dxi_lu,radius_lu,subshift_added_lu3,area_times_subshift_lu3,sphere_area_times_subshift_lu3,radius_moved_lu",
        &rows,
    );
    // A single shift beyond W/4 is refused and leaves the water alone.
    let before = s.diagnostics().expect("diagnostics").water_volume;
    let e = s.shift_interface(-1.5).expect_err("a shift beyond the limit must be refused").to_string();
    assert!(e.contains("W/4"), "{e}");
    assert_eq!(s.diagnostics().expect("diagnostics").water_volume, before);
}

#[test]
fn shift_agrees_on_every_engine() {
    // The WGSL kernels (lavapipe where there is no GPU) and the f32 CPU engine against the
    // f64 oracle after a shift taken at an odd step (the GPU's AA parity must not matter).
    let n = 16;
    let p = params(100.0);
    let mut setup = sphere_setup(Dims::new(n, n, n), p, [7.5, 8.0, 8.5], 5.0, true);
    paint(&mut setup, &[Sphere::new([3.0, 8.0, 8.0], 2.5, 0)]);
    let run = |b: Backend| {
        let mut s = make_solver(&setup, b).unwrap_or_else(|e| panic!("{b:?}: {e:#}"));
        s.advance(5).expect("advance");
        s.shift_interface(-0.25).expect("shift_interface");
        s.advance(20).expect("advance");
        s.fields().expect("fields")
    };
    let reference = run(Backend::Reference);
    for b in [Backend::Gpu, Backend::Cpu] {
        let f = run(b);
        let worst = (0..f.phi.len()).map(|k| (f.phi[k] - reference.phi[k]).abs()).fold(0.0, f64::max);
        println!("{b:?}: max |phi - phi_reference| = {worst:.2e}");
        assert!(worst < 1e-5, "{b:?} differs from the reference by {worst} in phi after a shift");
    }
}

/// A simple cubic cell of 8 grains (radius 6.5 in a 28^3 periodic box, centres 14 apart:
/// gaps of 1 lu), water everywhere but a bubble.
fn packing() -> Setup {
    let n = 28;
    let dims = Dims::new(n, n, n);
    let mut p = params(100.0);
    p.contact_angles = vec![25f64.to_radians()];
    let c = n as f64 / 2.0;
    let phi = (0..dims.count())
        .map(|k| {
            let x = dims.coords(k);
            let d = (0..3).map(|a| (x[a] as f64 - c).powi(2)).sum::<f64>().sqrt();
            profile(d - 5.0, p.width)
        })
        .collect();
    let mut setup = Setup::new(dims, p, phi);
    let mut grains = Vec::new();
    for i in 0..8 {
        let at = |b: usize| if (i >> b) & 1 == 1 { 0.0 } else { 14.0 };
        grains.push(Sphere::new([at(0) + 0.5, at(1) + 0.5, at(2) + 0.5], 6.5, 0));
    }
    paint(&mut setup, &grains);
    setup
}

#[test]
fn saturation_follows_the_shifts_and_relaxation_keeps_the_water() {
    let setup = packing();
    let width = setup.params.width;
    let mut s = solver(&setup);
    let crit = Criterion { max_steps: 1500, ..Default::default() };
    let r0 = relax(s.as_mut(), &crit, width).expect("relax");
    let sr = |s: &mut dyn Solver| water_state(&s.fields().expect("fields"), [true; 3], width).saturation;
    let mut last = sr(s.as_mut());
    println!("start: Sr {last:.4} after {} steps (converged {})", r0.steps, r0.converged);
    let mut rows = Vec::new();
    for (k, dxi) in [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0].into_iter().enumerate() {
        shift(s.as_mut(), dxi).expect("shift");
        let booked = s.diagnostics().expect("diagnostics").conserved_water();
        let r = relax(s.as_mut(), &crit, width).expect("relax");
        let drift = s.diagnostics().expect("diagnostics").conserved_water() / booked - 1.0;
        let now = sr(s.as_mut());
        println!(
            "shift {k} dxi {dxi:+}: Sr {last:.4} -> {now:.4}; relaxed {} steps (converged {}, interface {:.1e} lu/step, \
             max |u| {:.1e}); drift {drift:.1e}",
            r.steps, r.converged, r.motion_rate, r.max_speed
        );
        assert!(drift.abs() < 1e-5, "relaxation changed the water by {drift:.2e}");
        if dxi < 0.0 {
            assert!(now < last, "Sr rose from {last} to {now} on evaporation");
        } else {
            assert!(now > last, "Sr fell from {last} to {now} on condensation");
        }
        rows.push(vec![k as f64, dxi, now, r.steps as f64, r.converged as u8 as f64, drift]);
        last = now;
    }
    write_csv("shift_packing.csv", "shift,dxi_lu,saturation,relax_steps,converged,water_drift_rel", &rows);
}
