//! The buffers of one n-dimensional run, from the context's pool, bound in the order of the
//! CPU mirror (0..6), then the workgroup layout's own (7..9).

use super::plan::{NdLayout, wg_steps};
use super::workgroup::WG_STATE_WORDS;
use crate::kernels::cpu::interior_nd::{InteriorNdParams, NdInput};
use crate::kernels::gpu::context::Buffers;
use crate::kernels::gpu::{GpuContext, GpuError};

/// The workgroup layout's own buffers: per-sample state, the finished counter and the steps
/// per dispatch.
pub(super) struct WorkgroupBuffers {
    pub state: wgpu::Buffer,
    pub finished: wgpu::Buffer,
    rounds: wgpu::Buffer,
}

/// Every buffer of one run, bound.
pub(super) struct NdBuffers {
    pub params: wgpu::Buffer,
    pub vectors: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub codes: wgpu::Buffer,
    pub margins: wgpu::Buffer,
    pub staging: wgpu::Buffer,
    pub workgroup: Option<WorkgroupBuffers>,
    pub bind: wgpu::BindGroup,
    /// Bytes of the codes and of the margins of a whole batch (their places in `staging`).
    pub codes_bytes: u64,
    pub margins_bytes: u64,
}

impl NdBuffers {
    /// Where in `staging` the finished counter goes (after the codes and margins), mapped on
    /// its own: at a multiple of wgpu's map alignment (8).
    pub fn counter_at(&self) -> u64 {
        (self.codes_bytes + self.margins_bytes).next_multiple_of(8)
    }
}

/// `v` in the device's precision.
pub(super) fn reals(ctx: &GpuContext, v: &[f64]) -> Vec<u8> {
    if ctx.f64 {
        bytemuck::cast_slice(v).to_vec()
    } else {
        let w: Vec<f32> = v.iter().map(|&x| x as f32).collect();
        bytemuck::cast_slice(&w).to_vec()
    }
}

/// Binding 1: the axis table, uploaded once (grid input), or room for one batch's vectors.
fn input_buffer(
    ctx: &GpuContext,
    pool: &mut Buffers,
    params: &InteriorNdParams,
    batch: u64,
    vectors: &[f64],
) -> Result<wgpu::Buffer, GpuError> {
    match params.input() {
        NdInput::GridIndices => {
            let bytes = reals(ctx, vectors);
            let limit = ctx.max_binding();
            if bytes.len() as u64 > limit {
                return Err(GpuError::AxisTableTooLarge {
                    bytes: bytes.len() as u64,
                    limit,
                });
            }
            Ok(pool.storage_with("interior_nd axis", &bytes))
        }
        NdInput::Vectors => {
            let size = batch * params.stride as u64 * params.dims as u64 * ctx.caps.real_bytes();
            Ok(pool.storage("interior_nd vectors", size, wgpu::BufferUsages::COPY_DST))
        }
    }
}

/// Bindings 7..9 of the workgroup layout, its steps per dispatch written.
fn workgroup_buffers(ctx: &GpuContext, pool: &mut Buffers, params: &InteriorNdParams, batch: u64) -> WorkgroupBuffers {
    let copy = wgpu::BufferUsages::COPY_DST;
    let state = pool.storage("interior_nd_wg state", batch * WG_STATE_WORDS * 4, copy);
    let finished = pool.storage("interior_nd_wg finished", 4, copy | wgpu::BufferUsages::COPY_SRC);
    let rounds = pool.uniform("interior_nd_wg rounds", 16);
    let steps = wg_steps(&ctx.caps, params.dims, params.n_hi) as u32;
    ctx.queue
        .write_buffer(&rounds, 0, bytemuck::cast_slice(&[steps, 0u32, 0, 0]));
    WorkgroupBuffers {
        state,
        finished,
        rounds,
    }
}

/// The buffers of a run of `params` in batches of `batch` samples on `layout`, bound to
/// `pipeline`.
pub(super) fn nd_buffers(
    ctx: &GpuContext,
    pool: &mut Buffers,
    pipeline: &wgpu::ComputePipeline,
    params: &InteriorNdParams,
    layout: NdLayout,
    batch: u64,
    vectors: &[f64],
) -> Result<NdBuffers, GpuError> {
    let (real, dims) = (ctx.caps.real_bytes(), params.dims as u64);
    let grid = params.input() == NdInput::GridIndices;
    let none = wgpu::BufferUsages::empty();
    let (codes_bytes, margins_bytes) = (batch * 8, batch * real);
    let params_buf = pool.uniform("interior_nd params", std::mem::size_of::<InteriorNdParams>() as u64);
    let vectors = input_buffer(ctx, pool, params, batch, vectors)?;
    let index_bytes = if grid { batch * dims * 4 } else { 4 };
    let indices = pool.storage("interior_nd indices", index_bytes, wgpu::BufferUsages::COPY_DST);
    let scratch = pool.storage("interior_nd scratch", batch * params.scratch_stride as u64 * real, none);
    let basis = pool.storage("interior_nd basis", batch * dims * 4, none);
    let codes = pool.storage("interior_nd codes", codes_bytes, wgpu::BufferUsages::COPY_SRC);
    let margins = pool.storage("interior_nd margins", margins_bytes, wgpu::BufferUsages::COPY_SRC);
    let staging = pool.staging(
        "interior_nd readback",
        (codes_bytes + margins_bytes).next_multiple_of(8) + 8,
    );
    let workgroup = (layout == NdLayout::Workgroup).then(|| workgroup_buffers(ctx, pool, params, batch));
    let mut entries = vec![&params_buf, &vectors, &indices, &scratch, &basis, &codes, &margins];
    if let Some(wg) = &workgroup {
        entries.extend([&wg.state, &wg.finished, &wg.rounds]);
    }
    let bind = ctx.bind_group("interior_nd", pipeline, &entries);
    Ok(NdBuffers {
        params: params_buf,
        vectors,
        indices,
        codes,
        margins,
        staging,
        workgroup,
        bind,
        codes_bytes,
        margins_bytes,
    })
}
