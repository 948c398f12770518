//! `lbm-server serve --session ID`: serve one coupled session to a DEM code over iceoryx2
//! (normally started by the `lbmdem` Python module, not by hand).

use lbm_server::backend::Backend;
use lbm_server::server::{serve, ServeOptions};
use std::time::Duration;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Session id (1-64 of A-Z a-z 0-9 - _); the DEM side connects with the same id.
    #[arg(long)]
    pub session: String,
    /// Solver backend (default: $LBM_BACKEND, else auto).
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Seconds to wait for the DEM's hello before giving up.
    #[arg(long, default_value_t = 60.0)]
    pub hello_timeout_s: f64,
    /// Exit when the process with this id stops being our parent (set by lbmdem, which
    /// spawns the server, so that the server dies with YADE).
    #[arg(long)]
    pub parent_pid: Option<u32>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.hello_timeout_s > 0.0 && args.hello_timeout_s.is_finite()) {
        anyhow::bail!("--hello-timeout-s must be a positive number of seconds, got {}", args.hello_timeout_s);
    }
    let options = ServeOptions {
        session: args.session,
        backend: args.backend.unwrap_or_else(Backend::from_env),
        hello_timeout: Duration::from_secs_f64(args.hello_timeout_s),
        parent_pid: args.parent_pid,
    };
    let s = serve(&options)?;
    eprintln!("session {} ended after {} requests, {} LBM steps: {}", options.session, s.requests, s.lbm_steps, s.goodbye);
    eprintln!("session {} wall time: {}", options.session, s.timings);
    Ok(())
}
