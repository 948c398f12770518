//! Validation: capillary force of a pendular water bridge between two equal spheres
//! (paper eq. 7, issue 3), against the exact Young-Laplace bridge.
//!
//! Setup (`bench::bridge`): two fixed spheres of radius R on the z axis of a periodic box,
//! contact angle 25 deg (the paper's), density ratio 1000, W = 4, gamma = 0.005, TRT; the
//! bridge starts as a water cylinder between the centres and relaxes until the force
//! changes by less than 0.25 % per 250 steps. Reference: `reference::bridge::from_gap_volume`
//! (the exact axisymmetric Young-Laplace solution, checked against YADE's solveLiqBridge.py)
//! for the gap and the water volume inside the phi = 1/2 surface (`grid::sharp_fraction`;
//! the sum of phi also counts the diffuse wedges at the contact lines). Measured numbers:
//! docs/validation.md, section 7.

mod common;
use common::*;
use lbm_server::bench::bridge::{run, BridgeCase};
use lbm_server::grid::Dims;
use lbm_server::reference::bridge::from_gap_volume;

/// (R lu, theta deg, gap / R, bound on the force error). Measured (docs/validation.md,
/// section 7.1, with both interface terms of eq. 7 read at phi = 1/2): -5.4 % and +0.7 % at
/// R = 8 for 25 and 40 deg, -3.3 % at R = 12, -2.5 % and +0.1 % at R = 16, -0.6 % at
/// R = 16 and gap 0.5; at 25 deg about -2 % remains up to R = 24. The bounds hold what is
/// true now, with the 2 % where it is met.
const CASES: [(f64, f64, f64, f64); 6] = [
    (8.0, 25.0, 0.25, 0.07),
    (8.0, 40.0, 0.25, 0.03),
    (12.0, 25.0, 0.25, 0.045),
    (16.0, 25.0, 0.25, 0.035),
    (16.0, 25.0, 0.5, 0.02),
    (16.0, 40.0, 0.25, 0.02),
];

#[test]
fn pendular_bridge_force_matches_young_laplace() {
    let _t = Timer::start("pendular_bridge_force_matches_young_laplace");
    let mut rows = Vec::new();
    for (radius, theta, gap, bound) in CASES {
        let case = BridgeCase::new(radius, theta, gap, 0.4);
        let r = run(&case, backend(), 250, 4000, 2.5e-3, false).expect("bridge run");
        let reference = r.reference.expect("inside the rupture distance");
        println!(
            "R {radius} theta {theta} gap {gap}: V {:.4} (sum of phi {:.4}), F* {:.4} (A {:.4}, B {:.4}; Korteweg {:.4}; gorge {:.4}) \
             vs exact {reference:.4}: {:+.2} % (against the sum of phi: {:+.2} %), neck {:.4} vs {:.4}, suction u* {:.3} vs {:.3}, \
             {} steps, {:.0} s",
            r.volume,
            r.volume_phi,
            r.force,
            r.force_a,
            r.force_b,
            r.force_korteweg,
            r.force_gorge,
            100.0 * (r.force / reference - 1.0),
            100.0 * r.error_phi_volume.unwrap_or(f64::NAN),
            r.neck,
            r.reference_neck.unwrap_or(f64::NAN),
            r.suction,
            r.reference_suction.unwrap_or(f64::NAN),
            r.steps,
            r.seconds
        );
        rows.push(vec![radius, theta, gap, r.volume, r.volume_phi, r.force, reference, r.force_korteweg, r.suction]);
        assert!(
            (r.force / reference - 1.0).abs() < bound,
            "R {radius} theta {theta} gap {gap}: force {:.4} vs exact {reference:.4}",
            r.force
        );
        // Action and reaction: the two spheres feel opposite forces (momentum conservation),
        // up to the sharp readout of each sphere's line on its own staircase (the two
        // centres sit differently on the lattice): 2.5 % apart at R = 8, 0.3 % at R = 16.
        assert!((r.force_a - r.force_b).abs() < 0.03 * r.force, "A {:.4} vs B {:.4}", r.force_a, r.force_b);
        assert!(r.change < 2.5e-3, "not relaxed: last change {:.2e}", r.change);
    }
    write_csv("bridge.csv", "radius,theta,gap_over_r,volume_over_r3,sum_phi_over_r3,force,exact,korteweg,suction", &rows);
}

#[test]
fn bridge_breaks_past_the_rupture_distance() {
    // Reference: the exact bridge exists up to the rupture gap S_c (the largest gap with a
    // solution, from_gap_volume; Lian et al. 1993 give S_c ~ (1 + theta/2) V^(1/3)).
    // At R = 12, V = 0.2 R^3: a bridge at 0.8 S_c holds with a force near the exact one,
    // a water cylinder stretched to 1.3 S_c pinches off and leaves each sphere its own drop,
    // with a force between them four times smaller.
    let _t = Timer::start("bridge_breaks_past_the_rupture_distance");
    let volume = 0.2;
    // S_c = 0.7129 R for V = 0.2 R^3 (bisection on from_gap_volume; Lian: 0.7124 R).
    let sc = 0.7129;
    assert!(from_gap_volume(25.0, 0.99 * sc, volume).is_some() && from_gap_volume(25.0, 1.01 * sc, volume).is_none());
    let hold = run(&BridgeCase::new(12.0, 25.0, 0.8 * sc, volume), backend(), 250, 3000, 5e-3, false).expect("bridge run");
    let broken = run(&BridgeCase::new(12.0, 25.0, 1.3 * sc, volume), backend(), 500, 4000, 1e-3, false).expect("bridge run");
    println!(
        "rupture gap S_c = {sc:.3} R: at 0.8 S_c F* {:.4} (exact {:.4}), at 1.3 S_c F* {:.4} after {} steps",
        hold.force,
        hold.reference.unwrap_or(f64::NAN),
        broken.force,
        broken.steps
    );
    assert!(hold.force > 0.5 * hold.reference.expect("exact bridge at 0.8 S_c"), "the bridge at 0.8 S_c must hold");
    // Past rupture each sphere keeps a lens of about 0.04 R^3, thinner than the interface
    // width and without pure water next to the grain: its interface terms are read diffuse
    // (particles::loads), -0.010 (the sharp line with the diffuse pressure read 0.058).
    assert!(broken.force.abs() < 0.1 * hold.force, "past rupture the force must vanish: {:.4}", broken.force);
}

#[test]
fn translating_bridge_feels_the_force_at_rest() {
    // Galilean check: the same bridge (R = 8, gap 0.25 R, V = 0.4 R^3) at rest and carried
    // sideways at U = 0.01 lu/step together with all the fluid (8 lu in 800 steps: the
    // grains are repainted about 160 times, with covered and uncovered nodes refilled).
    // Reference: the force at rest. Measured: -4.1 %, of which most is water the moving
    // grains lose: the real water volume falls by 15 % over the 8 lu (covered 164 lu^3,
    // uncovered 98 lu^3 and a wall flux that does not balance them; docs/validation.md,
    // section 7, "Moving grains and the water books"). The bounds hold what is true now:
    // force within 5 %, and the booked (conserved) water within 25 %.
    let _t = Timer::start("translating_bridge_feels_the_force_at_rest");
    let case = BridgeCase::new(8.0, 25.0, 0.25, 0.4);
    let scale = 2.0 * std::f64::consts::PI * case.sigma * case.radius;
    let u = [0.01, 0.0, 0.0];
    let mut forces = Vec::new();
    for moving in [false, true] {
        let mut setup = case.setup();
        if moving {
            setup.velocity = vec![u; setup.dims.count()];
            for g in setup.grains.iter_mut() {
                g.velocity = u;
            }
        }
        let start: f64 = (0..setup.dims.count()).filter(|&k| !setup.is_solid(k)).map(|k| setup.phi[k]).sum();
        let mut s = solver(&setup);
        let mut grains = setup.grains.clone();
        for _ in 0..800 {
            if moving {
                for g in grains.iter_mut() {
                    g.centre[0] += u[0];
                }
                s.set_grains(&grains).expect("set grains");
            }
            s.advance(1).expect("advance");
        }
        let l = s.grain_loads().expect("loads");
        let d = s.diagnostics().expect("diagnostics");
        let f = 0.5 * (l[0].force[2] - l[1].force[2]) / scale;
        let side = (l[0].force[0] + l[1].force[0]) / scale;
        println!(
            "moving {moving}: F* {f:.4}, net sideways {side:.2e}, water covered {:.1} uncovered {:.1}, conserved drift {:.2e}",
            d.water_covered,
            d.water_uncovered,
            d.conserved_water() / start - 1.0
        );
        if moving {
            assert!(d.water_covered > 1.0 && d.water_uncovered > 1.0, "the moving bridge must repaint wet nodes");
            let drift = d.conserved_water() / start - 1.0;
            assert!(drift.abs() < 0.25, "booked water drifted by {drift:.3}");
        }
        assert!(side.abs() < 0.02, "no net sideways force on the pair: {side:.3e}");
        forces.push(f);
    }
    assert!((forces[1] / forces[0] - 1.0).abs() < 0.05, "moving {:.4} vs rest {:.4}", forces[1], forces[0]);
}

#[test]
fn a_sessile_drop_pulls_its_grain_with_no_net_force() {
    // Reference: momentum balance. A drop at rest on a fixed sphere (no gravity) exerts no
    // net force on it: the contact-line pull of eq. 7 balances the Laplace pressure on the
    // wetted cap, each 2 pi gamma r_cl^2 / R_drop along the axis, whatever the angle the
    // drop meets the grain at. Grain R = 8 at density ratio 1000, 2000 steps. Drop radius 8
    // at 25 deg is a lens only 3.5 lu (0.9 W) thick on top, all interface; at 40 deg
    // 5.5 lu; radius 12 at 25 deg is 11 lu thick. Measured with both interface terms read
    // at phi = 1/2: -0.055 / +0.008 / -0.020 of 2 pi gamma r_cl; with the diffuse line term
    // (before) -0.120, -0.041 and +0.016 (docs/validation.md, section 7.1, item 6). The
    // sharp contact line's length against 2 pi r_cl of the initial cap: +0.5 / -0.2 / -1.6 %.
    let _t = Timer::start("a_sessile_drop_pulls_its_grain_with_no_net_force");
    for (r0, theta, bound) in [(8.0_f64, 25.0_f64, 0.07), (8.0, 40.0, 0.02), (12.0, 25.0, 0.03)] {
        let rs = 8.0_f64;
        let n = (2.0 * (rs + r0) + 12.0) as usize;
        let dims = Dims::new(n, n, n);
        let case = BridgeCase::new(rs, theta, 0.25, 0.4);
        let p = case.params();
        let c = n as f64 / 2.0 - 0.5;
        let cs = [c + 0.13, c + 0.07, c - 0.11];
        let (setup, d0) = sessile_drop(dims, p, cs, rs, r0, theta, [0.0, 0.0, 1.0]);
        let mut s = solver(&setup);
        s.advance(2000).expect("advance");
        let l = s.grain_loads().expect("loads");
        let alpha = ((rs * rs + d0 * d0 - r0 * r0) / (2.0 * rs * d0)).acos();
        let scale = 2.0 * std::f64::consts::PI * case.sigma * rs * alpha.sin();
        let [fx, fy, fz] = l[0].force.map(|f| f / scale);
        let (fluid, korteweg) = (l[0].force_fluid[2] / scale, l[0].force_korteweg[2] / scale);
        println!(
            "drop {r0} theta {theta}: net F_z {fz:+.4} (momentum exchange {fluid:+.4}, the rest {:+.4}; Korteweg {korteweg:+.4}), sideways {fx:+.4} {fy:+.4} of 2 pi gamma r_cl; contact line {:.2} lu for 2 pi r_cl {:.2}",
            fz - fluid,
            l[0].contact_line_length,
            2.0 * std::f64::consts::PI * rs * alpha.sin()
        );
        assert!(fz.abs() < bound, "drop {r0} theta {theta}: net axial force {fz:.4} of 2 pi gamma r_cl");
        assert!(
            fluid < -0.3 && fz - fluid > 0.3,
            "drop {r0} theta {theta}: pressure {fluid:.4} and line {:.4} must each be large",
            fz - fluid
        );
        assert!(fx.abs() < 0.01 && fy.abs() < 0.01, "drop {r0} theta {theta}: sideways {fx:.4} {fy:.4}");
        let line = l[0].contact_line_length / (2.0 * std::f64::consts::PI * rs * alpha.sin());
        assert!((line - 1.0).abs() < 0.03, "drop {r0} theta {theta}: contact line {line:.4} of 2 pi r_cl");
    }
}
