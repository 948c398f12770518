//! The GPU solver: buffers, pipelines and the time loop on the device.
//!
//! A time step is three dispatches in one compute pass (phase, wetting, collide); many
//! steps go into one queue submission. Parity (even/odd step of the AA pattern) is the only
//! thing that changes between steps, so two uniform buffers and two bind groups hold it.

mod readback;
mod repaint;

use super::boundary::{boundary_slots, grain_words, Slots, REMAP_BATCH};
use super::budget::{memory_budget, plan_for};
use super::context::{GpuContext, GpuError};
use super::kernels::{self, dispatch_dims, Params, Pipelines};
use super::layout::{MemoryPlan, MAX_REDUCE_GROUPS, OUT_WORDS, PARTIAL_WORDS};
use super::{populations, prelude};
use crate::grid::{Dims, Setup, FLUID};
use crate::lattice::{Lattice, LatticeKind};
use crate::particles::loads::LOAD_WORDS;
use crate::particles::solid_map::REPAINT_TOLERANCE;
use crate::particles::{GrainLoad, Remap, SolidMap, Sphere};
use crate::solver::{Diagnostics, Fields, Solver, WaterBooks};
use std::sync::Arc;
use wgpu::util::DeviceExt;

/// Steps encoded per queue submission.
const STEPS_PER_SUBMIT: u64 = 64;

pub struct GpuSolver {
    ctx: Arc<GpuContext>,
    dims: Dims,
    flags: Vec<u32>,
    /// Interface width W (lu), for the shift's bound.
    width: f64,
    plan: MemoryPlan,
    pipes: Pipelines,
    /// Bind groups for even and odd steps, and for the one-off passes between steps
    /// (read-backs, repaints, the shift), which have their own uniform.
    groups: [wgpu::BindGroup; 2],
    pass_group: wgpu::BindGroup,
    pass_uniform: wgpu::Buffer,
    phi: wgpu::Buffer,
    outbuf: wgpu::Buffer,
    /// The reduction kernels' per-workgroup partial sums; also the staging area of repaint batches.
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
    books: WaterBooks,
    step: u64,
    snapshot: Option<(Vec<wgpu::Buffer>, wgpu::Buffer, u64)>,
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
        let empty = |label: &str, words: usize| {
            dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: (words * 4) as u64,
                usage: storage,
                mapped_at_creation: false,
            })
        };
        let outbuf = empty("field slab", (plan.slab_nodes * OUT_WORDS).max(map.grains.len() * LOAD_WORDS).max(REMAP_BATCH));
        let partials = empty("partials", MAX_REDUCE_GROUPS * PARTIAL_WORDS);
        let pops = populations::equilibrium(dev, setup, &plan, &lg, &lh, storage);

        let bgl = kernels::bind_group_layout(dev, pops.len());
        let layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lbm"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let moving = map.grains.iter().any(|g| g.is_moving());
        let ngrains = map.grains.len() as u32;
        let uniform = |parity: u32| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("params"),
                contents: bytemuck::bytes_of(&Params::new(parity, 0, 0, nb, moving, ngrains)),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        let uniforms = [uniform(0), uniform(1)];
        let pass_uniform = uniform(0);
        let buffers =
            kernels::Buffers { flags: &flags, phi: &phi, boundary: &bbuf, out: &outbuf, partials: &partials, grains: &gbuf, pops: &pops };
        let groups = [0, 1].map(|k| kernels::bind_group(dev, &bgl, &uniforms[k], &buffers));
        let pass_group = kernels::bind_group(dev, &bgl, &pass_uniform, &buffers);
        let pipes = Pipelines::build(dev, &layout, &prelude::prelude(dims, &setup.params, &plan));
        if let Some(e) = pollster::block_on(val.pop()) {
            return Err(GpuError::Runtime { what: "building kernels".into(), msg: e.to_string() });
        }
        if let Some(e) = pollster::block_on(oom.pop()) {
            return Err(GpuError::Runtime {
                what: format!("allocating {:.2} GiB for {} nodes", plan.device_bytes as f64 / (1u64 << 30) as f64, nn),
                msg: e.to_string(),
            });
        }
        Ok(GpuSolver {
            dims,
            width: setup.params.width,
            flags: setup.flags.clone(),
            plan,
            pipes,
            groups,
            pass_group,
            pass_uniform,
            phi,
            outbuf,
            partials,
            pops,
            uniforms,
            flag_buf: flags,
            boundary_buf: bbuf,
            grain_buf: gbuf,
            nboundary: nb,
            map,
            slots,
            pending: Vec::new(),
            books: WaterBooks::default(),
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

    fn params(&self, parity: u32, offset: u32, count: u32) -> Params {
        let moving = self.map.grains.iter().any(|g| g.is_moving());
        Params::new(parity, offset, count, self.nboundary, moving, self.map.grains.len() as u32)
    }

    /// The one-off passes' parameters: `count` entries from `offset`, at the current parity.
    fn set_pass(&self, offset: u32, count: u32) {
        let p = self.params(self.parity() as u32, offset, count);
        self.ctx.queue.write_buffer(&self.pass_uniform, 0, bytemuck::bytes_of(&p));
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
        self.read_fields()
    }

    fn diagnostics(&mut self) -> anyhow::Result<Diagnostics> {
        self.read_diagnostics()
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
            books: self.books,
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
        self.books = s.books;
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
        self.ctx.queue.write_buffer(&self.pass_uniform, 0, bytemuck::bytes_of(&p));
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            let (x, y) = dispatch_dims(self.dims.count() as u32);
            pass.set_bind_group(0, &self.pass_group, &[]);
            pass.set_pipeline(&self.pipes.shift);
            pass.dispatch_workgroups(x, y, 1);
        }
        self.ctx.queue.submit([enc.finish()]);
        self.wait("shifting the interface")?;
        let added = self.diagnostics()?.water_volume - before;
        self.books.shifted += added;
        Ok(added)
    }

    fn grain_loads(&mut self) -> anyhow::Result<Vec<GrainLoad>> {
        self.read_loads()
    }
}

/// The process-wide GPU context (opened once; tests build many solvers on it).
pub fn shared_context() -> Result<Arc<GpuContext>, GpuError> {
    static CTX: std::sync::OnceLock<Result<Arc<GpuContext>, String>> = std::sync::OnceLock::new();
    CTX.get_or_init(|| GpuContext::new().map(Arc::new).map_err(|e| e.to_string())).clone().map_err(GpuError::Device)
}
