//! Processes imposed on the water: evaporation and condensation by interface shift
//! (paper eqs. 8-9), and the measures of the relaxation that follows each shift.

pub mod relax;
pub mod shift;
