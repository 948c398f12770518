//! The derived lattice numbers a user needs to judge a scene: printed by `check` and
//! `info --scene`, stored in summary.json.

use super::geometry::Geometry;
use super::schema::SceneFile;
use crate::lattice::Lattice;
use crate::physics::params::LatticeParams;
use crate::units::Units;
use serde::Serialize;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct LatticeNumbers {
    pub dims: [usize; 3],
    pub nodes: u64,
    pub fluid_nodes: u64,
    pub dx_m: f64,
    pub dt_s: f64,
    pub tau_water: f64,
    pub tau_air: f64,
    pub tau_phi: f64,
    /// rho_water / rho_air (or the inverse, whichever is >= 1).
    pub density_ratio: f64,
    pub rho_air_lu: f64,
    pub sigma_lu: f64,
    pub interface_width_lu: f64,
    pub mobility_lu: f64,
    /// Lattice sound speed in SI (dx / dt / sqrt 3): Mach numbers are relative to it.
    pub sound_speed_m_s: f64,
    /// Capillary velocity gamma / mu_water in lattice units: flows driven by surface tension
    /// reach a fraction of it, so it should stay well below the sound speed 0.577.
    pub capillary_velocity_lu: f64,
    pub accel_lu: [f64; 3],
    pub force_density_lu: [f64; 3],
    pub steps: u64,
    pub end_time_s: f64,
    pub history_every_steps: u64,
    pub vtk_every_steps: u64,
    pub check_every_steps: u64,
    pub estimate_bytes_f32: u64,
    /// Grains in the scene, and how many of them move.
    pub grains: usize,
    pub moving_grains: usize,
}

impl LatticeNumbers {
    pub fn derive(f: &SceneFile, units: &Units, p: &LatticeParams, geo: &Geometry, tau_phi: f64, density_ratio: f64) -> Self {
        let dt = units.dt_s;
        // Round to the nearest step: a time given in seconds rarely divides dt exactly.
        let steps_of = |t: f64| (t / dt).round().max(1.0) as u64;
        let steps = f.output.steps.unwrap_or_else(|| f.output.end_time_s.map(steps_of).unwrap_or(1));
        let check = f.guards.check_every_steps;
        let history = f.output.every_steps.or(f.output.every_s.map(steps_of)).unwrap_or(check);
        let nodes = geo.node_count() as u64;
        let q = Lattice::new(p.lattice_g).q() + Lattice::new(p.lattice_h).q() + 2;
        let nu_w = (p.tau_l - 0.5) / 3.0;
        LatticeNumbers {
            dims: geo.dims,
            nodes,
            fluid_nodes: geo.fluid_nodes.iter().map(|&n| n as u64).product(),
            dx_m: units.dx_m,
            dt_s: dt,
            tau_water: p.tau_l,
            tau_air: p.tau_g,
            tau_phi,
            density_ratio,
            rho_air_lu: p.rho_g,
            sigma_lu: p.sigma,
            interface_width_lu: p.width,
            mobility_lu: p.mobility,
            sound_speed_m_s: units.velocity_m_s(1.0 / 3f64.sqrt()),
            capillary_velocity_lu: p.sigma / (p.rho_l * nu_w),
            accel_lu: p.accel,
            force_density_lu: p.force_density,
            steps,
            end_time_s: steps as f64 * dt,
            history_every_steps: history,
            vtk_every_steps: f.output.vtk_every_steps,
            check_every_steps: check,
            estimate_bytes_f32: 4 * q as u64 * nodes,
            // Filled in by Scene once the grains are read.
            grains: 0,
            moving_grains: 0,
        }
    }
}

impl std::fmt::Display for LatticeNumbers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [nx, ny, nz] = self.dims;
        writeln!(f, "grid            {nx} x {ny} x {nz} = {} nodes ({} fluid)", self.nodes, self.fluid_nodes)?;
        writeln!(f, "dx              {:.4e} m", self.dx_m)?;
        writeln!(f, "dt              {:.4e} s", self.dt_s)?;
        writeln!(f, "tau water/air   {:.4} / {:.4}   (allowed (0.5, 10])", self.tau_water, self.tau_air)?;
        writeln!(f, "tau phi         {:.4}   (mobility {} lu)", self.tau_phi, self.mobility_lu)?;
        writeln!(f, "density ratio   {:.1}   (rho_air {:.4e} lu)", self.density_ratio, self.rho_air_lu)?;
        writeln!(f, "sigma           {:.4e} lu   (stable below 0.1; 1e-3..1e-2 safe)", self.sigma_lu)?;
        writeln!(f, "interface W     {} lu", self.interface_width_lu)?;
        writeln!(f, "sound speed     {:.4e} m/s   (capillary velocity {:.3e} lu)", self.sound_speed_m_s, self.capillary_velocity_lu)?;
        let [ax, ay, az] = self.accel_lu;
        let [fx, fy, fz] = self.force_density_lu;
        writeln!(f, "body accel      [{ax:.3e}, {ay:.3e}, {az:.3e}] lu   force density [{fx:.3e}, {fy:.3e}, {fz:.3e}] lu")?;
        writeln!(f, "steps           {} ({:.4e} s)", self.steps, self.end_time_s)?;
        writeln!(
            f,
            "cadence         history every {} steps, vtk every {} steps, guards every {} steps",
            self.history_every_steps, self.vtk_every_steps, self.check_every_steps
        )?;
        if self.grains > 0 {
            writeln!(f, "grains          {} ({} moving)", self.grains, self.moving_grains)?;
        }
        write!(f, "memory (f32)    {:.3} GiB", self.estimate_bytes_f32 as f64 / (1u64 << 30) as f64)
    }
}
