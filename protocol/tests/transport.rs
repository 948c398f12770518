//! Both ends of a session in one process (two iceoryx2 nodes): a round trip carries every
//! field unchanged, sessions do not cross, and a peer that goes away ends the other's wait.

use protocol::handshake::{Accepted, ControlReply, GrainSpec, Hello};
use protocol::peer::session_leftovers;
use protocol::transport::{no_hook, ClientLink, Request, ServerLink};
use protocol::wire::{GrainLoad, GrainState, ReplyHeader, StepHeader};
use protocol::ProtocolError;
use std::time::{Duration, Instant};

fn session(tag: &str) -> String {
    format!("test-{tag}-{}", std::process::id())
}

fn accepted(key: u64) -> Accepted {
    Accepted {
        protocol_version: protocol::PROTOCOL_VERSION,
        server: "test".into(),
        session_key: key,
        dx_m: 1e-5,
        dt_s: 1e-6,
        lattice: [8, 8, 8],
        origin_m: [0.0; 3],
        size_m: [8e-5; 3],
        periodic: [true; 3],
        grains: 2,
        memory_bytes: 0,
        water_density_kg_m3: 1000.0,
        water_viscosity_m2_s: 1e-6,
    }
}

fn hello(s: &str, n: usize) -> Hello {
    let grains = (0..n)
        .map(|i| GrainSpec {
            id: i as u64 + 10,
            radius_m: 2e-5,
            material: 0,
            position_m: [i as f64; 3],
            velocity_m_s: [0.0; 3],
            angular_velocity_rad_s: [0.0; 3],
        })
        .collect();
    Hello::new(s, "transport test", "scene".into(), grains)
}

/// A server thread that accepts, answers each step with load i = f(state i), and ends on
/// goodbye.
fn echo_server(s: String, key: u64) -> std::thread::JoinHandle<Result<u64, ProtocolError>> {
    std::thread::spawn(move || {
        let mut link = ServerLink::open(&s)?;
        let h = link.wait_hello(Duration::from_secs(10), &mut no_hook)?;
        assert_eq!(h.session, s);
        link.reply_control(&ControlReply::Accepted(Box::new(accepted(key))))?;
        let mut steps = 0;
        loop {
            match link.wait_request(&mut no_hook)? {
                Request::Step(head, states) => {
                    steps += 1;
                    let loads: Vec<GrainLoad> = states
                        .iter()
                        .map(|g| GrainLoad {
                            id: g.id,
                            force: g.position.map(|x| 2.0 * x),
                            torque: g.angular_velocity,
                            wetted_fraction: g.radius,
                        })
                        .collect();
                    let reply = ReplyHeader {
                        session_key: head.session_key,
                        sequence: head.sequence,
                        fluid_time_s: head.time_s + head.advance_s,
                        ..Default::default()
                    };
                    link.send_reply(&reply, &loads)?;
                }
                Request::Goodbye(_) => {
                    link.reply_control(&ControlReply::Bye)?;
                    return Ok(steps);
                }
            }
        }
    })
}

#[test]
fn round_trip_carries_every_field_and_sessions_do_not_cross() {
    let (a, b) = (session("a"), session("b"));
    let servers = [echo_server(a.clone(), 111), echo_server(b.clone(), 222)];
    let mut clients = Vec::new();
    for (s, key) in [(&a, 111u64), (&b, 222u64)] {
        let mut c = ClientLink::open(s).expect("client");
        let acc = c.handshake(&hello(s, 3), Duration::from_secs(10), &mut no_hook).expect("handshake");
        assert_eq!(acc.session_key, key, "session {s} reached the wrong server");
        clients.push((c, key));
    }
    for seq in 1..=5u64 {
        for (k, (c, key)) in clients.iter_mut().enumerate() {
            let head = StepHeader {
                session_key: *key,
                sequence: seq,
                time_s: seq as f64 * 1e-3,
                advance_s: 1e-3,
                grain_count: 3,
                ..Default::default()
            };
            let offset = 100.0 * k as f64;
            c.step(&head, |i| GrainState {
                id: i as u64 + 10,
                position: [offset + i as f64, 0.5, -1.25],
                velocity: [0.0; 3],
                angular_velocity: [1.0, 2.0, 3.0 + seq as f64],
                radius: 2e-5,
            })
            .expect("step");
            let (h, loads) = c.wait_reply(Some(Duration::from_secs(10)), &mut no_hook, |h, l| (*h, l.to_vec())).expect("reply");
            assert_eq!((h.session_key, h.sequence), (*key, seq));
            assert_eq!(h.fluid_time_s, head.time_s + head.advance_s);
            assert_eq!(loads.len(), 3);
            for (i, l) in loads.iter().enumerate() {
                assert_eq!(l.id, i as u64 + 10);
                assert_eq!(l.force, [2.0 * (offset + i as f64), 1.0, -2.5], "session {k} got another session's data");
                assert_eq!(l.torque, [1.0, 2.0, 3.0 + seq as f64]);
                assert_eq!(l.wetted_fraction, 2e-5);
            }
        }
    }
    for (c, _) in clients.iter_mut() {
        c.goodbye("done", Duration::from_secs(10)).expect("goodbye");
    }
    for s in servers {
        assert_eq!(s.join().expect("server thread").expect("server"), 5);
    }
    drop(clients);
    for s in [&a, &b] {
        assert_eq!(session_leftovers(s).expect("list"), Vec::<String>::new());
    }
}

#[test]
fn a_server_that_goes_away_ends_the_client_wait() {
    let s = session("gone");
    let server = std::thread::spawn({
        let s = s.clone();
        move || {
            let mut link = ServerLink::open(&s).expect("server");
            link.wait_hello(Duration::from_secs(10), &mut no_hook).expect("hello");
            link.reply_control(&ControlReply::Accepted(Box::new(accepted(1)))).expect("accept");
            // Take the step and close without answering.
            let _ = link.wait_request(&mut no_hook).expect("request");
        }
    });
    let mut c = ClientLink::open(&s).expect("client");
    c.handshake(&hello(&s, 1), Duration::from_secs(10), &mut no_hook).expect("handshake");
    let head = StepHeader { session_key: 1, sequence: 1, grain_count: 1, ..Default::default() };
    c.step(&head, |_| GrainState::default()).expect("step");
    server.join().expect("server thread");
    let t = Instant::now();
    match c.wait_reply(None, &mut no_hook, |_, _| ()) {
        Err(ProtocolError::PeerGone { peer, .. }) => assert_eq!(peer, "lbm-server"),
        other => panic!("expected PeerGone, got {other:?}"),
    }
    assert!(t.elapsed() < Duration::from_secs(2), "took {:?}", t.elapsed());
}

#[test]
fn no_server_is_a_timeout_not_a_hang() {
    let s = session("none");
    let mut c = ClientLink::open(&s).expect("client");
    let t = Instant::now();
    match c.handshake(&hello(&s, 1), Duration::from_millis(500), &mut no_hook) {
        Err(ProtocolError::Timeout { .. }) => {}
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(t.elapsed() < Duration::from_secs(2));
}
