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

#[cfg(test)]
mod tests {
    use super::*;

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
}
