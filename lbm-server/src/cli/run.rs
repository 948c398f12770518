//! `lbm-server run SCENE.toml --out DIR [--backend gpu|cpu] [--checkpoint-every-steps N]
//! [--resume]`.

use anyhow::Context;
use lbm_server::backend::Backend;
use lbm_server::run::{run_scene, RunOptions};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (TOML, SI units).
    pub scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Solver backend (default: $LBM_BACKEND, else auto).
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Do not draw a progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Write DIR/checkpoint.lbm every N steps (0: never).
    #[arg(long, default_value_t = 0)]
    pub checkpoint_every_steps: u64,
    /// Continue from DIR/checkpoint.lbm (the scene may change only [output], [guards] and
    /// the initial [[water]]); history.csv and grains.csv keep their rows up to its step.
    #[arg(long)]
    pub resume: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = super::load_scene(&args.scene)?;
    let backend = args.backend.unwrap_or_else(Backend::from_env);
    eprintln!("{}", scene.numbers);
    let options = RunOptions { progress: !args.no_progress, checkpoint_every_steps: args.checkpoint_every_steps, resume: args.resume };
    let s = match run_scene(&scene, &args.out, backend, &options) {
        Ok(s) => s,
        // Refused before the run started: no summary.json was written.
        Err(e @ lbm_server::run::RunError::Checkpoint(_)) => {
            return Err(e).with_context(|| format!("run of {} failed", args.scene.display()))
        }
        Err(e) => {
            return Err(e)
                .with_context(|| format!("run of {} failed (see {})", args.scene.display(), args.out.join("summary.json").display()))
        }
    };
    println!(
        "done: {} steps on {} in {:.1} s ({:.2} MLUPS); water volume change {:+.3e}; output in {}",
        s.steps,
        s.backend,
        s.wall_time_s,
        s.mlups,
        s.final_diagnostics.water_volume_change_rel,
        s.out_dir.display()
    );
    Ok(())
}
