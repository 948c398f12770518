//! The DEM end of a whole session: start `lbm-server serve`, say hello, exchange, close.
//!
//! This is what every coupled DEM code does, written once: the Python `lbmdem.Bridge` (YADE,
//! LAMMPS) and the C interface (`liblbmdem_c`, protocol/capi) are thin layers over
//! `Client`. It owns the server child (started with this process as `--parent-pid`, so it
//! dies with the DEM code) and its log, the grain order and the sequence numbers, checks
//! every reply against its request, and between wait slices looks whether the server
//! process still runs; a server that died fails the wait with its exit status and the end
//! of its log. The caller's hook runs in the same slices (Python checks its signals there).
//!
//! Every state and load crosses as flat SI arrays [x0, y0, z0, x1, ...] in handshake order.

use crate::handshake::{Accepted, GrainSpec, Hello};
use crate::peer::node_state;
use crate::transport::{quiet_logs, ClientLink, Hook};
use crate::wire::{Command, GrainLoad, GrainState, ReplyHeader, Status, StepHeader};
use crate::ProtocolError;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::time::{Duration, Instant};

/// Name of the solver executable.
pub const SERVER_EXE: &str = "lbm-server";
/// Environment variable that names the solver executable explicitly.
pub const SERVER_ENV: &str = "LBMDEM_SERVER";
/// Bytes of the server log quoted in an error.
const LOG_TAIL: usize = 2000;

/// Why a session call failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The caller's hook stopped the wait (a signal); the caller knows why. The session is
    /// closed.
    #[error("interrupted")]
    Interrupted,
    /// Anything else, said in full (what, where, and the server's log where it helps).
    #[error("{0}")]
    Failed(String),
}

fn failed(text: impl Into<String>) -> ClientError {
    ClientError::Failed(text.into())
}

fn is_executable_file(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Finds the `lbm-server` executable: `$LBMDEM_SERVER` if set (it must then name an
/// executable file: a wrong explicit choice is an error, not a reason to pick another
/// binary), else `lbm-server` in `beside` (the Python package's folder, the C library's),
/// else the first `lbm-server` on `PATH`. The error lists the places tried.
pub fn find_server(beside: Option<&Path>) -> Result<PathBuf, String> {
    if let Some(explicit) = std::env::var_os(SERVER_ENV).filter(|v| !v.is_empty()) {
        let path = PathBuf::from(&explicit);
        if is_executable_file(&path) {
            return Ok(path);
        }
        return Err(format!("{SERVER_ENV}={} is not an executable file", path.display()));
    }
    let mut tried = vec![format!("${SERVER_ENV} (not set)")];
    if let Some(dir) = beside {
        let candidate = dir.join(SERVER_EXE);
        if is_executable_file(&candidate) {
            return Ok(candidate);
        }
        tried.push(candidate.display().to_string());
    }
    let path_var = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path_var) {
        let candidate = dir.join(SERVER_EXE);
        if is_executable_file(&candidate) {
            return Ok(candidate);
        }
    }
    tried.push(format!("{SERVER_EXE} on PATH ({})", path_var.to_string_lossy()));
    Err(format!(
        "cannot find the {SERVER_EXE} executable; tried: {} (build and install it with scripts/build_plugin.sh, or set {SERVER_ENV})",
        tried.join("; ")
    ))
}

/// A fresh session id: `prefix`, this process and a clock reading.
pub fn new_session(prefix: &str) -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    format!("{prefix}-{}-{nanos:x}", std::process::id())
}

/// The end of a server log, for an error message.
pub fn log_tail(path: &Path) -> String {
    match std::fs::read(path) {
        Ok(b) => {
            let start = b.len().saturating_sub(LOG_TAIL);
            let text = String::from_utf8_lossy(&b[start..]).trim().to_string();
            if text.is_empty() {
                "(its log is empty)".into()
            } else {
                format!("its log {} ends with:\n{text}", path.display())
            }
        }
        Err(_) => format!("(no log at {})", path.display()),
    }
}

/// The scene's TOML and the folder its relative paths are taken from: `scene` is TOML text
/// when it holds a line break or starts with `[`, else the path of a file (its folder is
/// then the scene's; the current folder for text).
pub fn scene_text(scene: &str) -> Result<(String, PathBuf), ClientError> {
    let here = || std::env::current_dir().unwrap_or_default();
    if scene.contains('\n') || scene.trim_start().starts_with('[') {
        return Ok((scene.to_string(), here()));
    }
    let text = std::fs::read_to_string(scene).map_err(|e| failed(format!("cannot read the scene {scene:?}: {e}")))?;
    let dir = Path::new(scene).parent().filter(|d| !d.as_os_str().is_empty()).map_or_else(here, Path::to_path_buf);
    Ok((text, std::path::absolute(&dir).unwrap_or(dir)))
}

/// A timeout in seconds, checked to be positive and finite.
pub fn seconds(name: &str, t: f64) -> Result<Duration, ClientError> {
    if t > 0.0 && t.is_finite() {
        Ok(Duration::from_secs_f64(t))
    } else {
        Err(failed(format!("{name} must be a positive number of seconds, got {t}")))
    }
}

/// The grains of a hello from flat arrays in SI (3 numbers per grain for the vectors);
/// velocities, angular velocities and materials default to zero.
pub fn grain_specs(
    ids: &[u64],
    radii: &[f64],
    materials: Option<&[u32]>,
    positions: &[f64],
    velocities: Option<&[f64]>,
    angular_velocities: Option<&[f64]>,
) -> Result<Vec<GrainSpec>, ClientError> {
    let n = ids.len();
    if radii.len() != n {
        return Err(failed(format!("{} radii for {n} ids", radii.len())));
    }
    if let Some(m) = materials.filter(|m| m.len() != n) {
        return Err(failed(format!("{} materials for {n} ids", m.len())));
    }
    let zeros = vec![0.0; 3 * n];
    let p = flat3("positions", positions, n)?;
    let v = flat3("velocities", velocities.unwrap_or(&zeros), n)?;
    let w = flat3("angular_velocities", angular_velocities.unwrap_or(&zeros), n)?;
    Ok((0..n)
        .map(|i| GrainSpec {
            id: ids[i],
            radius_m: radii[i],
            material: materials.map_or(0, |m| m[i]),
            position_m: [p[3 * i], p[3 * i + 1], p[3 * i + 2]],
            velocity_m_s: [v[3 * i], v[3 * i + 1], v[3 * i + 2]],
            angular_velocity_rad_s: [w[3 * i], w[3 * i + 1], w[3 * i + 2]],
        })
        .collect())
}

/// `v` checked to hold 3 numbers per grain.
fn flat3<'a>(name: &str, v: &'a [f64], n: usize) -> Result<&'a [f64], ClientError> {
    if v.len() != 3 * n {
        return Err(failed(format!(
            "{name}: {} numbers for {n} grains (3 per grain expected); the grain set cannot change during a session",
            v.len()
        )));
    }
    Ok(v)
}

/// How to start the server.
pub struct Launch {
    pub exe: PathBuf,
    /// Where the server's stdout and stderr go.
    pub log: PathBuf,
    /// Append to `log` (a resumed session continues the log of the run it resumes).
    pub append_log: bool,
    /// `--backend` of `lbm-server serve` (auto when none).
    pub backend: Option<String>,
    pub hello_timeout: Duration,
    /// Longest wait for one reply (none: only the stall and death checks end a wait).
    pub step_timeout: Option<Duration>,
}

impl Launch {
    /// The log beside the outputs (`out_dir/server.log`, creating the folder) or, without
    /// outputs, in the temporary folder.
    pub fn default_log(out_dir: Option<&Path>, session: &str) -> Result<PathBuf, ClientError> {
        match out_dir {
            Some(d) => {
                std::fs::create_dir_all(d).map_err(|e| failed(format!("cannot create {}: {e}", d.display())))?;
                Ok(d.join("server.log"))
            }
            None => Ok(std::env::temp_dir().join(format!("lbmdem-{session}.log"))),
        }
    }
}

/// The server child and its log.
struct Server {
    child: Option<Child>,
    log: PathBuf,
}

impl Server {
    /// An error when the server process has exited.
    fn check(&mut self) -> Result<(), ProtocolError> {
        if let Some(c) = self.child.as_mut() {
            if let Ok(Some(status)) = c.try_wait() {
                return Err(ProtocolError::PeerGone {
                    peer: "lbm-server",
                    detail: format!("the server process exited ({status}); {}", log_tail(&self.log)),
                });
            }
        }
        Ok(())
    }
}

/// What one exchange asks for, besides the states.
#[derive(Clone, Copy, Debug, Default)]
pub struct Exchange {
    /// DEM time at the start of the interval (s) and its length (s).
    pub time_s: f64,
    pub advance_s: f64,
    /// Interface shift to queue (lattice units): negative evaporates, positive condenses.
    pub shift_lu: f64,
    /// `wire::FLAG_*` bits.
    pub flags: u32,
    /// The DEM's iteration counter (for logs and errors).
    pub dem_iteration: u64,
}

/// One coupled session with `lbm-server serve`.
pub struct Client {
    link: Option<ClientLink>,
    server: Server,
    accepted: Accepted,
    ids: Vec<u64>,
    radii: Vec<f64>,
    sequence: u64,
    step_timeout: Option<Duration>,
    session: String,
    server_pid: u32,
}

impl Client {
    /// Start the server, send `hello` and wait for it to accept (the scene is validated and
    /// the device set up there). `hook` runs between wait slices.
    pub fn open(launch: Launch, hello: Hello, hook: Hook) -> Result<Client, ClientError> {
        let session = hello.session.clone();
        crate::names::check_session(&session).map_err(|e| failed(e.to_string()))?;
        quiet_logs();
        // Our node first, so that the server can watch it from its first look.
        let link = ClientLink::open(&session).map_err(|e| failed(format!("opening the session: {e}")))?;
        let log = launch.log;
        let log_file =
            if launch.append_log { std::fs::OpenOptions::new().create(true).append(true).open(&log) } else { std::fs::File::create(&log) }
                .map_err(|e| failed(format!("cannot write {}: {e}", log.display())))?;
        let log_err = log_file.try_clone().map_err(|e| failed(e.to_string()))?;
        let mut cmd = Process::new(&launch.exe);
        cmd.args(["serve", "--session", &session, "--parent-pid", &std::process::id().to_string()])
            .args(["--hello-timeout-s", &launch.hello_timeout.as_secs_f64().to_string()])
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(log_err);
        if let Some(b) = &launch.backend {
            cmd.args(["--backend", b]);
        }
        let child = cmd.spawn().map_err(|e| failed(format!("cannot start {}: {e}", launch.exe.display())))?;
        let server_pid = child.id();
        let mut client = Client {
            link: Some(link),
            server: Server { child: Some(child), log },
            accepted: Accepted {
                protocol_version: 0,
                server: String::new(),
                session_key: 0,
                dx_m: 0.0,
                dt_s: 0.0,
                lattice: [0; 3],
                origin_m: hello.origin_m,
                size_m: [0.0; 3],
                periodic: [false; 3],
                grains: 0,
                memory_bytes: 0,
                water_density_kg_m3: 0.0,
                water_viscosity_m2_s: 0.0,
            },
            ids: hello.grains.iter().map(|g| g.id).collect(),
            radii: hello.grains.iter().map(|g| g.radius_m).collect(),
            sequence: 0,
            step_timeout: launch.step_timeout,
            session,
            server_pid,
        };
        let Client { link, server, .. } = &mut client;
        let link = link.as_mut().expect("opened above");
        let mut watch = || {
            hook()?;
            server.check()
        };
        match link.handshake(&hello, launch.hello_timeout, &mut watch) {
            Ok(a) => {
                client.accepted = a;
                Ok(client)
            }
            Err(e) => {
                let refused = matches!(e, ProtocolError::Refused(_));
                let err = client.fail(e, "lbm-server did not accept the session");
                match err {
                    // A refusal's reason says it all; other failures also quote the server's log.
                    ClientError::Failed(text) if !refused => Err(failed(format!("{text}; {}", log_tail(&client.server.log)))),
                    other => Err(other),
                }
            }
        }
    }

    /// Exchange once: send the states for the interval `x`, wait for the fluid to get
    /// there, and return the reply's header and `read`'s result on the loads (in handshake
    /// order, while they are in shared memory). An error reply from the server closes the
    /// session and is an error that quotes its message.
    pub fn exchange<R>(
        &mut self,
        x: &Exchange,
        positions: &[f64],
        velocities: &[f64],
        angular_velocities: &[f64],
        hook: Hook,
        read: impl FnOnce(&[GrainLoad]) -> R,
    ) -> Result<(ReplyHeader, R), ClientError> {
        let n = self.ids.len();
        if self.link.is_none() {
            return Err(failed(format!("session {} is closed", self.session)));
        }
        if !x.shift_lu.is_finite() {
            return Err(failed(format!("shift = {} lattice units is not finite", x.shift_lu)));
        }
        let command = if x.shift_lu < 0.0 {
            Command::Evaporate
        } else if x.shift_lu > 0.0 {
            Command::Condense
        } else {
            Command::None
        };
        let p = flat3("positions", positions, n)?;
        let v = flat3("velocities", velocities, n)?;
        let w = flat3("angular_velocities", angular_velocities, n)?;
        let header = StepHeader {
            session_key: self.accepted.session_key,
            sequence: self.sequence + 1,
            dem_iteration: x.dem_iteration,
            time_s: x.time_s,
            advance_s: x.advance_s,
            command: command as u32,
            flags: x.flags,
            command_amount: x.shift_lu.abs(),
            grain_count: n as u64,
        };
        let Client { link, server, ids, radii, step_timeout, .. } = self;
        let link = link.as_mut().expect("checked above");
        let state = |i: usize| GrainState {
            id: ids[i],
            position: [p[3 * i], p[3 * i + 1], p[3 * i + 2]],
            velocity: [v[3 * i], v[3 * i + 1], v[3 * i + 2]],
            angular_velocity: [w[3 * i], w[3 * i + 1], w[3 * i + 2]],
            radius: radii[i],
        };
        let mut watch = || {
            hook()?;
            server.check()
        };
        let result =
            link.step(&header, state).and_then(|()| link.wait_reply(*step_timeout, &mut watch, |h, loads| (*h, loads.len(), read(loads))));
        let (h, count, r) = match result {
            Ok(r) => r,
            Err(e) => return Err(self.fail(e, &format!("exchange {} (DEM iteration {})", header.sequence, x.dem_iteration))),
        };
        if h.status != Status::Ok as u32 {
            if let Some(link) = self.link.as_mut() {
                link.acknowledge_error();
            }
            self.link = None;
            self.shutdown(Duration::from_secs(5));
            return Err(failed(format!("lbm-server stopped the session: {}", h.message_text())));
        }
        if h.session_key != header.session_key || h.sequence != header.sequence || count != n {
            let msg = format!(
                "reply {} of session key {} with {count} loads does not answer request {} of key {} with {n} grains",
                h.sequence, h.session_key, header.sequence, header.session_key
            );
            self.shutdown(Duration::from_secs(1));
            return Err(failed(msg));
        }
        self.sequence = header.sequence;
        Ok((h, r))
    }

    /// Turn a transport error into the caller's error, closing the session: after it
    /// nothing is certain.
    fn fail(&mut self, e: ProtocolError, during: &str) -> ClientError {
        // The server is dead, failing, or busy with the interval we gave up on: no grace.
        self.shutdown(Duration::ZERO);
        match e {
            ProtocolError::Interrupted => ClientError::Interrupted,
            e => failed(format!("{during}: {e}")),
        }
    }

    /// Say goodbye (if still connected), give the server `grace` to exit, then kill it.
    /// Safe to call twice.
    pub fn shutdown(&mut self, grace: Duration) {
        if let Some(mut link) = self.link.take() {
            let _ = link.goodbye("lbmdem closed the session", grace);
        }
        if let Some(mut c) = self.server.child.take() {
            let t = Instant::now();
            while t.elapsed() < grace {
                if let Ok(Some(_)) = c.try_wait() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
                let _ = c.wait();
                // Its node is dead now: remove its stale shared memory.
                let _ = node_state(&crate::names::server_node(&self.session));
            }
        }
    }

    /// Whether the session is open (no error, not closed).
    pub fn is_open(&self) -> bool {
        self.link.is_some()
    }

    /// The server's answer to the handshake (dx, dt, lattice, box, ...).
    pub fn accepted(&self) -> &Accepted {
        &self.accepted
    }

    /// The grain ids in handshake order.
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }

    pub fn session(&self) -> &str {
        &self.session
    }

    pub fn server_pid(&self) -> u32 {
        self.server_pid
    }

    pub fn log_path(&self) -> &Path {
        &self.server.log
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(2));
    }
}
