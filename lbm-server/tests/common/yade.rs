//! Running YADE from the tests, as a user would: `yade -n -x SCRIPT ARGS`, from / so that
//! YADE imports the installed lbmdem (scripts/build_plugin.sh), not yade-plugin/python, with
//! this build's server named through $LBMDEM_SERVER.

use std::path::PathBuf;
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("repo root").to_path_buf()
}

/// `yade -n -x script` (a path in the repository), ready for its arguments.
pub fn command(script: &str) -> Command {
    let mut c = Command::new("yade");
    c.arg("-n").arg("-x").arg(repo().join(script));
    c.current_dir("/").env("LBMDEM_SERVER", env!("CARGO_BIN_EXE_lbm-server"));
    c
}

/// Spawn `c`, or panic with the install hint.
pub fn spawn(c: &mut Command) -> Child {
    c.spawn().unwrap_or_else(|e| panic!("cannot run yade ({e}): install it (apt-get install yade)"))
}

/// The child's output, or a panic with what it printed (after killing it and the server it
/// started) if it runs longer than `limit`.
pub fn output_within(mut child: Child, limit: Duration) -> Output {
    let t = Instant::now();
    while child.try_wait().expect("try_wait").is_none() {
        if t.elapsed() > limit {
            // The server is its child: kill it too (it would also notice its parent's death).
            let _ = Command::new("pkill").args(["-9", "-P", &child.id().to_string()]).status();
            let _ = child.kill();
            let o = child.wait_with_output().expect("output");
            panic!(
                "still running after {limit:?}; stdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}
