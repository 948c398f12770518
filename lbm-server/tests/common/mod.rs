//! Shared builders and measurement helpers for the physics validation tests
//! (`tests/validation_*.rs`, documented in docs/validation.md).
//!
//! Every test builds its solver through `solver()`, i.e. `Backend::from_env()`: `auto` by
//! default (a hardware GPU if there is one, else the native CPU engine), or
//! `LBM_BACKEND=gpu|cpu|reference`. When the environment
//! variable `LBM_VALIDATION_OUT` names a folder, tests also write their measured numbers
//! there as CSV files (`scripts/plot_validation.py` plots them).
#![allow(dead_code)]

pub mod agreement;
pub mod drive;
pub mod json;
pub mod pair;
pub mod process;
pub mod yade;

use lbm_server::backend::{make_solver, Backend};
use lbm_server::grid::{profile, Dims, Flag, Setup, FLUID};
use lbm_server::particles::{load_mean, paint, Sphere};
use lbm_server::physics::params::LatticeParams;
use lbm_server::solver::{Fields, Solver};
use std::io::Write;
use std::time::Instant;

/// Lattice speed of sound squared of the hydrodynamic lattice (D3Q19).
pub const CS2: f64 = 1.0 / 3.0;

/// Baseline parameters used by the validation tests unless a test says otherwise:
/// D3Q19 hydrodynamics, D3Q7 phase field, BGK, W = 4, M = 0.05, gamma = 0.01,
/// tau = 0.8 in both phases, water density 1 and air density `1 / rho_ratio`.
pub fn params(rho_ratio: f64) -> LatticeParams {
    LatticeParams { rho_g: 1.0 / rho_ratio, ..LatticeParams::reference() }
}

/// The backend the suite runs on (`LBM_BACKEND=auto|gpu|cpu|reference`, default auto).
pub fn backend() -> Backend {
    Backend::from_env()
}

/// Build a solver for `setup` on `Backend::from_env()`; panics with the reason if the
/// backend cannot be built (a validation test cannot do anything useful without one).
pub fn solver(setup: &Setup) -> Box<dyn Solver> {
    let s = make_solver(setup, backend()).unwrap_or_else(|e| panic!("cannot build the {:?} solver: {e:#}", backend()));
    println!("[backend {} | {}x{}x{} nodes]", s.backend(), setup.dims.nx, setup.dims.ny, setup.dims.nz);
    s
}

/// Laplace pressure jump of a drop (water inside, `water_inside`) or a bubble, used to
/// initialise the pressure: p = p_air + phi dp_water, p* = p / (rho(phi) cs2).
fn pstar_from_pressure(p: &LatticeParams, phi: f64, pressure: f64) -> f64 {
    pressure / (p.density(phi) * CS2)
}

/// A sphere of radius `r` centred at `c` (node coordinates, periodic box): a water drop
/// (`water_inside`) or an air bubble, with the equilibrium tanh profile and the Laplace
/// pressure `p_in - p_out = 2 gamma / r` already in place, so that the run starts without
/// the acoustic transient of a pressure jump built from nothing.
pub fn sphere_setup(dims: Dims, p: LatticeParams, c: [f64; 3], r: f64, water_inside: bool) -> Setup {
    let n = dims.count();
    let mut phi = vec![0.0; n];
    let mut pstar = vec![0.0; n];
    let dp = 2.0 * p.sigma / r;
    for k in 0..n {
        let x = dims.coords(k);
        let d = (0..3).map(|a| (x[a] as f64 - c[a]).powi(2)).sum::<f64>().sqrt();
        // Water fraction, and the pressure that goes with it (water pressure minus air).
        let f = profile(r - d, p.width);
        phi[k] = if water_inside { f } else { 1.0 - f };
        let pressure = if water_inside { dp * f } else { -dp * (1.0 - f) };
        pstar[k] = pstar_from_pressure(&p, phi[k], pressure);
    }
    let mut s = Setup::new(dims, p, phi);
    s.pstar = pstar;
    s
}

/// A drop of radius `r0` on a fixed sphere (centre `cs`, radius `rs`) along the unit
/// direction `dir`, started as the cap of contact angle `theta_deg` so that a run only
/// relaxes: the drop's centre is d0 = sqrt(rs^2 + r0^2 - 2 rs r0 cos theta) from the
/// sphere's (law of cosines). The grain is painted; returns the setup and d0.
pub fn sessile_drop(dims: Dims, p: LatticeParams, cs: [f64; 3], rs: f64, r0: f64, theta_deg: f64, dir: [f64; 3]) -> (Setup, f64) {
    let d0 = (rs * rs + r0 * r0 - 2.0 * rs * r0 * theta_deg.to_radians().cos()).sqrt();
    let cd: [f64; 3] = std::array::from_fn(|a| cs[a] + dir[a] * d0);
    let phi = (0..dims.count())
        .map(|k| {
            let x = dims.coords(k);
            let d = (0..3).map(|a| (x[a] as f64 - cd[a]).powi(2)).sum::<f64>().sqrt();
            profile(r0 - d, p.width)
        })
        .collect();
    let mut setup = Setup::new(dims, p, phi);
    paint(&mut setup, &[Sphere::new(cs, rs, 0)]);
    (setup, d0)
}

/// Mark every node of z-layer `z` as solid material `mat` (flag `mat + 1`).
pub fn solid_layer(setup: &mut Setup, z: usize, mat: u32) {
    let d = setup.dims;
    for y in 0..d.ny {
        for x in 0..d.nx {
            let k = d.index(x, y, z);
            setup.flags[k] = mat + 1 as Flag;
            setup.phi[k] = 0.0;
        }
    }
}

pub fn is_fluid(f: &Fields, k: usize) -> bool {
    f.flags[k] == FLUID
}

/// Positions (in node units along the line, fractional) where `v` crosses `level`,
/// by linear interpolation between neighbouring samples (not wrapping around).
/// Near phi = 1/2 the tanh profile is at its inflection point, so linear interpolation is
/// accurate to O(dx^3) there.
pub fn crossings(v: &[f64], level: f64) -> Vec<f64> {
    let mut out = Vec::new();
    for i in 0..v.len().saturating_sub(1) {
        let (a, b) = (v[i] - level, v[i + 1] - level);
        if a == 0.0 {
            out.push(i as f64);
        } else if a * b < 0.0 {
            out.push(i as f64 + a / (a - b));
        }
    }
    out
}

/// phi along the line through (y, z) in x, over all nx nodes.
pub fn line_x(f: &Fields, y: usize, z: usize) -> Vec<f64> {
    (0..f.dims.nx).map(|x| f.phi[f.dims.index(x, y, z)]).collect()
}
pub fn line_y(f: &Fields, x: usize, z: usize) -> Vec<f64> {
    (0..f.dims.ny).map(|y| f.phi[f.dims.index(x, y, z)]).collect()
}
pub fn line_z(f: &Fields, x: usize, y: usize) -> Vec<f64> {
    (0..f.dims.nz).map(|z| f.phi[f.dims.index(x, y, z)]).collect()
}

/// Radius of the phi = 1/2 surface of a sphere centred on node `c`: the mean of the six
/// half-axis distances from `c` to the interpolated crossings along the grid lines through
/// `c` (x, y and z lines). Panics if a line does not cross exactly twice.
pub fn sphere_radius_half(f: &Fields, c: [usize; 3]) -> f64 {
    let mut sum = 0.0;
    for (line, ca) in [(line_x(f, c[1], c[2]), c[0]), (line_y(f, c[0], c[2]), c[1]), (line_z(f, c[0], c[1]), c[2])] {
        let x = crossings(&line, 0.5);
        assert_eq!(x.len(), 2, "the phi = 1/2 surface should cross each axis twice: {x:?}");
        sum += (ca as f64 - x[0]) + (x[1] - ca as f64);
    }
    sum / 6.0
}

/// Sum of phi over fluid nodes (f64, on the host).
pub fn water_sum(f: &Fields) -> f64 {
    (0..f.dims.count()).filter(|&k| is_fluid(f, k)).map(|k| f.phi[k]).sum()
}

/// Largest |u| over fluid nodes.
pub fn max_speed(f: &Fields) -> f64 {
    (0..f.dims.count()).filter(|&k| is_fluid(f, k)).map(|k| f.velocity[k].iter().map(|c| c * c).sum::<f64>().sqrt()).fold(0.0, f64::max)
}

/// Folder for CSV output when `LBM_VALIDATION_OUT` is set (created if missing).
pub fn out_dir() -> Option<std::path::PathBuf> {
    let d = std::env::var_os("LBM_VALIDATION_OUT")?;
    let d = std::path::PathBuf::from(d);
    std::fs::create_dir_all(&d).ok()?;
    Some(d)
}

/// Write a CSV file `name` (header line, then rows) under `LBM_VALIDATION_OUT`, if set.
pub fn write_csv(name: &str, header: &str, rows: &[Vec<f64>]) {
    let Some(d) = out_dir() else { return };
    let path = d.join(name);
    let mut s = String::new();
    s.push_str(header);
    s.push('\n');
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{v:.9e}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    let mut file = std::fs::File::create(&path).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    file.write_all(s.as_bytes()).expect("write csv");
    println!("[wrote {}]", path.display());
}

/// Wall-clock timer for the printed run times.
pub struct Timer(Instant, &'static str);
impl Timer {
    pub fn start(name: &'static str) -> Self {
        Timer(Instant::now(), name)
    }
    pub fn secs(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}
impl Drop for Timer {
    fn drop(&mut self) {
        println!("[{}: {:.1} s on {:?}]", self.1, self.secs(), backend());
    }
}

/// The loads after `steps` steps of a scene run standalone, as a served interval of the last
/// `interval` of them sends them (the mean over its window, particles::load_mean): `fluid_toml` (no grains, no
/// output) with equal grains of `radius` (m) at `centres` (m) as [[grains]]. What a coupled
/// run of the same scene must reproduce (tests/serve.rs, tests/yade_e2e.rs).
pub fn standalone_loads(
    fluid_toml: &str,
    centres: &[[f64; 3]],
    radius: f64,
    steps: u64,
    interval: u64,
) -> lbm_server::output::grains::GrainTable {
    let mut text = fluid_toml.to_string();
    for c in centres {
        text += &format!("[[grains]]\ncentre_m = [{:e}, {:e}, {:e}]\nradius_m = {radius:e}\n", c[0], c[1], c[2]);
    }
    text += "[output]\nsteps = 1\n";
    let scene = lbm_server::scene::Scene::from_toml_str(&text).expect("scene");
    let mut solver = make_solver(&scene.setup(), Backend::from_env()).expect("solver");
    // What a served interval sends: the mean over its window (server::session).
    assert!((1..=steps).contains(&interval), "interval {interval} of {steps} steps");
    let window = load_mean::window(interval);
    solver.advance(steps - interval).expect("advance");
    let mut mean = load_mean::LoadMean::default();
    if load_mean::samples_before(interval) {
        mean.add(solver.step_count(), solver.grain_loads().expect("loads"));
    }
    solver.advance(interval - window).expect("advance");
    for _ in 0..window {
        solver.advance(1).expect("advance");
        mean.add(solver.step_count(), solver.grain_loads().expect("loads"));
    }
    let loads = mean.mean;
    lbm_server::output::grains::GrainTable::from_loads(&loads, solver.grains(), &scene.units, scene.geometry.origin_m()).expect("table")
}
