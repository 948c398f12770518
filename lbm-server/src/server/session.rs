//! One coupled session: the scene built from the DEM's hello, and each step's checks,
//! conversions and fluid work.
//!
//! Frames. The DEM sends positions in its own frame; `Hello::origin_m` is where the fluid
//! box's lower corner [0, 0, 0] of the scene sits in it. A centre at DEM position p is at
//! p - origin in the scene frame, and then converted exactly as a `[[grains]]` entry is
//! (`scene::grains`), so a served grain and the same grain in a standalone scene are the
//! same lattice sphere, bit for bit.
//!
//! Clock. The fluid starts at `Hello::start_time_s` (t0). A request for the interval
//! [t, t + a] advances the fluid to step round((t + a - t0) / dt): its clock is always
//! within dt / 2 of the DEM's and the error never accumulates, whatever the ratio of the
//! two time steps.
//!
//! Motion. The states are those at the start of the interval; during it each grain moves
//! on with its velocity, and the next request's positions replace the extrapolated ones. The
//! positions are set every few steps (`MOVE_PER_GROUP_LU`), not before every step as `lbm-server
//! run` moves prescribed grains: within a group the grains stand where they will be at its end.

// `!(v >= lo)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::analysis::Analysis;
use super::checkpoint::{self, Checkpoint};
use super::handshake::{scene_of, Refusal};
use super::plausible::implausible_load;
use super::timings::Timings;
use crate::backend::{make_solver, Backend};
use crate::output::grains::GrainTable;
use crate::particles::load_mean::{self, LoadMean};
use crate::particles::Sphere;
use crate::scene::Scene;
use crate::solver::{Diagnostics, Solver};
use crate::units::Quantity;
use protocol::handshake::{Accepted, Hello};
use protocol::wire::{Command, GrainLoad, GrainState, ReplyHeader, Status, StepHeader, KNOWN_FLAGS};
use std::time::Instant;

/// Wall time between two looks at the client during a long interval (s).
pub const CHUNK_S: f64 = 0.25;

/// Grains move in groups of steps within which no centre moves more than this (lu): a fifth
/// of the repaint tolerance (particles::solid_map::REPAINT_TOLERANCE), so the staircase and
/// the wetting probes lead the true position by less than that. Slow, quasi-static grains
/// then cost one repaint check and one queue submission per group instead of per step
/// (moving 30 grains step by step took ~20 ms a step on lavapipe, as long as the step).
pub const MOVE_PER_GROUP_LU: f64 = 0.01;
/// Longest group (steps).
pub const MAX_GROUP_STEPS: u64 = 64;

/// The fluid side of a session.
pub struct Session {
    pub scene: Scene,
    pub solver: Box<dyn Solver>,
    pub key: u64,
    pub ids: Vec<u64>,
    pub origin_m: [f64; 3],
    pub t0_s: f64,
    /// Requests answered.
    pub sequence: u64,
    /// Conserved water at the handshake (lattice units).
    pub initial_water: f64,
    pub last: Diagnostics,
    /// Interface shift still to apply (process::shift).
    pub shift: crate::process::shift::Pending,
    /// Water the shifts of the current request added (lu^3).
    pub shifted_now: f64,
    /// The last water analysis, and the fields it was made from (for the interface motion).
    pub analysis: Option<Analysis>,
    /// The mean of the loads over the last interval's window (`particles::load_mean`), which
    /// the reply sends (`table`); empty after an interval of no step, whose reply sends the
    /// loads of the current state.
    pub load_mean: LoadMean,
    /// Where the session's wall time went.
    pub timings: Timings,
}

impl Session {
    /// Build the solver for the hello's scene (GPU memory checked first), or continue from
    /// the hello's checkpoint.
    pub fn open(hello: &Hello, backend: Backend, key: u64) -> Result<Session, Refusal> {
        let mut scene = scene_of(hello)?;
        crate::backend::check_capacity(scene.dims(), &scene.params, backend).map_err(|e| format!("{e:#}"))?;
        let ids: Vec<u64> = hello.grains.iter().map(|g| g.id).collect();
        let resume = match &hello.resume_from {
            Some(p) => Some(Self::resumable(&scene, hello, &ids, std::path::Path::new(p))?),
            None => None,
        };
        if let Some(ck) = &resume {
            scene.place_grains_at(&ck.solver.painted);
        }
        let setup = scene.setup();
        let solver = make_solver(&setup, backend).map_err(|e| format!("building the solver: {e:#}"))?;
        drop(setup);
        let mut s = Session {
            ids,
            origin_m: hello.origin_m,
            t0_s: hello.start_time_s,
            sequence: 0,
            initial_water: 0.0,
            last: Diagnostics::default(),
            shift: Default::default(),
            shifted_now: 0.0,
            analysis: None,
            load_mean: LoadMean::default(),
            timings: Timings::default(),
            scene,
            solver,
            key,
        };
        if let Some(ck) = resume {
            s.t0_s = ck.t0_s;
            s.initial_water = ck.initial_water;
            s.shift = ck.shift;
            s.analysis = ck.analysis;
            s.solver.load_state(ck.solver).map_err(|e| format!("resuming from {}: {e:#}", hello.resume_from.as_deref().unwrap_or("")))?;
            s.last = s.solver.diagnostics().map_err(|e| format!("diagnostics: {e:#}"))?;
        } else {
            let start = s.dem_start(hello);
            if !start.is_empty() {
                s.solver.set_grains(&start).map_err(|e| format!("placing the grains: {e:#}"))?;
            }
            s.last = s.solver.diagnostics().map_err(|e| format!("diagnostics: {e:#}"))?;
            s.initial_water = s.last.conserved_water();
        }
        Ok(s)
    }

    /// The grains of the scene with the hello's velocities (validation placed them at rest).
    fn dem_start(&self, hello: &Hello) -> Vec<Sphere> {
        let mut start = self.scene.grains.clone();
        for (g, spec) in start.iter_mut().zip(&hello.grains) {
            g.velocity = self.scene.units.to_lattice3(Quantity::Velocity, spec.velocity_m_s);
            g.omega = self.scene.units.to_lattice3(Quantity::AngularVelocity, spec.angular_velocity_rad_s);
        }
        start
    }

    /// Read a checkpoint and check that this hello can continue it: same grid, units, frame
    /// and grains, and a DEM clock at the checkpoint's fluid time.
    fn resumable(scene: &Scene, hello: &Hello, ids: &[u64], path: &std::path::Path) -> Result<Checkpoint, Refusal> {
        let ck = checkpoint::read(path)?;
        let what = |m: String| format!("cannot resume from {}: {m}", path.display());
        let d = scene.dims();
        if ck.dims != [d.nx, d.ny, d.nz] {
            return Err(what(format!("its grid is {:?} nodes, the scene's {:?}", ck.dims, [d.nx, d.ny, d.nz])));
        }
        let u = &scene.units;
        if (ck.dx_m / u.dx_m - 1.0).abs() > 1e-12 || (ck.dt_s / u.dt_s - 1.0).abs() > 1e-12 {
            return Err(what(format!("its dx, dt = {}, {} s, the scene's {}, {} s", ck.dx_m, ck.dt_s, u.dx_m, u.dt_s)));
        }
        if let Some(m) = crate::scene::fingerprint::mismatch(&ck.scene, &crate::scene::fingerprint::of(&scene.file)) {
            return Err(what(m));
        }
        if ck.ids != ids {
            return Err(what("its grains are not the hello's (ids or order differ)".into()));
        }
        if (0..3).any(|a| (ck.origin_m[a] - hello.origin_m[a]).abs() > 1e-9 * u.dx_m) {
            return Err(what(format!("its origin is {:?} m, the hello's {:?} m", ck.origin_m, hello.origin_m)));
        }
        if (hello.start_time_s - ck.time_s()).abs() > 0.5 * ck.dt_s {
            return Err(what(format!("the fluid there is at t = {} s, the DEM resumes at {} s", ck.time_s(), hello.start_time_s)));
        }
        Ok(ck)
    }

    /// The session's state as a checkpoint.
    pub fn checkpoint(&mut self) -> anyhow::Result<Checkpoint> {
        let d = self.scene.dims();
        Ok(Checkpoint {
            dims: [d.nx, d.ny, d.nz],
            dx_m: self.scene.units.dx_m,
            dt_s: self.scene.units.dt_s,
            t0_s: self.t0_s,
            origin_m: self.origin_m,
            ids: self.ids.clone(),
            scene: crate::scene::fingerprint::of(&self.scene.file),
            initial_water: self.initial_water,
            shift: self.shift,
            analysis: self.analysis.clone(),
            solver: self.solver.save_state()?,
        })
    }

    pub fn accepted(&self) -> Accepted {
        let u = &self.scene.units;
        let dims = self.scene.dims();
        Accepted {
            protocol_version: protocol::PROTOCOL_VERSION,
            server: format!("lbm-server {} ({})", env!("CARGO_PKG_VERSION"), self.solver.backend()),
            session_key: self.key,
            dx_m: u.dx_m,
            dt_s: u.dt_s,
            lattice: [dims.nx as u64, dims.ny as u64, dims.nz as u64],
            origin_m: self.origin_m,
            size_m: self.scene.file.domain.size_m,
            periodic: std::array::from_fn(|a| self.scene.geometry.periodic(a)),
            grains: self.ids.len() as u64,
            memory_bytes: self.scene.estimate_bytes(),
            water_density_kg_m3: self.scene.file.fluid.water.density_kg_m3,
            water_viscosity_m2_s: self.scene.file.fluid.water.kinematic_viscosity_m2_s,
        }
    }

    /// Check a request's header against the session.
    pub fn check_header(&self, h: &StepHeader, states: usize) -> Result<Command, Refusal> {
        if h.session_key != self.key {
            return Err(format!("session key {} is not this session's ({}): a crossed session?", h.session_key, self.key));
        }
        if h.sequence != self.sequence + 1 {
            return Err(format!("request {} arrived, {} was expected", h.sequence, self.sequence + 1));
        }
        if h.grain_count as usize != states || states != self.ids.len() {
            return Err(format!(
                "request {} carries {} grain states (header says {}); the handshake declared {}: the grain set cannot \
                 change during a session",
                h.sequence,
                states,
                h.grain_count,
                self.ids.len()
            ));
        }
        if h.flags & !KNOWN_FLAGS != 0 {
            return Err(format!("unknown request flags {:#x}", h.flags & !KNOWN_FLAGS));
        }
        let command = Command::from_code(h.command).ok_or_else(|| format!("unknown command code {}", h.command))?;
        if command != Command::None {
            // Any positive total is safe: it is applied in sub-shifts of 0.1 lu, each inside
            // the W/4 bound (process::shift). More than the box is a mistake, not a request.
            let span = self.scene.dims().as_array().into_iter().max().unwrap_or(1) as f64;
            if !(h.command_amount > 0.0 && h.command_amount <= span) {
                return Err(format!(
                    "command {} needs an interface shift command_amount in (0, {span}] lattice units, got {}",
                    command.name(),
                    h.command_amount
                ));
            }
        }
        if !(h.time_s.is_finite() && h.advance_s.is_finite() && h.advance_s >= 0.0) {
            return Err(format!("time_s = {} and advance_s = {} must be finite, advance_s >= 0", h.time_s, h.advance_s));
        }
        Ok(command)
    }

    /// The LBM step the fluid must reach for a request (see the module docs).
    pub fn target_step(&self, h: &StepHeader) -> Result<u64, Refusal> {
        let steps = (h.time_s + h.advance_s - self.t0_s) / self.scene.units.dt_s;
        let target = steps.round();
        if target < self.solver.step_count() as f64 {
            return Err(format!(
                "the DEM clock went backwards: the interval ends at {} s, the fluid is already at {} s",
                h.time_s + h.advance_s,
                self.t0_s + self.solver.step_count() as f64 * self.scene.units.dt_s
            ));
        }
        Ok(target as u64)
    }

    /// The lattice spheres for the DEM states, each checked against its handshake entry
    /// and the fluid box.
    pub fn spheres(&self, states: &[GrainState]) -> Result<Vec<Sphere>, Refusal> {
        let units = &self.scene.units;
        let geo = &self.scene.geometry;
        let size = self.scene.file.domain.size_m;
        let mut out = Vec::with_capacity(states.len());
        for (i, (s, was)) in states.iter().zip(&self.scene.grains).enumerate() {
            let id = self.ids[i];
            if s.id != id {
                return Err(format!("grain state {i} has id {}, the handshake has id {id} at that index", s.id));
            }
            let finite = |v: &[f64; 3]| v.iter().all(|c| c.is_finite());
            for (what, v) in [("position", &s.position), ("velocity", &s.velocity), ("angular velocity", &s.angular_velocity)] {
                if !finite(v) {
                    return Err(format!("grain {id} (index {i}): {what} {v:?} is not finite"));
                }
            }
            let radius = s.radius / units.dx_m;
            if radius != was.radius {
                return Err(format!(
                    "grain {id} (index {i}): radius {} m differs from the handshake's {} m; grains keep their size",
                    s.radius,
                    was.radius * units.dx_m
                ));
            }
            let mut centre = [0.0; 3];
            for a in 0..3 {
                let mut q = s.position[a] - self.origin_m[a];
                if geo.periodic(a) {
                    q = q.rem_euclid(size[a]);
                } else if !(q - s.radius >= 0.0 && q + s.radius <= size[a]) {
                    return Err(format!(
                        "grain {id} (index {i}) at {:?} m reaches outside the fluid box along {} ([{}, {}] m in the DEM \
                         frame, walls there)",
                        s.position,
                        ["x", "y", "z"][a],
                        self.origin_m[a],
                        self.origin_m[a] + size[a]
                    ));
                }
                centre[a] = crate::scene::grains::node_coordinate(geo, units.dx_m, a, q);
            }
            let velocity = units.to_lattice3(Quantity::Velocity, s.velocity);
            let omega = units.to_lattice3(Quantity::AngularVelocity, s.angular_velocity);
            // The same bound as a scene's prescribed motion (scene::grains::validate): a
            // surface faster than the Mach guard would wreck the fluid before the next check.
            let mach = crate::scene::grains::surface_mach(velocity, omega, radius);
            let max_mach = self.scene.file.guards.max_mach;
            if !(mach <= max_mach) {
                return Err(format!(
                    "grain {id} (index {i}): surface speed |v| + |omega| R = {:.4e} m/s is Mach {mach:.4}, above \
                     guards.max_mach = {max_mach} of the fluid (sound speed {:.4e} m/s): the DEM time step or the \
                     motion is too fast for this lattice",
                    units.velocity_m_s(mach / 3f64.sqrt()),
                    units.velocity_m_s(1.0 / 3f64.sqrt())
                ));
            }
            out.push(Sphere { centre, radius, material: was.material, velocity, omega })
        }
        Ok(out)
    }

    /// Advance to `target` with the grains starting at `start` and moving on with their
    /// velocities. `alive` is asked between chunks of steps (about every `CHUNK_S` of wall
    /// time) and an error from it stops the work: a dead client must not leave its server
    /// computing a long interval.
    pub fn advance(&mut self, start: &[Sphere], target: u64, alive: &mut dyn FnMut() -> Result<(), String>) -> Result<u64, String> {
        // Chunks grow while they take less than half of CHUNK_S and shrink above twice that.
        let mut by_wall_time = |took: f64, chunk: u64| {
            if took < 0.5 * CHUNK_S {
                chunk * 2
            } else if took > 2.0 * CHUNK_S && chunk > 1 {
                chunk / 2
            } else {
                chunk
            }
        };
        self.advance_in_chunks(start, target, alive, &mut by_wall_time)
    }

    /// `advance`, with the next chunk's length from `next_chunk(seconds the last took, its
    /// length)`. The fluid does not depend on the chunks, which only decide when `alive` is
    /// asked: the grains move in groups of steps counted from the interval's start, and a
    /// chunk that ends inside a group leaves the grains where that group puts them. (With
    /// groups cut by the wall-time chunks, two runs of one scene, an uninterrupted and a
    /// resumed one, moved their grains at different steps.)
    fn advance_in_chunks(
        &mut self,
        start: &[Sphere],
        target: u64,
        alive: &mut dyn FnMut() -> Result<(), String>,
        next_chunk: &mut dyn FnMut(f64, u64) -> u64,
    ) -> Result<u64, String> {
        let from = self.solver.step_count();
        let n = target - from;
        let failed = |what: &str, step: u64, e: anyhow::Error| format!("{what} at LBM step {step}: {e:#}");
        let moving = start.iter().any(|g| g.is_moving());
        let speed = start.iter().map(|g| g.velocity.iter().map(|c| c * c).sum::<f64>().sqrt()).fold(0.0, f64::max);
        let group = if speed > 0.0 { ((MOVE_PER_GROUP_LU / speed).floor() as u64).clamp(1, MAX_GROUP_STEPS) } else { MAX_GROUP_STEPS };
        // The end of the group whose positions the grains stand at. Moving grains go
        // straight to the first group's (a move costs a rebase of every link and a phase
        // pass), unless the loads before the first step are sampled, at the start's.
        let mut placed = None;
        if !start.is_empty() {
            let t = Instant::now();
            if moving && !load_mean::samples_before(n) {
                let g1 = group.min(n);
                let at = crate::scene::grains::at_step(start, &self.scene.geometry, g1);
                self.solver.set_grains(&at).map_err(|e| failed("moving the grains", from, e))?;
                placed = Some(g1);
            } else {
                self.solver.set_grains(start).map_err(|e| failed("moving the grains", from, e))?;
            }
            Timings::add(&mut self.timings.moves, t);
        }
        let mut done = 0;
        let mut chunk = 8u64;
        // Steps and wall time since `alive` was last asked: it is asked once a chunk's worth
        // of steps is done, however the pieces were cut (the window's are one step each).
        let (mut since, mut t) = (0u64, Instant::now());
        self.shifted_now = 0.0;
        self.load_mean = LoadMean::default();
        // The loads are sampled after each step of the window at the interval's end.
        let quiet = n - load_mean::window(n);
        if load_mean::samples_before(n) {
            self.note_loads().map_err(|e| failed("integrating the grain loads", from, e))?;
        }
        while done < n {
            let at_step = from + done;
            // A pending interface shift goes in one sub-shift at a time (process::shift).
            if let Some(d) = self.shift.take(at_step) {
                let t = Instant::now();
                self.shifted_now += self.solver.shift_interface(d).map_err(|e| failed("shifting the interface", at_step, e))?;
                Timings::add(&mut self.timings.shifts, t);
            }
            let mut k = chunk.min(n - done);
            if let Some(next) = self.shift.steps_to_next(at_step) {
                k = k.min(next);
            }
            k = if done < quiet { k.min(quiet - done) } else { 1 };
            if moving {
                // In the group [g0, g1) the grains stand at centre + v g1; a group is short
                // enough that no centre moves more than MOVE_PER_GROUP_LU in it.
                let mut j = done;
                while j < done + k {
                    let g1 = ((j / group + 1) * group).min(n);
                    let mut t = Instant::now();
                    if placed != Some(g1) {
                        let at = crate::scene::grains::at_step(start, &self.scene.geometry, g1);
                        self.solver.set_grains(&at).map_err(|e| failed("moving the grains", from + j, e))?;
                        placed = Some(g1);
                        t = Timings::add(&mut self.timings.moves, t);
                    }
                    let hi = g1.min(done + k);
                    self.solver.advance(hi - j).map_err(|e| failed("advancing", from + j, e))?;
                    Timings::add(&mut self.timings.fluid, t);
                    j = hi;
                }
            } else {
                let t = Instant::now();
                self.solver.advance(k).map_err(|e| failed("advancing", from + done, e))?;
                Timings::add(&mut self.timings.fluid, t);
            }
            done += k;
            if done > quiet {
                self.note_loads().map_err(|e| failed("integrating the grain loads", from + done, e))?;
            }
            since += k;
            if since >= chunk {
                chunk = next_chunk(t.elapsed().as_secs_f64(), chunk).max(1);
                (since, t) = (0, Instant::now());
                if done < n {
                    alive()?;
                }
            }
        }
        Ok(n)
    }

    /// Add the loads of the current step to the mean that `table` sends.
    fn note_loads(&mut self) -> anyhow::Result<()> {
        if !self.ids.is_empty() {
            let t = Instant::now();
            self.load_mean.add(self.solver.step_count(), self.solver.grain_loads()?);
            Timings::add(&mut self.timings.loads, t);
        }
        Ok(())
    }

    /// Queue an interface shift from a request's command (checked by `check_header`).
    pub fn queue_shift(&mut self, command: Command, amount: f64) {
        match command {
            Command::None => {}
            Command::Evaporate => self.shift.add(-amount),
            Command::Condense => self.shift.add(amount),
        }
    }

    /// Analyse the water of the current state (fields read back).
    pub fn analyse(&mut self) -> anyhow::Result<&Analysis> {
        let t = Instant::now();
        let fields = self.solver.fields()?;
        let periodic = std::array::from_fn(|a| self.scene.geometry.periodic(a));
        let width = self.scene.params.width;
        let state = crate::analysis::water::water_state(&fields, periodic, width);
        let area = crate::process::relax::interface_area(&fields, width);
        let step = self.solver.step_count();
        let (motion, interval) = match &self.analysis {
            Some(a) => (Some(crate::process::relax::interface_motion(&a.fields, &fields, width)), step - a.step),
            None => (None, 0),
        };
        // The request's diagnostics, when they are of this step (lbmdem asks for both at once).
        let kinetic_energy = if self.last.step == step { self.last.kinetic_energy } else { self.solver.diagnostics()?.kinetic_energy };
        // The next analysis needs only phi and the flags of this one (not 40 bytes a node).
        let fields = crate::solver::Fields { pressure: Vec::new(), velocity: Vec::new(), ..fields };
        self.analysis = Some(Analysis { step, state, area, motion, interval, kinetic_energy, fields });
        Timings::add(&mut self.timings.analyses, t);
        Ok(self.analysis.as_ref().expect("just set"))
    }

    /// The loads and kinematics in SI, in handshake order.
    pub fn table(&mut self) -> anyhow::Result<GrainTable> {
        if self.ids.is_empty() {
            return Ok(GrainTable::default());
        }
        // The mean over the last interval's window (particles::load_mean), or, after no step,
        // the loads of the current state.
        let m = &self.load_mean;
        let loads = if m.samples > 0 && m.step == self.solver.step_count() { m.mean.clone() } else { self.solver.grain_loads()? };
        Ok(GrainTable::from_loads(&loads, self.solver.grains(), &self.scene.units, self.scene.geometry.origin_m())?)
    }

    /// A load that no stable fluid can exert (`implausible_load`), named.
    pub fn implausible_load(&self, table: &GrainTable) -> Option<String> {
        implausible_load(table, &self.ids, self.scene.units.pressure_pa(self.scene.params.rho_l / 3.0))
    }

    /// The wire loads of a table.
    pub fn wire_loads(&self, table: &GrainTable) -> Vec<GrainLoad> {
        (0..table.len())
            .map(|i| GrainLoad {
                id: self.ids[i],
                force: table.force_n[i],
                torque: table.torque_nm[i],
                wetted_fraction: table.wetted_fraction[i],
            })
            .collect()
    }

    /// A reply header with the session's current clock, diagnostics and last analysis
    /// (`analysis_fresh` is the caller's to set).
    pub fn reply(&self, sequence: u64, steps: u64, fresh: bool) -> ReplyHeader {
        let d = &self.last;
        let u = &self.scene.units;
        let mut r = ReplyHeader {
            session_key: self.key,
            sequence,
            status: Status::Ok as u32,
            diagnostics_fresh: fresh as u32,
            lbm_steps_total: self.solver.step_count(),
            lbm_steps: steps,
            fluid_time_s: self.t0_s + self.solver.step_count() as f64 * u.dt_s,
            water_volume_m3: u.volume_m3(d.water_volume),
            water_change_rel: if self.initial_water > 0.0 { d.conserved_water() / self.initial_water - 1.0 } else { 0.0 },
            max_mach: crate::lattice::mach(d.max_speed),
            shift_pending_lu: self.shift.left,
            water_shifted_m3: u.volume_m3(self.shifted_now),
            ..Default::default()
        };
        if let Some(a) = &self.analysis {
            let w = &a.state;
            r.analysis_step = a.step;
            r.saturation = w.saturation;
            r.suction_pa = w.suction.map_or(f64::NAN, |s| u.pressure_pa(s));
            r.air_pressure_pa = w.air_pressure.map_or(f64::NAN, |p| u.pressure_pa(p));
            r.water_clusters = w.cluster_count() as u64;
            r.air_bubbles = w.bubbles() as u64;
            r.largest_cluster_share = w.largest_cluster_share();
            r.unresolved_share = if w.water_volume > 0.0 { w.unresolved_volume / w.water_volume } else { 0.0 };
            r.interface_area_m2 = u.length_m(1.0).powi(2) * a.area;
            r.interface_motion_m = a.motion.map_or(f64::NAN, |m| u.length_m(m));
            r.motion_interval_s = u.time_s(a.interval as f64);
            r.kinetic_energy_j = u.to_si(Quantity::Energy, a.kinetic_energy);
            r.pressure_spread_pa = w.pressure_spread.map_or(f64::NAN, |p| u.pressure_pa(p));
            r.water_volume_sharp_m3 = u.volume_m3(w.water_volume_sharp);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fluid after an interval with a moving grain does not depend on how the interval
    /// was cut into chunks (which follow the wall time): loads and diagnostics agree bit for
    /// bit between chunks of 1, 7 and 64 steps.
    #[test]
    fn moving_grains_do_not_depend_on_the_chunks() {
        let scene = concat!(
            include_str!("../../../scenes/fragments/water_air_10um.toml"),
            r#"
[domain]
size_m = [200e-6, 160e-6, 160e-6]
dx_m = 10e-6
[[water]]
shape = "sphere"
centre_m = [100e-6, 80e-6, 80e-6]
radius_m = 45e-6
kind = "drop"
[[materials]]
contact_angle_deg = 30
"#
        );
        let grain = |id: u64, x: f64, v: f64| protocol::handshake::GrainSpec {
            id,
            radius_m: 35e-6,
            material: 0,
            position_m: [x, 80e-6, 80e-6],
            velocity_m_s: [v, 0.0, 0.0],
            angular_velocity_rad_s: [0.0; 3],
        };
        let hello = Hello::new("chunks", "test", scene.into(), vec![grain(1, 55e-6, 0.02), grain(2, 145e-6, -0.02)]);
        let run = |policy: u64| {
            let mut s = Session::open(&hello, Backend::Cpu, 1).expect("session");
            let start = s.dem_start(&hello);
            let target = s.solver.step_count() + 150;
            s.advance_in_chunks(&start, target, &mut || Ok(()), &mut |_, _| policy).expect("advance");
            let loads: Vec<([f64; 3], [f64; 3])> = s.solver.grain_loads().expect("loads").iter().map(|l| (l.force, l.torque)).collect();
            let d = s.solver.diagnostics().expect("diagnostics");
            (loads, d.water_volume, d.max_speed)
        };
        let one = run(1);
        assert!(one.0.iter().any(|(f, _)| f[0] != 0.0), "the grains feel no load: {:?}", one.0);
        for policy in [7, 64] {
            assert_eq!(run(policy), one, "chunks of {policy} steps");
        }
    }
}
