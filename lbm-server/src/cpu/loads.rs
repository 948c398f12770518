//! Force and torque on each grain (paper eq. 7, particles::loads), summed over the links
//! from fluid nodes into the grain's boundary solids; forces.wgsl is the GPU's twin.

use super::real::Real;
use super::stencil::Stencil;
use super::{neg, Engine};
use crate::particles::loads::LOAD_WORDS;
use crate::particles::{min_image, GrainLoad};
use nalgebra::Vector3;
use rayon::prelude::*;

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    /// The loads of every grain, in the grains' order.
    pub(super) fn loads(&self) -> Vec<GrainLoad> {
        (0..self.map.grains.len()).into_par_iter().map(|h| GrainLoad::from_words(&self.load_words(h))).collect()
    }

    /// Isotropic gradient of phi at node f (the loads' interface normal).
    fn grad_phi(&self, f: usize) -> Vector3<f64> {
        let mut grad = Vector3::zeros();
        let c = self.dims.coords(f);
        for i in 1..G::Q {
            let ph = self.phi[self.dims.neighbour_at(c, G::E[i])].f64();
            grad += lattice_vector(G::E[i]) * (G::W[i] * ph / G::CS2);
        }
        grad
    }

    /// The words of particles::loads::GrainLoad::from_words for grain `h`.
    ///
    /// The links from fluid nodes into the grain's boundary solids are taken grouped by
    /// fluid node: a node's phase field, density and gradient (18 neighbour reads) serve all
    /// of its links, about four on a sphere, instead of being read again for each. The sum is
    /// the same as forces.wgsl's link by link, in another order.
    fn load_words(&self, h: usize) -> [f64; LOAD_WORDS] {
        let p = &self.p;
        let sp = &self.map.grains[h];
        let centre = Vector3::from(sp.centre);
        let (beta, kappa, gamma) = (p.beta(), p.kappa(), p.sigma);
        // (fluid node, direction into the solid, the solid)
        let mut links: Vec<(usize, usize, usize)> = Vec::with_capacity(6 * self.map.segments[h].len());
        for &s in &self.map.segments[h] {
            let s = s as usize;
            let c = self.dims.coords(s);
            for i in 1..G::Q {
                let f = self.dims.neighbour_at(c, neg(G::E[i]));
                if self.is_fluid(f) {
                    links.push((f, i, s));
                }
            }
        }
        links.sort_unstable();
        let mut w = [0.0; LOAD_WORDS];
        let mut node = usize::MAX;
        let (mut phi, mut rho, mut fk, mut gn) = (0.0, 0.0, 0.0, 0.0);
        let (mut grad, mut nh, mut at) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for &(f, i, s) in &links {
            if f != node {
                node = f;
                phi = self.phi[f].f64();
                rho = p.density(phi);
                grad = self.grad_phi(f);
                gn = grad.norm();
                nh = if gn > 1e-9 { grad / gn } else { Vector3::zeros() };
                fk = beta * phi * phi * (1.0 - phi) * (1.0 - phi) + 0.5 * kappa * gn * gn;
                let c = self.dims.coords(f);
                at = Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64);
            }
            let e = lattice_vector(G::E[i]);
            // The link's midpoint, relative to the centre (periodic images).
            let x = at + 0.5 * e;
            let r = Vector3::from(min_image(self.dims, x.into(), centre.into()));
            let uw = Vector3::from(sp.surface_velocity(r.into()));
            // pull_g(f, OPP[i]), whose source is the solid s: the bounced-back population.
            let gin = (self.g[self.slot(G::Q, i, f)] + T::of(self.wall_g(f, G::OPP[i], s))).f64();
            let gout = gin + 2.0 * G::W[i] * e.dot(&uw) / G::CS2;
            let da = e * (-2.0 * G::W[i] / G::CS2);
            let parts = [
                rho * ((gout + gin) * e - (gout - gin) * uw),
                gamma * gn * (da - nh * nh.dot(&da)),
                fk * da - kappa * grad * grad.dot(&da),
            ];
            for (k, v) in parts.iter().enumerate() {
                let t = r.cross(v);
                for a in 0..3 {
                    w[3 * k + a] += v[a];
                    w[9 + 3 * k + a] += t[a];
                }
            }
            let ns = r / r.norm().max(1e-9);
            let area = da.dot(&ns);
            let tangential = grad - ns * grad.dot(&ns);
            w[18] += phi * area;
            w[19] += area;
            w[20] += tangential.norm() * area;
        }
        w
    }
}

fn lattice_vector(e: [i32; 3]) -> Vector3<f64> {
    Vector3::new(e[0] as f64, e[1] as f64, e[2] as f64)
}
