//! Moving grains on the CPU engine: new kinematics, and the repaint of grains that moved
//! (the twin of `gpu/shaders/remap.wgsl`; docs/model.md, "Repainting").
//!
//! The engine stores post-collision populations and pulls the incoming ones (mod.rs), so a
//! change of the solid map or of a wall velocity changes what a pull returns. Both are
//! written so that the incoming populations every fluid node had before the change are the
//! ones it has after, as in a layout that stores them (the oracle's and the GPU's):
//! - new velocities: the pulls before the next collision keep each link's present
//!   bounce-back term, the ones after take the new wall velocity's (`defer_kinematics`);
//!   where the links are copied or rebuilt first, the stored values are rebased to the new
//!   terms instead (`rebase`);
//! - a repaint: the incoming populations of the nodes around the changed ones are read
//!   with the old map, the repaint is applied to them (covered nodes leave the books,
//!   uncovered nodes are refilled), and they are stored back with the new map.

use super::kernel::Link;
use super::real::Real;
use super::stencil::{Stencil, QMAX};
use super::{kernel, neg, Engine};
use crate::grid::{Dims, FLUID};
use crate::particles::solid_map::REPAINT_TOLERANCE;
use crate::particles::{min_image, Remap, Sphere};
use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap, HashSet};

/// Incoming populations of one node.
struct Incoming<T: Real> {
    g: [T; QMAX],
    h: [T::Pop; QMAX],
}

/// Offsets of the 5^3 box around a node, without the node itself: the wider search of a
/// refill whose stencil neighbours are all new.
fn box_offsets() -> impl Iterator<Item = [i32; 3]> {
    (-2..=2).flat_map(|z| (-2..=2).flat_map(move |y| (-2..=2).map(move |x| [x, y, z]))).filter(|&e| e != [0, 0, 0])
}

/// Whether the grain owning a solid (owner = grain + 1) has kinematics in `new` other than
/// in `old`; walls and masks (owner 0) have none.
fn changed_owners(new: &[Sphere], old: &[Sphere]) -> impl Fn(u32) -> bool {
    let changed: Vec<bool> = new.iter().zip(old).map(|(a, b)| a != b).collect();
    move |owner| owner.checked_sub(1).is_some_and(|o| changed.get(o as usize).copied().unwrap_or(true))
}

/// The coordinates of a link's fluid node in plane z (from its row offset: one division,
/// not the four of a flat index's) and the solid it bounces from.
fn link_ends<S: Stencil, T>(dims: Dims, z: usize, l: &Link<T>) -> ([usize; 3], usize) {
    let c = [l.r as usize % dims.nx, l.r as usize / dims.nx, z];
    (c, dims.neighbour_at(c, neg(S::E[l.i as usize])))
}

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    fn incoming(&self, n: usize) -> Incoming<T> {
        let mut s = Incoming { g: [T::default(); QMAX], h: [T::Pop::default(); QMAX] };
        for i in 0..G::Q {
            s.g[i] = self.pull_g(n, i);
        }
        for i in 0..H::Q {
            s.h[i] = self.pull_h(n, i);
        }
        s
    }

    /// (phi, rho p*) of the incoming populations.
    fn phi_and_pressure(&self, s: &Incoming<T>) -> (f64, f64) {
        let phi: f64 = s.h[..H::Q].iter().map(|&v| T::unpop(v).f64()).sum();
        let ps: f64 = s.g[..G::Q].iter().map(|v| v.f64()).sum();
        (phi, ps * self.p.density(phi))
    }

    pub(super) fn move_grains(&mut self, grains: &[Sphere]) -> anyhow::Result<()> {
        let before: Vec<[f64; 3]> = self.map.grains.iter().map(|g| g.centre).collect();
        let r = self.map.update(grains, REPAINT_TOLERANCE)?;
        if r.is_empty() {
            // The wetting probes follow the new centres (those of the grains whose centre
            // moved); the populations and phi stay, the new kinematics wait for the next
            // collision.
            self.replan_moved(&before);
            if self.defer_kinematics() {
                self.update_wetting();
            }
            return Ok(());
        }
        self.ghosts = None;
        // The nodes whose incoming populations the repaint can change: the changed nodes
        // and their neighbours, read before anything moves.
        let region: Vec<usize> = self.region(&r);
        let saved: HashMap<usize, Incoming<T>> = region.iter().filter(|&&m| self.is_fluid(m)).map(|&m| (m, self.incoming(m))).collect();
        self.drop_next_kinematics();
        self.rebase();
        self.repaint(&r, &region, saved);
        self.load_cache = None;
        self.refresh_ghosts();
        self.update_phi();
        Ok(())
    }

    /// Set the solid map's kinematics for the pulls after the next collision. The pulls
    /// before it keep the links' present terms, so that each fluid node's incoming
    /// populations are what they were, as in a layout that stores them: the same as a
    /// `rebase` of the stored values, without touching them (no scattered read-modify-write
    /// of every link's slot, no change of phi to recompute). Returns whether the kinematics
    /// differ from the links' present ones.
    fn defer_kinematics(&mut self) -> bool {
        if self.kin == self.map.grains {
            self.drop_next_kinematics();
            return false;
        }
        let changed = changed_owners(&self.map.grains, &self.kin);
        let (dims, owner, kin) = (self.dims, &self.owner, &self.map.grains);
        self.planes.par_iter_mut().enumerate().for_each(|(z, pl)| {
            pl.gnext.clear();
            pl.gnext.extend(pl.glinks.iter().map(|l| {
                let (c, src) = link_ends::<G, T>(dims, z, l);
                if changed(owner[src]) {
                    T::of(super::wall_g::<G>(dims, owner, kin, c, l.i as usize, src))
                } else {
                    l.add
                }
            }));
            pl.hnext.clear();
            pl.hnext.extend(pl.hlinks.iter().map(|l| {
                let (_, src) = link_ends::<H, T>(dims, z, l);
                if changed(owner[src]) {
                    let new = super::ratio_h::<H>(owner, kin, l.i as usize, src);
                    (new.is_some(), T::of(new.unwrap_or(1.0)))
                } else {
                    (l.scaled, l.add)
                }
            }));
        });
        self.next_kin = Some(self.map.grains.clone());
        true
    }

    /// After a collision: the links take the terms of the kinematics set before it.
    pub(super) fn take_next_kinematics(&mut self) {
        let Some(next) = self.next_kin.take() else { return };
        self.planes.par_iter_mut().for_each(|pl| {
            for (l, &add) in pl.glinks.iter_mut().zip(&pl.gnext) {
                l.add = add;
            }
            for (l, &(scaled, add)) in pl.hlinks.iter_mut().zip(&pl.hnext) {
                l.scaled = scaled;
                l.add = add;
            }
            pl.gnext.clear();
            pl.hnext.clear();
        });
        self.kin = next;
    }

    fn drop_next_kinematics(&mut self) {
        if self.next_kin.take().is_some() {
            for pl in &mut self.planes {
                pl.gnext.clear();
                pl.hnext.clear();
            }
        }
    }

    /// Put kinematics that wait for the next collision into the stored values now (a
    /// `rebase`), for what copies or rebuilds the links (checkpoints, snapshots).
    pub(super) fn settle_kinematics(&mut self) {
        if self.next_kin.is_none() {
            return;
        }
        self.drop_next_kinematics();
        if let Some(nodes) = self.rebase() {
            self.refresh_ghosts();
            self.phase_at(&nodes);
            self.update_wetting();
        }
    }

    fn region(&self, r: &Remap) -> Vec<usize> {
        let mut set = BTreeSet::new();
        let changed = r.covered.iter().copied().chain(r.uncovered.iter().map(|u| u.0)).chain(r.reowned.iter().copied());
        for n in changed {
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        set.insert(self.dims.neighbour(n as usize, [dx, dy, dz]));
                    }
                }
            }
        }
        set.into_iter().collect()
    }

    /// Take the solid map's kinematics; the stored bounce-back terms of every link follow,
    /// so that each link's incoming population is what it was (to the rounding of a
    /// rescaled h). Returns None if the kinematics did not change, else the fluid nodes
    /// whose stored h was rescaled (the caller refreshes the ghost columns and their phi).
    fn rebase(&mut self) -> Option<Vec<usize>> {
        if self.kin == self.map.grains {
            return None;
        }
        // Links into grains whose kinematics did not change keep their terms.
        let changed = changed_owners(&self.map.grains, &self.kin);
        self.kin = self.map.grains.clone();
        let (dims, owner, kin) = (self.dims, &self.owner, &self.kin);
        let nx = dims.nx;
        let (gq, hq) = (kernel::block(G::Q, nx, dims.ny), kernel::block(H::Q, nx, dims.ny));
        let plane = nx * dims.ny;
        let rescaled = self.planes.par_iter_mut().zip(self.g.par_chunks_mut(gq)).zip(self.h.par_chunks_mut(hq)).enumerate().map(
            |(z, ((pl, g), h))| {
                let mut nodes = Vec::new();
                for l in pl.glinks.iter_mut() {
                    let (c, src) = link_ends::<G, T>(dims, z, l);
                    if !changed(owner[src]) {
                        continue;
                    }
                    let new = T::of(super::wall_g::<G>(dims, owner, kin, c, l.i as usize, src));
                    g[kernel::local_at(G::Q, G::OPP[l.i as usize], c[0], c[1], nx)] += l.add - new;
                    l.add = new;
                }
                for l in pl.hlinks.iter_mut() {
                    let (c, src) = link_ends::<H, T>(dims, z, l);
                    if !changed(owner[src]) {
                        continue;
                    }
                    let new = super::ratio_h::<H>(owner, kin, l.i as usize, src);
                    let old = if l.scaled { l.add.f64() } else { 1.0 };
                    let new_ratio = new.unwrap_or(1.0);
                    if old != new_ratio {
                        let k = kernel::local_at(H::Q, H::OPP[l.i as usize], c[0], c[1], nx);
                        h[k] = T::pop_scale(h[k], T::of(old / new_ratio));
                        // A node's links are consecutive.
                        if nodes.last() != Some(&(z * plane + l.r as usize)) {
                            nodes.push(z * plane + l.r as usize);
                        }
                    }
                    l.scaled = new.is_some();
                    l.add = T::of(new_ratio);
                }
                nodes
            },
        );
        Some(rescaled.flatten_iter().collect())
    }

    /// Apply a repaint (the caller then refreshes the ghosts and phi): covered nodes leave the books, uncovered nodes are refilled at
    /// equilibrium with the mean phi and pressure of their fluid neighbours (those not
    /// uncovered themselves; failing those, of the old fluid in the 5^3 box) and the
    /// velocity of the grain surface that left them.
    fn repaint(&mut self, r: &Remap, region: &[usize], mut saved: HashMap<usize, Incoming<T>>) {
        for &n in &r.covered {
            if let Some(s) = saved.remove(&(n as usize)) {
                self.books.covered += s.h[..H::Q].iter().map(|&v| T::unpop(v).f64()).sum::<f64>();
            }
        }
        let fresh: HashSet<u32> = r.uncovered.iter().map(|&(n, _)| n).collect();
        // phi and rho p* of an old fluid node (None if solid now or uncovered by this repaint).
        let old = |m: usize| -> Option<(f64, f64)> {
            if self.map.flags[m] != FLUID || fresh.contains(&(m as u32)) {
                return None;
            }
            Some(match saved.get(&m) {
                Some(s) => self.phi_and_pressure(s),
                None => self.phi_and_pressure(&self.incoming(m)),
            })
        };
        let mut fills = Vec::new();
        for &(n, grain) in &r.uncovered {
            let n = n as usize;
            let (mut phi, mut p, mut w) = (0.0, 0.0, 0.0);
            for i in 1..G::Q {
                if let Some((ph, pr)) = old(self.dims.neighbour(n, G::E[i])) {
                    phi += G::W[i] * ph;
                    p += G::W[i] * pr;
                    w += G::W[i];
                }
            }
            if w == 0.0 {
                // A pocket this repaint opened whose stencil neighbours are all new too.
                // Left at phi = 0 and p = 0 beside wetted solids, such nodes reached 1e13
                // lu/step in one step (docs/validation.md section 6.6).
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
        // The new map: covered nodes hold nothing, uncovered nodes their equilibrium.
        let changed = r.covered.iter().copied().chain(r.uncovered.iter().map(|u| u.0)).chain(r.reowned.iter().copied());
        for n in changed {
            let n = n as usize;
            self.flags[n] = self.map.flags[n];
            self.owner[n] = self.map.owner[n];
        }
        let plane = self.plane_len();
        for &n in &r.covered {
            let n = n as usize;
            for i in 0..G::Q {
                let k = self.slot(G::Q, i, n);
                self.g[k] = T::default();
            }
            for i in 0..H::Q {
                let k = self.slot(H::Q, i, n);
                self.h[k] = T::Pop::default();
            }
        }
        let (lg, lh) = (crate::lattice::Lattice::new(self.p.lattice_g), crate::lattice::Lattice::new(self.p.lattice_h));
        for (n, phi, pstar, u) in fills {
            self.books.uncovered += phi;
            let mut s = Incoming { g: [T::default(); QMAX], h: [T::Pop::default(); QMAX] };
            for i in 0..H::Q {
                s.h[i] = T::pop(T::of(phi * lh.gamma(i, u)));
            }
            for i in 0..G::Q {
                s.g[i] = T::of(lg.w[i] * pstar + lg.gamma(i, u) - lg.w[i]);
            }
            saved.insert(n, s);
        }
        for &m in region {
            if !self.is_fluid(m) {
                continue;
            }
            let s = saved.get(&m).expect("every fluid node of the region was read or refilled");
            let (g, h) = (s.g, s.h);
            for (i, &v) in g.iter().enumerate().take(G::Q) {
                self.push_g(m, i, v);
            }
            for (i, &v) in h.iter().enumerate().take(H::Q) {
                self.push_h(m, i, v);
            }
        }
        let zs: BTreeSet<usize> = region.iter().map(|&m| m / plane).collect();
        let rebuilt: Vec<(usize, super::Plane<T>)> = zs.into_par_iter().map(|z| (z, self.build_plane(z))).collect();
        for (z, pl) in rebuilt {
            self.planes[z] = pl;
        }
        self.boundary = self.map.boundary();
    }
}
