//! The GPU solver: buffers, pipelines and the time loop on the device.
//!
//! A time step is three dispatches in one compute pass (phase, wetting, collide); many
//! steps go into one queue submission. Parity (even/odd step of the AA pattern) is the only
//! thing that changes between steps, so two uniform buffers and two bind groups hold it.

use super::context::{GpuContext, GpuError};
use super::layout::{MemoryPlan, MAX_REDUCE_GROUPS, OUT_WORDS, PARTIAL_WORDS};
use super::prelude::{self, WORKGROUP};
use crate::grid::{Dims, Setup, FLUID};
use crate::lattice::{Lattice, LatticeKind};
use crate::particles::loads::LOAD_WORDS;
use crate::particles::solid_map::REPAINT_TOLERANCE;
use crate::particles::{GrainLoad, Remap, SolidMap, Sphere};
use crate::solver::{Diagnostics, Fields, Solver};
use std::sync::Arc;
use wgpu::util::DeviceExt;

/// Steps encoded per queue submission.
const STEPS_PER_SUBMIT: u64 = 64;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    parity: u32,
    offset: u32,
    count: u32,
    nboundary: u32,
    moving: u32,
    ngrains: u32,
    /// A kernel's f32 argument as bits (the interface shift's dxi).
    amount: u32,
    pad: u32,
}

struct Pipelines {
    phase: wgpu::ComputePipeline,
    wetting: wgpu::ComputePipeline,
    collide: wgpu::ComputePipeline,
    fields: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    loads: wgpu::ComputePipeline,
    cover: wgpu::ComputePipeline,
    refill: wgpu::ComputePipeline,
    settle: wgpu::ComputePipeline,
    shift: wgpu::ComputePipeline,
}

/// Boundary-list slots of one segment (walls, or one grain): first slot and capacity.
/// Each segment has room to grow, so a repaint rewrites only its own slots.
#[derive(Clone, Copy, Debug)]
struct Slots {
    start: usize,
    cap: usize,
}

fn slot_capacity(len: usize) -> usize {
    len + len / 2 + 32
}

/// The device boundary list: the wall segment, then each grain's, each in its own block of
/// slots (unused slots EMPTY_SLOT); returns the blocks and the list.
fn boundary_slots(map: &SolidMap) -> (Vec<Slots>, Vec<[u32; 2]>) {
    let mut slots = Vec::with_capacity(map.segments.len() + 1);
    let mut blist: Vec<[u32; 2]> = Vec::new();
    for (o, seg) in std::iter::once(&map.walls).chain(map.segments.iter()).enumerate() {
        let sl = Slots { start: blist.len(), cap: slot_capacity(seg.len()) };
        blist.extend(seg.iter().map(|&n| [n, o as u32]));
        blist.resize(sl.start + sl.cap, [prelude::EMPTY_SLOT, 0]);
        slots.push(sl);
    }
    (slots, blist)
}

/// Remap entries per batch: (node, value) pairs in the partials buffer.
const REMAP_BATCH: usize = MAX_REDUCE_GROUPS * PARTIAL_WORDS / 2;

/// One grain on the device (prelude `Grain`): centre and radius, velocity, angular
/// velocity, boundary segment (first slot, slot count; unused slots are EMPTY_SLOT).
fn grain_words(g: &Sphere, slots: Slots) -> [u32; 16] {
    let f = |v: f64| (v as f32).to_bits();
    [
        f(g.centre[0]),
        f(g.centre[1]),
        f(g.centre[2]),
        f(g.radius),
        f(g.velocity[0]),
        f(g.velocity[1]),
        f(g.velocity[2]),
        0,
        f(g.omega[0]),
        f(g.omega[1]),
        f(g.omega[2]),
        0,
        slots.start as u32,
        slots.cap as u32,
        0,
        0,
    ]
}

pub struct GpuSolver {
    ctx: Arc<GpuContext>,
    dims: Dims,
    flags: Vec<u32>,
    /// Interface width W (lu), for the shift's bound.
    width: f64,
    plan: MemoryPlan,
    pipes: Pipelines,
    /// Bind groups for even and odd steps, and for observation (its own uniform).
    groups: [wgpu::BindGroup; 2],
    obs_group: wgpu::BindGroup,
    obs_uniform: wgpu::Buffer,
    phi: wgpu::Buffer,
    outbuf: wgpu::Buffer,
    partials: wgpu::Buffer,
    pops: Vec<wgpu::Buffer>,
    uniforms: [wgpu::Buffer; 2],
    flag_buf: wgpu::Buffer,
    boundary_buf: wgpu::Buffer,
    grain_buf: wgpu::Buffer,
    nboundary: u32,
    map: SolidMap,
    /// Slots of the wall segment (index 0) and of each grain (index g + 1).
    slots: Vec<Slots>,
    /// Repaints waiting for the natural (even-step) layout.
    pending: Vec<Remap>,
    water_covered: f64,
    water_uncovered: f64,
    water_shifted: f64,
    step: u64,
    snapshot: Option<(Vec<wgpu::Buffer>, wgpu::Buffer, u64)>,
}

fn dispatch_dims(threads: u32) -> (u32, u32) {
    let groups = threads.div_ceil(WORKGROUP).max(1);
    let x = groups.min(65_535);
    (x, groups.div_ceil(x))
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Memory budget in bytes: LBM_GPU_MEMORY_GIB if set; for a CPU adapter (lavapipe) the
/// host's available memory; otherwise none (allocation failures are still caught).
fn memory_budget(device_type: &str) -> Option<u64> {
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

/// Uniform buffers in the kernels' bind group (the step parameters, `prm`).
const UNIFORM_BINDINGS: u32 = 1;

/// The memory plan within the adapter's limits (bindings capped at `cap`) and budget.
fn plan_for(ctx: &GpuContext, dims: Dims, lg: LatticeKind, lh: LatticeKind, boundary: usize, cap: u64) -> Result<MemoryPlan, GpuError> {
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

impl GpuSolver {
    /// Plan memory for a setup on this context's adapter without allocating anything.
    pub fn plan(ctx: &GpuContext, setup: &Setup) -> Result<MemoryPlan, GpuError> {
        Self::plan_with_binding_limit(ctx, setup, u64::MAX)
    }

    /// The same check from the grid alone, before any host array of the setup exists.
    pub fn plan_grid(ctx: &GpuContext, dims: Dims, lattice_g: LatticeKind, lattice_h: LatticeKind) -> Result<MemoryPlan, GpuError> {
        plan_for(ctx, dims, lattice_g, lattice_h, 0, u64::MAX)
    }

    /// As `plan`, with bindings capped below the adapter's limit (tests use it to exercise
    /// the chunked layout on small grids).
    pub fn plan_with_binding_limit(ctx: &GpuContext, setup: &Setup, cap: u64) -> Result<MemoryPlan, GpuError> {
        let p = &setup.params;
        let (_, blist) = boundary_slots(&SolidMap::new(setup));
        plan_for(ctx, setup.dims, p.lattice_g, p.lattice_h, blist.len(), cap)
    }

    pub fn new(ctx: Arc<GpuContext>, setup: &Setup) -> Result<Self, GpuError> {
        Self::with_binding_limit(ctx, setup, u64::MAX)
    }

    pub fn with_binding_limit(ctx: Arc<GpuContext>, setup: &Setup, cap: u64) -> Result<Self, GpuError> {
        let lg = Lattice::new(setup.params.lattice_g);
        let lh = Lattice::new(setup.params.lattice_h);
        if prelude::h_to_g(&lg, &lh).is_none() {
            return Err(GpuError::Lattices { lg: lg.kind.name(), lh: lh.kind.name() });
        }
        if let Some(m) = setup.flags.iter().copied().max().filter(|&m| m > prelude::MAX_MATERIALS) {
            return Err(GpuError::Runtime {
                what: "packing the solid map".into(),
                msg: format!("material {} of at most {} the kernels hold", m - 1, prelude::MAX_MATERIALS - 1),
            });
        }
        // The boundary list is a full pass over the grid: build it once, for plan and buffers.
        let map = SolidMap::new(setup);
        let (slots, mut blist) = boundary_slots(&map);
        let plan = plan_for(&ctx, setup.dims, lg.kind, lh.kind, blist.len(), cap)?;
        let dev = &ctx.device;
        let dims = setup.dims;
        let nn = dims.count();

        let oom = dev.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = dev.push_error_scope(wgpu::ErrorFilter::Validation);
        let storage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let init = |label: &str, data: &[u8]| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents: data, usage: storage })
        };
        let packed: Vec<u32> = (0..nn).map(|k| setup.flags[k] | (setup.owner[k] << prelude::OWNER_SHIFT)).collect();
        let flags = init("flags", bytemuck::cast_slice(&packed));
        drop(packed);
        let phi0: Vec<f32> = (0..nn).map(|k| if setup.flags[k] == FLUID { setup.phi[k] as f32 } else { 0.0 }).collect();
        let phi = init("phi", bytemuck::cast_slice(&phi0));
        // Boundary solids as (node, owning grain + 1) in per-segment slots; the grains.
        let nb = blist.len() as u32;
        if blist.is_empty() {
            blist.push([prelude::EMPTY_SLOT, 0]);
        }
        let bbuf = init("boundary", bytemuck::cast_slice(&blist));
        drop(blist);
        let mut glist: Vec<[u32; 16]> = map.grains.iter().enumerate().map(|(g, sp)| grain_words(sp, slots[g + 1])).collect();
        if glist.is_empty() {
            glist.push([0; 16]);
        }
        let gbuf = init("grains", bytemuck::cast_slice(&glist));
        let out_words = (plan.slab_nodes * OUT_WORDS).max(map.grains.len() * LOAD_WORDS).max(REMAP_BATCH);
        let outbuf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("field slab"),
            size: (out_words * 4) as u64,
            usage: storage,
            mapped_at_creation: false,
        });
        let partials = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("partials"),
            size: (MAX_REDUCE_GROUPS * PARTIAL_WORDS * 4) as u64,
            usage: storage,
            mapped_at_creation: false,
        });
        // Populations at equilibrium with the initial fields, chunk by chunk (natural layout,
        // which is what the first, even, step reads): h in fixed point (prelude::H_SCALE),
        // g in f32, both 4 bytes a value.
        let mut pops = Vec::new();
        for (lat, per, chunks, is_h) in [(&lh, plan.h_per_chunk, plan.h_chunks, true), (&lg, plan.g_per_chunk, plan.g_chunks, false)] {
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
                pops.push(buf);
            }
        }

        // One layout for all kernels.
        let mut entries = vec![
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                count: None,
            },
            storage_entry(1, false),
            storage_entry(2, false),
            storage_entry(3, true),
            storage_entry(4, false),
            storage_entry(5, false),
            storage_entry(6, true),
        ];
        for k in 0..pops.len() as u32 {
            entries.push(storage_entry(prelude::FIRST_POP_BINDING + k, false));
        }
        let bgl = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("lbm"), entries: &entries });
        let layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lbm"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let moving = map.grains.iter().any(|g| g.is_moving()) as u32;
        let ngrains = map.grains.len() as u32;
        let mk = |parity: u32| Params { parity, offset: 0, count: 0, nboundary: nb, moving, ngrains, amount: 0, pad: 0 };
        let uniform = |p: Params| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(&p),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        let u_even = uniform(mk(0));
        let u_odd = uniform(mk(1));
        let obs_uniform = uniform(mk(0));
        let group = |u: &wgpu::Buffer| {
            let mut e = vec![
                wgpu::BindGroupEntry { binding: 0, resource: u.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: flags.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: phi.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: bbuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: outbuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 5, resource: partials.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 6, resource: gbuf.as_entire_binding() },
            ];
            for (k, b) in pops.iter().enumerate() {
                e.push(wgpu::BindGroupEntry { binding: prelude::FIRST_POP_BINDING + k as u32, resource: b.as_entire_binding() });
            }
            dev.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("lbm"), layout: &bgl, entries: &e })
        };
        let groups = [group(&u_even), group(&u_odd)];
        let obs_group = group(&obs_uniform);

        let pre = prelude::prelude(dims, &setup.params, &plan);
        let module = |name: &str, kernel: &str| {
            dev.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(prelude::module_source(&pre, kernel).into()),
            })
        };
        let m_phase = module("phase", prelude::PHASE);
        let m_collide = module("collide", prelude::COLLIDE);
        let m_observe = module("observe", prelude::OBSERVE);
        let m_forces = module("forces", prelude::FORCES);
        let m_remap = module("remap", prelude::REMAP);
        let m_shift = module("shift", prelude::SHIFT);
        let pipe = |m: &wgpu::ShaderModule, entry: &str| {
            dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&layout),
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipes = Pipelines {
            phase: pipe(&m_phase, "phase"),
            wetting: pipe(&m_phase, "wetting"),
            collide: pipe(&m_collide, "collide"),
            fields: pipe(&m_observe, "fields"),
            reduce: pipe(&m_observe, "reduce"),
            loads: pipe(&m_forces, "loads"),
            cover: pipe(&m_remap, "cover"),
            refill: pipe(&m_remap, "refill"),
            settle: pipe(&m_remap, "settle"),
            shift: pipe(&m_shift, "shift"),
        };
        if let Some(e) = pollster::block_on(val.pop()) {
            return Err(GpuError::Runtime { what: "building kernels".into(), msg: e.to_string() });
        }
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(GpuError::Runtime {
                what: format!("allocating {:.2} GiB for {} nodes", plan.device_bytes as f64 / (1u64 << 30) as f64, nn),
                msg: e.to_string(),
            });
        }
        // The bind groups keep the uniform buffers alive.
        Ok(GpuSolver {
            dims,
            width: setup.params.width,
            flags: setup.flags.clone(),
            plan,
            pipes,
            groups,
            obs_group,
            obs_uniform,
            phi,
            outbuf,
            partials,
            pops,
            uniforms: [u_even, u_odd],
            flag_buf: flags,
            boundary_buf: bbuf,
            grain_buf: gbuf,
            nboundary: nb,
            map,
            slots,
            pending: Vec::new(),
            water_covered: 0.0,
            water_uncovered: 0.0,
            water_shifted: 0.0,
            step: 0,
            snapshot: None,
            ctx,
        })
    }

    pub fn memory_plan(&self) -> &MemoryPlan {
        &self.plan
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    fn parity(&self) -> usize {
        (self.step % 2) as usize
    }

    /// Phase and wetting passes for the current parity (phi of the current state).
    fn encode_phase(&self, pass: &mut wgpu::ComputePass<'_>, group: &wgpu::BindGroup) {
        let (x, y) = dispatch_dims(self.dims.count() as u32);
        pass.set_bind_group(0, group, &[]);
        pass.set_pipeline(&self.pipes.phase);
        pass.dispatch_workgroups(x, y, 1);
        if self.nboundary > 0 {
            let (bx, by) = dispatch_dims(self.nboundary);
            pass.set_pipeline(&self.pipes.wetting);
            pass.dispatch_workgroups(bx, by, 1);
        }
    }

    fn wait(&self, what: &str) -> anyhow::Result<()> {
        self.ctx
            .device
            .poll(wgpu::PollType::Wait { submission_index: None, timeout: None })
            .map_err(|e| GpuError::Runtime { what: what.into(), msg: e.to_string() })?;
        Ok(())
    }

    /// Copy `size` bytes of `src` from `offset` to the host.
    fn read(&self, src: &wgpu::Buffer, offset: u64, size: u64, enc: Option<wgpu::CommandEncoder>) -> anyhow::Result<Vec<u8>> {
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

    fn params(&self, parity: u32, offset: u32, count: u32) -> Params {
        Params {
            parity,
            offset,
            count,
            nboundary: self.nboundary,
            moving: self.map.grains.iter().any(|g| g.is_moving()) as u32,
            ngrains: self.map.grains.len() as u32,
            amount: 0,
            pad: 0,
        }
    }

    fn set_obs(&self, offset: u32, count: u32) {
        let p = self.params(self.parity() as u32, offset, count);
        self.ctx.queue.write_buffer(&self.obs_uniform, 0, bytemuck::bytes_of(&p));
    }

    /// The grain table on the device (kinematics and segments).
    fn upload_grains(&self) {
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
    fn apply_pending(&mut self) -> anyhow::Result<()> {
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
                self.set_obs(split as u32, batch.len() as u32);
                let mut enc = self.ctx.device.create_command_encoder(&Default::default());
                {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    pass.set_bind_group(0, &self.obs_group, &[]);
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
                        self.water_covered += phi as f64;
                    } else {
                        self.water_uncovered += phi as f64;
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

    fn copy_all(&self, from: &[&wgpu::Buffer], to: &[&wgpu::Buffer]) {
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        for (a, b) in from.iter().zip(to) {
            enc.copy_buffer_to_buffer(a, 0, b, 0, a.size());
        }
        self.ctx.queue.submit([enc.finish()]);
    }
}

impl Solver for GpuSolver {
    fn advance(&mut self, n: u64) -> anyhow::Result<()> {
        let (x, y) = dispatch_dims(self.dims.count() as u32);
        let mut left = n;
        while left > 0 {
            // A waiting repaint goes in at the first even step (natural layout).
            if !self.pending.is_empty() && self.step.is_multiple_of(2) {
                self.apply_pending()?;
            }
            let batch = if self.pending.is_empty() { left.min(STEPS_PER_SUBMIT) } else { 1 };
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                for s in 0..batch {
                    // phi of the state about to collide, then the collision itself
                    self.encode_phase(&mut pass, &self.groups[((self.step + s) % 2) as usize]);
                    pass.set_pipeline(&self.pipes.collide);
                    pass.dispatch_workgroups(x, y, 1);
                }
            }
            self.ctx.queue.submit([enc.finish()]);
            self.step += batch;
            left -= batch;
            // Keep at most one submission in flight: bounded queue, prompt error reports.
            self.wait("advancing")?;
        }
        Ok(())
    }

    fn step_count(&self) -> u64 {
        self.step
    }

    fn fields(&mut self) -> anyhow::Result<Fields> {
        let nn = self.dims.count();
        let mut f = Fields::zeroed(self.dims, self.flags.clone());
        let slab = self.plan.slab_nodes;
        let mut offset = 0;
        while offset < nn {
            let count = slab.min(nn - offset);
            self.set_obs(offset as u32, count as u32);
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                self.encode_phase(&mut pass, &self.obs_group);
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

    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        let nn = self.dims.count();
        let groups = (nn as u32).div_ceil(WORKGROUP).clamp(1, MAX_REDUCE_GROUPS as u32);
        self.set_obs(0, nn as u32);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.encode_phase(&mut pass, &self.obs_group);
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
            water_covered: self.water_covered,
            water_uncovered: self.water_uncovered,
            water_shifted: self.water_shifted,
        })
    }

    fn backend(&self) -> String {
        format!("gpu {} ({})", self.ctx.report.name, self.ctx.report.backend)
    }

    fn save_snapshot(&mut self) -> anyhow::Result<()> {
        if self.snapshot.is_none() {
            if let Some(b) = memory_budget(&self.ctx.report.device_type) {
                self.plan.check_budget(b, true)?;
            }
            let dev = &self.ctx.device;
            let mk = |b: &wgpu::Buffer| {
                dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("snapshot"),
                    size: b.size(),
                    usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            let copies: Vec<wgpu::Buffer> = self.pops.iter().map(mk).collect();
            let phi = mk(&self.phi);
            self.snapshot = Some((copies, phi, 0));
        }
        if let Some((copies, phi, _)) = &self.snapshot {
            let mut from: Vec<&wgpu::Buffer> = self.pops.iter().collect();
            from.push(&self.phi);
            let mut to: Vec<&wgpu::Buffer> = copies.iter().collect();
            to.push(phi);
            self.copy_all(&from, &to);
        }
        if let Some(s) = &mut self.snapshot {
            s.2 = self.step;
        }
        Ok(())
    }

    fn restore_snapshot(&mut self) -> anyhow::Result<bool> {
        let Some((copies, phi, step)) = &self.snapshot else {
            return Ok(false);
        };
        let mut from: Vec<&wgpu::Buffer> = copies.iter().collect();
        from.push(phi);
        let mut to: Vec<&wgpu::Buffer> = self.pops.iter().collect();
        to.push(&self.phi);
        self.copy_all(&from, &to);
        self.step = *step;
        self.wait("restoring a snapshot")?;
        Ok(true)
    }

    fn grains(&self) -> &[Sphere] {
        &self.map.grains
    }

    fn set_grains(&mut self, grains: &[Sphere]) -> anyhow::Result<()> {
        let r = self.map.update(grains, REPAINT_TOLERANCE)?;
        if !r.is_empty() {
            self.pending.push(r);
        }
        if self.pending.is_empty() || !self.step.is_multiple_of(2) {
            // Kinematics now (segments unchanged until the repaint is applied).
            self.upload_grains();
        } else {
            self.apply_pending()?;
        }
        Ok(())
    }

    fn save_state(&mut self) -> anyhow::Result<crate::solver::SolverState> {
        let mut buffers = Vec::with_capacity(self.pops.len());
        for b in &self.pops {
            buffers.push(self.read(b, 0, b.size(), None)?);
        }
        Ok(crate::solver::SolverState {
            backend: "gpu".into(),
            step: self.step,
            books: [self.water_covered, self.water_uncovered, self.water_shifted],
            buffers,
            grains: self.map.grains.clone(),
            painted: self.map.painted().to_vec(),
            pending: self.pending.clone(),
        })
    }

    fn load_state(&mut self, s: crate::solver::SolverState) -> anyhow::Result<()> {
        let sizes: Vec<usize> = self.pops.iter().map(|b| b.size() as usize).collect();
        crate::solver::resume_common(&s, "gpu", &sizes, &mut self.map)?;
        for (b, data) in self.pops.iter().zip(&s.buffers) {
            self.ctx.queue.write_buffer(b, 0, data);
        }
        [self.water_covered, self.water_uncovered, self.water_shifted] = s.books;
        self.step = s.step;
        self.pending = s.pending;
        self.upload_grains();
        self.wait("loading a checkpoint")?;
        Ok(())
    }

    fn shift_interface(&mut self, dxi: f64) -> anyhow::Result<f64> {
        crate::physics::shift::check(dxi, self.width)?;
        // The reduction's phase pass leaves phi of the current state in `phi`, which the
        // shift reads; the books take the difference of the two reductions (f32 partial
        // sums, f64 total).
        let before = self.diagnostics()?.water_volume;
        let mut p = self.params(self.parity() as u32, 0, self.dims.count() as u32);
        p.amount = (dxi as f32).to_bits();
        self.ctx.queue.write_buffer(&self.obs_uniform, 0, bytemuck::bytes_of(&p));
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            let (x, y) = dispatch_dims(self.dims.count() as u32);
            pass.set_bind_group(0, &self.obs_group, &[]);
            pass.set_pipeline(&self.pipes.shift);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.ctx.queue.submit([enc.finish()]);
        self.wait("shifting the interface")?;
        let added = self.diagnostics()?.water_volume - before;
        self.water_shifted += added;
        Ok(added)
    }

    fn grain_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>> {
        let ng = self.map.grains.len();
        if ng == 0 {
            return Ok(Vec::new());
        }
        self.set_obs(0, 0);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            self.encode_phase(&mut pass, &self.obs_group);
            let x = (ng as u32).min(65_535);
            pass.set_pipeline(&self.pipes.loads);
            pass.dispatch_workgroups(x, (ng as u32).div_ceil(x), 1);
        }
        let bytes = self.read(&self.outbuf, 0, (ng * LOAD_WORDS * 4) as u64, Some(enc))?;
        let v: &[f32] = bytemuck::cast_slice(&bytes);
        Ok(v.chunks_exact(LOAD_WORDS).map(|w| GrainLoad::from_words(&w.iter().map(|&x| x as f64).collect::<Vec<_>>())).collect())
    }
}

/// The process-wide GPU context (opened once; tests build many solvers on it).
pub fn shared_context() -> Result<Arc<GpuContext>, GpuError> {
    static CTX: std::sync::OnceLock<Result<Arc<GpuContext>, String>> = std::sync::OnceLock::new();
    CTX.get_or_init(|| GpuContext::new().map(Arc::new).map_err(|e| e.to_string())).clone().map_err(GpuError::Device)
}
