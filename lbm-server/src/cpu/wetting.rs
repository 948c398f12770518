//! Ghost phi in boundary solids (the wetting condition), shared by every CPU instance and
//! mirrored by `gpu/shaders/phase.wgsl` (`wetting`). Computed in f64 whatever the engine's
//! precision: it touches only the boundary solids.

use super::real::Real;
use crate::grid::{Dims, Flag, FLUID};
use crate::lattice::Lattice;
use crate::particles::{wetting_probe, Sphere};
use crate::physics::params::{wetting_ghost, wetting_ghost_logistic, LatticeParams};

/// Ghost phi of boundary solid s. On a grain: the wetting condition along the true sphere
/// normal, from phi interpolated (trilinear, fluid nodes only) at the probe point of
/// `particles::wetting_probe`, so curved walls carry no staircase bias. Elsewhere (walls,
/// masks), or where no fluid node surrounds the probe: the condition towards each fluid
/// face neighbour, averaged; solids that touch fluid only along an edge or corner use the
/// weighted fluid neighbours of the hydrodynamic stencil instead.
#[allow(clippy::too_many_arguments)]
pub fn ghost_phi<T: Real>(
    s: usize,
    dims: Dims,
    flags: &[Flag],
    phi: &[T],
    p: &LatticeParams,
    faces: &Lattice,
    lg: &Lattice,
    grain: Option<&Sphere>,
) -> f64 {
    let mat = (flags[s] - 1) as usize;
    let theta = p.contact_angles.get(mat).copied().unwrap_or(std::f64::consts::FRAC_PI_2);
    let a = 4.0 / p.width * theta.cos();
    if let Some(sphere) = grain {
        let (probe, dist) = wetting_probe(dims, s, sphere);
        let cs = dims.coords(s);
        let x_s = [cs[0] as f64, cs[1] as f64, cs[2] as f64];
        if let Some((phi_p, centroid)) = interpolate_fluid(dims, flags, phi, probe) {
            // The renormalised interpolation samples phi at the weight centroid of the fluid
            // corners, further out than the probe when solid corners drop out: extrapolate
            // over the centroid's normal distance instead (exact for a linear field).
            let n = [(probe[0] - x_s[0]) / dist, (probe[1] - x_s[1]) / dist, (probe[2] - x_s[2]) / dist];
            let off = [centroid[0] - x_s[0], centroid[1] - x_s[1], centroid[2] - x_s[2]];
            let d_eff = (off[0] * n[0] + off[1] * n[1] + off[2] * n[2]).max(dist);
            return wetting_ghost_logistic(phi_p, a, d_eff);
        }
    }
    let (mut sum, mut wsum) = (0.0, 0.0);
    for i in 1..faces.q() {
        let m = dims.neighbour(s, faces.e[i]);
        if flags[m] == FLUID {
            sum += wetting_ghost(phi[m].f64(), a, 1.0);
            wsum += 1.0;
        }
    }
    if wsum == 0.0 {
        for i in 1..lg.q() {
            let m = dims.neighbour(s, lg.e[i]);
            if flags[m] == FLUID {
                sum += lg.w[i] * wetting_ghost(phi[m].f64(), a, 1.0);
                wsum += lg.w[i];
            }
        }
    }
    if wsum > 0.0 {
        sum / wsum
    } else {
        0.0
    }
}

/// Trilinear interpolation of phi at node coordinates x over the fluid corners of its cell
/// (weights renormalised), with the weight centroid of those corners (node coordinates,
/// unwrapped next to x); None if the fluid corners carry less than 1 % of the weight.
pub fn interpolate_fluid<T: Real>(dims: Dims, flags: &[Flag], phi: &[T], x: [f64; 3]) -> Option<(f64, [f64; 3])> {
    let base = [x[0].floor(), x[1].floor(), x[2].floor()];
    let t = [x[0] - base[0], x[1] - base[1], x[2] - base[2]];
    let len = [dims.nx as i64, dims.ny as i64, dims.nz as i64];
    let (mut acc, mut wsum, mut cen) = (0.0, 0.0, [0.0; 3]);
    for corner in 0..8 {
        let o = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
        let mut w = 1.0;
        let mut idx = [0usize; 3];
        for a in 0..3 {
            w *= if o[a] == 1 { t[a] } else { 1.0 - t[a] };
            idx[a] = (base[a] as i64 + o[a] as i64).rem_euclid(len[a]) as usize;
        }
        let k = dims.index(idx[0], idx[1], idx[2]);
        if flags[k] == FLUID {
            acc += w * phi[k].f64();
            wsum += w;
            for a in 0..3 {
                cen[a] += w * (base[a] + o[a] as f64);
            }
        }
    }
    (wsum > 0.01).then(|| (acc / wsum, [cen[0] / wsum, cen[1] / wsum, cen[2] / wsum]))
}
