//! `lbm-server serve`: the fluid half of a coupled run, driven by a DEM code over iceoryx2.
//!
//! One process serves one session: it opens its ports, waits for the hello, builds the
//! scene and the solver from it (refusing, with the reason, anything invalid), then answers
//! step requests until the client says goodbye or goes away. Every request is checked in
//! full before any fluid work (`session::Session::check_header`, `spheres`); a request that
//! fails, or a fluid that trips a guard, gets an error reply with the reason and ends the
//! session, so the DEM side never goes on with wrong forces.
//!
//! The server never outlives its client: a client whose node dies (iceoryx2 marks a killed
//! process's node dead) or, when started by it, a parent process that exits, ends the wait
//! within `transport::SLICE` and the server exits after removing the dead client's shared
//! memory (its own goes when its node drops).

pub mod analysis;
pub mod checkpoint;
pub mod handshake;
mod plausible;
pub mod session;
pub mod timings;

use crate::backend::Backend;
use crate::output::components::ComponentsCsv;
use crate::output::grains::GrainsCsv;
use crate::output::history::History;
use crate::output::si::SiDiagnostics;
use crate::output::vtk::write_vti;
use crate::run::check_guards;
use handshake::Refusal;
use protocol::handshake::ControlReply;
use protocol::peer::PeerState;
use protocol::transport::{Request, ServerLink};
use protocol::wire::{GrainLoad, ReplyHeader, Status, StepHeader, FLAG_ANALYSIS, FLAG_CHECKPOINT, FLAG_DIAGNOSTICS, FLAG_FRAME};
use protocol::ProtocolError;
use session::Session;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use timings::Timings;

/// How long a server that refused or failed waits for the client to read why.
pub const LINGER: Duration = Duration::from_secs(5);

#[derive(Clone, Debug)]
pub struct ServeOptions {
    pub session: String,
    pub backend: Backend,
    /// How long to wait for the client's hello.
    pub hello_timeout: Duration,
    /// Exit when this process is no longer our parent (the DEM that spawned us died).
    pub parent_pid: Option<u32>,
}

/// How a session ended, when it ended well.
#[derive(Clone, Debug)]
pub struct ServeSummary {
    pub requests: u64,
    pub lbm_steps: u64,
    pub goodbye: String,
    pub timings: Timings,
}

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    #[error("refused the session: {0}")]
    Refused(String),
    #[error("request {sequence} failed: {message}")]
    Failed { sequence: u64, message: String },
}

/// Serve one session to its end.
pub fn serve(options: &ServeOptions) -> Result<ServeSummary, ServeError> {
    protocol::transport::quiet_logs();
    let mut link = ServerLink::open(&options.session)?;
    let parent = options.parent_pid;
    let mut hook = move || -> Result<(), ProtocolError> {
        match parent {
            Some(p) if std::os::unix::process::parent_id() != p => Err(ProtocolError::PeerGone {
                peer: "DEM client",
                detail: format!("the process that started this server (pid {p}) exited"),
            }),
            _ => Ok(()),
        }
    };
    let hello = match link.wait_hello(options.hello_timeout, &mut hook) {
        Ok(h) => h,
        Err(e @ (ProtocolError::Version { .. } | ProtocolError::Codec(_) | ProtocolError::Unexpected(_))) => {
            if link.refuse(&e.to_string()).is_ok() {
                link.linger(LINGER);
            }
            return Err(e.into());
        }
        Err(e) => return Err(e.into()),
    };
    tracing::info!("hello from {} with {} grains", hello.client, hello.grains.len());
    let refuse = |link: &mut ServerLink, reason: Refusal| -> ServeError {
        match link.refuse(&reason) {
            Ok(()) => link.linger(LINGER),
            Err(e) => tracing::error!("could not send the refusal: {e}"),
        }
        ServeError::Refused(reason)
    };
    if hello.session != options.session {
        return Err(refuse(&mut link, format!("hello for session {:?} reached session {:?}", hello.session, options.session)));
    }
    let mut session = match Session::open(&hello, options.backend, session_key()) {
        Ok(s) => s,
        Err(reason) => return Err(refuse(&mut link, reason)),
    };
    let resumed_at = hello.resume_from.is_some().then(|| session.solver.step_count());
    let mut out = match Outputs::open(hello.out_dir.as_deref().map(PathBuf::from), !hello.grains.is_empty(), resumed_at) {
        Ok(o) => o,
        Err(reason) => return Err(refuse(&mut link, reason)),
    };
    link.reply_control(&ControlReply::Accepted(Box::new(session.accepted())))?;
    loop {
        let waited = Instant::now();
        let request = link.wait_request(&mut hook)?;
        Timings::add(&mut session.timings.dem, waited);
        match request {
            Request::Goodbye(reason) => {
                link.reply_control(&ControlReply::Bye)?;
                let (requests, lbm_steps) = (session.sequence, session.solver.step_count());
                return Ok(ServeSummary { requests, lbm_steps, goodbye: reason, timings: session.timings });
            }
            Request::Step(h, states) => match step(&mut session, &h, &states, &mut out, &mut || client_alive(&link, &mut hook)) {
                Ok((reply, loads)) => link.send_reply(&reply, &loads)?,
                Err(message) => {
                    let mut r = session.reply(h.sequence, 0, false);
                    r.status = Status::Error as u32;
                    r.set_message(&message);
                    if link.send_reply(&r, &[]).is_ok() {
                        link.linger(LINGER);
                    }
                    return Err(ServeError::Failed { sequence: h.sequence, message });
                }
            },
        }
    }
}

/// Between chunks of a long interval: is the client still there?
fn client_alive(link: &ServerLink, hook: &mut dyn FnMut() -> Result<(), ProtocolError>) -> Result<(), Refusal> {
    hook().map_err(|e| e.to_string())?;
    match link.client_state().map_err(|e| e.to_string())? {
        PeerState::Alive => Ok(()),
        PeerState::Dead => Err("the DEM client died during the interval (its node is dead; its shared memory was removed)".into()),
        PeerState::Absent => Err("the DEM client closed during the interval".into()),
    }
}

/// A key no other live session has (process id and clock).
fn session_key() -> u64 {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    (u64::from(std::process::id()) << 40) ^ nanos ^ 0x9e37_79b9_7f4a_7c15
}

/// One request: checks, motion, fluid, loads, and (when asked or due) diagnostics, guards
/// and output.
fn step(
    s: &mut Session,
    h: &StepHeader,
    states: &[protocol::wire::GrainState],
    out: &mut Outputs,
    alive: &mut dyn FnMut() -> Result<(), Refusal>,
) -> Result<(ReplyHeader, Vec<GrainLoad>), Refusal> {
    let started = Instant::now();
    let command = s.check_header(h, states.len())?;
    let spheres = s.spheres(states)?;
    let target = s.target_step(h)?;
    s.queue_shift(command, h.command_amount);
    let from = s.solver.step_count();
    let n = s.advance(&spheres, target, alive)?;
    let t = Instant::now();
    let table = s.table().map_err(|e| format!("integrating the grain loads at LBM step {target}: {e:#}"))?;
    let t = Timings::add(&mut s.timings.loads, t);
    if let Some(load) = s.implausible_load(&table) {
        // Found between two guard checks: the guards, run now, say where the fluid went.
        let d = s.solver.diagnostics().map_err(|e| format!("computing diagnostics at LBM step {target}: {e:#}"))?;
        let at = check_guards(&s.scene, &d, s.initial_water).map_or_else(|| "no fluid guard fails yet".to_string(), |f| f.to_string());
        return Err(format!("guard stopped the fluid at LBM step {target} (DEM iteration {}): {load}; {at}", h.dem_iteration));
    }
    let check = s.scene.numbers.check_every_steps;
    let fresh = h.flags & FLAG_DIAGNOSTICS != 0 || target / check > from / check;
    if fresh {
        s.last = s.solver.diagnostics().map_err(|e| format!("computing diagnostics at LBM step {target}: {e:#}"))?;
        if let Some(f) = check_guards(&s.scene, &s.last, s.initial_water) {
            return Err(format!("guard stopped the fluid at LBM step {} (DEM iteration {}): {f}", f.step, h.dem_iteration));
        }
        let si = SiDiagnostics::new(&s.last, &s.scene.units, s.initial_water);
        out.record(&si, target, &s.scene.units, &table)?;
    }
    let t = Timings::add(&mut s.timings.diagnostics, t);
    if h.flags & FLAG_FRAME != 0 {
        let Some(dir) = out.dir.clone() else {
            return Err("a frame was asked for, but the session has no output folder (Hello::out_dir)".into());
        };
        let fields = s.solver.fields().map_err(|e| format!("reading the fields: {e:#}"))?;
        let path = dir.join(format!("frame_{target:08}.vti"));
        let time = s.t0_s + target as f64 * s.scene.units.dt_s;
        write_vti(&path, &fields, &s.scene.units, s.scene.geometry.origin_m(), time)
            .map_err(|e| format!("writing {}: {e}", path.display()))?;
    }
    if h.flags & FLAG_CHECKPOINT != 0 {
        let Some(dir) = out.dir.clone() else {
            return Err("a checkpoint was asked for, but the session has no output folder (Hello::out_dir)".into());
        };
        let ck = s.checkpoint().map_err(|e| format!("saving the fluid state at LBM step {target}: {e:#}"))?;
        let path = checkpoint::write(&dir, &ck)?;
        tracing::info!("checkpoint at LBM step {target}: {}", path.display());
    }
    Timings::add(&mut s.timings.output, t);
    let analysed = h.flags & FLAG_ANALYSIS != 0;
    if analysed {
        s.analyse().map_err(|e| format!("analysing the water at LBM step {target}: {e:#}"))?;
        if let Some(a) = &s.analysis {
            out.record_components(target, &s.scene.units, &a.state)?;
        }
    }
    s.sequence = h.sequence;
    let mut reply = s.reply(h.sequence, n, fresh);
    reply.analysis_fresh = analysed as u64;
    reply.server_wall_s = started.elapsed().as_secs_f64();
    Ok((reply, s.wire_loads(&table)))
}

/// history.csv and grains.csv of a session with an output folder, one row per fresh set of
/// diagnostics, and components.csv, the rows of each water analysis.
struct Outputs {
    dir: Option<PathBuf>,
    history: Option<History>,
    grains: Option<GrainsCsv>,
    components: Option<ComponentsCsv>,
    started: Instant,
}

impl Outputs {
    /// Open the CSVs in `dir`; a session resumed at step `resumed_at` keeps their rows up to
    /// that step and adds to them.
    fn open(dir: Option<PathBuf>, with_grains: bool, resumed_at: Option<u64>) -> Result<Outputs, Refusal> {
        let mut o = Outputs { dir: dir.clone(), history: None, grains: None, components: None, started: Instant::now() };
        if let Some(d) = dir {
            std::fs::create_dir_all(&d).map_err(|e| format!("cannot create the output folder {}: {e}", d.display()))?;
            let cannot = |p: &std::path::Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
            let p = d.join("history.csv");
            o.history = Some(History::open(&p, resumed_at).map_err(|e| cannot(&p, e))?);
            let p = d.join("components.csv");
            o.components = Some(ComponentsCsv::open(&p, resumed_at).map_err(|e| cannot(&p, e))?);
            if with_grains {
                let p = d.join("grains.csv");
                o.grains = Some(GrainsCsv::open(&p, resumed_at).map_err(|e| cannot(&p, e))?);
            }
        }
        Ok(o)
    }

    /// The components of the analysis at `step`.
    fn record_components(&mut self, step: u64, units: &crate::units::Units, w: &crate::analysis::water::WaterState) -> Result<(), Refusal> {
        if let Some(c) = self.components.as_mut() {
            let p = c.path().to_path_buf();
            c.append(step, units, w).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
        Ok(())
    }

    fn record(
        &mut self,
        si: &SiDiagnostics,
        step: u64,
        units: &crate::units::Units,
        table: &crate::output::grains::GrainTable,
    ) -> Result<(), Refusal> {
        let wall = self.started.elapsed().as_secs_f64();
        if let Some(h) = self.history.as_mut() {
            let p = h.path().to_path_buf();
            h.append(si, wall).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
        if let Some(g) = self.grains.as_mut() {
            let p = g.path().to_path_buf();
            g.append(step, units.time_s(step as f64), table).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
        Ok(())
    }
}
