//! The checkpoint file, for `lbm-server run` (run::RunCheckpoint) and coupled sessions
//! (server::checkpoint): a value of the caller's type, framed and checksummed. Layout
//! (integers little endian):
//!
//! | bytes | what |
//! |---|---|
//! | 0-7 | the kind's magic (`SESSION`, `RUN`) |
//! | 8-11 | `FORMAT` |
//! | 12-19 | length L of the body |
//! | 20 to 20 + L | the body: the value in bincode (protocol::codec::body_bytes) |
//! | then 4 per block | CRC-32 of each `BLOCK` bytes of everything above |
//! | last 4 | CRC-32 of the block checksums |
//!
//! The block checksums let a refusal name the corrupted byte range; the body has no size
//! limit. Written to `NAME.tmp` and renamed over the old file, so that a run killed while
//! writing keeps its last checkpoint.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The checkpoint's name in a run's or a session's output folder.
pub const FILE: &str = "checkpoint.lbm";
/// Bumped when the layout or the fields of a kind's value change meaning.
pub const FORMAT: u32 = 3;
/// A coupled session's checkpoint (server::checkpoint::Checkpoint).
pub const SESSION: [u8; 8] = *b"LBMCKPT\0";
/// A standalone run's checkpoint (run::RunCheckpoint).
pub const RUN: [u8; 8] = *b"LBMCKRUN";
const HEADER: usize = 20;
/// Bytes per checksum block.
pub const BLOCK: usize = 1 << 20;

fn kind(magic: &[u8]) -> &'static str {
    if magic == SESSION {
        "a coupled session's checkpoint (lbm-server serve)"
    } else if magic == RUN {
        "a checkpoint of lbm-server run"
    } else {
        "not an lbm-server checkpoint"
    }
}

/// The file's bytes for `value`, of the kind `magic`.
pub fn to_bytes<T: Serialize>(magic: [u8; 8], value: &T) -> Result<Vec<u8>, String> {
    let body = protocol::codec::body_bytes(value).map_err(|e| format!("encoding the checkpoint: {e}"))?;
    let mut out = Vec::with_capacity(HEADER + body.len() + 4 * (body.len() / BLOCK + 2) + 4);
    out.extend_from_slice(&magic);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    drop(body);
    let sums: Vec<u8> = out.chunks(BLOCK).flat_map(|b| crc32fast::hash(b).to_le_bytes()).collect();
    out.extend_from_slice(&sums);
    out.extend_from_slice(&crc32fast::hash(&sums).to_le_bytes());
    Ok(out)
}

/// Decode a checkpoint file's bytes of the kind `magic`; `name` is the file, for the messages.
pub fn from_bytes<T: DeserializeOwned>(magic: [u8; 8], bytes: &[u8], name: &str) -> Result<T, String> {
    let bad = |m: String| format!("checkpoint {name}: {m}");
    if bytes.is_empty() {
        return Err(bad("the file is empty".into()));
    }
    if bytes.len() < HEADER || bytes[..8] != magic {
        let what = if bytes.len() >= 8 { kind(&bytes[..8]) } else { "not an lbm-server checkpoint" };
        return Err(bad(format!("{what} ({} bytes), not {}", bytes.len(), kind(&magic))));
    }
    let word = |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let format = word(8);
    if format != FORMAT {
        return Err(bad(format!("format {format} is not this server's format {FORMAT}")));
    }
    let body_len = u64::from_le_bytes(std::array::from_fn(|k| bytes[12 + k]));
    let covered = (HEADER as u64)
        .checked_add(body_len)
        .filter(|&c| c < 1 << 48)
        .ok_or_else(|| bad(format!("its header announces a body of {body_len} bytes")))? as usize;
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

/// Write `bytes` to `path` via `path.tmp` and a rename.
pub fn write(path: &Path, bytes: &[u8]) -> Result<PathBuf, String> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))?;
    Ok(path.to_path_buf())
}

/// Write `value` as a checkpoint of kind `magic` to `path` (`to_bytes`, `write`).
pub fn save<T: Serialize>(magic: [u8; 8], path: &Path, value: &T) -> Result<PathBuf, String> {
    write(path, &to_bytes(magic, value)?)
}

/// Read and decode the checkpoint of kind `magic` at `path`.
pub fn read<T: DeserializeOwned>(magic: [u8; 8], path: &Path) -> Result<T, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read the checkpoint {}: {e}", path.display()))?;
    from_bytes(magic, &bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A value of `n` bytes (several checksum blocks when n > BLOCK).
    fn sample(n: usize) -> (u64, Vec<u8>) {
        (77, (0..n).map(|k| (k * 31 % 251) as u8).collect())
    }
    type Sample = (u64, Vec<u8>);

    #[test]
    fn round_trips_bit_for_bit() {
        let v = sample(3 * BLOCK + 17);
        let bytes = to_bytes(RUN, &v).expect("encode");
        let back: Sample = from_bytes(RUN, &bytes, "x").expect("decode");
        assert_eq!(back, v);
        assert_eq!(to_bytes(RUN, &back).expect("encode"), bytes);
    }

    /// Any one flipped byte is refused, and the message names the range that holds it.
    #[test]
    fn a_flipped_byte_is_refused_with_its_range() {
        let bytes = to_bytes(SESSION, &sample(2 * BLOCK + 5)).expect("encode");
        for at in [0, 9, 15, HEADER + 3, BLOCK + 1000, 2 * BLOCK + 10, bytes.len() - 9, bytes.len() - 1] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let m = from_bytes::<Sample>(SESSION, &bad, "ck.lbm").expect_err("a corrupted checkpoint was accepted");
            assert!(m.starts_with("checkpoint ck.lbm: "), "{m}");
            if (HEADER..bytes.len() - 4 * 3 - 4).contains(&at) {
                let b = at / BLOCK;
                let range = format!("{}-", b * BLOCK);
                assert!(m.contains("corrupted") && m.contains(&range), "byte {at}: {m}");
            }
        }
    }

    #[test]
    fn truncated_empty_foreign_and_other_kinds_are_refused() {
        let bytes = to_bytes(SESSION, &sample(1000)).expect("encode");
        let m = from_bytes::<Sample>(SESSION, &bytes[..bytes.len() - 3], "c").expect_err("truncated");
        assert!(m.contains("truncated"), "{m}");
        assert!(from_bytes::<Sample>(SESSION, &[], "c").expect_err("empty").contains("empty"));
        let m = from_bytes::<Sample>(SESSION, b"LBMDEM\0\0 something else entirely", "c").expect_err("foreign");
        assert!(m.contains("not an lbm-server checkpoint"), "{m}");
        let m = from_bytes::<Sample>(RUN, &bytes, "c").expect_err("other kind");
        assert!(m.contains("a coupled session's checkpoint") && m.contains("not a checkpoint of lbm-server run"), "{m}");
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(from_bytes::<Sample>(SESSION, &longer, "c").expect_err("longer").contains("longer"));
        let mut other = bytes;
        other[8] = 1;
        assert!(from_bytes::<Sample>(SESSION, &other, "c").expect_err("format").contains("format 1"));
    }
}
