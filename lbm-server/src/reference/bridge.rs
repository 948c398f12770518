//! Exact pendular bridge between two equal spheres (Young-Laplace, axisymmetric, no gravity).
//!
//! Dimensionless with the sphere radius R and surface tension gamma: suction
//! u* = (u_a - u_w) R / gamma, profile rho(z) = y / R along the axis. The meniscus obeys
//! rho'' = (1 + rho'^2) / rho + u* (1 + rho'^2)^(3/2) (Lian et al. 1993; the form of YADE's
//! `examples/capillaryLaplaceYoung/solveLiqBridge.py`, Duriez 2017). It leaves the sphere at
//! the filling angle delta with slope -cot(delta + theta) and, for equal spheres, reaches the
//! neck (rho' = 0) on the mid-plane. The force on either sphere is constant along the profile:
//! F / (2 pi gamma R) = sin(delta) sin(delta + theta) + u* sin(delta)^2 / 2 (contact line) =
//! rho_neck + u* rho_neck^2 / 2 (gorge); the two agree to the integration error, which the
//! tests use as a check. Written for this project; YADE's script served as the cross-check.

use std::f64::consts::PI;

/// A bridge in dimensionless form (lengths / R, volume / R^3, force / (2 pi gamma R)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bridge {
    pub theta_deg: f64,
    pub u_star: f64,
    pub delta_deg: f64,
    /// Surface-to-surface gap / R.
    pub gap: f64,
    pub volume: f64,
    pub force: f64,
    /// Neck radius / R.
    pub neck: f64,
}

/// Longest half profile searched (/ R): a bridge this long spans a gap of about 2 R more
/// than any rupture distance of a pendular bridge (Lian: (1 + theta / 2) V^(1/3) < 1.3 R
/// for V < 0.5 R^3), so a profile not at its neck by then has none.
const MAX_HALF_LENGTH: f64 = 3.0;

/// Profile from the contact line on the left sphere to the neck, RK4 in z with step dz.
/// Returns (half length in z, integral of rho^2 dz, neck radius), or None if the profile does
/// not reach a neck (no bridge for these parameters).
fn half_profile(theta: f64, u_star: f64, delta: f64, dz: f64) -> Option<(f64, f64, f64)> {
    let mut rho = delta.sin();
    let mut rp = -1.0 / (delta + theta).tan();
    if delta + theta >= PI / 2.0 {
        // The meniscus leaves the sphere going outwards or vertically: no neck on this side
        // of the mid-plane for a pendular bridge between equal spheres.
        return None;
    }
    let f = |rho: f64, rp: f64| {
        let q = 1.0 + rp * rp;
        q / rho + u_star * q * q.sqrt()
    };
    let (mut z, mut vol) = (0.0, 0.0);
    for _ in 0..2_000_000 {
        if rp >= 0.0 {
            return Some((z, vol, rho));
        }
        if z > MAX_HALF_LENGTH {
            return None;
        }
        let (k1r, k1p) = (rp, f(rho, rp));
        let (k2r, k2p) = (rp + 0.5 * dz * k1p, f(rho + 0.5 * dz * k1r, rp + 0.5 * dz * k1p));
        let (k3r, k3p) = (rp + 0.5 * dz * k2p, f(rho + 0.5 * dz * k2r, rp + 0.5 * dz * k2p));
        let (k4r, k4p) = (rp + dz * k3p, f(rho + dz * k3r, rp + dz * k3p));
        let nr = rho + dz / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
        let np = rp + dz / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p);
        if nr <= 0.0 {
            return None;
        }
        if np >= 0.0 {
            // Interpolate the neck position linearly in the slope.
            let t = -rp / (np - rp);
            vol += dz * t * (rho * rho);
            return Some((z + t * dz, vol, rho + t * (nr - rho)));
        }
        vol += 0.5 * dz * (rho * rho + nr * nr);
        rho = nr;
        rp = np;
        z += dz;
    }
    None
}

/// The bridge for a given contact angle, dimensionless suction and filling angle.
pub fn from_suction(theta_deg: f64, u_star: f64, delta_deg: f64) -> Option<Bridge> {
    let (th, d) = (theta_deg.to_radians(), delta_deg.to_radians());
    // The half bridge is about (1 - cos delta) long: a thousand steps over it.
    let (zh, int_rho2, neck) = half_profile(th, u_star, d, (1e-3 * (1.0 - d.cos())).clamp(1e-6, 1e-4))?;
    let cap = PI / 3.0 * (1.0 - d.cos()).powi(2) * (2.0 + d.cos());
    let gap = 2.0 * (zh - (1.0 - d.cos()));
    let volume = 2.0 * (PI * int_rho2 - cap);
    let force = d.sin() * (d + th).sin() + 0.5 * u_star * d.sin().powi(2);
    Some(Bridge { theta_deg, u_star, delta_deg, gap, volume, force, neck })
}

/// Bisection for a root of g in [a, b] (g(a), g(b) of opposite signs).
fn bisect(mut a: f64, mut b: f64, g: &impl Fn(f64) -> Option<f64>) -> Option<f64> {
    let (mut ga, gb) = (g(a)?, g(b)?);
    if ga * gb > 0.0 {
        return None;
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        let gm = g(m)?;
        if (gm > 0.0) == (ga > 0.0) {
            a = m;
            ga = gm;
        } else {
            b = m;
        }
        if (b - a).abs() < 1e-10 {
            break;
        }
    }
    Some(0.5 * (a + b))
}

/// First root of g along the increasing sample points xs: scan for a sign change between
/// two points where g is defined, then bisect there.
fn first_root(xs: &[f64], g: impl Fn(f64) -> Option<f64>) -> Option<f64> {
    let mut prev: Option<(f64, f64)> = None;
    for &x in xs {
        match (prev, g(x)) {
            (Some((xa, ga)), Some(gx)) if ga * gx <= 0.0 => return bisect(xa, x, &g),
            (_, Some(gx)) => prev = Some((x, gx)),
            (_, None) => prev = None,
        }
    }
    None
}

/// The bridge of given gap and volume, or None past rupture. For a filling angle, the first
/// suction (from low to high) that gives the gap is the physical branch; an outer search
/// then finds the filling angle that gives the volume.
pub fn from_gap_volume(theta_deg: f64, gap: f64, volume: f64) -> Option<Bridge> {
    let mut us: Vec<f64> = (0..20).map(|k| -2.0 + 0.1 * k as f64).collect();
    us.extend((0..=120).map(|k| 10f64.powf(-2.0 + 6.0 * k as f64 / 120.0)));
    let for_delta = |delta: f64| -> Option<Bridge> {
        let u = first_root(&us, |u| from_suction(theta_deg, u, delta).map(|b| b.gap - gap))?;
        from_suction(theta_deg, u, delta)
    };
    let top = (89.0 - theta_deg).min(70.0);
    // The volume grows monotonically with delta on the physical branch: a coarse scan (about
    // 2 deg) finds the root in most cases, the fine one where the branch is narrow (near
    // rupture).
    let scan = |n: usize| -> Vec<f64> { (0..=n).map(|k| 0.5 + (top - 0.5) * k as f64 / n as f64).collect() };
    let g = |d: f64| for_delta(d).map(|b| b.volume - volume);
    let delta = first_root(&scan(35), g).or_else(|| first_root(&scan(140), g))?;
    for_delta(delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_line_and_gorge_forces_agree() {
        // The first integral of Young-Laplace: the force is the same at the contact line and
        // at the neck; a wrong ODE, slope or sign breaks it at O(1).
        for (th, u, d) in [(25.0, 5.0, 20.0), (0.0, 2.0, 30.0), (40.0, 20.0, 10.0), (25.0, 0.0, 25.0)] {
            let b = from_suction(th, u, d).expect("bridge");
            let gorge = b.neck + 0.5 * u * b.neck * b.neck;
            assert!((gorge - b.force).abs() < 1e-4 * b.force, "{b:?}: gorge {gorge}");
            assert!(b.volume > 0.0 && b.neck > 0.0);
        }
    }

    #[test]
    fn inverse_recovers_the_forward_solution() {
        let b = from_suction(25.0, 8.0, 18.0).expect("bridge");
        let c = from_gap_volume(25.0, b.gap, b.volume).expect("inverse");
        assert!((c.u_star - 8.0).abs() < 1e-3 && (c.delta_deg - 18.0).abs() < 1e-4, "{c:?}");
    }

    #[test]
    fn matches_yades_solver() {
        // Independent solver: YADE 2023.02a examples/capillaryLaplaceYoung/solveLiqBridge.py
        // (Lian's finite-difference scheme, dz = 1e-5), run by
        // scripts/young_laplace_reference.py; its output for these inputs (gap, volume, force):
        let yade = [
            ((25.0, 8.0, 18.0), (0.033623, 0.019694, 0.592715)),
            ((25.0, 5.0, 20.0), (0.058885, 0.033897, 0.534289)),
            ((0.0, 2.0, 30.0), (0.153741, 0.112587, 0.500000)),
            ((40.0, 20.0, 10.0), (0.019966, 0.002987, 0.434559)),
        ];
        for ((th, u, d), (gap, vol, force)) in yade {
            let b = from_suction(th, u, d).expect("bridge");
            assert!((b.gap - gap).abs() < 2e-4, "{b:?} vs gap {gap}");
            assert!((b.volume / vol - 1.0).abs() < 2e-3, "{b:?} vs volume {vol}");
            assert!((b.force / force - 1.0).abs() < 1e-4, "{b:?} vs force {force}");
        }
    }
}
