//! An open device (`GpuContext`): the adapter chosen, its caps, the errors it reports, the
//! buffer pool every kernel draws from, and the two steps every kernel shares: building a
//! pipeline and reading results back.

use super::adapters::{AdapterSummary, all_adapters, backend_name, names_adapter, summary};
use super::pool::BufferPool;
use super::source::Shader;
use super::{DeviceCaps, GpuError};
use crate::wording::ADAPTER_FILTER;
use std::sync::{Arc, Mutex, MutexGuard};

/// A multi-line driver or validation message on one line.
pub fn one_line(text: impl std::fmt::Display) -> String {
    text.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// An open device and what the kernels need to know about it.
pub struct GpuContext {
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter it was opened on.
    pub adapter: AdapterSummary,
    /// The limits it was opened with.
    pub limits: wgpu::Limits,
    /// The limits and properties the kernels are sized by.
    pub caps: DeviceCaps,
    /// The kernels run in f64 (SHADER_F64), else in f32 (`caps.f64`).
    pub f64: bool,
    /// A software adapter (`caps.software`).
    pub software: bool,
    /// Why this adapter was taken (`choose_adapter`), for `auto`'s note.
    pub chosen: String,
    /// The first uncaptured error or device loss, if any.
    failure: Arc<Mutex<Option<String>>>,
    /// Held for the whole of a kernel's run, so that runs from several threads take turns.
    pool: Mutex<BufferPool>,
}

/// `GRIDMAP_FORCE_F32=1`: the f32 kernels even where the adapter has SHADER_F64, so that a
/// software adapter can run the f32 path (tests of it; not for production runs).
fn force_f32() -> bool {
    std::env::var("GRIDMAP_FORCE_F32").as_deref() == Ok("1")
}

/// The best adapter that `filter` names (`adapters::names_adapter`; any adapter without one),
/// and why it was taken: the preference among the adapters it names.
fn choose_adapter(filter: Option<&str>) -> Result<(wgpu::Adapter, String), GpuError> {
    let mut adapters = all_adapters();
    if adapters.is_empty() {
        return Err(GpuError::NoAdapter);
    }
    let label = |a: &wgpu::Adapter| {
        let info = a.get_info();
        format!("{} {}", backend_name(info.backend), info.name)
    };
    let names: Vec<String> = adapters.iter().map(label).collect();
    if let Some(f) = filter {
        adapters.retain(|a| {
            let info = a.get_info();
            names_adapter(f, &info.name, backend_name(info.backend))
        });
    }
    let candidates = adapters.len();
    // `all_adapters` sorts by preference: the first is the best.
    let best = adapters.into_iter().next().ok_or_else(|| GpuError::NoMatchingAdapter {
        filter: filter.unwrap_or("").to_string(),
        found: names.join(", "),
    })?;
    let why = match (filter, candidates) {
        (Some(f), 1) => format!("the one adapter {ADAPTER_FILTER} {f} names"),
        (Some(f), n) => format!("the best of {n} adapters {ADAPTER_FILTER} {f} names: {PREFERENCE}"),
        (None, 1) => "the one adapter found".to_string(),
        (None, n) => format!("the best of {n} adapters ({}): {PREFERENCE}", names.join(", ")),
    };
    Ok((best, why))
}

/// How `choose_adapter` ranks adapters, for its notes.
const PREFERENCE: &str = "discrete GPU > integrated > software, then Vulkan > Metal > DX12 > GL";

impl GpuContext {
    /// Opens the most capable adapter that `filter` names (a backend, `BACKEND:NAME`, or a
    /// substring of the adapter's name, any case; `adapters::names_adapter`). Software
    /// adapters (llvmpipe/lavapipe) are taken only with `allow_software`.
    pub fn open(filter: Option<&str>, allow_software: bool) -> Result<GpuContext, GpuError> {
        let (adapter, chosen) = choose_adapter(filter)?;
        let info = adapter.get_info();
        let software = info.device_type == wgpu::DeviceType::Cpu;
        if software && !allow_software {
            return Err(GpuError::SoftwareOnly(info.name));
        }
        let f64 = adapter.features().contains(wgpu::Features::SHADER_F64) && !force_f32();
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
        let (device, queue) = pollster::block_on(adapter.request_device(&desc)).map_err(|e| GpuError::OpenDevice {
            adapter: info.name.clone(),
            message: one_line(e),
        })?;
        let failure = Arc::new(Mutex::new(None::<String>));
        let on_error = failure.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            on_error
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert_with(|| one_line(e));
        }));
        let on_lost = failure.clone();
        device.set_device_lost_callback(move |reason, msg| {
            on_lost
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert_with(|| format!("device lost ({reason:?}): {msg}"));
        });
        Ok(GpuContext {
            device,
            queue,
            adapter: summary(&adapter),
            caps: DeviceCaps::new(&info.name, &limits, f64, software),
            limits,
            f64,
            software,
            chosen,
            failure,
            pool: Mutex::new(BufferPool::default()),
        })
    }

    /// The compute pipeline of `shader` (entry point `main`, its override constants set), from
    /// the module `make` creates from the descriptor (kernels that run without wgpu's bounds
    /// checks say why it is safe there), or the validation error that stopped it, on one line.
    pub fn compute_pipeline(
        &self,
        shader: &Shader,
        make: impl FnOnce(&wgpu::Device, wgpu::ShaderModuleDescriptor) -> wgpu::ShaderModule,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let desc = wgpu::ShaderModuleDescriptor {
            label: Some(shader.name),
            source: wgpu::ShaderSource::Wgsl(shader.text.as_str().into()),
        };
        let module = make(&self.device, desc);
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(shader.name),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &shader.constants,
                ..Default::default()
            },
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::KernelBuild {
                kernel: shader.name,
                adapter: self.adapter.name.clone(),
                message: one_line(e),
            });
        }
        Ok(pipeline)
    }

    /// The bind group of `pipeline`'s group 0 with `buffers` at bindings 0, 1, ... in order.
    pub fn bind_group(
        &self,
        label: &str,
        pipeline: &wgpu::ComputePipeline,
        buffers: &[&wgpu::Buffer],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }

    /// Maps `slice` of a staging buffer after the submitted work, waiting for the device and
    /// turning a device loss, a validation error or a failed mapping into one error.
    pub fn read_back<'a>(&self, slice: &wgpu::BufferSlice<'a>) -> Result<wgpu::BufferView, GpuError> {
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Wait(one_line(e)))?;
        if let Some(f) = self.failure() {
            return Err(GpuError::Reported(f));
        }
        rx.recv()
            .map_err(|_| GpuError::ReadbackDropped)?
            .map_err(|e| GpuError::ReadBack(e.to_string()))?;
        slice.get_mapped_range().map_err(|e| GpuError::ReadBack(e.to_string()))
    }

    /// The largest buffer a kernel can bind as storage on this device, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.caps.max_binding()
    }

    /// The first error the device reported, if any.
    pub fn failure(&self) -> Option<String> {
        self.failure.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// The precision the kernels run in, and the cross-product tolerance that goes with it.
    pub fn precision(&self) -> (&'static str, f64) {
        if self.f64 {
            ("f64", crate::kernels::cpu::interior2d::CROSS_REL_TOL)
        } else {
            ("f32", super::interior2d::CROSS_REL_TOL_F32 as f64)
        }
    }

    /// Runs `work` with the buffer pool, which it holds throughout (other runs wait). A run
    /// that fails empties the pool: it may have left a buffer mapped or in use.
    pub fn with_pool<T>(&self, work: impl FnOnce(&mut Buffers<'_>) -> Result<T, GpuError>) -> Result<T, GpuError> {
        let mut pool = self.lock_pool();
        let mut buffers = Buffers {
            ctx: self,
            pool: &mut pool,
        };
        let result = work(&mut buffers);
        if result.is_err() {
            pool.clear();
        }
        result
    }

    fn lock_pool(&self) -> MutexGuard<'_, BufferPool> {
        self.pool.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The pool during one run: buffers by label, sized for this device.
pub struct Buffers<'a> {
    ctx: &'a GpuContext,
    pool: &'a mut BufferPool,
}

impl Buffers<'_> {
    /// A buffer of at least `size` bytes for `label`.
    pub fn get(&mut self, label: &'static str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        self.pool
            .get(&self.ctx.device, self.ctx.max_binding(), label, size, usage)
    }

    /// A storage buffer, with `extra` usages.
    pub fn storage(&mut self, label: &'static str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
        self.get(label, size, wgpu::BufferUsages::STORAGE | extra)
    }

    /// A uniform buffer the host writes.
    pub fn uniform(&mut self, label: &'static str, size: u64) -> wgpu::Buffer {
        self.get(label, size, wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST)
    }

    /// A storage buffer holding `contents` (the host writes it).
    pub fn storage_with(&mut self, label: &'static str, contents: &[u8]) -> wgpu::Buffer {
        let b = self.storage(label, contents.len() as u64, wgpu::BufferUsages::COPY_DST);
        self.ctx.queue.write_buffer(&b, 0, contents);
        b
    }

    /// A staging buffer the host maps to read results.
    pub fn staging(&mut self, label: &'static str, size: u64) -> wgpu::Buffer {
        self.get(label, size, wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST)
    }
}
