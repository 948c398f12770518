//! `lbm-server bench`: MLUPS per grid size and lattice choice, bytes moved per node and
//! the fraction of the measured memory-bandwidth roofline.

use lbm_server::lattice::LatticeKind;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Cube edge lengths in nodes (default: 32,64,96 on a CPU adapter, 64,128,256 on a GPU).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Vec<usize>,
    /// Lattice pairs as G/H, e.g. D3Q19/D3Q7 (default: D3Q19/D3Q7,D3Q27/D3Q7,D3Q19/D3Q19).
    #[arg(long, value_delimiter = ',')]
    pub lattices: Vec<String>,
    /// Timed steps per case, after a warm-up of a fifth of that (default 200; 2000 for
    /// --stability, where a blow-up needs time to grow).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Instead of throughput: the two-sphere pendular bridge (volume 0.4 R^3, at each
    /// --bridge-thetas and --bridge-gaps) at these grain radii in lu, e.g. --bridge
    /// 8,12,16,24: force error against the exact Young-Laplace bridge, wall time and MLUPS
    /// per resolution.
    #[arg(long, value_delimiter = ',')]
    pub bridge: Vec<f64>,
    /// Contact angles (deg) of --bridge.
    #[arg(long, value_delimiter = ',', default_value = "25")]
    pub bridge_thetas: Vec<f64>,
    /// Surface gaps / R of --bridge.
    #[arg(long, value_delimiter = ',', default_value = "0.25")]
    pub bridge_gaps: Vec<f64>,
    /// Instead of throughput: the cost of one interface sub-shift and one water analysis
    /// (read-back, clusters, suction, area) against one LBM step, on the static drop at the
    /// --sizes grids (the drying-wetting run's extra work).
    #[arg(long)]
    pub water: bool,
    /// Throughput in a packed bed of fixed grains (porosity ~0.5) instead of the all-fluid
    /// box: MLUPS counts fluid nodes, so the two compare what skipping solids saves.
    #[arg(long)]
    pub packed: bool,
    /// Grains of --packed: the first N sites of a cubic array (3,750 at --sizes 350: the
    /// paper's count, radius ~12 lu).
    #[arg(long, default_value_t = 64)]
    pub packed_grains: usize,
    /// Instead of throughput: the static drop of ../shared/peers/lbmpy_laplace.py (R = 14,
    /// W = 5, gamma = 1e-4, density ratio 1000) on the first --sizes grid (default 64) and
    /// first --lattices pair, run for --steps: MLUPS and the Laplace error, to set beside
    /// lbmpy's.
    #[arg(long)]
    pub laplace: bool,
    /// Instead of throughput: the stability map, the largest stable surface tension sigma_lu
    /// of a static drop (density ratio 1000, W = 4) at each tau_water of --taus and each
    /// air-to-water kinematic viscosity ratio of --viscosity-ratios, run for --steps
    /// (default 2000 here); what `check` holds scenes to.
    #[arg(long)]
    pub stability: bool,
    /// tau_water values of --stability.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.505, 0.51, 0.52, 0.55, 0.6, 0.7, 0.8, 1.0, 1.5])]
    pub taus: Vec<f64>,
    /// nu_air / nu_water values of --stability (15: real air and water; 0.375: the viscosity-
    /// scaled scenes).
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.375, 1.0, 15.0])]
    pub viscosity_ratios: Vec<f64>,
    /// Which engine (default: $LBM_BACKEND, else auto).
    #[arg(long, value_enum)]
    pub backend: Option<lbm_server::backend::Backend>,
}

fn parse_kind(s: &str) -> anyhow::Result<LatticeKind> {
    Ok(match s.trim().to_uppercase().as_str() {
        "D3Q7" => LatticeKind::D3Q7,
        "D3Q15" => LatticeKind::D3Q15,
        "D3Q19" => LatticeKind::D3Q19,
        "D3Q27" => LatticeKind::D3Q27,
        other => anyhow::bail!("--lattices: unknown lattice {other:?} (allowed: D3Q7, D3Q15, D3Q19, D3Q27)"),
    })
}

/// "G/H", e.g. "D3Q19/D3Q7".
fn parse_pair(s: &str) -> anyhow::Result<(LatticeKind, LatticeKind)> {
    let (g, h) = s.split_once('/').ok_or_else(|| anyhow::anyhow!("--lattices: {s:?} is not of the form G/H (e.g. D3Q19/D3Q7)"))?;
    Ok((parse_kind(g)?, parse_kind(h)?))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !args.bridge.is_empty() {
        anyhow::ensure!(args.bridge.iter().all(|&r| (4.0..=64.0).contains(&r)), "--bridge: radii must be 4 to 64 lu");
        let backend = args.backend.unwrap_or_else(lbm_server::backend::Backend::from_env);
        anyhow::ensure!(
            args.bridge_thetas.iter().all(|&t| t > 0.0 && t < 80.0),
            "--bridge-thetas: a pendular bridge between equal spheres needs 0 < theta < 80 deg"
        );
        anyhow::ensure!(args.bridge_gaps.iter().all(|&g| g > 0.0 && g <= 1.0), "--bridge-gaps: gaps must be in (0, 1] R");
        let rows = lbm_server::bench::bridge::resolution_table(&args.bridge, &args.bridge_thetas, &args.bridge_gaps, backend)?;
        let cost = lbm_server::bench::bridge::load_cost_per_grain(*args.bridge.last().unwrap_or(&16.0), backend, 10)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "bridge": rows, "load_seconds_per_grain": cost }))?);
        } else {
            print!("{}", lbm_server::bench::bridge::format_table(&rows));
            println!("force integration: {:.3} ms per grain of radius {} lu", 1e3 * cost, args.bridge.last().unwrap_or(&16.0));
        }
        return Ok(());
    }
    let backend = args.backend.unwrap_or_else(lbm_server::backend::Backend::from_env);
    let steps = args.steps.unwrap_or(200);
    anyhow::ensure!(steps > 0, "--steps must be at least 1");
    if args.laplace {
        let n = args.sizes.first().copied().unwrap_or(64);
        let pair = args.lattices.first().map(String::as_str).unwrap_or("D3Q19/D3Q7");
        let (g, h) = parse_pair(pair)?;
        let row = lbm_server::bench::laplace::run(n, g, h, steps, backend)?;
        if args.json {
            println!("{}", serde_json::to_string(&row)?);
        } else {
            println!(
                "{} ({} threads), {}^3 {}/{}, {} steps: {:.2} MLUPS, dp {:.4e} vs 2 gamma / R {:.4e}: {:+.2} %",
                row.backend,
                row.threads,
                row.n,
                row.lattice_g.name(),
                row.lattice_h.name(),
                row.steps,
                row.mlups,
                row.dp_measured,
                row.dp_expected,
                100.0 * row.rel_error
            );
        }
        return Ok(());
    }
    if args.stability {
        anyhow::ensure!(args.taus.iter().all(|&t| t > 0.5 && t <= 10.0), "--taus: each tau_water must be in (0.5, 10]");
        anyhow::ensure!(args.viscosity_ratios.iter().all(|&r| r > 0.0 && r.is_finite()), "--viscosity-ratios: each must be positive");
        let steps = args.steps.unwrap_or(2000);
        anyhow::ensure!(steps > 0, "--steps must be at least 1");
        let rows = lbm_server::bench::stability::map(&args.taus, &args.viscosity_ratios, steps, backend)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&rows)?);
        } else {
            print!("{}", lbm_server::bench::stability::format_table(&rows));
        }
        return Ok(());
    }
    if args.water {
        let ctx = lbm_server::gpu::shared_context()?;
        let sizes = if args.sizes.is_empty() { vec![32, 48, 64] } else { args.sizes.clone() };
        let rows = lbm_server::bench::water::water_cost(&sizes, steps)?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&rows)?);
        } else {
            println!("adapter: {}", ctx.report);
            print!("{}", lbm_server::bench::water::format_table(&rows));
        }
        return Ok(());
    }
    let sizes = if !args.sizes.is_empty() {
        args.sizes.clone()
    } else if backend.resolve().0 != lbm_server::backend::Backend::Gpu || lbm_server::gpu::shared_context()?.report.device_type == "Cpu" {
        vec![32, 64, 96]
    } else {
        vec![64, 128, 256]
    };
    let names = if args.lattices.is_empty() {
        vec!["D3Q19/D3Q7".to_string(), "D3Q27/D3Q7".to_string(), "D3Q19/D3Q19".to_string()]
    } else {
        args.lattices.clone()
    };
    let mut pairs = Vec::new();
    for n in &names {
        pairs.push(parse_pair(n)?);
    }
    anyhow::ensure!(args.packed_grains >= 1, "--packed-grains must be at least 1");
    let report = lbm_server::bench::run_bench(&sizes, &pairs, steps, backend, args.packed.then_some(args.packed_grains))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(())
}
