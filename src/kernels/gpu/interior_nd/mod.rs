//! Host side of the n-dimensional kernels (mirror of both: `src/kernels/cpu/interior_nd.rs`), in two
//! layouts by size, one file each:
//! - `invocation`: `shaders/interior_nd.wgsl`, one invocation per sample, each with its own
//!   scratch (tableau) in a storage buffer; for small p and N.
//! - `workgroup`: `shaders/interior_nd_wg.wgsl`, one workgroup per sample, its lanes sharing
//!   every elimination column and pivot (tableau in storage), resumable across dispatches; for
//!   large p and N, up to `WG_MAX_DIMS` particles.
//!
//! Both kernels are built behind `shaders/interior_nd_common.wgsl`. `plan` chooses the layout
//! and sizes the batches from the device's caps, capped in bytes, since software adapters
//! abort on out-of-memory rather than fail; `buffers` takes the run's buffers from the pool.

mod buffers;
mod invocation;
mod plan;
mod workgroup;

pub use plan::{
    INVOCATION_MAX_TABLEAU, NdLayout, SOFTWARE_LOOP_BUDGET, batch_samples, fits, layout_for, loop_iterations,
    wg_step_iterations, wg_steps,
};
pub use workgroup::{WG_LANES, WG_MAX_DIMS, WG_STATE_WORDS};

use super::source::Shader;
use super::{GpuContext, GpuError};
use crate::kernels::cpu::interior_nd::{INFEASIBLE_MARGIN, InteriorNdParams, NdInput, scratch_len};
use buffers::{NdBuffers, nd_buffers, reals};
use std::sync::OnceLock;

/// What both kernels share (constants, class codes, uniform block, bindings 0..6, `fetch`,
/// `class_of_margin`), as shipped; the host puts it in front of each kernel.
pub const COMMON_SOURCE: &str = include_str!("../../../../shaders/interior_nd_common.wgsl");
/// The invocation-per-sample kernel, as shipped (without the common part).
pub const SOURCE: &str = include_str!("../../../../shaders/interior_nd.wgsl");
/// The workgroup-per-sample kernel, as shipped (without the common part).
pub const WG_SOURCE: &str = include_str!("../../../../shaders/interior_nd_wg.wgsl");

/// The tolerance overrides of the kernels (`interior_nd_common.wgsl`) for the f64 build: the
/// CPU body's.
pub const F64_TOLERANCES: [(&str, f64); 5] = {
    use crate::kernels::cpu::interior_nd as cpu;
    [
        ("RANK_REL_TOL", cpu::RANK_REL_TOL),
        ("MARGIN_TOL", cpu::MARGIN_TOL),
        ("PIVOT_TOL", cpu::PIVOT_TOL),
        ("COST_TOL", cpu::COST_TOL),
        ("FEASIBILITY_TOL", cpu::FEASIBILITY_TOL),
    ]
};

/// The same overrides for the f32 build (f32 rounding is about 6e-8 relative, and a simplex
/// accumulates it over its pivots). The margin band: measured on GL llvmpipe and on lavapipe
/// with the f32 kernels forced, the f32 margin of a sample near 0 (|t*| < 1e-4) lies within
/// 2.5e-6 of the CPU's f64 one (Gaussian sets p = 10..30, N = 20..64), so 1e-5 is four times
/// the worst error seen; the band was 1e-4 at first, which put 2.5 % of the Wendel sets of
/// p = 30, N = 64 on the boundary, against 0.1 % at 1e-5.
pub const F32_TOLERANCES: [(&str, f32); 5] = [
    ("RANK_REL_TOL", 1e-6),
    ("MARGIN_TOL", 1e-5),
    ("PIVOT_TOL", 1e-6),
    ("COST_TOL", 1e-6),
    ("FEASIBILITY_TOL", 1e-4),
];

/// The kernel of `layout` (`Auto` builds the invocation kernel) for the device's precision:
/// the common part in front, `real` and the tolerance overrides set.
pub fn shader(layout: NdLayout, f64: bool) -> Result<Shader, GpuError> {
    let (name, kernel) = match layout {
        NdLayout::Workgroup => ("interior_nd_wg", WG_SOURCE),
        NdLayout::Auto | NdLayout::Invocation => ("interior_nd", SOURCE),
    };
    let mut s = Shader::new(name, &[COMMON_SOURCE, kernel]).for_precision(f64)?;
    for (i, (c, value)) in F64_TOLERANCES.into_iter().enumerate() {
        s = s.constant(c, if f64 { value } else { F32_TOLERANCES[i].1 as f64 });
    }
    Ok(s)
}

/// The buffers the kernel of `layout` binds.
pub fn bindings(layout: NdLayout) -> crate::kernels::gpu::caps::Bindings {
    use crate::kernels::gpu::caps::{INTERIOR_ND_BINDINGS, INTERIOR_ND_WG_BINDINGS};
    match layout {
        NdLayout::Workgroup => INTERIOR_ND_WG_BINDINGS,
        NdLayout::Auto | NdLayout::Invocation => INTERIOR_ND_BINDINGS,
    }
}

/// The margin tolerance the kernel runs with on this device.
pub fn margin_tol(f64: bool) -> f64 {
    if f64 {
        crate::kernels::cpu::interior_nd::MARGIN_TOL
    } else {
        F32_TOLERANCES[1].1 as f64
    }
}

/// Whether the bindings hold what `params` makes the kernels read and write: the condition
/// under which the invocation kernel runs without bounds checks (and a clear error otherwise).
fn check_bindings(
    params: &InteriorNdParams,
    vectors: &[f64],
    indices: &[u32],
    codes: &[u32],
    margins: &[f64],
) -> Result<(), GpuError> {
    let (samples, dims, stride) = (params.samples as usize, params.dims as usize, params.stride as usize);
    let n = params.n_hi as usize;
    let bad = |what: String| Err(GpuError::Bindings(what));
    if dims == 0 || n > stride || params.n_lo > params.n_hi {
        return bad(format!(
            "inconsistent sizes (p = {dims}, N = {}..{n}, stride {stride})",
            params.n_lo
        ));
    }
    if (params.scratch_stride as usize) < scratch_len(dims, n) {
        return bad(format!(
            "scratch stride {} below what N = {n} in R^{dims} needs",
            params.scratch_stride
        ));
    }
    if codes.len() < 2 * samples || margins.len() < samples {
        return bad(format!("outputs shorter than {samples} samples"));
    }
    match params.input() {
        NdInput::GridIndices => {
            let points = vectors.len() / stride.max(1);
            if indices.len() < samples * dims {
                return bad(format!(
                    "{} grid indices for {samples} samples in R^{dims}",
                    indices.len()
                ));
            }
            if let Some(k) = indices[..samples * dims]
                .iter()
                .find(|&&k| k == 0 || k as usize > points)
            {
                return bad(format!("grid index {k} outside 1..={points}"));
            }
        }
        NdInput::Vectors if vectors.len() < samples * stride * dims => {
            return bad(format!(
                "{} values for {samples} samples of {stride} vectors in R^{dims}",
                vectors.len()
            ));
        }
        NdInput::Vectors => {}
    }
    Ok(())
}

/// The compiled kernels on one device, each built on first use.
#[derive(Default)]
pub struct InteriorNdKernel {
    invocation: OnceLock<Result<wgpu::ComputePipeline, GpuError>>,
    workgroup: OnceLock<Result<wgpu::ComputePipeline, GpuError>>,
}

/// The inputs and outputs of one run, as in the CPU mirror (bindings 1, 2, 5, 6).
struct Io<'a> {
    vectors: &'a [f64],
    indices: &'a [u32],
    codes: &'a mut [u32],
    margins: &'a mut [f64],
}

impl InteriorNdKernel {
    /// The kernel, its pipelines not built yet (built on first use).
    pub fn new() -> InteriorNdKernel {
        InteriorNdKernel::default()
    }

    fn pipeline(&self, ctx: &GpuContext, layout: NdLayout) -> Result<&wgpu::ComputePipeline, GpuError> {
        let cell = match layout {
            NdLayout::Workgroup => &self.workgroup,
            NdLayout::Auto | NdLayout::Invocation => &self.invocation,
        };
        cell.get_or_init(|| {
            ctx.caps.fit(&bindings(layout))?;
            ctx.compute_pipeline(&shader(layout, ctx.f64)?, |device, desc| {
                // The workgroup layout keeps wgpu's runtime checks: without them lavapipe ran
                // it slower, not faster (wendel p = 30, N = 64, 1,000 sets: 6.5-8.0 s checked,
                // 11.7-13.4 s unchecked, alternating runs).
                if layout == NdLayout::Workgroup {
                    return device.create_shader_module(desc);
                }
                // SAFETY: every index the invocation kernel forms is in bounds once
                // `check_bindings` has passed (run calls it before any dispatch): sample offsets
                // come from `scratch_stride >= scratch_len(dims, n_hi)` and buffers sized from
                // the same params (or larger: the pool may hand out more), grid indices are
                // checked to lie in 1..=points, vectors and indices hold every sample's data;
                // every loop ends (fixed bounds, the pivot cap, a binary search). Without the
                // checks wgpu would insert, lavapipe runs the `--direct` paper sweep in 9.5 s
                // instead of 21.6 s, and a one-sample dispatch in 11 ms instead of 36 ms.
                unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
            })
        })
        .as_ref()
        .map_err(Clone::clone)
    }

    /// Runs `params.samples` samples (bindings as in the CPU mirror), in batches, on the
    /// layout `request` resolves to for these sizes.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        ctx: &GpuContext,
        request: NdLayout,
        params: &InteriorNdParams,
        vectors: &[f64],
        indices: &[u32],
        codes: &mut [u32],
        margins: &mut [f64],
    ) -> Result<(), GpuError> {
        check_bindings(params, vectors, indices, codes, margins)?;
        let layout = layout_for(&ctx.caps, request, params.dims, params.n_hi)?;
        let pipeline = self.pipeline(ctx, layout)?;
        let total = params.samples as u64;
        let batch = batch_samples(&ctx.caps, params, layout).min(total.max(1));
        let mut io = Io {
            vectors,
            indices,
            codes,
            margins,
        };
        ctx.with_pool(|pool| {
            let bufs = nd_buffers(ctx, pool, pipeline, params, layout, batch, vectors)?;
            let mut start = 0u64;
            while start < total {
                let n = batch.min(total - start);
                let p = InteriorNdParams {
                    samples: n as u32,
                    ..*params
                };
                upload(ctx, &bufs, &p, start, &io);
                let results = |enc: &mut wgpu::CommandEncoder| copy_results(&bufs, n, ctx.caps.real_bytes(), enc);
                match layout {
                    NdLayout::Workgroup => workgroup::run_to_completion(ctx, pipeline, &bufs, &p, &results)?,
                    NdLayout::Auto | NdLayout::Invocation => invocation::run_batch(ctx, pipeline, &bufs, n, &results),
                }
                read_results(ctx, &bufs, start, n, &mut io)?;
                start += n;
            }
            Ok(())
        })
    }
}

/// The params of the batch starting at sample `start`, and its indices or vectors.
fn upload(ctx: &GpuContext, bufs: &NdBuffers, p: &InteriorNdParams, start: u64, io: &Io) {
    let (n, dims) = (p.samples as u64, p.dims as u64);
    ctx.queue.write_buffer(&bufs.params, 0, bytemuck::bytes_of(p));
    match p.input() {
        NdInput::GridIndices => {
            let s = (start * dims) as usize..((start + n) * dims) as usize;
            ctx.queue
                .write_buffer(&bufs.indices, 0, bytemuck::cast_slice(&io.indices[s]));
        }
        NdInput::Vectors => {
            let per_sample = p.stride as u64 * dims;
            let s = (start * per_sample) as usize..((start + n) * per_sample) as usize;
            ctx.queue.write_buffer(&bufs.vectors, 0, &reals(ctx, &io.vectors[s]));
        }
    }
}

/// Copies the codes and margins of `n` samples to the staging buffer.
fn copy_results(bufs: &NdBuffers, n: u64, real: u64, enc: &mut wgpu::CommandEncoder) {
    enc.copy_buffer_to_buffer(&bufs.codes, 0, &bufs.staging, 0, n * 8);
    enc.copy_buffer_to_buffer(&bufs.margins, 0, &bufs.staging, bufs.codes_bytes, n * real);
}

/// Reads the codes and margins of samples `start..start + n` back from the staging buffer.
fn read_results(ctx: &GpuContext, bufs: &NdBuffers, start: u64, n: u64, io: &mut Io) -> Result<(), GpuError> {
    let (codes_bytes, real) = (bufs.codes_bytes, ctx.caps.real_bytes());
    let slice = bufs.staging.slice(..codes_bytes + bufs.margins_bytes);
    {
        let view = ctx.read_back(&slice)?;
        let (s, e) = (start as usize, (start + n) as usize);
        io.codes[2 * s..2 * e].copy_from_slice(bytemuck::cast_slice(&view[..(n * 8) as usize]));
        let m = &view[codes_bytes as usize..(codes_bytes + n * real) as usize];
        let read = |x: f64| if x <= INFEASIBLE_MARGIN { f64::NEG_INFINITY } else { x };
        if ctx.f64 {
            for (o, &x) in io.margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f64>(m)) {
                *o = read(x);
            }
        } else {
            for (o, &x) in io.margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f32>(m)) {
                *o = read(x as f64);
            }
        }
    }
    bufs.staging.unmap();
    Ok(())
}
