//! Discrete velocity sets (D3Q7, D3Q15, D3Q19, D3Q27).
//!
//! One table drives both the CPU oracle and the WGSL kernels (the GPU prelude is generated
//! from it), so the two can never disagree on ordering or weights.

use serde::{Deserialize, Serialize};

/// Mach number of a lattice speed (c_s^2 = 1/3 for every hydrodynamic lattice we allow).
pub fn mach(speed_lu: f64) -> f64 {
    speed_lu * 3f64.sqrt()
}

/// Which velocity set a distribution uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "UPPERCASE")]
pub enum LatticeKind {
    D3Q7,
    D3Q15,
    D3Q19,
    D3Q27,
}

impl LatticeKind {
    pub fn name(self) -> &'static str {
        match self {
            LatticeKind::D3Q7 => "D3Q7",
            LatticeKind::D3Q15 => "D3Q15",
            LatticeKind::D3Q19 => "D3Q19",
            LatticeKind::D3Q27 => "D3Q27",
        }
    }
}

/// A velocity set: integer velocities, weights, opposite directions and sound speed.
#[derive(Clone, Debug)]
pub struct Lattice {
    pub kind: LatticeKind,
    pub e: Vec<[i32; 3]>,
    pub w: Vec<f64>,
    pub opp: Vec<usize>,
    /// Lattice speed of sound squared: sum_i w_i e_ix^2.
    pub cs2: f64,
}

impl Lattice {
    pub fn new(kind: LatticeKind) -> Self {
        // Velocities grouped by shell: rest, faces (|e|^2 = 1), edges (2), corners (3).
        let mut e = vec![[0, 0, 0]];
        let mut shell = Vec::new();
        for z in -1..=1 {
            for y in -1..=1 {
                for x in -1..=1 {
                    let n2 = x * x + y * y + z * z;
                    if n2 > 0 {
                        shell.push(([x, y, z], n2));
                    }
                }
            }
        }
        let wanted: &[(i32, f64)] = match kind {
            LatticeKind::D3Q7 => &[(1, 1.0 / 8.0)],
            LatticeKind::D3Q15 => &[(1, 1.0 / 9.0), (3, 1.0 / 72.0)],
            LatticeKind::D3Q19 => &[(1, 1.0 / 18.0), (2, 1.0 / 36.0)],
            LatticeKind::D3Q27 => &[(1, 2.0 / 27.0), (2, 1.0 / 54.0), (3, 1.0 / 216.0)],
        };
        let w0 = match kind {
            LatticeKind::D3Q7 => 1.0 / 4.0,
            LatticeKind::D3Q15 => 2.0 / 9.0,
            LatticeKind::D3Q19 => 1.0 / 3.0,
            LatticeKind::D3Q27 => 8.0 / 27.0,
        };
        let mut w = vec![w0];
        for &(n2, wi) in wanted {
            // Within a shell order directions in +/- pairs so opposites are neighbours.
            let mut dirs: Vec<[i32; 3]> = shell.iter().filter(|s| s.1 == n2).map(|s| s.0).collect();
            dirs.sort_by_key(|d| std::cmp::Reverse((d[0], d[1], d[2])));
            let half = dirs.len() / 2;
            for d in dirs.iter().take(half) {
                e.push(*d);
                e.push([-d[0], -d[1], -d[2]]);
                w.push(wi);
                w.push(wi);
            }
        }
        let opp = e.iter().map(|a| e.iter().position(|b| b[0] == -a[0] && b[1] == -a[1] && b[2] == -a[2]).unwrap_or(0)).collect();
        let cs2 = e.iter().zip(&w).map(|(d, wi)| wi * (d[0] * d[0]) as f64).sum();
        Lattice { kind, e, w, opp, cs2 }
    }

    pub fn q(&self) -> usize {
        self.e.len()
    }

    /// Equilibrium shape function Gamma_i(u) = w_i [1 + e.u/cs2 + (e.u)^2/(2 cs2^2) - u^2/(2 cs2)].
    /// D3Q7 lacks the fourth-order isotropy for the quadratic terms, so it keeps the linear part
    /// only (enough for the advection-diffusion of phi, whose second moment is not used).
    pub fn gamma(&self, i: usize, u: [f64; 3]) -> f64 {
        let d = self.e[i];
        let eu = d[0] as f64 * u[0] + d[1] as f64 * u[1] + d[2] as f64 * u[2];
        let c = self.cs2;
        if self.kind == LatticeKind::D3Q7 {
            self.w[i] * (1.0 + eu / c)
        } else {
            let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
            self.w[i] * (1.0 + eu / c + eu * eu / (2.0 * c * c) - uu / (2.0 * c))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all() -> Vec<Lattice> {
        [LatticeKind::D3Q7, LatticeKind::D3Q15, LatticeKind::D3Q19, LatticeKind::D3Q27].into_iter().map(Lattice::new).collect()
    }

    #[test]
    fn sizes_weights_and_isotropy() {
        for l in all() {
            let q = match l.kind {
                LatticeKind::D3Q7 => 7,
                LatticeKind::D3Q15 => 15,
                LatticeKind::D3Q19 => 19,
                LatticeKind::D3Q27 => 27,
            };
            assert_eq!(l.q(), q);
            let sw: f64 = l.w.iter().sum();
            assert!((sw - 1.0).abs() < 1e-14, "{:?} weights sum {}", l.kind, sw);
            // Second-order isotropy: sum w e_a e_b = cs2 delta_ab.
            for a in 0..3 {
                for b in 0..3 {
                    let m: f64 = (0..l.q()).map(|i| l.w[i] * (l.e[i][a] * l.e[i][b]) as f64).sum();
                    let want = if a == b { l.cs2 } else { 0.0 };
                    assert!((m - want).abs() < 1e-14);
                }
            }
            let want_cs2 = if l.kind == LatticeKind::D3Q7 { 0.25 } else { 1.0 / 3.0 };
            assert!((l.cs2 - want_cs2).abs() < 1e-14);
            for i in 0..l.q() {
                let o = l.opp[i];
                assert_eq!(l.opp[o], i);
                for a in 0..3 {
                    assert_eq!(l.e[o][a], -l.e[i][a]);
                }
            }
        }
    }

    #[test]
    fn gamma_moments() {
        let u = [0.03, -0.02, 0.01];
        for l in all() {
            let s: f64 = (0..l.q()).map(|i| l.gamma(i, u)).sum();
            assert!((s - 1.0).abs() < 1e-14, "{:?}: sum Gamma = {}", l.kind, s);
            for a in 0..3 {
                let m: f64 = (0..l.q()).map(|i| l.gamma(i, u) * l.e[i][a] as f64).sum();
                assert!((m - u[a]).abs() < 1e-14);
            }
        }
    }
}
