//! `components.csv`: every water cluster and air component of each water analysis of a
//! session (FLAG_ANALYSIS), in SI, so that a caller can draw their size distributions and
//! the bubbles' volume without a field read-back. One row per component, largest first
//! within each kind; the reply header carries only their counts.
//!
//! Water: volume is the sum of phi over the cluster's nodes, pressure the mean over its
//! bulk nodes (empty without any). Air: the analysis keeps each component's size only, so
//! volume is its node count times dx^3 and pressure is empty. `counted` is 1 for a
//! component of at least `analysis::water::MIN_COMPONENT_NODES` nodes, the ones the
//! cluster and bubble counts take; the bubbles are the counted air components after the
//! first (rank 0, the main air body).

use super::csv::{push_value, CsvFile};
use crate::analysis::water::{WaterState, MIN_COMPONENT_NODES};
use crate::units::Units;
use std::io;
use std::path::Path;

pub const COLUMNS: [&str; 8] = ["step", "time_s", "kind", "rank", "nodes", "volume_m3", "pressure_pa", "counted"];

/// The components.csv writer; each analysis is written and flushed at once.
pub struct ComponentsCsv {
    csv: CsvFile,
}

impl ComponentsCsv {
    /// Create the file, or for a session resumed at step `resumed_at` keep the rows up to
    /// it and add to them (output::csv).
    pub fn open(path: &Path, resumed_at: Option<u64>) -> io::Result<ComponentsCsv> {
        Ok(ComponentsCsv { csv: CsvFile::open(path, &COLUMNS, resumed_at)? })
    }

    /// The rows of one analysis at `step`.
    pub fn append(&mut self, step: u64, units: &Units, w: &WaterState) -> io::Result<()> {
        let time = units.time_s(step as f64);
        let mut water: Vec<_> =
            w.clusters.iter().map(|c| (c.nodes, units.volume_m3(c.volume), c.pressure.map(|p| units.pressure_pa(p)))).collect();
        water.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut air: Vec<_> = w.air_sizes.iter().map(|&n| (n, units.volume_m3(n as f64), None)).collect();
        air.sort_by_key(|a| std::cmp::Reverse(a.0));
        let mut text = String::new();
        for (kind, list) in [("water", &water), ("air", &air)] {
            for (rank, &(nodes, volume, pressure)) in list.iter().enumerate() {
                text.push_str(&format!("{step},{time:.9e},{kind},{rank},{nodes}"));
                push_value(&mut text, volume);
                match pressure {
                    Some(p) => push_value(&mut text, p),
                    None => text.push(','),
                }
                text.push_str(if nodes >= MIN_COMPONENT_NODES { ",1\n" } else { ",0\n" });
            }
        }
        self.csv.write_rows(&text, (water.len() + air.len()) as u64)
    }

    pub fn path(&self) -> &Path {
        self.csv.path()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::water::Cluster;

    #[test]
    fn rows_hold_each_component_in_si_largest_first_with_the_counted_flag() {
        // Reference: volume_m3 = lu^3 dx^3 (sum of phi for water, nodes for air), pressure
        // by Units::pressure_pa, counted iff at least MIN_COMPONENT_NODES nodes; the bubble
        // count of WaterState (counted air after the largest) must be readable off the rows.
        let units = Units::new(5e-6, 6.25e-8, 1000.0);
        let cluster = |nodes, volume, pressure| Cluster { nodes, volume, pressure, pressure_rms: None };
        let w = WaterState {
            water_volume: 1262.0,
            water_volume_sharp: 1260.0,
            pore_volume: 5000.0,
            saturation: 0.25,
            clusters: vec![cluster(5, 4.5, None), cluster(1200, 1250.0, Some(0.01)), cluster(9, 7.5, Some(0.02))],
            air_sizes: vec![3, 3000, 40],
            air_pressure: Some(0.0),
            suction: Some(0.01),
            unresolved_volume: 4.5,
            pressure_spread: None,
        };
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("components.csv");
        let mut csv = ComponentsCsv::open(&path, None).expect("open");
        csv.append(40, &units, &w).expect("append");
        let text = std::fs::read_to_string(&path).expect("read back");
        let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
        assert_eq!(text.lines().next(), Some(COLUMNS.join(",").as_str()));
        let kinds: Vec<(&str, &str, &str)> = rows.iter().map(|r| (r[2], r[3], r[4])).collect();
        assert_eq!(
            kinds,
            [("water", "0", "1200"), ("water", "1", "9"), ("water", "2", "5"), ("air", "0", "3000"), ("air", "1", "40"), ("air", "2", "3")]
        );
        let num = |s: &str| s.parse::<f64>().expect("a number");
        let dx3 = units.dx_m.powi(3);
        assert!((num(rows[0][5]) / (1250.0 * dx3) - 1.0).abs() < 1e-8);
        assert!((num(rows[0][6]) / units.pressure_pa(0.01) - 1.0).abs() < 1e-8);
        assert_eq!(rows[2][6], "", "a cluster without bulk has no pressure");
        assert!((num(rows[4][5]) / (40.0 * dx3) - 1.0).abs() < 1e-8);
        let counted = |kind: &str| rows.iter().filter(|r| r[2] == kind && r[7] == "1").count();
        assert_eq!(counted("water"), w.cluster_count());
        assert_eq!(counted("air") - 1, w.bubbles());
        assert!(rows.iter().all(|r| r[0] == "40" && (num(r[1]) / units.time_s(40.0) - 1.0).abs() < 1e-8));
    }
}
