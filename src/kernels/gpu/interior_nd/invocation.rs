//! The invocation-per-sample layout (`shaders/interior_nd.wgsl`): one dispatch a batch.

use super::buffers::NdBuffers;
use super::plan::WORKGROUP;
use crate::kernels::gpu::GpuContext;

/// Dispatches one batch of `samples` (uploaded), then `results` in the same submission (a
/// second submission costs a software adapter tens of milliseconds).
pub(super) fn run_batch(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    bufs: &NdBuffers,
    samples: u64,
    results: &dyn Fn(&mut wgpu::CommandEncoder),
) {
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bufs.bind, &[]);
        pass.dispatch_workgroups(samples.div_ceil(WORKGROUP as u64) as u32, 1, 1);
    }
    results(&mut enc);
    ctx.queue.submit([enc.finish()]);
}
