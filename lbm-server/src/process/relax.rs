//! Has the water come to rest after a shift? Two measures, both cheap next to the
//! analysis that reads the fields anyway:
//!
//! - the interface motion between two looks: sum |phi - phi_before| over fluid nodes
//!   divided by the interface area A = sum (4/W) phi (1 - phi) (paper eq. 8: a profile moved
//!   by d changes phi by |grad phi| d, whose integral across the interface is d), i.e. the
//!   mean distance the interfaces moved, in lattice units;
//! - the largest fluid speed (the guards already reduce it on the GPU).
//!
//! The relaxation has converged when the interfaces move slower than `motion_rate`
//! (lu per step, averaged over the interval between looks) and no fluid node is faster
//! than `max_speed` (lu per step). A fixed number of steps would be too long for a small
//! shift of a calm sample and too short after a bridge snaps; `max_steps` only bounds the
//! wait, and a relaxation stopped by it is reported as not converged.

use crate::grid::FLUID;
use crate::solver::{Fields, Solver};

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

/// When a relaxation counts as converged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criterion {
    /// Steps between two looks.
    pub every: u64,
    /// Largest mean interface speed (lu per step) at convergence.
    pub motion_rate: f64,
    /// Largest fluid speed (lu per step) at convergence.
    pub max_speed: f64,
    /// Steps after which the relaxation stops unconverged.
    pub max_steps: u64,
}

impl Default for Criterion {
    /// Interfaces slower than 2e-4 lu/step (a tenth of a lattice unit per 500 steps, a
    /// tenth of the paper's shift of 1 lu) and no flow faster than 5e-3 lu/step (Mach
    /// 0.009), looked at every 250 steps, at most 20,000. Both sit above the floor that a
    /// wetted packing never goes below: in the 8-grain cell of tests/process_shift.rs
    /// (W = 4, theta = 25 deg, density ratio 100) the interfaces keep creeping at ~1e-4
    /// lu/step and the contact lines drive spurious currents of ~2e-3 lu/step after 6,000
    /// steps; a criterion below that floor would always run to max_steps.
    fn default() -> Self {
        Criterion { every: 250, motion_rate: 2e-4, max_speed: 5e-3, max_steps: 20_000 }
    }
}

/// What a relaxation did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relaxed {
    pub steps: u64,
    pub converged: bool,
    /// Interface speed (lu/step) and largest fluid speed (lu/step) at the last look.
    pub motion_rate: f64,
    pub max_speed: f64,
}

/// Advance `solver` until `c` holds (fixed grains: the standalone and test driver; a coupled
/// run applies the same measures through the server's analysis replies).
pub fn relax(solver: &mut dyn Solver, c: &Criterion, width: f64) -> anyhow::Result<Relaxed> {
    anyhow::ensure!(c.every > 0, "relaxation: every must be at least one step");
    let mut before = solver.fields()?;
    let mut steps = 0;
    loop {
        solver.advance(c.every)?;
        steps += c.every;
        let now = solver.fields()?;
        let motion_rate = interface_motion(&before, &now, width) / c.every as f64;
        let max_speed = solver.diagnostics()?.max_speed;
        let converged = motion_rate <= c.motion_rate && max_speed <= c.max_speed;
        if converged || steps >= c.max_steps {
            return Ok(Relaxed { steps, converged, motion_rate, max_speed });
        }
        before = now;
    }
}
