//! `lbm-server bench --water`: what the drying-wetting run adds to an LBM step, per grid
//! size. On the static drop of `bench::drop_setup` (D3Q19/D3Q7): the time of one LBM step,
//! of one interface sub-shift (`Solver::shift_interface`, 0.1 lu, with its water books), and
//! of one water analysis as the served session does it (fields read back, clusters labelled
//! and eq. 10 on the CPU, interface area). The hysteresis run does one sub-shift every 10
//! steps while a shift is pending and one analysis every 250 steps, so the ratios below say
//! what those cadences cost.

use super::drop_setup;
use crate::gpu::{shared_context, GpuSolver};
use crate::lattice::LatticeKind;
use crate::solver::Solver;
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Debug, Serialize)]
pub struct WaterCost {
    pub n: usize,
    pub nodes: usize,
    pub step_ms: f64,
    pub sub_shift_ms: f64,
    pub analysis_ms: f64,
}

/// Mean wall time of `f` over `reps` calls, in ms.
fn time_ms(reps: u32, mut f: impl FnMut() -> anyhow::Result<()>) -> anyhow::Result<f64> {
    let t = Instant::now();
    for _ in 0..reps {
        f()?;
    }
    Ok(1e3 * t.elapsed().as_secs_f64() / reps as f64)
}

/// One water analysis as the served session does it on a periodic box: the fields read
/// back, the clusters labelled with eq. 10, the interface area; returns the cluster count
/// and the area.
pub fn analysis(s: &mut dyn Solver, width: f64) -> anyhow::Result<(usize, f64)> {
    let f = s.fields()?;
    let w = crate::analysis::water::water_state(&f, [true; 3], width);
    let area = crate::process::relax::interface_area(&f, width);
    anyhow::ensure!(area.is_finite(), "water analysis: interface area {area}");
    Ok((w.cluster_count(), area))
}

pub fn water_cost(sizes: &[usize], steps: u64) -> anyhow::Result<Vec<WaterCost>> {
    let ctx = shared_context()?;
    let mut rows = Vec::new();
    for &n in sizes {
        let setup = drop_setup(n, LatticeKind::D3Q19, LatticeKind::D3Q7);
        let mut s = GpuSolver::new(ctx.clone(), &setup)?;
        s.advance((steps / 5).max(2))?;
        let step_ms = time_ms(1, || s.advance(steps))? / steps as f64;
        // Alternate signs so that the drop keeps its size over the repetitions.
        let mut sign = 1.0;
        let reps = 10;
        let sub_shift_ms = time_ms(reps, || {
            sign = -sign;
            s.shift_interface(0.1 * sign).map(|_| ())
        })?;
        let width = setup.params.width;
        let analysis_ms = time_ms(3, || {
            let (clusters, area) = analysis(&mut s, width)?;
            anyhow::ensure!(clusters == 1 && area > 0.0, "bench drop {n}^3: {clusters} clusters, interface area {area}");
            Ok(())
        })?;
        let d = s.diagnostics()?;
        anyhow::ensure!(d.nonfinite == 0, "bench drop {n}^3 went non-finite");
        rows.push(WaterCost { n, nodes: setup.dims.count(), step_ms, sub_shift_ms, analysis_ms });
    }
    Ok(rows)
}

pub fn format_table(rows: &[WaterCost]) -> String {
    let mut s = format!(
        "{:>6} {:>11} {:>9} {:>13} {:>9} {:>13} {:>9}\n",
        "grid", "nodes", "step ms", "sub-shift ms", "/ step", "analysis ms", "/ step"
    );
    for r in rows {
        s += &format!(
            "{:>5}^3 {:>11} {:>9.2} {:>13.2} {:>9.2} {:>13.1} {:>9.1}\n",
            r.n,
            r.nodes,
            r.step_ms,
            r.sub_shift_ms,
            r.sub_shift_ms / r.step_ms,
            r.analysis_ms,
            r.analysis_ms / r.step_ms
        );
    }
    s
}
