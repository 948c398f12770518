//! Whole-domain diagnostics converted to SI: one row of the history, and the final state
//! in the summary. Field names carry their unit; `_rel` and `mach` are dimensionless.

use crate::lattice::mach;
use crate::solver::Diagnostics;
use crate::units::{Quantity, Units};
use serde::Serialize;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SiDiagnostics {
    pub step: u64,
    pub time_s: f64,
    /// Sum of phi over fluid nodes times dx^3.
    pub water_volume_m3: f64,
    /// Relative drift of the conserved water, V_c / V_c(step 0) - 1 with
    /// V_c = water_volume - water_uncovered + water_covered (0 when there was no water at the
    /// start): the change of water_volume itself when no grain moves.
    pub water_volume_change_rel: f64,
    /// Volume of fluid nodes with phi > 1/2.
    pub water_node_volume_m3: f64,
    /// Water (sum of phi dx^3) taken out by nodes that moving grains covered, and put in by
    /// refilling the nodes they uncovered, since the start.
    pub water_covered_m3: f64,
    pub water_uncovered_m3: f64,
    pub max_speed_m_s: f64,
    /// max |u| / c_s with the lattice sound speed c_s = dx / (dt sqrt 3).
    pub mach: f64,
    pub kinetic_energy_j: f64,
    pub momentum_kg_m_s: [f64; 3],
    /// Mean pressure over bulk water / bulk air nodes (NaN where there is none).
    pub pressure_water_pa: f64,
    pub pressure_air_pa: f64,
    /// pressure_water_pa - pressure_air_pa (Laplace pressure of drops).
    pub dp_pa: f64,
    pub nonfinite_nodes: u64,
}

impl SiDiagnostics {
    /// `initial_water_volume_lu`: `Diagnostics::conserved_water()` at step 0.
    pub fn new(d: &Diagnostics, units: &Units, initial_water_volume_lu: f64) -> Self {
        let rel = if initial_water_volume_lu > 0.0 { d.conserved_water() / initial_water_volume_lu - 1.0 } else { 0.0 };
        let p = |v: f64| units.pressure_pa(v);
        SiDiagnostics {
            step: d.step,
            time_s: units.time_s(d.step as f64),
            water_volume_m3: units.volume_m3(d.water_volume),
            water_volume_change_rel: rel,
            water_node_volume_m3: units.volume_m3(d.water_nodes as f64),
            water_covered_m3: units.volume_m3(d.water_covered),
            water_uncovered_m3: units.volume_m3(d.water_uncovered),
            max_speed_m_s: units.velocity_m_s(d.max_speed),
            mach: mach(d.max_speed),
            kinetic_energy_j: units.to_si(Quantity::Energy, d.kinetic_energy),
            momentum_kg_m_s: units.to_si3(Quantity::Momentum, d.momentum),
            pressure_water_pa: p(d.pressure_water),
            pressure_air_pa: p(d.pressure_air),
            dp_pa: p(d.pressure_water - d.pressure_air),
            nonfinite_nodes: d.nonfinite,
        }
    }
}
