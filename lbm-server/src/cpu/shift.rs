//! The interface shift of evaporation and condensation (paper eqs. 8-9, physics::shift) on
//! the stored populations; shift.wgsl is the GPU's twin.

use super::kernel;
use super::real::Real;
use super::stencil::Stencil;
use super::Engine;
use crate::grid::FLUID;
use rayon::prelude::*;

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    /// Shift the interface by `dxi` lu along its normal (Solver::shift_interface).
    pub(super) fn shift(&mut self, dxi: f64) -> anyhow::Result<f64> {
        crate::physics::shift::check(dxi, self.p.width)?;
        let n = self.dims.count();
        let plane = self.plane_len();
        let this = &*self;
        // Per fluid node: the phi change (rounded to storage) to the rest population, and
        // the p* change that keeps p = p* rho cs2 (gpu/shaders/shift.wgsl says why), added
        // to every incoming g_i in proportion to its weight.
        let per: Vec<(T::Pop, T, f64)> = (0..n)
            .into_par_iter()
            .map(|k| {
                if !this.is_fluid(k) {
                    return (T::Pop::default(), T::default(), 0.0);
                }
                let old = this.phi[k].f64();
                let dh = T::pop(T::of(crate::physics::shift::increment(old, dxi, this.p.width)));
                if dh == T::Pop::default() {
                    return (dh, T::default(), 0.0);
                }
                let dphi = T::unpop(dh).f64();
                let pstar: f64 = (0..G::Q).map(|i| this.pull_g(k, i).f64()).sum();
                let dp = pstar * (this.p.density(old) / this.p.density(old + dphi) - 1.0);
                (dh, T::of(dp), dphi)
            })
            .collect();
        let added: f64 = per.iter().map(|x| x.2).sum();
        let (dims, flags, nx) = (self.dims, &self.flags, self.dims.nx);
        let fluid = |m: usize| flags[m] == FLUID;
        self.g.par_chunks_mut(kernel::block(G::Q, nx, dims.ny)).enumerate().for_each(|(z, chunk)| {
            for j in 0..G::Q {
                let w = T::of(G::W[j]);
                for r in 0..plane {
                    let p = z * plane + r;
                    if !fluid(p) {
                        continue;
                    }
                    let t = dims.neighbour(p, G::E[j]);
                    let reader = if fluid(t) { t } else { p };
                    chunk[kernel::local(G::Q, j, r, nx)] += w * per[reader].1;
                }
            }
        });
        self.h.par_chunks_mut(kernel::block(H::Q, nx, dims.ny)).enumerate().for_each(|(z, chunk)| {
            for r in 0..plane {
                let p = z * plane + r;
                if fluid(p) {
                    let k = kernel::local(H::Q, 0, r, nx);
                    chunk[k] = T::pop_add(chunk[k], per[p].0);
                }
            }
        });
        self.refresh_ghosts();
        self.update_phi();
        self.books.shifted += added;
        Ok(added)
    }
}
