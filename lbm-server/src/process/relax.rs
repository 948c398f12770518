//! Has the water come to rest after a shift? Two measures, both cheap next to the
//! analysis that reads the fields anyway:
//!
//! - the interface motion between two looks: sum |phi - phi_before| over fluid nodes
//!   divided by the interface area A = sum (4/W) phi (1 - phi) (paper eq. 8: a profile moved
//!   by d changes phi by |grad phi| d, whose integral across the interface is d), i.e. the
//!   mean distance the interfaces moved, in lattice units;
//! - the largest fluid speed (the guards already reduce it on the GPU).
//!
//! A relaxation has converged when the interfaces move slower than a rate (lu per step,
//! averaged over the interval between looks) and no fluid node is faster than a speed: a
//! fixed number of steps would be too long for a small shift of a calm sample and too short
//! after a bridge snaps. The server reports both measures with each analysis; the drivers
//! (scripts/hysteresis_run.py, and the tests' common::drive) decide.

use crate::grid::FLUID;
use crate::solver::Fields;

/// Interface area (lu^2) from the phase field: sum over fluid nodes of (4/W) phi (1 - phi).
pub fn interface_area(f: &Fields, width: f64) -> f64 {
    (0..f.dims.count())
        .filter(|&k| f.flags[k] == FLUID)
        .map(|k| {
            let p = f.phi[k].clamp(0.0, 1.0);
            4.0 / width * p * (1.0 - p)
        })
        .sum()
}

/// Mean distance (lu) the interfaces moved from `before` (phi at the same nodes) to `f`.
/// Nodes whose flag changed (a grain moved over them) are left out.
pub fn interface_motion(before: &Fields, f: &Fields, width: f64) -> f64 {
    let area = 0.5 * (interface_area(before, width) + interface_area(f, width));
    if area <= 0.0 {
        return 0.0;
    }
    let moved: f64 =
        (0..f.dims.count()).filter(|&k| f.flags[k] == FLUID && before.flags[k] == FLUID).map(|k| (f.phi[k] - before.phi[k]).abs()).sum();
    moved / area
}
