//! Loads on the grains in SI: `GrainTable` for one time (what a caller such as the DEM
//! coupling loop wants, as plain arrays), and `grains.csv`, one row per grain per output
//! time at the history cadence.
//!
//! The solver reports loads in lattice units (`particles::GrainLoad`); here force is
//! converted with rho dx^4 / dt^2 (N), torque with rho dx^5 / dt^2 (N m, about the grain
//! centre), lengths with dx and positions from node coordinates to metres from the fluid
//! origin, the frame of the scene file.

use super::csv::{push_value, CsvFile};
use crate::particles::{GrainLoad, Sphere};
use crate::units::{Quantity, Units};
use serde::Serialize;
use std::io;
use std::path::Path;

/// Loads and kinematics of every grain at one time, in SI, one entry per grain in id order
/// (the solver's order, the scene's `[[grains]]` then `grains_csv` rows).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GrainTable {
    /// Centre (m from the fluid origin).
    pub centre_m: Vec<[f64; 3]>,
    pub radius_m: Vec<f64>,
    pub velocity_m_s: Vec<[f64; 3]>,
    pub angular_velocity_rad_s: Vec<[f64; 3]>,
    /// Paper eq. 7: pressure and viscous stress plus the contact-line force (N).
    pub force_n: Vec<[f64; 3]>,
    /// Torque about the centre from the same (N m).
    pub torque_nm: Vec<[f64; 3]>,
    /// The momentum-exchange part alone (pressure and viscous stress).
    pub force_fluid_n: Vec<[f64; 3]>,
    pub torque_fluid_nm: Vec<[f64; 3]>,
    /// Cross-check: momentum exchange plus the Korteweg stress instead of the line term.
    pub force_korteweg_n: Vec<[f64; 3]>,
    pub torque_korteweg_nm: Vec<[f64; 3]>,
    /// Area-weighted mean phi over the surface (1: fully wet).
    pub wetted_fraction: Vec<f64>,
    pub contact_line_length_m: Vec<f64>,
    /// Surface area the boundary links represent (m^2; 4 pi R^2 to a few per cent).
    pub area_m2: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
#[error("{loads} grain loads for {grains} grains")]
pub struct CountMismatch {
    pub loads: usize,
    pub grains: usize,
}

impl GrainTable {
    /// Convert the solver's loads and grain states (`Solver::grain_loads`, `Solver::grains`,
    /// same order) to SI. `origin_m` is the position of grid node (0, 0, 0) in metres from
    /// the fluid origin (`Geometry::origin_m`), so node coordinate c sits at origin + c dx.
    pub fn from_loads(loads: &[GrainLoad], grains: &[Sphere], units: &Units, origin_m: [f64; 3]) -> Result<Self, CountMismatch> {
        if loads.len() != grains.len() {
            return Err(CountMismatch { loads: loads.len(), grains: grains.len() });
        }
        let dx = units.dx_m;
        let f = |v: [f64; 3]| units.to_si3(Quantity::Force, v);
        let t = |v: [f64; 3]| units.to_si3(Quantity::Torque, v);
        Ok(GrainTable {
            centre_m: grains.iter().map(|g| std::array::from_fn(|a| origin_m[a] + g.centre[a] * dx)).collect(),
            radius_m: grains.iter().map(|g| units.length_m(g.radius)).collect(),
            velocity_m_s: grains.iter().map(|g| units.to_si3(Quantity::Velocity, g.velocity)).collect(),
            angular_velocity_rad_s: grains.iter().map(|g| units.to_si3(Quantity::AngularVelocity, g.omega)).collect(),
            force_n: loads.iter().map(|l| f(l.force)).collect(),
            torque_nm: loads.iter().map(|l| t(l.torque)).collect(),
            force_fluid_n: loads.iter().map(|l| f(l.force_fluid)).collect(),
            torque_fluid_nm: loads.iter().map(|l| t(l.torque_fluid)).collect(),
            force_korteweg_n: loads.iter().map(|l| f(l.force_korteweg)).collect(),
            torque_korteweg_nm: loads.iter().map(|l| t(l.torque_korteweg)).collect(),
            wetted_fraction: loads.iter().map(|l| l.wetted_fraction).collect(),
            contact_line_length_m: loads.iter().map(|l| units.length_m(l.contact_line_length)).collect(),
            area_m2: loads.iter().map(|l| l.area * dx * dx).collect(),
        })
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.force_n.len()
    }

    pub fn is_empty(&self) -> bool {
        self.force_n.is_empty()
    }
}

/// grains.csv columns: `id` is the grain's index, forces in N (`_N`), torques in N m (`_Nm`),
/// `wetted_fraction` dimensionless.
pub const COLUMNS: [&str; 20] = [
    "step",
    "time_s",
    "id",
    "x_m",
    "y_m",
    "z_m",
    "fx_N",
    "fy_N",
    "fz_N",
    "tx_Nm",
    "ty_Nm",
    "tz_Nm",
    "fx_fluid_N",
    "fy_fluid_N",
    "fz_fluid_N",
    "fx_korteweg_N",
    "fy_korteweg_N",
    "fz_korteweg_N",
    "wetted_fraction",
    "contact_line_length_m",
];

/// The grains.csv writer; each output time is written and flushed at once.
pub struct GrainsCsv {
    csv: CsvFile,
}

impl GrainsCsv {
    /// Create (truncate) the file and write the header.
    pub fn create(path: &Path) -> io::Result<GrainsCsv> {
        Self::open(path, None)
    }

    /// `create`, or for a run resumed at step `resumed_at` keep the rows up to it and add to
    /// them (output::csv).
    pub fn open(path: &Path, resumed_at: Option<u64>) -> io::Result<GrainsCsv> {
        Ok(GrainsCsv { csv: CsvFile::open(path, &COLUMNS, resumed_at)? })
    }

    /// One row per grain of `table`, at `step` (time `time_s`).
    pub fn append(&mut self, step: u64, time_s: f64, table: &GrainTable) -> io::Result<()> {
        let mut text = String::new();
        for i in 0..table.len() {
            text.push_str(&format!("{step},{time_s:.9e},{i}"));
            let groups = [table.centre_m[i], table.force_n[i], table.torque_nm[i], table.force_fluid_n[i], table.force_korteweg_n[i]];
            for &v in groups.iter().flatten() {
                push_value(&mut text, v);
            }
            push_value(&mut text, table.wetted_fraction[i]);
            push_value(&mut text, table.contact_line_length_m[i]);
            text.push('\n');
        }
        self.csv.write_rows(&text, table.len() as u64)
    }

    /// Rows written (grains x output times).
    pub fn rows(&self) -> u64 {
        self.csv.rows()
    }

    pub fn path(&self) -> &Path {
        self.csv.path()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_convert_to_si_and_rows_match_the_header() {
        let units = Units::new(2e-6, 1e-7, 1000.0);
        let (dx, dt, rho) = (units.dx_m, units.dt_s, units.rho_kg_m3);
        let mut g = Sphere::new([10.0, 4.5, 7.0], 5.0, 2);
        g.velocity = [0.01, 0.0, 0.0];
        g.omega = [0.0, 0.0, 0.002];
        let load = GrainLoad {
            force: [1e-3, -2e-3, 0.5],
            torque: [0.0, 0.0, 3.0],
            force_fluid: [1.0, 0.0, 0.0],
            force_korteweg: [0.0, 2.0, 0.0],
            wetted_fraction: 0.25,
            contact_line_length: 12.0,
            area: 300.0,
            ..Default::default()
        };
        // A wall layer below z: node 0 sits at -dx/2 there, at +dx/2 on the other axes.
        let origin = [0.5 * dx, 0.5 * dx, -0.5 * dx];
        let t = GrainTable::from_loads(&[load], &[g], &units, origin).expect("table");
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
        // Node coordinate c -> (c + 1/2) dx from the fluid origin, (c - 1/2) dx above a wall.
        assert!(close(t.centre_m[0][0], 10.5 * dx) && close(t.centre_m[0][2], 6.5 * dx));
        assert!(close(t.radius_m[0], 5.0 * dx));
        // Force: rho dx^4 / dt^2; torque: rho dx^5 / dt^2.
        assert!(close(t.force_n[0][2], 0.5 * rho * dx.powi(4) / (dt * dt)));
        assert!(close(t.torque_nm[0][2], 3.0 * rho * dx.powi(5) / (dt * dt)));
        assert!(close(t.force_fluid_n[0][0], rho * dx.powi(4) / (dt * dt)));
        assert!(close(t.force_korteweg_n[0][1], 2.0 * rho * dx.powi(4) / (dt * dt)));
        assert!(close(t.velocity_m_s[0][0], 0.01 * dx / dt));
        assert!(close(t.angular_velocity_rad_s[0][2], 0.002 / dt));
        assert!(close(t.contact_line_length_m[0], 12.0 * dx));
        assert!(close(t.area_m2[0], 300.0 * dx * dx));
        assert_eq!(t.wetted_fraction[0], 0.25);
        assert!(GrainTable::from_loads(&[load, load], &[g], &units, origin).is_err());

        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("grains.csv");
        let mut w = GrainsCsv::create(&path).expect("create");
        let two = GrainTable::from_loads(&[load, load], &[g, g], &units, origin).expect("table");
        w.append(0, 0.0, &two).expect("row");
        w.append(10, 1e-6, &two).expect("row");
        assert_eq!(w.rows(), 4);
        let text = std::fs::read_to_string(&path).expect("read");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(lines[0], COLUMNS.join(","));
        for l in &lines[1..] {
            assert_eq!(l.split(',').count(), COLUMNS.len(), "{l}");
        }
        let last: Vec<f64> = lines[4].split(',').map(|v| v.parse().expect("number")).collect();
        assert_eq!((last[0], last[2]), (10.0, 1.0));
        // Written with 10 significant digits.
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs();
        assert!(near(last[8], t.force_n[0][2]) && near(last[11], t.torque_nm[0][2]) && near(last[19], 12.0 * dx));
    }
}
