//! The GPU backend: wgpu 30 + WGSL compute kernels (in `shaders/`), f32, one population
//! copy (AA pattern), structure of arrays, reductions on the device.
//!
//! Runs on any Vulkan/Metal/DX12 GPU and, in CI, on Mesa's lavapipe. The kernels are
//! the f32 twins of `cpu::CpuSolver`; `tests/gpu_vs_cpu.rs` holds them to each other.

mod boundary;
pub mod budget;
pub mod context;
mod kernels;
pub mod layout;
mod populations;
pub mod prelude;
pub mod solver;

pub use context::{describe_adapters, AdapterReport, GpuContext, GpuError};
pub use layout::MemoryPlan;
pub use solver::{shared_context, GpuSolver};
