//! The CPU engine: the whole model in Rust, multi-threaded (rayon, one plane of nodes per
//! task) and vectorised over x, generic over the number type.
//!
//! - `Engine<f64, ..>` is the oracle the GPU kernels and the f32 engine are tested against
//!   (`--backend reference`);
//! - `Engine<f32, ..>` is the fast engine for machines without a GPU (`--backend cpu`), with
//!   the GPU's fixed-point phase field.
//!
//! One description of the model serves both: `kernel.rs` (collision and streaming of a
//! span of nodes), `wetting.rs` (ghost phi), and the scalar parts here (loads, shift,
//! repaint in `remap.rs`). docs/model.md gives the equations; docs/performance.md the
//! layout and its measurements.
//!
//! **Layout and time step.** Two population copies, row-major structure of arrays with
//! ghost columns (`kernel::local`), x innermost, so that each rayon task owns the output
//! of its planes. A step is
//! 1. `collide` (kernel.rs): each fluid node pulls its incoming populations from the
//!    stored post-collision ones of its upstream neighbours (half-way bounce-back, with the
//!    moving wall's terms, where that neighbour is solid), collides, and writes its own
//!    post-collision populations to the other copy;
//! 2. `update_phi`: phi = sum of the incoming h at fluid nodes, then ghost phi in boundary
//!    solids (wetting).
//!
//! The "incoming" (streamed, pre-collision) populations are the state the model speaks of
//! between steps (the oracle's and the GPU's natural layout); here they are never stored
//! but pulled on demand (`pull_g`, `pull_h`), and every operation on the state (shift,
//! repaint, loads, fields) is written against them. The kernels run over spans that cover
//! each row's fluid hull (`MERGE_GAP`); rows without fluid cost nothing, and links into
//! solids are listed per plane.

#[macro_use]
mod unroll;
pub mod collide;
pub mod kernel;
mod loads;
mod observe;
pub mod real;
mod remap;
mod shift;
pub mod stencil;
pub mod wetting;

use collide::Out;
use kernel::{Coeffs, Ctx, Link, Scratch, Span, CHUNK};
use rayon::prelude::*;
use real::Real;
use stencil::{Stencil, Q15, Q19, Q27, Q7};

use crate::grid::{Dims, Flag, Setup, FLUID};
use crate::lattice::{Lattice, LatticeKind};
use crate::particles::{min_image, GrainLoad, SolidMap, Sphere};
use crate::physics::params::LatticeParams;
use crate::solver::{Diagnostics, Fields, Solver, SolverState, WaterBooks};

/// Longest run of solid nodes a span reaches across (kernel::Span): with 64 (a span is the
/// row from its first to its last fluid node, cut every 64 nodes) a packed bed of porosity
/// 0.37 ran at 8.5 MLUPS against 7.0 with 16 and 5.5 with none (bench --packed, 64^3).
const MERGE_GAP: usize = 64;

/// The fluid spans of one plane and the links from them into solids.
#[derive(Clone, Debug, Default)]
pub struct Plane<T> {
    spans: Vec<Span>,
    glinks: Vec<Link<T>>,
    hlinks: Vec<Link<T>>,
    /// The links' terms for the next kinematics (`Engine::next_kin`), link by link; empty
    /// when none wait: g's `add`, and h's (`scaled`, `add`).
    gnext: Vec<T>,
    hnext: Vec<(bool, T)>,
}

struct Snapshot<T: Real> {
    g: Vec<T>,
    h: Vec<T::Pop>,
    phi: Vec<T>,
    step: u64,
}

pub struct Engine<T: Real, G: Stencil, H: Stencil> {
    dims: Dims,
    p: LatticeParams,
    c: Coeffs<T>,
    lg: Lattice,
    faces: Lattice,
    /// Flags and owners (grain + 1) the populations are laid out for; the solid map's may
    /// run ahead of them inside `set_grains`.
    flags: Vec<Flag>,
    owner: Vec<u32>,
    /// The grain kinematics the links' bounce-back terms were computed with.
    kin: Vec<Sphere>,
    /// Kinematics set since the last collision, whose terms (`Plane::gnext`, `hnext`) the
    /// links take after the next one (remap.rs, `defer_kinematics`).
    next_kin: Option<Vec<Sphere>>,
    map: SolidMap,
    boundary: Vec<u32>,
    /// The wetting plan of each boundary solid; None when the map or a grain has changed.
    ghosts: Option<Vec<wetting::Ghost>>,
    /// What the loads keep of the solid map; None when the map has changed.
    load_cache: Option<loads::LoadCache>,
    planes: Vec<Plane<T>>,
    g: Vec<T>,
    g2: Vec<T>,
    h: Vec<T::Pop>,
    h2: Vec<T::Pop>,
    phi: Vec<T>,
    books: WaterBooks,
    step: u64,
    snapshot: Option<Box<Snapshot<T>>>,
    _lattices: std::marker::PhantomData<(G, H)>,
}

/// Build the CPU engine for `setup` in precision T, with the setup's lattices.
pub fn build<T: Real>(setup: &Setup) -> anyhow::Result<Box<dyn Solver>> {
    use LatticeKind::*;
    let p = &setup.params;
    macro_rules! h {
        ($g:ty) => {
            match p.lattice_h {
                D3Q7 => Box::new(Engine::<T, $g, Q7>::new(setup)) as Box<dyn Solver>,
                D3Q15 => Box::new(Engine::<T, $g, Q15>::new(setup)),
                D3Q19 => Box::new(Engine::<T, $g, Q19>::new(setup)),
                D3Q27 => Box::new(Engine::<T, $g, Q27>::new(setup)),
            }
        };
    }
    Ok(match p.lattice_g {
        D3Q7 => anyhow::bail!("numerics.lattice_g: D3Q7 is not isotropic enough for the Navier-Stokes distribution"),
        D3Q15 => h!(Q15),
        D3Q19 => h!(Q19),
        D3Q27 => h!(Q27),
    })
}

/// Bytes per node the CPU engine holds in precision T (two copies of both distributions,
/// phi, flag, owner), for the memory check before a run.
pub fn bytes_per_node(params: &LatticeParams, t_bytes: u64, pop_bytes: u64) -> u64 {
    let (qg, qh) = (Lattice::new(params.lattice_g).q() as u64, Lattice::new(params.lattice_h).q() as u64);
    2 * qg * t_bytes + 2 * qh * pop_bytes + t_bytes + 8
}

/// Bytes one fluid node moves per step in memory with numbers of `t` bytes: both
/// distributions read and written once by the collision (pull) and h read again by the
/// phase pass, phi written and read, its flag read.
pub fn traffic_per_node_step(params: &LatticeParams, t: u64) -> u64 {
    let (qg, qh) = (Lattice::new(params.lattice_g).q() as u64, Lattice::new(params.lattice_h).q() as u64);
    2 * (qg + qh) * t + qh * t + 2 * t + 4
}

/// Floating-point operations per fluid node and step, counted from kernel.rs (an FMA counts
/// as two; directions taken in pairs of opposites): per pair of g directions 12 for the
/// gradient and Laplacian, 21 for p*, j and the raw second moment, 31 for the post-collision
/// pair; per pair of h directions 30 (36 with the quadratic equilibrium); 126 per node for
/// density, tau, mu, the forces, the equilibrium's second moment, the velocities, the
/// rates, the rest direction and the interface normal.
pub fn flops_per_node_step(params: &LatticeParams) -> u64 {
    let (qg, qh) = (Lattice::new(params.lattice_g).q() as u64, Lattice::new(params.lattice_h).q() as u64);
    let per_h = if params.lattice_h == LatticeKind::D3Q7 { 30 } else { 36 };
    64 * (qg - 1) / 2 + per_h * (qh - 1) / 2 + 126
}

pub(crate) fn neg(e: [i32; 3]) -> [i32; 3] {
    [-e[0], -e[1], -e[2]]
}

/// The moving wall's term of the g bounce-back at the fluid node at `c` along -e_i into
/// solid `src`: 2 w_i (e_i . u_w) / cs2 (Ladd 1994), u_w the surface velocity of its grain
/// (`owner`, `kin`) at the link's midpoint; zero for walls, masks and grains at rest.
fn wall_g<G: Stencil>(dims: Dims, owner: &[u32], kin: &[Sphere], c: [usize; 3], i: usize, src: usize) -> f64 {
    let Some(o) = owner[src].checked_sub(1) else { return 0.0 };
    let sp = &kin[o as usize];
    if !sp.is_moving() {
        return 0.0;
    }
    let e = G::E[i];
    let x = [c[0] as f64 - 0.5 * e[0] as f64, c[1] as f64 - 0.5 * e[1] as f64, c[2] as f64 - 0.5 * e[2] as f64];
    let uw = sp.surface_velocity(min_image(dims, x, sp.centre));
    2.0 * G::W[i] * (e[0] as f64 * uw[0] + e[1] as f64 * uw[1] + e[2] as f64 * uw[2]) / G::CS2
}

/// The factor of the h bounce-back into solid `src` along -e_i: (1 + x) / (1 - x),
/// x = e_i . V / cs2 with V the grain's translation (only it moves phi through the wall;
/// docs/model.md); None when it is 1.
fn ratio_h<H: Stencil>(owner: &[u32], kin: &[Sphere], i: usize, src: usize) -> Option<f64> {
    let o = owner[src].checked_sub(1)?;
    let v = kin[o as usize].velocity;
    let e = H::E[i];
    let x = (e[0] as f64 * v[0] + e[1] as f64 * v[1] + e[2] as f64 * v[2]) / H::CS2;
    (x != 0.0).then(|| (1.0 + x) / (1.0 - x))
}

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    pub fn new(setup: &Setup) -> Self {
        let dims = setup.dims;
        let n = dims.count();
        let map = SolidMap::new(setup);
        let mut s = Engine {
            dims,
            p: setup.params.clone(),
            c: Coeffs::new(&setup.params),
            lg: Lattice::new(setup.params.lattice_g),
            faces: Lattice::new(LatticeKind::D3Q7),
            flags: setup.flags.clone(),
            owner: setup.owner.clone(),
            kin: setup.grains.clone(),
            next_kin: None,
            boundary: map.boundary(),
            ghosts: None,
            load_cache: None,
            map,
            planes: Vec::new(),
            g: Vec::new(),
            g2: vec![T::default(); dims.nz * kernel::block(G::Q, dims.nx, dims.ny)],
            h: Vec::new(),
            h2: vec![T::Pop::default(); dims.nz * kernel::block(H::Q, dims.nx, dims.ny)],
            phi: (0..n).map(|k| if setup.flags[k] == FLUID { T::of(setup.phi[k]) } else { T::default() }).collect(),
            books: WaterBooks::default(),
            step: 0,
            snapshot: None,
            _lattices: std::marker::PhantomData,
        };
        s.planes = (0..dims.nz).into_par_iter().map(|z| s.build_plane(z)).collect();
        // The incoming populations at the setup's equilibrium, stored where the first
        // step pulls them from.
        let (lg, lh) = (Lattice::new(setup.params.lattice_g), Lattice::new(setup.params.lattice_h));
        let s0g = |k: usize, i: usize| T::of(lg.w[i] * setup.pstar[k] + lg.gamma(i, setup.velocity[k]) - lg.w[i]);
        let s0h = |k: usize, i: usize| T::pop(T::of(setup.phi[k] * lh.gamma(i, setup.velocity[k])));
        s.g = s.unstream_all::<T, G>(&s0g, &|v, p, i, src| v - T::of(s.wall_g(p, i, src)));
        s.h = s.unstream_all::<T::Pop, H>(&s0h, &|v, _, i, src| s.ratio_h(i, src).map_or(v, |r| T::pop_scale(v, T::of(1.0 / r))));
        s.refresh_ghosts();
        s.update_phi();
        s
    }

    /// After any change of the stored populations outside the collision.
    fn refresh_ghosts(&mut self) {
        kernel::refresh_ghosts(&mut self.g, self.dims.nx);
        kernel::refresh_ghosts(&mut self.h, self.dims.nx);
    }

    fn plane_len(&self) -> usize {
        self.dims.nx * self.dims.ny
    }

    /// Slot of direction i of node n in a G (`q` = G::Q) or H array.
    #[inline]
    fn slot(&self, q: usize, i: usize, n: usize) -> usize {
        let p = self.plane_len();
        n / p * kernel::block(q, self.dims.nx, self.dims.ny) + kernel::local(q, i, n % p, self.dims.nx)
    }

    fn is_fluid(&self, n: usize) -> bool {
        self.flags[n] == FLUID
    }

    /// The moving wall's term of the g bounce-back at fluid node n along -e_i into solid
    /// `src`: 2 w_i (e_i . u_w) / cs2 (Ladd 1994), u_w the surface velocity of its grain at
    /// the link's midpoint; zero for walls, masks and grains at rest.
    fn wall_g(&self, n: usize, i: usize, src: usize) -> f64 {
        self.wall_g_at(self.dims.coords(n), i, src)
    }

    /// `wall_g` of the fluid node at coordinates `c`.
    fn wall_g_at(&self, c: [usize; 3], i: usize, src: usize) -> f64 {
        wall_g::<G>(self.dims, &self.owner, &self.kin, c, i, src)
    }

    fn ratio_h(&self, i: usize, src: usize) -> Option<f64> {
        ratio_h::<H>(&self.owner, &self.kin, i, src)
    }

    /// The incoming g_i at fluid node n.
    fn pull_g(&self, n: usize, i: usize) -> T {
        let src = self.dims.neighbour(n, neg(G::E[i]));
        if self.is_fluid(src) {
            self.g[self.slot(G::Q, i, src)]
        } else {
            self.g[self.slot(G::Q, G::OPP[i], n)] + T::of(self.wall_g(n, i, src))
        }
    }

    /// The incoming h_i at fluid node n.
    fn pull_h(&self, n: usize, i: usize) -> T::Pop {
        let src = self.dims.neighbour(n, neg(H::E[i]));
        if self.is_fluid(src) {
            self.h[self.slot(H::Q, i, src)]
        } else {
            let v = self.h[self.slot(H::Q, H::OPP[i], n)];
            self.ratio_h(i, src).map_or(v, |r| T::pop_scale(v, T::of(r)))
        }
    }

    /// `pull_h` of the fluid node at coordinates `c`, its slots found without divisions.
    fn pull_h_at(&self, c: [usize; 3], i: usize) -> T::Pop {
        let (d, e) = (self.dims, H::E[i]);
        let wrap = |c: usize, e: i32, len: usize| match c as isize - e as isize {
            s if s < 0 => (s + len as isize) as usize,
            s if s as usize >= len => s as usize - len,
            s => s as usize,
        };
        let s = [wrap(c[0], e[0], d.nx), wrap(c[1], e[1], d.ny), wrap(c[2], e[2], d.nz)];
        let src = d.index(s[0], s[1], s[2]);
        let slot = |i: usize, c: [usize; 3]| c[2] * kernel::block(H::Q, d.nx, d.ny) + kernel::local_at(H::Q, i, c[0], c[1], d.nx);
        if self.is_fluid(src) {
            self.h[slot(i, s)]
        } else {
            let v = self.h[slot(H::OPP[i], c)];
            self.ratio_h(i, src).map_or(v, |r| T::pop_scale(v, T::of(r)))
        }
    }

    /// Store incoming g_i = v of fluid node n where the next pull finds it.
    fn push_g(&mut self, n: usize, i: usize, v: T) {
        let src = self.dims.neighbour(n, neg(G::E[i]));
        if self.is_fluid(src) {
            let k = self.slot(G::Q, i, src);
            self.g[k] = v;
        } else {
            let k = self.slot(G::Q, G::OPP[i], n);
            self.g[k] = v - T::of(self.wall_g(n, i, src));
        }
    }

    fn push_h(&mut self, n: usize, i: usize, v: T::Pop) {
        let src = self.dims.neighbour(n, neg(H::E[i]));
        if self.is_fluid(src) {
            let k = self.slot(H::Q, i, src);
            self.h[k] = v;
        } else {
            let k = self.slot(H::Q, H::OPP[i], n);
            self.h[k] = self.ratio_h(i, src).map_or(v, |r| T::pop_scale(v, T::of(1.0 / r)));
        }
    }

    /// Which (node, direction) pulls the stored slot (direction j of fluid node p): the
    /// downstream neighbour if fluid, else p itself, bouncing back along opp(j).
    fn reader(&self, e: [i32; 3], opp: usize, j: usize, p: usize) -> (usize, usize, bool) {
        let t = self.dims.neighbour(p, e);
        if self.is_fluid(t) {
            (t, j, false)
        } else {
            (p, opp, true)
        }
    }

    /// A whole array of lattice S holding incoming populations `s(node, direction)`, with
    /// `unbounce(value, fluid node, direction, solid)` undoing the bounce-back terms where a
    /// population arrives from a solid (the setup).
    fn unstream_all<X: Copy + Default + Send + Sync, S: Stencil>(
        &self,
        s: &(dyn Fn(usize, usize) -> X + Sync),
        unbounce: &(dyn Fn(X, usize, usize, usize) -> X + Sync),
    ) -> Vec<X> {
        let (plane, nx, ny) = (self.plane_len(), self.dims.nx, self.dims.ny);
        let mut out = vec![X::default(); self.dims.nz * kernel::block(S::Q, nx, ny)];
        out.par_chunks_mut(kernel::block(S::Q, nx, ny)).enumerate().for_each(|(z, chunk)| {
            for j in 0..S::Q {
                for r in 0..plane {
                    let p = z * plane + r;
                    if !self.is_fluid(p) {
                        continue;
                    }
                    let (t, i, bounced) = self.reader(S::E[j], S::OPP[j], j, p);
                    let v = s(t, i);
                    chunk[kernel::local(S::Q, j, r, nx)] = if bounced { unbounce(v, p, i, self.dims.neighbour(p, S::E[j])) } else { v };
                }
            }
        });
        out
    }

    /// Spans and links of plane z from the current flags, owners and kinematics.
    fn build_plane(&self, z: usize) -> Plane<T> {
        let (nx, ny) = (self.dims.nx, self.dims.ny);
        let mut pl = Plane::default();
        for y in 0..ny {
            let mut x = 0;
            while x < nx {
                let n0 = self.dims.index(x, y, z);
                if !self.is_fluid(n0) {
                    x += 1;
                    continue;
                }
                // Up to CHUNK nodes from this fluid node on, across solid gaps of at most
                // MERGE_GAP nodes (computed and discarded: cheaper than the scalar tails of
                // short spans), ending on a fluid node.
                let mut len = 1;
                let mut gap = 0;
                while x + len + gap < nx && len + gap < CHUNK {
                    if self.is_fluid(n0 + len + gap) {
                        len += gap + 1;
                        gap = 0;
                    } else if gap < MERGE_GAP {
                        gap += 1;
                    } else {
                        break;
                    }
                }
                let (gl0, hl0) = (pl.glinks.len() as u32, pl.hlinks.len() as u32);
                for n in (n0..n0 + len).filter(|&n| self.is_fluid(n)) {
                    let r = (n - z * nx * ny) as u32;
                    for i in 1..G::Q {
                        let src = self.dims.neighbour(n, neg(G::E[i]));
                        if !self.is_fluid(src) {
                            let (from, to) = (kernel::local(G::Q, G::OPP[i], r as usize, nx) as u32, (i * CHUNK + n - n0) as u32);
                            pl.glinks.push(Link { r, i: i as u8, src: from, dst: to, scaled: false, add: T::of(self.wall_g(n, i, src)) });
                        }
                    }
                    for i in 1..H::Q {
                        let src = self.dims.neighbour(n, neg(H::E[i]));
                        if !self.is_fluid(src) {
                            let ratio = self.ratio_h(i, src);
                            let (from, to) = (kernel::local(H::Q, H::OPP[i], r as usize, nx) as u32, (i * CHUNK + n - n0) as u32);
                            pl.hlinks.push(Link {
                                r,
                                i: i as u8,
                                src: from,
                                dst: to,
                                scaled: ratio.is_some(),
                                add: T::of(ratio.unwrap_or(1.0)),
                            });
                        }
                    }
                }
                let mask = |l: &[Link<T>]| l.iter().fold(0u32, |m, l| m | 1 << l.i);
                pl.spans.push(Span {
                    r0: (n0 - z * nx * ny) as u32,
                    len: len as u32,
                    gmask: mask(&pl.glinks[gl0 as usize..]),
                    hmask: mask(&pl.hlinks[hl0 as usize..]),
                    gl: [gl0, pl.glinks.len() as u32],
                    hl: [hl0, pl.hlinks.len() as u32],
                });
                x += len;
            }
        }
        pl
    }

    /// phi at the fluid nodes `nodes` from their incoming h, with the phase pass's
    /// arithmetic (`kernel::phi_sum`: the rest population, then the pairs' sums), so that
    /// they hold what a whole pass would give them.
    fn phase_at(&mut self, nodes: &[usize]) {
        let this = &*self;
        let values: Vec<T> = nodes
            .par_iter()
            .map(|&n| {
                let c = this.dims.coords(n);
                let mut sum = this.pull_h_at(c, 0);
                for i in (1..H::Q).step_by(2) {
                    sum = T::pop_add(sum, T::pop_add(this.pull_h_at(c, i), this.pull_h_at(c, i + 1)));
                }
                T::unpop(sum)
            })
            .collect();
        for (&n, v) in nodes.iter().zip(values) {
            self.phi[n] = v;
        }
    }

    /// phi from the incoming h at fluid nodes, then ghost phi in boundary solids.
    fn update_phi(&mut self) {
        let (nx, ny, nz) = (self.dims.nx, self.dims.ny, self.dims.nz);
        let plane = nx * ny;
        let ctx = Ctx { nx, ny, nz, g: &[], h: &self.h, phi: &[], flags: &self.flags, c: &self.c };
        let planes = &self.planes;
        self.phi.par_chunks_mut(plane).enumerate().for_each_init(Scratch::<T>::default, |sc, (z, phip)| {
            let pl = &planes[z];
            for sp in &pl.spans {
                kernel::phase::<T, H>(&ctx, z, sp, &pl.hlinks, sc, phip);
            }
        });
        self.update_wetting();
    }

    /// Ghost phi in the boundary solids from the current phi (planned first if the plans
    /// were dropped).
    fn update_wetting(&mut self) {
        if self.ghosts.is_none() {
            let this = &*self;
            let plans = this.boundary.par_iter().map(|&s| this.ghost_plan(s as usize)).collect();
            self.ghosts = Some(plans);
        }
        let plans = self.ghosts.as_deref().unwrap_or_default();
        let phi = &self.phi;
        let values: Vec<T> = plans.par_iter().map(|g| T::of(wetting::eval(g, phi))).collect();
        for (&s, v) in self.boundary.iter().zip(values) {
            self.phi[s as usize] = v;
        }
    }

    /// The wetting plan of boundary solid s for the current map and centres.
    fn ghost_plan(&self, s: usize) -> wetting::Ghost {
        let grain = self.map.owner[s].checked_sub(1).map(|g| &self.map.grains[g as usize]);
        wetting::plan(s, self.dims, &self.flags, &self.p, &self.faces, &self.lg, grain)
    }

    /// Plan again, in place, the wetting ghosts of the boundary solids of the grains whose
    /// centre is no longer the one in `before` (the map unchanged otherwise).
    fn replan_moved(&mut self, before: &[[f64; 3]]) {
        let moved: Vec<bool> = self.map.grains.iter().zip(before).map(|(g, &c)| g.centre != c).collect();
        let Some(mut plans) = self.ghosts.take().filter(|_| moved.len() == self.map.grains.len()) else { return };
        if moved.contains(&true) {
            let this = &*self;
            plans.par_iter_mut().zip(&this.boundary).for_each(|(plan, &s)| {
                if this.map.owner[s as usize].checked_sub(1).is_some_and(|g| moved[g as usize]) {
                    *plan = this.ghost_plan(s as usize);
                }
            });
        }
        self.ghosts = Some(plans);
    }

    /// One time step: collision and streaming, then phi and the wetting ghosts.
    fn step_once(&mut self) {
        let (nx, ny, nz) = (self.dims.nx, self.dims.ny, self.dims.nz);
        let ctx = Ctx { nx, ny, nz, g: &self.g, h: &self.h, phi: &self.phi, flags: &self.flags, c: &self.c };
        let planes = &self.planes;
        self.g2
            .par_chunks_mut(kernel::block(G::Q, nx, ny))
            .zip(self.h2.par_chunks_mut(kernel::block(H::Q, nx, ny)))
            .enumerate()
            .for_each_init(Scratch::<T>::default, |sc, (z, (bg, bh))| {
                let pl = &planes[z];
                for sp in &pl.spans {
                    collide::collide::<T, G, H>(&ctx, z, sp, &pl.glinks, &pl.hlinks, sc, Out::Post { g: &mut *bg, h: &mut *bh });
                }
            });
        std::mem::swap(&mut self.g, &mut self.g2);
        std::mem::swap(&mut self.h, &mut self.h2);
        self.step += 1;
        self.take_next_kinematics();
        self.update_phi();
    }

    fn state_name() -> String {
        format!("cpu-{}", T::NAME)
    }
}

impl<T: Real, G: Stencil, H: Stencil> Solver for Engine<T, G, H> {
    fn advance(&mut self, n: u64) -> anyhow::Result<()> {
        for _ in 0..n {
            self.step_once();
        }
        Ok(())
    }

    fn step_count(&self) -> u64 {
        self.step
    }

    fn fields(&mut self) -> anyhow::Result<Fields> {
        Ok(self.read_fields())
    }

    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        Ok(self.reduce())
    }

    fn backend(&self) -> String {
        if T::NAME == "f64" {
            "cpu-f64 reference".to_string()
        } else {
            format!("cpu {} ({} threads)", T::NAME, rayon::current_num_threads())
        }
    }

    fn save_snapshot(&mut self) -> anyhow::Result<()> {
        self.settle_kinematics();
        self.snapshot = Some(Box::new(Snapshot { g: self.g.clone(), h: self.h.clone(), phi: self.phi.clone(), step: self.step }));
        Ok(())
    }

    fn restore_snapshot(&mut self) -> anyhow::Result<bool> {
        if self.snapshot.is_some() {
            self.settle_kinematics();
        }
        match &self.snapshot {
            Some(s) => {
                self.g.clone_from(&s.g);
                self.h.clone_from(&s.h);
                self.phi.clone_from(&s.phi);
                self.step = s.step;
                Ok(true)
            }
            None => Ok(false),
        }
    }

    fn grains(&self) -> &[Sphere] {
        &self.map.grains
    }

    fn set_grains(&mut self, grains: &[Sphere]) -> anyhow::Result<()> {
        self.move_grains(grains)
    }

    fn grain_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>> {
        Ok(self.loads())
    }

    fn shift_interface(&mut self, dxi: f64) -> anyhow::Result<f64> {
        self.shift(dxi)
    }

    fn save_state(&mut self) -> anyhow::Result<SolverState> {
        // A checkpoint's links are rebuilt from its kinematics: pending ones go in first.
        self.settle_kinematics();
        let (mut hb, mut gb) = (Vec::new(), Vec::new());
        T::pop_bytes(&self.h, &mut hb);
        T::bytes(&self.g, &mut gb);
        Ok(SolverState {
            backend: Self::state_name(),
            step: self.step,
            books: self.books,
            buffers: vec![hb, gb],
            grains: self.map.grains.clone(),
            painted: self.map.painted().to_vec(),
            pending: Vec::new(),
        })
    }

    fn load_state(&mut self, s: SolverState) -> anyhow::Result<()> {
        let sizes = [T::POP_BYTES * self.h.len(), T::BYTES * self.g.len()];
        crate::solver::resume_common(&s, &Self::state_name(), &sizes, &mut self.map)?;
        self.h = s.buffers[0].chunks_exact(T::POP_BYTES).map(T::pop_from).collect();
        self.g = s.buffers[1].chunks_exact(T::BYTES).map(T::from_bytes).collect();
        self.books = s.books;
        self.step = s.step;
        // The stored bounce-back terms are those of the checkpoint's kinematics.
        self.kin = self.map.grains.clone();
        self.next_kin = None;
        self.ghosts = None;
        self.load_cache = None;
        self.planes = (0..self.dims.nz).into_par_iter().map(|z| self.build_plane(z)).collect();
        self.refresh_ghosts();
        self.update_phi();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::stencil::{Q19, Q7};
    use super::*;
    use crate::particles::{paint, Sphere};

    /// The wetting plans kept across moves are those a fresh plan of the current map and
    /// centres gives: after moves under the repaint tolerance (only the moved grain's probes
    /// planned again, in place) and after a repaint (all planned again). Reference: the
    /// plan of every boundary solid computed anew from the engine's state.
    #[test]
    fn kept_wetting_plans_follow_the_moved_grains() {
        let mut s = crate::bench::drop_setup(24, LatticeKind::D3Q19, LatticeKind::D3Q7);
        let mut a = Sphere::new([8.3, 9.1, 12.2], 4.0, 0);
        let b = Sphere::new([16.4, 15.2, 11.7], 3.5, 0);
        paint(&mut s, &[a, b]);
        let mut e = Engine::<f64, Q19, Q7>::new(&s);
        let fresh = |e: &Engine<f64, Q19, Q7>| e.boundary.iter().map(|&s| e.ghost_plan(s as usize)).collect::<Vec<_>>();
        let mut changed = 0;
        // 0.02 lu per move: repaints (tolerance 0.05 lu) at every third move or so.
        for k in 0..8 {
            a.centre[0] += 0.02;
            a.centre[1] -= 0.013;
            let before = e.ghosts.clone();
            e.set_grains(&[a, b]).expect("move");
            e.advance(1).expect("step");
            let kept = e.ghosts.clone().expect("planned by the step");
            let want = fresh(&e);
            let differ = kept.iter().zip(&want).filter(|(a, b)| a != b).count();
            assert!(kept.len() == want.len() && differ == 0, "move {k}: {differ} of {} kept plans differ from fresh ones", want.len());
            changed += usize::from(before.as_ref() != Some(&kept));
        }
        assert_eq!(changed, 8, "each move changes the moved grain's probes");
    }

    /// After a move without a repaint phi is kept (the new kinematics wait for the next
    /// collision): it must equal, bit for bit, what a whole phase pass gives. Reference: the
    /// pass itself (`update_phi`), in f64 and in f32 (fixed-point h).
    #[test]
    fn phi_after_a_move_equals_a_whole_phase_pass() {
        fn check<T: Real>() {
            let mut s = crate::bench::drop_setup(24, LatticeKind::D3Q19, LatticeKind::D3Q7);
            let mut a = Sphere::new([8.3, 9.1, 12.2], 4.0, 0);
            a.velocity = [0.01, -0.004, 0.002];
            paint(&mut s, &[a]);
            let mut e = Engine::<T, Q19, Q7>::new(&s);
            e.advance(5).expect("steps");
            for k in 0..4 {
                a.velocity = [0.01 + 0.003 * k as f64, -0.004, 0.002 * k as f64];
                a.centre[0] += 0.01;
                e.set_grains(&[a]).expect("move");
                let rescaled = e.planes.iter().flat_map(|p| &p.hlinks).filter(|l| l.scaled).count();
                assert!(rescaled > 0, "{}: the moving grain scales its bounced h", T::NAME);
                let kept = e.phi.clone();
                e.update_phi();
                let differ = kept.iter().zip(&e.phi).filter(|(a, b)| a.f64().to_bits() != b.f64().to_bits()).count();
                assert_eq!(differ, 0, "{} move {k}: {differ} nodes' phi differ from a whole pass", T::NAME);
                e.advance(2).expect("steps");
            }
        }
        check::<f64>();
        check::<f32>();
    }

    /// New kinematics under the repaint tolerance wait for the pulls after the next
    /// collision (remap.rs, `defer_kinematics`); rebasing the stored values at once, as a
    /// checkpoint does (`settle_kinematics`), must give the same loads right after each move
    /// and the same flow after the steps. Reference: the rebase path, f64, to 1e-10 of the
    /// scales; taking the new terms one collision early differs by the velocity change's
    /// bounce-back term (about 1e-4 of the velocity scale here).
    #[test]
    fn deferred_kinematics_equal_a_rebase_of_the_stored_values() {
        let mut s = crate::bench::drop_setup(24, LatticeKind::D3Q19, LatticeKind::D3Q7);
        let mut a = Sphere::new([8.3, 9.1, 12.2], 4.0, 0);
        a.velocity = [0.01, -0.004, 0.002];
        a.omega = [0.0, 0.001, -0.002];
        paint(&mut s, &[a]);
        let mut deferred = Engine::<f64, Q19, Q7>::new(&s);
        let mut rebased = Engine::<f64, Q19, Q7>::new(&s);
        for e in [&mut deferred, &mut rebased] {
            e.advance(5).expect("steps");
        }
        for k in 0..4 {
            a.velocity = [0.01 + 0.004 * k as f64, -0.004, 0.003 * k as f64];
            a.omega = [0.001 * k as f64, 0.001, -0.002];
            a.centre[0] += 0.01;
            deferred.set_grains(&[a]).expect("move");
            rebased.set_grains(&[a]).expect("move");
            assert!(deferred.next_kin.is_some(), "move {k}: the new kinematics wait for the next collision");
            rebased.settle_kinematics();
            let (la, lb) = (deferred.loads(), rebased.loads());
            let scale = 2.0 * std::f64::consts::PI * s.params.sigma * a.radius;
            for (x, y) in [(la[0].force, lb[0].force), (la[0].force_fluid, lb[0].force_fluid), (la[0].torque, lb[0].torque)] {
                let d = (0..3).map(|c| (x[c] - y[c]).abs()).fold(0.0, f64::max);
                assert!(d < 1e-10 * scale, "move {k}: loads {x:?} against the rebase's {y:?}");
            }
            for e in [&mut deferred, &mut rebased] {
                e.advance(2).expect("steps");
            }
        }
        let (fa, fb) = (deferred.read_fields(), rebased.read_fields());
        let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = |x: &[f64], y: &[f64]| x.iter().zip(y).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let (ua, ub): (Vec<f64>, Vec<f64>) =
            (fa.velocity.iter().flatten().copied().collect(), fb.velocity.iter().flatten().copied().collect());
        let (du, dp, dphi) = (diff(&ua, &ub) / max(&ub), diff(&fa.pressure, &fb.pressure) / max(&fb.pressure), diff(&fa.phi, &fb.phi));
        println!("deferred against rebased: |du|/u {du:.1e}, |dp|/p {dp:.1e}, |dphi| {dphi:.1e}");
        assert!(
            du < 1e-10 && dp < 1e-10 && dphi < 1e-10,
            "the deferred kinematics changed the flow: |du|/u {du}, |dp|/p {dp}, |dphi| {dphi}"
        );
    }
}
