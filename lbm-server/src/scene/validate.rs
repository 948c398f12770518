//! Checks on the raw inputs and the lattice numbers derived from them, all done before any
//! memory is allocated. Each failure names the key to change and the allowed range.

// `!(v > lo && v <= hi)` is deliberate throughout: it also rejects NaN, which TOML allows.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::error::SceneError;
use super::schema::{Face, SceneFile, Shape, DEFAULT_TAU_WATER, FACE_NAMES};
use crate::lattice::{Lattice, LatticeKind};

/// Stability limits of the scheme (PHYSICS.md: density ratio up to 1000 with tau_l ~ 0.8).
pub const TAU_MAX: f64 = 10.0;
pub const SIGMA_LU_MAX: f64 = 0.1;
pub const DENSITY_RATIO_MAX: f64 = 1000.0;
pub const WIDTH_MIN: f64 = 2.0;
/// GPU kernels index nodes with u32.
pub const NODES_MAX: u64 = u32::MAX as u64;

const TAU_RANGE: &str = "(0.5, 10]";

/// Fluid nodes per axis, after checking that size is a positive multiple of dx.
pub fn fluid_nodes(f: &SceneFile) -> Result<[usize; 3], SceneError> {
    let dx = f.domain.dx_m;
    if !(dx > 0.0 && dx.is_finite()) {
        return Err(SceneError::range("domain.dx_m", "value", dx, "(0, inf) m", ""));
    }
    let mut n = [0usize; 3];
    for a in 0..3 {
        let l = f.domain.size_m[a];
        let key = format!("domain.size_m[{a}]");
        if !(l > 0.0 && l.is_finite()) {
            return Err(SceneError::range(&key, "value", l, "(0, inf) m", ""));
        }
        let ratio = l / dx;
        let k = ratio.round();
        if k < 1.0 || (ratio - k).abs() > 1e-6 * ratio {
            return Err(SceneError::range(
                &key,
                "size / domain.dx_m",
                ratio,
                "a whole number of nodes (within 1e-6 relative)",
                "make every domain.size_m a multiple of domain.dx_m",
            ));
        }
        if k > NODES_MAX as f64 {
            return Err(SceneError::range(&key, "size / domain.dx_m", ratio, "[1, 4294967295]", "raise domain.dx_m"));
        }
        n[a] = k as usize;
    }
    Ok(n)
}

pub fn boundary(f: &SceneFile) -> Result<(), SceneError> {
    let kind = |face: &Face| match face {
        Face::Periodic => "periodic".to_string(),
        Face::Wall(_) => "a wall".to_string(),
    };
    for (a, (lo, hi)) in f.boundary.axes().into_iter().enumerate() {
        if matches!(lo, Face::Periodic) != matches!(hi, Face::Periodic) {
            return Err(SceneError::MixedBoundary {
                min: FACE_NAMES[a][0].into(),
                max: FACE_NAMES[a][1].into(),
                min_kind: kind(&lo),
                max_kind: kind(&hi),
            });
        }
        for (side, face) in [lo, hi].into_iter().enumerate() {
            if let Face::Wall(w) = face {
                let t = w.contact_angle_deg;
                if !(t > 0.0 && t < 180.0) {
                    let key = format!("boundary.{}.wall.contact_angle_deg", FACE_NAMES[a][side]);
                    return Err(SceneError::range(&key, "value", t, "(0, 180) degrees, exclusive", ""));
                }
            }
        }
    }
    Ok(())
}

pub fn fluids(f: &SceneFile) -> Result<f64, SceneError> {
    for (name, p) in [("water", &f.fluid.water), ("air", &f.fluid.air)] {
        if !(p.density_kg_m3 > 0.0 && p.density_kg_m3.is_finite()) {
            let key = format!("fluid.{name}.density_kg_m3");
            return Err(SceneError::range(&key, "value", p.density_kg_m3, "(0, inf) kg/m^3", ""));
        }
        if !(p.kinematic_viscosity_m2_s > 0.0 && p.kinematic_viscosity_m2_s.is_finite()) {
            let key = format!("fluid.{name}.kinematic_viscosity_m2_s");
            return Err(SceneError::range(&key, "value", p.kinematic_viscosity_m2_s, "(0, inf) m^2/s", ""));
        }
    }
    let g = f.fluid.surface_tension_n_m;
    if !(g >= 0.0 && g.is_finite()) {
        return Err(SceneError::range("fluid.surface_tension_n_m", "value", g, "[0, inf) N/m", ""));
    }
    let (rw, ra) = (f.fluid.water.density_kg_m3, f.fluid.air.density_kg_m3);
    let ratio = rw.max(ra) / rw.min(ra);
    if ratio > DENSITY_RATIO_MAX {
        return Err(SceneError::range(
            "fluid.air.density_kg_m3",
            "density ratio water/air",
            ratio,
            "[1, 1000]",
            "the scheme is unstable above 1000: raise fluid.air.density_kg_m3",
        ));
    }
    Ok(ratio)
}

pub fn numerics(f: &SceneFile) -> Result<f64, SceneError> {
    let n = &f.numerics;
    if n.lattice_g == LatticeKind::D3Q7 {
        return Err(SceneError::range(
            "numerics.lattice_g",
            "value",
            "\"D3Q7\"",
            "one of \"D3Q15\", \"D3Q19\", \"D3Q27\"",
            "D3Q7 is not isotropic enough for the Navier-Stokes distribution",
        ));
    }
    let w = n.interface_width_lu;
    if !(w >= WIDTH_MIN && w.is_finite()) {
        return Err(SceneError::range(
            "numerics.interface_width_lu",
            "value",
            w,
            "[2, inf) lattice units",
            "the interface needs at least 2 nodes (4-5 is typical)",
        ));
    }
    let m = n.mobility_lu;
    let cs2h = Lattice::new(n.lattice_h).cs2;
    if !(m > 0.0 && m.is_finite()) {
        return Err(SceneError::range("numerics.mobility_lu", "value", m, "(0, inf) lattice units (0.02-0.05 typical)", ""));
    }
    let tau_phi = 0.5 + m / cs2h;
    if tau_phi > TAU_MAX {
        return Err(SceneError::range(
            "numerics.mobility_lu",
            "derived tau_phi = 1/2 + M / cs2",
            tau_phi,
            TAU_RANGE,
            &format!("reduce numerics.mobility_lu below {}", (TAU_MAX - 0.5) * cs2h),
        ));
    }
    Ok(tau_phi)
}

/// The time step and the two relaxation times: (dt_s, tau_water, tau_air).
pub fn time_step(f: &SceneFile) -> Result<(f64, f64, f64), SceneError> {
    let dx = f.domain.dx_m;
    let nu_w = f.fluid.water.kinematic_viscosity_m2_s;
    let nu_a = f.fluid.air.kinematic_viscosity_m2_s;
    let (dt, tau_w) = match (f.numerics.tau_water, f.numerics.dt_s) {
        (Some(_), Some(_)) => return Err(SceneError::Exclusive { first: "numerics.tau_water".into(), second: "numerics.dt_s".into() }),
        (None, Some(dt)) => {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(SceneError::range("numerics.dt_s", "value", dt, "(0, inf) s", ""));
            }
            let tau = 0.5 + 3.0 * nu_w * dt / (dx * dx);
            if !(tau > 0.5 && tau <= TAU_MAX) {
                let hint = if tau > TAU_MAX {
                    "reduce numerics.dt_s, lower fluid.water.kinematic_viscosity_m2_s or raise domain.dx_m"
                } else {
                    "raise numerics.dt_s"
                };
                return Err(SceneError::range("numerics.dt_s", "derived tau_water", tau, TAU_RANGE, hint));
            }
            (dt, tau)
        }
        (tau, None) => {
            let tau = tau.unwrap_or(DEFAULT_TAU_WATER);
            if !(tau > 0.5 && tau <= TAU_MAX) {
                return Err(SceneError::range("numerics.tau_water", "value", tau, TAU_RANGE, "0.6-1.0 is typical"));
            }
            ((tau - 0.5) / 3.0 * dx * dx / nu_w, tau)
        }
    };
    let tau_a = 0.5 + 3.0 * nu_a * dt / (dx * dx);
    if !(tau_a > 0.5 && tau_a <= TAU_MAX) {
        let hint = if tau_a > TAU_MAX {
            "lower fluid.air.kinematic_viscosity_m2_s, lower numerics.tau_water (or dt_s) or raise domain.dx_m"
        } else {
            "raise fluid.air.kinematic_viscosity_m2_s or numerics.tau_water (or dt_s), or reduce domain.dx_m"
        };
        return Err(SceneError::range(
            "fluid.air.kinematic_viscosity_m2_s",
            "derived tau_air = 1/2 + 3 nu_air dt / dx^2",
            tau_a,
            TAU_RANGE,
            hint,
        ));
    }
    Ok((dt, tau_w, tau_a))
}

pub fn surface_tension_lu(sigma_lu: f64) -> Result<(), SceneError> {
    if sigma_lu > SIGMA_LU_MAX {
        return Err(SceneError::range(
            "fluid.surface_tension_n_m",
            "derived sigma_lu = gamma dt^2 / (rho_water dx^3)",
            sigma_lu,
            "[0, 0.1] (1e-3 to 1e-2 is safe)",
            "unstable: at fixed tau, sigma_lu ~ dx / nu^2, so reduce domain.dx_m, raise \
             fluid.water.kinematic_viscosity_m2_s (a scaled viscosity) or lower numerics.tau_water (or dt_s)",
        ));
    }
    Ok(())
}

pub fn output_and_guards(f: &SceneFile) -> Result<(), SceneError> {
    let o = &f.output;
    match (o.end_time_s, o.steps) {
        (Some(_), Some(_)) => return Err(SceneError::Exclusive { first: "output.end_time_s".into(), second: "output.steps".into() }),
        (None, None) => {
            return Err(SceneError::Missing {
                key: "output.steps".into(),
                hint: "give output.steps (time steps, >= 1) or output.end_time_s (s, > 0)".into(),
            })
        }
        (Some(t), None) if !(t > 0.0 && t.is_finite()) => return Err(SceneError::range("output.end_time_s", "value", t, "(0, inf) s", "")),
        (None, Some(0)) => return Err(SceneError::range("output.steps", "value", 0, "[1, inf)", "")),
        _ => {}
    }
    match (o.every_s, o.every_steps) {
        (Some(_), Some(_)) => return Err(SceneError::Exclusive { first: "output.every_s".into(), second: "output.every_steps".into() }),
        (Some(t), None) if !(t > 0.0 && t.is_finite()) => return Err(SceneError::range("output.every_s", "value", t, "(0, inf) s", "")),
        (None, Some(0)) => return Err(SceneError::range("output.every_steps", "value", 0, "[1, inf)", "")),
        _ => {}
    }
    let g = &f.guards;
    if !(g.max_mach > 0.0 && g.max_mach <= 1.0) {
        return Err(SceneError::range("guards.max_mach", "value", g.max_mach, "(0, 1] (0.1-0.3 typical)", ""));
    }
    if !(g.max_mass_drift > 0.0 && g.max_mass_drift.is_finite()) {
        return Err(SceneError::range("guards.max_mass_drift", "value", g.max_mass_drift, "(0, inf) relative", ""));
    }
    if g.check_every_steps == 0 {
        return Err(SceneError::range("guards.check_every_steps", "value", 0, "[1, inf) steps", ""));
    }
    for (name, v) in [("acceleration_m_s2", f.body_force.acceleration_m_s2), ("force_density_n_m3", f.body_force.force_density_n_m3)] {
        if let Some(a) = (0..3).find(|&a| !v[a].is_finite()) {
            let key = format!("body_force.{name}[{a}]");
            return Err(SceneError::range(&key, "value", v[a], "a finite number", ""));
        }
    }
    Ok(())
}

/// Each shape must lie (at least partly) inside the fluid extent [0, size_m].
pub fn shapes(f: &SceneFile) -> Result<(), SceneError> {
    let size = f.domain.size_m;
    let inside = |v: f64, a: usize| (0.0..=size[a]).contains(&v);
    let extent = format!("[0, {}] x [0, {}] x [0, {}] m", size[0], size[1], size[2]);
    for (i, s) in f.water.iter().enumerate() {
        let key = format!("water[{i}]");
        match s {
            Shape::Sphere { centre_m, radius_m, .. } => {
                if !(*radius_m > 0.0 && radius_m.is_finite()) {
                    return Err(SceneError::range(&format!("{key}.radius_m"), "value", radius_m, "(0, inf) m", ""));
                }
                if !(0..3).all(|a| inside(centre_m[a], a)) {
                    return Err(SceneError::ShapeOutside {
                        key: format!("{key}.centre_m"),
                        detail: format!("centre {centre_m:?} m lies outside the fluid domain {extent}"),
                    });
                }
            }
            Shape::Box { min_m, max_m, .. } => {
                for a in 0..3 {
                    if !(min_m[a] < max_m[a]) {
                        return Err(SceneError::ShapeOutside {
                            key: format!("{key}.min_m"),
                            detail: format!("min_m[{a}] = {} must be below max_m[{a}] = {}", min_m[a], max_m[a]),
                        });
                    }
                    if max_m[a] <= 0.0 || min_m[a] >= size[a] {
                        return Err(SceneError::ShapeOutside {
                            key: format!("{key}.min_m"),
                            detail: format!("box {min_m:?}..{max_m:?} m does not overlap the fluid domain {extent}"),
                        });
                    }
                }
            }
            Shape::Slab { axis, min_m, max_m, .. } => {
                let a = axis.index();
                if !(min_m < max_m) || *max_m <= 0.0 || *min_m >= size[a] {
                    return Err(SceneError::ShapeOutside {
                        key: format!("{key}.min_m"),
                        detail: format!("slab {min_m}..{max_m} m along {axis:?} must have min_m < max_m and overlap [0, {}] m", size[a]),
                    });
                }
            }
            Shape::Fill { .. } => {}
        }
    }
    Ok(())
}

pub fn node_count(dims: [usize; 3]) -> Result<(), SceneError> {
    let nodes = dims.iter().map(|&d| d as u128).product::<u128>();
    if nodes > NODES_MAX as u128 {
        return Err(SceneError::TooLarge { nx: dims[0], ny: dims[1], nz: dims[2], nodes, max: NODES_MAX });
    }
    Ok(())
}
