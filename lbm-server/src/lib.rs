//! lbm-server: a phase-field lattice Boltzmann solver for water and air in granular media.
//!
//! The model is the conservative Allen-Cahn phase field coupled to a velocity-based,
//! pressure-normalised Navier-Stokes LBM (Fakhari et al., PRE 96, 053301, 2017), as in
//! the paper this project reproduces (see docs/model.md). The same update exists twice:
//! `cpu` (f64, readable, the oracle) and `gpu` (wgpu + WGSL, f32, fast); both implement
//! `solver::Solver` and are built from one `grid::Setup`.

pub mod analysis;
pub mod backend;
pub mod bench;
pub mod cpu;
pub mod gpu;
pub mod grid;
pub mod lattice;
pub mod output;
pub mod particles;
pub mod physics;
pub mod process;
pub mod reference;
pub mod run;
pub mod scene;
pub mod server;
pub mod solver;
pub mod units;
