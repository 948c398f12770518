//! Checkpoints of a coupled session (FLAG_CHECKPOINT, `Hello::resume_from`): everything the
//! fluid side needs to continue as if it had not stopped. The DEM side saves its own state
//! at the same moment (YADE: `O.save`, scripts/hysteresis.py).
//!
//! One file, `checkpoint.lbm` in the output folder, encoded like the control messages
//! (protocol::codec: magic, protocol version, bincode), written to `checkpoint.lbm.tmp` and
//! renamed over the old one, so that a run killed while writing keeps its last checkpoint.

use crate::solver::SolverState;
use std::path::Path;

/// Bumped when the fields below change meaning.
pub const FORMAT: u32 = 1;
pub const FILE: &str = "checkpoint.lbm";

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    pub format: u32,
    pub dims: [usize; 3],
    pub dx_m: f64,
    pub dt_s: f64,
    /// The session's fluid start time and DEM frame origin.
    pub t0_s: f64,
    pub origin_m: [f64; 3],
    pub ids: Vec<u64>,
    /// Conserved water at the first handshake (lu^3): the drift keeps its reference.
    pub initial_water: f64,
    pub shift: crate::process::shift::Pending,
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
    let bytes = protocol::codec::encode(ck).map_err(|e| format!("encoding the checkpoint: {e}"))?;
    let tmp = dir.join(format!("{FILE}.tmp"));
    let path = dir.join(FILE);
    std::fs::write(&tmp, &bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))?;
    Ok(path)
}

/// Read a checkpoint file.
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read the checkpoint {}: {e}", path.display()))?;
    let ck: Checkpoint = protocol::codec::decode(&bytes).map_err(|e| format!("checkpoint {}: {e}", path.display()))?;
    if ck.format != FORMAT {
        return Err(format!("checkpoint {}: format {} is not this server's format {FORMAT}", path.display(), ck.format));
    }
    Ok(ck)
}
