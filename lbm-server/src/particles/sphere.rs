//! One grain's geometry and rigid-body motion, in lattice units: the value every part of the
//! solver passes around (a leaf module: grid::Setup holds these without depending on the
//! rest of particles/).

/// A grain: a sphere in lattice units (node coordinates, lu/step, rad/step) with the
/// material (contact angle) of its surface and its rigid-body motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sphere {
    pub centre: [f64; 3],
    pub radius: f64,
    pub material: u32,
    /// Translational velocity (lu/step).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity (rad/step).
    #[serde(default)]
    pub omega: [f64; 3],
}

impl Sphere {
    /// A grain at rest.
    pub fn new(centre: [f64; 3], radius: f64, material: u32) -> Self {
        Sphere { centre, radius, material, velocity: [0.0; 3], omega: [0.0; 3] }
    }

    /// Velocity of the grain's surface at offset r from its centre: v + omega x r.
    pub fn surface_velocity(&self, r: [f64; 3]) -> [f64; 3] {
        use nalgebra::Vector3;
        (Vector3::from(self.velocity) + Vector3::from(self.omega).cross(&Vector3::from(r))).into()
    }

    pub fn is_moving(&self) -> bool {
        self.velocity.iter().chain(self.omega.iter()).any(|&c| c != 0.0)
    }
}
