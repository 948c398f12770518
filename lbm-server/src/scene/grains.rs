//! Grains of a scene: the `[[grains]]` entries, then the rows of `grains_csv`, checked and
//! converted to lattice units.
//!
//! Positions are measured from the fluid origin, like the water shapes. Fluid node i sits at
//! (i + 1/2) dx and has grid index i + offset (the wall layer below the fluid, geometry.rs),
//! so a centre at p (m) has the node coordinate p / dx - 1/2 + offset: the coordinate in
//! which `particles::paint` tests node centres. A grain and a `[[water]]` sphere with the
//! same centre and radius therefore cover exactly the same nodes. Velocities become lu/step
//! and angular velocities rad/step; the motion is prescribed and constant, and a centre
//! that leaves the box through a periodic face comes back through the other (`at_step`).
//! Grain ids are the order here: the `[[grains]]` entries, then the CSV rows.

// `!(v >= lo)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::error::SceneError;
use super::geometry::Geometry;
use super::schema::{Grain, SceneFile};
use crate::particles::Sphere;
use crate::units::{Quantity, Units};
use std::path::{Path, PathBuf};

/// Smallest grain radius (lu): below it the staircase sphere is a handful of nodes and
/// neither its wetting nor its force means anything.
pub const RADIUS_MIN_LU: f64 = 2.0;
/// Fluid kept between a grain and a wall layer (and, as 2 R + 2 lu <= L, between a grain
/// and its own periodic image), so every grain is surrounded by fluid.
pub const CLEARANCE_LU: f64 = 1.0;
/// Centres closer than this (lu) count as coincident.
pub const COINCIDENT_LU: f64 = 1e-6;
/// The GPU packs the owning grain + 1 above the 8-bit material of a node flag.
pub const MAX_GRAINS: usize = (1 << 24) - 1;
/// Lattice materials the GPU's packed flag holds (walls and grain materials together).
pub const MAX_MATERIALS: usize = 254;

/// grains_csv header: these four columns first, then optionally `material`, then optionally
/// the velocity, then optionally the angular velocity (each group whole, in this order).
pub const CSV_REQUIRED: [&str; 4] = ["x_m", "y_m", "z_m", "radius_m"];
pub const CSV_MATERIAL: &str = "material";
pub const CSV_VELOCITY: [&str; 3] = ["vx_m_s", "vy_m_s", "vz_m_s"];
pub const CSV_OMEGA: [&str; 3] = ["wx_rad_s", "wy_rad_s", "wz_rad_s"];
pub const CSV_FORM: &str = "x_m,y_m,z_m,radius_m[,material][,vx_m_s,vy_m_s,vz_m_s][,wx_rad_s,wy_rad_s,wz_rad_s]";

const AXES: [&str; 3] = ["x", "y", "z"];

/// Where a grain was given.
#[derive(Clone, Debug, PartialEq)]
pub enum GrainSource {
    /// `[[grains]]` entry i.
    Toml(usize),
    /// A row of the grains file (line numbers from 1).
    Csv { path: PathBuf, line: usize },
}

/// One input of a grain, to name in an error.
#[derive(Clone, Copy, Debug)]
pub enum Field {
    Centre(usize),
    Radius,
    Material,
    Velocity(usize),
    Omega(usize),
    /// The grain as a whole.
    Whole,
}

impl GrainSource {
    /// `grains[2].radius_m`, or `pack.csv, line 5, column radius_m`.
    pub fn place(&self, field: Field) -> String {
        match self {
            GrainSource::Toml(i) => {
                let key = match field {
                    Field::Centre(a) => format!(".centre_m[{a}]"),
                    Field::Radius => ".radius_m".into(),
                    Field::Material => ".material".into(),
                    Field::Velocity(a) => format!(".velocity_m_s[{a}]"),
                    Field::Omega(a) => format!(".angular_velocity_rad_s[{a}]"),
                    Field::Whole => String::new(),
                };
                format!("grains[{i}]{key}")
            }
            GrainSource::Csv { path, line } => {
                let column = match field {
                    Field::Centre(a) => Some(CSV_REQUIRED[a]),
                    Field::Radius => Some(CSV_REQUIRED[3]),
                    Field::Material => Some(CSV_MATERIAL),
                    Field::Velocity(a) => Some(CSV_VELOCITY[a]),
                    Field::Omega(a) => Some(CSV_OMEGA[a]),
                    Field::Whole => None,
                };
                match column {
                    Some(c) => format!("{}, line {line}, column {c}", path.display()),
                    None => format!("{}, line {line}", path.display()),
                }
            }
        }
    }
}

/// A grain as given (SI) and where.
#[derive(Clone, Debug, PartialEq)]
pub struct GrainInput {
    pub source: GrainSource,
    pub grain: Grain,
}

fn grain_err(place: String, detail: impl Into<String>) -> SceneError {
    SceneError::Grain { place, detail: detail.into() }
}

/// All grains of a scene: `[[grains]]` in order, then the rows of `grains_csv` (a relative
/// path is taken from `base_dir`, the scene file's folder; the working folder if None).
pub fn collect(f: &SceneFile, base_dir: Option<&Path>) -> Result<Vec<GrainInput>, SceneError> {
    let mut out: Vec<GrainInput> =
        f.grains.iter().enumerate().map(|(i, g)| GrainInput { source: GrainSource::Toml(i), grain: g.clone() }).collect();
    if let Some(p) = &f.grains_csv {
        let path = match base_dir {
            Some(b) if p.is_relative() => b.join(p),
            _ => p.clone(),
        };
        out.extend(read_csv(&path)?);
    }
    Ok(out)
}

/// Read a grains file (see `parse_csv`).
pub fn read_csv(path: &Path) -> Result<Vec<GrainInput>, SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::GrainsCsvRead { path: path.to_path_buf(), source })?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        grain_err(path.display().to_string(), format!("not valid UTF-8 (byte {at} starts an invalid sequence)"))
    })?;
    parse_csv(&text, path)
}

/// Column layout of a header: where each optional group starts.
struct Layout {
    material: Option<usize>,
    velocity: Option<usize>,
    omega: Option<usize>,
}

impl Layout {
    fn of(cols: &[&str]) -> Option<Layout> {
        let rest = cols.strip_prefix(&CSV_REQUIRED[..])?;
        let mut k = CSV_REQUIRED.len();
        let mut rest = rest;
        let mut layout = Layout { material: None, velocity: None, omega: None };
        if let Some(r) = rest.strip_prefix(&[CSV_MATERIAL][..]) {
            layout.material = Some(k);
            (k, rest) = (k + 1, r);
        }
        if let Some(r) = rest.strip_prefix(&CSV_VELOCITY[..]) {
            layout.velocity = Some(k);
            (k, rest) = (k + 3, r);
        }
        if let Some(r) = rest.strip_prefix(&CSV_OMEGA[..]) {
            layout.omega = Some(k);
            rest = r;
        }
        rest.is_empty().then_some(layout)
    }
}

/// Parse grains CSV text: blank lines and lines starting with `#` are skipped; the first
/// other line is the header (`CSV_FORM`), every later one a grain. `path` names the file in
/// errors, which give the line (and the column) of the fault.
pub fn parse_csv(text: &str, path: &Path) -> Result<Vec<GrainInput>, SceneError> {
    let name = path.display().to_string();
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(grain_err(name, format!("empty file: expected the header line {CSV_FORM}, then one row per grain")));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let Some(layout) = Layout::of(&cols) else {
        return Err(grain_err(
            format!("{name}, line {hline}"),
            format!("header {header:?} is not of the form {CSV_FORM} (the optional groups whole and in this order)"),
        ));
    };
    let mut out = Vec::new();
    for (line, row) in lines {
        let vals: Vec<&str> = row.split(',').map(str::trim).collect();
        if vals.len() != cols.len() {
            return Err(grain_err(
                format!("{name}, line {line}"),
                format!("{} values, but the header (line {hline}) has {} columns: {header}", vals.len(), cols.len()),
            ));
        }
        let num = |k: usize| -> Result<f64, SceneError> {
            vals[k]
                .parse::<f64>()
                .map_err(|_| grain_err(format!("{name}, line {line}, column {}", cols[k]), format!("{:?} is not a number", vals[k])))
        };
        let triple = |start: Option<usize>| -> Result<[f64; 3], SceneError> {
            match start {
                Some(k) => Ok([num(k)?, num(k + 1)?, num(k + 2)?]),
                None => Ok([0.0; 3]),
            }
        };
        let material = match layout.material {
            Some(k) => vals[k].parse::<u32>().map_err(|_| {
                grain_err(
                    format!("{name}, line {line}, column {CSV_MATERIAL}"),
                    format!("{:?} is not a material index (a whole number from 0, into [[materials]])", vals[k]),
                )
            })?,
            None => 0,
        };
        let grain = Grain {
            centre_m: [num(0)?, num(1)?, num(2)?],
            radius_m: num(3)?,
            material,
            velocity_m_s: triple(layout.velocity)?,
            angular_velocity_rad_s: triple(layout.omega)?,
        };
        out.push(GrainInput { source: GrainSource::Csv { path: path.to_path_buf(), line }, grain });
    }
    if out.is_empty() {
        return Err(grain_err(name, format!("no grains: the header (line {hline}) is followed by no rows")));
    }
    Ok(out)
}

/// The `[[materials]]`: each angle in (0, 180) degrees, and with the wall faces at most
/// `MAX_MATERIALS` lattice materials.
pub fn materials(f: &SceneFile, wall_materials: usize) -> Result<(), SceneError> {
    for (i, m) in f.materials.iter().enumerate() {
        let t = m.contact_angle_deg;
        if !(t > 0.0 && t < 180.0) {
            let key = format!("materials[{i}].contact_angle_deg");
            return Err(SceneError::range(&key, "value", t, "(0, 180) degrees, exclusive", ""));
        }
    }
    let total = wall_materials + f.materials.len();
    if total > MAX_MATERIALS {
        return Err(SceneError::range(
            "materials",
            "wall faces + [[materials]]",
            total,
            "[0, 254]",
            "grains with the same contact angle can share a material",
        ));
    }
    Ok(())
}

fn norm(v: [f64; 3]) -> f64 {
    nalgebra::Vector3::from(v).norm()
}

/// Check every grain: finite inputs, radius at least 2 lu and small enough for the box, a
/// known material, centre inside the fluid extent, at least 1 lu of fluid to any wall layer
/// over the whole prescribed path (`steps` steps), surface speed below `guards.max_mach`,
/// and no two centres at the same point.
pub fn validate(inputs: &[GrainInput], f: &SceneFile, geo: &Geometry, units: &Units, steps: u64) -> Result<(), SceneError> {
    if inputs.len() > MAX_GRAINS {
        return Err(SceneError::range("grains", "number of grains", inputs.len(), "[0, 16777215]", ""));
    }
    let dx = units.dx_m;
    let size = f.domain.size_m;
    let extent = format!("[0, {}] x [0, {}] x [0, {}] m", size[0], size[1], size[2]);
    let max_mach = f.guards.max_mach;
    for gi in inputs {
        let (g, src) = (&gi.grain, &gi.source);
        for a in 0..3 {
            for (field, v) in
                [(Field::Centre(a), g.centre_m[a]), (Field::Velocity(a), g.velocity_m_s[a]), (Field::Omega(a), g.angular_velocity_rad_s[a])]
            {
                if !v.is_finite() {
                    return Err(SceneError::range(&src.place(field), "value", v, "a finite number", ""));
                }
            }
        }
        let r_m = g.radius_m;
        if !(r_m > 0.0 && r_m.is_finite()) {
            return Err(SceneError::range(&src.place(Field::Radius), "value", r_m, "(0, inf) m", ""));
        }
        let r = r_m / dx;
        if !(r >= RADIUS_MIN_LU) {
            return Err(SceneError::range(
                &src.place(Field::Radius),
                "radius / domain.dx_m",
                r,
                "[2, inf) lattice units",
                &format!(
                    "a grain needs a radius of at least 2 nodes ({} m here): raise radius_m or reduce domain.dx_m",
                    RADIUS_MIN_LU * dx
                ),
            ));
        }
        for a in 0..3 {
            let n = geo.fluid_nodes[a] as f64;
            if 2.0 * r + 2.0 * CLEARANCE_LU > n + 1e-9 {
                let around = if geo.periodic(a) { "its periodic image" } else { "the walls" };
                return Err(grain_err(
                    src.place(Field::Radius),
                    format!(
                        "radius {r_m} m is too large for the box: along {} the fluid is {} m ({n} lu) and a grain needs \
                         2 R + 2 lu <= that (at least 1 lu of fluid between it and {around})",
                        AXES[a], size[a]
                    ),
                ));
            }
        }
        if g.material as usize >= f.materials.len() {
            let have = match f.materials.len() {
                0 => "the scene defines no [[materials]]: add one with contact_angle_deg".to_string(),
                n => format!("the scene defines {n} [[materials]] (indices 0 to {})", n - 1),
            };
            return Err(grain_err(src.place(Field::Material), format!("unknown material {}: {have}", g.material)));
        }
        if let Some(a) = (0..3).find(|&a| !(0.0..=size[a]).contains(&g.centre_m[a])) {
            return Err(grain_err(
                src.place(Field::Centre(a)),
                format!("centre {:?} m lies outside the fluid domain {extent}", g.centre_m),
            ));
        }
        // Wall clearance along the straight path from step 0 to the last step.
        let v_lu = units.to_lattice3(Quantity::Velocity, g.velocity_m_s);
        for a in (0..3).filter(|&a| !geo.periodic(a)) {
            let n = geo.fluid_nodes[a] as f64;
            let q0 = g.centre_m[a] / dx;
            let q1 = q0 + v_lu[a] * steps as f64;
            // (distance to the wall in lu, which wall, at which step the clearance is lost)
            let lo = q0.min(q1) - r;
            let hi = n - (q0.max(q1) + r);
            let (gap, wall_m, toward) = if lo <= hi { (lo, 0.0, -1.0) } else { (hi, size[a], 1.0) };
            if gap < CLEARANCE_LU - 1e-9 {
                let when = if v_lu[a] * toward > 0.0 {
                    // First step at which the gap falls below the clearance.
                    let gap0 = if toward < 0.0 { q0 - r } else { n - q0 - r };
                    let s = ((gap0 - CLEARANCE_LU) / v_lu[a].abs()).max(0.0).ceil();
                    format!(" by step {steps} (it moves at {} m/s along {}; closer than 1 lu from step {s})", g.velocity_m_s[a], AXES[a])
                } else {
                    String::new()
                };
                let reach =
                    if gap < 0.0 { "reaches into the wall layer".to_string() } else { format!("comes within {gap:.3} lu of the wall") };
                return Err(grain_err(
                    src.place(Field::Whole),
                    format!(
                        "the grain {} at {} = {wall_m} m{when}: keep at least 1 lu ({dx} m) of fluid between a grain and a \
                         wall, i.e. radius_m + {dx} <= centre <= size - radius_m - {dx} along {} over the whole run",
                        reach, AXES[a], AXES[a]
                    ),
                ));
            }
        }
        let omega_lu = units.to_lattice3(Quantity::AngularVelocity, g.angular_velocity_rad_s);
        let mach = surface_mach(v_lu, omega_lu, r);
        let speed = mach / 3f64.sqrt();
        if mach > max_mach {
            return Err(grain_err(
                src.place(Field::Whole),
                format!(
                    "surface speed |v| + |omega| R = {:.4e} m/s is Mach {mach:.4} (sound speed {:.4e} m/s), above guards.max_mach = \
                     {max_mach}: the run would stop at the first check; slow the grain down",
                    units.velocity_m_s(speed),
                    units.velocity_m_s(1.0 / 3f64.sqrt())
                ),
            ));
        }
    }
    // Coincident centres (after wrapping on periodic axes), found by hashing the centres on a
    // 1e-6 lu grid.
    let mut seen: std::collections::HashMap<[i64; 3], usize> = Default::default();
    for (i, gi) in inputs.iter().enumerate() {
        let key: [i64; 3] = std::array::from_fn(|a| {
            let n = geo.fluid_nodes[a] as f64;
            let mut q = gi.grain.centre_m[a] / dx;
            if geo.periodic(a) {
                q = q.rem_euclid(n);
            }
            let k = (q / COINCIDENT_LU).round() as i64;
            if geo.periodic(a) {
                k.rem_euclid((n / COINCIDENT_LU).round() as i64)
            } else {
                k
            }
        });
        if let Some(&j) = seen.get(&key) {
            return Err(grain_err(
                gi.source.place(Field::Whole),
                format!(
                    "its centre {:?} m coincides with that of {} (grains may overlap, but two cannot share a centre: a duplicated entry?)",
                    gi.grain.centre_m,
                    inputs[j].source.place(Field::Whole)
                ),
            ));
        }
        seen.insert(key, i);
    }
    Ok(())
}

/// Node coordinate along axis `a` of a centre `q_m` metres from the fluid origin (see the
/// module docs).
pub fn node_coordinate(geo: &Geometry, dx_m: f64, a: usize, q_m: f64) -> f64 {
    q_m / dx_m - 0.5 + geo.offset[a] as f64
}

/// Mach number of a grain's fastest surface point, (|v| + |omega| R) sqrt 3 (lattice units).
pub fn surface_mach(velocity_lu: [f64; 3], omega_lu: [f64; 3], radius_lu: f64) -> f64 {
    (norm(velocity_lu) + norm(omega_lu) * radius_lu) * 3f64.sqrt()
}

/// The grains in lattice units at step 0 (see `at_step`). `wall_materials` is the number of
/// wall faces: grain material i is lattice material wall_materials + i.
pub fn to_lattice(inputs: &[GrainInput], geo: &Geometry, units: &Units, wall_materials: usize) -> Vec<Sphere> {
    let dx = units.dx_m;
    let start: Vec<Sphere> = inputs
        .iter()
        .map(|gi| {
            let g = &gi.grain;
            Sphere {
                centre: std::array::from_fn(|a| node_coordinate(geo, dx, a, g.centre_m[a])),
                radius: g.radius_m / dx,
                material: wall_materials as u32 + g.material,
                velocity: units.to_lattice3(Quantity::Velocity, g.velocity_m_s),
                omega: units.to_lattice3(Quantity::AngularVelocity, g.angular_velocity_rad_s),
            }
        })
        .collect();
    at_step(&start, geo, 0)
}

/// The grains at step `step` of their prescribed motion: centre(t) = centre(0) + v t (lu,
/// steps), wrapped into the fluid extent on periodic axes (fluid coordinate in [0, n), node
/// coordinate in [-1/2, n - 1/2)); velocity and angular velocity are constant.
pub fn at_step(start: &[Sphere], geo: &Geometry, step: u64) -> Vec<Sphere> {
    let t = step as f64;
    start
        .iter()
        .map(|s| {
            let mut g = *s;
            for a in 0..3 {
                let c = s.centre[a] + s.velocity[a] * t;
                g.centre[a] = if geo.periodic(a) {
                    let n = geo.fluid_nodes[a] as f64;
                    // Fluid coordinate (lu from the fluid origin) in [0, n), back to nodes.
                    let q = (c + 0.5).rem_euclid(n);
                    // rem_euclid can return n itself for a tiny negative input.
                    (if q >= n { 0.0 } else { q }) - 0.5
                } else {
                    c
                };
            }
            g
        })
        .collect()
}
