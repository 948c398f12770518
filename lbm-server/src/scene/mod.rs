//! Scene files: TOML in SI units -> validated lattice numbers and a solver `Setup`.
//!
//! Loading does all checks up front and cheaply (no per-node work), so `lbm-server check`
//! and the GPU memory check can run before anything is allocated. `Scene::setup` then
//! builds the solid map and the initial phase field.

pub mod error;
pub mod fingerprint;
pub mod geometry;
pub mod grains;
pub mod numbers;
pub mod schema;
pub mod shapes;
pub mod stability;
pub mod validate;

pub use error::SceneError;
pub use numbers::LatticeNumbers;
pub use schema::SceneFile;

use crate::grid::{Dims, Setup};
use crate::lattice::Lattice;
use crate::particles::Sphere;
use crate::physics::params::LatticeParams;
use crate::units::Units;
use geometry::Geometry;
use std::path::{Path, PathBuf};

/// A validated scene: the raw inputs and everything derived from them.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The inputs as written (echoed in summary.json).
    pub file: SceneFile,
    /// Where it was read from, if from a file.
    pub source: Option<PathBuf>,
    pub units: Units,
    pub params: LatticeParams,
    pub geometry: Geometry,
    pub numbers: LatticeNumbers,
    /// The grains at step 0 in lattice units (node coordinates, lu/step, rad/step; lattice
    /// materials), in id order: `[[grains]]`, then the rows of `grains_csv`.
    pub grains: Vec<Sphere>,
    /// The same grains as given (SI), with the place each was given.
    pub grain_inputs: Vec<grains::GrainInput>,
}

impl Scene {
    /// Read and validate a scene file; errors name the path.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Read { path: path.to_path_buf(), source })?;
        let text = String::from_utf8(bytes)
            .map_err(|e| SceneError::NotUtf8 { path: path.to_path_buf(), valid_up_to: e.utf8_error().valid_up_to() })?;
        let mut scene = Self::parse(&text, &path.display().to_string(), path.parent())?;
        scene.source = Some(path.to_path_buf());
        Ok(scene)
    }

    /// Parse and validate scene text (tests, embedded scenes); a relative `grains_csv` is
    /// taken from the working folder.
    pub fn from_toml_str(text: &str) -> Result<Scene, SceneError> {
        Self::parse(text, "scene", None)
    }

    fn parse(text: &str, origin: &str, base_dir: Option<&Path>) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| SceneError::from_toml(origin, text, &e))?;
        Self::from_inputs_in(file, base_dir)
    }

    /// Validate raw inputs and derive the lattice numbers (a relative `grains_csv` is taken
    /// from the working folder).
    pub fn from_inputs(file: SceneFile) -> Result<Scene, SceneError> {
        Self::from_inputs_in(file, None)
    }

    /// `from_inputs` with a relative `grains_csv` taken from `base_dir` (the scene file's
    /// folder).
    pub fn from_inputs_in(file: SceneFile, base_dir: Option<&Path>) -> Result<Scene, SceneError> {
        let fluid_nodes = validate::fluid_nodes(&file)?;
        validate::boundary(&file)?;
        let density_ratio = validate::fluids(&file)?;
        let tau_phi = validate::numerics(&file)?;
        let (dt_s, tau_water, tau_air) = validate::time_step(&file)?;
        let units = Units::new(file.domain.dx_m, dt_s, file.fluid.water.density_kg_m3);
        let sigma_lu = units.surface_tension_lu(file.fluid.surface_tension_n_m);
        validate::surface_tension_lu(sigma_lu)?;
        validate::output_and_guards(&file)?;
        validate::shapes(&file)?;
        let mut geometry = Geometry::new(fluid_nodes, &file.boundary, file.domain.dx_m);
        validate::node_count(geometry.dims)?;
        // Grain materials follow the wall faces.
        let wall_materials = geometry.contact_angles.len();
        grains::materials(&file, wall_materials)?;
        geometry.contact_angles.extend(file.materials.iter().map(|m| m.contact_angle_deg.to_radians()));

        let n = &file.numerics;
        let bf = &file.body_force;
        let params = LatticeParams {
            lattice_g: n.lattice_g,
            lattice_h: n.lattice_h,
            collision: n.collision,
            blend: n.viscosity_blend,
            rho_l: 1.0,
            rho_g: file.fluid.air.density_kg_m3 / file.fluid.water.density_kg_m3,
            tau_l: tau_water,
            tau_g: tau_air,
            mobility: n.mobility_lu,
            width: n.interface_width_lu,
            sigma: sigma_lu,
            accel: bf.acceleration_m_s2.map(|a| units.acceleration_lu(a)),
            force_density: bf.force_density_n_m3.map(|f| units.force_density_lu(f)),
            contact_angles: geometry.contact_angles.clone(),
        };
        let mut numbers = LatticeNumbers::derive(&file, &units, &params, &geometry, tau_phi, density_ratio);
        let grain_inputs = grains::collect(&file, base_dir)?;
        stability::surface_tension(&params)?;
        stability::body_forces(&params, &geometry, &units, numbers.steps, file.guards.max_mach, !grain_inputs.is_empty())?;
        grains::validate(&grain_inputs, &file, &geometry, &units, numbers.steps)?;
        let grains = grains::to_lattice(&grain_inputs, &geometry, &units, wall_materials);
        numbers.grains = grains.len();
        numbers.moving_grains = grains.iter().filter(|g| g.is_moving()).count();
        Ok(Scene { file, source: None, units, params, geometry, numbers, grains, grain_inputs })
    }

    /// Whether any grain has a prescribed motion (the run then updates them every step).
    pub fn grains_move(&self) -> bool {
        self.grains.iter().any(|g| g.is_moving())
    }

    /// The grains at `step` of their prescribed motion (lattice units, see `grains::at_step`).
    pub fn grains_at(&self, step: u64) -> Vec<Sphere> {
        grains::at_step(&self.grains, &self.geometry, step)
    }

    pub fn dims(&self) -> Dims {
        self.geometry.grid_dims()
    }

    /// Grid nodes, walls included.
    pub fn node_count(&self) -> usize {
        self.geometry.node_count()
    }

    /// Device memory for an f32 solver with one copy of each distribution:
    /// 4 bytes x (qg + qh + 2) per node (populations, phi and flags).
    pub fn estimate_bytes(&self) -> u64 {
        let q = Lattice::new(self.params.lattice_g).q() + Lattice::new(self.params.lattice_h).q() + 2;
        4 * q as u64 * self.node_count() as u64
    }

    pub fn steps(&self) -> u64 {
        self.numbers.steps
    }

    /// Put the grains where a saved solver state painted them (`SolverState::painted`): a
    /// resumed solver must be built on the staircase its state was written with.
    pub fn place_grains_at(&mut self, centres: &[[f64; 3]]) {
        for (g, c) in self.grains.iter_mut().zip(centres) {
            g.centre = *c;
        }
    }

    /// Build the solid map (walls, then grains) and the initial fields (O(nodes)); the
    /// phase field is 0 inside grains and walls.
    pub fn setup(&self) -> Setup {
        let mut s = Setup::new(self.dims(), self.params.clone(), Vec::new());
        s.flags = self.geometry.flags();
        if !self.grains.is_empty() {
            crate::particles::paint(&mut s, &self.grains);
        }
        s.phi = shapes::initial_phi(&self.file.water, &self.geometry, self.params.width, &s.flags);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"
[domain]
size_m = [8e-6, 6e-6, 4e-6]
dx_m = 1e-6
[fluid]
surface_tension_n_m = 0.05
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-5
[fluid.air]
density_kg_m3 = 50.0
kinematic_viscosity_m2_s = 2e-5
[boundary]
y_min = { wall = { contact_angle_deg = 30 } }
y_max = { wall = {} }
[body_force]
acceleration_m_s2 = [0, 0, -10]
force_density_n_m3 = [1e6, 0, 0]
[[water]]
shape = "slab"
axis = "z"
min_m = 0.0
max_m = 2e-6
kind = "drop"
[[water]]
shape = "sphere"
centre_m = [4e-6, 3e-6, 1e-6]
radius_m = 1e-6
kind = "bubble"
[output]
end_time_s = 1e-6
every_s = 2.5e-7
"#;

    #[test]
    fn derived_lattice_numbers() {
        let s = Scene::from_toml_str(SCENE).expect("scene");
        let (dx, nu) = (1e-6, 1e-5);
        // Default tau_water 0.8: dt = 0.1 dx^2 / nu.
        let dt = 0.1 * dx * dx / nu;
        assert!((s.units.dt_s - dt).abs() < 1e-12 * dt);
        assert!((s.params.tau_l - 0.8).abs() < 1e-12);
        assert!((s.params.tau_g - (0.5 + 3.0 * 2e-5 * dt / (dx * dx))).abs() < 1e-12);
        assert!((s.params.rho_g - 0.05).abs() < 1e-15);
        assert!((s.params.sigma - 0.05 * dt * dt / (1000.0 * dx * dx * dx)).abs() < 1e-15);
        assert!((s.params.accel[2] + 10.0 * dt * dt / dx).abs() < 1e-18);
        assert!((s.params.force_density[0] - 1e6 * dt * dt / (1000.0 * dx)).abs() < 1e-18);
        // Default contact angle 90 deg for `wall = {}`.
        assert_eq!(s.params.contact_angles.len(), 2);
        assert!((s.params.contact_angles[0] - 30f64.to_radians()).abs() < 1e-15);
        assert!((s.params.contact_angles[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(s.numbers.dims, [8, 8, 4]);
        assert_eq!(s.numbers.fluid_nodes, 8 * 6 * 4);
        assert_eq!(s.steps(), 100);
        assert_eq!(s.numbers.history_every_steps, 25);
        assert!(s.numbers.density_ratio == 20.0);
    }

    #[test]
    fn setup_has_walls_and_shapes() {
        let s = Scene::from_toml_str(SCENE).expect("scene");
        let setup = s.setup();
        let d = setup.dims;
        assert_eq!(setup.flags[d.index(3, 0, 0)], 1);
        assert_eq!(setup.flags[d.index(3, 7, 0)], 2);
        assert_eq!(setup.fluid_count(), 8 * 6 * 4);
        // Slab of water for z in [0, 2] um: node z = 0 (0.5 um) is water, z = 3 (3.5 um) air.
        assert!(setup.phi[d.index(0, 3, 0)] > 0.5);
        assert!(setup.phi[d.index(0, 3, 3)] < 0.5);
        // The bubble carves air at its centre (node centre 4.5, 3.5 - 1 wall, 0.5 um: inside).
        assert!(setup.phi[d.index(4, 3, 0)] < 0.5);
        assert!(setup.phi.iter().all(|p| (0.0..=1.0).contains(p)));
    }
}
