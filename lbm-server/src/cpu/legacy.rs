//! CPU reference solver: plain Rust, f64, two population copies, written for reading.
//!
//! This is the oracle the GPU kernels are tested against on small grids. Each time step:
//! 1. phi = sum_i h_i on fluid nodes;
//! 2. ghost phi in boundary solids from the wetting condition;
//! 3. collision at each fluid node (phase field and hydrodynamics), written to the post
//!    arrays;
//! 4. pull streaming with half-way bounce-back at solid nodes.
//!
//! The state between steps is the set of streamed (pre-collision) populations.
//! Equations follow Fakhari, Mitchell, Leonardi & Bolster, PRE 96, 053301 (2017); see
//! docs/model.md for the exact form and the choices made here.

use crate::grid::{Dims, Flag, Setup, FLUID};
use crate::lattice::{Lattice, LatticeKind};
use crate::particles::loads::LOAD_WORDS;
use crate::particles::solid_map::REPAINT_TOLERANCE;
use crate::particles::{min_image, wetting_probe, GrainLoad, Remap, SolidMap, Sphere};
#[allow(unused_imports)]
use crate::physics::params::{trt_tau_minus, wetting_ghost, wetting_ghost_logistic, Collision, LatticeParams};
use crate::solver::{Diagnostics, Fields, Solver};

pub struct CpuSolver {
    dims: Dims,
    p: LatticeParams,
    lg: Lattice,
    lh: Lattice,
    flags: Vec<Flag>,
    boundary: Vec<u32>,
    map: SolidMap,
    faces: Lattice,
    water_covered: f64,
    water_uncovered: f64,
    water_shifted: f64,
    phi: Vec<f64>,
    h: Vec<f64>,
    g: Vec<f64>,
    h_post: Vec<f64>,
    g_post: Vec<f64>,
    step: u64,
    snapshot: Option<Box<(Vec<f64>, Vec<f64>, Vec<f64>, u64)>>,
}

/// Macroscopic values at one node, as computed inside the collision.
#[derive(Clone, Copy, Debug, Default)]
pub struct NodeMacro {
    pub phi: f64,
    pub rho: f64,
    pub pstar: f64,
    pub u: [f64; 3],
}

impl CpuSolver {
    pub fn new(setup: &Setup) -> Self {
        let dims = setup.dims;
        let n = dims.count();
        let lg = Lattice::new(setup.params.lattice_g);
        let lh = Lattice::new(setup.params.lattice_h);
        let (qg, qh) = (lg.q(), lh.q());
        let mut h = vec![0.0; n * qh];
        let mut g = vec![0.0; n * qg];
        for k in 0..n {
            if setup.flags[k] != FLUID {
                continue;
            }
            let u = setup.velocity[k];
            for i in 0..qh {
                h[k * qh + i] = setup.phi[k] * lh.gamma(i, u);
            }
            for i in 0..qg {
                g[k * qg + i] = lg.w[i] * setup.pstar[k] + lg.gamma(i, u) - lg.w[i];
            }
        }
        let mut phi = setup.phi.clone();
        for k in 0..n {
            if setup.flags[k] != FLUID {
                phi[k] = 0.0;
            }
        }
        let mut s = CpuSolver {
            dims,
            p: setup.params.clone(),
            lg,
            lh,
            flags: setup.flags.clone(),
            boundary: Vec::new(),
            map: SolidMap::new(setup),
            faces: Lattice::new(LatticeKind::D3Q7),
            water_covered: 0.0,
            water_uncovered: 0.0,
            water_shifted: 0.0,
            phi,
            h_post: vec![0.0; h.len()],
            g_post: vec![0.0; g.len()],
            h,
            g,
            step: 0,
            snapshot: None,
        };
        s.boundary = s.map.boundary();
        s.update_phi();
        s
    }

    /// Steps 1 and 2: phi from the populations, then ghost phi in boundary solids.
    fn update_phi(&mut self) {
        let qh = self.lh.q();
        for k in 0..self.dims.count() {
            if self.flags[k] == FLUID {
                self.phi[k] = self.h[k * qh..(k + 1) * qh].iter().sum();
            }
        }
        for &s in &self.boundary {
            let s = s as usize;
            let grain = self.map.owner[s].checked_sub(1).map(|g| &self.map.grains[g as usize]);
            self.phi[s] = ghost_phi(s, self.dims, &self.flags, &self.phi, &self.p, &self.faces, &self.lg, grain);
        }
    }

    /// Macroscopic values and (when `post` is given) post-collision populations at node k.
    fn node(&self, k: usize, post: Option<(&mut [f64], &mut [f64])>) -> NodeMacro {
        let p = &self.p;
        let (lg, lh) = (&self.lg, &self.lh);
        let (qg, qh) = (lg.q(), lh.q());
        let phi = self.phi[k];
        let rho = p.density(phi);
        let drho = p.rho_l - p.rho_g;

        // Isotropic gradient and Laplacian of phi on the hydrodynamic stencil.
        let mut grad = [0.0; 3];
        let mut lap = 0.0;
        for i in 1..qg {
            let ph = self.phi[self.dims.neighbour(k, lg.e[i])];
            for a in 0..3 {
                grad[a] += lg.w[i] * lg.e[i][a] as f64 * ph;
            }
            lap += lg.w[i] * (ph - phi);
        }
        for c in grad.iter_mut() {
            *c /= lg.cs2;
        }
        lap *= 2.0 / lg.cs2;

        // Chemical potential (paper eq. 5-6).
        let mu = 4.0 * p.beta() * phi * (phi - 1.0) * (phi - 0.5) - p.kappa() * lap;

        let g = &self.g[k * qg..(k + 1) * qg];
        let pstar: f64 = g.iter().sum();
        let mut j = [0.0; 3];
        for i in 0..qg {
            for a in 0..3 {
                j[a] += g[i] * lg.e[i][a] as f64;
            }
        }
        // Surface tension, pressure and body forces.
        let mut f = [0.0; 3];
        for a in 0..3 {
            f[a] = mu * grad[a] - pstar * lg.cs2 * drho * grad[a] + rho * p.accel[a] + p.force_density[a];
        }
        let tau = p.tau(phi);
        // Viscous force F_mu = -((tau - 1/2)/tau) (sum_i e e g_neq) . grad rho, with the
        // non-equilibrium part taken at the velocity without F_mu (explicit, local).
        let u0 = add_scaled(j, f, 0.5 / rho);
        let mut pi = [[0.0; 3]; 3];
        for i in 0..qg {
            let neq = g[i] - (lg.w[i] * pstar + lg.gamma(i, u0) - lg.w[i]);
            for a in 0..3 {
                for b in 0..3 {
                    pi[a][b] += (lg.e[i][a] * lg.e[i][b]) as f64 * neq;
                }
            }
        }
        let visc = -(tau - 0.5) / tau;
        for a in 0..3 {
            f[a] += visc * drho * (pi[a][0] * grad[0] + pi[a][1] * grad[1] + pi[a][2] * grad[2]);
        }
        let u = add_scaled(j, f, 0.5 / rho);
        let m = NodeMacro { phi, rho, pstar, u };

        if let Some((h_post, g_post)) = post {
            // Hydrodynamics: g_eq = w p* + Gamma(u) - w; forcing w (e.F)/(rho cs2).
            let mut geq = [0.0; 27];
            let mut fi = [0.0; 27];
            for i in 0..qg {
                geq[i] = lg.w[i] * pstar + lg.gamma(i, u) - lg.w[i];
                let ef = lg.e[i][0] as f64 * f[0] + lg.e[i][1] as f64 * f[1] + lg.e[i][2] as f64 * f[2];
                fi[i] = lg.w[i] * ef / (rho * lg.cs2);
            }
            match p.collision {
                Collision::Bgk => {
                    let om = 1.0 / tau;
                    for i in 0..qg {
                        g_post[i] = g[i] - om * (g[i] - geq[i]) + (1.0 - 0.5 * om) * fi[i];
                    }
                }
                Collision::Trt => {
                    let (op, om) = (1.0 / tau, 1.0 / trt_tau_minus(tau));
                    for i in 0..qg {
                        let o = lg.opp[i];
                        let (ni, no) = (g[i] - geq[i], g[o] - geq[o]);
                        g_post[i] = g[i] - op * 0.5 * (ni + no) - om * 0.5 * (ni - no) + (1.0 - 0.5 * om) * fi[i];
                    }
                }
            }
            // Conservative Allen-Cahn: h_eq = phi Gamma(u), sharpening force
            // w (e.n) 4 phi (1 - phi) / W along the interface normal n = grad phi / |grad phi|.
            let gn = (grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]).sqrt();
            let nrm = if gn > 1e-9 { [grad[0] / gn, grad[1] / gn, grad[2] / gn] } else { [0.0; 3] };
            let lam = 4.0 * phi * (1.0 - phi) / p.width;
            let om = 1.0 / p.tau_phi();
            let h = &self.h[k * qh..(k + 1) * qh];
            for i in 0..qh {
                let en = lh.e[i][0] as f64 * nrm[0] + lh.e[i][1] as f64 * nrm[1] + lh.e[i][2] as f64 * nrm[2];
                let heq = phi * lh.gamma(i, u);
                h_post[i] = h[i] - om * (h[i] - heq) + (1.0 - 0.5 * om) * lh.w[i] * en * lam;
            }
        }
        m
    }

    fn collide_and_stream(&mut self) {
        let (qg, qh) = (self.lg.q(), self.lh.q());
        let mut hp = std::mem::take(&mut self.h_post);
        let mut gp = std::mem::take(&mut self.g_post);
        for k in 0..self.dims.count() {
            if self.flags[k] == FLUID {
                self.node(k, Some((&mut hp[k * qh..(k + 1) * qh], &mut gp[k * qg..(k + 1) * qg])));
            }
        }
        let moving = self.map.grains.iter().any(|g| g.is_moving());
        let map = moving.then_some(&self.map);
        stream(self.dims, &self.flags, &self.lh, &hp, &mut self.h, map, true);
        stream(self.dims, &self.flags, &self.lg, &gp, &mut self.g, map, false);
        self.h_post = hp;
        self.g_post = gp;
    }

    /// Apply a repaint: covered nodes leave the books, uncovered nodes are refilled at
    /// equilibrium with the mean phi and pressure of their fluid neighbours (those not
    /// uncovered themselves) and the velocity of the grain surface that left them.
    fn apply_remap(&mut self, r: &Remap) {
        let (qg, qh) = (self.lg.q(), self.lh.q());
        for &n in &r.covered {
            let n = n as usize;
            self.water_covered += self.h[n * qh..(n + 1) * qh].iter().sum::<f64>();
            self.flags[n] = self.map.flags[n];
            self.h[n * qh..(n + 1) * qh].fill(0.0);
            self.g[n * qg..(n + 1) * qg].fill(0.0);
        }
        let fresh: std::collections::HashSet<u32> = r.uncovered.iter().map(|&(n, _)| n).collect();
        let mut fills = Vec::new();
        // phi and rho p* of an old fluid node (None if solid or uncovered by this repaint).
        let old = |m: usize| {
            (self.map.flags[m] == FLUID && !fresh.contains(&(m as u32))).then(|| {
                let ph: f64 = self.h[m * qh..(m + 1) * qh].iter().sum();
                let ps: f64 = self.g[m * qg..(m + 1) * qg].iter().sum();
                (ph, ps * self.p.density(ph))
            })
        };
        for &(n, grain) in &r.uncovered {
            let n = n as usize;
            let (mut phi, mut p, mut w) = (0.0, 0.0, 0.0);
            for i in 1..qg {
                if let Some((ph, pr)) = old(self.dims.neighbour(n, self.lg.e[i])) {
                    phi += self.lg.w[i] * ph;
                    p += self.lg.w[i] * pr;
                    w += self.lg.w[i];
                }
            }
            if w == 0.0 {
                // A pocket this repaint opened whose stencil neighbours are all new too:
                // average over the old fluid of the 5^3 box instead. Left at phi = 0 and
                // p = 0 beside wetted solids, such nodes reached 1e13 lu/step in one step
                // (docs/validation.md section 6.6).
                for (ph, pr) in box_offsets().filter_map(|e| old(self.dims.neighbour(n, e))) {
                    phi += ph;
                    p += pr;
                    w += 1.0;
                }
            }
            let (phi, p) = if w > 0.0 { (phi / w, p / w) } else { (0.0, 0.0) };
            let pstar = p / self.p.density(phi);
            let sp = &self.map.grains[grain as usize];
            let c = self.dims.coords(n);
            let u = sp.surface_velocity(min_image(self.dims, [c[0] as f64, c[1] as f64, c[2] as f64], sp.centre));
            fills.push((n, phi, pstar, u));
        }
        for (n, phi, pstar, u) in fills {
            self.flags[n] = FLUID;
            self.water_uncovered += phi;
            for i in 0..qh {
                self.h[n * qh + i] = phi * self.lh.gamma(i, u);
            }
            for i in 0..qg {
                self.g[n * qg + i] = self.lg.w[i] * pstar + self.lg.gamma(i, u) - self.lg.w[i];
            }
        }
        self.boundary = self.map.boundary();
        self.update_phi();
    }

    /// Gradient of phi at fluid node f on the hydrodynamic stencil (as in `node`).
    fn grad_phi(&self, f: usize) -> [f64; 3] {
        let lg = &self.lg;
        let mut grad = [0.0; 3];
        for i in 1..lg.q() {
            let ph = self.phi[self.dims.neighbour(f, lg.e[i])];
            for a in 0..3 {
                grad[a] += lg.w[i] * lg.e[i][a] as f64 * ph / lg.cs2;
            }
        }
        grad
    }

    /// The words of particles::loads::GrainLoad::from_words for grain `h`, summed over the
    /// links from fluid nodes into its boundary solids.
    fn load_words(&self, h: usize) -> [f64; LOAD_WORDS] {
        let (lg, p) = (&self.lg, &self.p);
        let qg = lg.q();
        let sp = &self.map.grains[h];
        let (beta, kappa, gamma) = (p.beta(), p.kappa(), p.sigma);
        let mut w = [0.0; LOAD_WORDS];
        for &s in &self.map.segments[h] {
            let s = s as usize;
            for i in 1..qg {
                let e = lg.e[i];
                let f = self.dims.neighbour(s, [-e[0], -e[1], -e[2]]);
                if self.flags[f] != FLUID {
                    continue;
                }
                let ef = [e[0] as f64, e[1] as f64, e[2] as f64];
                let c = self.dims.coords(f);
                let x = [c[0] as f64 + 0.5 * ef[0], c[1] as f64 + 0.5 * ef[1], c[2] as f64 + 0.5 * ef[2]];
                let r = min_image(self.dims, x, sp.centre);
                let uw = sp.surface_velocity(r);
                let eu = dot(ef, uw);
                let gin = self.g[f * qg + lg.opp[i]];
                let gout = gin + 2.0 * lg.w[i] * eu / lg.cs2;
                let phi = self.phi[f];
                let rho = p.density(phi);
                let da = [-2.0 * lg.w[i] / lg.cs2 * ef[0], -2.0 * lg.w[i] / lg.cs2 * ef[1], -2.0 * lg.w[i] / lg.cs2 * ef[2]];
                let grad = self.grad_phi(f);
                let gn = dot(grad, grad).sqrt();
                let nh = if gn > 1e-9 { [grad[0] / gn, grad[1] / gn, grad[2] / gn] } else { [0.0; 3] };
                let (nda, gda) = (dot(nh, da), dot(grad, da));
                let fk = beta * phi * phi * (1.0 - phi) * (1.0 - phi) + 0.5 * kappa * gn * gn;
                let mut parts = [[0.0; 3]; 3];
                for a in 0..3 {
                    parts[0][a] = rho * ((gout + gin) * ef[a] - (gout - gin) * uw[a]);
                    parts[1][a] = gamma * gn * (da[a] - nh[a] * nda);
                    parts[2][a] = fk * da[a] - kappa * grad[a] * gda;
                }
                for (k, v) in parts.iter().enumerate() {
                    let t = cross(r, *v);
                    for a in 0..3 {
                        w[3 * k + a] += v[a];
                        w[9 + 3 * k + a] += t[a];
                    }
                }
                let rl = dot(r, r).sqrt().max(1e-9);
                let ns = [r[0] / rl, r[1] / rl, r[2] / rl];
                let area = dot(da, ns);
                let gs = dot(grad, ns);
                let tang = [grad[0] - gs * ns[0], grad[1] - gs * ns[1], grad[2] - gs * ns[2]];
                w[18] += phi * area;
                w[19] += area;
                w[20] += dot(tang, tang).sqrt() * area;
            }
        }
        w
    }

    /// Macroscopic values at a node of the current state.
    pub fn node_macro(&self, k: usize) -> NodeMacro {
        self.node(k, None)
    }

    pub fn params(&self) -> &LatticeParams {
        &self.p
    }
}

/// Pull streaming: h_i(x) = h*_i(x - e_i), or h*_opp(i)(x) if x - e_i is solid (half-way
/// bounce-back). With `map`, a solid of a moving grain adds the wall's momentum,
/// 2 w_i (e_i . u_w) / cs2 (Ladd 1994) with u_w the grain's surface velocity at the link's
/// midpoint. For the phase field (`phase`) only the grain's translation V enters, as
/// h (1 + x) / (1 - x) with x = e_i . V / cs2: the bounced population of a fluid moving with
/// the grain, phi w_i (1 - x), becomes phi w_i (1 + x), its equilibrium, exactly (a uniform
/// phi carried with a translating grain stays uniform), and the term stays a function of the
/// population alone, as on the GPU (common.wgsl h_bounce). A rigid rotation displaces no
/// volume, so it carries no phi through the wall: its omega x r is left out (plain
/// bounce-back for phi, exactly conservative). The earlier h (1 + 2 e_i . u_w / cs2) was
/// phi w_i (1 + x - 2 x^2), a second-order sink that drained water at every moving grain
/// (tests/validation_grain_drag.rs, docs/validation.md section 6).
fn stream(dims: Dims, flags: &[Flag], lat: &Lattice, post: &[f64], out: &mut [f64], map: Option<&SolidMap>, phase: bool) {
    let q = lat.q();
    for k in 0..dims.count() {
        if flags[k] != FLUID {
            continue;
        }
        for i in 0..q {
            let e = lat.e[i];
            let src = dims.neighbour(k, [-e[0], -e[1], -e[2]]);
            out[k * q + i] = if flags[src] == FLUID {
                post[src * q + i]
            } else {
                let mut v = post[k * q + lat.opp[i]];
                if let Some(m) = map {
                    if let Some(uw) = wall_velocity(m, k, [-e[0], -e[1], -e[2]], src) {
                        if phase {
                            let vg = m.grains[m.owner[src] as usize - 1].velocity;
                            let x = (e[0] as f64 * vg[0] + e[1] as f64 * vg[1] + e[2] as f64 * vg[2]) / lat.cs2;
                            v *= (1.0 + x) / (1.0 - x);
                        } else {
                            let eu = e[0] as f64 * uw[0] + e[1] as f64 * uw[1] + e[2] as f64 * uw[2];
                            v += 2.0 * lat.w[i] * eu / lat.cs2;
                        }
                    }
                }
                v
            };
        }
    }
}

/// Velocity of the grain owning solid `s` at the midpoint of the link from fluid node `k`
/// along `e` (None for walls, masks and grains at rest).
fn wall_velocity(map: &SolidMap, k: usize, e: [i32; 3], s: usize) -> Option<[f64; 3]> {
    let g = map.owner[s].checked_sub(1)?;
    let sp = &map.grains[g as usize];
    if !sp.is_moving() {
        return None;
    }
    let c = map.dims.coords(k);
    let x = [c[0] as f64 + 0.5 * e[0] as f64, c[1] as f64 + 0.5 * e[1] as f64, c[2] as f64 + 0.5 * e[2] as f64];
    Some(sp.surface_velocity(min_image(map.dims, x, sp.centre)))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Ghost phi of boundary solid s. On a grain: the wetting condition along the true sphere
/// normal, from phi interpolated (trilinear, fluid nodes only) at the probe point of
/// `particles::wetting_probe`, so curved walls carry no staircase bias. Elsewhere (walls,
/// masks), or where no fluid node surrounds the probe: the condition towards each fluid
/// face neighbour, averaged; solids that touch fluid only along an edge or corner use the
/// weighted fluid neighbours of the hydrodynamic stencil instead.
#[allow(clippy::too_many_arguments)]
pub fn ghost_phi(
    s: usize,
    dims: Dims,
    flags: &[Flag],
    phi: &[f64],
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
            sum += wetting_ghost(phi[m], a, 1.0);
            wsum += 1.0;
        }
    }
    if wsum == 0.0 {
        for i in 1..lg.q() {
            let m = dims.neighbour(s, lg.e[i]);
            if flags[m] == FLUID {
                sum += lg.w[i] * wetting_ghost(phi[m], a, 1.0);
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
pub fn interpolate_fluid(dims: Dims, flags: &[Flag], phi: &[f64], x: [f64; 3]) -> Option<(f64, [f64; 3])> {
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
            acc += w * phi[k];
            wsum += w;
            for a in 0..3 {
                cen[a] += w * (base[a] + o[a] as f64);
            }
        }
    }
    (wsum > 0.01).then(|| (acc / wsum, [cen[0] / wsum, cen[1] / wsum, cen[2] / wsum]))
}

fn add_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

impl Solver for CpuSolver {
    fn advance(&mut self, n: u64) -> anyhow::Result<()> {
        for _ in 0..n {
            self.collide_and_stream();
            self.update_phi();
            self.step += 1;
        }
        Ok(())
    }

    fn step_count(&self) -> u64 {
        self.step
    }

    fn fields(&mut self) -> anyhow::Result<Fields> {
        let n = self.dims.count();
        let mut f = Fields::zeroed(self.dims, self.flags.clone());
        for k in 0..n {
            if self.flags[k] != FLUID {
                continue;
            }
            let m = self.node(k, None);
            f.phi[k] = m.phi;
            f.pressure[k] = m.pstar * m.rho * self.lg.cs2;
            f.velocity[k] = m.u;
        }
        Ok(f)
    }

    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        let f = self.fields()?;
        let mut d = Diagnostics::from_fields(&f, self.p.rho_l, self.p.rho_g, self.step);
        d.water_covered = self.water_covered;
        d.water_uncovered = self.water_uncovered;
        d.water_shifted = self.water_shifted;
        Ok(d)
    }

    fn backend(&self) -> String {
        "cpu-f64 reference".to_string()
    }

    fn save_snapshot(&mut self) -> anyhow::Result<()> {
        self.snapshot = Some(Box::new((self.h.clone(), self.g.clone(), self.phi.clone(), self.step)));
        Ok(())
    }

    fn restore_snapshot(&mut self) -> anyhow::Result<bool> {
        match &self.snapshot {
            Some(s) => {
                self.h.clone_from(&s.0);
                self.g.clone_from(&s.1);
                self.phi.clone_from(&s.2);
                self.step = s.3;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    fn grains(&self) -> &[Sphere] {
        &self.map.grains
    }

    fn set_grains(&mut self, grains: &[Sphere]) -> anyhow::Result<()> {
        let r = self.map.update(grains, REPAINT_TOLERANCE)?;
        if r.is_empty() {
            // The wetting probes follow the new centres (the GPU's wetting pass runs at the
            // start of every step).
            self.update_phi();
        } else {
            self.apply_remap(&r);
        }
        Ok(())
    }

    fn grain_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>> {
        Ok((0..self.map.grains.len()).map(|h| GrainLoad::from_words(&self.load_words(h))).collect())
    }

    fn save_state(&mut self) -> anyhow::Result<crate::solver::SolverState> {
        let bytes = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        Ok(crate::solver::SolverState {
            backend: "cpu".into(),
            step: self.step,
            books: [self.water_covered, self.water_uncovered, self.water_shifted],
            buffers: vec![bytes(&self.h), bytes(&self.g)],
            grains: self.map.grains.clone(),
            painted: self.map.painted().to_vec(),
            pending: Vec::new(),
        })
    }

    fn load_state(&mut self, s: crate::solver::SolverState) -> anyhow::Result<()> {
        crate::solver::resume_common(&s, "cpu", &[8 * self.h.len(), 8 * self.g.len()], &mut self.map)?;
        let floats = |b: &[u8]| b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect::<Vec<f64>>();
        self.h = floats(&s.buffers[0]);
        self.g = floats(&s.buffers[1]);
        [self.water_covered, self.water_uncovered, self.water_shifted] = s.books;
        self.step = s.step;
        self.update_phi();
        Ok(())
    }

    fn shift_interface(&mut self, dxi: f64) -> anyhow::Result<f64> {
        crate::process::shift::check(dxi, self.p.width)?;
        let (qh, qg) = (self.lh.q(), self.lg.q());
        let mut added = 0.0;
        for k in (0..self.dims.count()).filter(|&k| self.flags[k] == FLUID) {
            // phi to the rest population, p* rescaled to keep p = p* rho cs2, as the GPU
            // does (gpu/shaders/shift.wgsl says why).
            let old = self.phi[k];
            let dphi = crate::process::shift::increment(old, dxi, self.p.width);
            self.h[k * qh] += dphi;
            let cell = &mut self.g[k * qg..(k + 1) * qg];
            let dp = cell.iter().sum::<f64>() * (self.p.density(old) / self.p.density(old + dphi) - 1.0);
            for (g, w) in cell.iter_mut().zip(&self.lg.w) {
                *g += w * dp;
            }
            added += dphi;
        }
        self.update_phi();
        self.water_shifted += added;
        Ok(added)
    }
}

/// Offsets of the 5^3 box around a node, without the node itself: the wider search of a
/// refill whose stencil neighbours are all new (`apply_remap`).
fn box_offsets() -> impl Iterator<Item = [i32; 3]> {
    (-2..=2).flat_map(|z| (-2..=2).flat_map(move |y| (-2..=2).map(move |x| [x, y, z]))).filter(|&e| e != [0, 0, 0])
}
