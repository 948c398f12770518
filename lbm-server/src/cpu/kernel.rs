//! The CPU update of one span (a run of at most `CHUNK` fluid nodes along x in one row):
//! gather the incoming populations, collide both distributions, write the results. The
//! twin of `gpu/shaders/collide.wgsl` and `phase.wgsl`; docs/model.md has the equations.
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

/// A run of nodes of one row, all fluid, with the boundary links that end in it.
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
    pub scaled: bool,
    /// Owning grain + 1 of the solid (0: wall or mask).
    pub owner: u32,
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
    (r / nx * q + i) * (nx + 2) + r % nx + 1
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
    pub c: &'a Coeffs<T>,
}

/// Per-node quantities of a span.
struct Vars<T> {
    phi: [T; CHUNK],
    gx: [T; CHUNK],
    gy: [T; CHUNK],
    gz: [T; CHUNK],
    lap: [T; CHUNK],
    rho: [T; CHUNK],
    irho: [T; CHUNK],
    ps: [T; CHUNK],
    jx: [T; CHUNK],
    jy: [T; CHUNK],
    jz: [T; CHUNK],
    fx: [T; CHUNK],
    fy: [T; CHUNK],
    fz: [T; CHUNK],
    tau: [T; CHUNK],
    ux: [T; CHUNK],
    uy: [T; CHUNK],
    uz: [T; CHUNK],
    pxx: [T; CHUNK],
    pyy: [T; CHUNK],
    pzz: [T; CHUNK],
    pxy: [T; CHUNK],
    pxz: [T; CHUNK],
    pyz: [T; CHUNK],
}

/// Per-thread work arrays.
pub struct Scratch<T: Real> {
    g: Vec<T>,
    h: Vec<T::Pop>,
    neq: Vec<T>,
    halo: Vec<T>,
    v: Box<Vars<T>>,
    hsum: Vec<T::Pop>,
    moved: Vec<T::Pop>,
}

impl<T: Real> Default for Scratch<T> {
    fn default() -> Self {
        let z = [T::default(); CHUNK];
        Scratch {
            g: vec![T::default(); QMAX * CHUNK],
            h: vec![T::Pop::default(); QMAX * CHUNK],
            neq: vec![T::default(); QMAX * CHUNK],
            halo: vec![T::default(); 9 * (CHUNK + 2)],
            v: Box::new(Vars {
                phi: z,
                gx: z,
                gy: z,
                gz: z,
                lap: z,
                rho: z,
                irho: z,
                ps: z,
                jx: z,
                jy: z,
                jz: z,
                fx: z,
                fy: z,
                fz: z,
                tau: z,
                ux: z,
                uy: z,
                uz: z,
                pxx: z,
                pyy: z,
                pzz: z,
                pxy: z,
                pxz: z,
                pyz: z,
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
fn incoming<'a, X: Copy, S: Stencil>(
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
fn bounce_h<T: Real, H: Stencil>(h: &[T::Pop], nx: usize, r0: usize, links: &[Link<T>], out: &mut [T::Pop]) {
    for l in links {
        let i = l.i as usize;
        let v = h[local(H::Q, H::OPP[i], l.r as usize, nx)];
        out[i * CHUNK + (l.r as usize - r0)] = if l.scaled { T::pop_scale(v, l.add) } else { v };
    }
}

/// Half-way bounce-back of g at the span's links (moving grains: plus 2 w_i e_i.u_w / cs2).
#[inline(always)]
fn bounce_g<T: Real, G: Stencil>(g: &[T], nx: usize, r0: usize, links: &[Link<T>], out: &mut [T]) {
    for l in links {
        let i = l.i as usize;
        out[i * CHUNK + (l.r as usize - r0)] = g[local(G::Q, G::OPP[i], l.r as usize, nx)] + l.add;
    }
}

/// Keep the ghost columns of `row` (one direction's row block, ghosts included) after a
/// span [x0, x0 + len) of it was written.
#[inline(always)]
fn ghosts<X: Copy>(row: &mut [X], x0: usize, len: usize) {
    let nx = row.len() - 2;
    if x0 == 0 {
        row[nx + 1] = row[1];
    }
    if x0 + len == nx {
        row[0] = row[nx];
    }
}

/// phi at the span's fluid nodes: the sum of their incoming h (an integer sum in fixed
/// point, so exactly the water the collision conserves). `phi_plane` and `flags_plane` are
/// this plane's.
pub fn phase<T: Real, H: Stencil>(ctx: &Ctx<T>, z: usize, sp: &Span, hlinks: &[Link<T>], sc: &mut Scratch<T>, phi_plane: &mut [T], flags_plane: &[Flag]) {
    let nx = ctx.nx;
    let (r0, len) = (sp.r0 as usize, sp.len as usize);
    let (y, x0) = (r0 / nx, r0 % nx);
    let hb = block(H::Q, nx, ctx.ny);
    let hown = &ctx.h[z * hb..(z + 1) * hb];
    let hin = incoming::<T::Pop, H>((nx, ctx.ny, ctx.nz), ctx.h, (z, y, x0, len), sp.hmask, &mut sc.h, |o| bounce_h::<T, H>(hown, nx, r0, &hlinks[sp.gl_h()], o));
    let sum = &mut sc.hsum[..len];
    sum.copy_from_slice(hin[0]);
    for hi in hin.iter().take(H::Q).skip(1) {
        let hi = &hi[..len];
        for x in 0..len {
            sum[x] = T::pop_add(sum[x], hi[x]);
        }
    }
    let out = &mut phi_plane[r0..r0 + len];
    let fl = &flags_plane[r0..r0 + len];
    for x in 0..len {
        if fl[x] == FLUID {
            out[x] = T::unpop(sum[x]);
        }
    }
}

impl Span {
    fn gl_g(&self) -> std::ops::Range<usize> {
        self.gl[0] as usize..self.gl[1] as usize
    }
    fn gl_h(&self) -> std::ops::Range<usize> {
        self.hl[0] as usize..self.hl[1] as usize
    }
}

/// Where a span's results go: the post-collision populations of its plane (a time step),
/// or its macroscopic values (output and reductions: plane-local node, phi, p = p* rho cs2,
/// u).
pub enum Out<'a, T: Real> {
    Post { g: &'a mut [T], h: &'a mut [T::Pop] },
    Macro(&'a mut dyn FnMut(usize, T, T, [T; 3])),
}

/// g_eq - w p* = Gamma_i(u) - w_i, written without the cancelling 1.
#[inline(always)]
fn geq_shift<T: Real, G: Stencil>(i: usize, ux: T, uy: T, uz: T) -> T {
    let t = T::of;
    let e = G::E[i];
    let eu = t(e[0] as f64) * ux + t(e[1] as f64) * uy + t(e[2] as f64) * uz;
    let uu = ux * ux + uy * uy + uz * uz;
    t(G::W[i]) * (eu * t(1.0 / G::CS2) + eu * eu * t(0.5 / (G::CS2 * G::CS2)) - uu * t(0.5 / G::CS2))
}

/// The update of one span; see the module comment and docs/model.md.
#[allow(clippy::too_many_arguments)]
pub fn collide<T: Real, G: Stencil, H: Stencil>(ctx: &Ctx<T>, z: usize, sp: &Span, glinks: &[Link<T>], hlinks: &[Link<T>], sc: &mut Scratch<T>, out: Out<T>) {
    let (nx, ny, nz) = (ctx.nx, ctx.ny, ctx.nz);
    let plane = nx * ny;
    let (r0, len) = (sp.r0 as usize, sp.len as usize);
    let (y, x0) = (r0 / nx, r0 % nx);
    let c = ctx.c;
    let t = T::of;
    let cs2 = G::CS2;
    let (zero, half, one) = (T::default(), t(0.5), t(1.0));

    let gb = block(G::Q, nx, ny);
    let gown = &ctx.g[z * gb..(z + 1) * gb];
    let gs = incoming::<T, G>((nx, ny, nz), ctx.g, (z, y, x0, len), sp.gmask, &mut sc.g, |o| bounce_g::<T, G>(gown, nx, r0, &glinks[sp.gl_g()], o));

    // phi of the 3 x 3 rows around this one, with one node of halo on each side.
    const H2: usize = CHUNK + 2;
    for dz in -1i32..=1 {
        for dy in -1i32..=1 {
            let k = ((dz + 1) * 3 + dy + 1) as usize;
            let base = wrap(z, dz, nz) * plane + wrap(y, dy, ny) * nx;
            copy_wrapped(&mut sc.halo[k * H2..k * H2 + len + 2], &ctx.phi[base..base + nx], x0 as isize - 1);
        }
    }
    let v = &mut *sc.v;
    let phi = &mut v.phi[..len];
    phi.copy_from_slice(&sc.halo[4 * H2 + 1..4 * H2 + 1 + len]);
    let phi = &*phi;

    // Isotropic gradient and Laplacian of phi on the G stencil.
    let (gx, gy, gz, lap) = (&mut v.gx[..len], &mut v.gy[..len], &mut v.gz[..len], &mut v.lap[..len]);
    gx.fill(zero);
    gy.fill(zero);
    gz.fill(zero);
    lap.fill(zero);
    for i in 1..G::Q {
        let e = G::E[i];
        let w = G::W[i];
        let k = ((e[2] + 1) * 3 + e[1] + 1) as usize;
        let o = k * H2 + (1 + e[0]) as usize;
        let nb = &sc.halo[o..o + len];
        let (wx, wy, wz, ww) = (t(w * e[0] as f64), t(w * e[1] as f64), t(w * e[2] as f64), t(w));
        for x in 0..len {
            gx[x] += wx * nb[x];
            gy[x] += wy * nb[x];
            gz[x] += wz * nb[x];
            lap[x] += ww * (nb[x] - phi[x]);
        }
    }
    let (ic, l2) = (t(1.0 / cs2), t(2.0 / cs2));
    for x in 0..len {
        gx[x] *= ic;
        gy[x] *= ic;
        gz[x] *= ic;
        lap[x] *= l2;
    }
    let (gx, gy, gz) = (&*gx, &*gy, &*gz);

    // Moments of g.
    let (ps, jx, jy, jz) = (&mut v.ps[..len], &mut v.jx[..len], &mut v.jy[..len], &mut v.jz[..len]);
    ps.fill(zero);
    jx.fill(zero);
    jy.fill(zero);
    jz.fill(zero);
    for i in 0..G::Q {
        let e = G::E[i];
        let gi = &gs[i][..len];
        let (ex, ey, ez) = (t(e[0] as f64), t(e[1] as f64), t(e[2] as f64));
        for x in 0..len {
            ps[x] += gi[x];
            jx[x] += ex * gi[x];
            jy[x] += ey * gi[x];
            jz[x] += ez * gi[x];
        }
    }
    let (ps, jx, jy, jz) = (&*ps, &*jx, &*jy, &*jz);

    // Density, relaxation time, chemical potential (paper eqs. 5-6), and the forces
    // without the viscous one: surface tension, pressure, body.
    let (rho, irho, tau) = (&mut v.rho[..len], &mut v.irho[..len], &mut v.tau[..len]);
    for x in 0..len {
        rho[x] = c.rho_g + phi[x] * c.drho;
        irho[x] = one / rho[x];
    }
    match c.blend {
        ViscosityBlend::LinearTau => {
            for x in 0..len {
                let p = phi[x].maxv(zero).minv(one);
                tau[x] = c.tau_g + p * (c.tau_l - c.tau_g);
            }
        }
        ViscosityBlend::InverseTau => {
            let (a, b) = (one / c.tau_g, one / c.tau_l - one / c.tau_g);
            for x in 0..len {
                let p = phi[x].maxv(zero).minv(one);
                tau[x] = one / (a + p * b);
            }
        }
        ViscosityBlend::LinearDynamic => {
            for x in 0..len {
                let p = phi[x].maxv(zero).minv(one);
                let mu = c.mu_g + p * (c.mu_l - c.mu_g);
                tau[x] = half + t(3.0) * mu / (c.rho_g + p * c.drho);
            }
        }
    }
    let (rho, irho, tau) = (&*rho, &*irho, &*tau);
    let (fx, fy, fz) = (&mut v.fx[..len], &mut v.fy[..len], &mut v.fz[..len]);
    let (b4, kap, pd) = (t(4.0) * c.beta, c.kappa, t(cs2) * c.drho);
    for x in 0..len {
        let p = phi[x];
        let mu = b4 * p * (p - one) * (p - half) - kap * lap[x];
        let s = mu - ps[x] * pd;
        fx[x] = s * gx[x] + rho[x] * c.accel[0] + c.fden[0];
        fy[x] = s * gy[x] + rho[x] * c.accel[1] + c.fden[1];
        fz[x] = s * gz[x] + rho[x] * c.accel[2] + c.fden[2];
    }

    // Viscous force F_mu = -((tau - 1/2)/tau) (sum_i e e g_neq) . grad rho, the
    // non-equilibrium part taken at the velocity without F_mu (explicit, local).
    let (ux, uy, uz) = (&mut v.ux[..len], &mut v.uy[..len], &mut v.uz[..len]);
    for x in 0..len {
        let s = half * irho[x];
        ux[x] = jx[x] + fx[x] * s;
        uy[x] = jy[x] + fy[x] * s;
        uz[x] = jz[x] + fz[x] * s;
    }
    let (pxx, pyy, pzz) = (&mut v.pxx[..len], &mut v.pyy[..len], &mut v.pzz[..len]);
    let (pxy, pxz, pyz) = (&mut v.pxy[..len], &mut v.pxz[..len], &mut v.pyz[..len]);
    for a in [&mut *pxx, &mut *pyy, &mut *pzz, &mut *pxy, &mut *pxz, &mut *pyz] {
        a.fill(zero);
    }
    for i in 0..G::Q {
        let e = G::E[i];
        let gi = &gs[i][..len];
        let w = t(G::W[i]);
        let (exx, eyy, ezz) = (t((e[0] * e[0]) as f64), t((e[1] * e[1]) as f64), t((e[2] * e[2]) as f64));
        let (exy, exz, eyz) = (t((e[0] * e[1]) as f64), t((e[0] * e[2]) as f64), t((e[1] * e[2]) as f64));
        for x in 0..len {
            let neq = gi[x] - w * ps[x] - geq_shift::<T, G>(i, ux[x], uy[x], uz[x]);
            pxx[x] += exx * neq;
            pyy[x] += eyy * neq;
            pzz[x] += ezz * neq;
            pxy[x] += exy * neq;
            pxz[x] += exz * neq;
            pyz[x] += eyz * neq;
        }
    }
    for x in 0..len {
        let k = -(tau[x] - half) / tau[x] * c.drho;
        let (gxv, gyv, gzv) = (gx[x], gy[x], gz[x]);
        fx[x] += k * (pxx[x] * gxv + pxy[x] * gyv + pxz[x] * gzv);
        fy[x] += k * (pxy[x] * gxv + pyy[x] * gyv + pyz[x] * gzv);
        fz[x] += k * (pxz[x] * gxv + pyz[x] * gyv + pzz[x] * gzv);
        let s = half * irho[x];
        ux[x] = jx[x] + fx[x] * s;
        uy[x] = jy[x] + fy[x] * s;
        uz[x] = jz[x] + fz[x] * s;
    }
    let (fx, fy, fz, ux, uy, uz) = (&*fx, &*fy, &*fz, &*ux, &*uy, &*uz);

    let (post_g, post_h) = match out {
        Out::Macro(f) => {
            for x in 0..len {
                f(r0 + x, phi[x], ps[x] * rho[x] * t(cs2), [ux[x], uy[x], uz[x]]);
            }
            return;
        }
        Out::Post { g, h } => (g, h),
    };

    // Hydrodynamics: g_eq = w p* + Gamma(u) - w, forcing w (e.F) / (rho cs2) with the
    // factor (1 - w/2) of the odd-moment rate.
    for i in 0..G::Q {
        let gi = &gs[i][..len];
        let ni = &mut sc.neq[i * CHUNK..i * CHUNK + len];
        let w = t(G::W[i]);
        for x in 0..len {
            ni[x] = gi[x] - w * ps[x] - geq_shift::<T, G>(i, ux[x], uy[x], uz[x]);
        }
    }
    // om_p and om_m per node (in PXX/PYY's place, no longer needed).
    let (omp, omm) = (&mut v.pxx[..len], &mut v.pyy[..len]);
    for x in 0..len {
        omp[x] = one / tau[x];
    }
    if c.trt {
        // physics::params::trt_tau_minus.
        for x in 0..len {
            let tm = half + t(3.0 / 16.0) / (tau[x] - half);
            omm[x] = one / tm;
        }
    } else {
        omm.copy_from_slice(omp);
    }
    let neq = &sc.neq;
    for i in 0..G::Q {
        let e = G::E[i];
        let gi = &gs[i][..len];
        let ni = &neq[i * CHUNK..i * CHUNK + len];
        let no = &neq[G::OPP[i] * CHUNK..G::OPP[i] * CHUNK + len];
        let row = local(G::Q, i, y * nx, nx) - 1;
        let row = &mut post_g[row..row + nx + 2];
        let dst = &mut row[x0 + 1..x0 + 1 + len];
        let (wx, wy, wz) = (t(G::W[i] * e[0] as f64 / cs2), t(G::W[i] * e[1] as f64 / cs2), t(G::W[i] * e[2] as f64 / cs2));
        for x in 0..len {
            let fi = (wx * fx[x] + wy * fy[x] + wz * fz[x]) * irho[x];
            let sym = half * (ni[x] + no[x]);
            let anti = half * (ni[x] - no[x]);
            dst[x] = gi[x] - omp[x] * sym - omm[x] * anti + (one - half * omm[x]) * fi;
        }
        ghosts(row, x0, len);
    }

    // Conservative Allen-Cahn: h_eq = phi Gamma(u), sharpening w (e.n) 4 phi (1 - phi) / W
    // along n = grad phi / |grad phi|. The moving directions are rounded to storage and
    // the rest population takes the remainder, so the node conserves its phi exactly.
    let hb = block(H::Q, nx, ny);
    let hown = &ctx.h[z * hb..(z + 1) * hb];
    let hin = incoming::<T::Pop, H>((nx, ny, nz), ctx.h, (z, y, x0, len), sp.hmask, &mut sc.h, |o| bounce_h::<T, H>(hown, nx, r0, &hlinks[sp.gl_h()], o));
    let (nrx, nry, nrz, lam) = (&mut v.pzz[..len], &mut v.pxy[..len], &mut v.pxz[..len], &mut v.pyz[..len]);
    let eps = t(1e-9);
    for x in 0..len {
        let gn = (gx[x] * gx[x] + gy[x] * gy[x] + gz[x] * gz[x]).sqrt();
        let inv = if gn > eps { one / gn } else { zero };
        nrx[x] = gx[x] * inv;
        nry[x] = gy[x] * inv;
        nrz[x] = gz[x] * inv;
        lam[x] = c.four_over_w * phi[x] * (one - phi[x]);
    }
    let hsum = &mut sc.hsum[..len];
    let moved = &mut sc.moved[..len];
    hsum.copy_from_slice(hin[0]);
    moved.fill(T::Pop::default());
    let om = c.omega_phi;
    let srcf = one - half * om;
    let ch = H::CS2;
    for i in 1..H::Q {
        let e = H::E[i];
        let hi = &hin[i][..len];
        let row = local(H::Q, i, y * nx, nx) - 1;
        let row = &mut post_h[row..row + nx + 2];
        let dst = &mut row[x0 + 1..x0 + 1 + len];
        let w = t(H::W[i]);
        let (ex, ey, ez) = (t(e[0] as f64), t(e[1] as f64), t(e[2] as f64));
        for x in 0..len {
            hsum[x] = T::pop_add(hsum[x], hi[x]);
            let eu = ex * ux[x] + ey * uy[x] + ez * uz[x];
            let gam = if H::LINEAR {
                w * (one + eu * t(1.0 / ch))
            } else {
                let uu = ux[x] * ux[x] + uy[x] * uy[x] + uz[x] * uz[x];
                w * (one + eu * t(1.0 / ch) + eu * eu * t(0.5 / (ch * ch)) - uu * t(0.5 / ch))
            };
            let en = ex * nrx[x] + ey * nry[x] + ez * nrz[x];
            let hv = T::unpop(hi[x]);
            let post = hv - om * (hv - phi[x] * gam) + srcf * w * en * lam[x];
            let raw = T::pop(post);
            moved[x] = T::pop_add(moved[x], raw);
            dst[x] = raw;
        }
        ghosts(row, x0, len);
    }
    let row = local(H::Q, 0, y * nx, nx) - 1;
    let row = &mut post_h[row..row + nx + 2];
    let dst = &mut row[x0 + 1..x0 + 1 + len];
    for x in 0..len {
        dst[x] = T::pop_sub(hsum[x], moved[x]);
    }
    ghosts(row, x0, len);
}
