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

mod common;

use common::*;
use lbm_server::grid::{Dims, FLUID};
use lbm_server::particles::{paint, Sphere};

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
