//! The standalone scene runner behind `lbm-server run`.
//!
//! It advances the solver from event to event (guard check, history row, VTK frame, end),
//! so no output cadence has to divide another. At every diagnostics point the guards run
//! (non-finite values, Mach number, water-mass drift); after each passing check at the guard
//! cadence the state is snapshotted, so a failing run can still write its last good state
//! (`last_good_step<N>.vti`) next to a summary.json that says what went wrong and where.
//!
//! Grains with a prescribed motion are moved every step: before the step that ends at step
//! s + 1 the solver gets the positions at s + 1 (`Scene::grains_at`), so the state of step N
//! always holds the grains at centre(0) + v N. Scenes without moving grains advance in one
//! call per event. With grains, the loads go to grains.csv at the history cadence.
//!
//! With `checkpoint_every_steps` the run writes `checkpoint.lbm` (output::checkpoint) at that
//! cadence; `resume` continues from it in the same folder, keeping history.csv and
//! grains.csv up to its step, exactly as the uninterrupted run would have gone on.

use crate::backend::{make_solver, Backend};
use crate::lattice::mach;
use crate::output::grains::{GrainTable, GrainsCsv};
use crate::output::history::History;
use crate::output::si::SiDiagnostics;
use crate::output::summary::{write_summary, Summary, Termination};
use crate::output::vtk::write_vti;
use crate::scene::Scene;
use crate::solver::{Diagnostics, Solver, SolverState};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Show a progress bar on stderr (never shown when stderr is not a terminal).
    pub progress: bool,
    /// Write `checkpoint.lbm` every this many steps (0: never).
    pub checkpoint_every_steps: u64,
    /// Continue from the output folder's `checkpoint.lbm`.
    pub resume: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { progress: true, checkpoint_every_steps: 0, resume: false }
    }
}

/// What a run continues from: the solver's state and what the run's books need.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RunCheckpoint {
    /// `scene::fingerprint` plus the grains (`grain[i]`: a run's grains are its scene's).
    pub scene: BTreeMap<String, String>,
    /// `Diagnostics::conserved_water` at step 0.
    pub initial_water: f64,
    pub solver: SolverState,
}

impl RunCheckpoint {
    fn fingerprint(scene: &Scene) -> BTreeMap<String, String> {
        let mut f = crate::scene::fingerprint::of(&scene.file);
        for (i, g) in scene.grains.iter().enumerate() {
            f.insert(format!("grain[{i}]"), format!("{g:?}"));
        }
        f
    }

    /// Read `dir/checkpoint.lbm` and check that `scene` continues it.
    fn read(dir: &Path, scene: &Scene) -> Result<RunCheckpoint, RunError> {
        let path = dir.join(crate::output::checkpoint::FILE);
        let ck: RunCheckpoint = crate::output::checkpoint::read(crate::output::checkpoint::RUN, &path).map_err(RunError::Checkpoint)?;
        if let Some(m) = crate::scene::fingerprint::mismatch(&ck.scene, &Self::fingerprint(scene)) {
            return Err(RunError::Checkpoint(format!("cannot resume from {}: {m}", path.display())));
        }
        if ck.solver.step > scene.steps() {
            return Err(RunError::Checkpoint(format!(
                "cannot resume from {}: it is at step {}, past the scene's end at step {}",
                path.display(),
                ck.solver.step,
                scene.steps()
            )));
        }
        Ok(ck)
    }
}

/// What a completed run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub out_dir: PathBuf,
    pub backend: String,
    pub steps: u64,
    pub wall_time_s: f64,
    pub mlups: f64,
    pub history_rows: u64,
    /// Rows of grains.csv (grains x history rows; 0 without grains).
    pub grain_rows: u64,
    pub vtk_frames: Vec<PathBuf>,
    pub final_diagnostics: SiDiagnostics,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Guard {
    NonFinite,
    Mach,
    MassDrift,
}

impl Guard {
    pub fn name(self) -> &'static str {
        match self {
            Guard::NonFinite => "non_finite",
            Guard::Mach => "mach",
            Guard::MassDrift => "mass_drift",
        }
    }
}

/// A guard that tripped: where, when, by how much, and what was saved.
#[derive(Clone, Debug)]
pub struct GuardFailure {
    pub guard: Guard,
    pub step: u64,
    /// Grid node (x, y, z) and its position (m from the fluid origin), where one applies.
    pub node: Option<[usize; 3]>,
    pub position_m: Option<[f64; 3]>,
    pub value: f64,
    pub bound: f64,
    /// Number of non-finite nodes (NonFinite only).
    pub count: u64,
    pub last_good_step: Option<u64>,
    pub last_good_vti: Option<PathBuf>,
}

impl std::fmt::Display for GuardFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let at = match (self.node, self.position_m) {
            (Some([x, y, z]), Some([px, py, pz])) => format!(" at node ({x}, {y}, {z}) = ({px:.4e}, {py:.4e}, {pz:.4e}) m"),
            _ => String::new(),
        };
        match self.guard {
            Guard::NonFinite => write!(f, "non-finite phi, pressure or velocity at step {}{at} ({} nodes)", self.step, self.count)?,
            Guard::Mach => write!(
                f,
                "Mach number {:.4} above guards.max_mach = {} at step {}{at}: lower the driving force or raise viscosity",
                self.value, self.bound, self.step
            )?,
            Guard::MassDrift => write!(
                f,
                "relative water-mass drift {:.3e} above guards.max_mass_drift = {:e} at step {} (water covered and \
                 uncovered by moving grains accounted)",
                self.value, self.bound, self.step
            )?,
        }
        match (&self.last_good_vti, self.last_good_step) {
            (Some(p), Some(s)) => write!(f, "; last good state (step {s}) written to {}", p.display()),
            _ => write!(f, "; no earlier good state to write"),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("solver failed while {during} at step {step}")]
    Solver {
        during: &'static str,
        step: u64,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    #[error("guard stopped the run: {0}")]
    Guard(Box<GuardFailure>),
    #[error("{0}")]
    Checkpoint(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io { path: path.to_path_buf(), source }
}

/// The run guards on one set of diagnostics: non-finite values, Mach number, and the drift
/// of the conserved water from `initial_water` (skipped when that is 0). The first that
/// trips, located where it applies; the standalone runner and the DEM server share them.
pub fn check_guards(scene: &Scene, d: &Diagnostics, initial_water: f64) -> Option<GuardFailure> {
    let g = &scene.file.guards;
    let dims = scene.dims();
    let located = |guard, node: Option<u64>, value, bound| {
        let node = node.map(|k| dims.coords(k as usize));
        GuardFailure {
            guard,
            step: d.step,
            node,
            position_m: node.map(|c| scene.geometry.position_m(c)),
            value,
            bound,
            count: 0,
            last_good_step: None,
            last_good_vti: None,
        }
    };
    if d.nonfinite > 0 {
        let mut f = located(Guard::NonFinite, d.first_nonfinite, f64::NAN, 0.0);
        f.count = d.nonfinite;
        return Some(f);
    }
    let m = mach(d.max_speed);
    if m > g.max_mach {
        return Some(located(Guard::Mach, Some(d.max_speed_node), m, g.max_mach));
    }
    if initial_water > 0.0 {
        // Water that moving grains covered or uncovered is accounted, not drift.
        let drift = (d.conserved_water() / initial_water - 1.0).abs();
        if drift.is_nan() || drift > g.max_mass_drift {
            return Some(located(Guard::MassDrift, None, drift, g.max_mass_drift));
        }
    }
    None
}

/// Run a validated scene to its end (or to the first failing guard), writing history.csv,
/// VTK frames and summary.json into `out_dir` (created if missing).
pub fn run_scene(scene: &Scene, out_dir: &Path, backend: Backend, options: &RunOptions) -> Result<RunSummary, RunError> {
    std::fs::create_dir_all(out_dir).map_err(io_err(out_dir))?;
    let started = Instant::now();
    let resume = if options.resume { Some(RunCheckpoint::read(out_dir, scene)?) } else { None };
    crate::backend::check_capacity(scene.dims(), &scene.params, backend).map_err(|e| RunError::Solver {
        during: "checking memory",
        step: 0,
        source: e.into(),
    })?;
    let setup = match &resume {
        Some(ck) => {
            let mut at = scene.clone();
            at.place_grains_at(&ck.solver.painted);
            at.setup()
        }
        None => scene.setup(),
    };
    let mut solver =
        make_solver(&setup, backend).map_err(|e| RunError::Solver { during: "building the solver", step: 0, source: e.into() })?;
    drop(setup);
    let from = match resume {
        Some(ck) => {
            let step = ck.solver.step;
            solver.load_state(ck.solver).map_err(|e| RunError::Solver { during: "loading the checkpoint", step, source: e.into() })?;
            Some((step, ck.initial_water))
        }
        None => None,
    };
    let mut run = Runner::new(scene, out_dir, solver, started, options, from)?;
    let result = run.go();
    run.progress.finish_and_clear();
    result
}

/// `run_scene` with a solver the caller built from `scene.setup()` (a custom backend, or a
/// wrapper that injects faults to test the guards).
pub fn run_with_solver(scene: &Scene, out_dir: &Path, solver: Box<dyn Solver>, options: &RunOptions) -> Result<RunSummary, RunError> {
    std::fs::create_dir_all(out_dir).map_err(io_err(out_dir))?;
    let mut run = Runner::new(scene, out_dir, solver, Instant::now(), options, None)?;
    let result = run.go();
    run.progress.finish_and_clear();
    result
}

struct Runner<'a> {
    scene: &'a Scene,
    out: &'a Path,
    solver: Box<dyn Solver>,
    history: History,
    /// grains.csv, when the scene has grains.
    grains_csv: Option<GrainsCsv>,
    progress: ProgressBar,
    started: Instant,
    solver_time_s: f64,
    /// `Diagnostics::conserved_water` at step 0.
    initial_water: f64,
    last_good_step: Option<u64>,
    last: Option<Diagnostics>,
    frames: Vec<PathBuf>,
    checkpoint_every: u64,
    /// The step and initial water of the checkpoint this run continues.
    resumed: Option<(u64, f64)>,
}

impl<'a> Runner<'a> {
    fn new(
        scene: &'a Scene,
        out: &'a Path,
        solver: Box<dyn Solver>,
        started: Instant,
        options: &RunOptions,
        resumed: Option<(u64, f64)>,
    ) -> Result<Self, RunError> {
        let path = out.join("history.csv");
        let resumed_at = resumed.map(|(step, _)| step);
        let history = History::open(&path, resumed_at).map_err(io_err(&path))?;
        let grains_csv = if scene.grains.is_empty() {
            None
        } else {
            let path = out.join("grains.csv");
            Some(GrainsCsv::open(&path, resumed_at).map_err(io_err(&path))?)
        };
        let progress = if options.progress && std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(scene.steps());
            let style = ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} steps  {per_sec}  ETA {eta}  {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style.progress_chars("=> "));
            bar
        } else {
            ProgressBar::hidden()
        };
        Ok(Runner {
            scene,
            out,
            solver,
            history,
            grains_csv,
            progress,
            started,
            solver_time_s: 0.0,
            initial_water: 0.0,
            last_good_step: None,
            last: None,
            frames: Vec::new(),
            checkpoint_every: options.checkpoint_every_steps,
            resumed,
        })
    }

    fn go(&mut self) -> Result<RunSummary, RunError> {
        let n = &self.scene.numbers;
        let (total, check, hist, vtk) = (n.steps, n.check_every_steps, n.history_every_steps, n.vtk_every_steps);
        let ck = self.checkpoint_every;
        let mut step = match self.resumed {
            // Its rows and frames at this step are written already; the guards and the
            // snapshot of the good state start from it.
            Some((step, water)) => {
                self.initial_water = water;
                let d = self.diagnostics(step)?;
                self.checkpoint(d, true, false, false)?;
                self.progress.set_position(step);
                step
            }
            None => {
                let d0 = self.diagnostics(0)?;
                self.initial_water = d0.conserved_water();
                self.checkpoint(d0, true, true, vtk > 0)?;
                0
            }
        };
        while step < total {
            let next_of = |every: u64| (step / every + 1) * every;
            let mut next = next_of(check).min(next_of(hist)).min(total);
            if vtk > 0 {
                next = next.min(next_of(vtk));
            }
            if ck > 0 {
                next = next.min(next_of(ck));
            }
            let t = Instant::now();
            self.advance(step, next)?;
            self.solver_time_s += t.elapsed().as_secs_f64();
            step = next;
            let d = self.diagnostics(step)?;
            let end = step == total;
            self.checkpoint(d, step % check == 0 || end, step % hist == 0 || end, vtk > 0 && step % vtk == 0)?;
            if ck > 0 && step % ck == 0 {
                self.write_checkpoint(step)?;
            }
            self.progress.set_position(step);
        }
        self.finish()
    }

    /// `checkpoint.lbm` of the state at `step` (after its guards passed and its rows went out).
    fn write_checkpoint(&mut self, step: u64) -> Result<(), RunError> {
        let solver = match self.solver.save_state() {
            Ok(s) => s,
            Err(e) => return Err(self.solver_failed("saving a checkpoint", step, e)),
        };
        let ck = RunCheckpoint { scene: RunCheckpoint::fingerprint(self.scene), initial_water: self.initial_water, solver };
        let path = self.out.join(crate::output::checkpoint::FILE);
        crate::output::checkpoint::save(crate::output::checkpoint::RUN, &path, &ck).map_err(RunError::Checkpoint)?;
        tracing::info!("checkpoint at step {step}: {}", path.display());
        Ok(())
    }

    /// Advance from step `from` to `to`: in one call when no grain moves, else one step at a
    /// time with the grains set to their positions at the end of each step.
    fn advance(&mut self, from: u64, to: u64) -> Result<(), RunError> {
        if !self.scene.grains_move() {
            return match self.solver.advance(to - from) {
                Ok(()) => Ok(()),
                Err(e) => Err(self.solver_failed("advancing", from, e)),
            };
        }
        for s in from..to {
            let grains = self.scene.grains_at(s + 1);
            if let Err(e) = self.solver.set_grains(&grains) {
                return Err(self.solver_failed("moving the grains", s, e));
            }
            if let Err(e) = self.solver.advance(1) {
                return Err(self.solver_failed("advancing", s, e));
            }
        }
        Ok(())
    }

    /// One row per grain in grains.csv (when the scene has grains).
    fn write_grains(&mut self, step: u64) -> Result<(), RunError> {
        if self.grains_csv.is_none() {
            return Ok(());
        }
        let loads = match self.solver.grain_loads() {
            Ok(l) => l,
            Err(e) => return Err(self.solver_failed("computing the grain loads", step, e)),
        };
        let units = &self.scene.units;
        let table = match GrainTable::from_loads(&loads, self.solver.grains(), units, self.scene.geometry.origin_m()) {
            Ok(t) => t,
            Err(e) => return Err(self.solver_failed("computing the grain loads", step, e.into())),
        };
        if let Some(w) = self.grains_csv.as_mut() {
            let path = w.path().to_path_buf();
            w.append(step, units.time_s(step as f64), &table).map_err(io_err(&path))?;
        }
        Ok(())
    }

    fn diagnostics(&mut self, step: u64) -> Result<Diagnostics, RunError> {
        match self.solver.diagnostics() {
            Ok(d) => Ok(d),
            Err(e) => Err(self.solver_failed("computing diagnostics", step, e)),
        }
    }

    /// Guards, then output, then (at the guard cadence) a snapshot of the good state.
    fn checkpoint(&mut self, d: Diagnostics, snapshot: bool, history: bool, frame: bool) -> Result<(), RunError> {
        if let Some(failure) = self.guards(&d) {
            return Err(self.guard_failed(failure));
        }
        let si = SiDiagnostics::new(&d, &self.scene.units, self.initial_water);
        if history {
            let wall = self.started.elapsed().as_secs_f64();
            let path = self.history.path().to_path_buf();
            self.history.append(&si, wall).map_err(io_err(&path))?;
            self.write_grains(d.step)?;
        }
        if frame {
            let path = self.out.join(format!("frame_{:08}.vti", d.step));
            self.write_frame(&path, d.step)?;
            self.frames.push(path);
        }
        self.progress.set_message(format!("Mach {:.3}  dV/V {:+.2e}", si.mach, si.water_volume_change_rel));
        if snapshot {
            if let Err(e) = self.solver.save_snapshot() {
                return Err(self.solver_failed("saving a snapshot", d.step, e));
            }
            self.last_good_step = Some(d.step);
        }
        self.last = Some(d);
        Ok(())
    }

    fn guards(&self, d: &Diagnostics) -> Option<GuardFailure> {
        check_guards(self.scene, d, self.initial_water)
    }

    fn write_frame(&mut self, path: &Path, step: u64) -> Result<(), RunError> {
        let fields = match self.solver.fields() {
            Ok(f) => f,
            Err(e) => return Err(self.solver_failed("reading fields", step, e)),
        };
        let units = &self.scene.units;
        write_vti(path, &fields, units, self.scene.geometry.origin_m(), units.time_s(step as f64)).map_err(io_err(path))
    }

    /// Go back to the last snapshot, write it, record the failure in summary.json.
    fn guard_failed(&mut self, mut failure: GuardFailure) -> RunError {
        if self.last_good_step.is_some() {
            match self.solver.restore_snapshot() {
                Ok(true) => {
                    let step = self.solver.step_count();
                    let path = self.out.join(format!("last_good_step{step}.vti"));
                    // A failure to write it must not hide the guard's own message.
                    match self.write_frame(&path, step) {
                        Ok(()) => {
                            failure.last_good_step = Some(step);
                            failure.last_good_vti = Some(path);
                        }
                        Err(e) => tracing::error!("could not write the last good state: {e}"),
                    }
                }
                Ok(false) => {}
                Err(e) => tracing::error!("could not restore the last snapshot: {e:#}"),
            }
        }
        let termination = Termination::Guard {
            guard: failure.guard.name().to_string(),
            step: failure.step,
            message: failure.to_string(),
            last_good_step: failure.last_good_step,
        };
        if let Err(e) = self.write_summary(failure.step, termination) {
            tracing::error!("{e}");
        }
        RunError::Guard(Box::new(failure))
    }

    fn solver_failed(&mut self, during: &'static str, step: u64, e: anyhow::Error) -> RunError {
        let termination = Termination::SolverError { step, message: format!("{during}: {e:#}") };
        if let Err(w) = self.write_summary(step, termination) {
            tracing::error!("{w}");
        }
        RunError::Solver { during, step, source: e.into() }
    }

    fn write_summary(&self, steps_done: u64, termination: Termination) -> Result<(), RunError> {
        let units = &self.scene.units;
        let numbers = &self.scene.numbers;
        let summary = Summary {
            scene: &self.scene.file,
            scene_path: self.scene.source.as_ref().map(|p| p.display().to_string()),
            units: *units,
            lattice: numbers,
            backend: self.solver.backend(),
            grains: self.scene.grains.len(),
            steps_requested: numbers.steps,
            steps_done,
            wall_time_s: self.started.elapsed().as_secs_f64(),
            mlups: self.mlups(steps_done),
            termination,
            final_diagnostics: self.last.as_ref().map(|d| SiDiagnostics::new(d, units, self.initial_water)),
            final_diagnostics_lu: self.last.clone(),
        };
        let path = self.out.join("summary.json");
        write_summary(&path, &summary).map_err(io_err(&path))
    }

    fn mlups(&self, steps: u64) -> f64 {
        if self.solver_time_s > 0.0 {
            steps as f64 * self.scene.node_count() as f64 / self.solver_time_s / 1e6
        } else {
            0.0
        }
    }

    fn finish(&mut self) -> Result<RunSummary, RunError> {
        let steps = self.solver.step_count();
        self.write_summary(steps, Termination::Completed)?;
        let last = self.last.clone().unwrap_or_default();
        Ok(RunSummary {
            out_dir: self.out.to_path_buf(),
            backend: self.solver.backend(),
            steps,
            wall_time_s: self.started.elapsed().as_secs_f64(),
            mlups: self.mlups(steps),
            history_rows: self.history.rows(),
            grain_rows: self.grains_csv.as_ref().map_or(0, |g| g.rows()),
            vtk_frames: self.frames.clone(),
            final_diagnostics: SiDiagnostics::new(&last, &self.scene.units, self.initial_water),
        })
    }
}
