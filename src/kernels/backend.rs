//! Where the kernels run. Everything above this module (analysis, outputs) is written once;
//! a `Backend` picks the body that executes a dispatch: the CPU bodies in `src/kernels/cpu/` or the
//! WGSL kernels in `shaders/` through `src/kernels/gpu/`.

use crate::kernels::class::ClassCounts;
use crate::kernels::cpu::interior_nd::InteriorNdParams;
use crate::kernels::cpu::interior2d::{Interior2dParams, interior2d, interior2d_counts, interior2d_prefixes};
use crate::kernels::gpu::GpuContext;
use crate::kernels::gpu::error::GpuError;
use crate::kernels::gpu::interior_nd::{InteriorNdKernel, NdLayout};
use crate::kernels::gpu::interior2d::{Dispatch, Interior2dKernel};
use crate::kernels::lp::search as certified;
use crate::physics::grid::AxisTable;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;

/// An open GPU device with its compiled kernels.
pub struct GpuBackend {
    /// The device, its queue and its buffer pool.
    pub ctx: GpuContext,
    interior2d: Interior2dKernel,
    /// Its pipelines are built on first use: the two-particle runs do not need them.
    interior_nd: InteriorNdKernel,
    /// Which layout of the n-dimensional kernel runs (`--nd-layout`).
    pub nd_layout: NdLayout,
}

impl GpuBackend {
    /// Compiles the two-particle kernel on `ctx` (the n-dimensional one is built on first use).
    pub fn new(ctx: GpuContext) -> Result<GpuBackend, GpuError> {
        let interior2d = Interior2dKernel::new(&ctx)?;
        Ok(GpuBackend {
            ctx,
            interior2d,
            interior_nd: InteriorNdKernel::new(),
            nd_layout: NdLayout::Auto,
        })
    }

    /// The same device with the n-dimensional kernel's layout forced to `layout`.
    pub fn with_nd_layout(mut self, layout: NdLayout) -> GpuBackend {
        self.nd_layout = layout;
        self
    }

    /// The first adapter matching `filter` (software adapters only with `allow_software`).
    pub fn open(filter: Option<&str>, allow_software: bool) -> Result<GpuBackend, GpuError> {
        GpuBackend::new(GpuContext::open(filter, allow_software)?)
    }

    /// `interior2d` with at most `max_chunk_rows` rows per dispatch (tests cross chunk
    /// borders with it; the backend itself sizes chunks from the adapter's limits).
    pub fn interior2d_chunked(
        &self,
        points: usize,
        axis: &AxisTable,
        classes: Option<&mut [u8]>,
        fold: bool,
        max_chunk_rows: u64,
    ) -> Result<ClassCounts, GpuError> {
        self.interior2d.run(
            &self.ctx,
            points,
            axis,
            classes,
            Dispatch {
                fold,
                max_chunk_rows: Some(max_chunk_rows),
            },
            &|_| {},
        )
    }
}

/// The execution engine of the kernels.
#[derive(Clone)]
pub enum Backend {
    /// The CPU bodies in `src/kernels/cpu/`, parallel over grid rows with rayon.
    Cpu,
    /// The WGSL kernels on a GPU adapter.
    Gpu(Arc<GpuBackend>),
}

/// What ran the analysis, for the JSON summary.
#[derive(Clone, Debug, Serialize)]
pub struct BackendInfo {
    /// `cpu` or `gpu`.
    pub kind: &'static str,
    /// Worker threads, on the CPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// The adapter's name, on a GPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adapter: Option<String>,
    /// The adapter's device type (`DiscreteGpu`, `Cpu`), on a GPU.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_type: Option<String>,
    /// The wgpu backend the adapter runs on: "vulkan", "metal", "dx12" or "gl".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wgpu_backend: Option<String>,
    /// Floating-point precision of the kernels and the cross-product tolerance of the
    /// two-particle kernel used with it.
    pub precision: &'static str,
    /// The relative tolerance of `interior2d`'s cross products.
    pub cross_rel_tol: f64,
    /// The margin band of the n-dimensional kernel, for runs that used it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin_tol: Option<f64>,
}

/// Rows per CPU dispatch: enough work per task to amortise scheduling, small enough to
/// balance the load on two cores and to report progress often.
const ROWS_PER_DISPATCH: usize = 8;

impl Backend {
    /// What this backend is, for a report.
    pub fn info(&self) -> BackendInfo {
        match self {
            Backend::Cpu => BackendInfo {
                kind: "cpu",
                threads: Some(rayon::current_num_threads()),
                adapter: None,
                device_type: None,
                wgpu_backend: None,
                precision: "f64",
                cross_rel_tol: crate::kernels::cpu::interior2d::CROSS_REL_TOL,
                margin_tol: None,
            },
            Backend::Gpu(g) => {
                let (precision, cross_rel_tol) = g.ctx.precision();
                BackendInfo {
                    kind: "gpu",
                    threads: None,
                    adapter: Some(g.ctx.adapter.name.clone()),
                    device_type: Some(g.ctx.adapter.device_type.clone()),
                    wgpu_backend: Some(g.ctx.adapter.backend.clone()),
                    precision,
                    cross_rel_tol,
                    margin_tol: None,
                }
            }
        }
    }

    /// Runs `interior_nd` on `params.samples` samples (bindings as in `kernels::cpu::interior_nd`):
    /// `codes` gets two u32 per sample, `margins` one value. On the CPU this is the CPU path
    /// `kernels::lp::interior_nd_certified` (without certificates), whose `interior` margins are lower
    /// bounds on t* (it stops once the class is decided); the GPU kernels' margins are t*,
    /// as their mirror `kernels::cpu::interior_nd::interior_nd` computes it.
    pub fn interior_nd(
        &self,
        params: &InteriorNdParams,
        vectors: &[f64],
        indices: &[u32],
        codes: &mut [u32],
        margins: &mut [f64],
    ) -> Result<(), GpuError> {
        match self {
            Backend::Cpu => {
                certified::interior_nd(params, vectors, indices, codes, margins, None);
                Ok(())
            }
            Backend::Gpu(g) => g
                .interior_nd
                .run(&g.ctx, g.nd_layout, params, vectors, indices, codes, margins),
        }
    }

    /// `interior_nd` with certified verdicts where the backend checks certificates (the
    /// CPU): `spans` gets, per sample, the mode counts `[from, to)` whose verdict no
    /// certificate decides, and a code carries `kernels::lp::search::UNCERTAIN_FLAG`
    /// where its class is uncertain. Returns whether certificates were checked (false on a
    /// GPU, whose kernels do not check them; `spans` is then left as it is).
    pub fn interior_nd_certified(
        &self,
        params: &InteriorNdParams,
        vectors: &[f64],
        indices: &[u32],
        codes: &mut [u32],
        margins: &mut [f64],
        spans: &mut [u32],
    ) -> Result<bool, GpuError> {
        match self {
            Backend::Cpu => {
                certified::interior_nd(params, vectors, indices, codes, margins, Some(spans));
                Ok(true)
            }
            Backend::Gpu(_) => self
                .interior_nd(params, vectors, indices, codes, margins)
                .map(|()| false),
        }
    }

    /// `info` for a run of the n-dimensional kernel: with its margin band.
    pub fn info_nd(&self) -> BackendInfo {
        BackendInfo {
            margin_tol: Some(self.margin_tol()),
            ..self.info()
        }
    }

    /// Whether `interior_nd` can classify `n` vectors in R^dims here (`Err` says why not).
    pub fn nd_fits(&self, dims: u32, n: u32) -> Result<(), GpuError> {
        match self {
            Backend::Cpu => Ok(()),
            Backend::Gpu(g) => crate::kernels::gpu::interior_nd::fits(&g.ctx.caps, g.nd_layout, dims, n),
        }
    }

    /// The layout of the n-dimensional kernel that runs `n` vectors in R^dims here (`None` on
    /// the CPU or where none fits).
    pub fn nd_layout(&self, dims: u32, n: u32) -> Option<NdLayout> {
        match self {
            Backend::Cpu => None,
            Backend::Gpu(g) => crate::kernels::gpu::interior_nd::layout_for(&g.ctx.caps, g.nd_layout, dims, n).ok(),
        }
    }

    /// The margin tolerance of the n-dimensional test on this backend.
    pub fn margin_tol(&self) -> f64 {
        match self {
            Backend::Cpu => crate::kernels::cpu::interior_nd::MARGIN_TOL,
            Backend::Gpu(g) => crate::kernels::gpu::interior_nd::margin_tol(g.ctx.f64),
        }
    }

    /// Runs `interior2d` over the whole `points x points` grid and fills `classes`
    /// (`points * points` bytes, index `i1 * points + i2`). `progress` is told the rows done.
    pub fn interior2d(
        &self,
        points: usize,
        axis: &AxisTable,
        classes: &mut [u8],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<ClassCounts, GpuError> {
        match self {
            Backend::Cpu => Ok(classes
                .par_chunks_mut(ROWS_PER_DISPATCH * points)
                .enumerate()
                .map(|(c, chunk)| {
                    let mut params = Self::params(points, axis, c * ROWS_PER_DISPATCH, chunk.len() / points, false);
                    params.write_classes = 1;
                    let counts = interior2d(&params, &axis.values, Some(chunk));
                    progress(params.rows as u64);
                    counts
                })
                .reduce(ClassCounts::default, ClassCounts::merge)),
            Backend::Gpu(g) => g
                .interior2d
                .run(&g.ctx, points, axis, Some(classes), Dispatch::default(), progress),
        }
    }

    /// Counts only. With `fold`, only the fundamental domain of the grid's symmetry is
    /// visited (the caller checks the grid is symmetric). `progress` is told the rows done, of
    /// `dispatch_rows(points, fold)`.
    pub fn interior2d_counts(
        &self,
        points: usize,
        axis: &AxisTable,
        fold: bool,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<ClassCounts, GpuError> {
        match self {
            Backend::Cpu => Ok(Self::dispatches(points, fold)
                .into_par_iter()
                .map(|(start, rows)| {
                    let params = Self::params(points, axis, start, rows, fold);
                    let counts = interior2d_counts(&params, &axis.values);
                    progress(rows as u64);
                    counts
                })
                .reduce(ClassCounts::default, ClassCounts::merge)),
            Backend::Gpu(g) => g.interior2d.run(
                &g.ctx,
                points,
                axis,
                None,
                Dispatch {
                    fold,
                    max_chunk_rows: None,
                },
                progress,
            ),
        }
    }

    /// The prefix variant of `interior2d`: counts for modes `u_1..u_j`, every `j`. It runs on
    /// the CPU bodies whatever the backend (there is no GPU kernel for it yet).
    pub fn interior2d_prefixes(
        &self,
        points: usize,
        axis: &AxisTable,
        fold: bool,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Vec<ClassCounts> {
        let n = axis.n_modes;
        Self::dispatches(points, fold)
            .into_par_iter()
            .map(|(start, rows)| {
                let params = Self::params(points, axis, start, rows, fold);
                let counts = interior2d_prefixes(&params, &axis.values);
                progress(rows as u64);
                counts
            })
            .reduce(
                || vec![ClassCounts::default(); n],
                |a, b| a.into_iter().zip(b).map(|(x, y)| x.merge(y)).collect(),
            )
    }

    fn params(points: usize, axis: &AxisTable, row_offset: usize, rows: usize, fold: bool) -> Interior2dParams {
        Interior2dParams {
            points: points as u32,
            n_modes: axis.n_modes as u32,
            row_offset: row_offset as u32,
            rows: rows as u32,
            folded: fold as u32,
            write_classes: 0,
            _pad: [0; 2],
        }
    }

    /// Rows the dispatches of a counts-only run cover: every grid row, or the
    /// `ceil(ceil(points / 2) / 2)` rows of the folded rectangle (`kernels::cpu::interior2d::fold_cell`).
    pub fn dispatch_rows(points: usize, fold: bool) -> usize {
        crate::kernels::cpu::interior2d::dispatch_rows(points, fold)
    }

    /// `(row_offset, rows)` of every CPU dispatch.
    fn dispatches(points: usize, fold: bool) -> Vec<(usize, usize)> {
        let rows = Self::dispatch_rows(points, fold);
        (0..rows)
            .step_by(ROWS_PER_DISPATCH)
            .map(|s| (s, ROWS_PER_DISPATCH.min(rows - s)))
            .collect()
    }
}

crate::choice! {
    /// Where the user asked the kernels to run (`--backend`).
    #[derive(Serialize)]
    #[serde(rename_all = "lowercase")]
    pub enum BackendChoice ("backend") {
        Auto = "auto": "A GPU adapter when the job is large enough to gain from one and one works, else the CPU.",
        Gpu = "gpu": "A GPU adapter, or an error when none opens.",
        Cpu = "cpu": "The CPU path.",
    }
}

/// Below this many cell-modes, `auto` does not open a GPU: the work is done on the CPU
/// sooner than a device opens (about a tenth of a second of CPU work).
pub const AUTO_GPU_MIN_WORK: f64 = 2e7;

/// The backend policy: which backend a job of a given size runs on, and what happens when a
/// GPU run fails. Each decision comes with a one-line note saying which and why, for the
/// caller to show.
#[derive(Clone, Debug)]
pub struct BackendPolicy {
    /// CPU, GPU, or chosen by size.
    pub choice: BackendChoice,
    /// The adapter asked for (`--adapter`): a backend, `BACKEND:NAME` or part of a name.
    pub adapter: Option<String>,
    /// Which layout of the n-dimensional kernel a GPU runs.
    pub nd_layout: NdLayout,
}

/// A backend that was asked for and did not open.
#[derive(Debug, thiserror::Error)]
#[error("{gpu}: {0}", gpu = crate::wording::GPU_BACKEND)]
pub struct NoGpu(pub GpuError);

impl BackendPolicy {
    /// The backend for a job of `work` cell-modes, with the note saying which and why
    /// (`None` where the user named the backend and got it).
    pub fn open(&self, work: f64) -> Result<(Backend, Option<String>), NoGpu> {
        let adapter = self.adapter.as_deref();
        let gpu = |g: GpuBackend| Backend::Gpu(Arc::new(g.with_nd_layout(self.nd_layout)));
        match self.choice {
            BackendChoice::Cpu => Ok((Backend::Cpu, None)),
            BackendChoice::Gpu => GpuBackend::open(adapter, true).map(|g| (gpu(g), None)).map_err(NoGpu),
            BackendChoice::Auto => {
                if adapter.is_none() && work < AUTO_GPU_MIN_WORK {
                    let note = "backend cpu (auto: a job this small finishes on the CPU before a GPU device opens)";
                    return Ok((Backend::Cpu, Some(note.to_string())));
                }
                Ok(match GpuBackend::open(adapter, adapter.is_some()) {
                    Ok(g) => {
                        let (precision, _) = g.ctx.precision();
                        let a = &g.ctx.adapter;
                        let note = format!(
                            "backend gpu: {} ({}, {}, {precision}; {})",
                            a.name, a.backend, a.device_type, g.ctx.chosen
                        );
                        (gpu(g), Some(note))
                    }
                    Err(why) => (Backend::Cpu, Some(format!("backend cpu (auto: {why})"))),
                })
            }
        }
    }

    /// Runs `job` on `backend`; under `auto` a GPU failure reruns it on the CPU path, and the
    /// note says so. Returns the result, the backend that produced it, and the note.
    pub fn run<T, E: std::fmt::Display>(
        &self,
        backend: Backend,
        job: impl Fn(&Backend) -> Result<T, E>,
    ) -> Result<(T, Backend, Option<String>), E> {
        match job(&backend) {
            Ok(v) => Ok((v, backend, None)),
            Err(why) if self.choice == BackendChoice::Auto && matches!(backend, Backend::Gpu(_)) => {
                let note = format!("the GPU run failed ({why}); finishing on the CPU path");
                let cpu = Backend::Cpu;
                job(&cpu).map(|v| (v, cpu, Some(note)))
            }
            Err(why) => Err(why),
        }
    }
}
