//! Host side of the n-dimensional kernels (mirror of both: `src/cpu/interior_nd.rs`), in two
//! layouts by size:
//! - `shaders/interior_nd.wgsl`: one invocation per sample, each with its own scratch
//!   (tableau) in a storage buffer; for small p and N.
//! - `shaders/interior_nd_wg.wgsl`: one workgroup per sample, its lanes sharing every
//!   elimination column and pivot (tableau in storage), resumable across dispatches; for large
//!   p and N, up to `WG_MAX_DIMS` particles.
//!
//! Batches are sized from the adapter's limits and capped in bytes, since software adapters
//! abort on out-of-memory rather than fail.

use super::GpuContext;
use crate::cpu::interior_nd::{INFEASIBLE_MARGIN, INPUT_GRID, InteriorNdParams, PIVOT_CAP_FACTOR};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};
use wgpu::util::DeviceExt;

/// The WGSL source, as shipped.
pub const SOURCE: &str = include_str!("../../shaders/interior_nd.wgsl");

/// Tolerances of the f32 build, in the order of the constants they replace (f32 rounding is
/// about 6e-8 relative, and a simplex accumulates it over its pivots).
pub const F32_TOLERANCES: [(&str, f32); 5] = [
    ("RANK_REL_TOL", 1e-4),
    ("MARGIN_TOL", 1e-4),
    ("PIVOT_TOL", 1e-5),
    ("COST_TOL", 1e-6),
    ("FEASIBILITY_TOL", 1e-4),
];

/// `@workgroup_size` of the kernel.
const WORKGROUP: u32 = 64;

/// The largest scratch buffer one batch allocates.
const SCRATCH_BYTES: u64 = 256 << 20;

/// The WGSL source of the workgroup-per-sample layout, as shipped.
pub const WG_SOURCE: &str = include_str!("../../shaders/interior_nd_wg.wgsl");

/// `WG` of `interior_nd_wg.wgsl`: lanes per sample.
pub const WG_LANES: u64 = 64;
/// The most particles the workgroup layout takes (`MAX_ROWS - 2` in its WGSL).
pub const WG_MAX_DIMS: u32 = 128;
/// u32 words of `struct State` per sample.
const WG_STATE_WORDS: u64 = 12;
/// Steps per dispatch of the workgroup layout on hardware adapters (a software adapter gets
/// as many as its loop budget allows, `wg_steps`).
const WG_HARDWARE_STEPS: u64 = 512;
/// Tableaux of more reals than this go to the workgroup layout under `NdLayout::Auto`: one
/// invocation then has too much serial work and too much scratch for good occupancy.
pub const INVOCATION_MAX_TABLEAU: u64 = 1024;

/// Which kernel layout runs the n-dimensional test.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NdLayout {
    /// By size: one invocation per sample for small tableaux, a workgroup per sample beyond.
    #[default]
    Auto,
    /// One invocation per sample (`interior_nd.wgsl`).
    Invocation,
    /// One workgroup per sample (`interior_nd_wg.wgsl`).
    Workgroup,
}

impl NdLayout {
    pub fn name(self) -> &'static str {
        match self {
            NdLayout::Auto => "auto",
            NdLayout::Invocation => "invocation",
            NdLayout::Workgroup => "workgroup",
        }
    }
}

/// `src` for the device's precision: f64 as written, or f32 with `F32_TOLERANCES`.
fn specialise(src: &str, f64: bool) -> String {
    if f64 {
        return src.to_string();
    }
    let mut s = src.replace("alias real = f64;", "alias real = f32;");
    for (name, value) in F32_TOLERANCES {
        let prefix = format!("const {name}: real = ");
        if let Some(at) = s.find(&prefix) {
            let end = at + s[at..].find(';').expect("constant ends");
            s.replace_range(at..end, &format!("{prefix}{value:e}"));
        }
    }
    s
}

/// The invocation-per-sample shader for the device's precision.
pub fn source(f64: bool) -> String {
    specialise(SOURCE, f64)
}

/// The workgroup-per-sample shader for the device's precision.
pub fn wg_source(f64: bool) -> String {
    specialise(WG_SOURCE, f64)
}

/// The margin tolerance the kernel runs with on this device.
pub fn margin_tol(f64: bool) -> f64 {
    if f64 {
        crate::cpu::interior_nd::MARGIN_TOL
    } else {
        F32_TOLERANCES[1].1 as f64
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
fn wg_steps(ctx: &GpuContext, dims: u32, n: u32) -> u64 {
    if ctx.software {
        (SOFTWARE_LOOP_BUDGET / wg_step_iterations(dims as u64, n as u64)).max(1)
    } else {
        WG_HARDWARE_STEPS
    }
}

/// The layout that runs tests of `n` vectors in R^dims under `request` on this adapter, or why
/// none can.
pub fn layout_for(ctx: &GpuContext, request: NdLayout, dims: u32, n: u32) -> Result<NdLayout, String> {
    // A software adapter's loop limit against the estimate `need` for `what`.
    let loop_limit = |need: u64, what: &str| -> Result<(), String> {
        if ctx.software && need > SOFTWARE_LOOP_BUDGET {
            return Err(format!(
                "{} stops shader loops after 65,535 iterations, and {what} for {n} vectors in R^{dims} needs about {need}",
                ctx.adapter.name
            ));
        }
        Ok(())
    };
    let invocation = || loop_limit(loop_iterations(dims as u64, n as u64), "one invocation");
    let workgroup = || -> Result<(), String> {
        if dims > WG_MAX_DIMS {
            return Err(format!(
                "the workgroup layout takes at most {WG_MAX_DIMS} particles, not {dims}"
            ));
        }
        if ctx.limits.max_compute_invocations_per_workgroup < WG_LANES as u32 {
            return Err(format!(
                "{} runs at most {} invocations per workgroup; the workgroup layout needs {WG_LANES}",
                ctx.adapter.name, ctx.limits.max_compute_invocations_per_workgroup
            ));
        }
        loop_limit(
            wg_step_iterations(dims as u64, n as u64),
            "one step of the workgroup layout",
        )
    };
    let suffix = " (use --backend cpu)";
    match request {
        NdLayout::Invocation => invocation().map(|_| NdLayout::Invocation).map_err(|e| e + suffix),
        NdLayout::Workgroup => workgroup().map(|_| NdLayout::Workgroup).map_err(|e| e + suffix),
        NdLayout::Auto => {
            let tableau = (dims as u64 + 2) * (n as u64 + dims as u64 + 1);
            let small = tableau <= INVOCATION_MAX_TABLEAU;
            match (small, invocation(), workgroup()) {
                (true, Ok(()), _) | (false, Ok(()), Err(_)) => Ok(NdLayout::Invocation),
                (_, _, Ok(())) => Ok(NdLayout::Workgroup),
                (_, Err(a), Err(b)) => Err(format!("{a}; {b}{suffix}")),
            }
        }
    }
}

/// Whether a layout can run a test of this size on this adapter (`Err` says why not).
pub fn fits(ctx: &GpuContext, request: NdLayout, dims: u32, n: u32) -> Result<(), String> {
    layout_for(ctx, request, dims, n).map(|_| ())
}

/// The compiled kernels on one device (each built on first use), and the buffers they ran
/// with last.
#[derive(Default)]
pub struct InteriorNdKernel {
    invocation: OnceLock<Result<wgpu::ComputePipeline, String>>,
    workgroup: OnceLock<Result<wgpu::ComputePipeline, String>>,
    /// Held for the whole of a run, so that runs from several threads take turns.
    pool: Mutex<Pool>,
}

/// Buffers kept from one run to the next, by label, and grown when a run needs more: a sweep
/// calls the kernel once per host batch (per (p, N) with `--direct`), and each fresh buffer
/// costs an allocation and wgpu's zeroing before first use.
#[derive(Default)]
struct Pool(HashMap<&'static str, wgpu::Buffer>);

impl Pool {
    /// A buffer of at least `size` bytes for `label`.
    fn get(&mut self, ctx: &GpuContext, label: &'static str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let size = size.max(16);
        if let Some(b) = self.0.get(label).filter(|b| b.size() >= size) {
            return b.clone();
        }
        // The next power of two within the adapter's limits, so that a sweep over growing N
        // reallocates a few times rather than once per call.
        let limit = ctx.max_binding();
        let grown = size.checked_next_power_of_two().unwrap_or(size).min(limit).max(size);
        let b = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: grown,
            usage,
            mapped_at_creation: false,
        });
        self.0.insert(label, b.clone());
        b
    }

    fn storage(&mut self, ctx: &GpuContext, label: &'static str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
        self.get(ctx, label, size, wgpu::BufferUsages::STORAGE | extra)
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
) -> Result<(), String> {
    let (samples, dims, stride) = (params.samples as usize, params.dims as usize, params.stride as usize);
    let n = params.n_hi as usize;
    let bad = |what: String| Err(format!("interior_nd: {what}"));
    if dims == 0 || n > stride || params.n_lo > params.n_hi {
        return bad(format!(
            "inconsistent sizes (p = {dims}, N = {}..{n}, stride {stride})",
            params.n_lo
        ));
    }
    if (params.scratch_stride as usize) < crate::cpu::interior_nd::scratch_len(dims, n) {
        return bad(format!(
            "scratch stride {} below what N = {n} in R^{dims} needs",
            params.scratch_stride
        ));
    }
    if codes.len() < 2 * samples || margins.len() < samples {
        return bad(format!("outputs shorter than {samples} samples"));
    }
    if params.input == INPUT_GRID {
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
    } else if vectors.len() < samples * stride * dims {
        return bad(format!(
            "{} values for {samples} samples of {stride} vectors in R^{dims}",
            vectors.len()
        ));
    }
    Ok(())
}

/// What one round of the workgroup layout dispatches and reads.
#[derive(Clone, Copy)]
struct Round<'a> {
    pipeline: &'a wgpu::ComputePipeline,
    bind: &'a wgpu::BindGroup,
    staging: &'a wgpu::Buffer,
    /// Where in `staging` the finished counter goes (after the codes and margins).
    counter_at: u64,
    state: &'a wgpu::Buffer,
    finished: &'a wgpu::Buffer,
}

/// The buffers of one run, bound in the order of the CPU mirror (0..6), then the workgroup
/// layout's own (7..9).
struct Buffers {
    params: wgpu::Buffer,
    vectors: wgpu::Buffer,
    indices: wgpu::Buffer,
    scratch: wgpu::Buffer,
    basis: wgpu::Buffer,
    codes: wgpu::Buffer,
    margins: wgpu::Buffer,
    staging: wgpu::Buffer,
    /// Workgroup layout: per-sample state, the finished counter and the steps per dispatch.
    state: Option<(wgpu::Buffer, wgpu::Buffer, wgpu::Buffer)>,
}

impl InteriorNdKernel {
    pub fn new() -> InteriorNdKernel {
        InteriorNdKernel::default()
    }

    fn pipeline(&self, ctx: &GpuContext, layout: NdLayout) -> Result<&wgpu::ComputePipeline, String> {
        let (cell, name, src) = match layout {
            NdLayout::Workgroup => (&self.workgroup, "interior_nd_wg", wg_source(ctx.f64)),
            _ => (&self.invocation, "interior_nd", source(ctx.f64)),
        };
        cell.get_or_init(|| {
            ctx.compute_pipeline(name, |device| {
                let desc = wgpu::ShaderModuleDescriptor {
                    label: Some(name),
                    source: wgpu::ShaderSource::Wgsl(src.into()),
                };
                // The workgroup layout keeps wgpu's runtime checks: without them lavapipe ran
                // it slower, not faster (wendel p = 30, N = 64, 1,000 sets: 6.5-8.0 s checked,
                // 11.7-13.4 s unchecked, alternating runs).
                if layout == NdLayout::Workgroup {
                    return device.create_shader_module(desc);
                }
                // SAFETY: every index the invocation kernel forms is in bounds once
                // `check_bindings` has passed (run calls it before any dispatch): sample offsets
                // come from `scratch_stride >= scratch_len(dims, n_hi)` and buffers sized from
                // the same params, grid indices are checked to lie in 1..=points, vectors and
                // indices hold every sample's data; every loop ends (fixed bounds, the pivot
                // cap, a binary search). Without the checks wgpu would insert, lavapipe runs the
                // `--direct` paper sweep in 9.5 s instead of 21.6 s, and a one-sample dispatch
                // in 11 ms instead of 36 ms.
                unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
            })
        })
        .as_ref()
        .map_err(Clone::clone)
    }

    /// Samples per dispatch on this device for these sizes and layout (at least 1).
    pub fn batch_samples(ctx: &GpuContext, params: &InteriorNdParams, layout: NdLayout) -> u64 {
        let real = if ctx.f64 { 8 } else { 4 };
        let limits = &ctx.limits;
        let binding = ctx.max_binding();
        let scratch = params.scratch_stride as u64 * real;
        let input = if params.input == INPUT_GRID {
            params.dims as u64 * 4
        } else {
            params.stride as u64 * params.dims as u64 * real
        };
        let per_binding = [scratch, input, params.dims as u64 * 4, 8, real, WG_STATE_WORDS * 4];
        let mut batch = SCRATCH_BYTES.min(binding) / scratch.max(1);
        for b in per_binding {
            batch = batch.min(binding / b.max(1));
        }
        let groups = limits.max_compute_workgroups_per_dimension as u64;
        batch = batch.min(match layout {
            NdLayout::Workgroup => groups,
            _ => groups * WORKGROUP as u64,
        });
        batch.max(1)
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
    ) -> Result<(), String> {
        check_bindings(params, vectors, indices, codes, margins)?;
        let layout = layout_for(ctx, request, params.dims, params.n_hi)?;
        let pipeline = self.pipeline(ctx, layout)?;
        let mut pool = self.pool.lock().unwrap_or_else(|e| e.into_inner());
        let result = Self::run_with(
            ctx, &mut pool, pipeline, layout, params, vectors, indices, codes, margins,
        );
        if result.is_err() {
            // A failed run may leave a buffer mapped or in use: start afresh next time.
            pool.0.clear();
        }
        result
    }

    #[allow(clippy::too_many_arguments)]
    fn run_with(
        ctx: &GpuContext,
        pool: &mut Pool,
        pipeline: &wgpu::ComputePipeline,
        layout: NdLayout,
        params: &InteriorNdParams,
        vectors: &[f64],
        indices: &[u32],
        codes: &mut [u32],
        margins: &mut [f64],
    ) -> Result<(), String> {
        let dev = &ctx.device;
        let real = if ctx.f64 { 8u64 } else { 4 };
        let to_bytes = |v: &[f64]| -> Vec<u8> {
            if ctx.f64 {
                bytemuck::cast_slice(v).to_vec()
            } else {
                let w: Vec<f32> = v.iter().map(|&x| x as f32).collect();
                bytemuck::cast_slice(&w).to_vec()
            }
        };
        let total = params.samples as u64;
        let batch = Self::batch_samples(ctx, params, layout).min(total.max(1));
        let dims = params.dims as u64;
        let grid = params.input == INPUT_GRID;
        let per_sample_input = params.stride as u64 * dims;
        let bufs = Self::buffers(ctx, pool, params, layout, batch, vectors, &to_bytes)?;
        let mut entries = vec![
            &bufs.params,
            &bufs.vectors,
            &bufs.indices,
            &bufs.scratch,
            &bufs.basis,
            &bufs.codes,
            &bufs.margins,
        ];
        if let Some((state, finished, rounds)) = &bufs.state {
            entries.extend([state, finished, rounds]);
        }
        let entries: Vec<wgpu::BindGroupEntry> = entries
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect();
        let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("interior_nd"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let (codes_bytes, margins_bytes) = (batch * 8, batch * real);
        let mut start = 0u64;
        while start < total {
            let n = batch.min(total - start);
            let p = InteriorNdParams {
                samples: n as u32,
                ..*params
            };
            ctx.queue.write_buffer(&bufs.params, 0, bytemuck::bytes_of(&p));
            if grid {
                let s = (start * dims) as usize..((start + n) * dims) as usize;
                ctx.queue
                    .write_buffer(&bufs.indices, 0, bytemuck::cast_slice(&indices[s]));
            } else {
                let s = (start * per_sample_input) as usize..((start + n) * per_sample_input) as usize;
                ctx.queue.write_buffer(&bufs.vectors, 0, &to_bytes(&vectors[s]));
            }
            // The results go to the staging buffer in the same submission as the dispatches
            // (a second submission costs a software adapter tens of milliseconds).
            let results = |enc: &mut wgpu::CommandEncoder| {
                enc.copy_buffer_to_buffer(&bufs.codes, 0, &bufs.staging, 0, n * 8);
                enc.copy_buffer_to_buffer(&bufs.margins, 0, &bufs.staging, codes_bytes, n * real);
            };
            match &bufs.state {
                None => {
                    let mut enc = dev.create_command_encoder(&Default::default());
                    {
                        let mut pass = enc.begin_compute_pass(&Default::default());
                        pass.set_pipeline(pipeline);
                        pass.set_bind_group(0, &bind, &[]);
                        pass.dispatch_workgroups(n.div_ceil(WORKGROUP as u64) as u32, 1, 1);
                    }
                    results(&mut enc);
                    ctx.queue.submit([enc.finish()]);
                }
                Some((state, finished, _)) => {
                    // Mapped on its own: at a multiple of wgpu's map alignment (8).
                    let counter_at = (codes_bytes + margins_bytes).next_multiple_of(8);
                    let run = Round {
                        pipeline,
                        bind: &bind,
                        staging: &bufs.staging,
                        counter_at,
                        state,
                        finished,
                    };
                    Self::run_to_completion(ctx, &run, &p, &results)?
                }
            }
            let slice = bufs.staging.slice(..codes_bytes + margins_bytes);
            {
                let view = ctx.read_back(&slice)?;
                let (s, e) = (start as usize, (start + n) as usize);
                codes[2 * s..2 * e].copy_from_slice(bytemuck::cast_slice(&view[..(n * 8) as usize]));
                let m = &view[codes_bytes as usize..(codes_bytes + n * real) as usize];
                let read = |x: f64| if x <= INFEASIBLE_MARGIN { f64::NEG_INFINITY } else { x };
                if ctx.f64 {
                    for (o, &x) in margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f64>(m)) {
                        *o = read(x);
                    }
                } else {
                    for (o, &x) in margins[s..e].iter_mut().zip(bytemuck::cast_slice::<u8, f32>(m)) {
                        *o = read(x as f64);
                    }
                }
            }
            bufs.staging.unmap();
            start += n;
        }
        Ok(())
    }

    fn buffers(
        ctx: &GpuContext,
        pool: &mut Pool,
        params: &InteriorNdParams,
        layout: NdLayout,
        batch: u64,
        vectors: &[f64],
        to_bytes: &dyn Fn(&[f64]) -> Vec<u8>,
    ) -> Result<Buffers, String> {
        let dev = &ctx.device;
        let real = if ctx.f64 { 8u64 } else { 4 };
        let dims = params.dims as u64;
        let grid = params.input == INPUT_GRID;
        let binding = ctx.max_binding();
        // The axis table goes up once; per-sample vectors batch by batch.
        let vectors = if grid {
            let bytes = to_bytes(vectors);
            if bytes.len() as u64 > binding {
                return Err(format!(
                    "the axis table ({} bytes) exceeds the adapter's storage binding limit ({binding} bytes)",
                    bytes.len()
                ));
            }
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("interior_nd axis"),
                contents: &bytes,
                usage: wgpu::BufferUsages::STORAGE,
            })
        } else {
            pool.storage(
                ctx,
                "interior_nd vectors",
                batch * params.stride as u64 * dims * real,
                wgpu::BufferUsages::COPY_DST,
            )
        };
        let uniform = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        let state = (layout == NdLayout::Workgroup).then(|| {
            let state = pool.storage(
                ctx,
                "interior_nd_wg state",
                batch * WG_STATE_WORDS * 4,
                wgpu::BufferUsages::COPY_DST,
            );
            let finished = pool.storage(
                ctx,
                "interior_nd_wg finished",
                4,
                wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            );
            let rounds = pool.get(ctx, "interior_nd_wg rounds", 16, uniform);
            let steps = wg_steps(ctx, params.dims, params.n_hi) as u32;
            ctx.queue
                .write_buffer(&rounds, 0, bytemuck::cast_slice(&[steps, 0u32, 0, 0]));
            (state, finished, rounds)
        });
        let (codes_bytes, margins_bytes) = (batch * 8, batch * real);
        Ok(Buffers {
            params: pool.get(
                ctx,
                "interior_nd params",
                std::mem::size_of::<InteriorNdParams>() as u64,
                uniform,
            ),
            vectors,
            indices: pool.storage(
                ctx,
                "interior_nd indices",
                if grid { batch * dims * 4 } else { 4 },
                wgpu::BufferUsages::COPY_DST,
            ),
            scratch: pool.storage(
                ctx,
                "interior_nd scratch",
                batch * params.scratch_stride as u64 * real,
                wgpu::BufferUsages::empty(),
            ),
            basis: pool.storage(ctx, "interior_nd basis", batch * dims * 4, wgpu::BufferUsages::empty()),
            codes: pool.storage(ctx, "interior_nd codes", codes_bytes, wgpu::BufferUsages::COPY_SRC),
            margins: pool.storage(ctx, "interior_nd margins", margins_bytes, wgpu::BufferUsages::COPY_SRC),
            staging: pool.get(
                ctx,
                "interior_nd readback",
                (codes_bytes + margins_bytes).next_multiple_of(8) + 8,
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            state,
        })
    }

    /// Workgroup layout: dispatches one batch until every sample is done, reading back only
    /// the finished counter between rounds of dispatches; every round also copies the
    /// `results`, so the last one leaves them in the staging buffer.
    fn run_to_completion(
        ctx: &GpuContext,
        run: &Round,
        params: &InteriorNdParams,
        results: &dyn Fn(&mut wgpu::CommandEncoder),
    ) -> Result<(), String> {
        let Round {
            pipeline,
            bind,
            staging,
            counter_at,
            state,
            finished,
        } = *run;
        let dev = &ctx.device;
        let n = params.samples as u64;
        let (dims, n_hi) = (params.dims as u64, params.n_hi as u64);
        let steps = wg_steps(ctx, params.dims, params.n_hi);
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
        let mut round = typical.div_ceil(steps).max(1);
        let mut dispatched = 0u64;
        let mut enc = dev.create_command_encoder(&Default::default());
        enc.clear_buffer(state, 0, Some(n * WG_STATE_WORDS * 4));
        enc.clear_buffer(finished, 0, None);
        loop {
            {
                let mut pass = enc.begin_compute_pass(&Default::default());
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, bind, &[]);
                for _ in 0..round {
                    pass.dispatch_workgroups(n as u32, 1, 1);
                }
            }
            dispatched += round;
            enc.copy_buffer_to_buffer(finished, 0, staging, counter_at, 4);
            results(&mut enc);
            ctx.queue.submit([enc.finish()]);
            let slice = staging.slice(counter_at..counter_at + 4);
            let done = {
                let view = ctx.read_back(&slice)?;
                bytemuck::cast_slice::<u8, u32>(&view[..4])[0] as u64
            };
            staging.unmap();
            if done >= n {
                return Ok(());
            }
            if dispatched >= most {
                return Err(format!(
                    "the workgroup kernel left {} of {n} samples unfinished after {dispatched} dispatches of {steps} steps",
                    n - done
                ));
            }
            round = (round * 2).min(most - dispatched).max(1);
            enc = dev.create_command_encoder(&Default::default());
        }
    }
}
