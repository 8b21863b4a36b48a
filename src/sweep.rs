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

use crate::backend::Backend;
use crate::class::{Class, ClassCounts, Hull};
use crate::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use crate::grid::{AxisTable, Grid};
use crate::model::ModeSet;
use crate::sampling::{Positions, continuous_point, continuous_vectors, gaussian_vectors, grid_point};
use rayon::prelude::*;

/// What a sweep computes (everything that determines its numbers).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    pub particles: (u32, u32),
    pub modes: (u32, u32),
    pub samples: u64,
    pub seed: u64,
    pub positions: Positions,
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
    pub particles: u32,
    pub modes: u32,
    pub samples: u64,
    pub controllable: u64,
}

/// Samples `[start, end)` of part `k` of `m` (1-based): disjoint, together all of them.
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
) -> Result<Vec<SweepCount>, String> {
    let (n_lo, n_hi) = spec.modes;
    let width = (n_hi - n_lo + 1) as usize;
    let stride = n_hi as usize;
    // Grid samples gather their vectors from the exact axis table of modes 1..n_hi.
    let axis = match spec.positions {
        Positions::Grid => Some(AxisTable::new(&spec.grid, &ModeSet::first(n_hi)?)),
        Positions::Continuous => None,
    };
    let mut out = Vec::new();
    let (mut indices, mut vectors) = (Vec::<u32>::new(), Vec::<f64>::new());
    for p in spec.particles.0..=spec.particles.1 {
        let dims = p as usize;
        let batch = batch_len(dims, stride) as u64;
        // first[j]: samples whose smallest controllable N is n_lo + j (threshold search);
        // controllable[j]: samples controllable with n_lo + j modes (direct).
        let mut first = vec![0u64; width];
        let mut controllable = vec![0u64; width];
        let mut start = range.0;
        while start < range.1 {
            let m = batch.min(range.1 - start) as usize;
            let data: &[f64] = match &axis {
                Some(axis) => {
                    indices.resize(m * dims, 0);
                    indices.par_chunks_mut(dims).enumerate().for_each_init(
                        || vec![0u64; dims],
                        |k, (s, row)| {
                            grid_point(spec.seed, dims, start + s as u64, spec.grid.points, k);
                            for (o, &ki) in row.iter_mut().zip(k.iter()) {
                                *o = ki as u32;
                            }
                        },
                    );
                    &axis.values
                }
                None => {
                    vectors.resize(m * stride * dims, 0.0);
                    vectors.par_chunks_mut(stride * dims).enumerate().for_each_init(
                        || vec![0.0; dims],
                        |x, (s, set)| {
                            continuous_point(spec.seed, dims, start + s as u64, x);
                            continuous_vectors(x, stride, set);
                        },
                    );
                    &vectors
                }
            };
            let input = if axis.is_some() {
                NdInput::GridIndices
            } else {
                NdInput::Vectors
            };
            let mut codes = vec![0u32; 2 * m];
            let mut margins = vec![0.0; m];
            match method {
                Method::Threshold => {
                    let task = NdTask::Search { lo: n_lo, hi: n_hi };
                    let params = InteriorNdParams::new(dims, stride, m, input, task, spec.hull);
                    backend.interior_nd(&params, data, &indices, &mut codes, &mut margins)?;
                    for c in codes.chunks(2) {
                        if c[1] != 0 {
                            first[(c[1] - n_lo) as usize] += 1;
                        }
                    }
                }
                Method::Direct => {
                    for (j, count) in controllable.iter_mut().enumerate() {
                        let n = n_lo + j as u32;
                        let params = InteriorNdParams::new(dims, stride, m, input, NdTask::Classify { n }, spec.hull);
                        backend.interior_nd(&params, data, &indices, &mut codes, &mut margins)?;
                        *count += codes
                            .chunks(2)
                            .filter(|c| spec.hull.counts(Class::from_code(c[0] as u8)))
                            .count() as u64;
                    }
                }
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
                }),
        );
    }
    Ok(out)
}

/// Classes of `samples` sets of `n` i.i.d. Gaussian vectors in R^dims, on `backend`.
pub fn run_wendel(
    backend: &Backend,
    dims: usize,
    n: usize,
    samples: u64,
    seed: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<ClassCounts, String> {
    let batch = batch_len(dims, n) as u64;
    let mut counts = ClassCounts::default();
    let mut vectors = Vec::new();
    let mut start = 0;
    while start < samples {
        let m = batch.min(samples - start) as usize;
        vectors.resize(m * n * dims, 0.0);
        vectors
            .par_chunks_mut(n * dims)
            .enumerate()
            .for_each(|(s, set)| gaussian_vectors(seed, dims, n, start + s as u64, set));
        let mut codes = vec![0u32; 2 * m];
        let mut margins = vec![0.0; m];
        let task = NdTask::Classify { n: n as u32 };
        let params = InteriorNdParams::new(dims, n, m, NdInput::Vectors, task, Hull::Strict);
        backend.interior_nd(&params, &vectors, &[], &mut codes, &mut margins)?;
        for c in codes.chunks(2) {
            counts.add(Class::from_code(c[0] as u8));
        }
        progress(m as u64);
        start += m as u64;
    }
    Ok(counts)
}

/// One row of a sweep's output (keys fixed by the issue; percentages in %).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepRecord {
    pub particles: u32,
    pub modes: u32,
    pub samples: u64,
    pub controllable: u64,
    pub percent: f64,
    /// 95 % Wilson score interval of the percentage.
    pub wilson_low: f64,
    pub wilson_high: f64,
    pub seed: u64,
    pub positions: Positions,
    pub hull: Hull,
    /// Radii of the p particles in micrometres (they change speeds, not the verdicts).
    pub radii_um: Vec<f64>,
}

impl SweepRecord {
    pub fn new(spec: &SweepSpec, count: &SweepCount) -> SweepRecord {
        let (lo, hi) = crate::statistics::wilson_interval(count.controllable, count.samples, crate::statistics::Z_95);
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
            radii_um: crate::sampling::sweep_radii_um(spec.seed, count.particles as usize),
        }
    }
}

/// The parameters of a sweep as written into a shard's file, to refuse merging parts of
/// different sweeps. Lengths are kept as their exact decimal text.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SweepKey {
    pub particles: (u32, u32),
    pub modes: (u32, u32),
    pub samples: u64,
    pub seed: u64,
    pub positions: Positions,
    pub hull: Hull,
    pub spacing: String,
    pub height: String,
}

impl SweepKey {
    pub fn of(spec: &SweepSpec) -> SweepKey {
        SweepKey {
            particles: spec.particles,
            modes: spec.modes,
            samples: spec.samples,
            seed: spec.seed,
            positions: spec.positions,
            hull: spec.hull,
            spacing: spec.grid.spacing.to_string(),
            height: spec.grid.height.to_string(),
        }
    }
}

/// Part `shard.0` of `shard.1` of a sweep: the file `--shard K/M -o` writes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepPart {
    /// Marks the file as a gridmap sweep part.
    pub gridmap_sweep_part: u32,
    pub sweep: SweepKey,
    pub shard: (u64, u64),
    /// (particles, modes, samples, controllable) of this part.
    pub counts: Vec<(u32, u32, u64, u64)>,
}

/// Version of the part format.
pub const PART_FORMAT: u32 = 1;

impl SweepPart {
    pub fn new(spec: &SweepSpec, shard: (u64, u64), counts: &[SweepCount]) -> SweepPart {
        SweepPart {
            gridmap_sweep_part: PART_FORMAT,
            sweep: SweepKey::of(spec),
            shard,
            counts: counts
                .iter()
                .map(|c| (c.particles, c.modes, c.samples, c.controllable))
                .collect(),
        }
    }
}

/// Adds up the parts of one sweep: every part 1..=M exactly once, all of the same sweep.
/// The error says which part is wrong and why.
pub fn merge_parts(parts: &[(String, SweepPart)]) -> Result<(SweepKey, Vec<SweepCount>), String> {
    let (first_name, first) = parts.first().ok_or("no parts to merge")?;
    let m = first.shard.1;
    let mut seen = vec![false; m as usize];
    let mut total: Vec<SweepCount> = Vec::new();
    for (name, part) in parts {
        if part.gridmap_sweep_part != PART_FORMAT {
            return Err(format!(
                "{name}: part format {} is not {PART_FORMAT}",
                part.gridmap_sweep_part
            ));
        }
        if part.sweep != first.sweep {
            return Err(format!(
                "{name} is a part of a different sweep than {first_name} (parameters differ: {:?} vs {:?})",
                part.sweep, first.sweep
            ));
        }
        let (k, mk) = part.shard;
        if mk != m || k == 0 || k > m {
            return Err(format!(
                "{name}: part {k}/{mk} does not belong to a split into {m} parts"
            ));
        }
        if std::mem::replace(&mut seen[k as usize - 1], true) {
            return Err(format!("{name}: part {k}/{m} is given twice"));
        }
        let counts: Vec<SweepCount> = part
            .counts
            .iter()
            .map(|&(particles, modes, samples, controllable)| SweepCount {
                particles,
                modes,
                samples,
                controllable,
            })
            .collect();
        if total.is_empty() {
            total = counts;
        } else if total.len() != counts.len()
            || total
                .iter()
                .zip(&counts)
                .any(|(a, b)| (a.particles, a.modes) != (b.particles, b.modes))
        {
            return Err(format!(
                "{name}: its (particles, modes) cells differ from {first_name}'s"
            ));
        } else {
            for (a, b) in total.iter_mut().zip(&counts) {
                a.samples += b.samples;
                a.controllable += b.controllable;
            }
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!("part {}/{m} is missing", missing + 1));
    }
    Ok((first.sweep.clone(), total))
}
