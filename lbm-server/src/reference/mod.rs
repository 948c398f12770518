//! Reference solutions the validations compare against (closed forms and exact solutions
//! computed here, independent of the lattice Boltzmann code).
pub mod bridge;
