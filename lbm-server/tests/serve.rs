//! `lbm-server serve` driven through the protocol crate's client, as a DEM code would:
//! the served forces equal those of the same scene run standalone (bit for bit: same
//! lattice spheres, same solver, SI only at the ends), the fluid clock follows the DEM's,
//! every bad request gets a clear error and ends the session, a dead peer on either side
//! ends the other within 5 s without leftovers in shared memory, and a stopped one within
//! the stall timeout.
//!
//! The client of the "killed client" test is this test binary itself, re-run as a child
//! (`LBMDEM_TEST_CLIENT`), so that it can be killed with SIGKILL.

mod common;

use common::pair::{CENTRES, RADIUS, SCENE as FLUID};
use protocol::handshake::{Accepted, GrainSpec, Hello, Layout};
use protocol::peer::{session_leftovers, PeerState};
use protocol::transport::{no_hook, ClientLink};
use protocol::wire::{Command, GrainLoad, GrainState, ReplyHeader, Status, StepHeader};
use protocol::ProtocolError;
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};

const SERVER: &str = env!("CARGO_BIN_EXE_lbm-server");
const DX: f64 = 10e-6;

fn session(tag: &str) -> String {
    format!("serve-{tag}-{}", std::process::id())
}

fn specs() -> Vec<GrainSpec> {
    CENTRES
        .iter()
        .enumerate()
        .map(|(i, c)| GrainSpec {
            id: 100 + i as u64,
            radius_m: RADIUS,
            material: 0,
            position_m: *c,
            velocity_m_s: [0.0; 3],
            angular_velocity_rad_s: [0.0; 3],
        })
        .collect()
}

fn hello(s: &str) -> Hello {
    Hello::new(s, "serve test", FLUID.to_string(), specs())
}

fn spawn(s: &str) -> Child {
    spawn_with(s, &[])
}

/// `spawn` with extra environment variables.
fn spawn_with(s: &str, env: &[(&str, &str)]) -> Child {
    Process::new(SERVER)
        .args(["serve", "--session", s, "--hello-timeout-s", "20"])
        .envs(env.iter().copied())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn lbm-server serve")
}

/// This test binary re-run as the client of session `s` (`client_process`), returned once it
/// is connected and waiting; `idle`: it asks for nothing (else for a long interval).
fn spawn_client(s: &str, idle: bool) -> Child {
    use std::io::BufRead;
    let mut cmd = Process::new(std::env::current_exe().expect("exe"));
    cmd.args(["--exact", "client_process", "--nocapture", "--ignored"]).env("LBMDEM_TEST_CLIENT", s);
    if idle {
        cmd.env("LBMDEM_TEST_CLIENT_IDLE", "1");
    }
    let mut client = cmd.stdout(Stdio::piped()).stderr(Stdio::null()).spawn().expect("spawn client");
    let out = std::io::BufReader::new(client.stdout.take().expect("stdout"));
    let t = Instant::now();
    for line in out.lines() {
        if line.expect("line").contains("client: waiting") {
            return client;
        }
        if t.elapsed() > Duration::from_secs(120) {
            let _ = client.kill();
            let _ = client.wait();
            panic!("client never connected");
        }
    }
    let _ = client.wait();
    panic!("the client ended before it connected");
}

/// Wait for the server to exit (at most `limit`), returning its status and stderr.
fn finish(mut child: Child, limit: Duration) -> (std::process::ExitStatus, String) {
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (status, err);
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("the server did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn connect(s: &str, h: &Hello) -> (ClientLink, Result<Accepted, ProtocolError>) {
    let mut c = ClientLink::open(s).expect("client link");
    let r = c.handshake(h, Duration::from_secs(120), &mut no_hook);
    (c, r)
}

fn states(positions: &[[f64; 3]]) -> Vec<GrainState> {
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| GrainState { id: 100 + i as u64, position: *p, radius: RADIUS, ..Default::default() })
        .collect()
}

fn request(c: &mut ClientLink, key: u64, seq: u64, t: f64, advance: f64, g: &[GrainState]) -> (ReplyHeader, Vec<GrainLoad>) {
    request_with(c, StepHeader { session_key: key, sequence: seq, time_s: t, advance_s: advance, ..Default::default() }, g)
}

fn request_with(c: &mut ClientLink, mut head: StepHeader, g: &[GrainState]) -> (ReplyHeader, Vec<GrainLoad>) {
    head.grain_count = g.len() as u64;
    c.step(&head, |i| g[i]).expect("send step");
    c.wait_reply(Some(Duration::from_secs(300)), &mut no_hook, |h, l| (*h, l.to_vec())).expect("reply")
}

#[test]
fn served_forces_equal_the_standalone_run_and_the_clock_follows_the_dem() {
    let s = session("same");
    let server = spawn(&s);
    let (mut c, acc) = connect(&s, &hello(&s));
    let acc = acc.expect("accepted");
    assert_eq!(acc.dx_m, DX);
    assert_eq!(acc.lattice, [32, 24, 24]);
    assert_eq!(acc.grains, 2);
    let dt = acc.dt_s;
    // DEM steps of 0.37 LBM steps, 20 per exchange (7.4 LBM steps): the server rounds each
    // interval's end to the nearest LBM step, so the total never drifts.
    let dem_dt = 0.37 * dt;
    let g = states(&CENTRES);
    let (mut t, mut total) = (0.0, 0);
    let (mut last, mut interval) = (None, 0);
    for seq in 1..=30u64 {
        let (h, loads) = request(&mut c, acc.session_key, seq, t, 20.0 * dem_dt, &g);
        assert_eq!(h.status, Status::Ok as u32, "{}", h.message_text());
        t += 20.0 * dem_dt;
        total += h.lbm_steps;
        assert_eq!(h.lbm_steps_total, total);
        assert!((h.fluid_time_s - t).abs() <= 0.5 * dt + 1e-18, "fluid clock {} vs DEM {t}", h.fluid_time_s);
        (last, interval) = (Some(loads), h.lbm_steps);
    }
    assert_eq!(total, (30.0 * 20.0 * 0.37f64).round() as u64);
    c.goodbye("test done", Duration::from_secs(10)).expect("goodbye");
    let (status, err) = finish(server, Duration::from_secs(10));
    assert!(status.success(), "server failed: {err}");

    let want = common::standalone_loads(FLUID, &CENTRES, RADIUS, total, interval);
    let got = last.expect("replies");
    for i in 0..2 {
        assert_eq!(got[i].id, 100 + i as u64);
        // Bit for bit: the protocol carries f64 and both paths build the same spheres.
        assert_eq!(got[i].force, want.force_n[i], "grain {i} force: served vs standalone");
        assert_eq!(got[i].torque, want.torque_nm[i], "grain {i} torque");
    }
    // And it is the bridge's pull: attractive and equal and opposite.
    assert!(got[0].force[0] > 0.0 && got[1].force[0] < 0.0, "{:?}", got);
    assert!((got[0].force[0] + got[1].force[0]).abs() < 1e-3 * got[0].force[0].abs());
    drop(c);
    assert_eq!(session_leftovers(&s).expect("list"), Vec::<String>::new());
}

/// Open a session, send one request made by `bad`, and return the error message (the
/// server must then exit with a failure).
fn refused_step(tag: &str, bad: impl FnOnce(&mut StepHeader, &mut Vec<GrainState>)) -> String {
    let s = session(tag);
    let server = spawn(&s);
    let (mut c, acc) = connect(&s, &hello(&s));
    let acc = acc.expect("accepted");
    let mut head = StepHeader { session_key: acc.session_key, sequence: 1, advance_s: acc.dt_s, grain_count: 2, ..Default::default() };
    let mut g = states(&CENTRES);
    bad(&mut head, &mut g);
    c.step(&head, |i| g[i]).expect("send");
    let (h, loads) = c.wait_reply(Some(Duration::from_secs(60)), &mut no_hook, |h, l| (*h, l.len())).expect("reply");
    c.acknowledge_error();
    assert_eq!(h.status, Status::Error as u32);
    assert_eq!(loads, 0, "an error reply carries no loads");
    let (status, _) = finish(server, Duration::from_secs(10));
    assert!(!status.success());
    h.message_text()
}

#[test]
fn bad_requests_get_clear_errors() {
    let m = refused_step("nan", |_, g| g[1].position[2] = f64::NAN);
    assert!(m.contains("grain 101") && m.contains("not finite"), "{m}");
    let m = refused_step("count", |h, g| {
        g.pop();
        h.grain_count = 1;
    });
    assert!(m.contains("1 grain states") && m.contains("declared 2"), "{m}");
    let m = refused_step("id", |_, g| g[0].id = 7);
    assert!(m.contains("id 7") && m.contains("id 100"), "{m}");
    let m = refused_step("radius", |_, g| g[0].radius *= 1.1);
    assert!(m.contains("radius") && m.contains("keep their size"), "{m}");
    let m = refused_step("key", |h, _| h.session_key ^= 1);
    assert!(m.contains("crossed session"), "{m}");
    let m = refused_step("command", |h, _| h.command = Command::Evaporate as u32);
    assert!(m.contains("evaporate") && m.contains("command_amount"), "{m}");
    let m = refused_step("code", |h, _| h.command = 9);
    assert!(m.contains("unknown command code 9"), "{m}");
    let m = refused_step("back", |h, _| h.time_s = -1.0);
    assert!(m.contains("went backwards"), "{m}");
    // 30 m/s is Mach 0.75 here (sound speed 23 m/s at dx 10 um, dt 0.25 us).
    let m = refused_step("fast", |_, g| g[1].velocity[0] = 30.0);
    assert!(m.contains("grain 101") && m.contains("max_mach"), "{m}");
}

#[test]
fn a_grain_outside_the_box_is_refused() {
    // Walls along z: a grain pushed through the top is an error, not a silent wrap.
    let s = session("wall");
    let server = spawn(&s);
    let mut h = hello(&s);
    h.scene_toml += "[boundary]\nz_min = { wall = { contact_angle_deg = 90 } }\nz_max = { wall = { contact_angle_deg = 90 } }\n";
    let (mut c, acc) = connect(&s, &h);
    let acc = acc.expect("accepted");
    let mut g = states(&CENTRES);
    g[0].position[2] = 230e-6;
    let head = StepHeader { session_key: acc.session_key, sequence: 1, grain_count: 2, ..Default::default() };
    c.step(&head, |i| g[i]).expect("send");
    let r = c.wait_reply(Some(Duration::from_secs(60)), &mut no_hook, |h, _| *h).expect("reply");
    c.acknowledge_error();
    assert_eq!(r.status, Status::Error as u32);
    let m = r.message_text();
    assert!(m.contains("grain 100") && m.contains("outside the fluid box along z"), "{m}");
    finish(server, Duration::from_secs(10));
}

#[test]
fn bad_handshakes_are_refused_with_the_reason() {
    type Spoil = Box<dyn Fn(&mut Hello)>;
    let cases: Vec<(&str, Spoil, &str)> = vec![
        ("ver", Box::new(|h: &mut Hello| h.protocol_version += 1), "protocol version mismatch"),
        (
            "layout",
            Box::new(|h: &mut Hello| {
                let mut l = Layout::current();
                l.types[0].size += 8;
                h.layout = l;
            }),
            "wire layout mismatch",
        ),
        ("units", Box::new(|h: &mut Hello| h.units = "cgs".into()), "units"),
        (
            "grains",
            Box::new(|h: &mut Hello| h.scene_toml += "[[grains]]\ncentre_m = [1e-4, 1e-4, 1e-4]\nradius_m = 3e-5\n"),
            "come from the DEM",
        ),
        ("dup", Box::new(|h: &mut Hello| h.grains[1].id = h.grains[0].id), "appears twice"),
        ("big", Box::new(|h: &mut Hello| h.grains[0].radius_m = 1e-3), "grains[0]"),
        ("toml", Box::new(|h: &mut Hello| h.scene_toml = "[domain]\nsize_m = 3\n".into()), "scene:"),
    ];
    for (tag, change, want) in cases {
        let s = session(tag);
        let server = spawn(&s);
        let mut h = hello(&s);
        change(&mut h);
        let (_c, r) = connect(&s, &h);
        match r {
            Err(ProtocolError::Refused(m)) => assert!(m.contains(want), "{tag}: {m}"),
            other => panic!("{tag}: expected a refusal, got {other:?}"),
        }
        let (status, _) = finish(server, Duration::from_secs(10));
        assert!(!status.success(), "{tag}: server exited with success after refusing");
    }
}

#[test]
fn a_killed_server_ends_the_client_wait_within_5_s() {
    let s = session("killserver");
    let mut server = spawn(&s);
    let (mut c, acc) = connect(&s, &hello(&s));
    let acc = acc.expect("accepted");
    // A long interval (20,000 LBM steps), killed while the server works on it.
    let g = states(&CENTRES);
    let head = StepHeader { session_key: acc.session_key, sequence: 1, advance_s: 2e4 * acc.dt_s, grain_count: 2, ..Default::default() };
    c.step(&head, |i| g[i]).expect("send");
    std::thread::sleep(Duration::from_millis(500));
    server.kill().expect("kill");
    let t = Instant::now();
    match c.wait_reply(None, &mut no_hook, |_, _| ()) {
        Err(ProtocolError::PeerGone { peer, .. }) => assert_eq!(peer, "lbm-server"),
        other => panic!("expected PeerGone, got {other:?}"),
    }
    assert!(t.elapsed() < Duration::from_secs(5), "noticed after {:?}", t.elapsed());
    let _ = server.wait();
    drop(c);
    assert_eq!(session_leftovers(&s).expect("list"), Vec::<String>::new());
}

/// A server stopped with SIGSTOP ends the client's wait within the stall timeout (plus the
/// wait's slices), naming the stop; a server that works on a long interval for several stall
/// timeouts is not taken for a stalled one.
#[test]
fn a_stopped_server_ends_the_client_wait_and_a_busy_one_does_not() {
    let s = session("stopserver");
    let mut server = spawn(&s);
    let (mut c, acc) = connect(&s, &hello(&s));
    let acc = acc.expect("accepted");
    let limit = Duration::from_secs(1);
    c.set_stall_timeout(limit);
    let g = states(&CENTRES);
    // Busy: an interval of several stall timeouts of work answers normally.
    let busy = StepHeader { session_key: acc.session_key, sequence: 1, advance_s: 3000.0 * acc.dt_s, grain_count: 2, ..Default::default() };
    let t = Instant::now();
    let (r, _) = request_with(&mut c, busy, &g);
    assert_eq!(r.status, Status::Ok as u32, "{}", r.message_text());
    println!("busy interval answered after {:?} (stall timeout {limit:?})", t.elapsed());
    // Stopped while it works on the next, long interval.
    let head = StepHeader {
        session_key: acc.session_key,
        sequence: 2,
        time_s: 3000.0 * acc.dt_s,
        advance_s: 2e4 * acc.dt_s,
        grain_count: 2,
        ..Default::default()
    };
    c.step(&head, |i| g[i]).expect("send");
    std::thread::sleep(Duration::from_millis(300));
    let pid = server.id().to_string();
    assert!(Process::new("kill").args(["-STOP", &pid]).status().expect("kill -STOP").success());
    let t = Instant::now();
    let r = c.wait_reply(None, &mut no_hook, |_, _| ());
    let waited = t.elapsed();
    assert!(Process::new("kill").args(["-CONT", &pid]).status().expect("kill -CONT").success());
    server.kill().expect("kill");
    let _ = server.wait();
    match r {
        Err(ProtocolError::PeerGone { peer, detail }) => assert!(peer == "lbm-server" && detail.contains("stopped"), "{detail}"),
        other => panic!("expected PeerGone (stopped), got {other:?}"),
    }
    assert!(waited >= limit && waited < limit + Duration::from_secs(2), "noticed after {waited:?}");
}

/// A second run under a session id in use is refused by name, at either end.
#[test]
fn a_session_id_in_use_is_refused_by_name() {
    let s = session("inuse");
    let server = spawn(&s);
    let (mut c, acc) = connect(&s, &hello(&s));
    acc.expect("accepted");
    match protocol::transport::ServerLink::open(&s).err() {
        Some(ProtocolError::SessionInUse { id, role, .. }) => assert_eq!((id.as_str(), role), (s.as_str(), "server")),
        other => panic!("a second server under {s} was not refused by name: {other:?}"),
    }
    match ClientLink::open(&s).err() {
        Some(e @ ProtocolError::SessionInUse { .. }) => assert!(e.to_string().contains("in use") && e.to_string().contains(&s), "{e}"),
        other => panic!("a second client under {s} was not refused by name: {other:?}"),
    }
    c.goodbye("done", Duration::from_secs(10)).expect("goodbye");
    let (status, err) = finish(server, Duration::from_secs(10));
    assert!(status.success(), "{err}");
}

/// The child half of `a_killed_client_ends_the_server`: connect, ask for a long interval,
/// and wait to be killed. Not a test of its own (ignored; run only as that child).
#[test]
#[ignore = "the client child process of a_killed_client_ends_the_server_within_5_s_without_leftovers"]
fn client_process() {
    let Ok(s) = std::env::var("LBMDEM_TEST_CLIENT") else { return };
    let (mut c, acc) = connect(&s, &hello(&s));
    let acc = acc.expect("accepted");
    if std::env::var_os("LBMDEM_TEST_CLIENT_IDLE").is_some() {
        // Connected, and thinking (as a DEM code between two exchanges): no request.
        println!("client: waiting");
        std::thread::sleep(Duration::from_secs(600));
        return;
    }
    let g = states(&CENTRES);
    let head = StepHeader { session_key: acc.session_key, sequence: 1, advance_s: 1.0, grain_count: 2, ..Default::default() };
    c.step(&head, |i| g[i]).expect("send");
    println!("client: waiting");
    std::thread::sleep(Duration::from_secs(600));
}

#[test]
fn a_killed_client_ends_the_server_within_5_s_without_leftovers() {
    let s = session("killclient");
    let server = spawn(&s);
    let mut client = spawn_client(&s, false);
    // The server is now busy with an interval of 4,000,000 LBM steps; it looks at the
    // client between chunks of steps, so a killed client ends it within seconds.
    std::thread::sleep(Duration::from_millis(500));
    client.kill().expect("kill client");
    let _ = client.wait();
    let t = Instant::now();
    let (status, err) = finish(server, Duration::from_secs(30));
    assert!(t.elapsed() < Duration::from_secs(5), "server exited {:?} after the client died", t.elapsed());
    assert!(!status.success());
    assert!(err.contains("DEM client") && err.contains("died"), "{err}");
    assert_eq!(session_leftovers(&s).expect("list"), Vec::<String>::new());
}

/// A DEM client idle between exchanges for longer than the stall timeout keeps its server;
/// a client stopped with SIGSTOP ends it within the timeout (plus the wait's slices), and
/// the server's error says why.
#[test]
fn a_stopped_client_ends_the_server_and_an_idle_one_does_not() {
    let s = session("stopclient");
    let mut server = spawn_with(&s, &[("LBMDEM_STALL_TIMEOUT_S", "1")]);
    let mut client = spawn_client(&s, true);
    // Idle for 2.5 stall timeouts: the server waits on.
    std::thread::sleep(Duration::from_millis(2500));
    assert!(server.try_wait().expect("try_wait").is_none(), "the server gave up on an idle client");
    let pid = client.id().to_string();
    assert!(Process::new("kill").args(["-STOP", &pid]).status().expect("kill -STOP").success());
    let t = Instant::now();
    let (status, err) = finish(server, Duration::from_secs(30));
    let waited = t.elapsed();
    let _ = client.kill();
    let _ = client.wait();
    assert!(!status.success());
    assert!(err.contains("DEM client") && err.contains("stopped"), "{err}");
    assert!(waited < Duration::from_secs(4), "server exited {waited:?} after the client stopped");
}

#[test]
fn state_of_a_session_that_never_existed_is_absent() {
    assert_eq!(protocol::peer::node_state("lbmdem-server-never-was").expect("list"), PeerState::Absent);
}

/// An evaporation command shifts the interfaces in sub-shifts over the coming steps
/// (water taken = interface area x dxi within 3 %, the area the mean of before and after), and
/// the analysis reports one cluster holding all the water, the suction of eq. 10 and the
/// interface area.
#[test]
fn served_evaporation_and_water_analysis() {
    use protocol::wire::{FLAG_ANALYSIS, FLAG_DIAGNOSTICS};
    let s = session("shift");
    let server = spawn(&s);
    // A drop big enough to hold bulk water (radius 8 lu) joins the grains.
    let mut h = hello(&s);
    h.scene_toml = h.scene_toml.replace("radius_m = 50e-6", "radius_m = 80e-6");
    let (mut c, acc) = connect(&s, &h);
    let acc = acc.expect("accepted");
    let (key, dt) = (acc.session_key, acc.dt_s);
    let g = states(&CENTRES);
    let head =
        |seq: u64, t: f64, n: f64| StepHeader { session_key: key, sequence: seq, time_s: t * dt, advance_s: n * dt, ..Default::default() };
    let (h, _) = request_with(&mut c, StepHeader { flags: FLAG_ANALYSIS | FLAG_DIAGNOSTICS, ..head(1, 0.0, 200.0) }, &g);
    assert_eq!(h.status, Status::Ok as u32, "{}", h.message_text());
    assert_eq!(h.analysis_fresh, 1);
    assert_eq!(h.water_clusters, 1, "one bridge");
    assert!((h.largest_cluster_share - 1.0).abs() < 1e-12);
    assert!(h.interface_motion_m.is_nan(), "no previous analysis");
    let (area, water) = (h.interface_area_m2, h.water_volume_m3);
    assert!(area > 0.0 && h.saturation > 0.0 && h.suction_pa.is_finite(), "{h:?}");
    // the bridge's bulk pressures have a spread (NaN would mean no resolved cluster)
    assert!(h.pressure_spread_pa >= 0.0, "pressure spread {}", h.pressure_spread_pa);
    // Evaporate 0.5 lu: 5 sub-shifts at steps 200, 210, ..., 240; ask for 25 steps first.
    let ev = StepHeader { command: Command::Evaporate as u32, command_amount: 0.5, ..head(2, 200.0, 25.0) };
    let (h, _) = request_with(&mut c, ev, &g);
    assert_eq!(h.status, Status::Ok as u32, "{}", h.message_text());
    assert!((h.shift_pending_lu + 0.2).abs() < 1e-9, "after 25 steps 3 of 5 sub-shifts are done: {}", h.shift_pending_lu);
    let first = h.water_shifted_m3;
    let (h, _) = request_with(&mut c, StepHeader { flags: FLAG_ANALYSIS | FLAG_DIAGNOSTICS, ..head(3, 225.0, 75.0) }, &g);
    assert_eq!(h.status, Status::Ok as u32, "{}", h.message_text());
    assert_eq!(h.shift_pending_lu, 0.0);
    let shifted = first + h.water_shifted_m3;
    // The area shrinks with the bridge during the shift: take the mean of before and after.
    let want = -0.5 * (area + h.interface_area_m2) * 0.5 * DX;
    println!("shifted {shifted:.4e} m^3, area x dxi {want:.4e} m^3; water {water:.4e} -> {:.4e}", h.water_volume_m3);
    assert!((shifted / want - 1.0).abs() < 0.03, "shifted {shifted}, area x dxi {want}");
    assert!((h.water_volume_m3 - (water + shifted)).abs() < 1e-4 * water, "the books: {} vs {}", h.water_volume_m3, water + shifted);
    assert!(h.water_change_rel.abs() < 1e-5, "conserved water drifts by {}", h.water_change_rel);
    assert!(h.interface_motion_m > 0.3 * DX, "the interfaces moved by {} m", h.interface_motion_m);
    c.goodbye("test done", Duration::from_secs(10)).expect("goodbye");
    let (status, err) = finish(server, Duration::from_secs(10));
    assert!(status.success(), "server failed: {err}");
}

/// A session resumed from a checkpoint answers the next requests with the same loads, bit for
/// bit, as the session that went on; a resume at the wrong DEM time, under a scene with other
/// physics, or from a corrupted file is refused with the reason.
#[test]
fn a_resumed_session_continues_bit_for_bit() {
    use protocol::wire::FLAG_CHECKPOINT;
    let dir = tempfile::tempdir().expect("tempdir");
    let ckpt = dir.path().join("checkpoint.lbm").display().to_string();
    // Grain 0 drifts slowly away, so that repaints and the moving walls are exercised.
    let moving = |k: u64| -> Vec<GrainState> {
        let mut g = states(&CENTRES);
        g[0].position[0] -= 3e-7 * k as f64;
        g[0].velocity[0] = -0.08;
        g
    };
    let hello_at = |s: &str, resume: Option<(f64, u64)>| {
        let mut h = hello(s);
        h.out_dir = Some(dir.path().display().to_string());
        // The water books overcount for moving wet grains (docs/validation.md section 7).
        h.scene_toml += "[guards]\nmax_mass_drift = 10\n";
        if let Some((t, k)) = resume {
            h.resume_from = Some(ckpt.clone());
            h.start_time_s = t;
            for (spec, g) in h.grains.iter_mut().zip(moving(k)) {
                spec.position_m = g.position;
            }
        }
        h
    };
    // Requests `seqs` of 37 LBM steps each (numbered from 1 in every session).
    type Replies = (Vec<Vec<GrainLoad>>, Vec<[u64; 5]>);
    let go = |tag: &str, h: Hello, seqs: std::ops::RangeInclusive<u64>, ckpt_at: u64| -> (Replies, f64) {
        let s = h.session.clone();
        let server = spawn(&s);
        let (mut c, acc) = connect(&s, &h);
        let acc = acc.unwrap_or_else(|e| panic!("{tag}: {e}"));
        let dt = acc.dt_s;
        let (mut out, mut diag) = (Vec::new(), Vec::new());
        for (i, seq) in seqs.enumerate() {
            let flags = if seq == ckpt_at { FLAG_CHECKPOINT } else { 0 };
            let t = (seq - 1) as f64 * 37.0 * dt;
            let hd = StepHeader {
                session_key: acc.session_key,
                sequence: i as u64 + 1,
                time_s: t,
                advance_s: 37.0 * dt,
                flags,
                ..Default::default()
            };
            let (r, l) = request_with(&mut c, hd, &moving(seq));
            assert_eq!(r.status, Status::Ok as u32, "{tag}: {}", r.message_text());
            out.push(l);
            // The diagnostics the reply carries (history.csv's numbers), as bits.
            let bits = [r.fluid_time_s, r.water_volume_m3, r.water_change_rel, r.max_mach];
            diag.push([r.diagnostics_fresh as u64, bits[0].to_bits(), bits[1].to_bits(), bits[2].to_bits(), bits[3].to_bits()]);
        }
        c.goodbye("done", Duration::from_secs(10)).expect("goodbye");
        let (status, err) = finish(server, Duration::from_secs(10));
        assert!(status.success(), "{tag}: {err}");
        ((out, diag), dt)
    };
    let (through, dt) = go("through", hello_at(&session("ck-a"), None), 1..=5, 2);
    assert!(std::path::Path::new(&ckpt).exists());
    // The checkpoint holds the fluid at the end of request 2: t = 74 dt.
    let refusal = |what: &str, h: Hello| -> String {
        let s = h.session.clone();
        let server = spawn(&s);
        let (_c, r) = connect(&s, &h);
        finish(server, Duration::from_secs(10));
        match r {
            Err(ProtocolError::Refused(m)) => m,
            other => panic!("{what} was not refused: {other:?}"),
        }
    };
    let m = refusal("a resume at the wrong time", hello_at(&session("ck-c"), Some((10.0 * dt, 3))));
    assert!(m.contains("cannot resume") && m.contains("resumes at"), "{m}");
    // Under a scene with another surface tension: refused, naming the key.
    let mut other = hello_at(&session("ck-d"), Some((74.0 * dt, 3)));
    assert!(other.scene_toml.contains("surface_tension_n_m = 0.072"));
    other.scene_toml = other.scene_toml.replace("surface_tension_n_m = 0.072", "surface_tension_n_m = 0.05");
    let m = refusal("a resume under another surface tension", other);
    assert!(m.contains("cannot resume") && m.contains("fluid.surface_tension_n_m = 0.072 in the checkpoint, 0.05 now"), "{m}");
    // One byte flipped in the middle of the file: refused, naming the corrupted bytes.
    let good = std::fs::read(&ckpt).expect("read the checkpoint");
    let mut bad = good.clone();
    let mid = bad.len() / 2;
    bad[mid] ^= 0x40;
    std::fs::write(&ckpt, &bad).expect("corrupt the checkpoint");
    let m = refusal("a corrupted checkpoint", hello_at(&session("ck-e"), Some((74.0 * dt, 3))));
    assert!(m.contains("corrupted: bytes") && m.contains("fail their checksum"), "{m}");
    std::fs::write(&ckpt, &good).expect("restore the checkpoint");
    let (resumed, _) = go("resumed", hello_at(&session("ck-b"), Some((74.0 * dt, 3))), 3..=5, 0);
    let ((through, through_diag), (resumed, resumed_diag)) = (through, resumed);
    assert_eq!((through.len(), resumed.len()), (5, 3));
    assert_eq!(&through_diag[2..], &resumed_diag[..], "diagnostics after the restart (fresh, t, water, change, Mach as bits)");
    for (a, b) in through[2..].iter().zip(&resumed) {
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.force, y.force, "grain {}: force after the restart", x.id);
            assert_eq!(x.torque, y.torque, "grain {}: torque after the restart", x.id);
        }
    }
}
