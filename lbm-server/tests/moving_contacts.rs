//! Two wetted grains moving through a contact (docs/validation.md section 6.6).
//!
//! The pair is the one that stopped the deep-drying run of scripts/hysteresis.py: grains of
//! 4.34 and 4.25 lu whose surfaces both pass within 0.003 lu of node (16, 16, 16), on a
//! line of centres that no lattice direction is normal to. At that separation all 18
//! neighbours of the node are solid. A refill there that wrote phi = 0 and p = 0 beside
//! wetted solids (no fluid neighbour to average) sends the node to 1e18 m/s within two
//! steps, and so does a pocket of several nodes opened by one repaint; so a refill with no
//! old fluid among its stencil neighbours averages over the 5^3 box, and a node with no
//! fluid neighbour at all stays solid (particles::sealing_owner).
//!
//! Here a water bridge holds the pair; the grains go from 0.12 lu of overlap to the sealed
//! separation and then 0.12 lu apart, 150 steps at each. Asserted: every field stays finite,
//! no fluid node is faster than 0.05 lu/step (the bridge's own currents are ~1e-3), and the
//! conserved water (books of covered and uncovered nodes included) holds to 1e-3.
//!
//! And air in a sub-lattice gap between two wetted grains, the state that stopped the
//! 50-grain --medium run at its last drying shift: it must stay at rest.

mod common;

use common::*;
use lbm_server::grid::{Dims, Setup, FLUID};
use lbm_server::particles::{paint, Sphere};
use lbm_server::physics::params::{Collision, ViscosityBlend};

fn pair(apart: f64) -> [Sphere; 2] {
    let mut a = Sphere::new([19.5816, 16.5582, 13.6097], 4.3387, 0);
    let mut b = Sphere::new([12.4125, 15.2419, 18.1488], 4.2484, 0);
    let d: Vec<f64> = (0..3).map(|k| a.centre[k] - b.centre[k]).collect();
    let len = d.iter().map(|v| v * v).sum::<f64>().sqrt();
    for k in 0..3 {
        a.centre[k] += 0.5 * apart * d[k] / len;
        b.centre[k] -= 0.5 * apart * d[k] / len;
    }
    [a, b]
}

#[test]
fn grains_passing_through_a_sealed_contact_stay_finite() {
    let dims = Dims::new(32, 32, 32);
    let mut p = params(833.0);
    p.contact_angles = vec![25f64.to_radians()];
    // A water drop of radius 7 around the contact: the bridge that holds the pair.
    let mut setup = sphere_setup(dims, p, [16.0, 16.0, 16.0], 7.0, true);
    paint(&mut setup, &pair(-0.12));
    let node = dims.index(16, 16, 16);
    assert_ne!(setup.flags[node], FLUID, "at 0.12 lu of overlap the node is inside a grain");
    let mut s = solver(&setup);
    let w0 = s.diagnostics().expect("diagnostics").conserved_water();
    for (apart, what) in [(-0.12, "overlapping"), (0.0, "sealed"), (0.12, "apart")] {
        s.set_grains(&pair(apart)).expect("set_grains");
        s.advance(150).expect("advance");
        let f = s.fields().expect("fields");
        let d = s.diagnostics().expect("diagnostics");
        let speed = max_speed(&f);
        let water = (d.conserved_water() - w0) / w0;
        println!(
            "{what} (apart {apart:+.2} lu): node (16,16,16) {}, max speed {speed:.2e} lu/step, water {water:+.2e}, non-finite {}",
            if f.flags[node] == FLUID { "fluid" } else { "solid" },
            d.nonfinite
        );
        assert_eq!(d.nonfinite, 0, "{what}: non-finite nodes");
        assert!(speed < 0.05, "{what}: max speed {speed} lu/step");
        assert!(water.abs() < 1e-3, "{what}: conserved water changed by {water}");
        if apart == 0.0 {
            assert_ne!(f.flags[node], FLUID, "the sealed node must stay solid");
        }
    }
}

/// Two grains of R = 9 lu, 1.2 lu apart along x, off the lattice's symmetry lines, in air
/// holding the residue of water a drying sample leaves (phi = 0.01), theta 25 deg, the
/// --medium run's fluid (tau 0.6 / 0.6125, density ratio 833, sigma 2.25e-3, TRT, inverse
/// tau). Nothing drives a flow: the only currents are the spurious ones of the relaxing
/// residue (~3e-3 lu/step, measured at gaps of 0.5-3 lu alike). The explicit viscous force
/// taken at air nodes with links into the grains fed a period-2 oscillation of the gap's
/// nodes (velocity flipping sign every step) that reached 0.09-0.12 lu/step within 300
/// steps at gaps of 0.5-1.2 lu (0.117 here, with F_mu left out only at pinched nodes too),
/// and stopped the --medium run at Mach 0.3 (docs/model.md, "The viscous force at
/// solids"). Asserted: after 400 steps no fluid node is faster than 0.01 lu/step and
/// every field is finite.
#[test]
fn air_in_a_sub_lattice_gap_between_wetted_grains_stays_at_rest() {
    let dims = Dims::new(48, 28, 28);
    let mut p = params(833.0);
    p.collision = Collision::Trt;
    p.blend = ViscosityBlend::InverseTau;
    p.tau_l = 0.6;
    p.tau_g = 0.6125;
    p.sigma = 2.25e-3;
    p.contact_angles = vec![25f64.to_radians()];
    let (r, gap) = (9.0, 1.2);
    let a = Sphere::new([24.17 - r - gap / 2.0, 13.77, 14.31], r, 0);
    let b = Sphere::new([24.17 + r + gap / 2.0, 14.07, 14.11], r, 0);
    let mut setup = Setup::new(dims, p, vec![0.01; dims.count()]);
    paint(&mut setup, &[a, b]);
    let mut s = solver(&setup);
    s.advance(400).expect("advance");
    let f = s.fields().expect("fields");
    let d = s.diagnostics().expect("diagnostics");
    let speed = max_speed(&f);
    println!("gap {gap} lu between R = {r} grains: max speed {speed:.2e} lu/step after 400 steps");
    assert_eq!(d.nonfinite, 0, "non-finite nodes");
    assert!(speed < 0.01, "max speed {speed} lu/step: the gap's air is not at rest");
}
