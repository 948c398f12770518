//! history.csv: one row per history step, every column name ending in its unit.
//!
//! Each row is flushed as it is written so a run that dies (or is killed) keeps every row
//! up to its last check.

use super::csv::{push_value, CsvFile};
use super::si::SiDiagnostics;
use std::io;
use std::path::Path;

/// Column names. Suffixes: `_s`, `_m3`, `_m_s`, `_j`, `_kg_m_s`, `_pa`; dimensionless ones
/// are `step` (a count), `mach`, `*_rel` and `nonfinite_nodes` (a count).
pub const COLUMNS: [&str; 18] = [
    "step",
    "time_s",
    "water_volume_m3",
    "water_volume_change_rel",
    "water_node_volume_m3",
    "water_covered_m3",
    "water_uncovered_m3",
    "max_speed_m_s",
    "mach",
    "kinetic_energy_j",
    "momentum_x_kg_m_s",
    "momentum_y_kg_m_s",
    "momentum_z_kg_m_s",
    "pressure_water_pa",
    "pressure_air_pa",
    "dp_pa",
    "nonfinite_nodes",
    "wall_time_s",
];

pub struct History {
    csv: CsvFile,
}

impl History {
    /// Create (truncate) the file and write the header.
    pub fn create(path: &Path) -> io::Result<History> {
        Self::open(path, None)
    }

    /// `create`, or for a run resumed at step `resumed_at` keep the rows up to it and add to
    /// them (output::csv).
    pub fn open(path: &Path, resumed_at: Option<u64>) -> io::Result<History> {
        Ok(History { csv: CsvFile::open(path, &COLUMNS, resumed_at)? })
    }

    pub fn append(&mut self, d: &SiDiagnostics, wall_time_s: f64) -> io::Result<()> {
        let m = d.momentum_kg_m_s;
        let values = [
            d.time_s,
            d.water_volume_m3,
            d.water_volume_change_rel,
            d.water_node_volume_m3,
            d.water_covered_m3,
            d.water_uncovered_m3,
            d.max_speed_m_s,
            d.mach,
            d.kinetic_energy_j,
            m[0],
            m[1],
            m[2],
            d.pressure_water_pa,
            d.pressure_air_pa,
            d.dp_pa,
        ];
        let mut line = d.step.to_string();
        for v in values {
            push_value(&mut line, v);
        }
        line.push_str(&format!(",{},{wall_time_s:.3}\n", d.nonfinite_nodes));
        self.csv.write_rows(&line, 1)
    }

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
    use crate::solver::Diagnostics;
    use crate::units::Units;

    const UNIT_SUFFIXES: [&str; 6] = ["_s", "_m3", "_m_s", "_j", "_kg_m_s", "_pa"];
    const DIMENSIONLESS: [&str; 3] = ["step", "mach", "nonfinite_nodes"];

    #[test]
    fn header_states_units_and_rows_match() {
        for c in COLUMNS {
            let ok = DIMENSIONLESS.contains(&c) || c.ends_with("_rel") || UNIT_SUFFIXES.iter().any(|s| c.ends_with(s));
            assert!(ok, "column {c} does not state its unit");
        }
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("history.csv");
        let mut h = History::create(&path).expect("create");
        let units = Units::new(1e-6, 1e-8, 1000.0);
        let d = Diagnostics { step: 10, water_volume: 101.0, max_speed: 0.01, ..Default::default() };
        h.append(&SiDiagnostics::new(&d, &units, 100.0), 0.5).expect("row");
        // A moving grain covered 3 and uncovered 1 lu^3 of water: the conserved water is
        // 101 - 1 + 3 = 103, a drift of 3 % from 100, not the 1 % of water_volume.
        let d = Diagnostics { step: 20, water_volume: 101.0, water_covered: 3.0, water_uncovered: 1.0, ..Default::default() };
        h.append(&SiDiagnostics::new(&d, &units, 100.0), 0.6).expect("row");
        let text = std::fs::read_to_string(&path).expect("read");
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0].split(',').count(), COLUMNS.len());
        let row: Vec<_> = lines[1].split(',').collect();
        assert_eq!(row.len(), COLUMNS.len());
        assert_eq!(row[0], "10");
        let rel: f64 = row[3].parse().expect("number");
        assert!((rel - 0.01).abs() < 1e-12);
        let col = |name: &str| COLUMNS.iter().position(|&c| c == name).expect("column");
        let row: Vec<f64> = lines[2].split(',').map(|v| v.parse().expect("number")).collect();
        assert!((row[3] - 0.03).abs() < 1e-12, "drift of the conserved water");
        assert!((row[col("water_covered_m3")] - 3e-18).abs() < 1e-27);
        assert!((row[col("water_uncovered_m3")] - 1e-18).abs() < 1e-27);
    }
}
