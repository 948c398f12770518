//! The scene runner end to end on a tiny grid: outputs exist, the history has one row per
//! cadence point, water is conserved, and a tripped guard names step and node and leaves
//! the last good state behind. Backend from LBM_BACKEND (run with LBM_BACKEND=cpu while
//! the GPU backend is not built).

use lbm_server::output::vtk::{read_vti, VtiData};
use lbm_server::run::{run_scene, run_with_solver, Guard, RunError, RunOptions};
use lbm_server::scene::Scene;
use lbm_server::solver::{make_solver, Backend, Diagnostics, Fields, Solver};

/// 12 x 12 x 10 fluid nodes between two walls (12^3 grid), a drop on the wetting floor.
const TINY: &str = r#"
[domain]
size_m = [12e-6, 12e-6, 10e-6]
dx_m = 1e-6

[fluid]
surface_tension_n_m = 0.01
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-5
[fluid.air]
density_kg_m3 = 100.0
kinematic_viscosity_m2_s = 1e-4

[numerics]
tau_water = 0.8

[boundary]
z_min = { wall = { contact_angle_deg = 45 } }
z_max = { wall = { contact_angle_deg = 90 } }

[[water]]
shape = "sphere"
centre_m = [6e-6, 6e-6, 2e-6]
radius_m = 4e-6
kind = "drop"

[output]
steps = 40
every_steps = 10
vtk_every_steps = 20

[guards]
check_every_steps = 20
"#;

fn quiet() -> RunOptions {
    RunOptions { progress: false }
}

#[test]
fn tiny_drop_runs_and_conserves_water() {
    let scene = Scene::from_toml_str(TINY).expect("scene");
    assert_eq!(scene.numbers.dims, [12, 12, 12]);
    let dir = tempfile::tempdir().expect("tempdir");
    let s = run_scene(&scene, dir.path(), Backend::from_env(), &quiet()).expect("run");
    assert_eq!(s.steps, 40);
    // Rows at steps 0, 10, 20, 30, 40.
    assert_eq!(s.history_rows, 5);
    let history = std::fs::read_to_string(dir.path().join("history.csv")).expect("history");
    let lines: Vec<&str> = history.lines().collect();
    assert_eq!(lines.len(), 6, "header + 5 rows:\n{history}");
    assert!(lines[0].starts_with("step,time_s,water_volume_m3,water_volume_change_rel"));
    let steps: Vec<&str> = lines[1..].iter().map(|l| l.split(',').next().unwrap_or("")).collect();
    assert_eq!(steps, ["0", "10", "20", "30", "40"]);
    // Conservative phase field with bounce-back walls: round-off only (f32 on the GPU).
    assert!(s.final_diagnostics.water_volume_change_rel.abs() < 1e-5, "{:?}", s.final_diagnostics);
    assert!(s.final_diagnostics.water_volume_m3 > 0.0);

    for name in ["frame_00000000.vti", "frame_00000020.vti", "frame_00000040.vti", "summary.json"] {
        assert!(dir.path().join(name).is_file(), "{name} missing");
    }
    assert_eq!(s.vtk_frames.len(), 3);
    let v = read_vti(&dir.path().join("frame_00000040.vti")).expect("vti");
    assert_eq!(v.dims, [12, 12, 12]);
    // The wall layer sits below the fluid origin: node 0 at -dx/2.
    assert!((v.origin_m[2] + 0.5e-6).abs() < 1e-15);
    let Some(VtiData::UInt8(solid)) = v.array("solid").map(|a| &a.data) else { panic!("solid array") };
    assert_eq!(solid.iter().filter(|&&f| f == 0).count(), 12 * 12 * 10);

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["termination"]["kind"], "completed");
    assert_eq!(summary["steps_done"], 40);
    assert_eq!(summary["lattice"]["dims"][2], 12);
    assert!(summary["scene"]["domain"]["dx_m"].as_f64().is_some());
}

#[test]
fn mach_guard_names_step_and_node_and_keeps_last_good_state() {
    // A body force along x (3e-4 lu) and a small Mach bound: at step 0 only the half-force
    // shift F / (2 rho) and the start-up capillary forces show (Mach ~ 3e-3, in the air); by
    // step 10 the air has sped up about tenfold.
    let text = TINY.replace("[guards]\ncheck_every_steps = 20", "[guards]\ncheck_every_steps = 10\nmax_mach = 0.01")
        + "\n[body_force]\nforce_density_n_m3 = [3e9, 0, 0]\n";
    let scene = Scene::from_toml_str(&text).expect("scene");
    assert!(scene.params.force_density[0] > 0.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let err = run_scene(&scene, dir.path(), Backend::from_env(), &quiet()).expect_err("guard must trip");
    let msg = err.to_string();
    let RunError::Guard(f) = err else { panic!("not a guard failure: {msg}") };
    assert_eq!(f.guard, Guard::Mach, "{msg}");
    assert_eq!(f.step, 10, "{msg}");
    assert_eq!(f.step, 10);
    assert!(f.node.is_some());
    assert!(msg.contains("step 10") && msg.contains("node (") && msg.contains("guards.max_mach"), "{msg}");
    assert_eq!(f.last_good_step, Some(0));
    let last_good = dir.path().join("last_good_step0.vti");
    assert!(last_good.is_file(), "{msg}");
    assert!(msg.contains("last_good_step0.vti"), "{msg}");
    // The restored state is the one at step 0, which passed the guard.
    let v = read_vti(&last_good).expect("vti");
    let Some(VtiData::Float32(u)) = v.array("velocity_m_s").map(|a| &a.data) else { panic!("velocity") };
    let bound_m_s = 0.01 * scene.numbers.sound_speed_m_s;
    assert!(u.iter().all(|c| (*c as f64).abs() < bound_m_s));
    let summary = std::fs::read_to_string(dir.path().join("summary.json")).expect("summary");
    let summary: serde_json::Value = serde_json::from_str(&summary).expect("json");
    assert_eq!(summary["termination"]["kind"], "guard");
    assert_eq!(summary["termination"]["guard"], "mach");
    assert_eq!(summary["termination"]["step"], 10);
    // History kept the rows written before the failure (step 0 only).
    let history = std::fs::read_to_string(dir.path().join("history.csv")).expect("history");
    assert_eq!(history.lines().count(), 2);
}

#[test]
fn binary_check_and_bad_scene_exit_codes() {
    let exe = env!("CARGO_BIN_EXE_lbm-server");
    let dir = tempfile::tempdir().expect("tempdir");
    let good = dir.path().join("tiny.toml");
    std::fs::write(&good, TINY).expect("write");
    let out = std::process::Command::new(exe).arg("check").arg(&good).output().expect("spawn");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("12 x 12 x 12") && stdout.contains("tau water/air"), "{stdout}");

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, TINY.replace("tau_water = 0.8", "tau_water = 0.4")).expect("write");
    let out = std::process::Command::new(exe)
        .args(["run", "--backend", "cpu", "--out"])
        .arg(dir.path().join("out"))
        .arg(&bad)
        .output()
        .expect("spawn");
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.toml") && stderr.contains("numerics.tau_water") && stderr.contains("(0.5, 10]"), "{stderr}");
}

/// A real solver whose diagnostics turn bad from step `from` on, to drive the guards that a
/// healthy scene never trips.
struct Faulty {
    inner: Box<dyn Solver>,
    from: u64,
    fault: fn(&mut Diagnostics),
}

impl Solver for Faulty {
    fn advance(&mut self, n: u64) -> anyhow::Result<()> {
        self.inner.advance(n)
    }
    fn step_count(&self) -> u64 {
        self.inner.step_count()
    }
    fn fields(&mut self) -> anyhow::Result<Fields> {
        self.inner.fields()
    }
    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        let mut d = self.inner.diagnostics()?;
        if d.step >= self.from {
            (self.fault)(&mut d);
        }
        Ok(d)
    }
    fn backend(&self) -> String {
        format!("faulty {}", self.inner.backend())
    }
    fn save_snapshot(&mut self) -> anyhow::Result<()> {
        self.inner.save_snapshot()
    }
    fn restore_snapshot(&mut self) -> anyhow::Result<bool> {
        self.inner.restore_snapshot()
    }
}

fn run_faulty(fault: fn(&mut Diagnostics)) -> (tempfile::TempDir, Box<lbm_server::run::GuardFailure>, String) {
    let scene = Scene::from_toml_str(&TINY.replace("check_every_steps = 20", "check_every_steps = 10")).expect("scene");
    let inner = make_solver(&scene.setup(), Backend::from_env()).expect("solver");
    let solver = Box::new(Faulty { inner, from: 20, fault });
    let dir = tempfile::tempdir().expect("tempdir");
    let err = run_with_solver(&scene, dir.path(), solver, &quiet()).expect_err("guard must trip");
    let msg = err.to_string();
    match err {
        RunError::Guard(f) => (dir, f, msg),
        other => panic!("not a guard failure: {other}"),
    }
}

#[test]
fn non_finite_guard_names_step_and_node() {
    let (dir, f, msg) = run_faulty(|d| {
        d.nonfinite = 3;
        // Node (5, 6, 7) of the 12^3 grid.
        d.first_nonfinite = Some(5 + 12 * (6 + 12 * 7));
    });
    assert_eq!(f.guard, Guard::NonFinite);
    assert_eq!((f.step, f.node, f.count), (20, Some([5, 6, 7]), 3));
    assert!(msg.contains("step 20") && msg.contains("node (5, 6, 7)") && msg.contains("3 nodes"), "{msg}");
    assert_eq!(f.last_good_step, Some(10));
    assert!(dir.path().join("last_good_step10.vti").is_file(), "{msg}");
    let summary = std::fs::read_to_string(dir.path().join("summary.json")).expect("summary");
    assert!(summary.contains("\"non_finite\""), "{summary}");
}

#[test]
fn mass_drift_guard_names_step_drift_and_bound() {
    let (dir, f, msg) = run_faulty(|d| d.water_volume *= 1.01);
    assert_eq!(f.guard, Guard::MassDrift);
    assert_eq!(f.step, 20);
    assert!((f.value - 0.01).abs() < 1e-4, "{msg}");
    assert!(msg.contains("step 20") && msg.contains("guards.max_mass_drift = 1e-3") && msg.contains("1.00"), "{msg}");
    assert!(dir.path().join("last_good_step10.vti").is_file(), "{msg}");
}
