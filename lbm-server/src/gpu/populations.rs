//! The populations' first state on the device: equilibrium with the setup's fields, chunk
//! by chunk as the memory plan splits them.

use super::layout::MemoryPlan;
use super::prelude;
use crate::grid::{Setup, FLUID};
use crate::lattice::Lattice;
use wgpu::util::DeviceExt;

/// Buffers h then g (natural layout, which is what the first, even, step reads): h in fixed
/// point (prelude::H_SCALE), g in f32, both 4 bytes a value.
pub fn equilibrium(
    dev: &wgpu::Device,
    setup: &Setup,
    plan: &MemoryPlan,
    lg: &Lattice,
    lh: &Lattice,
    usage: wgpu::BufferUsages,
) -> Vec<wgpu::Buffer> {
    let nn = setup.dims.count();
    let init =
        |label: &str, data: &[u8]| dev.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: data, usage });
    let mut out = Vec::new();
    for (lat, per, chunks, is_h) in [(lh, plan.h_per_chunk, plan.h_chunks, true), (lg, plan.g_per_chunk, plan.g_chunks, false)] {
        for c in 0..chunks {
            let lo = c * per;
            let hi = ((c + 1) * per).min(lat.q());
            let value = |i: usize, k: usize| {
                if setup.flags[k] != FLUID {
                    return 0.0;
                }
                let u = setup.velocity[k];
                if is_h {
                    setup.phi[k] * lat.gamma(i, u)
                } else {
                    lat.w[i] * setup.pstar[k] + lat.gamma(i, u) - lat.w[i]
                }
            };
            let cells = (lo..hi).flat_map(|i| (0..nn).map(move |k| (i, k)));
            let buf = if is_h {
                let raw: Vec<i32> = cells.map(|(i, k)| (value(i, k) * prelude::H_SCALE).round() as i32).collect();
                init("h", bytemuck::cast_slice(&raw))
            } else {
                let data: Vec<f32> = cells.map(|(i, k)| value(i, k) as f32).collect();
                init("g", bytemuck::cast_slice(&data))
            };
            out.push(buf);
        }
    }
    out
}
