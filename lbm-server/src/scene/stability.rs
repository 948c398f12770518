//! What `check` can tell about a scene's stability before it runs (docs/validation.md,
//! "Stability map"):
//!
//! - surface tension: the largest sigma_lu a static drop carries at the scene's relaxation
//!   times, from the measured map of `lbm-server bench --stability` (`SIGMA_MAP`);
//! - body forces: the speed they drive the fluid to by the end of the run, an upper bound
//!   from the box alone (free acceleration, a slit flow between walls, or a fall over the
//!   box height), against the Mach guard that would otherwise stop the run.
//!
//! Both refuse with the key, the value and the limit.

use super::error::SceneError;
use super::geometry::Geometry;
use crate::lattice::mach;
use crate::physics::params::LatticeParams;
use crate::units::Units;

/// The stability map at density ratio 1000, W = 4, M = 0.05, D3Q19 + D3Q7, TRT and the
/// inverse-tau blend (the scenes' defaults): for each nu_air / nu_water ratio, (tau_water,
/// largest stable sigma_lu) over 2000 steps of a static drop of R = 8. Measured with
/// `lbm-server --threads 2 bench --backend cpu --stability` on 2026-12-21 (docs/validation.md,
/// "Stability map"). A value of 0.1 means stable up to the scenes' hard bound. Below
/// tau_water 0.505 the limit is held at its 0.505 value.
pub const SIGMA_MAP: &[(f64, &[(f64, f64)])] = &[
    (
        0.375,
        &[
            (0.505, 8.354e-03),
            (0.51, 1.382e-02),
            (0.52, 2.458e-02),
            (0.55, 4.217e-02),
            (0.6, 7.234e-02),
            (0.7, 8.977e-02),
            (0.8, 1.000e-01),
            (1.0, 1.000e-01),
            (1.5, 1.000e-01),
        ],
    ),
    (
        1.0,
        &[
            (0.505, 1.114e-02),
            (0.51, 1.911e-02),
            (0.52, 3.398e-02),
            (0.55, 6.732e-02),
            (0.6, 8.058e-02),
            (0.7, 1.000e-01),
            (0.8, 1.000e-01),
            (1.0, 1.000e-01),
            (1.5, 8.660e-02),
        ],
    ),
    (
        15.0,
        &[
            (0.505, 4.532e-02),
            (0.51, 6.732e-02),
            (0.52, 8.977e-02),
            (0.55, 1.000e-01),
            (0.6, 1.000e-01),
            (0.7, 1.000e-01),
            (0.8, 9.306e-02),
            (1.0, 7.774e-02),
            (1.5, 5.425e-02),
        ],
    ),
];

/// The fraction of the measured limit a scene may use: the map is a static drop; moving
/// grains, shifts and contact lines stir the interface more.
pub const SIGMA_MARGIN: f64 = 0.5;

/// The largest sigma_lu the map allows at (tau_water, tau_air), interpolated linearly in
/// log(tau - 1/2) and log(sigma) between measured points and held at the edges; None where
/// the map says nothing (no map, or a viscosity ratio outside it).
pub fn sigma_limit(tau_water: f64, tau_air: f64) -> Option<f64> {
    let ratio = ((tau_air - 0.5) / (tau_water - 0.5)).ln();
    let rows: Vec<(f64, f64)> =
        SIGMA_MAP.iter().filter_map(|(r, row)| interpolate(row, (tau_water - 0.5).ln()).map(|s| (r.ln(), s))).collect();
    let (lo, hi) = (rows.first()?.0, rows.last()?.0);
    // Outside the measured viscosity ratios (beyond a factor 2) the map does not speak.
    if ratio < lo - 2f64.ln() || ratio > hi + 2f64.ln() {
        return None;
    }
    interpolate_log(&rows, ratio)
}

/// Linear interpolation in x of ln(sigma), held at the ends; points (tau_water, sigma).
fn interpolate(row: &[(f64, f64)], x: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = row.iter().map(|&(t, s)| ((t - 0.5).ln(), s)).collect();
    interpolate_log(&pts, x)
}

/// Linear interpolation of ln(y) at x over points (x, y) sorted by x, held at the ends.
fn interpolate_log(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (pts.first()?, pts.last()?);
    if x <= first.0 {
        return Some(first.1);
    }
    if x >= last.0 {
        return Some(last.1);
    }
    let w = pts.windows(2).find(|w| w[0].0 <= x && x <= w[1].0)?;
    let t = (x - w[0].0) / (w[1].0 - w[0].0);
    Some((w[0].1.ln() + t * (w[1].1.ln() - w[0].1.ln())).exp())
}

/// Refuse a surface tension above `SIGMA_MARGIN` of the map's limit at the scene's taus.
/// The map is measured at density ratio 1000, the hardest case the scenes allow.
pub fn surface_tension(p: &LatticeParams) -> Result<(), SceneError> {
    let Some(limit) = sigma_limit(p.tau_l, p.tau_g) else { return Ok(()) };
    let allowed = SIGMA_MARGIN * limit;
    if p.sigma > allowed {
        return Err(SceneError::range(
            "fluid.surface_tension_n_m",
            "derived sigma_lu = gamma dt^2 / (rho_water dx^3)",
            format!("{:.3e}", p.sigma),
            &format!(
                "[0, {allowed:.3e}] at tau_water {:.4} and tau_air {:.4} (half the largest a static drop carries there: \
                 lbm-server bench --stability)",
                p.tau_l, p.tau_g
            ),
            "sigma_lu grows as dt^2: lower numerics.tau_water (or dt_s), reduce domain.dx_m or raise the viscosities (scaled)",
        ));
    }
    Ok(())
}

/// An upper bound on the speed (lu/step) that the accelerations (`p.accel`, per unit mass) and
/// force densities (`p.force_density`, per unit volume) give the fluid within `steps`: per axis, a
/// fall over the box height when walls close that axis, else free acceleration, capped by a
/// slit flow a H^2 / (8 nu) when walls or grains confine the cross-section (H: the smallest
/// perpendicular extent). Each phase is taken at its own density and viscosity.
pub fn driven_speed(p: &LatticeParams, geo: &Geometry, steps: u64, grains: bool) -> f64 {
    let walls = |a: usize| geo.materials[a][0].is_some();
    let len = |a: usize| geo.fluid_nodes[a] as f64;
    let t = steps as f64;
    // (density, kinematic viscosity) of each phase.
    let phases = [(p.rho_l, (p.tau_l - 0.5) / 3.0), (p.rho_g, (p.tau_g - 0.5) / 3.0)];
    let mut u2 = 0.0;
    for a in 0..3 {
        let mut u: f64 = 0.0;
        for &(rho, nu) in &phases {
            let acc = (p.accel[a] + p.force_density[a] / rho).abs();
            if acc == 0.0 {
                continue;
            }
            let along = if walls(a) {
                (acc * t).min((2.0 * acc * len(a)).sqrt())
            } else {
                // The narrowest confined cross-section (infinite when nothing confines it).
                let h = (0..3).filter(|&b| b != a && (walls(b) || grains)).map(len).fold(f64::INFINITY, f64::min);
                acc * t.min(h * h / (8.0 * nu))
            };
            u = u.max(along);
        }
        u2 += u * u;
    }
    u2.sqrt()
}

/// Refuse body forces that would drive the fluid past the Mach guard within the run.
pub fn body_forces(p: &LatticeParams, geo: &Geometry, units: &Units, steps: u64, max_mach: f64, grains: bool) -> Result<(), SceneError> {
    // The same comparison as the run's Mach guard (run::check_guards).
    let u = driven_speed(p, geo, steps, grains);
    if mach(u) <= max_mach {
        return Ok(());
    }
    // The largest factor on both forces that keeps the bound under the guard (the bound is
    // monotone in the factor).
    let scaled = |k: f64| LatticeParams { accel: p.accel.map(|v| k * v), force_density: p.force_density.map(|v| k * v), ..p.clone() };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mach(driven_speed(&scaled(mid), geo, steps, grains)) <= max_mach {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (key, value) = if p.accel.iter().any(|&v| v != 0.0) {
        ("body_force.acceleration_m_s2", p.accel.map(|v| units.acceleration_m_s2(v)))
    } else {
        ("body_force.force_density_n_m3", p.force_density.map(|v| units.force_density_n_m3(v)))
    };
    let fmt = |v: [f64; 3]| format!("[{:.3e}, {:.3e}, {:.3e}]", v[0], v[1], v[2]);
    Err(SceneError::range(
        key,
        "value",
        fmt(value),
        &format!("up to {lo:.3} times it for {steps} steps"),
        &format!(
            "the body forces would drive the fluid to about {:.3e} m/s (Mach {:.2}) by the end of the run, above guards.max_mach \
             = {max_mach}, so the guard would stop it; weaken them, run fewer steps, or confine the flow (walls, grains)",
            units.velocity_m_s(u),
            mach(u)
        ),
    ))
}
