//! Validation: layered two-phase Poiseuille flow, viscosity ratio 10.
//!
//! Setup: a channel of 1 x 1 x (H + 2) nodes, periodic in x and y, solid layers at z = 0
//! and z = H + 1 (so the no-slip walls lie at z = 0.5 and z = H + 0.5, half-way bounce-back),
//! 90-degree walls. Water (phi = 1) fills the lower half, air the upper half, both at rest;
//! a uniform force density G drives the flow in x. Density ratio 1 (rho = 1 in both phases:
//! the test isolates the viscous coupling across the interface), dynamic viscosity ratio
//! mu_water / mu_air = 10 through tau_water = 3.5 and tau_air = 0.8 (nu = 1 and 0.1), H = 128,
//! G = 5e-7 (u_max ~ 3.5e-3). With rho = 1 the blends LinearTau and LinearDynamic coincide.
//!
//! Reference: the steady solution of mu_k u'' = -G in each layer with no slip at both walls
//! and continuity of u and of the shear stress mu du/dz at the interface (e.g. Bird, Stewart
//! & Lightfoot, Transport Phenomena, problem 2B.7; used for this model by Fakhari et al.,
//! PRE 96, 053301, 2017, sec. IV), with the interface at the measured phi = 1/2 position.
//!
//! Tolerance: L2 relative error sum (u - u_a)^2 / sum u_a^2 at most 2 % for the blend the
//! suite uses (TRT collision, which places the half-way wall exactly for any tau). The
//! diffuse interface (W = 4 against H = 128) smears the viscosity jump over a few nodes, an
//! O(W/H) effect that the blend controls; all three blends are printed and written to CSV,
//! and each must stay below 10 % so that a regression in any one shows up.

mod common;
use common::*;
use lbm_server::grid::{profile, Dims, Setup};
use lbm_server::physics::params::{Collision, LatticeParams, ViscosityBlend};

const H: usize = 128;
const G: f64 = 5.0e-7;
const TAU_WATER: f64 = 3.5;
const TAU_AIR: f64 = 0.8;

struct Outcome {
    l2: f64,
    z_interface: f64,
    steps: u64,
    /// (z, u measured, u analytic) at each fluid node.
    profile: Vec<[f64; 3]>,
}

fn poiseuille_params(blend: ViscosityBlend, collision: Collision) -> LatticeParams {
    let mut p = params(1.0);
    p.tau_l = TAU_WATER;
    p.tau_g = TAU_AIR;
    p.blend = blend;
    p.collision = collision;
    p.force_density = [G, 0.0, 0.0];
    p.contact_angles = vec![std::f64::consts::FRAC_PI_2];
    p
}

/// Analytic two-layer profile: walls at za < zb, interface at zi, lower layer mu1, upper mu2.
fn analytic(z: f64, za: f64, zb: f64, zi: f64, mu1: f64, mu2: f64, g: f64) -> f64 {
    // u1 = -g/(2 mu1) (z - za)^2 + a1 (z - za);  u2 = -g/(2 mu2) (z - zb)^2 + a2 (z - zb);
    // continuity of u and mu u' at zi fixes a1 and a2.
    let (d1, d2, h) = (zi - za, zi - zb, zb - za);
    let a1 = (g * d1 * d1 / (2.0 * mu1) - g * d2 * d2 / (2.0 * mu2) - g * h * d2 / mu2) / (d1 - d2 * mu1 / mu2);
    let a2 = (mu1 * a1 - g * h) / mu2;
    if z <= zi {
        -g / (2.0 * mu1) * (z - za).powi(2) + a1 * (z - za)
    } else {
        -g / (2.0 * mu2) * (z - zb).powi(2) + a2 * (z - zb)
    }
}

fn run(blend: ViscosityBlend, collision: Collision) -> Outcome {
    let p = poiseuille_params(blend, collision);
    let nz = H + 2;
    let dims = Dims::new(1, 1, nz);
    let z_mid = 0.5 + H as f64 / 2.0;
    let phi: Vec<f64> = (0..nz).map(|z| profile(z_mid - z as f64, p.width)).collect();
    let mut setup = Setup::new(dims, p.clone(), phi);
    solid_layer(&mut setup, 0, 0);
    solid_layer(&mut setup, nz - 1, 0);
    let mut s = solver(&setup);

    let mu = |tau: f64| (tau - 0.5) * CS2; // rho = 1 in both phases
    let (mu1, mu2) = (mu(p.tau_l), mu(p.tau_g));
    let (za, zb) = (0.5, H as f64 + 0.5);
    let chunk = 2000;
    let mut prev: Vec<f64> = vec![0.0; nz];
    let mut steps = 0;
    loop {
        s.advance(chunk).expect("advance");
        steps += chunk;
        let f = s.fields().expect("fields");
        let u: Vec<f64> = (0..nz).map(|z| f.velocity[z][0]).collect();
        let umax = u.iter().cloned().fold(0.0, f64::max);
        let change = u.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / umax;
        prev = u;
        // Converged when the profile changes by less than 1e-5 of its maximum per chunk.
        if change < 1e-5 || steps >= 100_000 {
            let x = crossings(&line_z(&f, 0, 0)[1..nz - 1], 0.5);
            assert_eq!(x.len(), 1, "one interface expected, phi = 1/2 crossings at {x:?}");
            let zi = x[0] + 1.0;
            let mut prof = Vec::new();
            let (mut num, mut den) = (0.0, 0.0);
            for z in 1..nz - 1 {
                let ua = analytic(z as f64, za, zb, zi, mu1, mu2, G);
                num += (prev[z] - ua).powi(2);
                den += ua * ua;
                prof.push([z as f64, prev[z], ua]);
            }
            println!("  {blend:?}/{collision:?}: {steps} steps (change {change:.1e}), interface z = {zi:.3}, u_max = {umax:.4e}");
            return Outcome { l2: (num / den).sqrt(), z_interface: zi, steps, profile: prof };
        }
    }
}

#[test]
fn layered_poiseuille_viscosity_ratio_10() {
    let _t = Timer::start("layered_poiseuille_viscosity_ratio_10");
    let mut rows = Vec::new();
    let mut chosen = f64::NAN;
    for (code, blend) in [ViscosityBlend::LinearTau, ViscosityBlend::InverseTau, ViscosityBlend::LinearDynamic].into_iter().enumerate() {
        // BGK only for the chosen blend: it differs from TRT by the wall slip alone.
        let collisions: &[Collision] =
            if blend == ViscosityBlend::InverseTau { &[Collision::Trt, Collision::Bgk] } else { &[Collision::Trt] };
        for &collision in collisions {
            let o = run(blend, collision);
            println!(
                "poiseuille blend={blend:?} collision={collision:?}: L2 error {:.3} % (interface at z = {:.3}, {} steps)",
                100.0 * o.l2,
                o.z_interface,
                o.steps
            );
            let cc = if collision == Collision::Trt { 1.0 } else { 0.0 };
            for r in &o.profile {
                rows.push(vec![code as f64, cc, r[0], r[1], r[2]]);
            }
            assert!(o.l2 < 0.10, "{blend:?}/{collision:?}: L2 error {:.2} % above 10 %", 100.0 * o.l2);
            if blend == ViscosityBlend::InverseTau && collision == Collision::Trt {
                chosen = o.l2;
            }
        }
    }
    write_csv("poiseuille_profiles.csv", "blend,trt,z,u,u_analytic", &rows);
    assert!(chosen < 0.02, "InverseTau/TRT: L2 error {:.2} % above 2 %", 100.0 * chosen);
}
