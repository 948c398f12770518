//! A DEM program under test (the C example, a LAMMPS script) as a child process: started
//! and waited for until it says its session is open, signalled, and waited for to exit.
//! c_api.rs and lammps_e2e.rs check the same faults with it.

use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Where the program says that its session is open.
#[derive(Clone, Copy)]
pub enum Says {
    Stdout,
    Stderr,
}

/// A started program whose session is open: its session id, its server's pid, and its
/// stderr (the rest of it when it was the stream read; joined once the child has exited).
pub struct Opened {
    pub child: Child,
    pub session: String,
    pub server: String,
    stderr: JoinHandle<String>,
}

fn collect(mut r: impl Read + Send + 'static) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = r.read_to_string(&mut s);
        s
    })
}

/// Start `c` and read `says` until `parse` finds (session id, server pid) in what it has
/// printed (at most 120 s); the other stream is drained all along.
// The child goes to the caller inside `Opened` (clippy sees only this function's paths).
#[allow(clippy::zombie_processes)]
pub fn spawn_open(mut c: Command, says: Says, parse: impl Fn(&str) -> Option<(String, String)>) -> Opened {
    c.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = c.spawn().expect("spawn");
    let (out, err) = (child.stdout.take().expect("stdout"), child.stderr.take().expect("stderr"));
    let (mut watched, stderr): (Box<dyn Read + Send>, Option<JoinHandle<String>>) = match says {
        Says::Stdout => (Box::new(out), Some(collect(err))),
        Says::Stderr => {
            collect(out);
            (Box::new(err), None)
        }
    };
    let mut seen = String::new();
    let t = Instant::now();
    loop {
        let mut buf = [0u8; 256];
        let k = watched.read(&mut buf).unwrap_or(0);
        if k == 0 || t.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the program ended (or took 120 s) before its session opened: {seen}");
        }
        seen.push_str(&String::from_utf8_lossy(&buf[..k]));
        if let Some((session, server)) = parse(&seen) {
            let stderr = match stderr {
                Some(h) => {
                    collect(watched);
                    h
                }
                None => collect(watched),
            };
            return Opened { child, session, server, stderr };
        }
    }
}

pub fn signal(sig: &str, pid: &str) {
    assert!(Command::new("kill").args([sig, pid]).status().expect("kill").success(), "kill {sig} {pid}");
}

/// Wait up to `limit` for the child to exit (killing it and failing after that): its status
/// and stderr.
pub fn exit_within(mut o: Opened, limit: Duration) -> (ExitStatus, String) {
    let t = Instant::now();
    let status = loop {
        if let Some(s) = o.child.try_wait().expect("try_wait") {
            break s;
        }
        if t.elapsed() > limit {
            let _ = o.child.kill();
            panic!("the program still runs {limit:?} later");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status, o.stderr.join().expect("stderr"))
}

/// Whether process `pid` runs (exists and is not a zombie).
pub fn alive(pid: &str) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
        && !std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| s.split(") ").nth(1).is_some_and(|r| r.starts_with('Z')))
}

/// Kill the program and check that its server exits within 5 s leaving nothing of the
/// session in shared memory.
pub fn kill_and_expect_the_server_gone(mut o: Opened) {
    assert!(alive(&o.server), "server {} is not running", o.server);
    o.child.kill().expect("kill");
    let _ = o.child.wait();
    let t = Instant::now();
    while alive(&o.server) {
        assert!(t.elapsed() < Duration::from_secs(5), "server {} still running {:?} after its DEM program died", o.server, t.elapsed());
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(protocol::peer::session_leftovers(&o.session).expect("list"), Vec::<String>::new());
}

/// SIGSTOP the server (with LBMDEM_STALL_TIMEOUT_S = 1 s in the program's environment) and
/// check that the program fails within 4 s saying so; `during` is what its error names.
pub fn stop_server_and_expect_a_stall_error(o: Opened, during: &str) {
    let server = o.server.clone();
    signal("-STOP", &server);
    let t = Instant::now();
    let (status, err) = exit_within(o, Duration::from_secs(10));
    let waited = t.elapsed();
    // The client kills a server it gave up on; one still there gets to run again.
    let _ = Command::new("kill").args(["-CONT", &server]).stderr(Stdio::null()).status();
    assert!(!status.success(), "exited 0 with its server stopped");
    assert!(err.contains(during) && err.contains("stopped"), "stderr: {err}");
    assert!(waited < Duration::from_secs(4), "noticed after {waited:?} with a 1 s stall timeout");
}

/// SIGKILL the server and check that the program fails within 5 s saying so.
pub fn kill_server_and_expect_an_error(o: Opened, during: &str) {
    signal("-9", &o.server);
    let (status, err) = exit_within(o, Duration::from_secs(5));
    assert!(!status.success(), "exited 0 without its server");
    assert!(err.contains(during) && err.contains("the server process exited"), "stderr: {err}");
}
