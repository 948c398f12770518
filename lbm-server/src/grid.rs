//! The node grid, the solid map and the initial state shared by both solvers.
//!
//! Index space is periodic on every axis. A no-slip wall is a layer of solid nodes, so
//! walls, grains and any solid mask go through one bounce-back and one wetting rule; the
//! wall sits half-way between the last fluid node and the first solid node.

use crate::physics::params::LatticeParams;

/// Node flag: 0 = fluid, m + 1 = solid of material m (its contact angle).
pub type Flag = u32;
pub const FLUID: Flag = 0;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Dims {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
}

impl Dims {
    pub fn new(nx: usize, ny: usize, nz: usize) -> Self {
        Dims { nx, ny, nz }
    }
    pub fn count(&self) -> usize {
        self.nx * self.ny * self.nz
    }
    #[inline]
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.nx * (y + self.ny * z)
    }
    #[inline]
    pub fn coords(&self, n: usize) -> [usize; 3] {
        [n % self.nx, (n / self.nx) % self.ny, n / (self.nx * self.ny)]
    }
    /// Periodic neighbour of node n along integer offset e.
    #[inline]
    pub fn neighbour(&self, n: usize, e: [i32; 3]) -> usize {
        self.neighbour_at(self.coords(n), e)
    }
    /// The 8 corners of the cell around node coordinates `x` (periodic): each corner's node
    /// and trilinear weight, corner c at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1).
    #[inline]
    pub fn cell_weights(&self, x: [f64; 3]) -> [(usize, f64); 8] {
        let base = x.map(f64::floor);
        let f = [x[0] - base[0], x[1] - base[1], x[2] - base[2]];
        let wt = |a: usize, o: usize| if o == 1 { f[a] } else { 1.0 - f[a] };
        let offset = |c: usize| [c & 1, (c >> 1) & 1, (c >> 2) & 1];
        let weight = |o: [usize; 3]| wt(0, o[0]) * wt(1, o[1]) * wt(2, o[2]);
        let len = [self.nx, self.ny, self.nz];
        if (0..3).all(|a| base[a] >= 0.0 && base[a] + 1.0 < len[a] as f64) {
            // A cell none of whose corners wraps (nearly all): nodes by offset from the
            // first, without the periodic arithmetic.
            let k0 = self.index(base[0] as usize, base[1] as usize, base[2] as usize);
            std::array::from_fn(|c| {
                let o = offset(c);
                (k0 + o[0] + self.nx * (o[1] + self.ny * o[2]), weight(o))
            })
        } else {
            std::array::from_fn(|c| {
                let o = offset(c);
                (self.neighbour_at([0, 0, 0], std::array::from_fn(|a| (base[a] + o[a] as f64) as i32)), weight(o))
            })
        }
    }

    /// `cell_weights` with each corner's coordinates unwrapped next to `x`.
    pub fn cell_corners(&self, x: [f64; 3]) -> [(usize, f64, [f64; 3]); 8] {
        let base = x.map(f64::floor);
        let w = self.cell_weights(x);
        std::array::from_fn(|c| {
            (w[c].0, w[c].1, [base[0] + (c & 1) as f64, base[1] + ((c >> 1) & 1) as f64, base[2] + ((c >> 2) & 1) as f64])
        })
    }

    /// Periodic neighbour of the node at `c` along integer offset e: for a node whose
    /// neighbours are all wanted, the coordinates' divisions are done once.
    #[inline]
    pub fn neighbour_at(&self, c: [usize; 3], e: [i32; 3]) -> usize {
        // Offsets are lattice vectors (|d| <= 1) nearly always: a compare, not a division.
        let w = |c: usize, d: i32, len: usize| {
            let s = c as i64 + d as i64;
            let l = len as i64;
            (if s < 0 {
                if s >= -l {
                    s + l
                } else {
                    s.rem_euclid(l)
                }
            } else if s >= l {
                if s < 2 * l {
                    s - l
                } else {
                    s.rem_euclid(l)
                }
            } else {
                s
            }) as usize
        };
        self.index(w(c[0], e[0], self.nx), w(c[1], e[1], self.ny), w(c[2], e[2], self.nz))
    }
    pub fn as_array(&self) -> [usize; 3] {
        [self.nx, self.ny, self.nz]
    }
}

/// Everything a solver needs to start: grid, lattice numbers, solid map, initial fields.
#[derive(Clone, Debug)]
pub struct Setup {
    pub dims: Dims,
    pub params: LatticeParams,
    pub flags: Vec<Flag>,
    /// Initial phase field (1 = water, 0 = air) at every node (ignored in solids).
    pub phi: Vec<f64>,
    /// Initial normalised pressure p* = p / (rho cs2); zero if not given.
    pub pstar: Vec<f64>,
    /// Initial velocity (lattice units).
    pub velocity: Vec<[f64; 3]>,
    /// Spherical grains painted into `flags` (particles::paint), and per node the owning
    /// grain index + 1 (0: fluid, wall or mask solid).
    pub grains: Vec<crate::particles::sphere::Sphere>,
    pub owner: Vec<u32>,
}

impl Setup {
    /// A fluid-only setup at rest with the given phase field.
    pub fn new(dims: Dims, params: LatticeParams, phi: Vec<f64>) -> Self {
        let n = dims.count();
        Setup {
            dims,
            params,
            flags: vec![FLUID; n],
            phi,
            pstar: vec![0.0; n],
            velocity: vec![[0.0; 3]; n],
            grains: Vec::new(),
            owner: vec![0; n],
        }
    }

    pub fn is_solid(&self, n: usize) -> bool {
        self.flags[n] != FLUID
    }

    pub fn fluid_count(&self) -> usize {
        self.flags.iter().filter(|&&f| f == FLUID).count()
    }
}

/// Equilibrium interface profile phi(xi) = 1/2 + 1/2 tanh(2 xi / W) (paper eq. 3), with xi
/// the signed distance, positive on the water side.
pub fn profile(xi: f64, width: f64) -> f64 {
    0.5 + 0.5 * (2.0 * xi / width).tanh()
}

/// The part of a node's cell on the water side of the phi = 1/2 surface: the node's signed
/// distance read back through the equilibrium profile, xi = (W/4) ln(phi / (1 - phi)), as
/// the cell fraction 1/2 + xi clamped to [0, 1] (on a sphere of radius R this reads
/// 1 / (4 R^2) of the volume high).
///
/// Summed over nodes it is the volume inside the sharp interface, which is what the
/// Young-Laplace solution and a physical water volume mean. The sum of phi is not: it also
/// counts the profile's excess on curved interfaces (a drop of radius R holds
/// pi^2 W^2 / (16 R^2) of its volume more) and, much larger, in the wedges where an
/// interface meets a wall at theta < 90 deg (about (pi^2 W^2 / 96) cot theta per unit of
/// contact line). docs/validation.md, section 7.1.
pub fn sharp_fraction(phi: f64, width: f64) -> f64 {
    let p = phi.clamp(1e-12, 1.0 - 1e-12);
    (0.5 + 0.25 * width * (p / (1.0 - p)).ln()).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn sharp_volume_of_a_diffuse_drop_is_its_phi_half_sphere() {
        // A drop of radius R with the equilibrium profile, centre off the nodes. Reference:
        // 4/3 pi R^3 for the sharp volume, and the sum of phi exceeds it by pi^2 W^2 / (16 R^2)
        // to leading order (the second moment of the logistic profile times the area): 27 %
        // at R = 6, W = 4, against 0.7 % for the sharp volume.
        for (radius, width) in [(6.0, 4.0), (10.0, 4.0), (10.0, 6.0), (16.0, 4.0)] {
            let n = 2 * (radius as usize + 2 * width as usize);
            let c = [n as f64 / 2.0 + 0.17, n as f64 / 2.0 - 0.29, n as f64 / 2.0 + 0.41];
            let (mut sum, mut sharp) = (0.0, 0.0);
            for z in 0..n {
                for y in 0..n {
                    for x in 0..n {
                        let r = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2) + (z as f64 - c[2]).powi(2)).sqrt();
                        let phi = profile(radius - r, width);
                        sum += phi;
                        sharp += sharp_fraction(phi, width);
                    }
                }
            }
            let exact = 4.0 / 3.0 * PI * radius.powi(3);
            let excess = PI * PI * width * width / (16.0 * radius * radius);
            // The linear cell fraction reads a curved shell high by pi R / 3 (the ramp's first
            // moment, -1/24, times the shell's area change -8 pi R): 1 / (4 R^2) of the
            // volume, 0.7 % at R = 6 and 0.1 % at R = 16.
            let bias = PI * radius / 3.0;
            assert!(((sharp - exact) / bias - 1.0).abs() < 0.1, "R {radius} W {width}: sharp {sharp:.1} vs {exact:.1} + {bias:.1}");
            assert!(((sum / exact - 1.0) / excess - 1.0).abs() < 0.1, "R {radius} W {width}: sum of phi {sum:.1}, excess {excess:.3}");
        }
    }

    #[test]
    fn neighbours_wrap_periodically_for_any_offset() {
        // Reference: the periodic image by Euclidean remainder, for offsets within and
        // beyond one box length (the fast path and its fallback).
        let d = Dims::new(3, 4, 5);
        let wrap = |c: usize, k: i32, len: usize| (c as i64 + k as i64).rem_euclid(len as i64) as usize;
        for n in 0..d.count() {
            let [x, y, z] = d.coords(n);
            for e in [[1, 0, 0], [-1, -1, 0], [0, 1, -1], [3, -4, 5], [-7, 9, -11], [6, 8, 10]] {
                let want = d.index(wrap(x, e[0], d.nx), wrap(y, e[1], d.ny), wrap(z, e[2], d.nz));
                assert_eq!(d.neighbour(n, e), want, "node {n} offset {e:?}");
            }
        }
    }

    #[test]
    fn cell_corners_are_the_periodic_images_with_trilinear_weights() {
        // Reference: each corner's node by Euclidean remainder of its unwrapped coordinates,
        // for cells inside the box (the offset path) and across every face (the wrapping
        // one); the weights sum to 1 and reproduce x (trilinear interpolation of a linear
        // function), to round-off.
        let d = Dims::new(4, 5, 6);
        let wrap = |c: f64, len: usize| (c as i64).rem_euclid(len as i64) as usize;
        for x in [[1.25, 2.5, 3.75], [0.0, 0.0, 0.0], [3.5, 4.2, 5.9], [-0.3, 2.0, 1.1], [2.9, -1.5, 6.4], [1.5, 3.99, 4.999]] {
            let mut wsum = 0.0;
            let mut mean = [0.0; 3];
            for (n, w, at) in d.cell_corners(x) {
                assert_eq!(n, d.index(wrap(at[0], d.nx), wrap(at[1], d.ny), wrap(at[2], d.nz)), "x {x:?} corner {at:?}");
                wsum += w;
                for a in 0..3 {
                    mean[a] += w * at[a];
                }
            }
            assert!((wsum - 1.0).abs() < 1e-12, "x {x:?}: weights sum to {wsum}");
            assert!((0..3).all(|a| (mean[a] - x[a]).abs() < 1e-12), "x {x:?}: weights give {mean:?}");
        }
    }
}
