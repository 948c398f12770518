//! Evaporation and condensation over time: a shift of any size applied as sub-shifts of
//! the map in physics::shift (paper eqs. 8-9).
//!
//! How a shift is applied. One jump of a whole lattice unit is a large, sudden change of the
//! density next to the interface (the first-order map at |dxi| = W/4 turns phi into phi^2
//! on evaporation), and at a water/air density ratio of 1000 it throws the air beside the
//! interface to Mach ~1 within a step, on the f64 reference as on the GPU. So a shift of
//! dxi is applied as sub-shifts of at most `SUB_SHIFT_LU` (0.1 lu) each, `SUB_SHIFT_STEPS`
//! (10) LBM steps apart: the flow stays below Mach 2e-3 (docs/hysteresis.md), and the sum
//! of small first-order shifts is the translation of the profile itself (the water taken by
//! a 1 lu evaporation of a drop of radius 10 is within 2 % of the shell's volume, where one
//! jump takes 7 % more). The total dxi per step of the saturation path is free; every
//! single sub-shift obeys physics::shift::check.

/// Largest single sub-shift (lu).
pub const SUB_SHIFT_LU: f64 = 0.1;
/// LBM steps between two sub-shifts.
pub const SUB_SHIFT_STEPS: u64 = 10;

/// A shift still to apply (lu, positive for condensation), as sub-shifts of at most
/// `SUB_SHIFT_LU`, the next one due at LBM step `next_step`, then every `SUB_SHIFT_STEPS`.
/// Both drivers use it: `shift` below, and a coupled session, which spreads the sub-shifts
/// over the DEM's intervals (server::session).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pending {
    pub left: f64,
    pub next_step: u64,
}

impl Pending {
    /// Add a shift of `dxi` to what is left.
    pub fn add(&mut self, dxi: f64) {
        self.left += dxi;
    }

    /// The sub-shift due at `step`, if any; the one after it is then due `SUB_SHIFT_STEPS`
    /// later.
    pub fn take(&mut self, step: u64) -> Option<f64> {
        if self.left == 0.0 || step < self.next_step {
            return None;
        }
        let d = self.left.clamp(-SUB_SHIFT_LU, SUB_SHIFT_LU);
        self.left -= d;
        if self.left.abs() < 1e-9 {
            self.left = 0.0;
        }
        self.next_step = step + SUB_SHIFT_STEPS;
        Some(d)
    }

    /// Steps from `step` to the next sub-shift (at least 1); None when nothing is left.
    pub fn steps_to_next(&self, step: u64) -> Option<u64> {
        (self.left != 0.0).then(|| self.next_step.saturating_sub(step).max(1))
    }
}
