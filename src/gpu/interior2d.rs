//! Host side of `shaders/interior2d.wgsl` (mirror: `src/cpu/interior2d.rs`): uploads the axis
//! table, dispatches the grid in chunks that respect the adapter's limits, reduces the counts
//! on the device and reads the per-cell classes back only when asked.

use super::GpuContext;
use crate::class::ClassCounts;
use crate::cpu::interior2d::{CROSS_REL_TOL, Interior2dParams};
use crate::grid::AxisTable;
use wgpu::util::DeviceExt;

/// The WGSL source, as shipped.
pub const SOURCE: &str = include_str!("../../shaders/interior2d.wgsl");

/// Tolerance of the f32 build: rounding of f32 products is about 6e-8 relative.
pub const CROSS_REL_TOL_F32: f32 = 1e-5;

/// `@workgroup_size` of the kernel.
const WORKGROUP: u32 = 256;

/// Largest class buffer one chunk allocates: software adapters abort on out-of-memory, so the
/// tool caps allocations itself.
const CHUNK_BYTES: u64 = 64 << 20;

/// The shader for the device's precision: the f64 source as is, or its f32 build.
pub fn source(f64: bool) -> String {
    if f64 {
        return SOURCE.to_string();
    }
    SOURCE.replace("alias real = f64;", "alias real = f32;").replace(
        &format!("const CROSS_REL_TOL: real = {CROSS_REL_TOL:e};"),
        &format!("const CROSS_REL_TOL: real = {CROSS_REL_TOL_F32:e};"),
    )
}

/// `source(f64)` for an adapter: on a software adapter, with the counts added per invocation
/// and no barrier (`REDUCE_IN_WORKGROUP` in the WGSL says why).
pub fn source_for(f64: bool, software: bool) -> String {
    let s = source(f64);
    if !software {
        return s;
    }
    s.replace(
        "const REDUCE_IN_WORKGROUP: bool = true;",
        "const REDUCE_IN_WORKGROUP: bool = false;",
    )
}

/// How to cover the grid: folded (counts only), and an optional cap on rows per dispatch.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dispatch {
    pub fold: bool,
    pub max_chunk_rows: Option<u64>,
}

/// The compiled kernel on one device.
pub struct Interior2dKernel {
    pipeline: wgpu::ComputePipeline,
}

impl Interior2dKernel {
    /// The kernel built for this adapter (`source_for`).
    pub fn new(ctx: &GpuContext) -> Result<Interior2dKernel, String> {
        Interior2dKernel::with_reduction(ctx, !ctx.software)
    }

    /// The kernel with the counts reduced in workgroup memory or not, whatever the adapter
    /// (tests run the hardware build on a software adapter with it).
    pub fn with_reduction(ctx: &GpuContext, reduce_in_workgroup: bool) -> Result<Interior2dKernel, String> {
        let pipeline = ctx.compute_pipeline("interior2d", |device| {
            let desc = wgpu::ShaderModuleDescriptor {
                label: Some("interior2d"),
                source: wgpu::ShaderSource::Wgsl(source_for(ctx.f64, !reduce_in_workgroup).into()),
            };
            // SAFETY: every index the kernel forms is in bounds by construction: rows `i1`, its
            // folded partner `half - 1 - i1`, and `i2 < points` (loaded for live cells only), with
            // `j < n_modes`, index the `points * n_modes` axis table (checked against
            // `params` on the host before each dispatch), `r * words + word` the class buffer of
            // `rows * words` words, `lid < 4` the counters. The loop over `n_modes` ends.
            // Without the bounds checks wgpu would insert, the kernel runs markedly faster on
            // software adapters.
            unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
        })?;
        Ok(Interior2dKernel { pipeline })
    }

    /// Runs the whole `points x points` grid. With `classes`, fills it (`points * points`
    /// bytes, index `i1 * points + i2`); with `fold`, counts the fundamental domain only (the
    /// caller checks the grid is symmetric). `max_chunk_rows` caps the rows per dispatch below
    /// what the limits allow (tests use it to cross chunk borders). `progress` is told the
    /// rows done.
    pub fn run(
        &self,
        ctx: &GpuContext,
        points: usize,
        axis: &AxisTable,
        mut classes: Option<&mut [u8]>,
        how: Dispatch,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<ClassCounts, String> {
        let Dispatch { fold, max_chunk_rows } = how;
        let dev = &ctx.device;
        let limits = &ctx.limits;
        let axis_bytes: Vec<u8> = if ctx.f64 {
            bytemuck::cast_slice(&axis.values).to_vec()
        } else {
            let v: Vec<f32> = axis.values.iter().map(|&x| x as f32).collect();
            bytemuck::cast_slice(&v).to_vec()
        };
        let max_binding = ctx.max_binding();
        if axis_bytes.len() as u64 > max_binding {
            return Err(format!(
                "the axis table ({} bytes) exceeds the adapter's storage binding limit ({max_binding} bytes)",
                axis_bytes.len()
            ));
        }
        let words = points.div_ceil(4) as u64;
        let rows_total = crate::backend::Backend::dispatch_rows(points, fold);
        // Folded rows hold ceil(points / 2) + 1 cells (cpu::interior2d::fold_cell).
        let dispatch_words = if fold {
            (points.div_ceil(2) + 1).div_ceil(4) as u64
        } else {
            words
        };
        let groups_x = dispatch_words.div_ceil(WORKGROUP as u64);
        if groups_x > limits.max_compute_workgroups_per_dimension as u64 {
            return Err(format!(
                "a {points}-point axis needs {groups_x} workgroups per row, more than the adapter's {}",
                limits.max_compute_workgroups_per_dimension
            ));
        }
        let row_bytes = words * 4;
        // Rows per chunk: the dispatch limit, the binding and chunk-memory caps (when classes
        // are kept), and u32 counters that must not overflow (weights up to 8 when folded).
        let mut chunk_rows = (limits.max_compute_workgroups_per_dimension as u64).min(rows_total as u64);
        if classes.is_some() {
            chunk_rows = chunk_rows.min(max_binding.min(CHUNK_BYTES) / row_bytes).max(1);
        }
        chunk_rows = chunk_rows.min((u32::MAX as u64 / 8) / points as u64).max(1);
        if let Some(m) = max_chunk_rows {
            chunk_rows = chunk_rows.min(m.max(1));
        }

        let usage_storage = wgpu::BufferUsages::STORAGE;
        let params_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior2d params"),
            size: std::mem::size_of::<Interior2dParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let axis_buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("interior2d axis"),
            contents: &axis_bytes,
            usage: usage_storage,
        });
        let class_bytes = if classes.is_some() { chunk_rows * row_bytes } else { 4 };
        let classes_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior2d classes"),
            size: class_bytes,
            usage: usage_storage | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let counts_buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior2d counts"),
            size: 16,
            usage: usage_storage | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let staging = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("interior2d readback"),
            size: 16 + if classes.is_some() { class_bytes } else { 0 },
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("interior2d"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: axis_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: classes_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: counts_buf.as_entire_binding(),
                },
            ],
        });

        let mut total = ClassCounts::default();
        let mut start = 0u64;
        while start < rows_total as u64 {
            let rows = chunk_rows.min(rows_total as u64 - start);
            let params = Interior2dParams {
                points: points as u32,
                n_modes: axis.n_modes as u32,
                row_offset: start as u32,
                rows: rows as u32,
                folded: fold as u32,
                write_classes: classes.is_some() as u32,
                _pad: [0; 2],
            };
            ctx.queue.write_buffer(&params_buf, 0, bytemuck::bytes_of(&params));
            ctx.queue.write_buffer(&counts_buf, 0, &[0u8; 16]);
            let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("interior2d"),
            });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("interior2d"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(groups_x as u32, rows as u32, 1);
            }
            enc.copy_buffer_to_buffer(&counts_buf, 0, &staging, 0, 16);
            if classes.is_some() {
                enc.copy_buffer_to_buffer(&classes_buf, 0, &staging, 16, rows * row_bytes);
            }
            ctx.queue.submit([enc.finish()]);
            let read_len = 16 + if classes.is_some() { rows * row_bytes } else { 0 };
            let slice = staging.slice(0..read_len);
            {
                let view = ctx.read_back(&slice)?;
                let c: &[u32] = bytemuck::cast_slice(&view[..16]);
                total = total.merge(ClassCounts([c[0] as u64, c[1] as u64, c[2] as u64, c[3] as u64]));
                if let Some(out) = classes.as_deref_mut() {
                    for r in 0..rows as usize {
                        let src = 16 + r * row_bytes as usize;
                        let dst = (start as usize + r) * points;
                        out[dst..dst + points].copy_from_slice(&view[src..src + points]);
                    }
                }
            }
            staging.unmap();
            progress(rows);
            start += rows;
        }
        Ok(total)
    }
}
