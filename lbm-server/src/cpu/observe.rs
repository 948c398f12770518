//! The state seen from outside: the macroscopic fields of every node and the reductions
//! behind the diagnostics, from the same collide kernel in its macroscopic-only mode
//! (observe.wgsl is the GPU's twin).

use super::collide::{self, Out};
use super::kernel::{Ctx, Scratch};
use super::real::Real;
use super::stencil::Stencil;
use super::Engine;
use crate::solver::{Diagnostics, Fields, Reducer};
use rayon::prelude::*;

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    /// Macroscopic values of every fluid node of plane z: f(plane-local node, phi, p, u).
    fn macros_plane(&self, z: usize, sc: &mut Scratch<T>, f: &mut dyn FnMut(usize, T, T, [T; 3])) {
        let ctx = Ctx {
            nx: self.dims.nx,
            ny: self.dims.ny,
            nz: self.dims.nz,
            g: &self.g,
            h: &self.h,
            phi: &self.phi,
            flags: &self.flags,
            c: &self.c,
        };
        let pl = &self.planes[z];
        for sp in &pl.spans {
            collide::collide::<T, G, H>(&ctx, z, sp, &pl.glinks, &pl.hlinks, sc, Out::Macro(&mut *f));
        }
    }

    /// The macroscopic fields of the current state.
    pub(super) fn read_fields(&self) -> Fields {
        let plane = self.plane_len();
        let mut f = Fields::zeroed(self.dims, self.flags.clone());
        let this = self;
        f.phi.par_chunks_mut(plane).zip(f.pressure.par_chunks_mut(plane)).zip(f.velocity.par_chunks_mut(plane)).enumerate().for_each_init(
            Scratch::<T>::default,
            |sc, (z, ((ph, pr), ve))| {
                this.macros_plane(z, sc, &mut |r, phi, p, u| {
                    ph[r] = phi.f64();
                    pr[r] = p.f64();
                    ve[r] = [u[0].f64(), u[1].f64(), u[2].f64()];
                });
            },
        );
        f
    }

    /// The whole-domain reductions of the current state.
    pub(super) fn reduce(&self) -> Diagnostics {
        let plane = self.plane_len();
        let this = self;
        let (rl, rg) = (this.p.rho_l, this.p.rho_g);
        let parts: Vec<Reducer> = (0..this.dims.nz)
            .into_par_iter()
            .map_init(Scratch::<T>::default, |sc, z| {
                let mut red = Reducer::new(rl, rg);
                this.macros_plane(z, sc, &mut |r, phi, p, u| {
                    red.add((z * plane + r) as u64, phi.f64(), p.f64(), [u[0].f64(), u[1].f64(), u[2].f64()]);
                });
                red
            })
            .collect();
        let mut all = Reducer::new(rl, rg);
        for p in &parts {
            all.merge(p);
        }
        all.finish(self.step).with_books(self.books)
    }
}
