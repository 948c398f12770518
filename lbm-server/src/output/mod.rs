//! Files a run writes: VTK frames, the history CSV, the grain loads, a session's water
//! components and the run summary, all in SI units; and the checkpoint file a run or a session continues from.

pub mod checkpoint;
pub mod components;
pub mod csv;
pub mod grains;
pub mod history;
pub mod si;
pub mod summary;
pub mod vtk;

pub use si::SiDiagnostics;
