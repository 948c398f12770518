//! The kernels on the device: the step parameters (the uniform), the one bind-group layout
//! all kernels share, the pipelines built from the WGSL modules, and the dispatch grid.

use super::prelude::{self, WORKGROUP};

/// Uniform buffers in the kernels' bind group (the step parameters, `prm`).
pub const UNIFORM_BINDINGS: u32 = 1;
/// Storage buffers ahead of the populations: flags, phi, boundary list, read-back slab,
/// partials, grain table (bindings 1-6; their access as the shaders declare it).
const FIXED_STORAGE: [(u32, bool); 6] = [(1, false), (2, false), (3, true), (4, false), (5, false), (6, true)];

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub parity: u32,
    pub offset: u32,
    pub count: u32,
    pub nboundary: u32,
    pub moving: u32,
    pub ngrains: u32,
    /// A kernel's f32 argument as bits (the interface shift's dxi).
    pub amount: u32,
    pad: u32,
}

impl Params {
    /// Parameters of a pass over `count` entries from `offset`, at step parity `parity`.
    pub fn new(parity: u32, offset: u32, count: u32, nboundary: u32, moving: bool, ngrains: u32) -> Self {
        Params { parity, offset, count, nboundary, moving: moving as u32, ngrains, amount: 0, pad: 0 }
    }
}

pub struct Pipelines {
    pub phase: wgpu::ComputePipeline,
    pub wetting: wgpu::ComputePipeline,
    pub collide: wgpu::ComputePipeline,
    pub fields: wgpu::ComputePipeline,
    pub reduce: wgpu::ComputePipeline,
    pub loads: wgpu::ComputePipeline,
    pub cover: wgpu::ComputePipeline,
    pub refill: wgpu::ComputePipeline,
    pub settle: wgpu::ComputePipeline,
    pub shift: wgpu::ComputePipeline,
}

impl Pipelines {
    /// Compile every kernel with the grid's prelude `pre` (prelude::prelude) in `layout`.
    pub fn build(dev: &wgpu::Device, layout: &wgpu::PipelineLayout, pre: &str) -> Self {
        let module = |name: &str, kernel: &str| {
            dev.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(prelude::module_source(pre, kernel).into()),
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
                layout: Some(layout),
                module: m,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Pipelines {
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
        }
    }
}

/// The buffers every kernel binds, in binding order after the uniform.
pub struct Buffers<'a> {
    pub flags: &'a wgpu::Buffer,
    pub phi: &'a wgpu::Buffer,
    pub boundary: &'a wgpu::Buffer,
    pub out: &'a wgpu::Buffer,
    pub partials: &'a wgpu::Buffer,
    pub grains: &'a wgpu::Buffer,
    pub pops: &'a [wgpu::Buffer],
}

/// The one bind-group layout of all kernels: the uniform, the fixed storage buffers, then
/// `npops` population chunks from prelude::FIRST_POP_BINDING.
pub fn bind_group_layout(dev: &wgpu::Device, npops: usize) -> wgpu::BindGroupLayout {
    let mut entries = vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
        count: None,
    }];
    entries.extend(FIXED_STORAGE.iter().map(|&(b, read_only)| storage_entry(b, read_only)));
    entries.extend((0..npops as u32).map(|k| storage_entry(prelude::FIRST_POP_BINDING + k, false)));
    dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("lbm"), entries: &entries })
}

/// A bind group of `layout` with the step parameters in `uniform`.
pub fn bind_group(dev: &wgpu::Device, layout: &wgpu::BindGroupLayout, uniform: &wgpu::Buffer, b: &Buffers<'_>) -> wgpu::BindGroup {
    let fixed = [b.flags, b.phi, b.boundary, b.out, b.partials, b.grains];
    let mut e = vec![wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() }];
    e.extend(
        FIXED_STORAGE.iter().zip(fixed).map(|(&(binding, _), buf)| wgpu::BindGroupEntry { binding, resource: buf.as_entire_binding() }),
    );
    e.extend(
        b.pops
            .iter()
            .enumerate()
            .map(|(k, buf)| wgpu::BindGroupEntry { binding: prelude::FIRST_POP_BINDING + k as u32, resource: buf.as_entire_binding() }),
    );
    dev.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("lbm"), layout, entries: &e })
}

/// Workgroups for `threads` threads, as an (x, y) grid within the 65,535 per-dimension limit.
pub fn dispatch_dims(threads: u32) -> (u32, u32) {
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
