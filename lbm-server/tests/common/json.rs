//! Reading the JSON results that the YADE and LAMMPS scripts of the end-to-end tests write,
//! with a panic that names the key.

use serde_json::Value;

pub fn num(r: &Value, key: &str) -> f64 {
    r[key].as_f64().unwrap_or_else(|| panic!("result.json: {key} is not a number: {}", r[key]))
}

pub fn flag(r: &Value, key: &str) -> bool {
    r[key].as_bool().unwrap_or_else(|| panic!("result.json: {key} is not a bool: {}", r[key]))
}

pub fn count(r: &Value, key: &str) -> u64 {
    r[key].as_u64().unwrap_or_else(|| panic!("result.json: {key} is not a count: {}", r[key]))
}

pub fn vec3(v: &Value) -> [f64; 3] {
    std::array::from_fn(|a| v[a].as_f64().expect("number"))
}
