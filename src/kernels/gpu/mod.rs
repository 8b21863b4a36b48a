//! The GPU path: wgpu on every backend it has (Vulkan, Metal, DX12, GL), headless (no window,
//! no surface). Split as in wgpu's
//! `hello_compute`: getting an adapter and device (`GpuContext`) is apart from running a kernel
//! on it, so tests and the CLI reuse one device. One job a file:
//! - `adapters`: finding adapters and summarising them;
//! - `context`: the open device, pipeline building, readback, and the buffer pool's use;
//! - `caps`: the device's limits as plain numbers, which every sizing rule takes;
//! - `source`: building a kernel's WGSL (shared preludes, overrides, the f32 build);
//! - `pool`: the buffers kept from run to run for every kernel;
//! - `error`: `GpuError`;
//! - one host per kernel: `interior2d`, and `interior_nd` (a file per dispatch layout).
//!
//! This module depends on `cpu` (the kernels' parameter blocks and constants) and on nothing
//! above it: `backend` calls it, never the other way round.

pub mod adapters;
pub mod caps;
mod context;
pub mod error;
pub mod interior2d;
pub mod interior_nd;
pub mod pool;
pub mod source;

pub use adapters::{AdapterSummary, BACKEND_ORDER, BACKENDS, backend_name, list_adapters, names_adapter, preference};
pub use caps::DeviceCaps;
pub use context::{Buffers, GpuContext, one_line};
pub use error::{GpuError, LayoutRefusal};
pub use source::Shader;
