//! The GPU path: wgpu on Vulkan, headless (no window, no surface). Split as in wgpu's
//! `hello_compute`: getting an adapter and device (`GpuContext`) is apart from running a kernel
//! on it (`interior2d`), so tests and the CLI reuse one device.

pub mod interior2d;
pub mod interior_nd;

use serde::Serialize;
use std::sync::{Arc, Mutex};

/// One adapter as `gridmap adapters` lists it.
#[derive(Clone, Debug, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub shader_f64: bool,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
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

fn summary(adapter: &wgpu::Adapter) -> AdapterSummary {
    let info = adapter.get_info();
    let limits = adapter.limits();
    AdapterSummary {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend).to_lowercase(),
        device_type: device_type(info.device_type).into(),
        driver: format!("{} {}", info.driver, info.driver_info).trim().to_string(),
        shader_f64: adapter.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
        max_buffer_size: limits.max_buffer_size,
        max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
        max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
    }
}

/// A multi-line driver or validation message on one line.
pub fn one_line(text: impl std::fmt::Display) -> String {
    text.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn all_adapters() -> Vec<wgpu::Adapter> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::VULKAN;
    let instance = wgpu::Instance::new(desc);
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN))
}

/// Every adapter found, for `gridmap adapters`.
pub fn list_adapters() -> Vec<AdapterSummary> {
    all_adapters().iter().map(summary).collect()
}

/// Preference among adapters: real GPUs first, software rasterisers last.
fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// An open device and what the kernels need to know about it.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
    pub limits: wgpu::Limits,
    /// The kernels run in f64 (SHADER_F64), else in f32.
    pub f64: bool,
    pub software: bool,
    /// The first uncaptured error or device loss, if any.
    failure: Arc<Mutex<Option<String>>>,
}

impl GpuContext {
    /// Opens the most capable adapter whose name contains `filter` (any case). Software
    /// adapters (llvmpipe/lavapipe) are taken only with `allow_software`.
    pub fn open(filter: Option<&str>, allow_software: bool) -> Result<GpuContext, String> {
        let mut adapters = all_adapters();
        if adapters.is_empty() {
            return Err(
                "no Vulkan adapter found (install a Vulkan driver, e.g. mesa-vulkan-drivers for lavapipe)".into(),
            );
        }
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        if let Some(f) = filter {
            let f = f.to_lowercase();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&f));
            if adapters.is_empty() {
                return Err(format!(
                    "no adapter name contains '{}'; found: {}",
                    filter.unwrap_or(""),
                    names.join(", ")
                ));
            }
        }
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        let adapter = adapters.into_iter().next().expect("not empty");
        let info = adapter.get_info();
        let software = info.device_type == wgpu::DeviceType::Cpu;
        if software && !allow_software {
            return Err(format!(
                "only a software adapter was found ({}); the CPU path is faster",
                info.name
            ));
        }
        let f64 = adapter.features().contains(wgpu::Features::SHADER_F64);
        let limits = adapter.limits();
        let desc = wgpu::DeviceDescriptor {
            label: Some("gridmap"),
            required_features: if f64 {
                wgpu::Features::SHADER_F64
            } else {
                wgpu::Features::empty()
            },
            required_limits: limits.clone(),
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&desc))
            .map_err(|e| format!("opening {} failed: {}", info.name, one_line(e)))?;
        let failure = Arc::new(Mutex::new(None::<String>));
        let on_error = failure.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            on_error.lock().unwrap().get_or_insert_with(|| one_line(e));
        }));
        let on_lost = failure.clone();
        device.set_device_lost_callback(move |reason, msg| {
            on_lost
                .lock()
                .unwrap()
                .get_or_insert_with(|| format!("device lost ({reason:?}): {msg}"));
        });
        Ok(GpuContext {
            device,
            queue,
            adapter: summary(&adapter),
            limits,
            f64,
            software,
            failure,
        })
    }

    /// The compute pipeline of kernel `name` (entry point `main`) from the module `make`
    /// builds, or the validation error that stopped it, on one line.
    pub fn compute_pipeline(
        &self,
        name: &str,
        make: impl FnOnce(&wgpu::Device) -> wgpu::ShaderModule,
    ) -> Result<wgpu::ComputePipeline, String> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = make(&self.device);
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(format!(
                "the {name} kernel does not build on {}: {}",
                self.adapter.name,
                one_line(e)
            ));
        }
        Ok(pipeline)
    }

    /// Maps `slice` of a staging buffer after the submitted work, waiting for the device and
    /// turning a device loss, a validation error or a failed mapping into one message.
    pub fn read_back<'a>(&self, slice: &wgpu::BufferSlice<'a>) -> Result<wgpu::BufferView, String> {
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| format!("waiting for the GPU failed: {}", one_line(e)))?;
        if let Some(f) = self.failure() {
            return Err(format!("the GPU reported: {f}"));
        }
        rx.recv()
            .map_err(|_| "the GPU readback was dropped".to_string())?
            .map_err(|e| format!("reading back from the GPU failed: {e}"))?;
        slice
            .get_mapped_range()
            .map_err(|e| format!("reading back from the GPU failed: {e}"))
    }

    /// The largest buffer a kernel can bind as storage on this device, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }

    /// The first error the device reported, if any.
    pub fn failure(&self) -> Option<String> {
        self.failure.lock().unwrap().clone()
    }

    /// The precision the kernels run in, and the cross-product tolerance that goes with it.
    pub fn precision(&self) -> (&'static str, f64) {
        if self.f64 {
            ("f64", crate::cpu::interior2d::CROSS_REL_TOL)
        } else {
            ("f32", interior2d::CROSS_REL_TOL_F32 as f64)
        }
    }
}
