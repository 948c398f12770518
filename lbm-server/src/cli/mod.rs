//! Subcommands. Each lives in its own file with an `Args` struct and a `run(args)`; adding
//! one is a new file, a variant in `Command` and a line in `dispatch`.

pub mod bench;
pub mod check;
pub mod info;
pub mod run;
pub mod serve;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "lbm-server", version, about = "Phase-field lattice Boltzmann solver for water and air between grains")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Threads of the CPU engine (default: every core, or $RAYON_NUM_THREADS).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// List GPU adapters and their limits; with --scene, also the scene's lattice numbers.
    Info(info::Args),
    /// Run a scene file to its end, writing history.csv, grains.csv (scenes with grains), VTK
    /// frames and summary.json.
    Run(run::Args),
    /// Validate a scene file and print its derived lattice numbers and memory need.
    Check(check::Args),
    /// Throughput (MLUPS) per grid size and lattice, against the memory-bandwidth roofline.
    Bench(bench::Args),
    /// Serve one coupled session to a DEM code (YADE through lbmdem) over iceoryx2.
    Serve(serve::Args),
}

pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    if let Some(n) = cli.threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        rayon::ThreadPoolBuilder::new().num_threads(n).build_global().map_err(|e| anyhow::anyhow!("--threads {n}: {e}"))?;
    }
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Run(a) => run::run(a),
        Command::Check(a) => check::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Serve(a) => serve::run(a),
    }
}

/// Load a scene with the path in the error chain.
pub fn load_scene(path: &std::path::Path) -> anyhow::Result<lbm_server::scene::Scene> {
    use anyhow::Context;
    lbm_server::scene::Scene::from_file(path).with_context(|| format!("invalid scene {}", path.display()))
}
