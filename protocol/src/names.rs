//! iceoryx2 service and node names, all derived from the session id, so two sessions on one
//! machine never share a port.

use crate::error::ProtocolError;

/// Longest session id: iceoryx2 service names are bounded (255 bytes) and ours add a prefix
/// and a suffix to the id.
pub const SESSION_MAX: usize = 64;

/// Check a session id: 1 to 64 characters from [A-Za-z0-9_-].
pub fn check_session(id: &str) -> Result<(), ProtocolError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
    if id.is_empty() || id.len() > SESSION_MAX || !id.chars().all(ok_char) {
        return Err(ProtocolError::BadSession {
            id: id.to_string(),
            detail: format!("a session id is 1 to {SESSION_MAX} characters from A-Z, a-z, 0-9, '-' and '_'"),
        });
    }
    Ok(())
}

/// The services of one session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Client -> server, bincode control messages (handshake, goodbye).
    ControlRequest,
    /// Server -> client, bincode control replies.
    ControlReply,
    /// Client -> server, `StepHeader` + `[GrainState]`.
    StepRequest,
    /// Server -> client, `ReplyHeader` + `[GrainLoad]`.
    StepReply,
    /// Event: the client wrote something for the server.
    WakeServer,
    /// Event: the server wrote something for the client.
    WakeClient,
}

impl Channel {
    pub const ALL: [Channel; 6] = [
        Channel::ControlRequest,
        Channel::ControlReply,
        Channel::StepRequest,
        Channel::StepReply,
        Channel::WakeServer,
        Channel::WakeClient,
    ];

    fn suffix(self) -> &'static str {
        match self {
            Channel::ControlRequest => "control/request",
            Channel::ControlReply => "control/reply",
            Channel::StepRequest => "step/request",
            Channel::StepReply => "step/reply",
            Channel::WakeServer => "wake/server",
            Channel::WakeClient => "wake/client",
        }
    }
}

/// Prefix of every service of a session: `lbmdem/<session>/`.
pub fn session_prefix(session: &str) -> String {
    format!("lbmdem/{session}/")
}

/// `lbmdem/<session>/step/request` and so on.
pub fn service(session: &str, channel: Channel) -> String {
    format!("{}{}", session_prefix(session), channel.suffix())
}

/// Node name of the server of a session.
pub fn server_node(session: &str) -> String {
    format!("lbmdem-server-{session}")
}

/// Node name of the client (the DEM side) of a session.
pub fn client_node(session: &str) -> String {
    format!("lbmdem-client-{session}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sessions_are_checked() {
        assert!(check_session("run-42_a").is_ok());
        for bad in ["", "a/b", "a b", "é", &"x".repeat(SESSION_MAX + 1)] {
            assert!(check_session(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn names_of_two_sessions_differ_everywhere() {
        for c in Channel::ALL {
            assert_ne!(service("a", c), service("b", c));
            assert!(service("a", c).starts_with(&session_prefix("a")));
        }
        // No session's prefix is a prefix of another's ("a" vs "ab").
        assert!(!service("ab", Channel::StepRequest).starts_with(&session_prefix("a")));
        assert_ne!(server_node("a"), client_node("a"));
    }
}
