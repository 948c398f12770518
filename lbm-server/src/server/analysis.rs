//! The last water analysis of a session: what the replies report, and the phase field the
//! next analysis measures the interface motion against. A checkpoint carries it, so that
//! the first analysis after a resume measures the motion as the uninterrupted run does.

/// One water analysis (FLAG_ANALYSIS), lattice units.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Analysis {
    pub step: u64,
    pub state: crate::analysis::water::WaterState,
    pub area: f64,
    /// Mean interface displacement since the previous analysis (None at the first) and the
    /// steps between the two.
    pub motion: Option<f64>,
    pub interval: u64,
    pub kinetic_energy: f64,
    /// phi and flags of this analysis (pressure and velocity dropped).
    pub fields: crate::solver::Fields,
}
