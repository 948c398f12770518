//! Analyses of the fields at a low cadence (the drying/wetting diagnostics): connected
//! components of water and air (`clusters`), saturation and suction (`water`).

pub mod clusters;
pub mod water;
