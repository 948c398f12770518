//! `lbm-server bench --stability`: how much surface tension the scheme carries at each pair
//! of relaxation times, measured. A static water drop (R = 8, W = 4, M = 0.05, density ratio
//! 1000, D3Q19 + D3Q7, TRT and the inverse-tau viscosity blend: the scenes' defaults) in a
//! periodic 32^3 box of air runs `steps` steps; it counts as stable while every node stays
//! finite and below Mach 0.3. For each (tau_water, tau_air) the largest stable sigma_lu is
//! found by bisection in log sigma between 1e-5 and 0.1 (the scenes' hard bound), to 5 %.
//!
//! The drop is the gentlest two-phase state there is: what it cannot carry, no scene can
//! (scene::validate::surface_tension uses the table; docs/validation.md has it).

use crate::backend::{make_solver, Backend};
use crate::grid::{profile, Dims, Setup};
use crate::lattice::mach;
use crate::physics::params::{Collision, LatticeParams, ViscosityBlend};
use crate::scene::validate::SIGMA_LU_MAX;
use serde::Serialize;

/// One point of the map.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityRow {
    pub tau_water: f64,
    pub tau_air: f64,
    /// Largest sigma_lu found stable, and the smallest found unstable (None: stable up to
    /// the scenes' bound of 0.1).
    pub sigma_stable: f64,
    pub sigma_unstable: Option<f64>,
    pub steps: u64,
    pub runs: usize,
    pub seconds: f64,
}

const N: usize = 32;
const RADIUS: f64 = 8.0;
const WIDTH: f64 = 4.0;
const MACH_LIMIT: f64 = 0.3;

/// Whether the drop with surface tension `sigma` stays finite and below Mach 0.3 for `steps`.
pub fn stays_stable(tau_water: f64, tau_air: f64, sigma: f64, steps: u64, backend: Backend) -> anyhow::Result<bool> {
    let dims = Dims::new(N, N, N);
    let params = LatticeParams {
        collision: Collision::Trt,
        blend: ViscosityBlend::InverseTau,
        tau_l: tau_water,
        tau_g: tau_air,
        sigma,
        ..LatticeParams::reference()
    };
    let c = N as f64 / 2.0;
    let phi = (0..dims.count())
        .map(|k| {
            let [x, y, z] = dims.coords(k);
            let d = ((x as f64 - c).powi(2) + (y as f64 - c).powi(2) + (z as f64 - c).powi(2)).sqrt();
            profile(RADIUS - d, WIDTH)
        })
        .collect();
    let mut s = make_solver(&Setup::new(dims, params, phi), backend)?;
    // Look every 50 steps: a blow-up grows by orders of magnitude within a few steps.
    let mut done = 0;
    while done < steps {
        let n = 50.min(steps - done);
        s.advance(n)?;
        done += n;
        let d = s.diagnostics()?;
        if d.nonfinite > 0 || d.max_speed.is_nan() || mach(d.max_speed) >= MACH_LIMIT {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The largest stable sigma_lu at (tau_water, tau_air), by bisection in log sigma.
pub fn sigma_limit(tau_water: f64, tau_air: f64, steps: u64, backend: Backend) -> anyhow::Result<StabilityRow> {
    let t = std::time::Instant::now();
    let (mut lo, mut hi) = (1e-5f64, SIGMA_LU_MAX);
    let mut runs = 1;
    let unstable = if stays_stable(tau_water, tau_air, hi, steps, backend)? {
        None
    } else {
        anyhow::ensure!(stays_stable(tau_water, tau_air, lo, steps, backend)?, "--stability: even sigma_lu = {lo} is unstable");
        runs += 1;
        while hi / lo > 1.05 {
            let mid = (lo * hi).sqrt();
            runs += 1;
            if stays_stable(tau_water, tau_air, mid, steps, backend)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(hi)
    };
    let stable = if unstable.is_none() { hi } else { lo };
    Ok(StabilityRow { tau_water, tau_air, sigma_stable: stable, sigma_unstable: unstable, steps, runs, seconds: t.elapsed().as_secs_f64() })
}

/// The map over `taus_water` and the air-to-water kinematic viscosity ratios `ratios`
/// (tau_air - 1/2 = ratio (tau_water - 1/2), as a scene derives it from one dt).
pub fn map(taus_water: &[f64], ratios: &[f64], steps: u64, backend: Backend) -> anyhow::Result<Vec<StabilityRow>> {
    let mut rows = Vec::new();
    for &r in ratios {
        for &tw in taus_water {
            let ta = 0.5 + r * (tw - 0.5);
            let row = sigma_limit(tw, ta, steps, backend)?;
            eprintln!(
                "stability: tau_water {tw} tau_air {ta:.4}: sigma_lu <= {:.3e} ({} runs, {:.1} s)",
                row.sigma_stable, row.runs, row.seconds
            );
            rows.push(row);
        }
    }
    Ok(rows)
}

pub fn format_table(rows: &[StabilityRow]) -> String {
    let mut s =
        String::from("| tau_water | tau_air | largest stable sigma_lu | smallest unstable | runs | s |\n|---|---|---|---|---|---|\n");
    for r in rows {
        let un = r.sigma_unstable.map_or(format!("> {SIGMA_LU_MAX}"), |v| format!("{v:.3e}"));
        s.push_str(&format!("| {} | {:.4} | {:.3e} | {un} | {} | {:.1} |\n", r.tau_water, r.tau_air, r.sigma_stable, r.runs, r.seconds));
    }
    s
}
