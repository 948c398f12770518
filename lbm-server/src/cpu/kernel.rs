//! The CPU update of one span (at most `CHUNK` nodes along x in one row, from a fluid node
//! to a fluid node): pull the incoming populations, collide both distributions, write the
//! results. The twin of `gpu/shaders/collide.wgsl` and `phase.wgsl`; docs/model.md has the
//! equations and the layout.
//!
//! Written as array code over the span ("for x in 0..len" innermost, one quantity at a
//! time) so that the compiler vectorises every line whatever it unrolls; the direction
//! loops have constant bounds (`Stencil::Q`), so they unroll with constant coefficients.

use super::real::Real;
use super::stencil::{Stencil, QMAX};
use crate::grid::{Flag, FLUID};
use crate::physics::params::{Collision, LatticeParams, ViscosityBlend};

/// Longest span the kernel takes at once (its scratch stays in the L1 cache).
pub const CHUNK: usize = 64;

/// A run of nodes of one row that starts and ends on fluid nodes, with the boundary links
/// of its fluid nodes. It may cross short runs of solid nodes: those are computed with
/// the rest (vector lanes are cheaper than short spans' scalar tails) and their results
/// land in slots that nothing reads, or are skipped (phi, macroscopic values).
#[derive(Clone, Debug)]
pub struct Span {
    /// Plane-local index y * nx + x of the first node.
    pub r0: u32,
    pub len: u32,
    /// Directions (bit i) with at least one link, of g and of h.
    pub gmask: u32,
    pub hmask: u32,
    /// Ranges into the plane's g and h link lists.
    pub gl: [u32; 2],
    pub hl: [u32; 2],
}

/// A link from fluid node r (plane-local) along -e_i into a solid: the population i that
/// node r pulls is its own opposite population bounced back, plus `add` (the moving wall's
/// momentum, for g) or times `add` (for h, when `scaled`).
#[derive(Clone, Copy, Debug)]
pub struct Link<T> {
    pub r: u32,
    pub i: u8,
    /// Where the bounced value is in the plane's block (`local(Q, opp(i), r)`), and where
    /// the pulled one goes in the span's copy (i CHUNK + r - r0).
    pub src: u32,
    pub dst: u32,
    pub scaled: bool,
    pub add: T,
}

/// Model constants in the engine's precision.
#[derive(Clone, Debug)]
pub struct Coeffs<T> {
    pub beta: T,
    pub kappa: T,
    pub rho_g: T,
    pub drho: T,
    pub accel: [T; 3],
    pub fden: [T; 3],
    pub omega_phi: T,
    pub four_over_w: T,
    pub tau_l: T,
    pub tau_g: T,
    pub mu_l: T,
    pub mu_g: T,
    pub blend: ViscosityBlend,
    pub trt: bool,
}

impl<T: Real> Coeffs<T> {
    pub fn new(p: &LatticeParams) -> Self {
        let c = T::of;
        Coeffs {
            beta: c(p.beta()),
            kappa: c(p.kappa()),
            rho_g: c(p.rho_g),
            drho: c(p.rho_l - p.rho_g),
            accel: p.accel.map(c),
            fden: p.force_density.map(c),
            omega_phi: c(1.0 / p.tau_phi()),
            four_over_w: c(4.0 / p.width),
            tau_l: c(p.tau_l),
            tau_g: c(p.tau_g),
            mu_l: c(p.rho_l * (p.tau_l - 0.5) / 3.0),
            mu_g: c(p.rho_g * (p.tau_g - 0.5) / 3.0),
            blend: p.blend,
            trt: p.collision == Collision::Trt,
        }
    }
}

/// Offset of direction i of plane-local node r = y nx + x in its plane's block of a
/// distribution with q directions: row-major structure of arrays with one ghost column at
/// each end of every row, direction i of node (x, y, z) at ((z ny + y) q + i)(nx + 2) + x + 1.
/// A span's populations are q runs of a few blocks, a plane's block is contiguous (one
/// rayon task each), and the ghosts (copies of the row's other end, `refresh_ghosts`) let
/// every pull along x be a plain slice of its source row.
#[inline(always)]
pub fn local(q: usize, i: usize, r: usize, nx: usize) -> usize {
    local_at(q, i, r % nx, r / nx, nx)
}

/// `local` of the node at (x, y) of its plane.
#[inline]
pub fn local_at(q: usize, i: usize, x: usize, y: usize, nx: usize) -> usize {
    (y * q + i) * (nx + 2) + x + 1
}

/// Length of one plane's block of a distribution with q directions.
pub fn block(q: usize, nx: usize, ny: usize) -> usize {
    q * ny * (nx + 2)
}

/// Copy each row's ends into its ghost columns (after the stored populations were changed
/// anywhere but in `collide`, which keeps them itself).
pub fn refresh_ghosts<X: Copy + Send + Sync>(v: &mut [X], nx: usize) {
    use rayon::prelude::*;
    v.par_chunks_mut(nx + 2).for_each(|row| {
        row[0] = row[nx];
        row[nx + 1] = row[1];
    });
}

/// Read-only state of the step: the populations being pulled (`local` layout, plane z at
/// z q nx ny), phi with its ghosts, the model constants.
pub struct Ctx<'a, T: Real> {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    pub g: &'a [T],
    pub h: &'a [T::Pop],
    pub phi: &'a [T],
    /// Node flags (plane-local at z nx ny): which nodes of a span are fluid.
    pub flags: &'a [Flag],
    pub c: &'a Coeffs<T>,
}

/// Per-node quantities of a span: what `gradient` and `moments` gather (phi, its gradient
/// and Laplacian; p*, j, the raw second moment of g), then what `node_fields` makes of them.
pub(super) struct Vars<T> {
    pub phi: [T; CHUNK],
    pub gx: [T; CHUNK],
    pub gy: [T; CHUNK],
    pub gz: [T; CHUNK],
    pub lap: [T; CHUNK],
    pub ps: [T; CHUNK],
    pub jx: [T; CHUNK],
    pub jy: [T; CHUNK],
    pub jz: [T; CHUNK],
    pub pxx: [T; CHUNK],
    pub pyy: [T; CHUNK],
    pub pzz: [T; CHUNK],
    pub pxy: [T; CHUNK],
    pub pxz: [T; CHUNK],
    pub pyz: [T; CHUNK],
    pub rho: [T; CHUNK],
    pub fx: [T; CHUNK],
    pub fy: [T; CHUNK],
    pub fz: [T; CHUNK],
    pub ux: [T; CHUNK],
    pub uy: [T; CHUNK],
    pub uz: [T; CHUNK],
    pub uu: [T; CHUNK],
    pub omp: [T; CHUNK],
    pub omm: [T; CHUNK],
    pub fk: [T; CHUNK],
    pub nx: [T; CHUNK],
    pub ny: [T; CHUNK],
    pub nz: [T; CHUNK],
    pub lam: [T; CHUNK],
    /// 0 at an air-side node (phi < 1/2) with a link into a solid, else 1: the viscous
    /// force is taken only where it is 1 (collide::node_fields says why).
    pub open: [T; CHUNK],
}

/// Per-thread work arrays.
pub struct Scratch<T: Real> {
    pub(super) g: Vec<T>,
    pub(super) h: Vec<T::Pop>,
    pub(super) halo: Vec<T>,
    pub(super) v: Box<Vars<T>>,
    pub(super) hsum: Vec<T::Pop>,
    pub(super) moved: Vec<T::Pop>,
}

impl<T: Real> Default for Scratch<T> {
    fn default() -> Self {
        let z = [T::default(); CHUNK];
        Scratch {
            g: vec![T::default(); QMAX * CHUNK],
            h: vec![T::Pop::default(); QMAX * CHUNK],
            halo: vec![T::default(); 9 * (CHUNK + 2)],
            v: Box::new(Vars {
                phi: z,
                gx: z,
                gy: z,
                gz: z,
                lap: z,
                ps: z,
                jx: z,
                jy: z,
                jz: z,
                pxx: z,
                pyy: z,
                pzz: z,
                pxy: z,
                pxz: z,
                pyz: z,
                rho: z,
                fx: z,
                fy: z,
                fz: z,
                ux: z,
                uy: z,
                uz: z,
                uu: z,
                omp: z,
                omm: z,
                fk: z,
                nx: z,
                ny: z,
                nz: z,
                lam: z,
                open: z,
            }),
            hsum: vec![T::Pop::default(); CHUNK],
            moved: vec![T::Pop::default(); CHUNK],
        }
    }
}

/// dst[k] = row[(start + k) mod row.len()].
#[inline]
pub fn copy_wrapped<X: Copy>(dst: &mut [X], row: &[X], start: isize) {
    let nx = row.len();
    let mut s = start.rem_euclid(nx as isize) as usize;
    let mut k = 0;
    while k < dst.len() {
        let take = (nx - s).min(dst.len() - k);
        dst[k..k + take].copy_from_slice(&row[s..s + take]);
        k += take;
        s = 0;
    }
}

#[inline]
pub fn wrap(c: usize, d: i32, len: usize) -> usize {
    (c as isize + d as isize).rem_euclid(len as isize) as usize
}

/// The populations of lattice S that a span's nodes pull, direction by direction: a slice
/// of the upstream row itself, or, for directions with links into solids (`mask`), a copy
/// in `out` (direction i at i * CHUNK) that `fix` bounces back at those links.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn incoming<'a, X: Copy, S: Stencil>(
    (nx, ny, nz): (usize, usize, usize),
    src: &'a [X],
    (z, y, x0, len): (usize, usize, usize, usize),
    mask: u32,
    out: &'a mut [X],
    fix: impl FnOnce(&mut [X]),
) -> [&'a [X]; QMAX] {
    let blk = block(S::Q, nx, ny);
    let start = |i: usize| {
        let e = S::E[i];
        let (ys, zs) = (wrap(y, -e[1], ny), wrap(z, -e[2], nz));
        (zs * blk + (ys * S::Q + i) * (nx + 2) + x0 + 1) as isize - e[0] as isize
    };
    if mask != 0 {
        for i in 0..S::Q {
            if mask & (1 << i) != 0 {
                let o = start(i) as usize;
                out[i * CHUNK..i * CHUNK + len].copy_from_slice(&src[o..o + len]);
            }
        }
        fix(out);
    }
    let out: &'a [X] = out;
    let mut v: [&'a [X]; QMAX] = [&[]; QMAX];
    for (i, slot) in v.iter_mut().enumerate().take(S::Q) {
        *slot = if mask & (1 << i) != 0 {
            &out[i * CHUNK..i * CHUNK + len]
        } else {
            let o = start(i) as usize;
            &src[o..o + len]
        };
    }
    v
}

/// Half-way bounce-back of h at the span's links (moving grains: times (1 + x) / (1 - x)).
/// `h` is the plane's block.
#[inline(always)]
pub(super) fn bounce_h<T: Real>(h: &[T::Pop], links: &[Link<T>], out: &mut [T::Pop]) {
    for l in links {
        let v = h[l.src as usize];
        out[l.dst as usize] = if l.scaled { T::pop_scale(v, l.add) } else { v };
    }
}

/// Half-way bounce-back of g at the span's links (moving grains: plus 2 w_i e_i.u_w / cs2).
#[inline(always)]
pub(super) fn bounce_g<T: Real>(g: &[T], links: &[Link<T>], out: &mut [T]) {
    for l in links {
        out[l.dst as usize] = g[l.src as usize] + l.add;
    }
}

/// Keep the ghost columns of `row` (one direction's row block, ghosts included) after a
/// span [x0, x0 + len) of it was written.
#[inline(always)]
pub(super) fn ghosts<X: Copy>(row: &mut [X], x0: usize, len: usize) {
    let nx = row.len() - 2;
    if x0 == 0 {
        row[nx + 1] = row[1];
    }
    if x0 + len == nx {
        row[0] = row[nx];
    }
}

/// phi at the span's fluid nodes: the sum of their incoming h (an integer sum in fixed
/// point, so exactly the water the collision conserves). `phi_plane` is this plane's.
pub fn phase<T: Real, H: Stencil>(ctx: &Ctx<T>, z: usize, sp: &Span, hlinks: &[Link<T>], sc: &mut Scratch<T>, phi_plane: &mut [T]) {
    let nx = ctx.nx;
    let plane = nx * ctx.ny;
    let (r0, len) = (sp.r0 as usize, sp.len as usize);
    let (y, x0) = (r0 / nx, r0 % nx);
    let hb = block(H::Q, nx, ctx.ny);
    let hown = &ctx.h[z * hb..(z + 1) * hb];
    let hin = incoming::<T::Pop, H>((nx, ctx.ny, ctx.nz), ctx.h, (z, y, x0, len), sp.hmask, &mut sc.h, |o| {
        bounce_h::<T>(hown, &hlinks[sp.h_links()], o)
    });
    phi_sum::<T, H>(&mut phi_plane[r0..r0 + len], &hin, &ctx.flags[z * plane + r0..z * plane + r0 + len]);
}

/// out = the sum of the incoming h at the fluid nodes (see `phase`); one pass, the sum in a
/// register.
#[inline(never)]
fn phi_sum<T: Real, H: Stencil>(out: &mut [T], hin: &[&[T::Pop]; QMAX], fl: &[Flag]) {
    let len = out.len().min(CHUNK);
    let h: [&[T::Pop]; QMAX] = std::array::from_fn(|i| if i < H::Q { &hin[i][..len] } else { &[] });
    let fl = &fl[..len];
    for x in 0..len {
        let mut sum = h[0][x];
        each_pair!(H::Q, |i| {
            sum = T::pop_add(sum, T::pop_add(h[i][x], h[i + 1][x]));
        });
        if fl[x] == FLUID {
            out[x] = T::unpop(sum);
        }
    }
}

impl Span {
    pub(super) fn g_links(&self) -> std::ops::Range<usize> {
        self.gl[0] as usize..self.gl[1] as usize
    }
    pub(super) fn h_links(&self) -> std::ops::Range<usize> {
        self.hl[0] as usize..self.hl[1] as usize
    }
}

/// One load per 64-byte line of `v` (a read-ahead; the values are discarded).
#[inline(never)]
pub(super) fn touch<X: Copy>(v: &[X]) {
    let step = (64 / std::mem::size_of::<X>()).max(1);
    for k in (0..v.len()).step_by(step) {
        std::hint::black_box(v[k]);
    }
}
