//! Analyses of the fields at a low cadence (the drying/wetting diagnostics): connected
//! components of water and air.

pub mod clusters;
