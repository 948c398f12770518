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
        for i in 1..G::Q {
            let ph = self.phi[self.dims.neighbour(f, G::E[i])].f64();
            grad += lattice_vector(G::E[i]) * (G::W[i] * ph / G::CS2);
        }
        grad
    }

    /// The words of particles::loads::GrainLoad::from_words for grain `h`.
    fn load_words(&self, h: usize) -> [f64; LOAD_WORDS] {
        let p = &self.p;
        let sp = &self.map.grains[h];
        let centre = Vector3::from(sp.centre);
        let (beta, kappa, gamma) = (p.beta(), p.kappa(), p.sigma);
        let mut w = [0.0; LOAD_WORDS];
        for &s in &self.map.segments[h] {
            let s = s as usize;
            for i in 1..G::Q {
                let f = self.dims.neighbour(s, neg(G::E[i]));
                if !self.is_fluid(f) {
                    continue;
                }
                let e = lattice_vector(G::E[i]);
                // The link's midpoint, relative to the centre (periodic images).
                let c = self.dims.coords(f);
                let x = Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64) + 0.5 * e;
                let r = Vector3::from(min_image(self.dims, x.into(), centre.into()));
                let uw = Vector3::from(sp.surface_velocity(r.into()));
                let gin = self.pull_g(f, G::OPP[i]).f64();
                let gout = gin + 2.0 * G::W[i] * e.dot(&uw) / G::CS2;
                let phi = self.phi[f].f64();
                let rho = p.density(phi);
                let da = e * (-2.0 * G::W[i] / G::CS2);
                let grad = self.grad_phi(f);
                let gn = grad.norm();
                let nh = if gn > 1e-9 { grad / gn } else { Vector3::zeros() };
                let fk = beta * phi * phi * (1.0 - phi) * (1.0 - phi) + 0.5 * kappa * gn * gn;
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
        }
        w
    }
}

fn lattice_vector(e: [i32; 3]) -> Vector3<f64> {
    Vector3::new(e[0] as f64, e[1] as f64, e[2] as f64)
}
