//! The two ends of a session over iceoryx2 shared memory: `ServerLink` (lbm-server) and
//! `ClientLink` (the DEM side).
//!
//! Each direction is a publish-subscribe service plus an event service that wakes the
//! receiver, so nobody spins: a waiting side sleeps in `Listener::timed_wait` and wakes on
//! the peer's notification or after `SLICE`. Between slices it checks that the peer's node
//! is still alive (iceoryx2 marks the node of a killed process dead), asks the caller's hook
//! (the plugin checks Python's signals and the server child there), and enforces the
//! caller's deadline. A dead peer's stale shared memory is removed on the spot.
//!
//! A peer whose process lives but does not run is reported too (crate::peer).
//!
//! Per-step data are written straight into the loaned shared-memory slice (`step`,
//! `send_reply`) and read straight from it (`wait_reply`): no serialisation.

use crate::codec;
use crate::error::{ipc, ProtocolError};
use crate::handshake::{Accepted, ControlReply, ControlRequest, Hello};
use crate::names::{self, Channel};
use crate::peer::{lookup, node_state, stall_timeout_from_env, Watch};
use crate::wire::{GrainLoad, GrainState, ReplyHeader, StepHeader};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

use crate::peer::{PeerState, Svc};

/// Longest sleep between two looks at the peer's liveness and the caller's hook.
pub const SLICE: Duration = Duration::from_millis(100);

/// A caller's check between wait slices (signals, a child process); an error ends the wait.
pub type Hook<'a> = &'a mut dyn FnMut() -> Result<(), ProtocolError>;

/// No check between slices.
pub fn no_hook() -> Result<(), ProtocolError> {
    Ok(())
}

/// Quieten iceoryx2's own logging to errors (it warns on every expected disconnect).
pub fn quiet_logs() {
    set_log_level(LogLevel::Error);
}

fn service_name(session: &str, c: Channel) -> Result<ServiceName, ProtocolError> {
    ServiceName::new(&names::service(session, c)).map_err(|e| ipc(format!("naming service {c:?}"), e))
}

fn make_node(name: &str, signals: SignalHandlingMode) -> Result<Node<Svc>, ProtocolError> {
    let node_name = NodeName::new(name).map_err(|e| ipc("naming the node", e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(signals)
        .create::<Svc>()
        .map_err(|e| ipc(format!("creating node {name}"), e))?;
    // Stale shared memory of processes that died (of any session) goes now.
    node.try_cleanup_dead_nodes();
    Ok(node)
}

fn bytes_service(
    node: &Node<Svc>,
    session: &str,
    c: Channel,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [u8], ()>, ProtocolError> {
    node.service_builder(&service_name(session, c)?)
        .publish_subscribe::<[u8]>()
        .max_publishers(1)
        .max_subscribers(1)
        .open_or_create()
        .map_err(|e| ipc(format!("opening {c:?}"), e))
}

fn bytes_pub(node: &Node<Svc>, session: &str, c: Channel) -> Result<Publisher<Svc, [u8], ()>, ProtocolError> {
    bytes_service(node, session, c)?
        .publisher_builder()
        .initial_max_slice_len(4096)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| ipc(format!("creating the publisher of {c:?}"), e))
}

fn bytes_sub(node: &Node<Svc>, session: &str, c: Channel) -> Result<Subscriber<Svc, [u8], ()>, ProtocolError> {
    bytes_service(node, session, c)?.subscriber_builder().create().map_err(|e| ipc(format!("creating the subscriber of {c:?}"), e))
}

macro_rules! typed_service {
    ($node:expr, $session:expr, $c:expr, $payload:ty, $header:ty) => {
        $node
            .service_builder(&service_name($session, $c)?)
            .publish_subscribe::<[$payload]>()
            .user_header::<$header>()
            .max_publishers(1)
            .max_subscribers(1)
            .open_or_create()
            .map_err(|e| {
                // A peer built with another layout fails here (iceoryx2 compares type names,
                // sizes and alignments).
                if format!("{e:?}").contains("Incompatible") {
                    ProtocolError::Layout(format!("service {:?} exists with other wire types ({e:?})", $c))
                } else {
                    ipc(format!("opening {:?}", $c), e)
                }
            })?
    };
}

fn event_ports(node: &Node<Svc>, session: &str, notify: Channel, listen: Channel) -> Result<(Notifier<Svc>, Listener<Svc>), ProtocolError> {
    let n = node.service_builder(&service_name(session, notify)?).event().open_or_create().map_err(|e| ipc("opening an event", e))?;
    let l = node.service_builder(&service_name(session, listen)?).event().open_or_create().map_err(|e| ipc("opening an event", e))?;
    Ok((
        n.notifier_builder().create().map_err(|e| ipc("creating a notifier", e))?,
        l.listener_builder().create().map_err(|e| ipc("creating a listener", e))?,
    ))
}

/// What both ends share: the node, the control channel and the wake-up events.
struct Common {
    peer: &'static str,
    peer_node: String,
    node: Node<Svc>,
    control_out: Publisher<Svc, [u8], ()>,
    control_in: Subscriber<Svc, [u8], ()>,
    wake_peer: Notifier<Svc>,
    woken: Listener<Svc>,
    /// Whether the peer's node has been seen alive (before that, absent means "not yet").
    peer_seen: bool,
    /// The peer's process, once its node was seen alive.
    peer_pid: Option<i32>,
    stall_timeout: Duration,
    watch: Watch,
}

/// Which end of a session.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    Server,
    Client,
}

impl Common {
    /// The node, control ports and wake-up events of one end; `typed` ports are the ends'.
    fn open(session: &str, role: Role) -> Result<Common, ProtocolError> {
        names::check_session(session)?;
        let server = role == Role::Server;
        let (own, peer_node) = if server {
            (names::server_node(session), names::client_node(session))
        } else {
            (names::client_node(session), names::server_node(session))
        };
        // The server handles SIGINT/SIGTERM (a wait ends with `Interrupted`); the client
        // installs no handler, so that its host (Python) keeps its own.
        let signals = if server { SignalHandlingMode::HandleTerminationRequests } else { SignalHandlingMode::Disabled };
        // A second run under the same id would otherwise fail inside iceoryx2 (a service
        // allows one publisher per end) with a message that names neither.
        if node_state(&own)? == PeerState::Alive {
            return Err(ProtocolError::SessionInUse { id: session.into(), role: if server { "server" } else { "client" }, node: own });
        }
        let node = make_node(&own, signals)?;
        let (out, inn) =
            if server { (Channel::ControlReply, Channel::ControlRequest) } else { (Channel::ControlRequest, Channel::ControlReply) };
        let (notify, listen) = if server { (Channel::WakeClient, Channel::WakeServer) } else { (Channel::WakeServer, Channel::WakeClient) };
        let control_out = bytes_pub(&node, session, out)?;
        let control_in = bytes_sub(&node, session, inn)?;
        let (wake_peer, woken) = event_ports(&node, session, notify, listen)?;
        Ok(Common {
            peer: if server { "DEM client" } else { "lbm-server" },
            peer_node,
            node,
            control_out,
            control_in,
            wake_peer,
            woken,
            peer_seen: false,
            peer_pid: None,
            stall_timeout: stall_timeout_from_env()?,
            watch: Watch::default(),
        })
    }

    fn send_control<T: serde::Serialize>(&self, message: &T) -> Result<usize, ProtocolError> {
        let bytes = codec::encode(message)?;
        let sample = self.control_out.loan_slice_uninit(bytes.len()).map_err(|e| ipc("loaning a control message", e))?;
        let delivered = sample.write_from_slice(&bytes).send().map_err(|e| ipc("sending a control message", e))?;
        self.notify()?;
        Ok(delivered)
    }

    fn notify(&self) -> Result<(), ProtocolError> {
        self.wake_peer.notify().map_err(|e| ipc("waking the peer", e))?;
        Ok(())
    }

    fn take_control<T: serde::de::DeserializeOwned>(&self) -> Result<Option<T>, ProtocolError> {
        match self.control_in.receive().map_err(|e| ipc("receiving a control message", e))? {
            Some(sample) => codec::decode(sample.payload()).map(Some),
            None => Ok(None),
        }
    }

    /// Check the peer and the termination signals between two slices.
    fn check(&mut self, hook: Hook) -> Result<(), ProtocolError> {
        // Only a node that handles termination requests (the server's) reports them here.
        if self.node.signal_handling_mode() == SignalHandlingMode::HandleTerminationRequests && self.node.wait(Duration::ZERO).is_err() {
            return Err(ProtocolError::Interrupted);
        }
        hook()?;
        match lookup(&self.peer_node)? {
            (PeerState::Alive, pid) => {
                self.peer_seen = true;
                self.peer_pid = pid.or(self.peer_pid);
                let owes_answer = self.peer == "lbm-server";
                if let Some(detail) = self.peer_pid.and_then(|pid| self.watch.stalled(pid, self.stall_timeout, owes_answer)) {
                    return Err(ProtocolError::PeerGone { peer: self.peer, detail });
                }
            }
            (PeerState::Dead, _) => {
                return Err(ProtocolError::PeerGone {
                    peer: self.peer,
                    detail: format!("its process died (node {} is dead; its shared memory was removed)", self.peer_node),
                })
            }
            (PeerState::Absent, _) if self.peer_seen => {
                return Err(ProtocolError::PeerGone { peer: self.peer, detail: format!("node {} closed", self.peer_node) })
            }
            (PeerState::Absent, _) => {}
        }
        Ok(())
    }

    /// Wait until `poll` yields, the deadline passes, or the peer dies.
    fn wait<T>(
        &mut self,
        what: &str,
        deadline: Option<Duration>,
        hook: Hook,
        mut poll: impl FnMut(&mut Self) -> Result<Option<T>, ProtocolError>,
    ) -> Result<T, ProtocolError> {
        let start = Instant::now();
        let mut checked = Instant::now();
        self.watch = Watch::default();
        loop {
            if let Some(v) = poll(self)? {
                return Ok(v);
            }
            let slice = match deadline {
                Some(d) => {
                    let left = d.saturating_sub(start.elapsed());
                    if left.is_zero() {
                        return Err(ProtocolError::Timeout { what: what.into(), seconds: d.as_secs_f64() });
                    }
                    left.min(SLICE)
                }
                None => SLICE,
            };
            // A signal (Ctrl-C in the host) interrupts the wait: look at once, so that the
            // hook lets the host handle it.
            let interrupted = match self.woken.timed_wait(|_| {}, slice) {
                Ok(_) => false,
                Err(ListenerWaitError::InterruptSignal) => true,
                Err(e) => return Err(ipc("waiting for the peer", e)),
            };
            // Wake-ups without data (a port of the peer opening or closing) must not put off
            // the liveness check.
            if interrupted || checked.elapsed() >= SLICE {
                if let Some(v) = poll(self)? {
                    return Ok(v);
                }
                self.check(hook)?;
                checked = Instant::now();
            }
        }
    }
}

/// What a server receives.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    Step(StepHeader, Vec<GrainState>),
    Goodbye(String),
}

/// The lbm-server end of a session.
pub struct ServerLink {
    common: Common,
    step_in: Subscriber<Svc, [GrainState], StepHeader>,
    reply_out: Publisher<Svc, [GrainLoad], ReplyHeader>,
}

impl ServerLink {
    /// How long the peer may stay stopped (or, the server, busy without CPU time) before a
    /// wait on it ends with `PeerGone` (default `STALL_TIMEOUT` or $LBMDEM_STALL_TIMEOUT_S).
    pub fn set_stall_timeout(&mut self, limit: Duration) {
        self.common.stall_timeout = limit;
    }

    /// Create the server's node and ports. SIGINT/SIGTERM end a wait with `Interrupted`.
    pub fn open(session: &str) -> Result<ServerLink, ProtocolError> {
        let common = Common::open(session, Role::Server)?;
        let step_in = typed_service!(common.node, session, Channel::StepRequest, GrainState, StepHeader)
            .subscriber_builder()
            .create()
            .map_err(|e| ipc("creating the step subscriber", e))?;
        let reply_out = typed_service!(common.node, session, Channel::StepReply, GrainLoad, ReplyHeader)
            .publisher_builder()
            .initial_max_slice_len(1024)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ipc("creating the reply publisher", e))?;
        Ok(ServerLink { common, step_in, reply_out })
    }

    /// Wait for the client's hello. A message that is not a hello, or one of another
    /// version, is an error (the caller refuses the session with it).
    pub fn wait_hello(&mut self, deadline: Duration, hook: Hook) -> Result<Hello, ProtocolError> {
        let req: ControlRequest = self.common.wait("hello", Some(deadline), hook, |c| c.take_control())?;
        // The client's node exists once it has spoken: from now on, absent means gone.
        self.common.peer_seen = true;
        match req {
            ControlRequest::Hello(h) => Ok(*h),
            ControlRequest::Goodbye { reason } => Err(ProtocolError::Unexpected(format!("goodbye before hello: {reason}"))),
        }
    }

    pub fn reply_control(&mut self, reply: &ControlReply) -> Result<(), ProtocolError> {
        self.common.send_control(reply).map(|_| ())
    }

    /// Tell a client that sent a message we could not read why, without decoding it.
    pub fn refuse(&mut self, reason: &str) -> Result<(), ProtocolError> {
        self.reply_control(&ControlReply::Refused { reason: reason.into() })
    }

    /// Wait for the next step or a goodbye (no deadline: the DEM may think for a long time;
    /// a dead client ends the wait).
    pub fn wait_request(&mut self, hook: Hook) -> Result<Request, ProtocolError> {
        let step_in = &self.step_in;
        self.common.wait("step request", None, hook, |c| {
            if let Some(s) = step_in.receive().map_err(|e| ipc("receiving a step", e))? {
                return Ok(Some(Request::Step(*s.user_header(), s.payload().to_vec())));
            }
            match c.take_control::<ControlRequest>()? {
                Some(ControlRequest::Goodbye { reason }) => Ok(Some(Request::Goodbye(reason))),
                Some(ControlRequest::Hello(_)) => Err(ProtocolError::Unexpected("a second hello in one session".into())),
                None => Ok(None),
            }
        })
    }

    /// Send a reply with `loads.len()` loads (none for an error).
    pub fn send_reply(&mut self, header: &ReplyHeader, loads: &[GrainLoad]) -> Result<(), ProtocolError> {
        let mut sample = self.reply_out.loan_slice_uninit(loads.len()).map_err(|e| ipc("loaning a reply", e))?;
        *sample.user_header_mut() = *header;
        let delivered = sample.write_from_slice(loads).send().map_err(|e| ipc("sending a reply", e))?;
        self.common.notify()?;
        if delivered == 0 {
            return Err(ProtocolError::PeerGone { peer: "DEM client", detail: "no subscriber took the reply".into() });
        }
        Ok(())
    }

    /// After a refusal or an error reply: stay until the client has read it and said
    /// goodbye, or has gone, or `deadline` passed. (iceoryx2 drops what a publisher sent
    /// when the publisher goes away before the subscriber took it.)
    pub fn linger(&mut self, deadline: Duration) {
        let step_in = &self.step_in;
        let r = self.common.wait("goodbye", Some(deadline), &mut no_hook, |c| {
            while step_in.receive().map_err(|e| ipc("receiving a step", e))?.is_some() {}
            match c.take_control::<ControlRequest>() {
                Ok(Some(ControlRequest::Goodbye { .. })) => Ok(Some(())),
                _ => Ok(None),
            }
        });
        if r.is_ok() {
            let _ = self.reply_control(&ControlReply::Bye);
        }
    }

    /// Whether the client's node is alive now.
    pub fn client_state(&self) -> Result<PeerState, ProtocolError> {
        node_state(&self.common.peer_node)
    }
}

/// The DEM end of a session.
pub struct ClientLink {
    common: Common,
    step_out: Publisher<Svc, [GrainState], StepHeader>,
    reply_in: Subscriber<Svc, [GrainLoad], ReplyHeader>,
    grains: usize,
}

impl ClientLink {
    /// How long the peer may stay stopped (or, the server, busy without CPU time) before a
    /// wait on it ends with `PeerGone` (default `STALL_TIMEOUT` or $LBMDEM_STALL_TIMEOUT_S).
    pub fn set_stall_timeout(&mut self, limit: Duration) {
        self.common.stall_timeout = limit;
    }

    /// Create the client's node and ports; the server may start before or after. iceoryx2
    /// installs no signal handler here, so the host (Python) keeps its own.
    pub fn open(session: &str) -> Result<ClientLink, ProtocolError> {
        let common = Common::open(session, Role::Client)?;
        let step_out = typed_service!(common.node, session, Channel::StepRequest, GrainState, StepHeader)
            .publisher_builder()
            .initial_max_slice_len(1024)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ipc("creating the step publisher", e))?;
        let reply_in = typed_service!(common.node, session, Channel::StepReply, GrainLoad, ReplyHeader)
            .subscriber_builder()
            .create()
            .map_err(|e| ipc("creating the reply subscriber", e))?;
        Ok(ClientLink { common, step_out, reply_in, grains: 0 })
    }

    /// Send the hello (again every slice until the server's subscriber has it) and wait
    /// for the answer. A refusal is `Refused` with the server's reason.
    pub fn handshake(&mut self, hello: &Hello, deadline: Duration, hook: Hook) -> Result<Accepted, ProtocolError> {
        let message = ControlRequest::Hello(Box::new(hello.clone()));
        let mut sent = false;
        let reply: ControlReply = self.common.wait("handshake reply", Some(deadline), hook, |c| {
            if !sent {
                sent = c.send_control(&message)? > 0;
            }
            c.take_control()
        })?;
        self.common.peer_seen = true;
        match reply {
            ControlReply::Accepted(a) => {
                self.grains = hello.grains.len();
                Ok(*a)
            }
            ControlReply::Refused { reason } => {
                // Let the server go (it waits for this before exiting).
                let _ = self.common.send_control(&ControlRequest::Goodbye { reason: "refused".into() });
                Err(ProtocolError::Refused(reason))
            }
            ControlReply::Bye => Err(ProtocolError::Unexpected("the server said bye during the handshake".into())),
        }
    }

    /// Send one step request: the header and `grain_count` states made by `state(i)`,
    /// written straight into shared memory.
    pub fn step(&mut self, header: &StepHeader, mut state: impl FnMut(usize) -> GrainState) -> Result<(), ProtocolError> {
        let n = header.grain_count as usize;
        let mut sample = self.step_out.loan_slice_uninit(n).map_err(|e| ipc("loaning a step", e))?;
        *sample.user_header_mut() = *header;
        let delivered = sample.write_from_fn(&mut state).send().map_err(|e| ipc("sending a step", e))?;
        self.common.notify()?;
        if delivered == 0 {
            return Err(ProtocolError::PeerGone { peer: "lbm-server", detail: "no subscriber took the step request".into() });
        }
        Ok(())
    }

    /// Wait for the reply and hand its header and loads to `read` while they are in shared
    /// memory.
    pub fn wait_reply<R>(
        &mut self,
        deadline: Option<Duration>,
        hook: Hook,
        read: impl FnOnce(&ReplyHeader, &[GrainLoad]) -> R,
    ) -> Result<R, ProtocolError> {
        let reply_in = &self.reply_in;
        let mut read = Some(read);
        self.common.wait("step reply", deadline, hook, |_| match reply_in.receive().map_err(|e| ipc("receiving a reply", e))? {
            Some(s) => Ok(read.take().map(|f| f(s.user_header(), s.payload()))),
            None => Ok(None),
        })
    }

    /// After an error reply: tell the server it was read (it then exits), without waiting.
    pub fn acknowledge_error(&mut self) {
        let _ = self.common.send_control(&ControlRequest::Goodbye { reason: "error reply read".into() });
    }

    /// End the session: send a goodbye and wait (up to `deadline`) for the server's bye.
    pub fn goodbye(&mut self, reason: &str, deadline: Duration) -> Result<(), ProtocolError> {
        self.common.send_control(&ControlRequest::Goodbye { reason: reason.into() })?;
        let reply: ControlReply = self.common.wait("bye", Some(deadline), &mut no_hook, |c| c.take_control())?;
        match reply {
            ControlReply::Bye => Ok(()),
            other => Err(ProtocolError::Unexpected(format!("{other:?} in answer to goodbye"))),
        }
    }

    /// Whether the server's node is alive now.
    pub fn server_state(&self) -> Result<PeerState, ProtocolError> {
        node_state(&self.common.peer_node)
    }

    /// Grains declared in the handshake.
    pub fn grains(&self) -> usize {
        self.grains
    }
}
