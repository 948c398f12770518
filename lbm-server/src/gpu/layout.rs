//! Memory plan: how populations are split into storage bindings, and what it all costs.
//!
//! Populations are stored as structure of arrays, one population copy (AA pattern):
//! direction i of node n lives at `i * N + n` of its distribution. A distribution larger
//! than the adapter's `max_storage_buffer_binding_size` is cut into chunks of whole
//! directions, each its own buffer and binding (the generated WGSL accessors pick the
//! chunk, which folds away once the direction loop is unrolled).

use crate::grid::Dims;
use crate::lattice::LatticeKind;
use serde::Serialize;

/// Number of f32 values per workgroup partial in the reduction kernel.
pub const PARTIAL_WORDS: usize = 16;
/// Upper bound on reduction workgroups (grid-stride loop inside).
pub const MAX_REDUCE_GROUPS: usize = 1024;
/// Words per node in the field read-back slab (phi, pressure, ux, uy, uz).
pub const OUT_WORDS: usize = 5;

#[derive(Clone, Debug, Serialize)]
pub struct MemoryPlan {
    pub nodes: usize,
    pub q_g: usize,
    pub q_h: usize,
    /// Directions per chunk and number of chunks, per distribution.
    pub g_per_chunk: usize,
    pub g_chunks: usize,
    pub h_per_chunk: usize,
    pub h_chunks: usize,
    /// Nodes per field read-back slab.
    pub slab_nodes: usize,
    /// Bytes on the device: populations, phi, flags, boundary list, read-back slab.
    pub device_bytes: u64,
    /// Extra bytes for the guard snapshot (populations + phi).
    pub snapshot_bytes: u64,
    /// Storage bindings one kernel needs.
    pub storage_bindings: u32,
}

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("grid of {nodes} nodes: one population of {bytes} bytes exceeds the adapter's max storage binding of {limit} bytes; use fewer nodes (a larger dx) or a GPU with larger bindings")]
    PopulationTooLarge { nodes: usize, bytes: u64, limit: u64 },
    #[error("grid of {nodes} nodes needs {need} storage buffers per kernel, the adapter allows {limit}; use fewer nodes")]
    TooManyBindings { nodes: usize, need: u32, limit: u32 },
    #[error("grid of {nodes} nodes needs {need_gib:.2} GiB of GPU memory, more than the {budget_gib:.2} GiB allowed (set LBM_GPU_MEMORY_GIB to change the budget); use a larger dx or a smaller domain")]
    OverBudget { nodes: usize, need_gib: f64, budget_gib: f64 },
    #[error("grid of {nodes} nodes exceeds the 32-bit node index of the kernels (at most {max})")]
    IndexOverflow { nodes: usize, max: u64 },
}

fn q_of(kind: LatticeKind) -> usize {
    crate::lattice::Lattice::new(kind).q()
}

impl MemoryPlan {
    /// Plan buffers for the grid within the adapter limits.
    pub fn new(
        dims: Dims,
        lattice_g: LatticeKind,
        lattice_h: LatticeKind,
        boundary_nodes: usize,
        max_binding: u64,
        max_buffer: u64,
        max_storage_buffers: u32,
    ) -> Result<Self, PlanError> {
        let nodes = dims.count();
        if nodes as u64 >= (u32::MAX as u64) / 4 {
            return Err(PlanError::IndexOverflow { nodes, max: (u32::MAX as u64) / 4 });
        }
        let (q_g, q_h) = (q_of(lattice_g), q_of(lattice_h));
        let one = nodes as u64 * 4;
        let limit = max_binding.min(max_buffer);
        if one > limit {
            return Err(PlanError::PopulationTooLarge { nodes, bytes: one, limit });
        }
        let per = (limit / one) as usize;
        let g_per_chunk = per.min(q_g);
        let h_per_chunk = per.min(q_h);
        let g_chunks = q_g.div_ceil(g_per_chunk);
        let h_chunks = q_h.div_ceil(h_per_chunk);
        // flags, phi, boundary list, read-back slab, partials, grains + population chunks
        let storage_bindings = 6 + (g_chunks + h_chunks) as u32;
        if storage_bindings > max_storage_buffers {
            return Err(PlanError::TooManyBindings { nodes, need: storage_bindings, limit: max_storage_buffers });
        }
        let slab_nodes = nodes.min((limit / (OUT_WORDS as u64 * 4)) as usize).min(1 << 22);
        let pops = one * (q_g + q_h) as u64;
        let device_bytes = pops
            + 2 * one
            + 8 * boundary_nodes.max(1) as u64
            + (slab_nodes * OUT_WORDS * 4) as u64
            + (MAX_REDUCE_GROUPS * PARTIAL_WORDS * 4) as u64;
        Ok(MemoryPlan {
            nodes,
            q_g,
            q_h,
            g_per_chunk,
            g_chunks,
            h_per_chunk,
            h_chunks,
            slab_nodes,
            device_bytes,
            snapshot_bytes: pops + one,
            storage_bindings,
        })
    }

    /// Bytes moved per node and step by the three kernels (for the roofline): the phase pass
    /// reads h and writes phi; the collision reads phi (neighbours from cache), flags, h, g and
    /// writes h, g.
    pub fn bytes_per_node_step(&self) -> u64 {
        4 * (self.q_h as u64 + 1) + 4 * (2 + 2 * (self.q_g + self.q_h) as u64)
    }

    /// Check the plan (with or without snapshot) against a memory budget in bytes.
    pub fn check_budget(&self, budget: u64, with_snapshot: bool) -> Result<(), PlanError> {
        let need = self.device_bytes + if with_snapshot { self.snapshot_bytes } else { 0 };
        if need > budget {
            return Err(PlanError::OverBudget {
                nodes: self.nodes,
                need_gib: need as f64 / (1u64 << 30) as f64,
                budget_gib: budget as f64 / (1u64 << 30) as f64,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_grid_is_one_chunk_each() {
        let p = MemoryPlan::new(Dims::new(32, 32, 32), LatticeKind::D3Q19, LatticeKind::D3Q7, 0, 128 << 20, 1 << 31, 8).expect("plan");
        assert_eq!((p.g_chunks, p.h_chunks), (1, 1));
        assert_eq!(p.storage_bindings, 8);
    }

    #[test]
    fn paper_grid_fits_an_80_gb_gpu_in_2_gib_bindings() {
        // 350^3 with D3Q19 + D3Q7 in f32: 4.46 GB of populations, split under 2 GiB bindings.
        let p = MemoryPlan::new(Dims::new(350, 350, 350), LatticeKind::D3Q19, LatticeKind::D3Q7, 0, (1 << 31) - 1, (1 << 31) - 1, 16)
            .expect("plan");
        assert_eq!(p.g_per_chunk, 12);
        assert_eq!((p.g_chunks, p.h_chunks), (2, 1));
        let gb = p.device_bytes as f64 / 1e9;
        assert!(gb > 4.5 && gb < 5.2, "{gb} GB");
        assert!(p.check_budget(80_000_000_000, true).is_ok());
    }

    #[test]
    fn refuses_what_does_not_fit() {
        // lavapipe: 128 MiB bindings -> one population of 350^3 (171 MB) cannot be bound.
        let e = MemoryPlan::new(Dims::new(350, 350, 350), LatticeKind::D3Q19, LatticeKind::D3Q7, 0, 128 << 20, 1 << 31, 32)
            .expect_err("too large");
        assert!(e.to_string().contains("max storage binding"), "{e}");
        let p = MemoryPlan::new(Dims::new(300, 300, 300), LatticeKind::D3Q19, LatticeKind::D3Q7, 0, 1 << 31, 1 << 31, 32).expect("plan");
        let e = p.check_budget(1 << 30, false).expect_err("over budget");
        assert!(e.to_string().contains("GiB"), "{e}");
    }
}
