//! `lbm-server bench --laplace`: the static drop of ../shared/peers/lbmpy_laplace.py (64^3
//! periodic, R = 14, W = 5, M = 0.02, gamma = 1e-4, tau = 0.8 in both phases, density
//! ratio 1000), so that our engines and lbmpy are timed and checked on the same case: MLUPS
//! over the whole run and the Laplace error of dp = mean p inside (r < R - W) minus mean p
//! outside (r > R + 2W) against 2 gamma / R, as lbmpy_laplace.py measures it.

use crate::backend::{make_solver, Backend};
use crate::grid::{profile, Dims, Setup};
use crate::lattice::LatticeKind;
use crate::physics::params::LatticeParams;
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct LaplaceRow {
    pub backend: String,
    pub threads: usize,
    pub n: usize,
    pub lattice_g: LatticeKind,
    pub lattice_h: LatticeKind,
    pub steps: u64,
    pub seconds: f64,
    pub mlups: f64,
    pub dp_measured: f64,
    pub dp_expected: f64,
    pub rel_error: f64,
}

pub fn run(n: usize, lg: LatticeKind, lh: LatticeKind, steps: u64, backend: Backend) -> anyhow::Result<LaplaceRow> {
    let (radius, width, gamma) = (14.0, 5.0, 1e-4);
    let dims = Dims::new(n, n, n);
    let params = LatticeParams { mobility: 0.02, width, sigma: gamma, ..super::drop_params(lg, lh) };
    let c = n as f64 / 2.0;
    let dist = |k: usize| {
        let [x, y, z] = dims.coords(k);
        ((x as f64 - c).powi(2) + (y as f64 - c).powi(2) + (z as f64 - c).powi(2)).sqrt()
    };
    let phi = (0..dims.count()).map(|k| profile(radius - dist(k), width)).collect();
    let setup = Setup::new(dims, params, phi);
    let mut s = make_solver(&setup, backend)?;
    let t = Instant::now();
    s.advance(steps)?;
    let seconds = t.elapsed().as_secs_f64();
    let f = s.fields()?;
    let (mut pin, mut nin, mut pout, mut nout) = (0.0, 0usize, 0.0, 0usize);
    for k in 0..dims.count() {
        let r = dist(k);
        if r < radius - width {
            pin += f.pressure[k];
            nin += 1;
        } else if r > radius + 2.0 * width {
            pout += f.pressure[k];
            nout += 1;
        }
    }
    anyhow::ensure!(nin > 0 && nout > 0, "--laplace: the grid of {n}^3 is too small for the drop of R = {radius}");
    let dp = pin / nin as f64 - pout / nout as f64;
    let want = 2.0 * gamma / radius;
    anyhow::ensure!(dp.is_finite(), "--laplace: the drop went non-finite");
    Ok(LaplaceRow {
        backend: s.backend(),
        threads: rayon::current_num_threads(),
        n,
        lattice_g: lg,
        lattice_h: lh,
        steps,
        seconds,
        mlups: dims.count() as f64 * steps as f64 / seconds / 1e6,
        dp_measured: dp,
        dp_expected: want,
        rel_error: (dp - want) / want,
    })
}
