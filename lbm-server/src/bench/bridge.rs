//! The two-sphere pendular bridge: the validation case of the capillary force (paper eq. 7)
//! and the resolution benchmark (`lbm-server bench --bridge`).
//!
//! Two equal fixed spheres of radius R (lu) on the z axis of a periodic box, surface gap
//! `gap` R, joined by a water bridge of volume `volume` R^3 with contact angle theta, in
//! air at density ratio 1000. The bridge starts as a cylinder of water between the sphere
//! centres and relaxes; the axial force on each sphere is compared with the exact
//! Young-Laplace bridge of the same gap and (measured) volume (`reference::bridge`).
//! The box leaves 10 lu of air between the spheres and their periodic images sideways and
//! 10 lu between the second sphere and the first one's image along z, so no second bridge
//! forms.

use crate::backend::{make_solver, Backend};
use crate::grid::{profile, sharp_fraction, Dims, Setup};
use crate::particles::{paint, Sphere};
use crate::physics::params::{Collision, LatticeParams, ViscosityBlend};
use crate::reference::bridge::{from_gap_volume, Bridge};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

#[derive(Clone, Copy, Debug, Serialize)]
pub struct BridgeCase {
    /// Sphere radius (lu).
    pub radius: f64,
    pub theta_deg: f64,
    /// Surface-to-surface gap / R.
    pub gap: f64,
    /// Water volume / R^3 at the start.
    pub volume: f64,
    /// Interface width W (lu) and surface tension (lattice units).
    pub width: f64,
    pub sigma: f64,
    /// Air density (water = 1).
    pub rho_air: f64,
}

impl BridgeCase {
    pub fn new(radius: f64, theta_deg: f64, gap: f64, volume: f64) -> Self {
        BridgeCase { radius, theta_deg, gap, volume, width: 4.0, sigma: 0.005, rho_air: 0.001 }
    }

    pub fn params(&self) -> LatticeParams {
        LatticeParams {
            collision: Collision::Trt,
            blend: ViscosityBlend::InverseTau,
            rho_g: self.rho_air,
            width: self.width,
            sigma: self.sigma,
            contact_angles: vec![self.theta_deg.to_radians()],
            ..LatticeParams::reference()
        }
    }

    /// Sphere centres (node coordinates).
    pub fn centres(&self, dims: Dims) -> [[f64; 3]; 2] {
        let r = self.radius;
        let (cx, cy) = (dims.nx as f64 / 2.0 - 0.5 + 0.13, dims.ny as f64 / 2.0 - 0.5 + 0.07);
        let za = r + 4.0 + 0.21;
        [[cx, cy, za], [cx, cy, za + 2.0 * r + self.gap * r]]
    }

    pub fn dims(&self) -> Dims {
        let r = self.radius;
        let side = (2.0 * r + 10.0).ceil() as usize;
        let nz = (4.0 * r + self.gap * r + 14.0).ceil() as usize;
        Dims::new(side, side, nz)
    }

    /// The initial state: a water cylinder of radius a between the two centres, with a
    /// such that its volume outside the spheres (inside phi = 1/2) equals `volume` R^3.
    pub fn setup(&self) -> Setup {
        let dims = self.dims();
        let [ca, cb] = self.centres(dims);
        let r = self.radius;
        let spheres = [Sphere::new(ca, r, 0), Sphere::new(cb, r, 0)];
        let target = self.volume * r * r * r;
        let cyl = |a: f64, k: usize| {
            let [x, y, z] = dims.coords(k);
            let rho = ((x as f64 - ca[0]).powi(2) + (y as f64 - ca[1]).powi(2)).sqrt();
            let (zf, lo, hi) = (z as f64, ca[2], cb[2]);
            let along = (zf - lo).min(hi - zf);
            profile((a - rho).min(along), self.width)
        };
        let mut s = Setup::new(dims, self.params(), vec![0.0; dims.count()]);
        paint(&mut s, &spheres);
        let volume = |a: f64| (0..dims.count()).filter(|&k| !s.is_solid(k)).map(|k| sharp_fraction(cyl(a, k), self.width)).sum::<f64>();
        let (mut lo, mut hi) = (0.0, r);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if volume(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let a = 0.5 * (lo + hi);
        s.phi = (0..dims.count()).map(|k| cyl(a, k)).collect();
        s
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct BridgeResult {
    pub case: BridgeCase,
    pub nodes: usize,
    pub steps: u64,
    /// Axial force pulling the spheres together, dimensionless F / (2 pi gamma R): eq. 7,
    /// on sphere A and B (mean), and the Korteweg cross-check.
    pub force: f64,
    pub force_a: f64,
    pub force_b: f64,
    pub force_korteweg: f64,
    /// The momentum-exchange (pressure and viscous) part of `force`; the rest is the
    /// contact-line term.
    pub force_fluid: f64,
    /// Water volume / R^3 inside the phi = 1/2 surface (`grid::sharp_fraction`), the exact
    /// bridge's force for it (None past rupture) and the error of `force` against that.
    pub volume: f64,
    pub reference: Option<f64>,
    pub error: Option<f64>,
    /// The sum of phi / R^3 and the error against the exact bridge of that volume: what the
    /// table reported before; the sum also counts the diffuse profile's excess in the
    /// contact-line wedges, about as much again as the sharp volume at R = 8
    /// (docs/validation.md, section 7.1).
    pub volume_phi: f64,
    pub error_phi_volume: Option<f64>,
    /// Suction u* = (p_air - p_water) R / gamma from the bulk pressures, and the exact one.
    pub suction: f64,
    pub reference_suction: Option<f64>,
    /// Gorge-method force from the relaxed shape, (2 pi gamma y0 + pi y0^2 (p_w - p_a)) /
    /// (2 pi gamma R), with the neck radius y0 from the sharp water area of the mid-plane:
    /// it tells a wrong shape (contact angle) from a wrong force integration.
    pub force_gorge: f64,
    /// Neck radius / R, measured and exact.
    pub neck: f64,
    pub reference_neck: Option<f64>,
    /// Relative change of the force over the last check interval.
    pub change: f64,
    pub seconds: f64,
    pub mlups: f64,
}

/// Relax the bridge until the force changes by less than `tol` (relative) between checks
/// `every` steps apart, or `max_steps`.
/// With `log`, each check prints step, force and Korteweg force to stderr.
pub fn run(case: &BridgeCase, backend: Backend, every: u64, max_steps: u64, tol: f64, log: bool) -> anyhow::Result<BridgeResult> {
    let setup = case.setup();
    let mut s = make_solver(&setup, backend)?;
    let scale = 2.0 * PI * case.sigma * case.radius;
    let t = Instant::now();
    let mut prev = f64::NAN;
    let mut change = f64::INFINITY;
    let (mut fa, mut fb, mut fk, mut ff) = (0.0, 0.0, 0.0, 0.0);
    while s.step_count() < max_steps {
        s.advance(every)?;
        let loads = s.grain_loads()?;
        // Attraction: +z on A (the lower sphere), -z on B.
        fa = loads[0].force[2] / scale;
        fb = -loads[1].force[2] / scale;
        fk = 0.5 * (loads[0].force_korteweg[2] - loads[1].force_korteweg[2]) / scale;
        ff = 0.5 * (loads[0].force_fluid[2] - loads[1].force_fluid[2]) / scale;
        let f = 0.5 * (fa + fb);
        if log {
            eprintln!("  step {:>6}: F* {f:.4} (A {fa:.4}, B {fb:.4}), Korteweg {fk:.4}", s.step_count());
        }
        change = ((f - prev) / f).abs();
        prev = f;
        if change < tol {
            break;
        }
    }
    let seconds = t.elapsed().as_secs_f64();
    let d = s.diagnostics()?;
    if log {
        eprintln!("  {d:?}");
    }
    anyhow::ensure!(d.nonfinite == 0, "bridge R = {} went non-finite", case.radius);
    let (r, w) = (case.radius, case.width);
    let f = s.fields()?;
    let volume = f.phi.iter().map(|&p| sharp_fraction(p, w)).sum::<f64>() / r.powi(3);
    let volume_phi = d.water_volume / r.powi(3);
    let exact: Option<Bridge> = from_gap_volume(case.theta_deg, case.gap, volume);
    let exact_phi: Option<Bridge> = from_gap_volume(case.theta_deg, case.gap, volume_phi);
    let force = 0.5 * (fa + fb);
    let suction = (d.pressure_air - d.pressure_water) * r / case.sigma;
    // Neck: the water area of the mid-plane, interpolated between the two node planes.
    let dims = setup.dims;
    let [ca, cb] = case.centres(dims);
    let zm = 0.5 * (ca[2] + cb[2]);
    let (z0, t) = (zm.floor() as usize, zm - zm.floor());
    let mut area = 0.0;
    for y in 0..dims.ny {
        for x in 0..dims.nx {
            area += (1.0 - t) * sharp_fraction(f.phi[dims.index(x, y, z0)], w) + t * sharp_fraction(f.phi[dims.index(x, y, z0 + 1)], w);
        }
    }
    let neck = (area / PI).sqrt() / r;
    Ok(BridgeResult {
        case: *case,
        nodes: dims.count(),
        steps: s.step_count(),
        force,
        force_a: fa,
        force_b: fb,
        force_korteweg: fk,
        force_fluid: ff,
        volume,
        reference: exact.map(|b| b.force),
        error: exact.map(|b| force / b.force - 1.0),
        volume_phi,
        error_phi_volume: exact_phi.map(|b| force / b.force - 1.0),
        suction,
        reference_suction: exact.map(|b| b.u_star),
        force_gorge: neck + 0.5 * suction * neck * neck,
        neck,
        reference_neck: exact.map(|b| b.neck),
        change,
        seconds,
        mlups: dims.count() as f64 * s.step_count() as f64 / seconds / 1e6,
    })
}

/// The resolution table users choose dx from: the bridge of volume 0.4 R^3 at each radius,
/// contact angle and gap / R, relaxed to 0.25 % per 250 steps.
pub fn resolution_table(radii: &[f64], thetas: &[f64], gaps: &[f64], backend: Backend) -> anyhow::Result<Vec<BridgeResult>> {
    let mut rows = Vec::new();
    for &theta in thetas {
        for &gap in gaps {
            for &r in radii {
                let row = run(&BridgeCase::new(r, theta, gap, 0.4), backend, 250, 6000, 2.5e-3, false)?;
                eprintln!(
                    "bridge R {r} theta {theta} gap {gap}: F* {:.4}, error {:+.2} % ({} steps, {:.1} s)",
                    row.force,
                    100.0 * row.error.unwrap_or(f64::NAN),
                    row.steps,
                    row.seconds
                );
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

/// Cost of the force integration per grain: seconds per `grain_loads` call divided by the
/// grain count, on the relaxed R-bridge (two grains), averaged over `reps` calls.
pub fn load_cost_per_grain(radius: f64, backend: Backend, reps: u32) -> anyhow::Result<f64> {
    let case = BridgeCase::new(radius, 25.0, 0.25, 0.4);
    let mut s = make_solver(&case.setup(), backend)?;
    s.advance(10)?;
    s.grain_loads()?;
    let t = Instant::now();
    for _ in 0..reps {
        s.grain_loads()?;
    }
    Ok(t.elapsed().as_secs_f64() / reps as f64 / 2.0)
}

/// A table of `resolution_table` results.
pub fn format_table(rows: &[BridgeResult]) -> String {
    let pct = |e: Option<f64>| format!("{:>7.2}%", 100.0 * e.unwrap_or(f64::NAN));
    let mut s = format!(
        "{:>5} {:>5} {:>5} {:>9} {:>6} {:>7} {:>7} {:>7} {:>8} {:>7} {:>8} {:>6} {:>7} {:>7} {:>6} {:>7} {:>7}\n",
        "R/lu",
        "theta",
        "gap/R",
        "nodes",
        "steps",
        "V",
        "F*",
        "exact",
        "error",
        "V(sum)",
        "err(sum)",
        "neck",
        "neck ex",
        "Kortew.",
        "u*",
        "wall s",
        "MLUPS"
    );
    for r in rows {
        s += &format!(
            "{:>5} {:>5} {:>5} {:>9} {:>6} {:>7.4} {:>7.4} {:>7.4} {} {:>7.4} {} {:>6.3} {:>7.3} {:>7.4} {:>6.3} {:>7.1} {:>7.2}\n",
            r.case.radius,
            r.case.theta_deg,
            r.case.gap,
            r.nodes,
            r.steps,
            r.volume,
            r.force,
            r.reference.unwrap_or(f64::NAN),
            pct(r.error),
            r.volume_phi,
            pct(r.error_phi_volume),
            r.neck,
            r.reference_neck.unwrap_or(f64::NAN),
            r.force_korteweg,
            r.suction,
            r.seconds,
            r.mlups
        );
    }
    s
}
