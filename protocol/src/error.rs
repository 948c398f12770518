//! Errors of the protocol and its transport. Each says what failed and, where it helps, what
//! to do about it.

#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("invalid session id {id:?}: {detail}")]
    BadSession { id: String, detail: String },
    #[error(
        "session id {id:?} is in use: the {role} node {node} of another run is alive; give this run another session id, \
         or end that run first"
    )]
    SessionInUse { id: String, role: &'static str, node: String },
    #[error("iceoryx2 failed while {during}: {detail}")]
    Ipc { during: String, detail: String },
    #[error("control message: {0}")]
    Codec(String),
    #[error(
        "protocol version mismatch: this side speaks version {ours}, the peer speaks version {theirs}; build lbm-server and \
         the lbmdem module from the same source"
    )]
    Version { ours: u32, theirs: u32 },
    #[error("wire layout mismatch: {0}; build lbm-server and the lbmdem module from the same source")]
    Layout(String),
    #[error("the peer ({peer}) is gone: {detail}")]
    PeerGone { peer: &'static str, detail: String },
    #[error("no {what} from the peer within {seconds:.1} s")]
    Timeout { what: String, seconds: f64 },
    #[error("interrupted by a termination signal")]
    Interrupted,
    #[error("the server refused the session: {0}")]
    Refused(String),
    #[error("unexpected message: {0}")]
    Unexpected(String),
}

pub(crate) fn ipc(during: impl Into<String>, e: impl std::fmt::Debug) -> ProtocolError {
    ProtocolError::Ipc { during: during.into(), detail: format!("{e:?}") }
}
