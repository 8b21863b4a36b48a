//! Finding adapters: every adapter on every backend this build has (Vulkan, Metal, DX12, GL),
//! its summary for `gridmap adapters`, which of them `--adapter` names, and the preference
//! among them.

use serde::Serialize;

/// The wgpu backends gridmap asks for. wgpu builds each only where the platform has it
/// (Metal on Apple targets, DX12 on Windows, Vulkan and GL where their loaders are), so on a
/// platform without one it simply finds no adapter there.
pub const BACKENDS: wgpu::Backends = wgpu::Backends::VULKAN
    .union(wgpu::Backends::METAL)
    .union(wgpu::Backends::DX12)
    .union(wgpu::Backends::GL);

/// The backends in the order `auto` prefers them, among adapters of the same device type, by
/// the names `--adapter` matches.
pub const BACKEND_ORDER: [(wgpu::Backend, &str); 4] = [
    (wgpu::Backend::Vulkan, "vulkan"),
    (wgpu::Backend::Metal, "metal"),
    (wgpu::Backend::Dx12, "dx12"),
    (wgpu::Backend::Gl, "gl"),
];

/// One adapter as `gridmap adapters` lists it.
#[derive(Clone, Debug, Serialize)]
pub struct AdapterSummary {
    /// The adapter's name.
    pub name: String,
    /// The wgpu backend: "vulkan", "metal", "dx12" or "gl".
    pub backend: String,
    /// `DiscreteGpu`, `IntegratedGpu`, `Cpu` (software) and so on.
    pub device_type: String,
    /// The driver and its version.
    pub driver: String,
    /// Whether it runs f64 shaders (the kernels then run in f64).
    pub shader_f64: bool,
    /// The largest storage binding, bytes.
    pub max_storage_buffer_binding_size: u64,
    /// The largest buffer, bytes.
    pub max_buffer_size: u64,
    /// Workgroups per dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
    /// Invocations per workgroup.
    pub max_compute_invocations_per_workgroup: u32,
    /// Storage buffers per shader stage.
    pub max_storage_buffers_per_shader_stage: u32,
    /// Uniform buffers per shader stage.
    pub max_uniform_buffers_per_shader_stage: u32,
}

fn device_type(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete-gpu",
        wgpu::DeviceType::IntegratedGpu => "integrated-gpu",
        wgpu::DeviceType::VirtualGpu => "virtual-gpu",
        wgpu::DeviceType::Cpu => "cpu (software)",
        wgpu::DeviceType::Other => "other",
    }
}

/// The name of a wgpu backend as gridmap prints and matches it.
pub fn backend_name(b: wgpu::Backend) -> &'static str {
    BACKEND_ORDER
        .iter()
        .find(|(x, _)| *x == b)
        .map(|&(_, name)| name)
        .unwrap_or("other")
}

pub(super) fn summary(adapter: &wgpu::Adapter) -> AdapterSummary {
    let info = adapter.get_info();
    let limits = adapter.limits();
    AdapterSummary {
        name: info.name.clone(),
        backend: backend_name(info.backend).into(),
        device_type: device_type(info.device_type).into(),
        driver: format!("{} {}", info.driver, info.driver_info).trim().to_string(),
        shader_f64: adapter.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
        max_buffer_size: limits.max_buffer_size,
        max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
        max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
        max_storage_buffers_per_shader_stage: limits.max_storage_buffers_per_shader_stage,
        max_uniform_buffers_per_shader_stage: limits.max_uniform_buffers_per_shader_stage,
    }
}

/// Every adapter on every backend, best first (`preference`).
pub(super) fn all_adapters() -> Vec<wgpu::Adapter> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = BACKENDS;
    let instance = wgpu::Instance::new(desc);
    let mut adapters = pollster::block_on(instance.enumerate_adapters(BACKENDS));
    adapters.sort_by_key(|a| {
        let info = a.get_info();
        preference(info.device_type, info.backend)
    });
    adapters
}

/// Every adapter found, for `gridmap adapters`, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    all_adapters().iter().map(summary).collect()
}

/// Preference among adapters: real GPUs first, software rasterisers last; then the backend,
/// in `BACKEND_ORDER`.
pub fn preference(t: wgpu::DeviceType, b: wgpu::Backend) -> (u8, usize) {
    let device = match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let backend = BACKEND_ORDER
        .iter()
        .position(|(x, _)| *x == b)
        .unwrap_or(BACKEND_ORDER.len());
    (device, backend)
}

/// Whether `--adapter filter` names an adapter: a backend's name ("gl", "vulkan", "metal",
/// "dx12") names every adapter of that backend; `BACKEND:TEXT` ("gl:llvmpipe") the adapters of
/// that backend whose name contains TEXT; anything else the adapters whose name contains it.
/// Any case throughout.
pub fn names_adapter(filter: &str, name: &str, backend: &str) -> bool {
    let filter = filter.to_lowercase();
    let name = name.to_lowercase();
    if filter == backend {
        return true;
    }
    if let Some((b, text)) = filter.split_once(':')
        && BACKEND_ORDER.iter().any(|&(_, n)| n == b)
    {
        return b == backend && name.contains(text);
    }
    name.contains(&filter)
}

#[cfg(test)]
mod tests {
    use super::*;
    use wgpu::{Backend, DeviceType};

    #[test]
    fn a_filter_names_a_backend_a_backend_and_name_or_a_name() {
        let lp = "llvmpipe (LLVM 15.0.6, 256 bits)";
        assert!(names_adapter("gl", lp, "gl"));
        assert!(!names_adapter("gl", lp, "vulkan"));
        assert!(names_adapter("Vulkan", lp, "vulkan"));
        assert!(names_adapter("GL:LLVMpipe", lp, "gl"));
        assert!(!names_adapter("gl:llvmpipe", lp, "vulkan"));
        assert!(!names_adapter("gl:nvidia", lp, "gl"));
        assert!(names_adapter("llvm", lp, "vulkan"));
        assert!(!names_adapter("nvidia", lp, "gl"));
        // A colon that follows no backend's name is part of a name.
        assert!(names_adapter("a:b", "x a:b y", "gl"));
        assert!(!names_adapter("metal:llvm", lp, "gl"));
    }

    #[test]
    fn device_type_first_then_vulkan_metal_dx12_gl() {
        let order = [
            (DeviceType::DiscreteGpu, Backend::Vulkan),
            (DeviceType::DiscreteGpu, Backend::Metal),
            (DeviceType::DiscreteGpu, Backend::Dx12),
            (DeviceType::DiscreteGpu, Backend::Gl),
            (DeviceType::IntegratedGpu, Backend::Vulkan),
            (DeviceType::IntegratedGpu, Backend::Gl),
            (DeviceType::Cpu, Backend::Vulkan),
            (DeviceType::Cpu, Backend::Gl),
        ];
        let mut shuffled = order;
        shuffled.reverse();
        shuffled.sort_by_key(|&(t, b)| preference(t, b));
        assert_eq!(shuffled, order);
        assert_eq!(backend_name(Backend::Gl), "gl");
        assert_eq!(backend_name(Backend::Dx12), "dx12");
    }
}
