//! Evaporation and condensation by shifting the interface (paper eqs. 8-9).
//!
//! At equilibrium phi(xi) = 1/2 + 1/2 tanh(2 xi / W) (eq. 3), so moving the profile by dxi
//! along its normal changes phi by d phi = (4/W) phi (1 - phi) dxi (eq. 8). Adding it
//! (condensation, eq. 9b) or taking it away (evaporation, eq. 9a) at every node moves every
//! interface of the sample by dxi at once; the water added is dxi times the interface area,
//! since the integral of (4/W) phi (1 - phi) = |grad phi| across an interface is one.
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
//! single sub-shift obeys the bound below.
//!
//! Sign: dxi > 0 condenses (the interface moves into the air), dxi < 0 evaporates.
//! phi + (4/W) phi (1 - phi) dxi stays in [0, 1] for every phi in [0, 1] exactly when
//! |dxi| <= W/4 (the map's slope at phi = 1 or 0 is 1 - 4|dxi|/W); the paper's finding that
//! dxi > 1 pushes phi past 1 for W = 4 is this bound. Larger shifts are refused.

use crate::solver::Solver;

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

/// Shift by `dxi` (any size) in sub-shifts, advancing `SUB_SHIFT_STEPS` after each; returns
/// the water added (lu^3). The driver of standalone runs and tests.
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

/// The largest |dxi| (lattice units) that keeps phi in [0, 1] for interface width `width`.
pub fn max_shift(width: f64) -> f64 {
    width / 4.0
}

/// Refuse a single shift that is not finite, is zero, or exceeds `max_shift`.
pub fn check(dxi: f64, width: f64) -> anyhow::Result<()> {
    anyhow::ensure!(dxi.is_finite() && dxi != 0.0, "interface shift dxi = {dxi} lu: must be a finite, non-zero number of lattice units");
    anyhow::ensure!(
        dxi.abs() <= max_shift(width) * (1.0 + 1e-12),
        "interface shift |dxi| = {} lu exceeds W/4 = {} lu (interface width W = {width} lu): it would push phi out of [0, 1] (paper eqs. 8-9); shift several times by at most W/4 (process::shift::shift does)",
        dxi.abs(),
        max_shift(width)
    );
    Ok(())
}

/// The change of phi at a node holding `phi` (clamped to [0, 1] first: numerical
/// overshoots carry no interface).
pub fn increment(phi: f64, dxi: f64, width: f64) -> f64 {
    let p = phi.clamp(0.0, 1.0);
    4.0 / width * p * (1.0 - p) * dxi
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shifted equilibrium profile is the profile moved by dxi to first order, and the
    /// map keeps phi in [0, 1] up to |dxi| = W/4, not beyond (the paper's observation for
    /// W = 4, dxi > 1).
    #[test]
    fn shift_moves_the_profile_and_stays_in_range() {
        let w = 4.0;
        let eq = |xi: f64| 0.5 + 0.5 * (2.0 * xi / w).tanh();
        for &dxi in &[0.1, -0.1] {
            for k in -40..=40 {
                let xi = k as f64 * 0.25;
                let shifted = eq(xi) + increment(eq(xi), dxi, w);
                // moved profile eq(xi + dxi); second-order error (dxi^2/2) |phi''| <= 0.0039
                assert!((shifted - eq(xi + dxi)).abs() < 0.004 * (dxi / 0.1f64).powi(2), "xi {xi} dxi {dxi}");
            }
        }
        for &dxi in &[1.0, -1.0, 0.5] {
            check(dxi, w).unwrap();
            for k in 0..=1000 {
                let p = k as f64 / 1000.0;
                let q = p + increment(p, dxi, w);
                assert!((-1e-15..=1.0 + 1e-15).contains(&q), "phi {p} -> {q} at dxi {dxi}");
            }
        }
        // beyond W/4 some phi leaves [0, 1], and the shift is refused
        let q = 0.95 + increment(0.95, 1.2, w);
        assert!(q > 1.0);
        assert!(check(1.2, w).is_err() && check(0.0, w).is_err() && check(f64::NAN, w).is_err());
    }
}
