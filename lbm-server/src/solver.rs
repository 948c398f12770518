//! What every solver backend offers: advance, macroscopic fields, diagnostics.
//!
//! The CPU oracle and the GPU solver implement the same trait so that the scene runner,
//! the guards and the tests drive either without knowing which one it is.

use crate::grid::{Dims, Flag, FLUID};
use crate::particles::{GrainLoad, Sphere};

/// Macroscopic fields in lattice units (pressure p = p* rho cs2, velocity in lu/step).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Fields {
    pub dims: Dims,
    pub flags: Vec<Flag>,
    pub phi: Vec<f64>,
    pub pressure: Vec<f64>,
    pub velocity: Vec<[f64; 3]>,
}

impl Fields {
    /// All-zero fields (what solid nodes report) for a grid and its flags.
    pub fn zeroed(dims: Dims, flags: Vec<Flag>) -> Self {
        let n = dims.count();
        Fields { dims, flags, phi: vec![0.0; n], pressure: vec![0.0; n], velocity: vec![[0.0; 3]; n] }
    }
}

/// Bulk thresholds: a node counts as bulk water (air) when phi > 1 - BULK (phi < BULK),
/// i.e. more than ~2.3 lu from the phi = 1/2 surface for W = 4.
pub const BULK: f64 = 0.01;

/// Whole-domain reductions over fluid nodes, in lattice units.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Diagnostics {
    pub step: u64,
    pub fluid_nodes: u64,
    /// Sum of phi over fluid nodes (water volume in lu^3).
    pub water_volume: f64,
    /// Number of fluid nodes with phi > 1/2.
    pub water_nodes: u64,
    pub kinetic_energy: f64,
    pub momentum: [f64; 3],
    pub max_speed: f64,
    pub max_speed_node: u64,
    /// Mean pressure over bulk water / bulk air nodes (NaN where there is none).
    pub pressure_water: f64,
    pub pressure_air: f64,
    pub bulk_water_nodes: u64,
    pub bulk_air_nodes: u64,
    /// Number of fluid nodes whose phi, pressure or velocity is not finite, and the first.
    pub nonfinite: u64,
    pub first_nonfinite: Option<u64>,
    /// Water (sum of phi, lu^3) taken out by nodes that moving grains covered, and put in
    /// by refilling nodes they uncovered, since the start. The phase field is conserved up
    /// to these two: water_volume - uncovered + covered stays at its initial value.
    pub water_covered: f64,
    pub water_uncovered: f64,
    /// Water (lu^3) added by interface shifts (condensation positive, evaporation
    /// negative) since the start.
    pub water_shifted: f64,
}

/// The water a solver books outside the phase field's own conservation, since the start
/// (lu^3): taken out by nodes that moving grains covered, put in by refilling the nodes they
/// uncovered, and added by interface shifts (condensation positive, evaporation negative).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WaterBooks {
    pub covered: f64,
    pub uncovered: f64,
    pub shifted: f64,
}

impl Diagnostics {
    /// These diagnostics with the solver's water books.
    pub fn with_books(self, b: WaterBooks) -> Self {
        Diagnostics { water_covered: b.covered, water_uncovered: b.uncovered, water_shifted: b.shifted, ..self }
    }

    /// The water volume with the covering and uncovering by moving grains and the
    /// interface shifts undone: the quantity the solver conserves.
    pub fn conserved_water(&self) -> f64 {
        self.water_volume - self.water_uncovered + self.water_covered - self.water_shifted
    }
}

impl Diagnostics {
    /// Reference reduction on the host, in f64 (the GPU reduces in f32 partial sums).
    pub fn from_fields(f: &Fields, rho_l: f64, rho_g: f64, step: u64) -> Self {
        let mut r = Reducer::new(rho_l, rho_g);
        for n in 0..f.dims.count() {
            if f.flags[n] == FLUID {
                r.add(n as u64, f.phi[n], f.pressure[n], f.velocity[n]);
            }
        }
        r.finish(step)
    }
}

/// The whole-domain reductions of `Diagnostics`, node by node (fluid nodes only) and
/// mergeable, so that parts of the domain can be reduced apart and merged in order.
#[derive(Clone, Debug)]
pub struct Reducer {
    d: Diagnostics,
    rho_l: f64,
    rho_g: f64,
    pw: f64,
    pa: f64,
}

impl Reducer {
    pub fn new(rho_l: f64, rho_g: f64) -> Self {
        Reducer { d: Diagnostics::default(), rho_l, rho_g, pw: 0.0, pa: 0.0 }
    }

    /// Fluid node n with phi, pressure and velocity (lattice units).
    pub fn add(&mut self, n: u64, phi: f64, p: f64, u: [f64; 3]) {
        let d = &mut self.d;
        if !(phi.is_finite() && p.is_finite() && u.iter().all(|c| c.is_finite())) {
            if d.first_nonfinite.is_none() {
                d.first_nonfinite = Some(n);
            }
            d.nonfinite += 1;
            return;
        }
        d.fluid_nodes += 1;
        d.water_volume += phi;
        if phi > 0.5 {
            d.water_nodes += 1;
        }
        let rho = self.rho_g + phi * (self.rho_l - self.rho_g);
        let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        d.kinetic_energy += 0.5 * rho * u2;
        for a in 0..3 {
            d.momentum[a] += rho * u[a];
        }
        let s = u2.sqrt();
        if s > d.max_speed {
            d.max_speed = s;
            d.max_speed_node = n;
        }
        if phi > 1.0 - BULK {
            self.pw += p;
            d.bulk_water_nodes += 1;
        } else if phi < BULK {
            self.pa += p;
            d.bulk_air_nodes += 1;
        }
    }

    /// Add the nodes of `o`, which come after this reducer's in node order.
    pub fn merge(&mut self, o: &Reducer) {
        let (d, e) = (&mut self.d, &o.d);
        if d.first_nonfinite.is_none() {
            d.first_nonfinite = e.first_nonfinite;
        }
        d.nonfinite += e.nonfinite;
        d.fluid_nodes += e.fluid_nodes;
        d.water_volume += e.water_volume;
        d.water_nodes += e.water_nodes;
        d.kinetic_energy += e.kinetic_energy;
        for a in 0..3 {
            d.momentum[a] += e.momentum[a];
        }
        if e.max_speed > d.max_speed {
            d.max_speed = e.max_speed;
            d.max_speed_node = e.max_speed_node;
        }
        d.bulk_water_nodes += e.bulk_water_nodes;
        d.bulk_air_nodes += e.bulk_air_nodes;
        self.pw += o.pw;
        self.pa += o.pa;
    }

    pub fn finish(&self, step: u64) -> Diagnostics {
        let mut d = self.d.clone();
        d.step = step;
        d.fluid_nodes += d.nonfinite;
        d.pressure_water = if d.bulk_water_nodes > 0 { self.pw / d.bulk_water_nodes as f64 } else { f64::NAN };
        d.pressure_air = if d.bulk_air_nodes > 0 { self.pa / d.bulk_air_nodes as f64 } else { f64::NAN };
        d
    }
}

/// A solver's whole state for a checkpoint (server::checkpoint): the raw populations in the
/// backend's own storage (fixed-point h and f32 g on the GPU, in the AA layout of `step`; f64
/// on the CPU), the water books, and the grains (kinematics and the centres their staircase
/// was painted at), so that a solver built with the grains at `painted` and given this state
/// continues bit for bit.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SolverState {
    /// "gpu" or "cpu": a state only goes back into the backend that wrote it.
    pub backend: String,
    pub step: u64,
    pub books: WaterBooks,
    pub buffers: Vec<Vec<u8>>,
    pub grains: Vec<Sphere>,
    pub painted: Vec<[f64; 3]>,
    /// Repaints not yet applied (GPU: they wait for an even step).
    pub pending: Vec<crate::particles::Remap>,
}

pub trait Solver {
    /// Advance by `n` time steps.
    fn advance(&mut self, n: u64) -> anyhow::Result<()>;
    /// Number of steps done since the start.
    fn step_count(&self) -> u64;
    /// Macroscopic fields of the current state (a full read-back on the GPU: for output only).
    fn fields(&mut self) -> anyhow::Result<Fields>;
    /// Whole-domain reductions of the current state.
    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics>;
    /// A short name for logs ("cpu-f64", "gpu <adapter>").
    fn backend(&self) -> String;
    /// Keep a copy of the current state (on the device for the GPU) so that a run stopped by
    /// a guard can still write its last good state.
    fn save_snapshot(&mut self) -> anyhow::Result<()>;
    /// Return to the last saved snapshot; false if none was saved.
    fn restore_snapshot(&mut self) -> anyhow::Result<bool>;
    /// The grains' current kinematics (lattice units), in the setup's order.
    fn grains(&self) -> &[Sphere];
    /// New states for the same grains: position, velocity and angular velocity (radius and
    /// material fixed). Grains that moved more than `particles::solid_map::REPAINT_TOLERANCE`
    /// since their last repaint are repainted; covered nodes leave the water books and
    /// uncovered nodes are refilled (Diagnostics::water_covered / water_uncovered).
    fn set_grains(&mut self, grains: &[Sphere]) -> anyhow::Result<()>;
    /// Force and torque on every grain in the current state (particles::loads).
    fn grain_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>>;
    /// Shift the interface by `dxi` lattice units along its normal (paper eqs. 8-9,
    /// process::shift): dxi > 0 condenses, dxi < 0 evaporates; |dxi| above W/4 is refused
    /// (it would push phi out of [0, 1]). Returns
    /// the water added (lu^3), which also goes to Diagnostics::water_shifted.
    fn shift_interface(&mut self, dxi: f64) -> anyhow::Result<f64>;
    /// The whole state, for a checkpoint (`SolverState`).
    fn save_state(&mut self) -> anyhow::Result<SolverState>;
    /// Continue from a saved state. The solver must have been built from the same setup
    /// with its grains at `state.painted`; sizes and backend are checked.
    fn load_state(&mut self, state: SolverState) -> anyhow::Result<()>;
}

/// The part of `Solver::load_state` both backends share: check the state's backend and
/// buffer sizes against the solver's, check that `map` was painted where the state's was,
/// and give the map the state's grain kinematics (no repaint). The caller then copies the
/// buffers and books.
pub fn resume_common(state: &SolverState, backend: &str, sizes: &[usize], map: &mut crate::particles::SolidMap) -> anyhow::Result<()> {
    anyhow::ensure!(state.backend == backend, "the checkpoint was written by the {} backend, this solver is {backend}", state.backend);
    let got: Vec<usize> = state.buffers.iter().map(|b| b.len()).collect();
    anyhow::ensure!(got == sizes, "the checkpoint's buffers have {got:?} bytes, this solver's {sizes:?}: a different grid or lattice");
    let grains = map.grains.len();
    anyhow::ensure!(
        state.grains.len() == grains && state.painted.len() == grains,
        "the checkpoint holds {} grains, this solver {grains}",
        state.grains.len()
    );
    anyhow::ensure!(state.painted.as_slice() == map.painted(), "the checkpoint's grains were painted elsewhere than this solver's");
    let r = map.update(&state.grains, crate::particles::solid_map::REPAINT_TOLERANCE)?;
    anyhow::ensure!(r.is_empty(), "the checkpoint's grains are off their painted centres");
    Ok(())
}
