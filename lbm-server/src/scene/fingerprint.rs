//! The keys of a scene that shape the fluid's state, flattened to `section.key = value`: a
//! checkpoint carries them, and a resume under a scene that differs in any of them is
//! refused by key (server::checkpoint).
//!
//! Left out, because a resume may change them without changing the state it continues:
//! `output` (cadence and length), `guards` (checks only), `water` (the initial fill, which
//! the checkpoint replaces), and the grains (a coupled session's come from the DEM's hello
//! and are checked by id; their positions move on).

use super::schema::SceneFile;
use std::collections::BTreeMap;

/// Sections of the scene file that do not shape the state being continued.
const FREE: [&str; 5] = ["output", "guards", "water", "grains", "grains_csv"];

/// `section.key` -> value (TOML notation) for every key outside `FREE`.
pub fn of(file: &SceneFile) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let value = toml::Value::try_from(file).unwrap_or_else(|e| toml::Value::String(format!("unserialisable scene: {e}")));
    if let toml::Value::Table(t) = value {
        for (k, v) in t.into_iter().filter(|(k, _)| !FREE.contains(&k.as_str())) {
            flatten(&k, &v, &mut out);
        }
    }
    out
}

fn flatten(key: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                flatten(&format!("{key}.{k}"), v, out);
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, v) in a.iter().enumerate() {
                flatten(&format!("{key}[{i}]"), v, out);
            }
        }
        other => {
            out.insert(key.to_string(), other.to_string());
        }
    }
}

/// The keys whose values differ between `was` and `now`, with both values ("absent" where a
/// side lacks the key).
pub fn differences(was: &BTreeMap<String, String>, now: &BTreeMap<String, String>) -> Vec<String> {
    let absent = String::from("absent");
    let mut keys: Vec<&String> = was.keys().chain(now.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter_map(|k| {
            let (a, b) = (was.get(k).unwrap_or(&absent), now.get(k).unwrap_or(&absent));
            (a != b).then(|| format!("{k} = {a} in the checkpoint, {b} now"))
        })
        .collect()
}

/// Why a state written under the fingerprint `was` cannot continue under `now`, if it cannot.
pub fn mismatch(was: &BTreeMap<String, String>, now: &BTreeMap<String, String>) -> Option<String> {
    let d = differences(was, now);
    (!d.is_empty()).then(|| {
        format!(
            "the scene differs from the one it was written under, in what shapes the fluid: {} (a resume may change only \
             [output], [guards] and the initial [[water]])",
            d.join("; ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"
[domain]
size_m = [2e-4, 2e-4, 2e-4]
dx_m = 1e-5
[fluid]
surface_tension_n_m = 0.072
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-6
[fluid.air]
density_kg_m3 = 1.0
kinematic_viscosity_m2_s = 1.5e-5
[[materials]]
contact_angle_deg = 30.0
[output]
steps = 10
"#;

    fn file(text: &str) -> SceneFile {
        toml::from_str(text).expect("scene parses")
    }

    #[test]
    fn physics_keys_are_named_and_cadence_is_free() {
        let a = of(&file(SCENE));
        assert!(a.contains_key("fluid.surface_tension_n_m") && a.contains_key("materials[0].contact_angle_deg"), "{a:?}");
        assert!(!a.keys().any(|k| k.starts_with("output")), "{a:?}");
        assert!(differences(&a, &a).is_empty());
        let cadence = of(&file(&SCENE.replace("steps = 10", "steps = 99\nevery_steps = 5")));
        assert!(differences(&a, &cadence).is_empty(), "output keys must not count");
        let tension = of(&file(&SCENE.replace("0.072", "0.05")));
        let d = differences(&a, &tension);
        assert_eq!(d.len(), 1, "{d:?}");
        assert!(d[0].starts_with("fluid.surface_tension_n_m = 0.072") && d[0].contains("0.05 now"), "{d:?}");
        let angle = of(&file(&SCENE.replace("30.0", "60.0")));
        assert!(differences(&a, &angle)[0].starts_with("materials[0].contact_angle_deg"));
    }
}
