//! The DEM's hello turned into a scene: version, layout, units and frame checks, then its
//! grains as `[[grains]]` of the scene TOML, validated as a scene file is.

use crate::scene::schema::{Grain, SceneFile};
use crate::scene::Scene;
use protocol::handshake::{Hello, UNITS_SI};

/// What the server refuses, in words for the DEM user.
pub type Refusal = String;

/// The scene of a hello: its TOML with the DEM's grains as `[[grains]]`, validated like a
/// scene file (every error names the key or the grain). The scene itself must not list
/// grains, and needs no `output.steps` (the DEM owns time).
pub fn scene_of(hello: &Hello) -> Result<Scene, Refusal> {
    if hello.protocol_version != protocol::PROTOCOL_VERSION {
        return Err(format!(
            "protocol version mismatch: the client speaks version {}, this server version {}",
            hello.protocol_version,
            protocol::PROTOCOL_VERSION
        ));
    }
    if let Some(m) = hello.layout.mismatch() {
        return Err(format!("wire layout mismatch: {m}"));
    }
    if hello.units != UNITS_SI {
        return Err(format!("units {:?} are not spoken here; the protocol is {UNITS_SI:?}", hello.units));
    }
    if let Some(a) = (0..3).find(|&a| !hello.origin_m[a].is_finite()) {
        return Err(format!("origin_m[{a}] = {} is not finite", hello.origin_m[a]));
    }
    if !hello.start_time_s.is_finite() {
        return Err(format!("start_time_s = {} is not finite", hello.start_time_s));
    }
    let mut file: SceneFile = toml::from_str(&hello.scene_toml).map_err(|e| format!("scene: {e}"))?;
    if !file.grains.is_empty() || file.grains_csv.is_some() {
        return Err("scene: the grains of a coupled run come from the DEM; remove [[grains]] and grains_csv from the scene".into());
    }
    if file.output.steps.is_none() && file.output.end_time_s.is_none() {
        // The DEM decides how long the run is; validation wants a length.
        file.output.steps = Some(1);
    }
    let mut seen = std::collections::HashSet::new();
    for (i, g) in hello.grains.iter().enumerate() {
        if !seen.insert(g.id) {
            return Err(format!("grain {i} (id {}): the id appears twice in the handshake", g.id));
        }
        file.grains.push(Grain {
            centre_m: std::array::from_fn(|a| g.position_m[a] - hello.origin_m[a]),
            radius_m: g.radius_m,
            material: g.material,
            // The motion is the DEM's, not prescribed: validate the placement only.
            velocity_m_s: [0.0; 3],
            angular_velocity_rad_s: [0.0; 3],
        });
    }
    let base = hello.scene_dir.as_deref().map(std::path::Path::new);
    // Errors name grains[i]: the handshake index, stated in docs/protocol.md.
    Scene::from_inputs_in(file, base).map_err(|e| format!("scene: {e}"))
}
