//! Ghost phi in boundary solids (the wetting condition), shared by every CPU instance and
//! mirrored by `gpu/shaders/phase.wgsl` (`wetting`). Computed in f64 whatever the engine's
//! precision: it touches only the boundary solids. The geometry (probe, corners, weights,
//! distance) is planned when the map or a grain changes, the values every step.

use super::real::Real;
use crate::grid::{Dims, Flag, FLUID};
use crate::lattice::Lattice;
use crate::particles::{wetting_probe, Sphere};
use crate::physics::params::{wetting_ghost, wetting_ghost_logistic, LatticeParams};

/// How the ghost phi of one boundary solid is made from the fluid's phi: everything but the
/// phi values themselves, which depends only on the solid map and the grain's position, so
/// it is planned once per map and grain state and evaluated every step (`eval`).
#[derive(Clone, Debug, PartialEq)]
pub enum Ghost {
    /// On a grain: the wetting condition integrated along the true normal (logistic) from
    /// phi interpolated at the probe over the fluid corners `k` with weights `w` (zero for
    /// solid corners), over the normal distance `d`.
    Probe { k: [u32; 8], w: [f64; 8], a: f64, d: f64 },
    /// Walls, masks, or grains whose probe has no fluid around it: the midpoint condition
    /// towards each fluid neighbour (node, weight).
    Neighbours { m: Vec<(u32, f64)>, a: f64 },
}

/// The plan of the ghost phi of boundary solid s. On a grain: the wetting condition along
/// the true sphere normal, from phi interpolated (trilinear, fluid nodes only) at the probe
/// point of `particles::wetting_probe`, so curved walls carry no staircase bias. Elsewhere
/// (walls, masks), or where no fluid node surrounds the probe: the condition towards each
/// fluid face neighbour, averaged; solids that touch fluid only along an edge or corner use
/// the weighted fluid neighbours of the hydrodynamic stencil instead.
pub fn plan(s: usize, dims: Dims, flags: &[Flag], p: &LatticeParams, faces: &Lattice, lg: &Lattice, grain: Option<&Sphere>) -> Ghost {
    let mat = (flags[s] - 1) as usize;
    let theta = p.contact_angle(mat);
    let a = 4.0 / p.width * theta.cos();
    if let Some(sphere) = grain {
        let (probe, dist) = wetting_probe(dims, s, sphere);
        let cs = dims.coords(s);
        let x_s = [cs[0] as f64, cs[1] as f64, cs[2] as f64];
        if let Some((k, w, centroid)) = fluid_corners(dims, flags, probe) {
            // The renormalised interpolation samples phi at the weight centroid of the fluid
            // corners, further out than the probe when solid corners drop out: extrapolate
            // over the centroid's normal distance instead (exact for a linear field).
            let n = [(probe[0] - x_s[0]) / dist, (probe[1] - x_s[1]) / dist, (probe[2] - x_s[2]) / dist];
            let off = [centroid[0] - x_s[0], centroid[1] - x_s[1], centroid[2] - x_s[2]];
            let d = (off[0] * n[0] + off[1] * n[1] + off[2] * n[2]).max(dist);
            return Ghost::Probe { k, w, a, d };
        }
    }
    let mut m: Vec<(u32, f64)> =
        (1..faces.q()).map(|i| dims.neighbour(s, faces.e[i])).filter(|&m| flags[m] == FLUID).map(|m| (m as u32, 1.0)).collect();
    if m.is_empty() {
        m = (1..lg.q())
            .map(|i| (dims.neighbour(s, lg.e[i]), lg.w[i]))
            .filter(|&(m, _)| flags[m] == FLUID)
            .map(|(m, w)| (m as u32, w))
            .collect();
    }
    Ghost::Neighbours { m, a }
}

/// The ghost phi a plan gives for the current phi.
pub fn eval<T: Real>(g: &Ghost, phi: &[T]) -> f64 {
    match g {
        Ghost::Probe { k, w, a, d } => {
            let (mut acc, mut wsum) = (0.0, 0.0);
            for c in 0..8 {
                acc += w[c] * phi[k[c] as usize].f64();
                wsum += w[c];
            }
            wetting_ghost_logistic(acc / wsum, *a, *d)
        }
        Ghost::Neighbours { m, a } => {
            let (mut sum, mut wsum) = (0.0, 0.0);
            for &(n, w) in m {
                sum += w * wetting_ghost(phi[n as usize].f64(), *a, 1.0);
                wsum += w;
            }
            if wsum > 0.0 {
                sum / wsum
            } else {
                0.0
            }
        }
    }
}

/// The corners of the cell around node coordinates x with their trilinear weights (zero for
/// solid corners) and the weight centroid of the fluid ones (node coordinates, unwrapped
/// next to x); None if the fluid corners carry less than 1 % of the weight.
fn fluid_corners(dims: Dims, flags: &[Flag], x: [f64; 3]) -> Option<([u32; 8], [f64; 8], [f64; 3])> {
    let (mut k, mut wk) = ([0u32; 8], [0f64; 8]);
    let (mut wsum, mut cen) = (0.0, [0.0; 3]);
    for (corner, (n, w, at)) in dims.cell_corners(x).into_iter().enumerate() {
        k[corner] = n as u32;
        if flags[n] == FLUID {
            wk[corner] = w;
            wsum += w;
            for a in 0..3 {
                cen[a] += w * at[a];
            }
        }
    }
    (wsum > 0.01).then(|| (k, wk, [cen[0] / wsum, cen[1] / wsum, cen[2] / wsum]))
}
