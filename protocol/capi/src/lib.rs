//! `liblbmdem_c`: the coupling protocol for DEM codes written in C, C++ or Fortran
//! (include/lbmdem.h declares it; examples/ shows it in use; docs/protocol.md, "Coupling
//! your own DEM code").
//!
//! Every function is a thin layer over `protocol::client::Client`, the same session the
//! Python module runs for YADE and LAMMPS: the same server search, hello, checks on each
//! reply, death and stall detection, and the same error texts. Conventions of the
//! interface:
//! - arrays are flat, SI, in the order of the ids given to `lbmdem_open`: `positions[3 i +
//!   a]` is axis a of grain i (m); velocities m/s, angular velocities rad/s, forces N,
//!   torques N m about the centre;
//! - a function that can fail returns 0 (or a non-NULL handle) on success and -1 (NULL) on
//!   failure; `lbmdem_last_error()` then says what and where (per thread, valid until the
//!   next call on that thread). A failed exchange closes the session: only
//!   `lbmdem_close` remains to be called;
//! - nothing here keeps a pointer it was given beyond the call.
//!
//! `unsafe` is allowed per function (the crate denies it): each reads the caller's pointers
//! for the lengths the header states, and no panic crosses into C (`guard`).

use protocol::client::{find_server, grain_specs, new_session, scene_text, seconds, Client, ClientError, Exchange, Launch};
use protocol::handshake::Hello;
use protocol::transport::no_hook;
use protocol::wire::ReplyHeader;
use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::path::PathBuf;
use std::time::Duration;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(text: &str) {
    let c = CString::new(text.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Run `f`, turning its error or a panic into the thread's last error and `fallback`.
fn guard<T>(fallback: T, f: impl FnOnce() -> Result<T, ClientError>) -> T {
    set_error("");
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(v)) => v,
        Ok(Err(e)) => {
            set_error(&e.to_string());
            fallback
        }
        Err(_) => {
            set_error("internal error in liblbmdem_c (a panic; please report it with the server log)");
            fallback
        }
    }
}

fn failed(text: String) -> ClientError {
    ClientError::Failed(text)
}

/// Options of `lbmdem_open` (C: `lbmdem_options`); `lbmdem_options_init` fills the defaults.
#[repr(C)]
pub struct Options {
    /// `sizeof(lbmdem_options)` as the caller's header has it: a caller built against
    /// another header is refused instead of misread.
    pub size: u64,
    /// The `lbm-server` executable; NULL: `$LBMDEM_SERVER`, else `lbm-server` on PATH.
    pub server: *const c_char,
    /// The session id (1-64 of A-Z a-z 0-9 - _); NULL: a fresh one.
    pub session: *const c_char,
    /// Who is calling, for the server's log ("MyDEM 2.1"); NULL: "liblbmdem_c".
    pub client: *const c_char,
    /// Folder for the server's outputs and log; NULL: no outputs, log in the temp folder.
    pub out_dir: *const c_char,
    /// Folder that relative paths in the scene are taken from; NULL: the scene file's
    /// folder, or the current folder for scene text.
    pub scene_dir: *const c_char,
    /// The server's log; NULL: out_dir/server.log or a temporary file.
    pub log_path: *const c_char,
    /// "auto", "cpu" or "gpu" (`lbm-server serve --backend`); NULL: auto.
    pub backend: *const c_char,
    /// A checkpoint.lbm to continue from; NULL: start from the scene.
    pub resume: *const c_char,
    /// DEM time at which the fluid starts (s).
    pub start_time_s: f64,
    /// DEM position of the fluid box's lower corner (m).
    pub origin_m: [f64; 3],
    /// Longest wait for the server to accept (s).
    pub hello_timeout_s: f64,
    /// Longest wait for one reply (s); 0: none (death and stall checks still apply).
    pub step_timeout_s: f64,
}

/// One open session (C: `lbmdem_session`, opaque).
pub struct Session {
    client: Client,
    session: CString,
    log: CString,
}

/// # Safety
/// `p` is NULL or a NUL-terminated string.
#[allow(unsafe_code)]
unsafe fn text(p: *const c_char, name: &str) -> Result<Option<String>, ClientError> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: the caller passes a NUL-terminated string (lbmdem.h).
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str().map(|s| Some(s.to_string())).map_err(|_| failed(format!("{name} is not UTF-8")))
}

/// # Safety
/// `p` is NULL or points to `len` readable values.
#[allow(unsafe_code)]
unsafe fn array<'a, T>(p: *const T, len: usize, name: &str) -> Result<Option<&'a [T]>, ClientError> {
    if p.is_null() {
        return Ok(None);
    }
    if !p.is_aligned() {
        return Err(failed(format!("{name} is not aligned for its type")));
    }
    // SAFETY: non-null and aligned, and the caller passes `len` values (lbmdem.h).
    Ok(Some(unsafe { std::slice::from_raw_parts(p, len) }))
}

fn required<T>(v: Option<T>, name: &str) -> Result<T, ClientError> {
    v.ok_or_else(|| failed(format!("{name} is NULL")))
}

/// Fill `options` with the defaults (all strings NULL, no outputs, start at t = 0, origin
/// at 0, hello timeout 300 s, no step timeout).
///
/// # Safety
/// `options` is NULL or points to a writable `lbmdem_options`.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_options_init(options: *mut Options) {
    if options.is_null() {
        return;
    }
    let defaults = Options {
        size: std::mem::size_of::<Options>() as u64,
        server: std::ptr::null(),
        session: std::ptr::null(),
        client: std::ptr::null(),
        out_dir: std::ptr::null(),
        scene_dir: std::ptr::null(),
        log_path: std::ptr::null(),
        backend: std::ptr::null(),
        resume: std::ptr::null(),
        start_time_s: 0.0,
        origin_m: [0.0; 3],
        hello_timeout_s: 300.0,
        step_timeout_s: 0.0,
    };
    // SAFETY: checked non-null; the caller passes a writable lbmdem_options.
    unsafe { options.write(defaults) };
}

/// Start `lbm-server serve` and open a session with `n` grains (see lbmdem.h).
///
/// # Safety
/// `scene` is a NUL-terminated string; `ids`, `radii` hold `n` values, `positions` 3 n;
/// `materials` (n), `velocities` and `angular_velocities` (3 n) are NULL or hold as many;
/// `options` is NULL or an `lbmdem_options` set up by `lbmdem_options_init`.
#[no_mangle]
#[allow(unsafe_code, clippy::too_many_arguments)]
pub unsafe extern "C" fn lbmdem_open(
    scene: *const c_char,
    n: usize,
    ids: *const u64,
    radii: *const f64,
    materials: *const u32,
    positions: *const f64,
    velocities: *const f64,
    angular_velocities: *const f64,
    options: *const Options,
) -> *mut Session {
    guard(std::ptr::null_mut(), || {
        let defaults;
        let o = if options.is_null() {
            let mut d = std::mem::MaybeUninit::<Options>::uninit();
            // SAFETY: d is writable; init writes every field.
            unsafe { lbmdem_options_init(d.as_mut_ptr()) };
            // SAFETY: written just above.
            defaults = unsafe { d.assume_init() };
            &defaults
        } else {
            // SAFETY: the caller passes an lbmdem_options (its size is checked next).
            unsafe { &*options }
        };
        let want = std::mem::size_of::<Options>() as u64;
        if o.size != want {
            return Err(failed(format!(
                "options.size is {} but this liblbmdem_c's lbmdem_options has {want} bytes: call lbmdem_options_init, \
                 and build against the lbmdem.h of this library",
                o.size
            )));
        }
        // SAFETY (all below): pointers and lengths as the function's contract states.
        let scene = required(unsafe { text(scene, "scene") }?, "scene")?;
        let ids = required(unsafe { array(ids, n, "ids") }?, "ids")?;
        let radii = required(unsafe { array(radii, n, "radii") }?, "radii")?;
        let materials = unsafe { array(materials, n, "materials") }?;
        let positions = required(unsafe { array(positions, 3 * n, "positions") }?, "positions")?;
        let velocities = unsafe { array(velocities, 3 * n, "velocities") }?;
        let omegas = unsafe { array(angular_velocities, 3 * n, "angular_velocities") }?;
        let grains = grain_specs(ids, radii, materials, positions, velocities, omegas)?;
        let (toml, dir) = scene_text(&scene)?;
        let session = unsafe { text(o.session, "options.session") }?.unwrap_or_else(|| new_session("lbmdem-c"));
        let exe = match unsafe { text(o.server, "options.server") }? {
            Some(p) => PathBuf::from(p),
            None => find_server(None).map_err(failed)?,
        };
        let out_dir = unsafe { text(o.out_dir, "options.out_dir") }?.map(PathBuf::from);
        let log = match unsafe { text(o.log_path, "options.log_path") }? {
            Some(p) => PathBuf::from(p),
            None => Launch::default_log(out_dir.as_deref(), &session)?,
        };
        let resume = unsafe { text(o.resume, "options.resume") }?;
        let step_timeout = if o.step_timeout_s == 0.0 { None } else { Some(seconds("options.step_timeout_s", o.step_timeout_s)?) };
        let launch = Launch {
            exe,
            log,
            append_log: resume.is_some(),
            backend: unsafe { text(o.backend, "options.backend") }?,
            hello_timeout: seconds("options.hello_timeout_s", o.hello_timeout_s)?,
            step_timeout,
        };
        let who = unsafe { text(o.client, "options.client") }?.unwrap_or_else(|| "liblbmdem_c".into());
        let mut hello = Hello::new(&session, &format!("{who} (liblbmdem_c {})", env!("CARGO_PKG_VERSION")), toml, grains);
        hello.scene_dir = Some(unsafe { text(o.scene_dir, "options.scene_dir") }?.unwrap_or_else(|| dir.display().to_string()));
        hello.out_dir = out_dir.map(|d| d.display().to_string());
        hello.start_time_s = o.start_time_s;
        hello.origin_m = o.origin_m;
        hello.resume_from = resume;
        let client = Client::open(launch, hello, &mut no_hook)?;
        let session = CString::new(client.session()).unwrap_or_default();
        let log = CString::new(client.log_path().display().to_string()).unwrap_or_default();
        Ok(Box::into_raw(Box::new(Session { client, session, log })))
    })
}

/// One exchange (see lbmdem.h).
///
/// # Safety
/// `s` is a handle from `lbmdem_open` not yet closed; `positions`, `velocities`,
/// `angular_velocities` hold 3 n values and `forces`, `torques` have room for 3 n (n: the
/// grains of `lbmdem_open`); `reply` is NULL or a writable `lbmdem_reply`.
#[no_mangle]
#[allow(unsafe_code, clippy::too_many_arguments)]
pub unsafe extern "C" fn lbmdem_exchange(
    s: *mut Session,
    time_s: f64,
    advance_s: f64,
    positions: *const f64,
    velocities: *const f64,
    angular_velocities: *const f64,
    flags: u32,
    shift_lu: f64,
    dem_iteration: u64,
    forces: *mut f64,
    torques: *mut f64,
    reply: *mut ReplyHeader,
) -> i32 {
    guard(-1, || {
        // SAFETY: the caller passes an open handle.
        let s = unsafe { s.as_mut() }.ok_or_else(|| failed("session is NULL".into()))?;
        let n = s.client.ids().len();
        // SAFETY (all below): pointers and lengths as the function's contract states.
        let p = required(unsafe { array(positions, 3 * n, "positions") }?, "positions")?;
        let v = required(unsafe { array(velocities, 3 * n, "velocities") }?, "velocities")?;
        let w = required(unsafe { array(angular_velocities, 3 * n, "angular_velocities") }?, "angular_velocities")?;
        if forces.is_null() || torques.is_null() {
            return Err(failed("forces and torques must point to 3 n doubles each".into()));
        }
        let x = Exchange { time_s, advance_s, shift_lu, flags, dem_iteration };
        let (h, ()) = s.client.exchange(&x, p, v, w, &mut no_hook, |loads| {
            // SAFETY: room for 3 n doubles each (contract). At most n loads are written
            // (`take`); a reply with another count is refused by the client after this.
            let (f, t) = unsafe { (std::slice::from_raw_parts_mut(forces, 3 * n), std::slice::from_raw_parts_mut(torques, 3 * n)) };
            for (i, l) in loads.iter().take(n).enumerate() {
                f[3 * i..3 * i + 3].copy_from_slice(&l.force);
                t[3 * i..3 * i + 3].copy_from_slice(&l.torque);
            }
        })?;
        if !reply.is_null() {
            // SAFETY: non-null, and the caller passes a writable lbmdem_reply.
            unsafe { reply.write(h) };
        }
        Ok(0)
    })
}

/// End the session (goodbye; the server gets 10 s to exit, then is killed) and free the
/// handle. NULL is ignored.
///
/// # Safety
/// `s` is NULL or a handle from `lbmdem_open`, not used afterwards.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_close(s: *mut Session) {
    if s.is_null() {
        return;
    }
    // SAFETY: a handle from lbmdem_open (Box::into_raw), closed once.
    let mut s = unsafe { Box::from_raw(s) };
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| s.client.shutdown(Duration::from_secs(10))));
}

/// What the last failed call on this thread said ("" after a success). Valid until the
/// next call on this thread.
#[no_mangle]
#[allow(unsafe_code)]
pub extern "C" fn lbmdem_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// The protocol version this library speaks.
#[no_mangle]
#[allow(unsafe_code)]
pub extern "C" fn lbmdem_protocol_version() -> u32 {
    protocol::PROTOCOL_VERSION
}

/// `sizeof(lbmdem_reply)` as this library has it (728).
#[no_mangle]
#[allow(unsafe_code)]
pub extern "C" fn lbmdem_reply_size() -> usize {
    std::mem::size_of::<ReplyHeader>()
}

/// Read a field of an open session; `fallback` for NULL.
///
/// # Safety
/// `s` is NULL or a handle from `lbmdem_open` not yet closed.
#[allow(unsafe_code)]
unsafe fn with<T>(s: *const Session, fallback: T, f: impl FnOnce(&Session) -> T) -> T {
    // SAFETY: the caller passes NULL or an open handle.
    unsafe { s.as_ref() }.map_or(fallback, f)
}

/// Lattice spacing (m); NaN for NULL.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_dx(s: *const Session) -> f64 {
    // SAFETY: as the function's contract.
    unsafe { with(s, f64::NAN, |s| s.client.accepted().dx_m) }
}

/// LBM time step (s); NaN for NULL.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_dt(s: *const Session) -> f64 {
    // SAFETY: as the function's contract.
    unsafe { with(s, f64::NAN, |s| s.client.accepted().dt_s) }
}

/// Density of the scene's water (kg/m^3); NaN for NULL. With `lbmdem_water_viscosity`, what
/// the stability criterion of an explicit coupling needs (docs/protocol.md).
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_water_density(s: *const Session) -> f64 {
    // SAFETY: as the function's contract.
    unsafe { with(s, f64::NAN, |s| s.client.accepted().water_density_kg_m3) }
}

/// Kinematic viscosity of the scene's water (m^2/s); NaN for NULL.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_water_viscosity(s: *const Session) -> f64 {
    // SAFETY: as the function's contract.
    unsafe { with(s, f64::NAN, |s| s.client.accepted().water_viscosity_m2_s) }
}

/// Grid nodes per axis into `out[3]`; 0 on success, -1 for NULL.
///
/// # Safety
/// `s` is NULL or an open handle; `out` is NULL or has room for 3 values.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_lattice(s: *const Session, out: *mut u64) -> i32 {
    // SAFETY: as the function's contract.
    let lattice = unsafe { with(s, None, |s| Some(s.client.accepted().lattice)) };
    match (lattice, out.is_null()) {
        (Some(l), false) => {
            // SAFETY: room for 3 values (contract).
            unsafe { std::ptr::copy_nonoverlapping(l.as_ptr(), out, 3) };
            0
        }
        _ => -1,
    }
}

/// Whether the session is open (1) or closed by an error (0).
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_is_open(s: *const Session) -> i32 {
    // SAFETY: as the function's contract.
    unsafe { with(s, 0, |s| i32::from(s.client.is_open())) }
}

/// The session id; "" for NULL. Valid while the handle is.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_session_id(s: *const Session) -> *const c_char {
    // SAFETY: as the function's contract.
    unsafe { with(s, c"".as_ptr(), |s| s.session.as_ptr()) }
}

/// The server's log file; "" for NULL. Valid while the handle is.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_log_path(s: *const Session) -> *const c_char {
    // SAFETY: as the function's contract.
    unsafe { with(s, c"".as_ptr(), |s| s.log.as_ptr()) }
}

/// The server's process id; 0 for NULL.
///
/// # Safety
/// `s` is NULL or an open handle.
#[no_mangle]
#[allow(unsafe_code)]
pub unsafe extern "C" fn lbmdem_server_pid(s: *const Session) -> u32 {
    // SAFETY: as the function's contract.
    unsafe { with(s, 0, |s| s.client.server_pid()) }
}
