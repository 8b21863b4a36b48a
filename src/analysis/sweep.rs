//! The sampled analyses: the paper's multi-particle sweep (`fig:multiple_part`, section IV.C)
//! and Wendel's check of the n-dimensional test on Gaussian vectors.
//!
//! The sweep draws the sample points of each particle count once and classifies them for
//! every mode count, as the paper's Python code does. The verdict is monotone in N (modes
//! only add vectors, and a point inside the hull of fewer vectors is inside the hull of more),
//! so for each point one binary search over N finds the smallest controllable N, and the
//! counts for every N follow from those thresholds: about log2 of the mode range LPs per
//! point instead of one per (point, N). `Method::Direct` runs every (point, N) on its own, to
//! check and to time the shortcut.
//!
//! The host draws the samples (grid indices, or vectors), in batches, and a `Backend` runs the
//! kernel `interior_nd` on them: the same points on every backend.

pub use crate::analysis::merge::{MergeError, PART_FORMAT, SweepKey, SweepPart, merge_parts};
use crate::field::{Field, FieldError};
use crate::kernels::backend::Backend;
use crate::kernels::class::{Class, ClassCounts, Hull};
use crate::kernels::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use crate::physics::grid::{AxisTable, Grid};
use crate::physics::model::ModeSet;
use crate::physics::sampling::{Positions, continuous_point, gaussian_vectors, grid_point};
use rayon::prelude::*;

/// What a sweep computes (everything that determines its numbers).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// The particle counts p, `lo..=hi`.
    pub particles: (u32, u32),
    /// The mode counts N, `lo..=hi`.
    pub modes: (u32, u32),
    /// Samples per (p, N) cell.
    pub samples: u64,
    /// The seed of the sample streams.
    pub seed: u64,
    /// How the positions are drawn.
    pub positions: Positions,
    /// Which points count as locally controllable (eq. (13)'s interior, or the closed hull).
    pub hull: Hull,
    /// Spacing and height of the grid the points are drawn from (`Positions::Grid`).
    pub grid: Grid,
}

/// How the sweep evaluates the mode counts of one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Binary search for the smallest controllable N (exact by monotonicity).
    Threshold,
    /// One LP per (point, N).
    Direct,
}

/// Controllable samples of one (particles, modes) cell of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SweepCount {
    /// The particle count p.
    pub particles: u32,
    /// The mode count N.
    pub modes: u32,
    /// Samples drawn.
    pub samples: u64,
    /// Samples whose first N vectors count under the hull (floating-point verdicts).
    pub controllable: u64,
    /// Samples whose verdict at this N no certificate decides (`kernels::lp::interior_nd_certified`;
    /// they are counted in `controllable` by their floating-point verdict, so the certified
    /// count lies in `controllable - uncertain ..= controllable`). `None` where the backend
    /// does not check certificates (a GPU).
    pub uncertain: Option<u64>,
}

/// Samples `[start, end)` of part `k` of `m` (1-based): disjoint, together all of them.
/// Needs `1 <= k <= m` (callers check the shard first; `k = 0` or `m = 0` would panic).
pub fn shard_range(samples: u64, k: u64, m: u64) -> (u64, u64) {
    let cut = |i: u64| (samples as u128 * i as u128 / m as u128) as u64;
    (cut(k - 1), cut(k))
}

/// Bytes of sample input one host batch holds (vectors of continuous or Gaussian samples).
const BATCH_BYTES: usize = 64 << 20;
/// Samples per host batch at most.
const BATCH_SAMPLES: usize = 1 << 16;

/// Samples per host batch for `dims` x `stride` vectors per sample.
fn batch_len(dims: usize, stride: usize) -> usize {
    (BATCH_BYTES / (dims * stride * 8).max(1)).clamp(1, BATCH_SAMPLES)
}

/// Runs samples `range` of the sweep for every (p, N) on `backend`; `progress` hears of
/// finished samples.
pub fn run_sweep(
    backend: &Backend,
    spec: &SweepSpec,
    range: (u64, u64),
    method: Method,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<SweepCount>, crate::analysis::map::RunError> {
    run_sweep_on(backend, spec, &Field::Ideal, range, method, progress)
}

/// `run_sweep` on a field: grid samples read its axis table, continuous samples its
/// interpolated profiles (modes `1..=N` are the field's first N columns).
pub fn run_sweep_on(
    backend: &Backend,
    spec: &SweepSpec,
    field: &Field,
    range: (u64, u64),
    method: Method,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<SweepCount>, crate::analysis::map::RunError> {
    let (n_lo, n_hi) = spec.modes;
    let width = (n_hi - n_lo + 1) as usize;
    let stride = n_hi as usize;
    // Grid samples gather their vectors from the axis table of modes 1..n_hi (exact sines for
    // the ideal field).
    let axis = match spec.positions {
        Positions::Grid => Some(field.axis_table(&spec.grid, &ModeSet::first(n_hi)?)?),
        Positions::Continuous => {
            field.check_channel(spec.grid.height.micrometers(), n_hi)?;
            None
        }
    };
    let mut out = Vec::new();
    let mut batch = Batch::default();
    for p in spec.particles.0..=spec.particles.1 {
        let dims = p as usize;
        let size = batch_len(dims, stride) as u64;
        // first[j]: samples whose smallest controllable N is n_lo + j (threshold search);
        // controllable[j]: samples controllable with n_lo + j modes (direct).
        let mut first = vec![0u64; width];
        let mut controllable = vec![0u64; width];
        let mut uncertain = Some(vec![0u64; width]);
        let mut start = range.0;
        while start < range.1 {
            let m = size.min(range.1 - start) as usize;
            batch.fill(spec, field, axis.as_ref(), dims, stride, start, m)?;
            let data = axis.as_ref().map_or(&batch.vectors[..], |a| &a.values[..]);
            let input = if axis.is_some() {
                NdInput::GridIndices
            } else {
                NdInput::Vectors
            };
            let counts = match method {
                Method::Threshold => &mut first,
                Method::Direct => &mut controllable,
            };
            let shape = (dims, stride, m, input);
            let checked = classify_batch(
                backend,
                spec,
                method,
                shape,
                data,
                &batch.indices,
                counts,
                &mut uncertain,
            )?;
            if !checked {
                uncertain = None;
            }
            progress(m as u64);
            start += m as u64;
        }
        if method == Method::Threshold {
            let mut running = 0;
            for (c, f) in controllable.iter_mut().zip(&first) {
                running += f;
                *c = running;
            }
        }
        out.extend(
            controllable
                .into_iter()
                .enumerate()
                .map(|(j, controllable)| SweepCount {
                    particles: p,
                    modes: n_lo + j as u32,
                    samples: range.1 - range.0,
                    controllable,
                    uncertain: uncertain.as_ref().map(|u| u[j]),
                }),
        );
    }
    Ok(out)
}

/// One host batch of samples: grid indices into the axis table, or continuous vectors.
#[derive(Default)]
struct Batch {
    indices: Vec<u32>,
    vectors: Vec<f64>,
}

impl Batch {
    /// Samples `start..start + m` of `dims` particles, each from its own random stream.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        spec: &SweepSpec,
        field: &Field,
        axis: Option<&AxisTable>,
        dims: usize,
        stride: usize,
        start: u64,
        m: usize,
    ) -> Result<(), FieldError> {
        if axis.is_some() {
            self.indices.resize(m * dims, 0);
            self.indices.par_chunks_mut(dims).enumerate().for_each_init(
                || vec![0u64; dims],
                |k, (s, row)| {
                    grid_point(spec.seed, dims, start + s as u64, spec.grid.points, k);
                    for (o, &ki) in row.iter_mut().zip(k.iter()) {
                        *o = ki as u32;
                    }
                },
            );
        } else {
            grow_uninitialised(&mut self.vectors, m * stride * dims);
            let height_um = spec.grid.height.micrometers();
            return self
                .vectors
                .par_chunks_mut(stride * dims)
                .enumerate()
                .try_for_each_init(
                    || vec![0.0; dims],
                    |x, (s, set)| {
                        continuous_point(spec.seed, dims, start + s as u64, x);
                        field.continuous_vectors(x, height_um, stride, set)
                    },
                );
        }
        Ok(())
    }
}

/// `v` at `len` values, without writing the ones about to be overwritten: a vector that must
/// grow is allocated afresh (zeroed pages from the allocator, not a pass over them).
fn grow_uninitialised(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        *v = vec![0.0; len];
    }
    v.truncate(len);
}

/// Classifies one batch of `m` samples: the threshold search adds each sample's smallest
/// controllable N to `counts[N - n_lo]`; the direct method adds, for every N, the samples
/// controllable with N modes. Where the backend checks certificates, `uncertain[N - n_lo]`
/// gains the samples whose verdict at N is uncertain; returns whether it did.
#[allow(clippy::too_many_arguments)]
fn classify_batch(
    backend: &Backend,
    spec: &SweepSpec,
    method: Method,
    (dims, stride, m, input): (usize, usize, usize, NdInput),
    data: &[f64],
    indices: &[u32],
    counts: &mut [u64],
    uncertain: &mut Option<Vec<u64>>,
) -> Result<bool, crate::kernels::gpu::error::GpuError> {
    let (n_lo, n_hi) = spec.modes;
    let mut codes = vec![0u32; 2 * m];
    let mut margins = vec![0.0; m];
    let mut spans = vec![0u32; 2 * m];
    let mut checked = true;
    let add_spans = |spans: &[u32], uncertain: &mut Option<Vec<u64>>| {
        if let Some(u) = uncertain {
            for s in spans.chunks(2) {
                for n in s[0].max(n_lo)..s[1].min(n_hi + 1) {
                    u[(n - n_lo) as usize] += 1;
                }
            }
        }
    };
    match method {
        Method::Threshold => {
            let task = NdTask::Search { lo: n_lo, hi: n_hi };
            let params = InteriorNdParams::new(dims, stride, m, input, task, spec.hull);
            checked &= backend.interior_nd_certified(&params, data, indices, &mut codes, &mut margins, &mut spans)?;
            for c in codes.chunks(2) {
                if c[1] != 0 {
                    counts[(c[1] - n_lo) as usize] += 1;
                }
            }
            add_spans(&spans, uncertain);
        }
        Method::Direct => {
            for (j, count) in counts.iter_mut().enumerate() {
                let n = n_lo + j as u32;
                let params = InteriorNdParams::new(dims, stride, m, input, NdTask::Classify { n }, spec.hull);
                checked &=
                    backend.interior_nd_certified(&params, data, indices, &mut codes, &mut margins, &mut spans)?;
                *count += codes
                    .chunks(2)
                    .filter(|c| spec.hull.counts(Class::from_code(c[0] as u8)))
                    .count() as u64;
                add_spans(&spans, uncertain);
            }
        }
    }
    Ok(checked)
}

/// What [`run_wendel_certified`] counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WendelCounts {
    /// The floating-point verdicts.
    pub classes: ClassCounts,
    /// Sets whose verdict no certificate decides (they are counted in `classes` too);
    /// `None` where the backend does not check certificates (a GPU).
    pub uncertain: Option<u64>,
}

/// The classes of `samples` sets of `n` i.i.d. Gaussian vectors in R^dims, on `backend`
/// (Wendel's check), with the verdicts no certificate decides counted.
pub fn run_wendel_certified(
    backend: &Backend,
    dims: usize,
    n: usize,
    samples: u64,
    seed: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<WendelCounts, crate::kernels::gpu::error::GpuError> {
    let batch = batch_len(dims, n) as u64;
    let mut counts = ClassCounts::default();
    let mut uncertain = Some(0);
    let mut vectors = Vec::new();
    let mut start = 0;
    while start < samples {
        let m = batch.min(samples - start) as usize;
        grow_uninitialised(&mut vectors, m * n * dims);
        vectors
            .par_chunks_mut(n * dims)
            .enumerate()
            .for_each(|(s, set)| gaussian_vectors(seed, dims, n, start + s as u64, set));
        let mut codes = vec![0u32; 2 * m];
        let mut margins = vec![0.0; m];
        let task = NdTask::Classify { n: n as u32 };
        let params = InteriorNdParams::new(dims, n, m, NdInput::Vectors, task, Hull::Strict);
        let mut spans = vec![0u32; 2 * m];
        let checked = backend.interior_nd_certified(&params, &vectors, &[], &mut codes, &mut margins, &mut spans)?;
        for c in codes.chunks(2) {
            counts.add(Class::from_code(c[0] as u8));
        }
        uncertain = uncertain
            .filter(|_| checked)
            .map(|u| u + spans.chunks(2).filter(|s| s[0] < s[1]).count() as u64);
        progress(m as u64);
        start += m as u64;
    }
    Ok(WendelCounts {
        classes: counts,
        uncertain,
    })
}

/// One row of a sweep's output (keys fixed by the issue; percentages in %).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepRecord {
    /// The particle count p.
    pub particles: u32,
    /// The mode count N.
    pub modes: u32,
    /// Samples drawn.
    pub samples: u64,
    /// Samples locally controllable with N modes (`fig:multiple_part`'s count).
    pub controllable: u64,
    /// `100 controllable / samples`.
    pub percent: f64,
    /// 95 % Wilson score interval of the percentage.
    pub wilson_low: f64,
    /// Its upper end.
    pub wilson_high: f64,
    /// The seed of the sample streams.
    pub seed: u64,
    /// How the positions were drawn.
    pub positions: Positions,
    /// The hull definition counted.
    pub hull: Hull,
    /// Radii of the p particles in micrometres (they change speeds, not the verdicts).
    pub radii_um: Vec<f64>,
    /// Samples whose verdict at this N no certificate decides (counted in `controllable` by
    /// their floating-point verdict); absent where the backend does not check certificates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertain: Option<u64>,
}

impl SweepRecord {
    /// The row of one cell's counts, with its Wilson interval and the particles' radii.
    pub fn new(spec: &SweepSpec, count: &SweepCount) -> SweepRecord {
        let (lo, hi) = crate::analysis::statistics::wilson_interval(
            count.controllable,
            count.samples,
            crate::analysis::statistics::Z_95,
        );
        SweepRecord {
            particles: count.particles,
            modes: count.modes,
            samples: count.samples,
            controllable: count.controllable,
            percent: 100.0 * count.controllable as f64 / count.samples.max(1) as f64,
            wilson_low: 100.0 * lo,
            wilson_high: 100.0 * hi,
            seed: spec.seed,
            positions: spec.positions,
            hull: spec.hull,
            radii_um: crate::physics::sampling::sweep_radii_um(spec.seed, count.particles as usize),
            uncertain: count.uncertain,
        }
    }
}

/// `gridmap wendel --json`: the measured share of positively spanning sets beside Wendel's
/// exact probability (keys `measured`, `wilson_low`, `wilson_high`, `exact`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct WendelReport {
    /// The dimension p of the vectors.
    pub particles: u32,
    /// Vectors per set, N.
    pub modes: u32,
    /// Sets drawn.
    pub samples: u64,
    /// The seed of the Gaussian stream.
    pub seed: u64,
    /// Sets with 0 in the interior of their hull.
    pub interior: u64,
    /// Sets with 0 on the boundary (within the margin band).
    pub boundary: u64,
    /// Sets with 0 outside the hull.
    pub outside: u64,
    /// Sets that do not span R^p.
    pub degenerate: u64,
    /// Sets whose verdict no certificate decides (counted in the four classes above by their
    /// floating-point verdict); absent where the backend does not check certificates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uncertain: Option<u64>,
    /// Share of the sets whose vectors positively span R^p (interior), in [0, 1].
    pub measured: f64,
    /// 95 % Wilson score interval of `measured`: its lower end.
    pub wilson_low: f64,
    /// Its upper end.
    pub wilson_high: f64,
    /// Wendel's exact probability.
    pub exact: f64,
    /// Whether the exact value lies in the 95 % interval.
    pub within: bool,
    /// Wall time of the classification, ms.
    pub elapsed_ms: f64,
    /// Sets classified per second.
    pub tests_per_second: f64,
    /// The backend that classified them.
    pub backend: crate::kernels::backend::BackendInfo,
    /// The margin band of the boundary class on that backend.
    pub margin_tol: f64,
}

impl WendelReport {
    /// The report of `samples` sets of `modes` vectors in R^particles classified as `counts`
    /// on `backend` in `elapsed`.
    pub fn new(
        (particles, modes): (u32, u32),
        (samples, seed): (u64, u64),
        counts: &ClassCounts,
        backend: &Backend,
        elapsed: std::time::Duration,
    ) -> WendelReport {
        use crate::analysis::statistics::{Z_95, wendel_probability, wilson_interval};
        let hits = counts.get(Class::Interior);
        let (lo, hi) = wilson_interval(hits, samples, Z_95);
        let exact = wendel_probability(particles, modes);
        WendelReport {
            particles,
            modes,
            samples,
            seed,
            interior: hits,
            boundary: counts.get(Class::Boundary),
            outside: counts.get(Class::Outside),
            degenerate: counts.get(Class::Degenerate),
            uncertain: None,
            measured: hits as f64 / samples as f64,
            wilson_low: lo,
            wilson_high: hi,
            exact,
            within: lo <= exact && exact <= hi,
            elapsed_ms: elapsed.as_secs_f64() * 1e3,
            tests_per_second: samples as f64 / elapsed.as_secs_f64().max(1e-9),
            backend: backend.info_nd(),
            margin_tol: backend.margin_tol(),
        }
    }

    /// The report with the count of uncertain verdicts (`WendelCounts::uncertain`).
    pub fn with_uncertain(self, uncertain: Option<u64>) -> WendelReport {
        WendelReport { uncertain, ..self }
    }
}
