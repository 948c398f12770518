//! Model parameters in lattice units (dx = dt = 1, water density = 1).
//!
//! The scene holds the physical inputs; `scene::Scene::lattice_params` derives this struct
//! once, and both solvers (CPU oracle, GPU) read only this. Derived coefficients (beta,
//! kappa, relaxation rates) are methods so there is one source of truth.

use crate::lattice::LatticeKind;
use serde::{Deserialize, Serialize};

/// Collision operator of the hydrodynamic distribution g.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Collision {
    /// Single relaxation time.
    Bgk,
    /// Two relaxation times: symmetric part with tau (viscosity), antisymmetric part with the
    /// rate that makes the "magic" product (tau+ - 1/2)(tau- - 1/2) = 3/16, which puts
    /// bounce-back walls exactly half-way for any viscosity and damps odd-moment noise.
    Trt,
}

/// How the relaxation time varies across the interface.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViscosityBlend {
    /// tau = tau_g + phi (tau_l - tau_g) (Fakhari et al. 2017 default).
    LinearTau,
    /// 1/tau linear in phi: sharper change across the interface, closer to a harmonic mean
    /// of viscosities, which is what a layered shear flow needs.
    InverseTau,
    /// Dynamic viscosity mu = rho nu linear in phi.
    LinearDynamic,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct LatticeParams {
    pub lattice_g: LatticeKind,
    pub lattice_h: LatticeKind,
    pub collision: Collision,
    pub blend: ViscosityBlend,
    /// Densities (water = 1 by the choice of density unit).
    pub rho_l: f64,
    pub rho_g: f64,
    /// Relaxation times of g in the bulk phases (nu = cs2 (tau - 1/2)).
    pub tau_l: f64,
    pub tau_g: f64,
    /// Mobility M of the Allen-Cahn equation.
    pub mobility: f64,
    /// Interface width W.
    pub width: f64,
    /// Surface tension gamma.
    pub sigma: f64,
    /// Body acceleration (force per unit mass), e.g. gravity.
    pub accel: [f64; 3],
    /// Body force per unit volume acting on both phases alike (e.g. a driving pressure gradient).
    pub force_density: [f64; 3],
    /// Contact angle (radians, measured in the water) of each solid material; flag = material + 1.
    pub contact_angles: Vec<f64>,
}

impl LatticeParams {
    /// Contact angle (radians) of solid material `mat`; 90 deg (neutral) for a material
    /// without one.
    pub fn contact_angle(&self, mat: usize) -> f64 {
        self.contact_angles.get(mat).copied().unwrap_or(std::f64::consts::FRAC_PI_2)
    }

    /// The starting point that tests, benchmarks and examples vary from: D3Q19
    /// hydrodynamics and a D3Q7 phase field, BGK, tau 0.8 in both phases, density ratio
    /// 1000, W = 4, M = 0.05, gamma = 0.01, no body forces and no wetting solids. Scenes
    /// (scene::Scene) derive theirs from SI inputs instead.
    pub fn reference() -> Self {
        LatticeParams {
            lattice_g: LatticeKind::D3Q19,
            lattice_h: LatticeKind::D3Q7,
            collision: Collision::Bgk,
            blend: ViscosityBlend::LinearTau,
            rho_l: 1.0,
            rho_g: 0.001,
            tau_l: 0.8,
            tau_g: 0.8,
            mobility: 0.05,
            width: 4.0,
            sigma: 0.01,
            accel: [0.0; 3],
            force_density: [0.0; 3],
            contact_angles: vec![],
        }
    }

    /// beta = 12 gamma / W (paper eq. 6).
    pub fn beta(&self) -> f64 {
        12.0 * self.sigma / self.width
    }
    /// kappa = 3/2 gamma W (paper eq. 6).
    pub fn kappa(&self) -> f64 {
        1.5 * self.sigma * self.width
    }
    /// tau_phi from M = cs2_h (tau_phi - 1/2).
    pub fn tau_phi(&self) -> f64 {
        0.5 + self.mobility / crate::lattice::Lattice::new(self.lattice_h).cs2
    }
    pub fn density(&self, phi: f64) -> f64 {
        self.rho_g + phi * (self.rho_l - self.rho_g)
    }
    /// Local relaxation time for the chosen blend; phi is clamped to [0, 1] so overshoots
    /// in the interface cannot produce tau <= 1/2.
    pub fn tau(&self, phi: f64) -> f64 {
        let p = phi.clamp(0.0, 1.0);
        match self.blend {
            ViscosityBlend::LinearTau => self.tau_g + p * (self.tau_l - self.tau_g),
            ViscosityBlend::InverseTau => 1.0 / (1.0 / self.tau_g + p * (1.0 / self.tau_l - 1.0 / self.tau_g)),
            ViscosityBlend::LinearDynamic => {
                let nu_l = (self.tau_l - 0.5) / 3.0;
                let nu_g = (self.tau_g - 0.5) / 3.0;
                let rho = self.density(p);
                let mu = self.rho_g * nu_g + p * (self.rho_l * nu_l - self.rho_g * nu_g);
                0.5 + 3.0 * mu / rho
            }
        }
    }
    /// Blend code shared with the WGSL kernels.
    pub fn blend_code(&self) -> u32 {
        match self.blend {
            ViscosityBlend::LinearTau => 0,
            ViscosityBlend::InverseTau => 1,
            ViscosityBlend::LinearDynamic => 2,
        }
    }
}

/// Phase-field populations of the f32 engines (GPU, native CPU) are stored as i32 fixed
/// point, value = raw / 2^30 (range +-2, resolution 9.3e-10). Streaming moves integers and
/// the collision gives the rest population the integer remainder, so sum(phi) is conserved
/// bit for bit; f32 storage drifted by 3e-6 in 10,000 steps from rounding alone.
pub const H_SCALE: f64 = (1u64 << 30) as f64;

/// Largest |h| the fixed point stores (the range is +-2).
pub const H_CLAMP: f64 = 1.9;

/// TRT antisymmetric relaxation time for the magic parameter 3/16.
pub fn trt_tau_minus(tau_plus: f64) -> f64 {
    0.5 + (3.0 / 16.0) / (tau_plus - 0.5)
}

/// Ghost phase field in a solid node from the wetting condition
/// n_w . grad phi = -(4/W) cos(theta) phi_w (1 - phi_w) (Fakhari et al. 2018), discretised at
/// the wall point half-way between the fluid point f and the solid node s, `dist` lu apart:
/// phi_s - phi_f = a dist phi_m (1 - phi_m), phi_m = (phi_s + phi_f)/2, a = (4/W) cos(theta).
/// Solving the quadratic for phi_m keeps the scheme second order at the wall. (The exact
/// logistic integration of the same condition along the normal was tried: on the flat-wall
/// caps it measured 27.7 / 46.6 / 90.1 / 135.8 deg for 25 / 45 / 90 / 135, against
/// 26.9 / 45.9 / 90.1 / 136.8 for this form; we keep this one for the small angles of soils.)
pub fn wetting_ghost(phi_f: f64, a: f64, dist: f64) -> f64 {
    let a = a * dist;
    if a.abs() < 1e-12 {
        return phi_f;
    }
    let b = 2.0 - a;
    let disc = (b * b + 8.0 * a * phi_f).max(0.0);
    let phi_m = (-b + disc.sqrt()) / (2.0 * a);
    2.0 * phi_m - phi_f
}

/// Ghost phase field from the same wetting condition integrated exactly along the normal:
/// d phi / d xi = a phi (1 - phi) is a logistic curve, so logit(phi_s) = logit(phi_f) + a dist,
/// written without logarithms: phi_s = phi_f e / (1 - phi_f + phi_f e), e = exp(a dist).
/// Grains use it: their probe distance reaches 2.4 lu for boundary solids deep inside the
/// staircase, where a dist exceeds 2 for strongly wetting grains (theta < 40 deg at W = 4)
/// and the quadratic midpoint form above takes a spurious root (a ghost of 0.18 next to pure
/// air at theta = 25 deg: it condensed water on dry grains and blew up at density ratio 1000).
/// This form stays in [0, 1] and keeps pure air and pure water as they are for any distance.
pub fn wetting_ghost_logistic(phi_f: f64, a: f64, dist: f64) -> f64 {
    let phi = phi_f.clamp(0.0, 1.0);
    let e = (a * dist).exp();
    phi * e / (1.0 - phi + phi * e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logistic_ghost_keeps_bulk_phases_and_matches_the_midpoint_form_at_short_range() {
        // Reference: the bulk phases solve the condition exactly (phi (1 - phi) = 0), and for
        // a dist small both forms agree to O((a dist)^3).
        let a = 4.0 / 4.0 * 25f64.to_radians().cos();
        for dist in [0.5, 1.0, 2.4] {
            assert_eq!(wetting_ghost_logistic(0.0, a, dist), 0.0);
            assert!((wetting_ghost_logistic(1.0, a, dist) - 1.0).abs() < 1e-15);
        }
        assert!(wetting_ghost(0.0, a, 2.4) > 0.1, "the midpoint form's spurious root this replaces");
        for phi in [0.1, 0.5, 0.9] {
            let (l, q) = (wetting_ghost_logistic(phi, a, 0.2), wetting_ghost(phi, a, 0.2));
            assert!((l - q).abs() < 2e-4, "phi {phi}: {l} vs {q}");
        }
    }

    #[test]
    fn ghost_reproduces_equilibrium_profile() {
        // On the equilibrium profile phi(xi) = 1/2 + 1/2 tanh(2 xi / W), a wall with
        // theta = 0 must continue the profile one node further: dphi/dxi = (4/W) phi (1-phi).
        // The half-way (midpoint) discretisation has a local error O(1/W^3): about 1e-2 at
        // W = 4, and at least 6x smaller when W doubles.
        let worst = |w: f64| {
            let prof = |x: f64| 0.5 + 0.5 * (2.0 * x / w).tanh();
            (0..100)
                .map(|i| -5.0 + 0.1 * i as f64)
                .map(|x| (wetting_ghost(prof(x), 4.0 / w, 1.0) - prof(x + 1.0)).abs())
                .fold(0.0, f64::max)
        };
        let (e4, e8) = (worst(4.0), worst(8.0));
        assert!(e4 < 0.012, "W=4: {e4}");
        assert!(e8 < e4 / 6.0, "W=8: {e8} vs W=4: {e4}");
        // Distance enters as a longer step: two half steps of the profile equal one step of 2.
        let w = 4.0;
        let prof = |x: f64| 0.5 + 0.5 * (2.0 * x / w).tanh();
        assert!((wetting_ghost(prof(0.3), 4.0 / w, 0.5) - prof(0.8)).abs() < 2e-3);
        assert_eq!(wetting_ghost(0.3, 0.0, 1.0), 0.3);
    }

    #[test]
    fn tau_blends_hit_the_bulk_values() {
        let mut p = LatticeParams { tau_g: 0.6, mobility: 0.02, ..LatticeParams::reference() };
        for b in [ViscosityBlend::LinearTau, ViscosityBlend::InverseTau, ViscosityBlend::LinearDynamic] {
            p.blend = b;
            assert!((p.tau(1.0) - 0.8).abs() < 1e-12, "{b:?}");
            assert!((p.tau(0.0) - 0.6).abs() < 1e-12, "{b:?}");
            assert!(p.tau(0.5) > 0.5);
        }
    }
}
