//! `lbm-server check SCENE.toml [--backend auto|gpu|cpu|reference]`: validate the scene and
//! the memory plan `run` would make on that backend, allocating nothing.

use lbm_server::backend::Backend;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (TOML, SI units).
    pub scene: PathBuf,
    /// Backend whose memory plan is checked (default: $LBM_BACKEND, else auto).
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = super::load_scene(&args.scene)?;
    let (backend, why) = args.backend.unwrap_or_else(Backend::from_env).resolve();
    lbm_server::backend::check_capacity(scene.dims(), &scene.params, backend)
        .map_err(|e| anyhow::anyhow!("invalid scene {}: {e:#}", args.scene.display()))?;
    println!("{}: valid (memory plan checked for the {} backend: {why})", args.scene.display(), format!("{backend:?}").to_lowercase());
    println!("{}", scene.numbers);
    Ok(())
}
