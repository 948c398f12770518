//! Adapter and device: which GPU, with which limits.
//!
//! Picks a real GPU when there is one, else Mesa's lavapipe (Vulkan on the CPU), and asks
//! for the adapter's own storage limits rather than WebGPU's defaults, so large grids can
//! bind up to what the hardware allows. `LBM_ADAPTER=<substring>` picks by name.

use serde::Serialize;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no GPU adapter found (on a machine without a GPU install Mesa's lavapipe: apt-get install mesa-vulkan-drivers)")]
    NoAdapter,
    #[error("no adapter matches LBM_ADAPTER={0:?}; available: {1}")]
    NoMatch(String, String),
    #[error("could not open the GPU device: {0}")]
    Device(String),
    #[error(transparent)]
    Plan(#[from] super::layout::PlanError),
    #[error("GPU error while {what}: {msg}")]
    Runtime { what: String, msg: String },
    #[error("scene uses {lg} for hydrodynamics and {lh} for the phase field, but every {lh} direction must also be a {lg} direction")]
    Lattices { lg: &'static str, lh: &'static str },
}

#[derive(Clone, Debug, Serialize)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_storage_buffers_per_shader_stage: u32,
    /// Storage and uniform buffers together (wgpu's combined per-stage limit).
    pub max_buffers_per_shader_stage: u32,
    pub max_compute_workgroups_per_dimension: u32,
}

impl std::fmt::Display for AdapterReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({}, {}, driver {}): max storage binding {} MiB, max buffer {} MiB, {} storage buffers per stage ({} buffers in all)",
            self.name,
            self.backend,
            self.device_type,
            self.driver,
            self.max_storage_buffer_binding_size >> 20,
            self.max_buffer_size >> 20,
            self.max_storage_buffers_per_shader_stage,
            self.max_buffers_per_shader_stage
        )
    }
}

fn report(a: &wgpu::Adapter) -> AdapterReport {
    let i = a.get_info();
    let l = a.limits();
    AdapterReport {
        name: i.name,
        backend: format!("{:?}", i.backend),
        device_type: format!("{:?}", i.device_type),
        driver: format!("{} {}", i.driver, i.driver_info).trim().to_string(),
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_buffer_size: l.max_buffer_size,
        max_storage_buffers_per_shader_stage: l.max_storage_buffers_per_shader_stage,
        max_buffers_per_shader_stage: l.max_buffers_and_acceleration_structures_per_shader_stage,
        max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
    }
}

fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    // Compute only: Vulkan, Metal and DX12 run our kernels; GL lacks what we need.
    desc.backends = wgpu::Backends::PRIMARY;
    wgpu::Instance::new(desc)
}

fn adapters() -> Vec<wgpu::Adapter> {
    pollster::block_on(instance().enumerate_adapters(wgpu::Backends::PRIMARY))
}

/// One line per adapter, for `lbm-server info`.
pub fn describe_adapters() -> Vec<AdapterReport> {
    adapters().iter().map(report).collect()
}

/// An open device plus what we know of it.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub report: AdapterReport,
    pub limits: wgpu::Limits,
}

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

impl GpuContext {
    pub fn new() -> Result<Self, GpuError> {
        let mut list = adapters();
        if list.is_empty() {
            return Err(GpuError::NoAdapter);
        }
        list.sort_by_key(|a| rank(a.get_info().device_type));
        let adapter = match std::env::var("LBM_ADAPTER") {
            Ok(want) if !want.is_empty() => {
                let names: Vec<String> = list.iter().map(|a| a.get_info().name).collect();
                let lw = want.to_lowercase();
                list.into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&lw))
                    .ok_or_else(|| GpuError::NoMatch(want.clone(), names.join(", ")))?
            }
            _ => list.swap_remove(0),
        };
        let al = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
            max_buffer_size: al.max_buffer_size,
            max_storage_buffers_per_shader_stage: al.max_storage_buffers_per_shader_stage,
            // wgpu 30 also caps storage + uniform buffers together (28 by default): a grid
            // cut into many population chunks (lavapipe's 128 MiB bindings above ~290^3)
            // needs the adapter's own figure, as for the storage count above.
            max_buffers_and_acceleration_structures_per_shader_stage: al.max_buffers_and_acceleration_structures_per_shader_stage,
            max_compute_workgroup_storage_size: al.max_compute_workgroup_storage_size,
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("lbm-server"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(GpuContext { device, queue, report: report(&adapter), limits })
    }
}
