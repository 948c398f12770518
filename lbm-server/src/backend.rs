//! Which implementation runs a scene (`Backend`, and what `auto` picks here), whether the
//! machine can hold its grid, and building that solver. The engines (cpu/, gpu/) implement
//! `solver::Solver`; this module is the one place that knows them all.

use crate::solver::Solver;

/// Which implementation runs the update.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A hardware GPU when wgpu finds one (or LBM_ADAPTER names one), otherwise the native
    /// CPU engine; Vulkan on the CPU (lavapipe) only when asked for with `gpu`.
    Auto,
    /// wgpu: any Vulkan/Metal/DX12 GPU, or Mesa's lavapipe on a CPU-only machine.
    Gpu,
    /// The native CPU engine (f32, multi-threaded, vectorised; cpu/).
    Cpu,
    /// The same CPU engine in f64: the oracle the others are tested against.
    Reference,
}

impl Backend {
    /// `LBM_BACKEND=auto|gpu|cpu|reference` (default auto), for tests and scripts.
    pub fn from_env() -> Backend {
        match std::env::var("LBM_BACKEND").as_deref() {
            Ok("cpu") => Backend::Cpu,
            Ok("gpu") => Backend::Gpu,
            Ok("reference") => Backend::Reference,
            _ => Backend::Auto,
        }
    }

    /// The backend `self` runs on this machine (never Auto) and why.
    pub fn resolve(self) -> (Backend, String) {
        match self {
            Backend::Auto => auto_choice().clone(),
            b => (b, "asked for".to_string()),
        }
    }
}

/// What `Backend::Auto` picks here (decided once per process: it enumerates the adapters).
fn auto_choice() -> &'static (Backend, String) {
    static CHOICE: std::sync::OnceLock<(Backend, String)> = std::sync::OnceLock::new();
    CHOICE.get_or_init(|| {
        if let Ok(name) = std::env::var("LBM_ADAPTER") {
            return (Backend::Gpu, format!("LBM_ADAPTER={name:?} asks for a GPU adapter"));
        }
        let adapters = crate::gpu::describe_adapters();
        match adapters.iter().find(|a| matches!(a.device_type.as_str(), "DiscreteGpu" | "IntegratedGpu" | "VirtualGpu")) {
            Some(a) => (Backend::Gpu, format!("GPU adapter {} ({})", a.name, a.device_type)),
            None => {
                let seen = if adapters.is_empty() {
                    "no GPU adapter".to_string()
                } else {
                    let names: Vec<String> = adapters.iter().map(|a| format!("{} ({})", a.name, a.device_type)).collect();
                    format!("no hardware GPU (adapters: {})", names.join(", "))
                };
                (
                    Backend::Cpu,
                    format!(
                        "{seen}: the native CPU engine ({} threads); --backend gpu runs the WGSL kernels on a software adapter",
                        rayon::current_num_threads()
                    ),
                )
            }
        }
    })
}

/// Host bytes per node of a `grid::Setup` (phi, p*, velocity in f64, flag, owner).
pub const SETUP_BYTES_PER_NODE: u64 = 8 + 8 + 24 + 4 + 4;

/// Refuse a grid the machine cannot hold, before anything is allocated: the host arrays of
/// the setup (and, for the CPU engine, its populations), and on the GPU the adapter's
/// binding, buffer and memory limits.
pub fn check_capacity(dims: crate::grid::Dims, params: &crate::physics::params::LatticeParams, backend: Backend) -> anyhow::Result<()> {
    let nodes = dims.count() as u64;
    let backend = backend.resolve().0;
    let host = nodes
        * match backend {
            Backend::Cpu => SETUP_BYTES_PER_NODE + crate::cpu::bytes_per_node(params, 4, 4),
            Backend::Reference => SETUP_BYTES_PER_NODE + crate::cpu::bytes_per_node(params, 8, 8),
            _ => SETUP_BYTES_PER_NODE,
        };
    if let Some(avail) = crate::gpu::budget::host_available_bytes() {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        anyhow::ensure!(
            host <= avail,
            "grid of {nodes} nodes needs {:.2} GiB of host memory to set up, {:.2} GiB are available; use a larger dx or a smaller domain",
            gib(host),
            gib(avail)
        );
    }
    if backend == Backend::Gpu {
        let ctx = crate::gpu::shared_context()?;
        crate::gpu::GpuSolver::plan_grid(&ctx, dims, params.lattice_g, params.lattice_h)?;
    }
    Ok(())
}

/// Build a solver for `setup` on the chosen backend.
pub fn make_solver(setup: &crate::grid::Setup, backend: Backend) -> anyhow::Result<Box<dyn Solver>> {
    match backend.resolve().0 {
        Backend::Cpu => crate::cpu::build::<f32>(setup),
        Backend::Reference => crate::cpu::build::<f64>(setup),
        _ => {
            let ctx = crate::gpu::shared_context()?;
            Ok(Box::new(crate::gpu::GpuSolver::new(ctx, setup)?))
        }
    }
}
