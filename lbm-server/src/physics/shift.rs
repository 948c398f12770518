//! The interface shift of evaporation and condensation (paper eqs. 8-9): the change of phi
//! at a node, and the largest single shift.
//!
//! At equilibrium phi(xi) = 1/2 + 1/2 tanh(2 xi / W) (eq. 3), so moving the profile by dxi
//! along its normal changes phi by d phi = (4/W) phi (1 - phi) dxi (eq. 8). Adding it
//! (condensation, eq. 9b) or taking it away (evaporation, eq. 9a) at every node moves every
//! interface of the sample by dxi at once; the water added is dxi times the interface area,
//! since the integral of (4/W) phi (1 - phi) = |grad phi| across an interface is one.
//!
//! Sign: dxi > 0 condenses (the interface moves into the air), dxi < 0 evaporates.
//! phi + (4/W) phi (1 - phi) dxi stays in [0, 1] for every phi in [0, 1] exactly when
//! |dxi| <= W/4 (the map's slope at phi = 1 or 0 is 1 - 4|dxi|/W); the paper's finding that
//! dxi > 1 pushes phi past 1 for W = 4 is this bound. Larger shifts are refused. How a
//! shift is spread over time is the drivers' business (process::shift).

/// The largest |dxi| (lattice units) that keeps phi in [0, 1] for interface width `width`.
pub fn max_shift(width: f64) -> f64 {
    width / 4.0
}

/// Refuse a single shift that is not finite, is zero, or exceeds `max_shift`.
pub fn check(dxi: f64, width: f64) -> anyhow::Result<()> {
    anyhow::ensure!(dxi.is_finite() && dxi != 0.0, "interface shift dxi = {dxi} lu: must be a finite, non-zero number of lattice units");
    anyhow::ensure!(
        dxi.abs() <= max_shift(width) * (1.0 + 1e-12),
        "interface shift |dxi| = {} lu exceeds W/4 = {} lu (interface width W = {width} lu): it would push phi out of [0, 1] (paper eqs. 8-9); shift several times by at most W/4 (process::shift::Pending does)",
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
            check(dxi, w).expect("check");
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
