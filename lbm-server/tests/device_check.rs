//! scripts/device_check.sh --small on whatever GPU adapter is here (lavapipe in CI): every
//! part runs and lands in the one JSON file with the numbers a GPU session would read off
//! it, so the script a GPU machine gets is the one tested here.

use std::path::PathBuf;
use std::process::Command;

/// The gpu_vs_cpu test binary beside this one (cargo builds every test binary of the
/// package before it runs any), the newest if several.
fn gpu_vs_cpu() -> PathBuf {
    let deps = std::env::current_exe().expect("test exe").parent().expect("deps folder").to_path_buf();
    std::fs::read_dir(&deps)
        .expect("deps folder")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.starts_with("gpu_vs_cpu-") && p.extension().is_none()
        })
        .max_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok())
        .unwrap_or_else(|| panic!("no gpu_vs_cpu test binary in {}", deps.display()))
}

fn finite(v: &serde_json::Value, what: &str) -> f64 {
    let x = v.as_f64().unwrap_or_else(|| panic!("{what}: not a number: {v}"));
    assert!(x.is_finite(), "{what}: {x}");
    x
}

#[test]
fn the_small_device_check_writes_every_part_into_one_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("device_check.json");
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let o = Command::new("bash")
        .arg(format!("{root}/scripts/device_check.sh"))
        .args(["--small", "--out"])
        .arg(&out)
        .env("LBM_SERVER", env!("CARGO_BIN_EXE_lbm-server"))
        .env("GPU_VS_CPU", gpu_vs_cpu())
        .output()
        .expect("bash");
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    println!("{log}");
    assert!(o.status.success(), "device_check.sh --small failed:\n{log}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("the JSON file")).expect("JSON");
    let parts = &r["parts"];
    for name in ["adapters", "bench", "agreement", "bridge", "water", "packed"] {
        assert_eq!(parts[name]["status"], "ok", "part {name}: {}", parts[name]);
    }
    assert!(parts["adapters"]["output"].as_str().is_some_and(|t| t.contains("adapters:")), "{}", parts["adapters"]);
    // Throughput at both small sizes on the GPU path.
    let cases = parts["bench"]["result"]["cases"].as_array().expect("bench cases");
    assert_eq!(cases.iter().map(|c| c["n"].as_u64()).collect::<Vec<_>>(), [Some(24), Some(32)]);
    for c in cases {
        assert!(finite(&c["mlups"], "bench mlups") > 0.0);
    }
    // The kernels agree with the oracle (the test harness's own verdict).
    let agreement = parts["agreement"]["output"].as_str().expect("test output");
    assert!(agreement.contains("test result: ok. 1 passed"), "{agreement}");
    // The bridge: a positive force and its error against the exact Young-Laplace bridge.
    let bridge = &parts["bridge"]["result"]["bridge"][0];
    assert!(finite(&bridge["force"], "bridge force") > 0.0, "{bridge}");
    finite(&bridge["error"], "bridge error");
    // The water analysis and the packed bed's grain work, part by part.
    let water = &parts["water"]["result"][0];
    assert!(finite(&water["analysis_ms"], "analysis") > 0.0);
    let work = &parts["packed"]["result"]["cases"][0]["grain_work"];
    assert_eq!(work["grains"].as_u64(), Some(27), "{work}");
    for k in ["step_ms", "loads_at_rest_ms", "loads_moving_ms", "move_ms", "analysis_ms"] {
        assert!(finite(&work[k], k) > 0.0, "{k}: {work}");
    }
    assert!(work["boundary_links"].as_u64().is_some_and(|l| l > 0), "{work}");
}
