//! Velocity sets as compile-time tables, so the CPU kernels' direction loops have constant
//! trip counts and constant coefficients (the compiler unrolls and folds them).
//!
//! The tables are built by the same rule as `lattice::Lattice::new` (rest, then each shell
//! in +/- pairs, descending) and a unit test holds the two equal, so the CPU engine, the
//! oracle and the generated WGSL prelude share one ordering.

use crate::lattice::LatticeKind;

/// Most directions of any set (D3Q27); tables are padded to it.
pub const QMAX: usize = 27;

pub trait Stencil: Copy + Send + Sync + 'static {
    const KIND: LatticeKind;
    const Q: usize;
    const E: [[i32; 3]; QMAX];
    const W: [f64; QMAX];
    const OPP: [usize; QMAX];
    /// sum_i w_i e_ix^2.
    const CS2: f64;
    /// The equilibrium keeps only the linear term (D3Q7: no fourth-order isotropy).
    const LINEAR: bool;
}

struct Table {
    e: [[i32; 3]; QMAX],
    w: [f64; QMAX],
    opp: [usize; QMAX],
    q: usize,
    cs2: f64,
}

/// Directions of |e|^2 = `shell` with weight `w` in the order of `Lattice::new`: each
/// direction whose first non-zero component is positive, in descending lexicographic
/// order, followed by its opposite.
const fn table(shells: &[(i32, f64)], w0: f64) -> Table {
    let mut t = Table { e: [[0; 3]; QMAX], w: [0.0; QMAX], opp: [0; QMAX], q: 1, cs2: 0.0 };
    t.w[0] = w0;
    let mut s = 0;
    while s < shells.len() {
        let (n2, w) = shells[s];
        let mut x = 1;
        while x >= -1 {
            let mut y = 1;
            while y >= -1 {
                let mut z = 1;
                while z >= -1 {
                    let positive = x > 0 || (x == 0 && (y > 0 || (y == 0 && z > 0)));
                    if x * x + y * y + z * z == n2 && positive {
                        t.e[t.q] = [x, y, z];
                        t.e[t.q + 1] = [-x, -y, -z];
                        t.w[t.q] = w;
                        t.w[t.q + 1] = w;
                        t.opp[t.q] = t.q + 1;
                        t.opp[t.q + 1] = t.q;
                        t.q += 2;
                    }
                    z -= 1;
                }
                y -= 1;
            }
            x -= 1;
        }
        s += 1;
    }
    let mut i = 0;
    while i < t.q {
        t.cs2 += t.w[i] * (t.e[i][0] * t.e[i][0]) as f64;
        i += 1;
    }
    t
}

macro_rules! stencil {
    ($name:ident, $kind:ident, $w0:expr, $shells:expr, $linear:expr) => {
        #[derive(Clone, Copy, Debug)]
        pub struct $name;
        impl $name {
            const T: Table = table($shells, $w0);
        }
        impl Stencil for $name {
            const KIND: LatticeKind = LatticeKind::$kind;
            const Q: usize = Self::T.q;
            const E: [[i32; 3]; QMAX] = Self::T.e;
            const W: [f64; QMAX] = Self::T.w;
            const OPP: [usize; QMAX] = Self::T.opp;
            const CS2: f64 = Self::T.cs2;
            const LINEAR: bool = $linear;
        }
    };
}

stencil!(Q7, D3Q7, 1.0 / 4.0, &[(1, 1.0 / 8.0)], true);
stencil!(Q15, D3Q15, 2.0 / 9.0, &[(1, 1.0 / 9.0), (3, 1.0 / 72.0)], false);
stencil!(Q19, D3Q19, 1.0 / 3.0, &[(1, 1.0 / 18.0), (2, 1.0 / 36.0)], false);
stencil!(Q27, D3Q27, 8.0 / 27.0, &[(1, 2.0 / 27.0), (2, 1.0 / 54.0), (3, 1.0 / 216.0)], false);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::Lattice;

    fn same<S: Stencil>() {
        let l = Lattice::new(S::KIND);
        assert_eq!(l.q(), S::Q);
        for i in 0..S::Q {
            assert_eq!(l.e[i], S::E[i], "{:?} direction {i}", S::KIND);
            assert_eq!(l.w[i], S::W[i]);
            assert_eq!(l.opp[i], S::OPP[i]);
        }
        assert!((l.cs2 - S::CS2).abs() < 1e-15);
    }

    #[test]
    fn tables_equal_the_lattice_module() {
        same::<Q7>();
        same::<Q15>();
        same::<Q19>();
        same::<Q27>();
    }

    /// sum_i w e_a e_b e_c e_d = cs2^2 (d_ab d_cd + d_ac d_bd + d_ad d_bc) to 1e-15, the
    /// fourth-order isotropy that lets `kernel::collide` take the equilibrium's second moment
    /// as p* cs2 I + u u (Kruger et al. 2017, eq. 3.60); D3Q7 lacks it and is never G.
    fn fourth_order_isotropic<S: Stencil>() -> bool {
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        let mut ok = true;
        for a in 0..3 {
            for b in 0..3 {
                for c in 0..3 {
                    for e in 0..3 {
                        let m: f64 = (0..S::Q).map(|i| S::W[i] * (S::E[i][a] * S::E[i][b] * S::E[i][c] * S::E[i][e]) as f64).sum();
                        let want = S::CS2 * S::CS2 * (d(a, b) * d(c, e) + d(a, c) * d(b, e) + d(a, e) * d(b, c));
                        ok &= (m - want).abs() < 1e-15;
                    }
                }
            }
        }
        ok
    }

    #[test]
    fn navier_stokes_stencils_are_fourth_order_isotropic() {
        assert!(fourth_order_isotropic::<Q15>());
        assert!(fourth_order_isotropic::<Q19>());
        assert!(fourth_order_isotropic::<Q27>());
        assert!(!fourth_order_isotropic::<Q7>(), "the check must be able to fail");
    }
}
