//! What comes back from the device: the fields slab by slab, the reductions behind the
//! diagnostics, and the per-grain loads (forces.wgsl); each read is one staging copy.

use super::super::context::GpuError;
use super::super::kernels::dispatch_dims;
use super::super::layout::{MAX_REDUCE_GROUPS, OUT_WORDS, PARTIAL_WORDS};
use super::super::prelude::WORKGROUP;
use super::GpuSolver;
use crate::particles::loads::LOAD_WORDS;
use crate::particles::GrainLoad;
use crate::solver::{Diagnostics, Fields};

impl GpuSolver {
    /// Copy `size` bytes of `src` from `offset` to the host.
    pub(super) fn read(&self, src: &wgpu::Buffer, offset: u64, size: u64, enc: Option<wgpu::CommandEncoder>) -> anyhow::Result<Vec<u8>> {
        let dev = &self.ctx.device;
        let staging = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = enc.unwrap_or_else(|| dev.create_command_encoder(&Default::default()));
        enc.copy_buffer_to_buffer(src, offset, &staging, 0, size);
        self.ctx.queue.submit([enc.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait("reading back")?;
        rx.recv()?.map_err(|e| GpuError::Runtime { what: "mapping a read-back buffer".into(), msg: e.to_string() })?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Runtime { what: "mapping a read-back buffer".into(), msg: e.to_string() })?
            .to_vec();
        staging.unmap();
        Ok(data)
    }

    pub(super) fn read_fields(&mut self) -> anyhow::Result<Fields> {
        let nn = self.dims.count();
        let mut f = Fields::zeroed(self.dims, self.flags.clone());
        let slab = self.plan.slab_nodes;
        let mut offset = 0;
        while offset < nn {
            let count = slab.min(nn - offset);
            self.set_pass(offset as u32, count as u32);
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                self.encode_phase(&mut pass, &self.pass_group);
                let (x, y) = dispatch_dims(count as u32);
                pass.set_pipeline(&self.pipes.fields);
                pass.dispatch_workgroups(x, y, 1);
            }
            let bytes = self.read(&self.outbuf, 0, (count * OUT_WORDS * 4) as u64, Some(enc))?;
            let v: &[f32] = bytemuck::cast_slice(&bytes);
            for k in 0..count {
                let w = &v[k * OUT_WORDS..(k + 1) * OUT_WORDS];
                f.phi[offset + k] = w[0] as f64;
                f.pressure[offset + k] = w[1] as f64;
                f.velocity[offset + k] = [w[2] as f64, w[3] as f64, w[4] as f64];
            }
            offset += count;
        }
        Ok(f)
    }

    pub(super) fn read_diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        let nn = self.dims.count();
        let groups = (nn as u32).div_ceil(WORKGROUP).clamp(1, MAX_REDUCE_GROUPS as u32);
        self.set_pass(0, nn as u32);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.encode_phase(&mut pass, &self.pass_group);
            pass.set_pipeline(&self.pipes.reduce);
            pass.dispatch_workgroups(groups, 1, 1);
        }
        let bytes = self.read(&self.partials, 0, (groups as usize * PARTIAL_WORDS * 4) as u64, Some(enc))?;
        let w: &[u32] = bytemuck::cast_slice(&bytes);
        let mut s = [0f64; 12];
        let (mut vmax, mut arg, mut first) = (-1.0f64, 0u64, u32::MAX);
        for p in w.chunks_exact(PARTIAL_WORDS) {
            for k in 0..12 {
                s[k] += f32::from_bits(p[k]) as f64;
            }
            let m = f32::from_bits(p[12]) as f64;
            if m > vmax {
                vmax = m;
                arg = p[13] as u64;
            }
            first = first.min(p[14]);
        }
        let nonfinite = s[10] as u64;
        Ok(Diagnostics {
            step: self.step,
            fluid_nodes: s[11] as u64,
            water_volume: s[0],
            water_nodes: s[1] as u64,
            kinetic_energy: s[2],
            momentum: [s[3], s[4], s[5]],
            max_speed: vmax.max(0.0),
            max_speed_node: arg,
            pressure_water: if s[7] > 0.0 { s[6] / s[7] } else { f64::NAN },
            pressure_air: if s[9] > 0.0 { s[8] / s[9] } else { f64::NAN },
            bulk_water_nodes: s[7] as u64,
            bulk_air_nodes: s[9] as u64,
            nonfinite,
            first_nonfinite: if nonfinite > 0 { Some(first as u64) } else { None },
            ..Default::default()
        }
        .with_books(self.books))
    }

    pub(super) fn read_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>> {
        let ng = self.map.grains.len();
        if ng == 0 {
            return Ok(Vec::new());
        }
        self.set_pass(0, 0);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.encode_phase(&mut pass, &self.pass_group);
            let x = (ng as u32).min(65_535);
            pass.set_pipeline(&self.pipes.loads);
            pass.dispatch_workgroups(x, (ng as u32).div_ceil(x), 1);
        }
        let bytes = self.read(&self.outbuf, 0, (ng * LOAD_WORDS * 4) as u64, Some(enc))?;
        let v: &[f32] = bytemuck::cast_slice(&bytes);
        Ok(v.chunks_exact(LOAD_WORDS).map(|w| GrainLoad::from_words(&w.iter().map(|&x| x as f64).collect::<Vec<_>>())).collect())
    }
}
