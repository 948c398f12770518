//! LAMMPS in YADE's place: Debian's LAMMPS (python3-lammps) driving this build's server
//! through the installed `lbmdem.lammps` (scripts/build_plugin.sh), as a user's script
//! would. The scripts are tests/lammps/fixed_pair.py and scripts/capillary_pair_lammps.py.
//!
//! - fixed atoms: LAMMPS receives, and applies as force and torque, exactly the loads of
//!   the standalone run of the same scene (the conventions of YADE in yade_e2e.rs), with
//!   the fluid clock within dt/2 of LAMMPS's;
//! - the same free pair in LAMMPS and in YADE (scripts/capillary_pair*.py): the force on
//!   each exchange's state agrees within 1 % of the bridge force;
//! - a server killed mid-run stops the LAMMPS run and raises a clear error within 5 s, a
//!   stopped one after the stall timeout, and a killed LAMMPS takes its server with it within
//!   5 s, leaving nothing in shared memory (the faults of yade_e2e.rs and serve.rs);
//! - a run in other units than SI is refused with a message that says so;
//! - a LAMMPS packing (scripts/drying_lammps.py) loses water at every drying step.
//!
//! Without LAMMPS on the machine the tests fail with a message saying so (scripts/setup.sh
//! installs it).

mod common;

use common::json::{num, vec3};
use common::pair::{CENTRES, RADIUS, SCENE};
use common::process::{self, spawn_open, Opened, Says};
use common::yade::{output_within, repo};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

const SERVER: &str = env!("CARGO_BIN_EXE_lbm-server");

/// `python3 script args` with Debian's Python (where python3-lammps is), from / so that the
/// installed lbmdem is imported, with this build's server.
fn python(script: &Path) -> Command {
    let mut c = Command::new("/usr/bin/python3");
    c.arg(script).current_dir("/").env("LBMDEM_SERVER", SERVER);
    c
}

/// fixed_pair.py with the pair's scene (written into `dir`) and geometry.
fn fixed_pair(dir: &Path) -> Command {
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, SCENE).expect("scene");
    let mut c = python(&repo().join("tests/lammps/fixed_pair.py"));
    c.arg(&scene).arg(dir.join("result.json")).arg("--radius").arg(RADIUS.to_string()).arg("--centres");
    c.args(CENTRES.iter().flatten().map(f64::to_string));
    c
}

fn check_lammps() {
    let ok = Command::new("/usr/bin/python3").args(["-c", "import lammps"]).status().is_ok_and(|s| s.success());
    assert!(ok, "LAMMPS is not installed for /usr/bin/python3 (apt-get install python3-lammps; scripts/setup.sh does)");
}

#[test]
fn lammps_with_fixed_atoms_gets_and_applies_the_standalone_loads() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("result.json");
    let child = fixed_pair(dir.path()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("python3");
    let o = output_within(child, Duration::from_secs(300));
    assert!(o.status.success(), "fixed_pair.py failed:\n{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("result")).expect("JSON");
    // The last exchange covered [exchange_time, exchange_time + advance].
    let end = num(&r, "exchange_time") + num(&r, "advance");
    assert!((num(&r, "fluid_time") - end).abs() <= 0.5 * num(&r, "dt_lbm") * (1.0 + 1e-9), "{r}");
    assert_eq!(r["exchanges"].as_u64(), Some(21), "one exchange at step 0 and every 20 steps to 400");
    let want = common::standalone_loads(
        SCENE,
        &CENTRES,
        RADIUS,
        r["lbm_steps"].as_u64().expect("steps"),
        r["last_interval"].as_u64().expect("last_interval"),
    );
    for i in 0..2 {
        let (got, applied) = (vec3(&r["received"][i]), vec3(&r["applied"][i]));
        let (torque, applied_torque) = (vec3(&r["received_torque"][i]), vec3(&r["applied_torque"][i]));
        for a in 0..3 {
            let ulp = 2.0 * f64::EPSILON * want.force_n[i][a].abs();
            assert!((got[a] - want.force_n[i][a]).abs() <= ulp, "grain {i}: LAMMPS received {got:?}, standalone {:?}", want.force_n[i]);
            // The atoms are apart (no pair force): LAMMPS's force is the coupling's alone.
            assert!((applied[a] - got[a]).abs() <= ulp, "grain {i}: LAMMPS applied {applied:?}, received {got:?}");
            let tol = 2.0 * f64::EPSILON * want.torque_nm[i][a].abs() + 1e-30;
            assert!((torque[a] - want.torque_nm[i][a]).abs() <= tol, "grain {i}: torque {torque:?}, standalone {:?}", want.torque_nm[i]);
            assert!(
                (applied_torque[a] - torque[a]).abs() <= tol,
                "grain {i}: LAMMPS applied torque {applied_torque:?}, received {torque:?}"
            );
        }
    }
    assert!(want.force_n[0][0] > 0.0 && want.force_n[1][0] < 0.0, "the bridge pulls the grains together");
}

/// pair.csv of a capillary-pair script as (time, gap, fx) rows.
fn pair_rows(path: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            [v[0], v[1], v[3]]
        })
        .collect()
}

#[test]
fn the_same_pair_in_lammps_and_in_yade_feels_the_same_force_within_1_percent() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    let (yade_out, lammps_out) = (dir.path().join("yade"), dir.path().join("lammps"));
    let args = ["--iterations", "60", "--every", "1"];
    let o = common::yade::command("scripts/capillary_pair.py").arg("--out").arg(&yade_out).args(args).output().expect("yade");
    assert!(o.status.success(), "capillary_pair.py failed: {}", String::from_utf8_lossy(&o.stderr));
    let o = python(&repo().join("scripts/capillary_pair_lammps.py")).arg("--out").arg(&lammps_out).args(args).output().expect("python3");
    assert!(o.status.success(), "capillary_pair_lammps.py failed: {}", String::from_utf8_lossy(&o.stderr));
    let (y, l) = (pair_rows(&yade_out.join("pair.csv")), pair_rows(&lammps_out.join("pair.csv")));
    // Rows are exchanges at the same DEM times (YADE's row k and LAMMPS's row k - 1 are
    // both the exchange at step k); match them by time.
    let scale = y.iter().map(|r| r[2].abs()).fold(0.0, f64::max);
    let mut matched = 0;
    for a in &y {
        if let Some(b) = l.iter().find(|b| (b[0] - a[0]).abs() < 1e-3 * a[0].max(1e-12)) {
            matched += 1;
            assert!((a[1] - b[1]).abs() < 0.01 * a[1].abs().max(1e-9), "t = {:e} s: gap YADE {:e} m, LAMMPS {:e} m", a[0], a[1], b[1]);
            assert!(
                (a[2] - b[2]).abs() < 0.01 * scale,
                "t = {:e} s: force YADE {:e} N, LAMMPS {:e} N (scale {scale:e} N)",
                a[0],
                a[2],
                b[2]
            );
        }
    }
    assert!(matched >= 50, "only {matched} exchanges at common times");
}

/// fixed_pair.py running until killed, once it is coupled (it prints "coupled:
/// Bridge(session="ID", ...) server pid N" on stdout).
fn coupled_forever(dir: &Path, env: &[(&str, &str)]) -> Opened {
    let mut c = fixed_pair(dir);
    c.args(["--steps", "0"]).envs(env.iter().copied());
    let o = spawn_open(c, Says::Stdout, |seen| {
        let session = seen.split("session=\"").nth(1)?.split_once('"')?.0.to_string();
        let server = seen.split("server pid ").nth(1).filter(|r| r.contains('\n'))?.lines().next()?.trim().to_string();
        Some((session, server))
    });
    std::thread::sleep(Duration::from_millis(500));
    o
}

#[test]
fn a_killed_server_stops_the_lammps_run_with_a_clear_error_within_5_s() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    process::kill_server_and_expect_an_error(coupled_forever(dir.path(), &[]), "LbmdemError");
}

#[test]
fn a_stopped_server_stops_the_lammps_run_after_the_stall_timeout() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    process::stop_server_and_expect_a_stall_error(coupled_forever(dir.path(), &[("LBMDEM_STALL_TIMEOUT_S", "1")]), "LbmdemError");
}

#[test]
fn a_killed_lammps_ends_its_server_within_5_s_without_leftovers() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    process::kill_and_expect_the_server_gone(coupled_forever(dir.path(), &[]));
}

#[test]
fn a_lammps_run_in_other_units_than_si_is_refused_with_the_reason() {
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    let o = fixed_pair(dir.path()).args(["--units", "cgs"]).output().expect("python3");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("needs `units si`") && err.contains("'cgs'"), "stderr: {err}");
}

#[test]
fn a_lammps_packing_dries_through_a_few_evaporation_steps() {
    // scripts/drying_lammps.py, small: 8 grains in a 23^3 box, two drying steps of 1 lu with
    // 100 LBM steps of relaxation each. Every step removes water (the shift moves every
    // interface 1 lu into the water: eqs. 8-9), so the saturation falls at each step, by
    // about the interface area times 1 lu over the pore volume (measured 0.09 per step).
    check_lammps();
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("drying");
    let o = python(&repo().join("scripts/drying_lammps.py"))
        .arg("--out")
        .arg(&out)
        .args(["--grains", "8", "--steps", "2", "--relax", "100"])
        .output()
        .expect("python3");
    assert!(o.status.success(), "drying_lammps.py failed: {}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("drying.csv")).expect("drying.csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().expect("number")).collect()).collect();
    assert_eq!(rows.len(), 3, "the start and two drying steps");
    let (sr, water, steps, force) = (col("saturation"), col("water_volume_m3"), col("lbm_steps"), col("max_force_n"));
    for w in rows.windows(2) {
        let drop = w[0][sr] - w[1][sr];
        assert!((0.02..0.3).contains(&drop), "Sr {} -> {}", w[0][sr], w[1][sr]);
        assert!(w[1][water] < w[0][water], "water {:e} -> {:e} m^3", w[0][water], w[1][water]);
        assert!((w[1][steps] - w[0][steps] - 100.0).abs() <= 2.0, "relaxation of 100 LBM steps");
    }
    for r in &rows {
        assert!(r[sr] > 0.0 && r[sr] < 1.0, "Sr {}", r[sr]);
        assert!(r[force].is_finite() && r[force] > 0.0, "the water pulls on the grains: {}", r[force]);
        assert!(r[col("clusters")] >= 1.0);
    }
}
