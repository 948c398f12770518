//! `lbm-server info [--scene FILE]`: what hardware there is, and what a scene needs.

use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Also print the derived lattice numbers of this scene.
    #[arg(long)]
    pub scene: Option<PathBuf>,
}

/// One line per adapter with its limits.
// GPU: the adapter list comes from the gpu module (wgpu enumeration; lavapipe counts too).
fn adapters() -> Vec<String> {
    let list: Vec<String> = lbm_server::gpu::describe_adapters().iter().map(|a| a.to_string()).collect();
    if list.is_empty() {
        vec!["none found (install mesa-vulkan-drivers for lavapipe, or use --backend cpu)".to_string()]
    } else {
        list
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    println!("lbm-server {}", env!("CARGO_PKG_VERSION"));
    println!("adapters:");
    for a in adapters() {
        println!("  {a}");
    }
    match lbm_server::gpu::shared_context() {
        Ok(ctx) => println!("chosen backend: gpu on {} (LBM_ADAPTER=<name> picks another; --backend cpu runs the f64 reference)", ctx.report.name),
        Err(e) => println!("chosen backend: none usable ({e}); --backend cpu runs the f64 reference"),
    }
    if let Some(path) = &args.scene {
        let scene = super::load_scene(path)?;
        println!("scene {}:", path.display());
        println!("{}", scene.numbers);
    }
    Ok(())
}
