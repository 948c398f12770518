//! The peer as seen from one end of a session: whether its iceoryx2 node is alive, dead
//! (its process killed; the stale shared memory is removed on the spot) or absent, and
//! whether its live process runs.
//!
//! A peer whose process lives but does not run is reported too (`Watch`): one stopped
//! (SIGSTOP, a debugger) for `stall_timeout`, or a server that uses no CPU time for that long
//! while the client waits on it. A slow but live server keeps using CPU, so a long interval
//! or water analysis is never taken for a stall; a DEM code idle at a prompt between two
//! exchanges is not stalled either (only its stop counts). Read from /proc (Linux).

use crate::error::{ipc, ProtocolError};
use crate::names;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

// The thread-safe flavour: its ports are Send, so the Python module can wait on them with the
// GIL released.
pub(crate) type Svc = ipc_threadsafe::Service;

/// How long a peer may stay stopped, or a server busy without CPU time, before the wait on
/// it ends: `LBMDEM_STALL_TIMEOUT_S` (seconds), else this; `set_stall_timeout` on either end.
pub const STALL_TIMEOUT: Duration = Duration::from_secs(60);

/// How a peer's node looks from here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeerState {
    Alive,
    /// Its process died without cleaning up (killed); its resources were removed now.
    Dead,
    /// No node of that name (not started yet, or it ended cleanly).
    Absent,
}

/// State of the node named `name`, removing its stale resources if it is dead.
pub fn node_state(name: &str) -> Result<PeerState, ProtocolError> {
    Ok(lookup(name)?.0)
}

/// `node_state`, and the process id of a live node.
pub(crate) fn lookup(name: &str) -> Result<(PeerState, Option<i32>), ProtocolError> {
    use iceoryx2::node::NodeView;
    let mut state = PeerState::Absent;
    let mut pid = None;
    Node::<Svc>::list(Config::global_config(), |n| {
        let named = |d: &Option<iceoryx2::node::NodeDetails>| d.as_ref().is_some_and(|d| d.name().as_str() == name);
        match n {
            NodeState::Alive(v) if named(v.details()) => {
                state = PeerState::Alive;
                pid = v.id().pid::<Svc>().ok().map(|p| p.value());
                CallbackProgression::Stop
            }
            NodeState::Dead(v) if named(iceoryx2::node::NodeView::details(&v)) => {
                state = PeerState::Dead;
                // Best effort: another process may be cleaning it up at the same time.
                let _ = v.try_remove_stale_resources();
                CallbackProgression::Stop
            }
            _ => CallbackProgression::Continue,
        }
    })
    .map_err(|e| ipc("listing nodes", e))?;
    Ok((state, pid))
}

/// A process's scheduler state (R, S, D, T, ...) and CPU time used (clock ticks), from
/// /proc/PID/stat; None where that cannot be read.
fn process_stat(pid: i32) -> Option<(char, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &text[text.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let state = f.first()?.chars().next()?;
    let (utime, stime) = (f.get(11)?.parse::<u64>().ok()?, f.get(12)?.parse::<u64>().ok()?);
    Some((state, utime + stime))
}

/// What a wait has seen of the peer's process (see the module comment).
#[derive(Default)]
pub(crate) struct Watch {
    stopped_since: Option<Instant>,
    cpu: Option<(u64, Instant)>,
}

impl Watch {
    /// Why the live peer `pid` counts as stalled after `limit`, if it does (see the module
    /// comment); `owes_answer`: the peer is the server, which owes an answer whenever the
    /// other side waits on it.
    pub fn stalled(&mut self, pid: i32, limit: Duration, owes_answer: bool) -> Option<String> {
        let (state, cpu) = process_stat(pid)?;
        let now = Instant::now();
        if matches!(state, 'T' | 't') {
            let since = *self.stopped_since.get_or_insert(now);
            return (now - since >= limit).then(|| {
                format!(
                    "its process (pid {pid}) has been stopped for {:.1} s (SIGSTOP, or a debugger); `kill -CONT {pid}` continues it",
                    limit.as_secs_f64()
                )
            });
        }
        self.stopped_since = None;
        if !owes_answer {
            return None;
        }
        match self.cpu {
            Some((used, since)) if used == cpu => (now - since >= limit).then(|| {
                format!(
                    "its process (pid {pid}) has used no CPU time for {:.1} s while its answer is due (deadlocked?)",
                    limit.as_secs_f64()
                )
            }),
            _ => {
                self.cpu = Some((cpu, now));
                None
            }
        }
    }
}

/// The stall timeout from the environment, or the default.
pub(crate) fn stall_timeout_from_env() -> Result<Duration, ProtocolError> {
    match std::env::var("LBMDEM_STALL_TIMEOUT_S") {
        Err(_) => Ok(STALL_TIMEOUT),
        Ok(v) => match v.trim().parse::<f64>() {
            Ok(s) if s > 0.0 && s.is_finite() => Ok(Duration::from_secs_f64(s)),
            _ => Err(ProtocolError::Unexpected(format!("LBMDEM_STALL_TIMEOUT_S={v:?} is not a positive number of seconds"))),
        },
    }
}

/// Whether anything of `session` is left in shared memory: a node of either side (alive or
/// dead) or a service. Dead nodes found are cleaned up first.
pub fn session_leftovers(session: &str) -> Result<Vec<String>, ProtocolError> {
    let mut left = Vec::new();
    for (role, name) in [("server", names::server_node(session)), ("client", names::client_node(session))] {
        match node_state(&name)? {
            PeerState::Alive => left.push(format!("{role} node {name} (alive)")),
            // node_state removed it; look again.
            PeerState::Dead => {
                if node_state(&name)? != PeerState::Absent {
                    left.push(format!("{role} node {name} (dead, not removable)"));
                }
            }
            PeerState::Absent => {}
        }
    }
    let prefix = names::session_prefix(session);
    Svc::list(Config::global_config(), |s| {
        let n = s.static_details.name().as_str().to_string();
        if n.starts_with(&prefix) {
            left.push(format!("service {n}"));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ipc("listing services", e))?;
    Ok(left)
}
