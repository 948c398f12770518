//! Repaints on the device: the grain table, the changed boundary segments and flags, and
//! the water the covered and uncovered nodes give and take (remap.wgsl).

use super::super::boundary::{grain_words, REMAP_BATCH};
use super::super::kernels::dispatch_dims;
use super::super::prelude;
use super::GpuSolver;

impl GpuSolver {
    /// The grain table on the device (kinematics and segments).
    pub(super) fn upload_grains(&self) {
        let words: Vec<[u32; 16]> = self.map.grains.iter().enumerate().map(|(g, sp)| grain_words(sp, self.slots[g + 1])).collect();
        if !words.is_empty() {
            self.ctx.queue.write_buffer(&self.grain_buf, 0, bytemuck::cast_slice(&words));
        }
        for (k, u) in self.uniforms.iter().enumerate() {
            self.ctx.queue.write_buffer(u, 0, bytemuck::bytes_of(&self.params(k as u32, 0, 0)));
        }
    }

    /// Rewrite one boundary segment's slots (0: walls, g + 1: grain g).
    fn upload_segment(&self, o: usize) -> anyhow::Result<()> {
        let seg = if o == 0 { &self.map.walls } else { &self.map.segments[o - 1] };
        let sl = self.slots[o];
        anyhow::ensure!(
            seg.len() <= sl.cap,
            "{} has {} boundary solids, more than the {} slots kept for it; the solid map changed beyond what the device layout holds",
            if o == 0 { "the wall segment".to_string() } else { format!("grain {}", o - 1) },
            seg.len(),
            sl.cap
        );
        let mut v: Vec<[u32; 2]> = seg.iter().map(|&n| [n, o as u32]).collect();
        v.resize(sl.cap, [prelude::EMPTY_SLOT, 0]);
        self.ctx.queue.write_buffer(&self.boundary_buf, (sl.start * 8) as u64, bytemuck::cast_slice(&v));
        Ok(())
    }

    /// Apply the waiting repaints on the natural layout (step count even): covered nodes
    /// give up their water, uncovered ones are refilled (remap.wgsl), and the changed
    /// boundary segments and flags go to the device.
    pub(super) fn apply_pending(&mut self) -> anyhow::Result<()> {
        debug_assert!(self.step.is_multiple_of(2));
        let pending = std::mem::take(&mut self.pending);
        // Refills take the current surface velocity.
        self.upload_grains();
        let mut segments = std::collections::BTreeSet::new();
        for r in &pending {
            let mut entries: Vec<[u32; 2]> = Vec::with_capacity(r.covered.len() + r.uncovered.len());
            for &n in &r.covered {
                let k = n as usize;
                entries.push([n, self.map.flags[k] | (self.map.owner[k] << prelude::OWNER_SHIFT)]);
            }
            let ncov = entries.len();
            entries.extend(r.uncovered.iter().map(|&(n, g)| [n, g]));
            // Batches: covered first, then uncovered (a batch never mixes beyond its split).
            let mut lo = 0;
            while lo < entries.len() {
                let hi = if lo < ncov { ncov.min(lo + REMAP_BATCH) } else { entries.len().min(lo + REMAP_BATCH) };
                let batch = &entries[lo..hi];
                let split = if lo < ncov { batch.len() } else { 0 };
                self.ctx.queue.write_buffer(&self.partials, 0, bytemuck::cast_slice(batch));
                self.set_pass(split as u32, batch.len() as u32);
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_bind_group(0, &self.pass_group, &[]);
                    let (x, y) = dispatch_dims(batch.len() as u32);
                    pass.set_pipeline(&self.pipes.cover);
                    pass.dispatch_workgroups(x, y, 1);
                    if split < batch.len() {
                        let (x, y) = dispatch_dims((batch.len() - split) as u32);
                        pass.set_pipeline(&self.pipes.refill);
                        pass.dispatch_workgroups(x, y, 1);
                        pass.set_pipeline(&self.pipes.settle);
                        pass.dispatch_workgroups(x, y, 1);
                    }
                }
                let bytes = self.read(&self.outbuf, 0, (batch.len() * 4) as u64, Some(enc))?;
                let v: &[f32] = bytemuck::cast_slice(&bytes);
                for (k, &phi) in v.iter().enumerate() {
                    if k < split {
                        self.books.covered += phi as f64;
                    } else {
                        self.books.uncovered += phi as f64;
                    }
                }
                lo = hi;
            }
            segments.extend(r.grains.iter().map(|&g| g + 1));
            if r.walls {
                segments.insert(0);
            }
        }
        for o in segments {
            self.upload_segment(o)?;
        }
        // Nodes that passed from one grain to another without becoming fluid (contacts)
        // carry their new owner for the moving bounce-back.
        for r in &pending {
            for &n in &r.reowned {
                let k = n as usize;
                let v = self.map.flags[k] | (self.map.owner[k] << prelude::OWNER_SHIFT);
                self.ctx.queue.write_buffer(&self.flag_buf, (k * 4) as u64, bytemuck::bytes_of(&v));
            }
        }
        self.flags.clone_from(&self.map.flags);
        Ok(())
    }
}
