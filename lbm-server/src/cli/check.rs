//! `lbm-server check SCENE.toml`: validate only, allocate nothing.

use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scene file (TOML, SI units).
    pub scene: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = super::load_scene(&args.scene)?;
    println!("{}: valid", args.scene.display());
    println!("{}", scene.numbers);
    Ok(())
}
