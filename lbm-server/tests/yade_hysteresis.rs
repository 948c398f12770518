//! The main job, end to end: `yade scripts/hysteresis.py` (real YADE, the installed lbmdem,
//! this build's lbm-server), and its checkpoint/restart.
//!
//! - The default run (the README's main job): Sr falls at every drying step and rises at
//!   every wetting step; every relaxation after the start converges; the suction rises as
//!   Sr falls on each branch (on drying, but for the drop of one Haines jump); the drying branch
//!   holds a higher suction than the wetting branch at the same Sr >= 0.55, by 0.2 kPa on
//!   average at least, and p_cap too, by 0.05 kPa (the hysteresis of the paper's Figs. 3
//!   and 4; the sample's start at Sr 0.95 gives drying its air-entry stage,
//!   docs/hysteresis.md); p_cap peaks
//!   higher on drying; the two forms of p_cap (eq. 11 and the grain-force form) agree to
//!   0.05 kPa + 5 % at every point; the plots, VTK frames and relax.csv are there.
//! - A run stopped after two path points and resumed from its checkpoint writes what the
//!   run that went through writes, bit for bit: hysteresis.csv, relax.csv, frames.csv and
//!   the server's history.csv and grains.csv, every column but the wall times, with the
//!   relaxations cut mid-way (--relax-max 300 here). The fluid restarts bit for bit
//!   (serve.rs; the checkpoint carries the last water analysis, so the first interface
//!   motion after a resume is measured as before it); YADE's O.save leaves out part of the
//!   triaxial controller's state (its memory of the wall moves, and its stiffness unless
//!   updated every iteration), so every run goes on from the scene it has just saved and
//!   loaded back, as a resumed run does.
//! - A slice of `--medium` (start and one drying step) has the preset's sample and grid, one
//!   progress line per step, and finite, physical rows and the figures.
//! - Bad options are refused before any work, naming the option.
//! - Grains at the paper's density and inertia stay stable at odd and even exchange
//!   intervals (scripts/grain_stability.py; docs/model.md, "Coupling stability").

mod common;

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Run scripts/hysteresis.py with `args`; returns (success, stdout + stderr).
fn hysteresis(args: &[&str], limit: Duration) -> (bool, String) {
    let child =
        common::yade::spawn(common::yade::command("scripts/hysteresis.py").args(args).stdout(Stdio::piped()).stderr(Stdio::piped()));
    let o = common::yade::output_within(child, limit);
    (o.status.success(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
}

/// hysteresis.csv as rows of (column -> text).
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().expect("header").split(',').map(str::to_string).collect();
    lines.map(|l| head.iter().cloned().zip(l.split(',').map(str::to_string)).collect()).collect()
}

fn num(r: &std::collections::HashMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("column {k}: {:?}", r[k]))
}

/// Linear interpolation of (x, y) points (any order) at x; None outside their range.
fn interp(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    let mut p = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    p.windows(2).find(|w| w[0].0 <= x && x <= w[1].0).map(|w| {
        let t = if w[1].0 > w[0].0 { (x - w[0].0) / (w[1].0 - w[0].0) } else { 0.0 };
        w[0].1 + t * (w[1].1 - w[0].1)
    })
}

#[test]
fn default_run_shows_drying_suction_above_wetting() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().to_str().expect("utf-8 path");
    let t = Instant::now();
    let (ok, log) = hysteresis(&["--out", out], Duration::from_secs(1800));
    println!("{log}\n[default run: {:.0} s]", t.elapsed().as_secs_f64());
    assert!(ok, "hysteresis.py failed:\n{log}");
    let rs = rows(&dir.path().join("hysteresis.csv"));
    let branch = |ph: &str| rs.iter().filter(|r| r["phase"] == ph).collect::<Vec<_>>();
    let (dry, wet) = (branch("drying"), branch("wetting"));
    assert!(dry.len() >= 3 && wet.len() >= 2, "{} drying and {} wetting points", dry.len(), wet.len());
    // Sr monotone along each branch (from the point before the branch).
    let start = num(&rs[0], "saturation");
    let mut last = start;
    for r in &dry {
        let s = num(r, "saturation");
        assert!(s < last, "drying: Sr rose from {last} to {s}");
        last = s;
    }
    for r in &wet {
        let s = num(r, "saturation");
        assert!(s > last, "wetting: Sr fell from {last} to {s}");
        last = s;
    }
    // The water inside phi = 1/2 against the sum of phi: at theta 25 deg every contact line
    // holds a positive wedge excess in the sum ((pi^2 W^2 / 96) cot theta per unit length,
    // docs/validation.md 7.1), so the sharp Sr is the lower one; measured 0.74-0.79 of it on a
    // 12-grain slice of this run (grains of R 4-5.4 lu).
    for r in &rs {
        let (sum, sharp) = (num(r, "saturation"), num(r, "saturation_sharp"));
        assert!(sharp < sum && sharp > 0.5 * sum, "point {}: sharp Sr {sharp} vs Sr {sum}", r["point"]);
    }
    // Eq. 11 against the grain-force form.
    for r in &rs {
        let (a, b) = (num(r, "p_cap_kpa"), num(r, "p_cap_grain_kpa"));
        assert!(
            (a - b).abs() <= 0.05 + 0.05 * a.abs().max(b.abs()),
            "point {}: p_cap {a} kPa (eq. 11) vs {b} kPa (grain form)",
            r["point"]
        );
    }
    // Hysteresis (paper Fig. 3): at every wetting state of the upper funicular and capillary
    // range (Sr >= 0.55) the drying branch (start included, linear interpolation at the
    // same Sr) holds a higher suction. Measured: +0.29 kPa at Sr 0.63 and +0.82 kPa at
    // 0.83, from the drying branch's air-entry plateau (0.33-0.51 kPa from Sr 0.95 to
    // 0.62) against the wetting water that overfills the surface pores (docs/hysteresis.md).
    // Bound: 0.2 kPa on average, twice the largest gap of the first default (start at
    // Sr 0.81, one retention curve: |gap| <= 0.10 kPa, 0.05 on average); and nowhere
    // reversed by more than that noise (the branches meet where the loop closes, below
    // Sr ~0.5).
    let pts = |b: &[&std::collections::HashMap<String, String>]| -> Vec<(f64, f64)> {
        b.iter().map(|r| (num(r, "saturation"), num(r, "suction_kpa"))).filter(|p| p.1.is_finite()).collect()
    };
    let mut pd = pts(&dry);
    pd.insert(0, (start, num(&rs[0], "suction_kpa")));
    let pw = pts(&wet);
    let gaps: Vec<(f64, f64)> = pw.iter().filter_map(|&(sr, s)| interp(&pd, sr).map(|d| (sr, d - s))).collect();
    for (sr, g) in &gaps {
        println!("Sr {sr:.3}: suction drying - wetting {g:+.3} kPa");
        assert!(*g > -0.1, "at Sr {sr:.3} the wetting suction is {:.3} kPa above the drying one", -g);
    }
    let upper: Vec<f64> = gaps.iter().filter(|p| p.0 >= 0.55).map(|p| p.1).collect();
    assert!(!upper.is_empty(), "no wetting state at Sr >= 0.55 within the drying branch: {gaps:?}");
    let mean = upper.iter().sum::<f64>() / upper.len() as f64;
    println!("mean suction gap drying - wetting at Sr >= 0.55: {mean:+.3} kPa over {} states", upper.len());
    assert!(mean >= 0.2, "drying suction only {mean:+.3} kPa above wetting at Sr >= 0.55");
    // Each branch is a retention curve: the suction rises as the sample dries, within
    // 0.05 kPa on wetting. Drying is volume-controlled, so air entering a pore in a Haines
    // jump may leave the suction lower after it than before, by the size of one jump
    // (0.25 and 0.33 kPa in the full loop of docs/hysteresis.md, 0.19 kPa at Sr 0.62 in the
    // default run): bound 0.35 kPa; and the driest drying state holds the highest suction.
    for (name, b, jump) in [("drying", &pd, 0.35), ("wetting", &pw, 0.05)] {
        let mut p = b.clone();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in p.windows(2) {
            assert!(w[1].1 < w[0].1 + jump, "{name}: suction {} kPa at Sr {} but {} kPa at Sr {}", w[0].1, w[0].0, w[1].1, w[1].0);
        }
        assert!(p.iter().all(|q| q.1 <= p[0].1), "{name}: the suction at the lowest Sr {:?} is not the highest: {p:?}", p[0]);
    }
    // The relaxations after the start converged (suction, interfaces, flow, grains), within
    // --relax-max. The start is cut at --start-relax-max, after its water has left the
    // metastable bulges over the sample's surface, while its menisci still creep.
    for r in rs.iter().skip(1) {
        assert_eq!(r["converged"], "1", "point {} did not converge in {} steps", r["point"], r["relax_steps"]);
    }
    // p_cap follows the suction (paper Fig. 4: drying above wetting): at the same wetting
    // states, eq. 11 on the drying branch is higher by 0.05 kPa on average at least
    // (measured +0.09 and +0.24 kPa; the first default's branches agreed within 0.035).
    let mut pc = dry.iter().map(|r| (num(r, "saturation"), num(r, "p_cap_kpa"))).collect::<Vec<_>>();
    pc.insert(0, (start, num(&rs[0], "p_cap_kpa")));
    let pc_gaps: Vec<f64> = wet
        .iter()
        .filter(|r| num(r, "saturation") >= 0.55)
        .filter_map(|r| interp(&pc, num(r, "saturation")).map(|d| d - num(r, "p_cap_kpa")))
        .collect();
    let pc_mean = pc_gaps.iter().sum::<f64>() / pc_gaps.len().max(1) as f64;
    println!("mean p_cap gap drying - wetting at Sr >= 0.55: {pc_mean:+.3} kPa over {} states", pc_gaps.len());
    assert!(!pc_gaps.is_empty() && pc_mean >= 0.05, "p_cap on drying only {pc_mean:+.3} kPa above wetting");
    // The peak of p_cap is higher on drying than on wetting (paper: 3.05 and 2.37 kPa).
    let peak = |b: &[&std::collections::HashMap<String, String>]| b.iter().map(|r| num(r, "p_cap_kpa")).fold(f64::MIN, f64::max);
    let (pd_max, pw_max) = (peak(&dry), peak(&wet));
    println!("p_cap peak: drying {pd_max:.3} kPa, wetting {pw_max:.3} kPa");
    assert!(pd_max > pw_max, "p_cap peaks at {pd_max} kPa on drying, {pw_max} kPa on wetting");
    for f in ["fig3_suction.png", "fig4_pcap.png", "fig5_topology.png", "frames.csv", "relax.csv"] {
        let m = std::fs::metadata(dir.path().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.len() > 100, "{f} is nearly empty");
    }
    let frames = std::fs::read_to_string(dir.path().join("frames.csv")).expect("frames.csv");
    for l in frames.lines().skip(1) {
        let file = l.split(',').nth(3).expect("file column");
        assert!(dir.path().join(file).exists(), "frames.csv names {file}, which is not there");
    }
}

// The first default path (water box 1 lu inside the walls, shifts of ~0.15 in Sr) with every
// relaxation cut at 300 steps: the resume must reproduce a state caught mid-way.
const SMALL: [&str; 18] = [
    "--grains",
    "12",
    "--margin-lu",
    "3",
    "--relax-max",
    "300",
    "--start-relax-max",
    "300",
    "--relax-every",
    "100",
    "--max-points",
    "3",
    "--vtk-at",
    "",
    "--inset-lu",
    "1",
    "--dsr",
    "0.15",
];

#[test]
fn a_resumed_run_continues_as_the_uninterrupted_one() {
    let through = tempfile::tempdir().expect("tempdir");
    let stopped = tempfile::tempdir().expect("tempdir");
    let limit = Duration::from_secs(900);
    let a = through.path().to_str().expect("utf-8");
    let b = stopped.path().to_str().expect("utf-8");
    let (ok, log) = hysteresis(&[&["--out", a][..], &SMALL[..]].concat(), limit);
    assert!(ok, "uninterrupted run failed:\n{log}");
    let (ok, log) = hysteresis(&[&["--out", b, "--stop-after", "2"][..], &SMALL[..]].concat(), limit);
    assert!(ok, "stopped run failed:\n{log}");
    assert_eq!(rows(&stopped.path().join("hysteresis.csv")).len(), 2, "the stopped run should have 2 points:\n{log}");
    // The stopped run's folder is moved before the resume: the run goes on where its
    // checkpoint now is, not in the folder its options.json names.
    let moved_root = tempfile::tempdir().expect("tempdir");
    let moved = moved_root.path().join("moved");
    std::fs::rename(stopped.path(), &moved).expect("moving the stopped run");
    let (ok, log) = hysteresis(&["--resume", moved.to_str().expect("utf-8")], limit);
    assert!(ok, "resumed run failed:\n{log}");
    assert!(log.contains("resuming"), "{log}");
    assert!(!stopped.path().exists(), "the resumed run wrote into the stopped run's old folder");
    assert_eq!(rows(&through.path().join("hysteresis.csv")).len(), 3);
    assert_eq!(rows(&moved.join("hysteresis.csv")).len(), 3, "the resumed run should end with 3 points");
    // Bit for bit, but for the wall-clock columns.
    for (file, wall) in
        [("hysteresis.csv", "wall_s"), ("relax.csv", ""), ("frames.csv", ""), ("history.csv", "wall_time_s"), ("grains.csv", "")]
    {
        let (ra, rb) = (rows(&through.path().join(file)), rows(&moved.join(file)));
        assert_eq!(ra.len(), rb.len(), "{file}: {} rows uninterrupted, {} resumed", ra.len(), rb.len());
        for (i, (x, y)) in ra.iter().zip(&rb).enumerate() {
            for (k, v) in x {
                if k != wall {
                    assert_eq!(Some(v), y.get(k), "{file} row {i} column {k}: uninterrupted vs resumed");
                }
            }
        }
    }
}

/// The first two states of `--medium` (start and one drying step) with relaxations cut at
/// 250 steps: the preset's sample and grid are those it states, and its outputs are there
/// and physical.
#[test]
fn a_slice_of_the_medium_preset_is_physical() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().to_str().expect("utf-8 path");
    let args = [
        "--medium",
        "--out",
        out,
        "--start-relax-max",
        "250",
        "--relax-max",
        "250",
        "--relax-every",
        "125",
        "--max-points",
        "2",
        "--vtk-at",
        "",
    ];
    let t = Instant::now();
    let (ok, log) = hysteresis(&args, Duration::from_secs(900));
    println!("{log}\n[medium slice: {:.0} s]", t.elapsed().as_secs_f64());
    assert!(ok, "hysteresis.py --medium failed:\n{log}");
    let opts: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("options.json")).expect("options.json")).expect("json");
    assert_eq!((opts["grains"].as_u64(), opts["dx"].as_f64()), (Some(50), Some(5e-6)), "the preset's sample: {opts}");
    // One line per path step, with the ETA.
    assert_eq!(log.lines().filter(|l| l.contains(" Sr ") && l.contains("ETA")).count(), 2, "progress lines:\n{log}");
    let rs = rows(&dir.path().join("hysteresis.csv"));
    assert_eq!(rs.len(), 2, "start and one drying step");
    let (s0, s1) = (num(&rs[0], "saturation"), num(&rs[1], "saturation"));
    // The water box fills the walls' box less half a node: Sr starts near the paper's 0.96
    // (0.952 measured); one drying step of --dsr 0.15 at most, the shift capped at 1 lu.
    assert!(s0 > 0.9 && s0 < 1.0, "start Sr {s0}");
    assert!(s1 < s0 && s1 > s0 - 0.3, "drying took Sr from {s0} to {s1}");
    for r in &rs {
        for k in ["suction_kpa", "p_cap_kpa", "p_cap_grain_kpa", "porosity", "largest_cluster_share"] {
            assert!(num(r, k).is_finite(), "point {}: {k} = {}", r["point"], r[k]);
        }
        assert!(num(r, "clusters") >= 1.0, "point {}: no water cluster", r["point"]);
        // Eq. 11 against the grain-force form, as in the default run (measured 0.372 / 0.388
        // and 0.360 / 0.364 kPa at 500 and 2,500 steps).
        let (a, b) = (num(r, "p_cap_kpa"), num(r, "p_cap_grain_kpa"));
        assert!((a - b).abs() <= 0.05 + 0.05 * a.abs().max(b.abs()), "point {}: p_cap {a} vs {b} kPa", r["point"]);
        let por = num(r, "porosity");
        assert!(por > 0.3 && por < 0.6, "point {}: porosity {por}", r["point"]);
        // One cluster holds at least the median's share; the bubbles hold part of the air.
        let median = num(r, "cluster_median_share");
        assert!(median > 0.0 && median <= 1.0 + 1e-9, "point {}: cluster_median_share {median}", r["point"]);
        let bubbles = num(r, "bubble_air_share");
        assert!((0.0..1.0).contains(&bubbles), "point {}: bubble_air_share {bubbles}", r["point"]);
    }
    // components.csv: the counted components of the last point's analysis are its clusters
    // and (after the main air body) its bubbles.
    let comps = rows(&dir.path().join("components.csv"));
    let steps: std::collections::BTreeSet<u64> = comps.iter().map(|c| c["step"].parse().expect("step")).collect();
    assert!(steps.len() >= 2, "components.csv has {} analyses", steps.len());
    let last = *steps.last().expect("a step");
    let counted = |kind: &str| comps.iter().filter(|c| c["step"] == last.to_string() && c["kind"] == kind && c["counted"] == "1").count();
    assert_eq!(counted("water") as f64, num(&rs[1], "clusters"), "the last analysis's clusters");
    assert_eq!((counted("air").max(1) - 1) as f64, num(&rs[1], "bubbles"), "the last analysis's bubbles");
    for f in ["fig3_suction.png", "fig4_pcap.png", "fig5_topology.png", "fig6_sizes.png", "relax.csv"] {
        let m = std::fs::metadata(dir.path().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(m.len() > 100, "{f} is nearly empty");
    }
}

#[test]
fn bad_options_are_refused_before_any_work() {
    for (args, says) in [
        (&["--sr-min", "0.9", "--sr-max", "0.5"][..], "--sr-min"),
        (&["--d-min", "-1"][..], "--d-min"),
        (&["--dxi", "50"][..], "--dxi"),
        (&["--suction-tol", "-1"][..], "--suction-tol"),
        (&["--start-relax-max", "0"][..], "--start-relax-max"),
        (&["--air-density", "-1"][..], "--air-density"),
        (&["--resume", "/nonexistent/run"][..], "--resume"),
        (&["--paper", "--medium"][..], "--medium"),
    ] {
        let t = Instant::now();
        let (ok, log) = hysteresis(args, Duration::from_secs(120));
        assert!(!ok, "{args:?} was accepted:\n{log}");
        assert!(log.contains(says), "{args:?}: the error does not name {says}:\n{log}");
        assert!(t.elapsed() < Duration::from_secs(60), "{args:?}: refused only after {:?}", t.elapsed());
    }
}

#[test]
fn grains_at_the_real_density_stay_stable_at_odd_and_even_exchange_intervals() {
    // scripts/grain_stability.py: the default sample at the paper's density and inertia,
    // coupled for 500 LBM steps from its start (the water box retreating into the throats,
    // grains at up to ~0.15 m/s), with exchanges of 4 and 5 LBM steps. With the loads of
    // the interval's last step alone, 5 steps blew up in every sample tried (a pair in
    // contact oscillating at the exchange frequency, up to 0.6 m/s, then the Mach guard at
    // step 380) and 4 steps did not (largest grain speed 0.143 m/s); with the loads averaged
    // (the last two steps, 0.124 and 0.143 m/s measured; the interval mean since) both move
    // their grains alike. Bound:
    // both stable, the fastest grain under 0.3 m/s (twice the stable runs, half the
    // unstable one's speed at failure).
    let dir = tempfile::tempdir().expect("tempdir");
    let points = grain_stability(dir.path(), "map", &["--exchange-steps", "4,5", "--steps", "500"], Duration::from_secs(600));
    for p in &points {
        let ex = &p["exchange_steps"];
        assert_eq!(p["stable"], serde_json::Value::Bool(true), "exchange of {ex} LBM steps: {}", p["what"]);
        let v = p["max_speed"].as_f64().expect("max_speed").max(p["max_surface_speed"].as_f64().expect("max_surface_speed"));
        assert!(v < 0.3, "exchange of {ex} LBM steps: a grain reached {v} m/s");
    }
}

/// Runs scripts/grain_stability.py with `args` (the server's output under `dir`) within
/// `limit` and returns its points.
fn grain_stability(dir: &std::path::Path, tag: &str, args: &[&str], limit: Duration) -> Vec<serde_json::Value> {
    let json = dir.join(format!("{tag}.json"));
    let child = common::yade::spawn(
        common::yade::command("scripts/grain_stability.py")
            .args(args)
            .arg("--out")
            .arg(dir.join(format!("server-{tag}")))
            .arg("--json")
            .arg(&json)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let o = common::yade::output_within(child, limit);
    let log = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "grain_stability.py {args:?} failed:\n{log}");
    let points: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("json");
    let points = points.as_array().expect("a list of points").clone();
    for p in &points {
        println!("{tag}: {p}");
    }
    points
}

/// How long one free-grain point of grain_stability.py may take (about 5 s here).
const FREE_LIMIT: Duration = Duration::from_secs(300);

#[test]
fn an_exchange_interval_a_free_grain_cannot_hold_is_refused_and_the_longest_allowed_is_stable() {
    // The stability criterion of the explicit coupling (lbmdem.coupling.check_stability,
    // docs/model.md "Coupling stability"): a grain of the paper's density (2600 kg/m^3,
    // R = 50 um) set moving at 0.05 m/s, or spinning at that surface speed, in still water
    // (grain_stability.py --sample free). Measured: 200 LBM steps per exchange turn its
    // speed over and grow it past the start's within 400 steps, in translation and in
    // rotation; the check must refuse them, name the limit and the longest stable interval,
    // and at that interval (78 steps, set by the rotation) both motions must only slow
    // down: never faster than the start (a free grain in still water only loses speed).
    let dir = tempfile::tempdir().expect("tempdir");
    let free = ["--sample", "free", "--steps", "800"];
    let unchecked = grain_stability(dir.path(), "unchecked", &[&free[..], &["--exchange-steps", "200"]].concat(), FREE_LIMIT);
    assert_eq!(unchecked[0]["stable"], serde_json::Value::Bool(false), "200 steps without the check: {}", unchecked[0]);
    let refused = grain_stability(dir.path(), "refused", &[&free[..], &["--check", "--exchange-steps", "200"]].concat(), FREE_LIMIT);
    let what = refused[0]["what"].as_str().expect("what").to_string();
    assert!(refused[0]["refused"] == serde_json::Value::Bool(true) && what.contains("stable limit 1.3"), "200 steps: {what}");
    let longest: u64 = what
        .split("lbm_steps <= ")
        .nth(1)
        .and_then(|s| s.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no longest stable interval in: {what}"));
    assert!((20..200).contains(&longest), "longest stable interval {longest} steps: {what}");
    let n = longest.to_string();
    for spin in [false, true] {
        let mut args = [&free[..], &["--check", "--exchange-steps", &n]].concat();
        if spin {
            args.push("--spin");
        }
        let p = &grain_stability(dir.path(), if spin { "spin" } else { "move" }, &args, FREE_LIMIT)[0];
        assert_eq!(p["refused"], serde_json::Value::Bool(false), "{n} steps (spin {spin}) refused: {}", p["what"]);
        assert_eq!(p["stable"], serde_json::Value::Bool(true), "{n} steps (spin {spin}): {}", p["what"]);
    }
}
