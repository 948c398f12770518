//! Model parameters and the closed-form pieces of the model shared by both solvers.
pub mod params;
pub mod shift;
