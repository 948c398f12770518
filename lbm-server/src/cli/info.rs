//! `lbm-server info [--scene FILE]`: what hardware there is, and what a scene needs.

use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Also print the derived lattice numbers of this scene.
    #[arg(long)]
    pub scene: Option<PathBuf>,
}

/// One line per adapter with its limits.
// GPU: replace the body with `lbm_server::gpu::describe_adapters()` once the gpu module lands.
fn adapters() -> Vec<String> {
    vec!["no GPU backend in this build yet (the CPU reference solver is available: --backend cpu)".to_string()]
}

pub fn run(args: Args) -> anyhow::Result<()> {
    println!("lbm-server {}", env!("CARGO_PKG_VERSION"));
    println!("adapters:");
    for a in adapters() {
        println!("  {a}");
    }
    if let Some(path) = &args.scene {
        let scene = super::load_scene(path)?;
        println!("scene {}:", path.display());
        println!("{}", scene.numbers);
    }
    Ok(())
}
