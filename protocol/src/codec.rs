//! Bytes of a control message: an 8-byte magic, the protocol version (u32, little endian),
//! then the message in bincode 2 (standard configuration, through serde). This is the only
//! module that knows bincode.
//!
//! The version comes before the body so that a peer of another version is told so plainly,
//! instead of failing to decode a body whose shape changed.

use crate::error::ProtocolError;
use crate::PROTOCOL_VERSION;
use serde::de::DeserializeOwned;
use serde::Serialize;

pub const MAGIC: [u8; 8] = *b"LBMDEM\0\0";
const PREFIX: usize = 12;
/// Largest control message decoded (a scene and a 10^6-grain list fit easily).
pub const MAX_MESSAGE: usize = 256 << 20;

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_MESSAGE>()
}

pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, ProtocolError> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    let body = bincode::serde::encode_to_vec(message, config()).map_err(|e| ProtocolError::Codec(format!("encoding: {e}")))?;
    out.extend_from_slice(&body);
    Ok(out)
}

pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ProtocolError> {
    if bytes.len() < PREFIX || bytes[..8] != MAGIC {
        return Err(ProtocolError::Codec(format!("not an lbmdem control message ({} bytes, no LBMDEM magic at the start)", bytes.len())));
    }
    let theirs = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if theirs != PROTOCOL_VERSION {
        return Err(ProtocolError::Version { ours: PROTOCOL_VERSION, theirs });
    }
    let (value, used) =
        bincode::serde::decode_from_slice(&bytes[PREFIX..], config()).map_err(|e| ProtocolError::Codec(format!("decoding: {e}")))?;
    if PREFIX + used != bytes.len() {
        return Err(ProtocolError::Codec(format!("{} trailing bytes after the message", bytes.len() - PREFIX - used)));
    }
    Ok(value)
}

/// A value in bincode alone: no magic, no version, no size limit. For files that frame
/// and check their bytes themselves (lbm-server's checkpoints, which outgrow MAX_MESSAGE).
pub fn body_bytes<T: Serialize>(value: &T) -> Result<Vec<u8>, ProtocolError> {
    bincode::serde::encode_to_vec(value, bincode::config::standard()).map_err(|e| ProtocolError::Codec(format!("encoding: {e}")))
}

/// The value of `body_bytes`, which must fill `bytes` exactly.
pub fn from_body_bytes<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ProtocolError> {
    let (value, used) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map_err(|e| ProtocolError::Codec(format!("decoding: {e}")))?;
    if used != bytes.len() {
        return Err(ProtocolError::Codec(format!("{} trailing bytes after the value", bytes.len() - used)));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::handshake::{ControlRequest, GrainSpec, Hello};

    fn hello() -> Hello {
        let g = GrainSpec {
            id: 7,
            radius_m: 1e-4,
            material: 0,
            position_m: [1.0, 2.0, 3.0],
            velocity_m_s: [0.0; 3],
            angular_velocity_rad_s: [0.0, 0.0, 1.5],
        };
        Hello::new("s1", "test", "[domain]\n".into(), vec![g])
    }

    #[test]
    fn hello_round_trips() {
        let m = ControlRequest::Hello(Box::new(hello()));
        let bytes = encode(&m).expect("encode");
        assert_eq!(decode::<ControlRequest>(&bytes).expect("decode"), m);
    }

    #[test]
    fn other_version_is_named() {
        let mut bytes = encode(&ControlRequest::Goodbye { reason: "x".into() }).expect("encode");
        bytes[8..12].copy_from_slice(&(PROTOCOL_VERSION + 1).to_le_bytes());
        match decode::<ControlRequest>(&bytes) {
            Err(ProtocolError::Version { ours, theirs }) => assert_eq!((ours, theirs), (PROTOCOL_VERSION, PROTOCOL_VERSION + 1)),
            other => panic!("expected a version error, got {other:?}"),
        }
    }

    #[test]
    fn garbage_and_truncation_are_errors() {
        assert!(decode::<ControlRequest>(b"hello").is_err());
        let bytes = encode(&ControlRequest::Hello(Box::new(hello()))).expect("encode");
        assert!(decode::<ControlRequest>(&bytes[..bytes.len() - 3]).is_err());
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(decode::<ControlRequest>(&longer).is_err());
    }
}
