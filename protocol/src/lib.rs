//! Wire protocol between a DEM code (YADE through `lbmdem`) and `lbm-server`.
//!
//! Only the version lives here for now: the grain-state and load types, the step header,
//! the handshake and the iceoryx2 service names are defined by the bridge issue, and
//! nothing in this crate pretends to implement them before then.

/// Protocol version; bumped on any change of a wire type's layout or meaning.
pub const PROTOCOL_VERSION: u32 = 0;
