//! The scene runner end to end on a tiny grid: outputs exist, the history has one row per
//! cadence point, water is conserved, and a tripped guard names step and node and leaves
//! the last good state behind. Backend from LBM_BACKEND (run with LBM_BACKEND=cpu while
//! the GPU backend is not built).

use lbm_server::backend::{make_solver, Backend};
use lbm_server::output::vtk::{read_vti, VtiData};
use lbm_server::run::{run_scene, run_with_solver, Guard, RunError, RunOptions};
use lbm_server::scene::Scene;
use lbm_server::solver::{Diagnostics, Fields, Solver};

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
    RunOptions { progress: false, ..Default::default() }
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
    // A body force along x (3e9 N/m^3, 3e-4 lu) and a small Mach bound: at step 0 only the
    // half-force shift F / (2 rho) and the start-up capillary forces show (Mach ~ 3e-3, in
    // the air); by step 10 the air has sped up about tenfold. `check` refuses such a force
    // (scene::stability, tested below), so it goes in after validation: the guard is for what
    // no check foresees.
    let text = TINY.replace("[guards]\ncheck_every_steps = 20", "[guards]\ncheck_every_steps = 10\nmax_mach = 0.01");
    let mut scene = Scene::from_toml_str(&text).expect("scene");
    scene.params.force_density[0] = scene.units.force_density_lu(3e9);
    assert!(Scene::from_toml_str(&(text.clone() + "\n[body_force]\nforce_density_n_m3 = [3e9, 0, 0]\n")).is_err());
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

/// `check`'s bound on the speed a body force drives (scene::stability) against the Mach
/// guard of the run itself, on both sides of the limit. TINY is periodic in x: an
/// acceleration along x speeds the whole fluid up at a per step^2, and with the air as
/// viscous as the water (nu = 0.1 lu) the z walls' drag reaches only sqrt(nu t) = 2 of the
/// 5 lu to the middle within the 40 steps, so the bound a t is close to exact there. (With
/// TINY's 10x more viscous air the walls slow the middle to 0.7 a t: the bound is an upper
/// one.)
#[test]
fn the_body_force_bound_agrees_with_the_mach_guard() {
    let tiny = TINY.replace("kinematic_viscosity_m2_s = 1e-4", "kinematic_viscosity_m2_s = 1e-5");
    let plain = Scene::from_toml_str(&tiny).expect("scene");
    let steps = plain.numbers.steps as f64;
    let limit_lu = plain.file.guards.max_mach * (1.0f64 / 3.0).sqrt() / steps;
    let text_with = |factor: f64| {
        let a = plain.units.acceleration_m_s2(factor * limit_lu);
        format!("{tiny}\n[body_force]\nacceleration_m_s2 = [{a:e}, 0, 0]\n")
    };
    // 80 % of the limit: accepted, and the run completes under the guard.
    let below = Scene::from_toml_str(&text_with(0.8)).expect("80 % of the limit is accepted");
    let dir = tempfile::tempdir().expect("tempdir");
    run_scene(&below, dir.path(), Backend::from_env(), &quiet()).expect("the run stays under the Mach guard");
    // 125 %: refused by check, and rightly: the same force put in after validation trips
    // the guard by the end of the run.
    let msg = Scene::from_toml_str(&text_with(1.25)).expect_err("125 % of the limit is refused").to_string();
    assert!(msg.contains("body_force.acceleration_m_s2") && msg.contains("guards.max_mach"), "{msg}");
    let mut above = plain.clone();
    above.params.accel[0] = 1.25 * limit_lu;
    let dir = tempfile::tempdir().expect("tempdir");
    match run_scene(&above, dir.path(), Backend::from_env(), &quiet()) {
        Err(RunError::Guard(f)) => assert_eq!(f.guard, Guard::Mach),
        other => panic!("125 % of the limit should trip the Mach guard: {other:?}"),
    }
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

    // 1,500^3 nodes pass the scene's own limits (u32 node indices) but need ~0.8 TB on the CPU
    // engine: `check` refuses what `run` would, with the plan's numbers.
    let huge = dir.path().join("huge.toml");
    std::fs::write(&huge, TINY.replace("size_m = [12e-6, 12e-6, 10e-6]", "size_m = [1.5e-3, 1.5e-3, 1.5e-3]")).expect("write");
    let out = std::process::Command::new(exe).args(["check", "--backend", "cpu"]).arg(&huge).output().expect("spawn");
    assert!(!out.status.success(), "a grid over the host memory passed check");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("huge.toml") && stderr.contains("GiB of host memory"), "{stderr}");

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
    fn grains(&self) -> &[lbm_server::particles::Sphere] {
        self.inner.grains()
    }
    fn set_grains(&mut self, grains: &[lbm_server::particles::Sphere]) -> anyhow::Result<()> {
        self.inner.set_grains(grains)
    }
    fn grain_loads(&mut self) -> anyhow::Result<Vec<lbm_server::particles::GrainLoad>> {
        self.inner.grain_loads()
    }
    fn shift_interface(&mut self, dxi: f64) -> anyhow::Result<f64> {
        self.inner.shift_interface(dxi)
    }
    fn save_state(&mut self) -> anyhow::Result<lbm_server::solver::SolverState> {
        self.inner.save_state()
    }
    fn load_state(&mut self, state: lbm_server::solver::SolverState) -> anyhow::Result<()> {
        self.inner.load_state(state)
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

/// Two water drops 20 lu apart in a periodic 40 x 24 x 24 box (5 lu of air between them).
/// Grain 0 (R = 3 lu) sits fixed at the centre of the first drop, 4.5 lu inside its surface;
/// grain 1 (R = 3 lu, from grains.csv next to the scene) moves through the second drop at
/// 0.5 m/s = 0.005 lu/step along y, 1 lu in the 200 steps. sigma_lu = 5e-3, density ratio
/// 100, tau 0.8 in water and 0.95 in air. A 24^3 box cannot hold two drops of this size
/// apart; 40 x 24 x 24 x 200 steps is 4.6 million node updates (~2 s on lavapipe).
const GRAINS_SCENE: &str = r#"
grains_csv = "pack.csv"

[domain]
size_m = [40e-6, 24e-6, 24e-6]
dx_m = 1e-6

[fluid]
surface_tension_n_m = 0.05
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-5
[fluid.air]
density_kg_m3 = 10.0
kinematic_viscosity_m2_s = 1.5e-5

[numerics]
tau_water = 0.8

[[water]]
shape = "sphere"
centre_m = [10e-6, 12e-6, 12e-6]
radius_m = 7.5e-6
kind = "drop"

[[water]]
shape = "sphere"
centre_m = [30e-6, 12e-6, 12e-6]
radius_m = 7.5e-6
kind = "drop"

[[materials]]
contact_angle_deg = 60

[[grains]]
centre_m = [10e-6, 12e-6, 12e-6]
radius_m = 3e-6

[output]
steps = 200
every_steps = 50

[guards]
check_every_steps = 50
"#;

const GRAINS_CSV_HEADER: &str = "step,time_s,id,x_m,y_m,z_m,fx_N,fy_N,fz_N,tx_Nm,ty_Nm,tz_Nm,\
    fx_fluid_N,fy_fluid_N,fz_fluid_N,fx_korteweg_N,fy_korteweg_N,fz_korteweg_N,wetted_fraction,contact_line_length_m";

#[test]
fn grains_run_writes_loads_and_accounts_moved_water() {
    let exe = env!("CARGO_BIN_EXE_lbm-server");
    let dir = tempfile::tempdir().expect("tempdir");
    let scene_path = dir.path().join("grains.toml");
    std::fs::write(&scene_path, GRAINS_SCENE).expect("write scene");
    let pack = "# the moving grain\nx_m,y_m,z_m,radius_m,material,vx_m_s,vy_m_s,vz_m_s\n30e-6,11e-6,12e-6,3e-6,0,0,0.5,0\n";
    std::fs::write(dir.path().join("pack.csv"), pack).expect("write csv");
    let out = dir.path().join("out");
    // The backend follows LBM_BACKEND (the binary's default), like the rest of this file.
    let run =
        std::process::Command::new(exe).arg("run").arg("--no-progress").arg("--out").arg(&out).arg(&scene_path).output().expect("spawn");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "run failed:\n{stderr}");
    assert!(stderr.contains("grains          2 (1 moving)"), "{stderr}");

    let text = std::fs::read_to_string(out.join("grains.csv")).expect("grains.csv");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], GRAINS_CSV_HEADER);
    let rows: Vec<Vec<f64>> = lines[1..].iter().map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect();
    // History rows at steps 0, 50, 100, 150, 200; one grains.csv row per grain at each.
    assert_eq!(rows.len(), 10, "{text}");
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 20);
        assert!(r.iter().all(|v| v.is_finite()), "row {k}: {r:?}");
        assert_eq!((r[0], r[2]), ((k / 2 * 50) as f64, (k % 2) as f64), "step and id of row {k}");
        assert!((r[1] - r[0] * 1e-8).abs() < 1e-20, "time of row {k}");
    }
    let (fixed, moving): (Vec<&Vec<f64>>, Vec<&Vec<f64>>) = rows.iter().partition(|r| r[2] == 0.0);
    // Positions in metres from the fluid origin: the fixed grain stays put, the moving one
    // is at y = 11 um + 0.5 m/s * t (1 um further at step 200).
    for r in &fixed {
        assert!((r[3] - 10e-6).abs() < 1e-15 && (r[4] - 12e-6).abs() < 1e-15 && (r[5] - 12e-6).abs() < 1e-15, "{r:?}");
    }
    for r in &moving {
        assert!((r[4] - (11e-6 + 0.5 * r[1])).abs() < 1e-15, "{r:?}");
    }
    // The fixed grain is immersed: 4.5 lu of water around it, the profile at its surface is
    // phi = 1/2 + tanh(2 * 4.5 / 4) / 2 = 0.989, so the wetted fraction is close to 1.
    // The bound: with no contact line on it the line term vanishes, and a uniform pressure
    // exerts no net force (the link area vectors around a closed solid sum to zero). The
    // capillary scale 2 pi gamma R = 9.4e-7 N is what a contact line would give; a failure to
    // cancel the drop's Laplace pressure 2 gamma / 7.5 um over the cross-section pi R^2 would
    // give 3.8e-7 N (40 % of it). The only real force on the grain is from the flow the moving
    // grain drives: its own drag is at most Stokes' 6 pi mu R v = 2.8e-7 N (measured 1.7e-7),
    // and the fixed grain, in another drop behind 5 lu of air 100 times lighter, feels a few
    // per cent of that (measured at most 6.3e-9 N, on the f64 CPU reference and on lavapipe
    // alike). Bound: 2 % of 2 pi gamma R = 1.9e-8 N, 3x the measured value and 20x below a
    // Laplace-pressure leak.
    let capillary = 2.0 * std::f64::consts::PI * 0.05 * 3e-6;
    let norm = |r: &Vec<f64>, k: usize| (r[k] * r[k] + r[k + 1] * r[k + 1] + r[k + 2] * r[k + 2]).sqrt();
    for r in &fixed {
        assert!(r[18] > 0.95, "fixed grain not immersed: wetted fraction {}", r[18]);
        for (k, what) in [(6, "force"), (12, "fluid force"), (15, "Korteweg force")] {
            let f = norm(r, k);
            assert!(f < 0.02 * capillary, "step {}: {what} {f:.3e} N on the immersed grain vs 2 pi gamma R = {capillary:.3e} N", r[0]);
        }
    }
    // The moving grain is dragged back: once the flow has started (step 50 on), the fluid
    // force on it opposes its +y motion and is of the size of its Stokes drag.
    for r in moving.iter().skip(1) {
        assert!(r[7] < -0.2 * 2.8e-7 && r[7] > -3.0 * 2.8e-7, "step {}: fy = {:.3e} N on the moving grain", r[0], r[7]);
    }

    // History: the moving grain covers and uncovers nodes full of water. Starting on a
    // half-node centre, the staircase sphere loses nodes at once (uncovered > 0 by step 50)
    // and covers new ones as it advances (covered > 0 by step 200, after 1 lu).
    let history = std::fs::read_to_string(out.join("history.csv")).expect("history");
    let hl: Vec<&str> = history.lines().collect();
    let cols: Vec<&str> = hl[0].split(',').collect();
    let col = |name: &str| cols.iter().position(|&c| c == name).unwrap_or_else(|| panic!("no column {name} in {}", hl[0]));
    let (vol, rel, cov, unc) = (col("water_volume_m3"), col("water_volume_change_rel"), col("water_covered_m3"), col("water_uncovered_m3"));
    let h: Vec<Vec<f64>> = hl[1..].iter().map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect();
    assert_eq!(h.len(), 5);
    let last = &h[4];
    // One node of water is 1e-18 m^3; a layer of the sphere's cross-section is ~28 nodes.
    assert!(last[cov] > 5e-18 && last[unc] > 5e-18, "covered {:.3e}, uncovered {:.3e} m^3", last[cov], last[unc]);
    assert!(h.iter().all(|r| r[cov] >= 0.0 && r[unc] >= 0.0));
    // The raw water volume jumps with the staircase (by more than the 1e-3 the drift guard
    // allows), while the conserved water, with covered and uncovered water accounted, stays
    // within it: the run completed and the drift column shows it.
    let v0 = h[0][vol];
    let raw = h.iter().map(|r| (r[vol] / v0 - 1.0).abs()).fold(0.0, f64::max);
    assert!(raw > 2e-3, "raw water volume change {raw:.3e}");
    for r in &h {
        assert!(r[rel].abs() < 1e-3, "step {}: conserved-water drift {:.3e}", r[0], r[rel]);
        let books = r[vol] - r[unc] + r[cov];
        assert!((books / v0 - 1.0 - r[rel]).abs() < 1e-9, "drift column is not the conserved water at step {}", r[0]);
    }

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["termination"]["kind"], "completed");
    assert_eq!(summary["grains"], 2);
}

#[test]
fn no_grains_csv_without_grains() {
    // The plain drop scene writes no grains.csv (and has no grains in its summary).
    let scene = Scene::from_toml_str(&TINY.replace("steps = 40", "steps = 10")).expect("scene");
    let dir = tempfile::tempdir().expect("tempdir");
    let s = run_scene(&scene, dir.path(), Backend::from_env(), &quiet()).expect("run");
    assert_eq!(s.grain_rows, 0);
    assert!(!dir.path().join("grains.csv").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).expect("summary")).expect("json");
    assert_eq!(summary["grains"], 0);
}

/// A run resumed from its checkpoint writes what the uninterrupted run writes, bit for bit:
/// the same history.csv (but its wall-time column), grains.csv, last VTK frame and final
/// diagnostics, with a grain moving through a drop (repaints, moving walls). The stopped run
/// went on past its checkpoint (a row at step 200 that the resume must replace), as a run
/// killed after a checkpoint does. A resume under another surface tension is refused
/// by key.
#[test]
fn a_resumed_run_writes_what_the_uninterrupted_one_does() {
    let dir = tempfile::tempdir().expect("tempdir");
    let pack = "x_m,y_m,z_m,radius_m,material,vx_m_s,vy_m_s,vz_m_s\n30e-6,11e-6,12e-6,3e-6,0,0,0.5,0\n";
    std::fs::write(dir.path().join("pack.csv"), pack).expect("write csv");
    let scene_of = |text: String| {
        let path = dir.path().join("scene.toml");
        std::fs::write(&path, text).expect("write scene");
        Scene::from_file(&path).expect("scene")
    };
    let longer = |steps: u64| {
        GRAINS_SCENE.replace("\nsteps = 200\nevery_steps = 50\n", &format!("\nsteps = {steps}\nevery_steps = 50\nvtk_every_steps = 100\n"))
    };
    let full = scene_of(longer(300));
    let (a, b) = (dir.path().join("through"), dir.path().join("stopped"));
    let backend = Backend::from_env();
    run_scene(&full, &a, backend, &quiet()).expect("uninterrupted run");
    // Stopped at step 200, past its checkpoint at 150; then resumed to 300.
    run_scene(&scene_of(longer(200)), &b, backend, &RunOptions { checkpoint_every_steps: 150, ..quiet() }).expect("stopped run");
    let stopped_rows: Vec<String> = std::fs::read_to_string(b.join("history.csv")).expect("history").lines().map(String::from).collect();
    assert_eq!(stopped_rows.len(), 6, "rows at steps 0, .., 200 and the header");
    let resumed = run_scene(&full, &b, backend, &RunOptions { resume: true, ..quiet() }).expect("resumed run");
    // The resume kept the stopped run's rows up to its checkpoint (their wall times too)
    // and replaced the rest.
    let kept: Vec<String> = std::fs::read_to_string(b.join("history.csv")).expect("history").lines().take(5).map(String::from).collect();
    assert_eq!(kept, stopped_rows[..5], "rows up to the checkpoint at step 150");
    assert_eq!(resumed.steps, 300);
    let without_wall = |p: &std::path::Path| -> Vec<String> {
        let text = std::fs::read_to_string(p).expect("history");
        text.lines().map(|l| l.rsplit_once(',').expect("columns").0.to_string()).collect()
    };
    let (ha, hb) = (without_wall(&a.join("history.csv")), without_wall(&b.join("history.csv")));
    assert_eq!(ha.len(), 8, "rows at steps 0, 50, .., 300 and the header");
    assert_eq!(ha, hb, "history.csv: uninterrupted vs resumed");
    let read = |p: std::path::PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(read(a.join("grains.csv")), read(b.join("grains.csv")), "grains.csv");
    assert_eq!(read(a.join("frame_00000300.vti")), read(b.join("frame_00000300.vti")), "the last frame");
    let lu = |p: std::path::PathBuf| -> serde_json::Value {
        let v: serde_json::Value = serde_json::from_slice(&read(p)).expect("summary.json");
        v["final_diagnostics_lu"].clone()
    };
    assert_eq!(lu(a.join("summary.json")), lu(b.join("summary.json")), "final diagnostics");

    let other = scene_of(longer(300).replace("surface_tension_n_m = 0.05", "surface_tension_n_m = 0.04"));
    match run_scene(&other, &b, backend, &RunOptions { resume: true, ..quiet() }) {
        Err(RunError::Checkpoint(m)) => assert!(m.contains("fluid.surface_tension_n_m = 0.05 in the checkpoint, 0.04 now"), "{m}"),
        other => panic!("a resume under another surface tension was not refused: {:?}", other.map(|s| s.steps)),
    }
}
