//! Scene files: TOML in SI units -> validated lattice numbers and a solver `Setup`.
//!
//! Loading does all checks up front and cheaply (no per-node work), so `lbm-server check`
//! and the GPU memory check can run before anything is allocated. `Scene::setup` then
//! builds the solid map and the initial phase field.

pub mod error;
pub mod geometry;
pub mod numbers;
pub mod schema;
pub mod shapes;
pub mod validate;

pub use error::SceneError;
pub use numbers::LatticeNumbers;
pub use schema::SceneFile;

use crate::grid::{Dims, Setup};
use crate::lattice::Lattice;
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
}

impl Scene {
    /// Read and validate a scene file; errors name the path.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Read { path: path.to_path_buf(), source })?;
        let text = String::from_utf8(bytes)
            .map_err(|e| SceneError::NotUtf8 { path: path.to_path_buf(), valid_up_to: e.utf8_error().valid_up_to() })?;
        let mut scene = Self::parse(&text, &path.display().to_string())?;
        scene.source = Some(path.to_path_buf());
        Ok(scene)
    }

    /// Parse and validate scene text (tests, embedded scenes).
    pub fn from_toml_str(text: &str) -> Result<Scene, SceneError> {
        Self::parse(text, "scene")
    }

    fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let file: SceneFile = toml::from_str(text).map_err(|e| SceneError::from_toml(origin, text, &e))?;
        Self::from_inputs(file)
    }

    /// Validate raw inputs and derive the lattice numbers.
    pub fn from_inputs(file: SceneFile) -> Result<Scene, SceneError> {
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
        let geometry = Geometry::new(fluid_nodes, &file.boundary, file.domain.dx_m);
        validate::node_count(geometry.dims)?;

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
        let numbers = LatticeNumbers::derive(&file, &units, &params, &geometry, tau_phi, density_ratio);
        Ok(Scene { file, source: None, units, params, geometry, numbers })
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

    /// Build the solid map and the initial fields (O(nodes)).
    pub fn setup(&self) -> Setup {
        let flags = self.geometry.flags();
        let phi = shapes::initial_phi(&self.file.water, &self.geometry, self.params.width, &flags);
        let mut s = Setup::new(self.dims(), self.params.clone(), phi);
        s.flags = flags;
        s
    }
}
