//! Wire protocol between a DEM code (YADE through `lbmdem`) and `lbm-server`.
//!
//! - `wire`: the fixed-layout (`#[repr(C)]`, iceoryx2 `ZeroCopySend`) per-step types, SI.
//! - `handshake`: the control messages that open and close a session (serde).
//! - `codec`: their bytes (magic + version + bincode 2); the only module that knows bincode.
//! - `names`: session ids and the iceoryx2 service and node names derived from them.
//! - `peer`: whether the other end's node is alive and its process runs (stalls).
//! - `transport`: both ends over iceoryx2, with event-driven waits, deadlines and dead-peer
//!   detection.
//! - `client`: the DEM end of a whole session (start the server, hello, exchanges, close),
//!   shared by the Python module and the C interface (protocol/capi).
//!
//! docs/protocol.md describes the same for implementers of another DEM code.

pub mod client;
pub mod codec;
pub mod error;
pub mod handshake;
pub mod names;
pub mod peer;
pub mod transport;
pub mod wire;

pub use error::ProtocolError;

/// Protocol version; bumped on any change of a wire type's layout or meaning.
pub const PROTOCOL_VERSION: u32 = 5;
