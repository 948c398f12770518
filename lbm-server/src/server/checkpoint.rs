//! Checkpoints of a coupled session (FLAG_CHECKPOINT, `Hello::resume_from`): everything the
//! fluid side needs to continue as if it had not stopped, in one file, `checkpoint.lbm` in
//! the output folder (framed and checksummed by output::checkpoint). The DEM side saves its
//! own state at the same moment (YADE: `O.save`, scripts/hysteresis.py). The scene's
//! fingerprint (`scene::fingerprint`) lets a resume under other physics be refused by key.

use crate::output::checkpoint as file;
use crate::solver::SolverState;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    pub dims: [usize; 3],
    pub dx_m: f64,
    pub dt_s: f64,
    /// The session's fluid start time and DEM frame origin.
    pub t0_s: f64,
    pub origin_m: [f64; 3],
    pub ids: Vec<u64>,
    /// Every scene key that shapes the state (`scene::fingerprint`), as written.
    pub scene: BTreeMap<String, String>,
    /// Conserved water at the first handshake (lu^3): the drift keeps its reference.
    pub initial_water: f64,
    pub shift: crate::process::shift::Pending,
    /// The last water analysis (None before the first).
    pub analysis: Option<super::analysis::Analysis>,
    pub solver: SolverState,
}

impl Checkpoint {
    /// The fluid time of the state (s).
    pub fn time_s(&self) -> f64 {
        self.t0_s + self.solver.step as f64 * self.dt_s
    }
}

/// Write `ck` to `dir/checkpoint.lbm` (via a temporary file and a rename).
pub fn write(dir: &Path, ck: &Checkpoint) -> Result<std::path::PathBuf, String> {
    file::save(file::SESSION, &dir.join(file::FILE), ck)
}

/// Read a checkpoint file.
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    file::read(file::SESSION, path)
}
