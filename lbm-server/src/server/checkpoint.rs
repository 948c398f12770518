//! Checkpoints of a coupled session (FLAG_CHECKPOINT, `Hello::resume_from`): everything the
//! fluid side needs to continue as if it had not stopped. The DEM side saves its own state
//! at the same moment (YADE: `O.save`, scripts/hysteresis.py).
//!
//! One file, `checkpoint.lbm` in the output folder, written to `checkpoint.lbm.tmp` and
//! renamed over the old one, so that a run killed while writing keeps its last checkpoint.
//! Layout (integers little endian):
//!
//! | bytes | what |
//! |---|---|
//! | 0-7 | magic `LBMCKPT\0` |
//! | 8-11 | `FORMAT` |
//! | 12-19 | length L of the body |
//! | 20 to 20 + L | the body: `Checkpoint` in bincode (protocol::codec::body_bytes) |
//! | then 4 per block | CRC-32 of each `BLOCK` bytes of everything above |
//! | last 4 | CRC-32 of the block checksums |
//!
//! The block checksums let a refusal name the corrupted byte range. The body holds a
//! fingerprint of the scene (`scene::fingerprint`), so a resume under a scene with other
//! physics or another grid is refused by key.

use crate::solver::SolverState;
use std::collections::BTreeMap;
use std::path::Path;

/// Bumped when the layout or the fields below change meaning.
pub const FORMAT: u32 = 2;
pub const FILE: &str = "checkpoint.lbm";
const MAGIC: [u8; 8] = *b"LBMCKPT\0";
const HEADER: usize = 20;
/// Bytes per checksum block.
pub const BLOCK: usize = 1 << 20;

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
    pub solver: SolverState,
}

impl Checkpoint {
    /// The fluid time of the state (s).
    pub fn time_s(&self) -> f64 {
        self.t0_s + self.solver.step as f64 * self.dt_s
    }
}

/// The file's bytes for `ck`.
pub fn to_bytes(ck: &Checkpoint) -> Result<Vec<u8>, String> {
    let body = protocol::codec::body_bytes(ck).map_err(|e| format!("encoding the checkpoint: {e}"))?;
    let mut out = Vec::with_capacity(HEADER + body.len() + 4 * (body.len() / BLOCK + 2) + 4);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    drop(body);
    let sums: Vec<u8> = out.chunks(BLOCK).flat_map(|b| crc32fast::hash(b).to_le_bytes()).collect();
    out.extend_from_slice(&sums);
    out.extend_from_slice(&crc32fast::hash(&sums).to_le_bytes());
    Ok(out)
}

/// Decode a checkpoint file's bytes; `name` is the file for the messages.
pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Checkpoint, String> {
    let bad = |m: String| format!("checkpoint {name}: {m}");
    if bytes.is_empty() {
        return Err(bad("the file is empty".into()));
    }
    if bytes.len() < HEADER || bytes[..8] != MAGIC {
        return Err(bad(format!("not an lbm-server checkpoint ({} bytes, no LBMCKPT magic at the start)", bytes.len())));
    }
    let word = |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let format = word(8);
    if format != FORMAT {
        return Err(bad(format!("format {format} is not this server's format {FORMAT}")));
    }
    let body_len = u64::from_le_bytes(std::array::from_fn(|k| bytes[12 + k]));
    let covered = (HEADER as u64).checked_add(body_len).filter(|&c| c < 1 << 48).ok_or_else(|| bad(format!("its header announces a body of {body_len} bytes")))? as usize;
    let blocks = covered.div_ceil(BLOCK);
    let expected = covered + 4 * blocks + 4;
    if bytes.len() != expected {
        let how = if bytes.len() < expected { "truncated" } else { "longer than it says" };
        return Err(bad(format!("{how}: the file holds {} bytes, its header announces {expected}", bytes.len())));
    }
    let sums = &bytes[covered..covered + 4 * blocks];
    if crc32fast::hash(sums) != word(expected - 4) {
        return Err(bad(format!("bytes {covered}-{} (its block checksums) are corrupted", expected - 1)));
    }
    let broken: Vec<String> = (0..blocks)
        .filter(|&b| crc32fast::hash(&bytes[b * BLOCK..((b + 1) * BLOCK).min(covered)]) != word(covered + 4 * b))
        .map(|b| format!("{}-{}", b * BLOCK, ((b + 1) * BLOCK).min(covered) - 1))
        .collect();
    if !broken.is_empty() {
        return Err(bad(format!("corrupted: bytes {} fail their checksum", broken.join(", "))));
    }
    protocol::codec::from_body_bytes(&bytes[HEADER..covered]).map_err(|e| bad(format!("{e}")))
}

/// Write `ck` to `dir/checkpoint.lbm` (via a temporary file and a rename).
pub fn write(dir: &Path, ck: &Checkpoint) -> Result<std::path::PathBuf, String> {
    let bytes = to_bytes(ck)?;
    let tmp = dir.join(format!("{FILE}.tmp"));
    let path = dir.join(FILE);
    std::fs::write(&tmp, &bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))?;
    Ok(path)
}

/// Read a checkpoint file.
pub fn read(path: &Path) -> Result<Checkpoint, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read the checkpoint {}: {e}", path.display()))?;
    from_bytes(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint of `n` solver bytes (several checksum blocks when n > BLOCK).
    fn sample(n: usize) -> Checkpoint {
        let mut scene = BTreeMap::new();
        scene.insert("fluid.surface_tension_n_m".to_string(), "0.072".to_string());
        Checkpoint {
            dims: [4, 5, 6],
            dx_m: 1e-5,
            dt_s: 1e-7,
            t0_s: 0.5,
            origin_m: [0.0, 1.0, 2.0],
            ids: vec![3, 1, 2],
            scene,
            initial_water: 12.5,
            shift: Default::default(),
            solver: SolverState {
                backend: "cpu".into(),
                step: 77,
                books: [1.0, 2.0, 3.0],
                buffers: vec![(0..n).map(|k| (k * 31 % 251) as u8).collect()],
                grains: Vec::new(),
                painted: Vec::new(),
                pending: Vec::new(),
            },
        }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let ck = sample(3 * BLOCK + 17);
        let bytes = to_bytes(&ck).expect("encode");
        let back = from_bytes(&bytes, "x").expect("decode");
        assert_eq!(to_bytes(&back).expect("encode"), bytes);
        assert_eq!((back.solver.step, back.ids.clone(), back.scene.clone()), (77, vec![3, 1, 2], ck.scene));
    }

    /// Any one flipped byte is refused, and the message names the range that holds it.
    #[test]
    fn a_flipped_byte_is_refused_with_its_range() {
        let bytes = to_bytes(&sample(2 * BLOCK + 5)).expect("encode");
        for at in [0, 9, 15, HEADER + 3, BLOCK + 1000, 2 * BLOCK + 10, bytes.len() - 9, bytes.len() - 1] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let m = from_bytes(&bad, "ck.lbm").expect_err("a corrupted checkpoint was accepted");
            assert!(m.starts_with("checkpoint ck.lbm: "), "{m}");
            if (HEADER..bytes.len() - 4 * 4 - 4).contains(&at) {
                let b = at / BLOCK;
                let range = format!("{}-", b * BLOCK);
                assert!(m.contains("corrupted") && m.contains(&range), "byte {at}: {m}");
            }
        }
    }

    #[test]
    fn truncated_empty_and_foreign_files_are_refused() {
        let bytes = to_bytes(&sample(1000)).expect("encode");
        let m = from_bytes(&bytes[..bytes.len() - 3], "c").expect_err("truncated");
        assert!(m.contains("truncated"), "{m}");
        assert!(from_bytes(&[], "c").expect_err("empty").contains("empty"));
        assert!(from_bytes(b"LBMDEM\0\0 something else entirely", "c").expect_err("foreign").contains("not an lbm-server checkpoint"));
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(from_bytes(&longer, "c").expect_err("longer").contains("longer"));
        let mut other = bytes;
        other[8] = 1;
        assert!(from_bytes(&other, "c").expect_err("format").contains("format 1"));
    }
}
