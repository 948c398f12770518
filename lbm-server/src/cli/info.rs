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
        vec!["none found (install mesa-vulkan-drivers for lavapipe; the CPU engine needs none)".to_string()]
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
    let asked = lbm_server::backend::Backend::from_env();
    let (backend, why) = asked.resolve();
    println!("a run uses: {backend:?} ({why}; asked for: {asked:?}, from $LBM_BACKEND or the default; --backend overrides it per run)");
    println!("CPU engine: {} threads (--threads N or $RAYON_NUM_THREADS)", rayon::current_num_threads());
    if backend == lbm_server::backend::Backend::Gpu {
        match lbm_server::gpu::shared_context() {
            Ok(ctx) => println!("GPU adapter: {} (LBM_ADAPTER=<name> picks another)", ctx.report.name),
            Err(e) => println!("GPU adapter: none usable ({e}); --backend cpu runs the native CPU engine"),
        }
    }
    println!("backends: auto (default), gpu (wgpu: any GPU, or lavapipe), cpu (native engine, f32), reference (the same engine in f64: the oracle)");
    if let Some(path) = &args.scene {
        let scene = super::load_scene(path)?;
        println!("scene {}:", path.display());
        println!("{}", scene.numbers);
    }
    Ok(())
}
