//! `lbmdem.Bridge`: one coupled session seen from Python, over `protocol::client::Client`
//! (which owns the `lbm-server serve` child, the iceoryx2 link and the session's
//! bookkeeping, and is the same for the C interface). This file converts Python values and
//! errors.
//!
//! Every wait runs with the GIL released. Between wait slices (100 ms) it re-takes the GIL
//! only to let Python run its signal handlers (Ctrl-C raises KeyboardInterrupt as usual;
//! iceoryx2 installs no handler of its own here); the client checks there that the server
//! process is still running, and a server that died raises `LbmdemError` with its exit
//! status and the end of its log.

use crate::LbmdemError;
use protocol::client::{grain_specs, new_session, seconds, Client, ClientError, Exchange, Launch};
use protocol::handshake::Hello;
use protocol::ProtocolError;
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// A Python dict of `key => value` pairs (each value converted by pyo3); `?` on failure.
macro_rules! py_dict {
    ($py:expr, { $($key:literal => $value:expr),* $(,)? }) => {{
        let d = PyDict::new($py);
        $(d.set_item($key, $value)?;)*
        d
    }};
}

/// The wait hook: lets Python run its signal handlers; a handler's exception (Ctrl-C's
/// KeyboardInterrupt, ...) is kept in `signal` and ends the wait.
fn check_signals(signal: &mut Option<PyErr>) -> Result<(), ProtocolError> {
    if let Err(e) = Python::attach(|py| py.check_signals()) {
        *signal = Some(e);
        return Err(ProtocolError::Interrupted);
    }
    Ok(())
}

/// The Python exception for a failed session call: the signal's own exception for an
/// interrupt, else `LbmdemError` with the client's message.
fn raise(e: ClientError, signal: Option<PyErr>) -> PyErr {
    match (e, signal) {
        (ClientError::Interrupted, Some(py_err)) => py_err,
        (e, _) => LbmdemError::new_err(e.to_string()),
    }
}

/// Flat f64 values from a sequence of numbers (a list) or, copied in one go, from a
/// float64 buffer of any shape (a numpy array: lbmdem.lammps passes LAMMPS's arrays so).
fn flat(v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    match PyBuffer::<f64>::get(v) {
        Ok(b) => b.to_vec(v.py()),
        Err(_) => v.extract(),
    }
}

/// One coupled session with `lbm-server serve` (protocol::client::Client).
///
/// `Bridge(scene_toml, ids, radii, positions, ...)` spawns the server, sends the hello and
/// waits for it to accept (the scene is validated and the GPU set up there). Positions,
/// velocities and angular velocities are flat lists [x0, y0, z0, x1, ...] in SI, in the
/// order of `ids`, which stays the order of every exchange.
#[pyclass(module = "lbmdem._native")]
pub struct Bridge {
    client: Client,
    #[pyo3(get)]
    session: String,
    #[pyo3(get)]
    server_pid: u32,
    #[pyo3(get)]
    log_path: PathBuf,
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
        let grains = grain_specs(&ids, &radii, materials.as_deref(), &positions, velocities.as_deref(), angular_velocities.as_deref())
            .map_err(|e| raise(e, None))?;
        let hello_timeout = seconds("hello_timeout", hello_timeout).map_err(|e| raise(e, None))?;
        let step_timeout = step_timeout.map(|t| seconds("step_timeout", t)).transpose().map_err(|e| raise(e, None))?;
        let session = session.unwrap_or_else(|| new_session("lbmdem"));
        let exe = match server {
            Some(p) => p,
            None => crate::server_path(py)?,
        };
        let log = match log_path {
            Some(p) => p,
            None => Launch::default_log(out_dir.as_deref(), &session).map_err(|e| raise(e, None))?,
        };
        let launch = Launch { exe, log, append_log: resume.is_some(), backend, hello_timeout, step_timeout };
        let who = client.unwrap_or_else(|| format!("lbmdem {}", env!("CARGO_PKG_VERSION")));
        let mut hello = Hello::new(&session, &who, scene_toml, grains);
        hello.scene_dir = scene_dir.map(|p| p.display().to_string());
        hello.out_dir = out_dir.map(|p| p.display().to_string());
        hello.start_time_s = start_time;
        hello.origin_m = origin;
        hello.resume_from = resume.map(|p| p.display().to_string());
        let mut signal = None;
        let opened = py.detach(|| Client::open(launch, hello, &mut || check_signals(&mut signal)));
        let client = opened.map_err(|e| raise(e, signal))?;
        Ok(Bridge { session: client.session().to_string(), server_pid: client.server_pid(), log_path: client.log_path().into(), client })
    }

    /// Exchange once: send the states at DEM time `time` (s) for an interval of `advance`
    /// seconds, wait for the fluid to get there, and return `(forces, torques, info)`:
    /// flat lists [x0, y0, z0, x1, ...] in N and N m, same order as `ids`, and a dict of
    /// the reply's clock and diagnostics plus `exchange_wall_s` (the whole call) and
    /// `server_wall_s` (the fluid work in it). `shift` (lattice units) queues an interface
    /// shift (paper eqs. 8-9): negative evaporates, positive condenses; the server applies
    /// it in sub-shifts over the coming steps (`info['shift_pending']` says what is left).
    /// `flags` may add `FLAG_ANALYSIS` for the water state (`info['analysis']`). The states
    /// may be lists or float64 arrays (numpy, any shape, 3 numbers per grain in all).
    #[pyo3(signature = (time, advance, positions, velocities, angular_velocities, *, flags=0, dem_iteration=0, shift=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn exchange<'py>(
        &mut self,
        py: Python<'py>,
        time: f64,
        advance: f64,
        positions: &Bound<'py, PyAny>,
        velocities: &Bound<'py, PyAny>,
        angular_velocities: &Bound<'py, PyAny>,
        flags: u32,
        dem_iteration: u64,
        shift: f64,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Bound<'py, PyDict>)> {
        let started = Instant::now();
        if !shift.is_finite() {
            return Err(PyValueError::new_err(format!("shift = {shift} lattice units is not finite")));
        }
        let (positions, velocities, angular_velocities) = (flat(positions)?, flat(velocities)?, flat(angular_velocities)?);
        let x = Exchange { time_s: time, advance_s: advance, shift_lu: shift, flags, dem_iteration };
        let mut signal = None;
        let client = &mut self.client;
        let result = py.detach(|| {
            client.exchange(&x, &positions, &velocities, &angular_velocities, &mut || check_signals(&mut signal), |loads| {
                let mut f = Vec::with_capacity(3 * loads.len());
                let mut t = Vec::with_capacity(3 * loads.len());
                let mut wet = Vec::with_capacity(loads.len());
                for l in loads {
                    f.extend_from_slice(&l.force);
                    t.extend_from_slice(&l.torque);
                    wet.push(l.wetted_fraction);
                }
                (f, t, wet)
            })
        });
        let (h, (f, t, wet)) = result.map_err(|e| raise(e, signal))?;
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
                "water_volume_sharp" => h.water_volume_sharp_m3,
            });
            info.set_item("analysis", analysis)?;
        }
        Ok((f, t, info))
    }

    /// End the session: goodbye, then wait (up to 10 s) for the server to exit.
    fn close(&mut self) {
        self.client.shutdown(Duration::from_secs(10));
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&mut self, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.client.shutdown(Duration::from_secs(10));
        false
    }

    /// Whether the session is open (no error, not closed).
    #[getter]
    fn is_open(&self) -> bool {
        self.client.is_open()
    }

    #[getter]
    fn dx(&self) -> f64 {
        self.client.accepted().dx_m
    }

    /// LBM time step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.client.accepted().dt_s
    }

    /// Density of the scene's water (kg/m^3).
    #[getter]
    fn water_density(&self) -> f64 {
        self.client.accepted().water_density_kg_m3
    }

    /// Kinematic viscosity of the scene's water (m^2/s).
    #[getter]
    fn water_viscosity(&self) -> f64 {
        self.client.accepted().water_viscosity_m2_s
    }

    #[getter]
    fn lattice(&self) -> [u64; 3] {
        self.client.accepted().lattice
    }

    #[getter]
    fn size(&self) -> [f64; 3] {
        self.client.accepted().size_m
    }

    #[getter]
    fn periodic(&self) -> [bool; 3] {
        self.client.accepted().periodic
    }

    #[getter]
    fn server(&self) -> String {
        self.client.accepted().server.clone()
    }

    #[getter]
    fn ids(&self) -> Vec<u64> {
        self.client.ids().to_vec()
    }

    #[getter]
    fn memory_bytes(&self) -> u64 {
        self.client.accepted().memory_bytes
    }

    fn __repr__(&self) -> String {
        format!(
            "Bridge(session={:?}, grains={}, lattice={:?}, dx={:e} m, dt={:e} s, {})",
            self.session,
            self.client.ids().len(),
            self.client.accepted().lattice,
            self.client.accepted().dx_m,
            self.client.accepted().dt_s,
            if self.client.is_open() { "open" } else { "closed" }
        )
    }
}
