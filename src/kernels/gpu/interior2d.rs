//! Host side of `shaders/interior2d.wgsl` (mirror: `src/kernels/cpu/interior2d.rs`): uploads the axis
//! table, dispatches the grid in chunks that respect the adapter's limits, reduces the counts
//! on the device and reads the per-cell classes back only when asked.

use super::context::Buffers;
use super::source::Shader;
use super::{DeviceCaps, GpuContext, GpuError};
use crate::kernels::class::ClassCounts;
use crate::kernels::cpu::interior2d::{CROSS_REL_TOL, Interior2dParams, dispatch_rows};
use crate::physics::grid::AxisTable;

/// The WGSL source, as shipped.
pub const SOURCE: &str = include_str!("../../../shaders/interior2d.wgsl");

/// Tolerance of the f32 build: rounding of f32 products is about 6e-8 relative.
pub const CROSS_REL_TOL_F32: f32 = 1e-5;

/// `@workgroup_size` of the kernel.
const WORKGROUP: u32 = 256;

/// Largest class buffer one chunk allocates: software adapters abort on out-of-memory, so the
/// tool caps allocations itself.
const CHUNK_BYTES: u64 = 64 << 20;

/// Bytes of the counts (four u32) at the start of the staging buffer.
const COUNTS_BYTES: u64 = 16;

/// The shader for a device: f64 or f32, with the counts reduced in workgroup memory or not
/// (`REDUCE_IN_WORKGROUP` in the WGSL says why software adapters do not).
pub fn shader(f64: bool, reduce_in_workgroup: bool) -> Result<Shader, GpuError> {
    let tol = if f64 { CROSS_REL_TOL } else { CROSS_REL_TOL_F32 as f64 };
    Ok(Shader::new("interior2d", &[SOURCE])
        .for_precision(f64)?
        .constant("CROSS_REL_TOL", tol)
        .constant("REDUCE_IN_WORKGROUP", reduce_in_workgroup as u8 as f64))
}

/// How to cover the grid: folded (counts only), and an optional cap on rows per dispatch.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dispatch {
    /// Counts only, over the fundamental domain where the grid is symmetric.
    pub fold: bool,
    /// At most this many rows per dispatch (default: as many as the limits allow).
    pub max_chunk_rows: Option<u64>,
}

/// How a run covers the grid on a device: workgroups per row and rows per dispatch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Chunking {
    /// Dispatch rows of the whole run (`dispatch_rows`).
    pub rows_total: u64,
    /// Workgroups along a row.
    pub groups_x: u64,
    /// Rows per dispatch.
    pub chunk_rows: u64,
    /// Bytes of one row of classes (`ceil(points / 4)` words).
    pub row_bytes: u64,
}

/// The chunking of a `points x points` grid on a device with `caps`; `keep_classes` when the
/// classes are read back.
pub fn chunking(caps: &DeviceCaps, points: usize, how: Dispatch, keep_classes: bool) -> Result<Chunking, GpuError> {
    let Dispatch { fold, max_chunk_rows } = how;
    let max_groups = caps.max_compute_workgroups_per_dimension;
    let rows_total = dispatch_rows(points, fold) as u64;
    let words = points.div_ceil(4) as u64;
    // Folded rows hold ceil(points / 2) + 1 cells (kernels::cpu::interior2d::fold_cell).
    let dispatch_words = if fold {
        (points.div_ceil(2) + 1).div_ceil(4) as u64
    } else {
        words
    };
    let groups_x = dispatch_words.div_ceil(WORKGROUP as u64);
    if groups_x > max_groups as u64 {
        return Err(GpuError::RowTooWide {
            points,
            groups: groups_x,
            limit: max_groups,
        });
    }
    let row_bytes = words * 4;
    // Rows per chunk: the dispatch limit, the binding and chunk-memory caps (when classes
    // are kept), and u32 counters that must not overflow (weights up to 8 when folded).
    let mut chunk_rows = (max_groups as u64).min(rows_total);
    if keep_classes {
        chunk_rows = chunk_rows.min(caps.max_binding().min(CHUNK_BYTES) / row_bytes).max(1);
    }
    chunk_rows = chunk_rows.min((u32::MAX as u64 / 8) / points as u64).max(1);
    if let Some(m) = max_chunk_rows {
        chunk_rows = chunk_rows.min(m.max(1));
    }
    Ok(Chunking {
        rows_total,
        groups_x,
        chunk_rows,
        row_bytes,
    })
}

/// The compiled kernel on one device.
pub struct Interior2dKernel {
    pipeline: wgpu::ComputePipeline,
}

/// The bound buffers of one run.
struct Bound {
    bind: wgpu::BindGroup,
    params: wgpu::Buffer,
    classes: wgpu::Buffer,
    counts: wgpu::Buffer,
    staging: wgpu::Buffer,
}

impl Interior2dKernel {
    /// The kernel built for this adapter (reduced in workgroup memory except on software
    /// adapters).
    pub fn new(ctx: &GpuContext) -> Result<Interior2dKernel, GpuError> {
        Interior2dKernel::with_reduction(ctx, !ctx.software)
    }

    /// The kernel with the counts reduced in workgroup memory or not, whatever the adapter
    /// (tests run the hardware build on a software adapter with it).
    pub fn with_reduction(ctx: &GpuContext, reduce_in_workgroup: bool) -> Result<Interior2dKernel, GpuError> {
        ctx.caps.fit(&super::caps::INTERIOR2D_BINDINGS)?;
        let pipeline = ctx.compute_pipeline(&shader(ctx.f64, reduce_in_workgroup)?, |device, desc| {
            // SAFETY: every index the kernel forms is in bounds by construction: rows `i1`, its
            // folded partner `half - 1 - i1`, and `i2 < points` (loaded for live cells only), with
            // `j < n_modes`, index the `points * n_modes` axis table (checked against
            // `params` on the host before each dispatch), `r * words + word` the class buffer of
            // `rows * words` words (or more: the pool may hand out a larger one), `lid < 4` the
            // counters. The loop over `n_modes` ends. Without the bounds checks wgpu would
            // insert, the kernel runs markedly faster on software adapters.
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
    ) -> Result<ClassCounts, GpuError> {
        let axis_bytes = axis_bytes(ctx, axis)?;
        let plan = chunking(&ctx.caps, points, how, classes.is_some())?;
        ctx.with_pool(|pool| {
            let bound = self.bind(ctx, pool, &axis_bytes, &plan, classes.is_some());
            let mut total = ClassCounts::default();
            let mut start = 0u64;
            while start < plan.rows_total {
                let rows = plan.chunk_rows.min(plan.rows_total - start);
                let params = Interior2dParams {
                    points: points as u32,
                    n_modes: axis.n_modes as u32,
                    row_offset: start as u32,
                    rows: rows as u32,
                    folded: how.fold as u32,
                    write_classes: classes.is_some() as u32,
                    _pad: [0; 2],
                };
                self.dispatch(ctx, &bound, &plan, &params);
                let counts = read_chunk(ctx, &bound.staging, &plan, &params, classes.as_deref_mut())?;
                total = total.merge(counts);
                progress(rows);
                start += rows;
            }
            Ok(total)
        })
    }

    /// The run's buffers from the pool, the axis table uploaded, bound in the order of the
    /// CPU mirror (0..3).
    fn bind(&self, ctx: &GpuContext, pool: &mut Buffers, axis_bytes: &[u8], plan: &Chunking, keep: bool) -> Bound {
        let class_bytes = if keep { plan.chunk_rows * plan.row_bytes } else { 4 };
        let src = wgpu::BufferUsages::COPY_SRC;
        let params = pool.uniform("interior2d params", std::mem::size_of::<Interior2dParams>() as u64);
        let axis = pool.storage_with("interior2d axis", axis_bytes);
        let classes = pool.storage("interior2d classes", class_bytes, src);
        let counts = pool.storage("interior2d counts", COUNTS_BYTES, src | wgpu::BufferUsages::COPY_DST);
        let staging = pool.staging("interior2d readback", COUNTS_BYTES + if keep { class_bytes } else { 0 });
        let bind = ctx.bind_group("interior2d", &self.pipeline, &[&params, &axis, &classes, &counts]);
        Bound {
            bind,
            params,
            classes,
            counts,
            staging,
        }
    }

    /// One chunk: the dispatch, then its counts (and classes) copied to the staging buffer in
    /// the same submission.
    fn dispatch(&self, ctx: &GpuContext, bound: &Bound, plan: &Chunking, params: &Interior2dParams) {
        ctx.queue.write_buffer(&bound.params, 0, bytemuck::bytes_of(params));
        ctx.queue.write_buffer(&bound.counts, 0, &[0u8; COUNTS_BYTES as usize]);
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("interior2d"),
        });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("interior2d"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bound.bind, &[]);
            pass.dispatch_workgroups(plan.groups_x as u32, params.rows, 1);
        }
        enc.copy_buffer_to_buffer(&bound.counts, 0, &bound.staging, 0, COUNTS_BYTES);
        if params.write_classes != 0 {
            let bytes = params.rows as u64 * plan.row_bytes;
            enc.copy_buffer_to_buffer(&bound.classes, 0, &bound.staging, COUNTS_BYTES, bytes);
        }
        ctx.queue.submit([enc.finish()]);
    }
}

/// The axis table in the device's precision, if it fits one binding.
fn axis_bytes(ctx: &GpuContext, axis: &AxisTable) -> Result<Vec<u8>, GpuError> {
    let bytes: Vec<u8> = if ctx.f64 {
        bytemuck::cast_slice(&axis.values).to_vec()
    } else {
        let v: Vec<f32> = axis.values.iter().map(|&x| x as f32).collect();
        bytemuck::cast_slice(&v).to_vec()
    };
    let limit = ctx.max_binding();
    if bytes.len() as u64 > limit {
        return Err(GpuError::AxisTableTooLarge {
            bytes: bytes.len() as u64,
            limit,
        });
    }
    Ok(bytes)
}

/// The counts of one chunk, and its classes into `classes` (rows `row_offset..` of the grid).
fn read_chunk(
    ctx: &GpuContext,
    staging: &wgpu::Buffer,
    plan: &Chunking,
    params: &Interior2dParams,
    classes: Option<&mut [u8]>,
) -> Result<ClassCounts, GpuError> {
    let (rows, points) = (params.rows as usize, params.points as usize);
    let class_bytes = if classes.is_some() {
        rows as u64 * plan.row_bytes
    } else {
        0
    };
    let slice = staging.slice(0..COUNTS_BYTES + class_bytes);
    let counts = {
        let view = ctx.read_back(&slice)?;
        let c: &[u32] = bytemuck::cast_slice(&view[..COUNTS_BYTES as usize]);
        if let Some(out) = classes {
            for r in 0..rows {
                let src = COUNTS_BYTES as usize + r * plan.row_bytes as usize;
                let dst = (params.row_offset as usize + r) * points;
                out[dst..dst + points].copy_from_slice(&view[src..src + points]);
            }
        }
        ClassCounts([c[0] as u64, c[1] as u64, c[2] as u64, c[3] as u64])
    };
    staging.unmap();
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::gpu::caps::published::{h100, lavapipe, without_f64};

    #[test]
    fn the_paper_grid_runs_in_one_chunk_on_both_adapters() {
        for caps in [lavapipe(), h100(), without_f64(h100())] {
            let whole = chunking(&caps, 159, Dispatch::default(), true).unwrap();
            assert_eq!(
                whole,
                Chunking {
                    rows_total: 159,
                    groups_x: 1,
                    chunk_rows: 159,
                    row_bytes: 160
                }
            );
            let folded = Dispatch {
                fold: true,
                max_chunk_rows: None,
            };
            let counts = chunking(&caps, 159, folded, false).unwrap();
            assert_eq!((counts.rows_total, counts.groups_x, counts.chunk_rows), (40, 1, 40));
        }
    }

    #[test]
    fn large_grids_are_chunked_by_the_limits() {
        // 16,383 points (268 M cells): classes kept, 64 MiB per chunk caps the rows.
        let (lp, h) = (lavapipe(), h100());
        let keep = chunking(&lp, 16_383, Dispatch::default(), true).unwrap();
        assert_eq!((keep.groups_x, keep.row_bytes), (16, 16_384));
        assert_eq!(keep.chunk_rows, (64 << 20) / 16_384);
        assert_eq!(chunking(&h, 16_383, Dispatch::default(), true).unwrap(), keep);
        // The 64 M-cell grid (8,191 points) keeps its classes in one chunk.
        let one = chunking(&lp, 8191, Dispatch::default(), true).unwrap();
        assert_eq!((one.groups_x, one.row_bytes, one.chunk_rows), (8, 8192, 8191));
        // Counts only: the u32 counters (weights up to 8) cap the rows, not the memory.
        let count = chunking(&lp, 8191, Dispatch::default(), false).unwrap();
        assert_eq!(count.chunk_rows, 8191);
        let huge = chunking(&h, 1 << 20, Dispatch::default(), false).unwrap();
        assert_eq!(huge.chunk_rows, (u32::MAX as u64 / 8) >> 20);
        // A cap from the caller, and a small binding limit, win.
        let capped = Dispatch {
            fold: false,
            max_chunk_rows: Some(7),
        };
        assert_eq!(chunking(&lp, 159, capped, true).unwrap().chunk_rows, 7);
        let tiny = DeviceCaps {
            max_storage_buffer_binding_size: 1600,
            ..lp.clone()
        };
        assert_eq!(chunking(&tiny, 159, Dispatch::default(), true).unwrap().chunk_rows, 10);
    }

    #[test]
    fn a_row_wider_than_the_workgroup_limit_is_refused() {
        let few = DeviceCaps {
            max_compute_workgroups_per_dimension: 4,
            ..h100()
        };
        let err = chunking(&few, 5000, Dispatch::default(), false).unwrap_err();
        assert_eq!(
            err,
            GpuError::RowTooWide {
                points: 5000,
                groups: 5,
                limit: 4
            }
        );
        assert!(chunking(&few, 4096, Dispatch::default(), false).is_ok());
    }
}
