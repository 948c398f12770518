//! Drivers of the shift tests on a solver with fixed grains: an interface shift of any size
//! in sub-shifts, and relaxation to rest with the measures of process::relax (a coupled run
//! applies both through the server: session.rs and scripts/hysteresis_run.py).

use lbm_server::process::relax::interface_motion;
use lbm_server::process::shift::{Pending, SUB_SHIFT_STEPS};
use lbm_server::solver::Solver;

/// Shift by `dxi` (any size) in sub-shifts, advancing `SUB_SHIFT_STEPS` after each; returns
/// the water added (lu^3).
pub fn shift(solver: &mut dyn Solver, dxi: f64) -> anyhow::Result<f64> {
    anyhow::ensure!(dxi.is_finite(), "interface shift dxi = {dxi} lu is not finite");
    let mut pending = Pending { left: dxi, next_step: solver.step_count() };
    let mut added = 0.0;
    while let Some(d) = pending.take(solver.step_count()) {
        added += solver.shift_interface(d)?;
        solver.advance(SUB_SHIFT_STEPS)?;
    }
    Ok(added)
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

/// Advance `solver` until `c` holds.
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
