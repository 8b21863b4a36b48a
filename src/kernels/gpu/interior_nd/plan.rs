//! Which layout runs a test of a given size on a device, and how many samples one dispatch
//! takes: plain functions of `DeviceCaps`, so they are tested for any adapter's limits.

use super::workgroup::{WG_LANES, WG_MAX_DIMS, WG_STATE_WORDS};
use crate::kernels::cpu::interior_nd::{InteriorNdParams, NdInput};
use crate::kernels::gpu::error::LayoutRefusal;
use crate::kernels::gpu::{DeviceCaps, GpuError};

/// `@workgroup_size` of the invocation-per-sample kernel.
pub(super) const WORKGROUP: u32 = 64;

/// The largest scratch buffer one batch allocates.
const SCRATCH_BYTES: u64 = 256 << 20;

/// Steps per dispatch of the workgroup layout on hardware adapters (a software adapter gets
/// as many as its loop budget allows, `wg_steps`).
const WG_HARDWARE_STEPS: u64 = 512;

/// Tableaux of more reals than this go to the workgroup layout under `NdLayout::Auto`: one
/// invocation then has too much serial work and too much scratch for good occupancy.
pub const INVOCATION_MAX_TABLEAU: u64 = 1024;

crate::choice! {
    /// Which kernel layout runs the n-dimensional test.
    #[derive(Default, serde::Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum NdLayout ("n-dimensional kernel layout") {
        #[default]
        Auto = "auto": "By size: one invocation per sample for small tableaux, a workgroup per sample beyond.",
        Invocation = "invocation": "One invocation per sample (`interior_nd.wgsl`).",
        Workgroup = "workgroup": "One workgroup per sample (`interior_nd_wg.wgsl`).",
    }
}

/// Loop iterations one test may need on a software adapter. Mesa's llvmpipe (lavapipe) ends a
/// shader's loops after `LP_MAX_TGSI_LOOP_ITERATIONS` = 65,535 iterations, a budget shared by
/// every loop of a shader function (gallivm's guard against endless loops), so a large
/// test would end early with a wrong verdict; measured on lavapipe (Mesa 22.3): bit-identical
/// to the CPU body up to p = 16 (N = 34), p = 8 (N = 60), p = 4 (N = 100), and wrong from
/// p = 18 (N = 38) on. The estimate below (elimination plus ~2p pivots of the tableau) stays
/// under this budget exactly for the sizes that passed.
pub const SOFTWARE_LOOP_BUDGET: u64 = 40_000;

/// Estimated loop iterations of one classification of `n` vectors in R^dims.
pub fn loop_iterations(dims: u64, n: u64) -> u64 {
    n * dims * dims.min(n) + 2 * dims * (dims + 2) * (n + dims + 1)
}

/// Loop iterations one lane of the workgroup layout runs in its costliest step for `n`
/// vectors in R^dims (the steps of `interior_nd_wg.wgsl`, each loop bound divided among the
/// lanes, plus the reductions).
pub fn wg_step_iterations(dims: u64, n: u64) -> u64 {
    let per = |x: u64| x.div_ceil(WG_LANES);
    let (width, rows) = (n + dims + 1, dims + 2);
    // Each reduction: two scans of GROUP = 8 entries, four barriers.
    let reduce = 2 * 20;
    let start = per(n) * (2 * dims + 2);
    let rank = per(n) * (dims + 1) + per(dims) + reduce;
    let setup = per(rows * width) + per(dims) * (2 * n + 1) + per(n) * (dims + 1) + dims;
    let pivot = per(n) + per(dims) + reduce + per(rows) + per(width) * (rows + 1);
    start.max(rank).max(setup).max(pivot) + 4
}

/// Steps per dispatch of the workgroup layout on this adapter.
pub fn wg_steps(caps: &DeviceCaps, dims: u32, n: u32) -> u64 {
    if caps.software {
        (SOFTWARE_LOOP_BUDGET / wg_step_iterations(dims as u64, n as u64)).max(1)
    } else {
        WG_HARDWARE_STEPS
    }
}

/// A software adapter's loop limit against the estimate `need` for `what`.
fn loop_limit(caps: &DeviceCaps, dims: u32, n: u32, need: u64, what: &'static str) -> Result<(), LayoutRefusal> {
    if caps.software && need > SOFTWARE_LOOP_BUDGET {
        return Err(LayoutRefusal::LoopBudget {
            adapter: caps.name.clone(),
            what,
            dims,
            n,
            need,
        });
    }
    Ok(())
}

/// Whether one invocation can run a test of `n` vectors in R^dims here.
fn invocation_fits(caps: &DeviceCaps, dims: u32, n: u32) -> Result<(), LayoutRefusal> {
    let need = loop_iterations(dims as u64, n as u64);
    loop_limit(caps, dims, n, need, "one invocation")
}

/// Whether the workgroup layout can run a test of `n` vectors in R^dims here.
fn workgroup_fits(caps: &DeviceCaps, dims: u32, n: u32) -> Result<(), LayoutRefusal> {
    if dims > WG_MAX_DIMS {
        return Err(LayoutRefusal::TooManyParticles(dims));
    }
    if caps.max_compute_invocations_per_workgroup < WG_LANES as u32 {
        return Err(LayoutRefusal::TooFewInvocations {
            adapter: caps.name.clone(),
            limit: caps.max_compute_invocations_per_workgroup,
        });
    }
    let need = wg_step_iterations(dims as u64, n as u64);
    loop_limit(caps, dims, n, need, "one step of the workgroup layout")
}

/// The layout that runs tests of `n` vectors in R^dims under `request` on this device, or why
/// none can.
pub fn layout_for(caps: &DeviceCaps, request: NdLayout, dims: u32, n: u32) -> Result<NdLayout, GpuError> {
    let refused = |r: LayoutRefusal| GpuError::NoLayout(vec![r]);
    match request {
        NdLayout::Invocation => invocation_fits(caps, dims, n)
            .map(|_| NdLayout::Invocation)
            .map_err(refused),
        NdLayout::Workgroup => workgroup_fits(caps, dims, n)
            .map(|_| NdLayout::Workgroup)
            .map_err(refused),
        NdLayout::Auto => {
            let tableau = (dims as u64 + 2) * (n as u64 + dims as u64 + 1);
            let small = tableau <= INVOCATION_MAX_TABLEAU;
            match (small, invocation_fits(caps, dims, n), workgroup_fits(caps, dims, n)) {
                (true, Ok(()), _) | (false, Ok(()), Err(_)) => Ok(NdLayout::Invocation),
                (_, _, Ok(())) => Ok(NdLayout::Workgroup),
                (_, Err(a), Err(b)) => Err(GpuError::NoLayout(vec![a, b])),
            }
        }
    }
}

/// Whether a layout can run a test of this size on this device (`Err` says why not).
pub fn fits(caps: &DeviceCaps, request: NdLayout, dims: u32, n: u32) -> Result<(), GpuError> {
    layout_for(caps, request, dims, n).map(|_| ())
}

/// Samples per dispatch on this device for these sizes and layout (at least 1).
pub fn batch_samples(caps: &DeviceCaps, params: &InteriorNdParams, layout: NdLayout) -> u64 {
    let real = caps.real_bytes();
    let binding = caps.max_binding();
    let scratch = params.scratch_stride as u64 * real;
    let input = match params.input() {
        NdInput::GridIndices => params.dims as u64 * 4,
        NdInput::Vectors => params.stride as u64 * params.dims as u64 * real,
    };
    let per_binding = [scratch, input, params.dims as u64 * 4, 8, real, WG_STATE_WORDS * 4];
    let mut batch = SCRATCH_BYTES.min(binding) / scratch.max(1);
    for b in per_binding {
        batch = batch.min(binding / b.max(1));
    }
    let groups = caps.max_compute_workgroups_per_dimension as u64;
    batch = batch.min(match layout {
        NdLayout::Workgroup => groups,
        _ => groups * WORKGROUP as u64,
    });
    batch.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::class::Hull;
    use crate::kernels::cpu::interior_nd::{NdTask, scratch_len};
    use crate::kernels::gpu::caps::published::{h100, lavapipe, without_f64};

    fn params(dims: usize, n: usize, input: NdInput) -> InteriorNdParams {
        InteriorNdParams::new(dims, n, 1 << 20, input, NdTask::Classify { n: n as u32 }, Hull::Strict)
    }

    #[test]
    fn lavapipe_runs_small_tests_per_invocation_and_large_ones_per_workgroup() {
        let lp = lavapipe();
        assert_eq!(layout_for(&lp, NdLayout::Auto, 10, 20), Ok(NdLayout::Invocation));
        // p = 16, N = 34: the largest size measured bit-identical per invocation (38,080 of
        // the 40,000 budget), and a small tableau.
        assert_eq!(layout_for(&lp, NdLayout::Auto, 16, 34), Ok(NdLayout::Invocation));
        assert!(fits(&lp, NdLayout::Invocation, 18, 38).is_err());
        assert_eq!(layout_for(&lp, NdLayout::Auto, 30, 64), Ok(NdLayout::Workgroup));
        assert_eq!(layout_for(&lp, NdLayout::Auto, 64, 1024), Ok(NdLayout::Workgroup));
        // One invocation past the loop budget: refused, with the adapter's name and the need.
        let err = fits(&lp, NdLayout::Invocation, 30, 64).unwrap_err().to_string();
        let need = loop_iterations(30, 64);
        assert!(need > SOFTWARE_LOOP_BUDGET);
        assert_eq!(
            err,
            format!(
                "llvmpipe (LLVM 15.0.6, 256 bits) stops shader loops after 65,535 iterations, and one invocation for 64 vectors in R^30 needs about {need} (use the CPU backend)"
            )
        );
        // Past both layouts: both reasons, once each.
        let err = fits(&lp, NdLayout::Auto, 130, 260).unwrap_err().to_string();
        assert!(err.contains("one invocation for 260 vectors in R^130"), "{err}");
        assert!(
            err.contains("; the workgroup layout takes at most 128 particles, not 130 (use the CPU backend)"),
            "{err}"
        );
        // Steps per dispatch: as many as the budget allows, at least one.
        assert_eq!(wg_steps(&lp, 30, 64), SOFTWARE_LOOP_BUDGET / wg_step_iterations(30, 64));
        assert!(wg_steps(&lp, 128, 4096) >= 1);
    }

    #[test]
    fn a_hardware_gpu_has_no_loop_budget() {
        let h = h100();
        // Tableau size alone decides under auto.
        assert_eq!(layout_for(&h, NdLayout::Auto, 20, 40), Ok(NdLayout::Workgroup));
        assert_eq!(layout_for(&h, NdLayout::Auto, 16, 34), Ok(NdLayout::Invocation));
        assert_eq!(layout_for(&h, NdLayout::Auto, 10, 20), Ok(NdLayout::Invocation));
        assert_eq!(layout_for(&h, NdLayout::Invocation, 64, 1024), Ok(NdLayout::Invocation));
        // Past the workgroup layout's rows, auto falls back to one invocation per sample.
        assert_eq!(layout_for(&h, NdLayout::Auto, 200, 400), Ok(NdLayout::Invocation));
        assert!(layout_for(&h, NdLayout::Workgroup, 200, 400).is_err());
        assert_eq!(wg_steps(&h, 30, 64), WG_HARDWARE_STEPS);
        // An adapter with too few invocations per workgroup for the layout.
        let narrow = DeviceCaps {
            max_compute_invocations_per_workgroup: 32,
            ..h
        };
        let err = fits(&narrow, NdLayout::Workgroup, 10, 20).unwrap_err().to_string();
        assert!(
            err.contains("runs at most 32 invocations per workgroup; the workgroup layout needs 64"),
            "{err}"
        );
    }

    #[test]
    fn batches_fit_the_bindings_and_the_dispatch_limits() {
        let (lp, h) = (lavapipe(), h100());
        // Small tests: the dispatch limit (65,535 workgroups of 64) caps the batch.
        let small = params(3, 8, NdInput::GridIndices);
        let groups = 65_535 * WORKGROUP as u64;
        let scratch = scratch_len(3, 8) as u64 * 8;
        assert_eq!(
            batch_samples(&h, &small, NdLayout::Invocation),
            (SCRATCH_BYTES / scratch).min(groups)
        );
        assert_eq!(batch_samples(&h, &small, NdLayout::Workgroup), 65_535);
        // Large tests: lavapipe's 128 MiB binding caps the scratch, below the 256 MiB cap.
        let large = params(64, 1024, NdInput::Vectors);
        let scratch = scratch_len(64, 1024) as u64 * 8;
        assert_eq!(batch_samples(&lp, &large, NdLayout::Workgroup), (128 << 20) / scratch);
        assert_eq!(batch_samples(&h, &large, NdLayout::Workgroup), (256 << 20) / scratch);
        // f32 halves every real, so twice the samples fit.
        let f = without_f64(lavapipe());
        assert_eq!(
            batch_samples(&f, &large, NdLayout::Workgroup),
            (128 << 20) / (scratch / 2)
        );
        // Never below one sample, whatever the limits.
        let tiny = DeviceCaps {
            max_storage_buffer_binding_size: 64,
            ..lp
        };
        assert_eq!(batch_samples(&tiny, &large, NdLayout::Workgroup), 1);
    }
}
