//! The C interface (protocol/capi: liblbmdem_c.so and lbmdem.h) as a C DEM code uses it:
//! the example protocol/capi/examples/pair.c is compiled here with the system's C compiler
//! against the header and the library of this build, and run against this build's server.
//!
//! - fixed grains: the C code receives exactly the force of the standalone run of the same
//!   scene (bit for bit, as YADE does in yade_e2e.rs), the bridge pulls each grain towards
//!   the other, and the fluid clock stays within dt/2 of the DEM's;
//! - free grains: the bridge pulls them together, with equal and opposite forces;
//! - a server killed mid-run makes the C call fail within 5 s with the reason, a stopped one
//!   after the stall timeout, and a killed C program takes its server with it within 5 s,
//!   leaving nothing in shared memory (the faults of yade_e2e.rs and serve.rs);
//! - bad input (an unknown scene key, a missing server, a missing scene file) fails
//!   `lbmdem_open` with a message that names it, before any fluid work;
//! - lbmdem.h agrees with the library: the reply's size and field offsets are the wire's
//!   ReplyHeader's, the protocol versions match, and an options struct of another size is
//!   refused by name; the benchmark example builds and times exchanges.

mod common;

use common::pair::{CENTRES, RADIUS, SCENE};
use common::process::{self, spawn_open, Opened, Says};
use common::yade::{output_within, repo};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

const SERVER: &str = env!("CARGO_BIN_EXE_lbm-server");

/// The folder of this build's liblbmdem_c.so: lbmdem-capi is a dev-dependency, so cargo
/// has built it, as a dependency, into target/<profile>/deps beside this test.
fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    let dir = exe.parent().expect("target/<profile>/deps").to_path_buf();
    assert!(dir.join("liblbmdem_c.so").is_file(), "no liblbmdem_c.so in {} (cargo build -p lbmdem-capi)", dir.display());
    dir
}

/// pair.c compiled into `dir` (warnings are errors: the example is what users copy).
fn build_example(dir: &Path) -> PathBuf {
    build(dir, "pair")
}

/// protocol/capi/examples/`name`.c compiled into `dir`/`name`.
fn build(dir: &Path, name: &str) -> PathBuf {
    compile(dir, name, &repo().join(format!("protocol/capi/examples/{name}.c")))
}

/// The C file `source` compiled against lbmdem.h and liblbmdem_c into `dir`/`name`.
fn compile(dir: &Path, name: &str, source: &Path) -> PathBuf {
    let exe = dir.join(name);
    let lib = library_dir();
    let o = Command::new("cc")
        .args(["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(repo().join("protocol/capi/include"))
        .arg(source)
        .arg("-L")
        .arg(&lib)
        .arg("-llbmdem_c")
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run cc ({e}): install a C compiler (apt-get install gcc)"));
    assert!(o.status.success(), "{name}.c does not compile:\n{}", String::from_utf8_lossy(&o.stderr));
    exe
}

struct Example {
    _dir: tempfile::TempDir,
    exe: PathBuf,
    scene: PathBuf,
    csv: PathBuf,
}

fn example(scene: &str) -> Example {
    let dir = tempfile::tempdir().expect("tempdir");
    let exe = build_example(dir.path());
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, scene).expect("scene");
    let csv = dir.path().join("pair.csv");
    Example { _dir: dir, exe, scene: path, csv }
}

impl Example {
    fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new(&self.exe);
        c.arg(&self.scene).arg(&self.csv).args(args).env("LBMDEM_SERVER", SERVER);
        c.stdout(Stdio::piped()).stderr(Stdio::piped());
        c
    }

    fn run(&self, args: &[&str]) -> Output {
        let child = self.command(args).spawn().expect("spawn pair");
        output_within(child, Duration::from_secs(300))
    }

    /// The CSV rows as numbers, by column name.
    fn rows(&self) -> Vec<std::collections::HashMap<String, f64>> {
        let text = std::fs::read_to_string(&self.csv).expect("pair.csv");
        let mut lines = text.lines();
        let head: Vec<String> = lines.next().expect("header").split(',').map(str::to_string).collect();
        lines.map(|l| head.iter().cloned().zip(l.split(',').map(|v| v.parse::<f64>().expect("number"))).collect()).collect()
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn c_example_with_fixed_grains_gets_the_standalone_force_bit_for_bit() {
    let ex = example(SCENE);
    let o = ex.run(&["--fixed", "--iterations", "400", "--substeps", "20"]);
    assert!(o.status.success(), "pair failed: {}", stderr(&o));
    let rows = ex.rows();
    assert_eq!(rows.len(), 20, "one row per exchange");
    let last = rows.last().expect("rows");
    let dt_lbm = last["fluid_time_s"] / last["lbm_steps_total"];
    let dt_dem = 0.5 * RADIUS / (1e6f64 / 2600.0).sqrt();
    for r in &rows {
        let end = r["time_s"] + 20.0 * dt_dem;
        assert!((r["fluid_time_s"] - end).abs() <= 0.5 * dt_lbm * (1.0 + 1e-9), "fluid clock {} vs DEM {end}", r["fluid_time_s"]);
    }
    // The grains sit where pair.c puts them by default: as common::pair::CENTRES.
    assert!((last["gap_m"] - (CENTRES[1][0] - CENTRES[0][0] - 2.0 * RADIUS)).abs() < 1e-12);
    let interval = last["lbm_steps_total"] - rows[rows.len() - 2]["lbm_steps_total"];
    let want = common::standalone_loads(SCENE, &CENTRES, RADIUS, last["lbm_steps_total"] as u64, interval as u64);
    for i in 0..2 {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            let got = last[&format!("f{axis}{i}")];
            let w = want.force_n[i][a];
            // %.17g in the CSV round-trips f64 exactly.
            assert!(got == w, "grain {i} axis {axis}: C received {got:e} N, standalone {w:e} N");
        }
    }
    assert!(last["fx0"] > 0.0 && last["fx1"] < 0.0, "the bridge pulls each grain towards the other");
}

#[test]
fn c_example_with_free_grains_is_pulled_together_by_equal_and_opposite_forces() {
    // The water books overcount for moving wet grains (docs/validation.md section 7), as in
    // scripts/capillary_pair.py.
    let ex = example(&format!("{SCENE}\n[guards]\nmax_mass_drift = 10\n"));
    // 10 DEM steps per exchange: at 20 the rattle below moved a grain 1.109 lu between two
    // repaints, and the server refuses more than 1 lu.
    let o = ex.run(&["--iterations", "600", "--substeps", "10", "--gap", "10e-6"]);
    assert!(o.status.success(), "pair failed: {}", stderr(&o));
    let rows = ex.rows();
    let gap0 = rows[0]["gap_m"];
    // Measured (at 20 DEM steps per exchange; at 10 the closest gap is -0.8 um and the gap
    // changes by at most 3 um in one exchange): contact within 40 iterations, then the
    // undamped contact spring rattles the pair at gaps of 0-6.5 um (2 um on average) while
    // the bridge holds it: a pair let go would drift back past its starting gap.
    let closest = rows.iter().map(|r| r["gap_m"]).fold(f64::INFINITY, f64::min);
    let step = rows.windows(2).map(|w| (w[1]["gap_m"] - w[0]["gap_m"]).abs()).fold(0.0, f64::max);
    println!("{} exchanges: closest gap {closest:.2e} m, largest change of the gap in one exchange {step:.2e} m", rows.len());
    assert!(closest < 0.2 * gap0, "closest gap {closest:e} m from {gap0:e} m: not pulled together");
    assert!(rows[5..].iter().all(|r| r["gap_m"] < 0.8 * gap0), "the bridge lets the pair go");
    let late = &rows[rows.len() / 2..];
    let mean = late.iter().map(|r| r["gap_m"]).sum::<f64>() / late.len() as f64;
    assert!(mean < 0.3 * gap0, "mean gap {mean:e} m over the second half: the bridge does not hold the pair");
    // The bridge pulls at the start and all through the held second half; in between, while
    // the pair closes at up to ~0.1 m/s, the water's resistance to the approach (drag and
    // the squeezed gap, in the interval's mean load) can outweigh the pull at an exchange.
    assert!(rows[0]["fx0"] > 0.0 && rows[0]["fx1"] < 0.0, "the start's bridge must pull: {:?}", rows[0]);
    assert!(late.iter().all(|r| r["fx0"] > 0.0 && r["fx1"] < 0.0), "the held bridge must pull");
    for r in &rows {
        let (f0, f1) = (r["fx0"], r["fx1"]);
        // Newton's third law through the fluid: the pair and its bridge are mirror images.
        assert!((f0 + f1).abs() < 0.01 * f0.abs(), "{f0:e} + {f1:e}");
    }
}

/// pair.c running until killed, once its session is open (it prints "session ID, server
/// pid N," on stderr).
fn open_forever(ex: &Example, env: &[(&str, &str)]) -> Opened {
    let mut c = ex.command(&["--iterations", "100000000", "--fixed"]);
    c.envs(env.iter().copied());
    let field = |seen: &str, name: &str| seen.split(name).nth(1).and_then(|r| r.split_once(',')).map(|(v, _)| v.trim().to_string());
    let o = spawn_open(c, Says::Stderr, |seen| Some((field(seen, "session ")?, field(seen, "server pid ")?)));
    std::thread::sleep(Duration::from_millis(500));
    o
}

#[test]
fn a_killed_server_fails_the_c_call_within_5_s_with_the_reason() {
    let ex = example(SCENE);
    process::kill_server_and_expect_an_error(open_forever(&ex, &[]), "lbmdem_exchange");
}

#[test]
fn a_stopped_server_fails_the_c_call_after_the_stall_timeout() {
    let ex = example(SCENE);
    process::stop_server_and_expect_a_stall_error(open_forever(&ex, &[("LBMDEM_STALL_TIMEOUT_S", "1")]), "lbmdem_exchange");
}

#[test]
fn a_killed_c_program_ends_its_server_within_5_s_without_leftovers() {
    let ex = example(SCENE);
    process::kill_and_expect_the_server_gone(open_forever(&ex, &[]));
}

#[test]
fn bad_input_fails_lbmdem_open_with_a_message_that_names_it() {
    let ex = example(&format!("{SCENE}\n[fluid_typo]\nx = 1\n"));
    let o = ex.run(&["--fixed", "--iterations", "1"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("lbmdem_open") && e.contains("fluid_typo"), "unknown key not named: {e}");

    let ex = example(SCENE);
    let o = ex.command(&["--fixed"]).env("LBMDEM_SERVER", "/nonexistent/lbm-server").output().expect("run");
    assert!(!o.status.success());
    assert!(stderr(&o).contains("LBMDEM_SERVER=/nonexistent/lbm-server is not an executable file"), "{}", stderr(&o));

    // A scene that is neither TOML text nor a readable file.
    let o = Command::new(&ex.exe).arg("/nonexistent/scene.toml").arg(&ex.csv).env("LBMDEM_SERVER", SERVER).output().expect("run");
    assert!(stderr(&o).contains("cannot read the scene \"/nonexistent/scene.toml\""), "{}", stderr(&o));
}

#[test]
fn the_header_matches_the_library_and_a_foreign_options_struct_is_refused() {
    // What a C caller built against another lbmdem.h would get wrong: the reply's layout
    // (the wire's ReplyHeader, 720 bytes: protocol/src/wire.rs), the protocol version, and
    // the options struct (its `size` field guards it).
    let dir = tempfile::tempdir().expect("tempdir");
    let source = dir.path().join("layout.c");
    std::fs::write(
        &source,
        r#"#include <lbmdem.h>
#include <stdio.h>
#include <stddef.h>
int main(void) {
    printf("%zu %zu %u %u\n", sizeof(lbmdem_reply), lbmdem_reply_size(), LBMDEM_PROTOCOL_VERSION, lbmdem_protocol_version());
    printf("%zu %zu %zu %zu %zu\n", offsetof(lbmdem_reply, lbm_steps_total), offsetof(lbmdem_reply, fluid_time_s),
           offsetof(lbmdem_reply, analysis_fresh), offsetof(lbmdem_reply, pressure_spread_pa), offsetof(lbmdem_reply, message));
    lbmdem_options o;
    lbmdem_options_init(&o);
    o.size = 8;
    uint64_t id = 0;
    double r = 1e-5, x[3] = {0, 0, 0};
    lbmdem_session *s = lbmdem_open("[domain]\n", 1, &id, &r, NULL, x, NULL, NULL, &o);
    printf("%s\n%s\n", s ? "opened" : "refused", lbmdem_last_error());
    return 0;
}
"#,
    )
    .expect("layout.c");
    let exe = compile(dir.path(), "layout", &source);
    let o = Command::new(&exe).env("LBMDEM_SERVER", SERVER).output().expect("layout");
    let out = String::from_utf8_lossy(&o.stdout);
    let mut lines = out.lines();
    let sizes: Vec<u64> = lines.next().expect("sizes").split_whitespace().map(|v| v.parse().expect("number")).collect();
    let reply = std::mem::size_of::<protocol::wire::ReplyHeader>() as u64;
    assert_eq!(sizes, vec![reply, reply, protocol::PROTOCOL_VERSION as u64, protocol::PROTOCOL_VERSION as u64], "{out}");
    use protocol::wire::ReplyHeader as R;
    let offsets: Vec<usize> = lines.next().expect("offsets").split_whitespace().map(|v| v.parse().expect("number")).collect();
    let want = [
        std::mem::offset_of!(R, lbm_steps_total),
        std::mem::offset_of!(R, fluid_time_s),
        std::mem::offset_of!(R, analysis_fresh),
        std::mem::offset_of!(R, pressure_spread_pa),
        std::mem::offset_of!(R, message),
    ];
    assert_eq!(offsets, want, "lbmdem_reply's fields sit where ReplyHeader's do");
    assert_eq!(lines.next(), Some("refused"), "{out}");
    let e = lines.next().unwrap_or_default();
    assert!(e.contains("options.size is 8") && e.contains("lbmdem.h"), "{e}");
}

#[test]
fn the_c_benchmark_times_exchanges_that_do_no_fluid_step() {
    // scripts/bench_coupling_lammps.py --c-bench runs it at 100-3,750 grains; here the two
    // grains of the pair, to keep it building and honest: every exchange covers so little
    // time that the fluid does not step, and the times are positive.
    let dir = tempfile::tempdir().expect("tempdir");
    let exe = build(dir.path(), "bench");
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, SCENE).expect("scene");
    let grains = dir.path().join("grains.txt");
    std::fs::write(&grains, CENTRES.iter().map(|c| format!("{:e} {:e} {:e} {RADIUS:e}\n", c[0], c[1], c[2])).collect::<String>())
        .expect("grains");
    let o = Command::new(&exe).arg(&scene).arg(&grains).args(["2", "10"]).env("LBMDEM_SERVER", SERVER).output().expect("bench");
    assert!(o.status.success(), "bench failed: {}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let v: Vec<f64> = out.split_whitespace().map(|x| x.parse().expect("number")).collect();
    assert_eq!(v.len(), 3, "{out}");
    assert!(v[0] > 0.0 && v[1] > 0.0 && v[2] == 10.0, "ipc {} ms, server {} ms, {} of 10 exchanges without a step", v[0], v[1], v[2]);
}
