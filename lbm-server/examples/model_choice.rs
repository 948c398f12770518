//! The measurements behind the default lattices and collision operator (docs/model.md).
//!
//! For each hydrodynamic lattice (D3Q19, D3Q27) with the D3Q7 phase field, and
//! collision operator (BGK, TRT):
//! - accuracy: a static drop (R = 8 lu, density ratio 1000, sigma = 0.01) in a periodic
//!   32^3 box: Laplace error |dp - 2 sigma/R| / (2 sigma/R) and spurious speed after 2000 steps;
//! - stability: the same drop with water at tau_l in {0.6, 0.55, 0.52, 0.51, 0.505} and air
//!   15x more viscous (kinematic, as real air), i.e. tau_g = 1/2 + 15 (tau_l - 1/2): the
//!   smallest tau_l that stays finite and below Mach 0.3 for 1000 steps.
//!
//! Cost per step is the MLUPS of the same runs.
//!
//! Run: `cargo run --release --example model_choice` (GPU or lavapipe).

use lbm_server::backend::{make_solver, Backend};
use lbm_server::bench::drop_setup;
use lbm_server::lattice::LatticeKind::{self, *};
use lbm_server::physics::params::Collision;
use std::time::Instant;

fn run(lg: LatticeKind, lh: LatticeKind, c: Collision, tau_l: f64, tau_g: f64, steps: u64) -> anyhow::Result<(bool, f64, f64, f64)> {
    let mut s = drop_setup(32, lg, lh);
    s.params.collision = c;
    s.params.sigma = 0.01;
    s.params.tau_l = tau_l;
    s.params.tau_g = tau_g;
    let mut solver = make_solver(&s, Backend::from_env())?;
    let t = Instant::now();
    let mut ok = true;
    for _ in 0..(steps / 250) {
        solver.advance(250)?;
        let d = solver.diagnostics()?;
        if d.nonfinite > 0 || d.max_speed > 0.3 / 3f64.sqrt() {
            ok = false;
            break;
        }
    }
    let secs = t.elapsed().as_secs_f64();
    let d = solver.diagnostics()?;
    let r = (3.0 * d.water_volume / (4.0 * std::f64::consts::PI)).cbrt();
    let want = 2.0 * s.params.sigma / r;
    let err = ((d.pressure_water - d.pressure_air) - want).abs() / want;
    let mlups = s.dims.count() as f64 * solver.step_count() as f64 / secs / 1e6;
    Ok((ok, err, d.max_speed, mlups))
}

fn main() -> anyhow::Result<()> {
    println!("| g | h | collision | Laplace error (tau 0.8) | spurious max |u| | MLUPS | smallest stable tau_l (air 15x water) |");
    println!("|---|---|---|---|---|---|---|");
    for (lg, lh) in [(D3Q19, D3Q7), (D3Q27, D3Q7)] {
        for c in [Collision::Bgk, Collision::Trt] {
            let (_, err, umax, mlups) = run(lg, lh, c, 0.8, 0.8, 2000)?;
            let mut smallest = None;
            for tau_l in [0.6, 0.55, 0.52, 0.51, 0.505] {
                let (ok, ..) = run(lg, lh, c, tau_l, 0.5 + 15.0 * (tau_l - 0.5), 1000)?;
                if !ok {
                    break;
                }
                smallest = Some(tau_l);
            }
            println!(
                "| {} | {} | {:?} | {:.2} % | {:.2e} | {:.1} | {} |",
                lg.name(),
                lh.name(),
                c,
                100.0 * err,
                umax,
                mlups,
                smallest.map(|t| format!("{t}")).unwrap_or_else(|| "> 0.6".into())
            );
        }
    }
    Ok(())
}
