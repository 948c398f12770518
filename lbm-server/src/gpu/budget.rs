//! What the device may hold: the memory plan within the adapter's limits and the memory
//! budget (LBM_GPU_MEMORY_GIB, or the host's memory for a CPU adapter).

use super::context::{GpuContext, GpuError};
use super::kernels::UNIFORM_BINDINGS;
use super::layout::MemoryPlan;
use crate::grid::Dims;
use crate::lattice::LatticeKind;

/// Memory budget in bytes: LBM_GPU_MEMORY_GIB if set; for a CPU adapter (lavapipe) the
/// host's available memory; otherwise none (allocation failures are still caught).
pub fn memory_budget(device_type: &str) -> Option<u64> {
    if let Ok(v) = std::env::var("LBM_GPU_MEMORY_GIB") {
        if let Ok(g) = v.parse::<f64>() {
            return Some((g * (1u64 << 30) as f64) as u64);
        }
    }
    if device_type == "Cpu" {
        return host_available_bytes();
    }
    None
}

/// The memory plan within the adapter's limits (bindings capped at `cap`) and budget.
pub fn plan_for(ctx: &GpuContext, dims: Dims, lg: LatticeKind, lh: LatticeKind, boundary: usize, cap: u64) -> Result<MemoryPlan, GpuError> {
    let l = &ctx.limits;
    let plan = MemoryPlan::new(
        dims,
        lg,
        lh,
        boundary,
        l.max_storage_buffer_binding_size.min(cap),
        l.max_buffer_size,
        // The kernels' one uniform buffer (the step parameters) counts against the
        // combined buffer limit too.
        l.max_storage_buffers_per_shader_stage
            .min(l.max_buffers_and_acceleration_structures_per_shader_stage.saturating_sub(UNIFORM_BINDINGS)),
    )?;
    if let Some(b) = memory_budget(&ctx.report.device_type) {
        plan.check_budget(b, false)?;
    }
    Ok(plan)
}

/// The host's available memory (Linux /proc/meminfo), if known.
pub fn host_available_bytes() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
