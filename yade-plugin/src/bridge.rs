//! `lbmdem.Bridge`: one coupled session seen from Python. It owns the `lbm-server serve`
//! child (spawned with this process as `--parent-pid`, so it dies with YADE), the iceoryx2
//! client link, and the session's bookkeeping (grain order, sequence numbers, clock).
//!
//! Every wait runs with the GIL released. Between wait slices (100 ms) it re-takes the GIL
//! only to let Python run its signal handlers (Ctrl-C raises KeyboardInterrupt as usual;
//! iceoryx2 installs no handler of its own here) and checks that the server process is
//! still running; a server that died raises `LbmdemError` with its exit status and the
//! end of its log.

use crate::LbmdemError;
use protocol::handshake::{Accepted, GrainSpec, Hello};
use protocol::peer::node_state;
use protocol::transport::ClientLink;
use protocol::wire::{Command as WireCommand, GrainState, Status, StepHeader};
use protocol::ProtocolError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A Python dict of `key => value` pairs (each value converted by pyo3); `?` on failure.
macro_rules! py_dict {
    ($py:expr, { $($key:literal => $value:expr),* $(,)? }) => {{
        let d = PyDict::new($py);
        $(d.set_item($key, $value)?;)*
        d
    }};
}

/// Bytes of the server log quoted in an error.
const LOG_TAIL: usize = 2000;

fn tail(path: &PathBuf) -> String {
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

/// A fresh session id: this process and a clock reading.
fn new_session() -> String {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    format!("yade-{}-{nanos:x}", std::process::id())
}

/// Flat [x0, y0, z0, x1, ...] from a Python sequence, checked to hold 3 n numbers.
fn flat3(name: &str, v: Vec<f64>, n: usize) -> PyResult<Vec<f64>> {
    if v.len() != 3 * n {
        return Err(LbmdemError::new_err(format!(
            "{name}: {} numbers for {n} grains (3 per grain expected); the grain set cannot change during a session",
            v.len()
        )));
    }
    Ok(v)
}

/// The state shared with the wait hook, which runs without the GIL.
struct Watch {
    child: Option<Child>,
    log: PathBuf,
    /// A Python exception (KeyboardInterrupt, ...) raised by a signal handler while waiting.
    signal: Option<PyErr>,
}

impl Watch {
    fn check(&mut self) -> Result<(), ProtocolError> {
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.signal = Some(e);
            return Err(ProtocolError::Interrupted);
        }
        if let Some(c) = self.child.as_mut() {
            if let Ok(Some(status)) = c.try_wait() {
                return Err(ProtocolError::PeerGone {
                    peer: "lbm-server",
                    detail: format!("the server process exited ({status}); {}", tail(&self.log)),
                });
            }
        }
        Ok(())
    }
}

/// One coupled session with `lbm-server serve`.
///
/// `Bridge(scene_toml, ids, radii, positions, ...)` spawns the server, sends the hello and
/// waits for it to accept (the scene is validated and the GPU set up there). Positions,
/// velocities and angular velocities are flat lists [x0, y0, z0, x1, ...] in SI, in the
/// order of `ids`, which stays the order of every exchange.
#[pyclass(module = "lbmdem._native")]
pub struct Bridge {
    link: Option<ClientLink>,
    watch: Arc<Mutex<Watch>>,
    accepted: Accepted,
    ids: Vec<u64>,
    radii: Vec<f64>,
    sequence: u64,
    step_timeout: Option<Duration>,
    #[pyo3(get)]
    session: String,
    #[pyo3(get)]
    server_pid: u32,
    #[pyo3(get)]
    log_path: PathBuf,
}

impl Bridge {
    fn lock(&self) -> std::sync::MutexGuard<'_, Watch> {
        self.watch.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Turn a transport error into the Python exception to raise (the signal's own
    /// exception for an interrupt), closing the session: after it nothing is certain.
    fn fail(&mut self, e: ProtocolError, during: &str) -> PyErr {
        let signal = self.lock().signal.take();
        // The server is dead, failing, or busy with the interval we gave up on: no grace.
        self.shutdown(Duration::ZERO);
        match (e, signal) {
            (ProtocolError::Interrupted, Some(py_err)) => py_err,
            (e, _) => LbmdemError::new_err(format!("{during}: {e}")),
        }
    }

    /// Say goodbye (if still connected), give the server `grace` to exit, then kill it.
    fn shutdown(&mut self, grace: Duration) {
        if let Some(mut link) = self.link.take() {
            let _ = link.goodbye("lbmdem closed the session", grace);
        }
        let mut w = self.lock();
        if let Some(mut c) = w.child.take() {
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
                let _ = node_state(&protocol::names::server_node(&self.session));
            }
        }
    }
}

#[pymethods]
impl Bridge {
    #[new]
    #[pyo3(signature = (
        scene_toml, ids, radii, positions, *, materials=None, velocities=None, angular_velocities=None,
        session=None, server=None, out_dir=None, scene_dir=None, start_time=0.0, origin=[0.0, 0.0, 0.0],
        backend=None, hello_timeout=300.0, step_timeout=None, client=None, log_path=None, resume=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene_toml: String,
        ids: Vec<u64>,
        radii: Vec<f64>,
        positions: Vec<f64>,
        materials: Option<Vec<u32>>,
        velocities: Option<Vec<f64>>,
        angular_velocities: Option<Vec<f64>>,
        session: Option<String>,
        server: Option<PathBuf>,
        out_dir: Option<PathBuf>,
        scene_dir: Option<PathBuf>,
        start_time: f64,
        origin: [f64; 3],
        backend: Option<String>,
        hello_timeout: f64,
        step_timeout: Option<f64>,
        client: Option<String>,
        log_path: Option<PathBuf>,
        resume: Option<PathBuf>,
    ) -> PyResult<Self> {
        let n = ids.len();
        if radii.len() != n {
            return Err(LbmdemError::new_err(format!("{} radii for {n} ids", radii.len())));
        }
        let positions = flat3("positions", positions, n)?;
        let velocities = flat3("velocities", velocities.unwrap_or_else(|| vec![0.0; 3 * n]), n)?;
        let omegas = flat3("angular_velocities", angular_velocities.unwrap_or_else(|| vec![0.0; 3 * n]), n)?;
        let materials = materials.unwrap_or_else(|| vec![0; n]);
        if materials.len() != n {
            return Err(LbmdemError::new_err(format!("{} materials for {n} ids", materials.len())));
        }
        for (name, t) in [("hello_timeout", Some(hello_timeout)), ("step_timeout", step_timeout)] {
            if let Some(t) = t {
                if !(t > 0.0 && t.is_finite()) {
                    return Err(LbmdemError::new_err(format!("{name} must be a positive number of seconds, got {t}")));
                }
            }
        }
        let session = session.unwrap_or_else(new_session);
        protocol::names::check_session(&session).map_err(|e| LbmdemError::new_err(e.to_string()))?;
        let exe = match server {
            Some(p) => p,
            None => crate::server_path(py)?,
        };
        protocol::transport::quiet_logs();
        // Our node first, so that the server can watch it from its first look.
        let mut link = ClientLink::open(&session).map_err(|e| LbmdemError::new_err(format!("opening the session: {e}")))?;
        let log = match (log_path, &out_dir) {
            (Some(p), _) => p,
            (None, Some(d)) => {
                std::fs::create_dir_all(d).map_err(|e| LbmdemError::new_err(format!("cannot create {}: {e}", d.display())))?;
                d.join("server.log")
            }
            (None, None) => std::env::temp_dir().join(format!("lbmdem-{session}.log")),
        };
        // A resumed session appends to the log of the run it continues.
        let log_file =
            if resume.is_some() { std::fs::OpenOptions::new().create(true).append(true).open(&log) } else { std::fs::File::create(&log) }
                .map_err(|e| LbmdemError::new_err(format!("cannot write {}: {e}", log.display())))?;
        let log_err = log_file.try_clone().map_err(|e| LbmdemError::new_err(e.to_string()))?;
        let mut cmd = Command::new(&exe);
        cmd.args(["serve", "--session", &session, "--parent-pid", &std::process::id().to_string()])
            .args(["--hello-timeout-s", &hello_timeout.to_string()])
            .stdin(Stdio::null())
            .stdout(log_file)
            .stderr(log_err);
        if let Some(b) = &backend {
            cmd.args(["--backend", b]);
        }
        let child = cmd.spawn().map_err(|e| LbmdemError::new_err(format!("cannot start {}: {e}", exe.display())))?;
        let server_pid = child.id();
        let grains = (0..n)
            .map(|i| GrainSpec {
                id: ids[i],
                radius_m: radii[i],
                material: materials[i],
                position_m: [positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]],
                velocity_m_s: [velocities[3 * i], velocities[3 * i + 1], velocities[3 * i + 2]],
                angular_velocity_rad_s: [omegas[3 * i], omegas[3 * i + 1], omegas[3 * i + 2]],
            })
            .collect();
        let who = client.unwrap_or_else(|| format!("lbmdem {}", env!("CARGO_PKG_VERSION")));
        let mut hello = Hello::new(&session, &who, scene_toml, grains);
        hello.scene_dir = scene_dir.map(|p| p.display().to_string());
        hello.out_dir = out_dir.map(|p| p.display().to_string());
        hello.start_time_s = start_time;
        hello.origin_m = origin;
        hello.resume_from = resume.map(|p| p.display().to_string());
        let watch = Arc::new(Mutex::new(Watch { child: Some(child), log: log.clone(), signal: None }));
        let w = watch.clone();
        let deadline = Duration::from_secs_f64(hello_timeout);
        let result = py.detach(|| {
            let mut hook = || w.lock().unwrap_or_else(|p| p.into_inner()).check();
            link.handshake(&hello, deadline, &mut hook)
        });
        let mut bridge = Bridge {
            link: Some(link),
            watch,
            accepted: Accepted {
                protocol_version: 0,
                server: String::new(),
                session_key: 0,
                dx_m: 0.0,
                dt_s: 0.0,
                lattice: [0; 3],
                origin_m: origin,
                size_m: [0.0; 3],
                periodic: [false; 3],
                grains: 0,
                memory_bytes: 0,
            },
            ids,
            radii,
            sequence: 0,
            step_timeout: step_timeout.map(Duration::from_secs_f64),
            session,
            server_pid,
            log_path: log,
        };
        match result {
            Ok(a) => {
                bridge.accepted = a;
                Ok(bridge)
            }
            Err(e) => {
                let log = bridge.log_path.clone();
                let err = bridge.fail(e, "lbm-server did not accept the session");
                // A refusal's reason says it all; other failures also quote the server's log.
                if !err.is_instance_of::<LbmdemError>(py) || err.to_string().contains("refused the session") {
                    Err(err)
                } else {
                    Err(LbmdemError::new_err(format!("{}; {}", err.value(py), tail(&log))))
                }
            }
        }
    }

    /// Exchange once: send the states at DEM time `time` (s) for an interval of `advance`
    /// seconds, wait for the fluid to get there, and return `(forces, torques, info)`:
    /// flat lists [x0, y0, z0, x1, ...] in N and N m, same order as `ids`, and a dict of
    /// the reply's clock and diagnostics plus `exchange_wall_s` (the whole call) and
    /// `server_wall_s` (the fluid work in it). `shift` (lattice units) queues an interface
    /// shift (paper eqs. 8-9): negative evaporates, positive condenses; the server applies
    /// it in sub-shifts over the coming steps (`info['shift_pending']` says what is left).
    /// `flags` may add `FLAG_ANALYSIS` for the water state (`info['analysis']`).
    #[pyo3(signature = (time, advance, positions, velocities, angular_velocities, *, flags=0, dem_iteration=0, shift=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn exchange<'py>(
        &mut self,
        py: Python<'py>,
        time: f64,
        advance: f64,
        positions: Vec<f64>,
        velocities: Vec<f64>,
        angular_velocities: Vec<f64>,
        flags: u32,
        dem_iteration: u64,
        shift: f64,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Bound<'py, PyDict>)> {
        let started = Instant::now();
        let n = self.ids.len();
        if self.link.is_none() {
            return Err(LbmdemError::new_err(format!("session {} is closed", self.session)));
        }
        if !shift.is_finite() {
            return Err(PyValueError::new_err(format!("shift = {shift} lattice units is not finite")));
        }
        let command = if shift < 0.0 {
            WireCommand::Evaporate
        } else if shift > 0.0 {
            WireCommand::Condense
        } else {
            WireCommand::None
        };
        let p = flat3("positions", positions, n)?;
        let v = flat3("velocities", velocities, n)?;
        let w = flat3("angular_velocities", angular_velocities, n)?;
        let header = StepHeader {
            session_key: self.accepted.session_key,
            sequence: self.sequence + 1,
            dem_iteration,
            time_s: time,
            advance_s: advance,
            command: command as u32,
            flags,
            command_amount: shift.abs(),
            grain_count: n as u64,
        };
        let (ids, radii) = (&self.ids, &self.radii);
        let watch = self.watch.clone();
        let deadline = self.step_timeout;
        let link = self.link.as_mut().expect("checked above");
        let result = py.detach(|| {
            let state = |i: usize| GrainState {
                id: ids[i],
                position: [p[3 * i], p[3 * i + 1], p[3 * i + 2]],
                velocity: [v[3 * i], v[3 * i + 1], v[3 * i + 2]],
                angular_velocity: [w[3 * i], w[3 * i + 1], w[3 * i + 2]],
                radius: radii[i],
            };
            link.step(&header, state)?;
            let mut hook = || watch.lock().unwrap_or_else(|p| p.into_inner()).check();
            link.wait_reply(deadline, &mut hook, |h, loads| {
                let mut f = Vec::with_capacity(3 * loads.len());
                let mut t = Vec::with_capacity(3 * loads.len());
                let mut wet = Vec::with_capacity(loads.len());
                for l in loads {
                    f.extend_from_slice(&l.force);
                    t.extend_from_slice(&l.torque);
                    wet.push(l.wetted_fraction);
                }
                (*h, f, t, wet)
            })
        });
        let (h, f, t, wet) = match result {
            Ok(r) => r,
            Err(e) => return Err(self.fail(e, &format!("exchange {} (DEM iteration {dem_iteration})", header.sequence))),
        };
        if h.status != Status::Ok as u32 {
            if let Some(link) = self.link.as_mut() {
                link.acknowledge_error();
            }
            let msg = h.message_text();
            self.link = None;
            self.shutdown(Duration::from_secs(5));
            return Err(LbmdemError::new_err(format!("lbm-server stopped the session: {msg}")));
        }
        if h.session_key != header.session_key || h.sequence != header.sequence || f.len() != 3 * n {
            let msg = format!(
                "reply {} of session key {} with {} loads does not answer request {} of key {} with {n} grains",
                h.sequence,
                h.session_key,
                f.len() / 3,
                header.sequence,
                header.session_key
            );
            self.shutdown(Duration::from_secs(1));
            return Err(LbmdemError::new_err(msg));
        }
        self.sequence = header.sequence;
        // The names docs/protocol.md and yade-plugin/README.md give the info dict (SI units).
        let info = py_dict!(py, {
            "sequence" => h.sequence,
            "lbm_steps" => h.lbm_steps,
            "lbm_steps_total" => h.lbm_steps_total,
            "fluid_time" => h.fluid_time_s,
            "diagnostics_fresh" => h.diagnostics_fresh != 0,
            "water_volume" => h.water_volume_m3,
            "water_change_rel" => h.water_change_rel,
            "max_mach" => h.max_mach,
            "wetted_fraction" => wet,
            "server_wall_s" => h.server_wall_s,
            "exchange_wall_s" => started.elapsed().as_secs_f64(),
            "shift_pending" => h.shift_pending_lu,
            "water_shifted" => h.water_shifted_m3,
        });
        if h.analysis_fresh != 0 {
            let analysis = py_dict!(py, {
                "step" => h.analysis_step,
                "saturation" => h.saturation,
                "suction" => h.suction_pa,
                "air_pressure" => h.air_pressure_pa,
                "clusters" => h.water_clusters,
                "bubbles" => h.air_bubbles,
                "largest_cluster_share" => h.largest_cluster_share,
                "unresolved_share" => h.unresolved_share,
                "interface_area" => h.interface_area_m2,
                "interface_motion" => h.interface_motion_m,
                "motion_interval" => h.motion_interval_s,
                "kinetic_energy" => h.kinetic_energy_j,
                "pressure_spread" => h.pressure_spread_pa,
            });
            info.set_item("analysis", analysis)?;
        }
        Ok((f, t, info))
    }

    /// End the session: goodbye, then wait (up to 10 s) for the server to exit.
    fn close(&mut self) {
        self.shutdown(Duration::from_secs(10));
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&mut self, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.shutdown(Duration::from_secs(10));
        false
    }

    /// Whether the session is open (no error, not closed).
    #[getter]
    fn is_open(&self) -> bool {
        self.link.is_some()
    }

    #[getter]
    fn dx(&self) -> f64 {
        self.accepted.dx_m
    }

    /// LBM time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.accepted.dt_s
    }

    #[getter]
    fn lattice(&self) -> [u64; 3] {
        self.accepted.lattice
    }

    #[getter]
    fn size(&self) -> [f64; 3] {
        self.accepted.size_m
    }

    #[getter]
    fn periodic(&self) -> [bool; 3] {
        self.accepted.periodic
    }

    #[getter]
    fn server(&self) -> String {
        self.accepted.server.clone()
    }

    #[getter]
    fn ids(&self) -> Vec<u64> {
        self.ids.clone()
    }

    #[getter]
    fn memory_bytes(&self) -> u64 {
        self.accepted.memory_bytes
    }

    fn __repr__(&self) -> String {
        format!(
            "Bridge(session={:?}, grains={}, lattice={:?}, dx={:e} m, dt={:e} s, {})",
            self.session,
            self.ids.len(),
            self.accepted.lattice,
            self.accepted.dx_m,
            self.accepted.dt_s,
            if self.link.is_some() { "open" } else { "closed" }
        )
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.shutdown(Duration::from_secs(2));
    }
}
