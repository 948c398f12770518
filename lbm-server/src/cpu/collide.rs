//! The collision of one span (kernel::Span): both distributions' moments, the node fields
//! (density, forces, relaxation rates), the BGK/TRT/MRT update of g and the conservative
//! Allen-Cahn update of h, written to the other population copy or handed out as
//! macroscopic values. The twin of `gpu/shaders/collide.wgsl`; docs/model.md has the
//! equations. Array code over the span, as kernel.rs says.

use super::kernel::{
    block, bounce_g, bounce_h, copy_wrapped, ghosts, incoming, local, touch, wrap, Coeffs, Ctx, Link, Scratch, Span, Vars, CHUNK,
};
use super::real::Real;
use super::stencil::{Stencil, QMAX};
use crate::grid::FLUID;
use crate::physics::params::ViscosityBlend;

/// Where a span's results go: the post-collision populations of its plane (a time step),
/// or its macroscopic values (output and reductions: plane-local node, phi, p = p* rho cs2,
/// u).
pub enum Out<'a, T: Real> {
    Post { g: &'a mut [T], h: &'a mut [T::Pop] },
    Macro(&'a mut dyn FnMut(usize, T, T, [T; 3])),
}

/// The update of one span; see the module comment and docs/model.md.
#[allow(clippy::too_many_arguments)]
pub fn collide<T: Real, G: Stencil, H: Stencil>(
    ctx: &Ctx<T>,
    z: usize,
    sp: &Span,
    glinks: &[Link<T>],
    hlinks: &[Link<T>],
    sc: &mut Scratch<T>,
    out: Out<T>,
) {
    let (nx, ny, nz) = (ctx.nx, ctx.ny, ctx.nz);
    let plane = nx * ny;
    let (r0, len) = (sp.r0 as usize, sp.len as usize);
    let (y, x0) = (r0 / nx, r0 % nx);
    let c = ctx.c;
    let t = T::of;
    let cs2 = G::CS2;
    let (half, one) = (t(0.5), t(1.0));

    let gb = block(G::Q, nx, ny);
    if x0 == 0 && matches!(out, Out::Post { .. }) {
        // Read ahead: the populations that the row after next pulls from first, one load
        // per cache line, so that they arrive while this row computes (the hardware
        // prefetchers do not follow the ~20 streams of a pull).
        let hb = block(H::Q, nx, ny);
        let y2 = wrap(y, 2, ny);
        for dz in -1..=1 {
            let zs = wrap(z, dz, nz);
            touch(&ctx.g[zs * gb + y2 * G::Q * (nx + 2)..][..G::Q * (nx + 2)]);
            touch(&ctx.h[zs * hb + y2 * H::Q * (nx + 2)..][..H::Q * (nx + 2)]);
        }
    }
    let gown = &ctx.g[z * gb..(z + 1) * gb];
    let gs = incoming::<T, G>((nx, ny, nz), ctx.g, (z, y, x0, len), sp.gmask, &mut sc.g, |o| bounce_g::<T>(gown, &glinks[sp.g_links()], o));

    // phi of the 3 x 3 rows around this one, with one node of halo on each side.
    for dz in -1i32..=1 {
        for dy in -1i32..=1 {
            let k = ((dz + 1) * 3 + dy + 1) as usize;
            let base = wrap(z, dz, nz) * plane + wrap(y, dy, ny) * nx;
            copy_wrapped(&mut sc.halo[k * H2..k * H2 + len + 2], &ctx.phi[base..base + nx], x0 as isize - 1);
        }
    }
    let v = &mut *sc.v;
    // Moments of g: p*, j and the raw second moment sum_i e e g_i, in one pass.
    moments::<T, G>(v, &gs, len);

    // Directions come in pairs (i, i + 1) of opposites after the rest direction
    // (stencil.rs), so every sum below takes a pair at a time: e_i = -e_(i+1) halves the
    // work of the odd and even parts.
    debug_assert!((1..G::Q).step_by(2).all(|i| G::OPP[i] == i + 1) && (1..H::Q).step_by(2).all(|i| H::OPP[i] == i + 1));

    // phi, and its isotropic gradient and Laplacian on the G stencil.
    gradient::<T, G>(v, sc.halo[..].try_into().expect("halo scratch"), len);
    // The viscous force is left out on the air side of nodes with a link (node_fields).
    v.open[..len].fill(one);
    for l in &glinks[sp.g_links()] {
        let x = l.r as usize - r0;
        if v.phi[x] < half {
            v.open[x] = T::default();
        }
    }
    // Everything else a node computes from its own moments: density, rates, forces,
    // velocity, the Allen-Cahn normal.
    match c.blend {
        ViscosityBlend::LinearTau => node_fields::<T, G>(v, c, len, |p| c.tau_g + p * (c.tau_l - c.tau_g)),
        ViscosityBlend::InverseTau => {
            let (a, b) = (one / c.tau_g, one / c.tau_l - one / c.tau_g);
            node_fields::<T, G>(v, c, len, |p| one / (a + p * b))
        }
        ViscosityBlend::LinearDynamic => node_fields::<T, G>(v, c, len, |p| {
            let mu = c.mu_g + p * (c.mu_l - c.mu_g);
            half + t(3.0) * mu / (c.rho_g + p * c.drho)
        }),
    }
    let v = &*v;
    let (phi, ps, rho, uu) = (&v.phi[..len], &v.ps[..len], &v.rho[..len], &v.uu[..len]);
    let (ux, uy, uz, fx, fy, fz) = (&v.ux[..len], &v.uy[..len], &v.uz[..len], &v.fx[..len], &v.fy[..len], &v.fz[..len]);
    let (omp, omm, fk) = (&v.omp[..len], &v.omm[..len], &v.fk[..len]);

    let (post_g, post_h) = match out {
        Out::Macro(f) => {
            let fl = &ctx.flags[z * plane + r0..z * plane + r0 + len];
            for x in (0..len).filter(|&x| fl[x] == FLUID) {
                f(r0 + x, phi[x], ps[x] * rho[x] * t(cs2), [ux[x], uy[x], uz[x]]);
            }
            return;
        }
        Out::Post { g, h } => (g, h),
    };

    // Hydrodynamics, TRT (BGK: both rates 1/tau): g_eq = w p* + Gamma(u) - w, forcing
    // w (e.F) / (rho cs2) with the factor (1 - w-/2) of the odd-moment rate. For a pair the
    // symmetric part of neq is (g_i + g_o)/2 - w p* - w [(e.u)^2 / (2 cs2^2) - u^2 / (2 cs2)],
    // the antisymmetric part (g_i - g_o)/2 - w (e.u) / cs2.
    let (qa, qb) = (t(1.0 / (cs2 * cs2)), t(1.0 / cs2));
    {
        let row = local(G::Q, 0, y * nx, nx) - 1;
        let row = &mut post_g[row..row + nx + 2];
        let dst = &mut row[x0 + 1..x0 + 1 + len];
        let g0 = &gs[0][..len];
        let w = t(G::W[0]);
        for x in 0..len {
            // e = 0: neq = g_0 - w p* + w u^2 / (2 cs2), no forcing.
            dst[x] = g0[x] - omp[x] * (g0[x] - w * ps[x] + w * half * qb * uu[x]);
        }
        ghosts(row, x0, len);
    }
    for i in (1..G::Q).step_by(2) {
        let e = G::E[i];
        let (gi, go) = (&gs[i][..len], &gs[i + 1][..len]);
        let w = t(G::W[i]);
        let wc = t(G::W[i] / cs2);
        let (ri, ro) = (local(G::Q, i, y * nx, nx) - 1, local(G::Q, i + 1, y * nx, nx) - 1);
        let (lo, hi) = post_g.split_at_mut(ro);
        let (rowi, rowo) = (&mut lo[ri..ri + nx + 2], &mut hi[..nx + 2]);
        post_pair(
            &mut rowi[x0 + 1..x0 + 1 + len],
            &mut rowo[x0 + 1..x0 + 1 + len],
            (gi, go, ps, uu),
            [ux, uy, uz],
            [fx, fy, fz],
            (omp, omm, fk),
            (e, w, wc, qa, qb),
        );
        ghosts(rowi, x0, len);
        ghosts(rowo, x0, len);
    }

    // Conservative Allen-Cahn: h_eq = phi Gamma(u), sharpening w (e.n) 4 phi (1 - phi) / W
    // along n = grad phi / |grad phi|. The moving directions are rounded to storage and
    // the rest population takes the remainder, so the node conserves its phi exactly.
    let hb = block(H::Q, nx, ny);
    let hown = &ctx.h[z * hb..(z + 1) * hb];
    let hin =
        incoming::<T::Pop, H>((nx, ny, nz), ctx.h, (z, y, x0, len), sp.hmask, &mut sc.h, |o| bounce_h::<T>(hown, &hlinks[sp.h_links()], o));
    let (nrx, nry, nrz, lam) = (&v.nx[..len], &v.ny[..len], &v.nz[..len], &v.lam[..len]);
    let om = c.omega_phi;
    let hsum = &mut sc.hsum[..len];
    let moved = &mut sc.moved[..len];
    hsum.copy_from_slice(&hin[0][..len]);
    moved.fill(T::Pop::default());
    for i in (1..H::Q).step_by(2) {
        let e = H::E[i];
        let (hi, ho) = (&hin[i][..len], &hin[i + 1][..len]);
        let (ri, ro) = (local(H::Q, i, y * nx, nx) - 1, local(H::Q, i + 1, y * nx, nx) - 1);
        let (lo, up) = post_h.split_at_mut(ro);
        let (rowi, rowo) = (&mut lo[ri..ri + nx + 2], &mut up[..nx + 2]);
        h_pair::<T, H>(
            (&mut rowi[x0 + 1..x0 + 1 + len], &mut rowo[x0 + 1..x0 + 1 + len], &mut *hsum, &mut *moved),
            (hi, ho, phi, uu),
            [ux, uy, uz],
            [nrx, nry, nrz],
            lam,
            (e, t(H::W[i]), om),
        );
        ghosts(rowi, x0, len);
        ghosts(rowo, x0, len);
    }
    let row = local(H::Q, 0, y * nx, nx) - 1;
    let row = &mut post_h[row..row + nx + 2];
    let dst = &mut row[x0 + 1..x0 + 1 + len];
    for x in 0..len {
        dst[x] = T::pop_sub(hsum[x], moved[x]);
    }
    ghosts(row, x0, len);
}

// The heaviest loops, each in a function of its own: slices passed as arguments are known
// not to overlap, which lets the compiler vectorise them without run-time alias checks.

/// Post-collision g of a pair of opposite directions (see `collide`).
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
#[inline(never)]
fn post_pair<T: Real>(
    di: &mut [T],
    dout: &mut [T],
    (gi, go, ps, uu): (&[T], &[T], &[T], &[T]),
    u: [&[T]; 3],
    f: [&[T]; 3],
    (omp, omm, fk): (&[T], &[T], &[T]),
    (e, w, wc, qa, qb): ([i32; 3], T, T, T, T),
) {
    let t = T::of;
    let half = t(0.5);
    let len = di.len();
    let dout = &mut dout[..len];
    let (gi, go, ps, uu, omp, omm, fk) = (&gi[..len], &go[..len], &ps[..len], &uu[..len], &omp[..len], &omm[..len], &fk[..len]);
    let (ux, uy, uz, fx, fy, fz) = (&u[0][..len], &u[1][..len], &u[2][..len], &f[0][..len], &f[1][..len], &f[2][..len]);
    let (ex, ey, ez) = (t(e[0] as f64), t(e[1] as f64), t(e[2] as f64));
    for x in 0..len {
        let eu = ex * ux[x] + ey * uy[x] + ez * uz[x];
        let sym = half * (gi[x] + go[x]) - w * (ps[x] + half * (eu * eu * qa - uu[x] * qb));
        let anti = half * (gi[x] - go[x]) - wc * eu;
        let ef = ex * fx[x] + ey * fy[x] + ez * fz[x];
        let relax = omp[x] * sym;
        let odd = omm[x] * anti - wc * ef * fk[x];
        di[x] = gi[x] - relax - odd;
        dout[x] = go[x] - relax + odd;
    }
}

/// Post-collision h of a pair of opposite directions, rounded to storage; adds the pair's
/// incoming and outgoing values to `hsum` and `moved` (see `collide`).
#[allow(clippy::type_complexity)]
#[inline(never)]
fn h_pair<T: Real, H: Stencil>(
    (di, dout, hsum, moved): (&mut [T::Pop], &mut [T::Pop], &mut [T::Pop], &mut [T::Pop]),
    (hi, ho, phi, uu): (&[T::Pop], &[T::Pop], &[T], &[T]),
    u: [&[T]; 3],
    n: [&[T]; 3],
    lam: &[T],
    (e, w, om): ([i32; 3], T, T),
) {
    let t = T::of;
    let one = t(1.0);
    let ch = H::CS2;
    let len = di.len();
    let (dout, hsum, moved) = (&mut dout[..len], &mut hsum[..len], &mut moved[..len]);
    let (hi, ho, phi, uu, lam) = (&hi[..len], &ho[..len], &phi[..len], &uu[..len], &lam[..len]);
    let (ux, uy, uz, nx, ny, nz) = (&u[0][..len], &u[1][..len], &u[2][..len], &n[0][..len], &n[1][..len], &n[2][..len]);
    let (ex, ey, ez) = (t(e[0] as f64), t(e[1] as f64), t(e[2] as f64));
    for x in 0..len {
        hsum[x] = T::pop_add(hsum[x], T::pop_add(hi[x], ho[x]));
        let eu = ex * ux[x] + ey * uy[x] + ez * uz[x];
        // phi Gamma_i = even + odd, phi Gamma_o = even - odd.
        let even = if H::LINEAR { w * phi[x] } else { w * phi[x] * (one + eu * eu * t(0.5 / (ch * ch)) - uu[x] * t(0.5 / ch)) };
        let odd = w * phi[x] * eu * t(1.0 / ch);
        let src = w * (ex * nx[x] + ey * ny[x] + ez * nz[x]) * lam[x];
        let (vi, vo) = (T::unpop(hi[x]), T::unpop(ho[x]));
        let ri = T::pop(vi - om * (vi - even - odd) + src);
        let ro = T::pop(vo - om * (vo - even + odd) - src);
        moved[x] = T::pop_add(moved[x], T::pop_add(ri, ro));
        di[x] = ri;
        dout[x] = ro;
    }
}

/// Density, relaxation rates (`tau_of` phi), the forces with the viscous one, the
/// velocity and the Allen-Cahn normal and sharpening factor of a span's nodes, from
/// `gradient` and `moments`: one pass, every intermediate in registers.
///
/// Chemical potential and surface tension: paper eqs. 5-6. Viscous force
/// F_mu = -((tau - 1/2)/tau) (sum_i e e g_neq) . grad rho, the non-equilibrium second
/// moment taken at the velocity u0 without F_mu (explicit, local); the equilibrium's is
/// p* cs2 I + u0 u0 by the fourth-order isotropy of G (`stencil::tests`). It is left out
/// at air-side nodes (phi < 1/2) with a link into a solid (`Vars::open`): the bounced
/// population makes the second moment there carry a part linear in the node's own momentum
/// instead of the viscous stress, and times grad rho / rho (large in air beside a wetted
/// grain: rho ~ 0.01, grad rho from the wetting ghosts) that feedback grows a period-2
/// oscillation between two grain surfaces until the Mach guard stops the run; on the water
/// side rho ~ 1 keeps its gain 100-1000 times smaller (docs/model.md, "The viscous force at
/// solids").
#[inline(never)]
fn node_fields<T: Real, G: Stencil>(v: &mut Vars<T>, c: &Coeffs<T>, len: usize, tau_of: impl Fn(T) -> T) {
    let t = T::of;
    let len = len.min(CHUNK);
    let (zero, half, one) = (T::default(), t(0.5), t(1.0));
    let (b4, kap, pd, pc) = (t(4.0) * c.beta, c.kappa, t(G::CS2) * c.drho, t(G::CS2));
    let (eps, lamf) = (t(1e-9), (one - half * c.omega_phi) * c.four_over_w);
    for x in 0..len {
        let p = v.phi[x];
        let (gx, gy, gz) = (v.gx[x], v.gy[x], v.gz[x]);
        let ps = v.ps[x];
        let rho = c.rho_g + p * c.drho;
        let irho = one / rho;
        let tau = tau_of(p.maxv(zero).minv(one));
        let mu = b4 * p * (p - one) * (p - half) - kap * v.lap[x];
        let s = mu - ps * pd;
        let mut fx = s * gx + rho * c.accel[0] + c.fden[0];
        let mut fy = s * gy + rho * c.accel[1] + c.fden[1];
        let mut fz = s * gz + rho * c.accel[2] + c.fden[2];
        let h = half * irho;
        let (ux, uy, uz) = (v.jx[x] + fx * h, v.jy[x] + fy * h, v.jz[x] + fz * h);
        let d = ps * pc;
        let (pxx, pyy, pzz) = (v.pxx[x] - (d + ux * ux), v.pyy[x] - (d + uy * uy), v.pzz[x] - (d + uz * uz));
        let (pxy, pxz, pyz) = (v.pxy[x] - ux * uy, v.pxz[x] - ux * uz, v.pyz[x] - uy * uz);
        let k = -(tau - half) / tau * c.drho * v.open[x];
        fx += k * (pxx * gx + pxy * gy + pxz * gz);
        fy += k * (pxy * gx + pyy * gy + pyz * gz);
        fz += k * (pxz * gx + pyz * gy + pzz * gz);
        let (ux, uy, uz) = (v.jx[x] + fx * h, v.jy[x] + fy * h, v.jz[x] + fz * h);
        let omp = one / tau;
        // physics::params::trt_tau_minus.
        let omm = if c.trt { one / (half + t(3.0 / 16.0) / (tau - half)) } else { omp };
        let gn = (gx * gx + gy * gy + gz * gz).sqrt();
        let inv = if gn > eps { one / gn } else { zero };
        v.rho[x] = rho;
        v.fx[x] = fx;
        v.fy[x] = fy;
        v.fz[x] = fz;
        v.ux[x] = ux;
        v.uy[x] = uy;
        v.uz[x] = uz;
        v.uu[x] = ux * ux + uy * uy + uz * uz;
        v.omp[x] = omp;
        v.omm[x] = omm;
        v.fk[x] = (one - half * omm) * irho;
        v.nx[x] = gx * inv;
        v.ny[x] = gy * inv;
        v.nz[x] = gz * inv;
        v.lam[x] = lamf * p * (one - p);
    }
}

/// Row length of the phi halo: a span and one node on each side.
const H2: usize = CHUNK + 2;

/// phi of the span and its isotropic gradient and Laplacian, from the 3 x 3 halo rows: one
/// pass over the nodes with every direction inside.
#[inline(never)]
fn gradient<T: Real, G: Stencil>(v: &mut Vars<T>, halo: &[T; 9 * H2], len: usize) {
    let t = T::of;
    let len = len.min(CHUNK);
    let (ic, l2) = (t(1.0 / G::CS2), t(2.0 / G::CS2));
    let at = |e: [i32; 3]| (((e[2] + 1) * 3 + e[1] + 1) as usize) * H2 + (1 + e[0]) as usize;
    for x in 0..len {
        let phi = halo[at([0, 0, 0]) + x];
        let mut m = [T::default(); 4];
        each_pair!(G::Q, |i| {
            let e = G::E[i];
            let w = G::W[i];
            let (a, b) = (halo[at(e) + x], halo[at([-e[0], -e[1], -e[2]]) + x]);
            let d = a - b;
            m[0] += t(w * e[0] as f64) * d;
            m[1] += t(w * e[1] as f64) * d;
            m[2] += t(w * e[2] as f64) * d;
            m[3] += t(w) * (a + b) - t(2.0 * w) * phi;
        });
        v.phi[x] = phi;
        v.gx[x] = m[0] * ic;
        v.gy[x] = m[1] * ic;
        v.gz[x] = m[2] * ic;
        v.lap[x] = m[3] * l2;
    }
}

/// p*, j and the raw second moment (xx, yy, zz, xy, xz, yz) of the span's incoming g:
/// one pass over the nodes with every direction inside, so the sums stay in registers.
#[inline(never)]
fn moments<T: Real, G: Stencil>(v: &mut Vars<T>, gs: &[&[T]; QMAX], len: usize) {
    let t = T::of;
    let len = len.min(CHUNK);
    let g: [&[T]; QMAX] = std::array::from_fn(|i| if i < G::Q { &gs[i][..len] } else { &[] });
    for x in 0..len {
        let mut m = [T::default(); 10];
        m[0] = g[0][x];
        each_pair!(G::Q, |i| {
            let e = G::E[i];
            let (ex, ey, ez) = (t(e[0] as f64), t(e[1] as f64), t(e[2] as f64));
            let (a, b) = (g[i][x], g[i + 1][x]);
            let (s, d) = (a + b, a - b);
            m[0] += s;
            m[1] += ex * d;
            m[2] += ey * d;
            m[3] += ez * d;
            m[4] += ex * ex * s;
            m[5] += ey * ey * s;
            m[6] += ez * ez * s;
            m[7] += ex * ey * s;
            m[8] += ex * ez * s;
            m[9] += ey * ez * s;
        });
        v.ps[x] = m[0];
        v.jx[x] = m[1];
        v.jy[x] = m[2];
        v.jz[x] = m[3];
        v.pxx[x] = m[4];
        v.pyy[x] = m[5];
        v.pzz[x] = m[6];
        v.pxy[x] = m[7];
        v.pxz[x] = m[8];
        v.pyz[x] = m[9];
    }
}
