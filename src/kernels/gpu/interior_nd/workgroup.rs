//! The workgroup-per-sample layout (`shaders/interior_nd_wg.wgsl`): its sizes, and its
//! dispatch, resumed round after round until every sample of a batch is done.

use super::buffers::NdBuffers;
use super::plan::wg_steps;
use crate::kernels::cpu::interior_nd::{InteriorNdParams, PIVOT_CAP_FACTOR};
use crate::kernels::gpu::{GpuContext, GpuError};

/// `WG` of `interior_nd_wg.wgsl`: lanes per sample.
pub const WG_LANES: u64 = 64;
/// The most particles the workgroup layout takes (`MAX_ROWS - 2` in its WGSL).
pub const WG_MAX_DIMS: u32 = 128;
/// u32 words of `struct State` per sample.
pub const WG_STATE_WORDS: u64 = 12;

/// Dispatches needed at most, and a first guess, for one batch of `params`.
fn dispatch_bounds(params: &InteriorNdParams, steps: u64) -> (u64, u64) {
    let (dims, n_hi) = (params.dims as u64, params.n_hi as u64);
    // Steps of one sample: a classification is 2 + p elimination columns + a set-up + p
    // drives + its pivots (at most the cap per phase), repeated once per search probe.
    let classify = 4 + 2 * dims + 2 * (PIVOT_CAP_FACTOR as u64 * (dims + n_hi) + 1);
    let probes = if params.search != 0 {
        2 + (64 - n_hi.leading_zeros() as u64)
    } else {
        1
    };
    let most = (classify * probes).div_ceil(steps) + 1;
    // A first guess from a typical run (about 3p pivots a classification), then doubling.
    let typical = (3 + 5 * dims) * probes;
    (most, typical.div_ceil(steps).max(1))
}

/// Dispatches one batch (`params.samples` samples, uploaded) until every sample is done,
/// reading back only the finished counter between rounds of dispatches; every round also
/// copies the results (`results`), so the last one leaves them in the staging buffer.
pub(super) fn run_to_completion(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bufs: &NdBuffers,
    params: &InteriorNdParams,
    results: &dyn Fn(&mut wgpu::CommandEncoder),
) -> Result<(), GpuError> {
    let Some(wg) = &bufs.workgroup else {
        return Err(GpuError::Bindings("the workgroup layout ran without its state".into()));
    };
    let dev = &ctx.device;
    let n = params.samples as u64;
    let steps = wg_steps(&ctx.caps, params.dims, params.n_hi);
    let (most, mut round) = dispatch_bounds(params, steps);
    let counter_at = bufs.counter_at();
    let mut dispatched = 0u64;
    let mut enc = dev.create_command_encoder(&Default::default());
    enc.clear_buffer(&wg.state, 0, Some(n * WG_STATE_WORDS * 4));
    enc.clear_buffer(&wg.finished, 0, None);
    loop {
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bufs.bind, &[]);
            for _ in 0..round {
                pass.dispatch_workgroups(n as u32, 1, 1);
            }
        }
        dispatched += round;
        enc.copy_buffer_to_buffer(&wg.finished, 0, &bufs.staging, counter_at, 4);
        results(&mut enc);
        ctx.queue.submit([enc.finish()]);
        let slice = bufs.staging.slice(counter_at..counter_at + 4);
        let done = {
            let view = ctx.read_back(&slice)?;
            bytemuck::cast_slice::<u8, u32>(&view[..4])[0] as u64
        };
        bufs.staging.unmap();
        if done >= n {
            return Ok(());
        }
        if dispatched >= most {
            return Err(GpuError::Unfinished {
                left: n - done,
                samples: n,
                dispatches: dispatched,
                steps,
            });
        }
        round = (round * 2).min(most - dispatched).max(1);
        enc = dev.create_command_encoder(&Default::default());
    }
}
