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

use crate::class::{ClassCounts, Hull};
use crate::cpu::interior_nd::{Workspace, classify};
use crate::grid::Grid;
use crate::sampling::{Positions, continuous_point, continuous_vectors, gaussian_vectors, grid_point, grid_vectors};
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

/// Samples per parallel task.
const CHUNK: u64 = 32;

/// Per-worker buffers.
struct Scratch {
    ws: Workspace,
    vectors: Vec<f64>,
    k: Vec<u64>,
    x: Vec<f64>,
}

impl Scratch {
    fn new(dims: usize, n: usize) -> Scratch {
        Scratch {
            ws: Workspace::new(),
            vectors: vec![0.0; dims * n],
            k: vec![0; dims],
            x: vec![0.0; dims],
        }
    }

    /// Fills `vectors` with the mode vectors of modes 1..=n at sample `index`.
    fn load(&mut self, spec: &SweepSpec, dims: usize, n: usize, index: u64) {
        match spec.positions {
            Positions::Grid => {
                grid_point(spec.seed, dims, index, spec.grid.points, &mut self.k);
                grid_vectors(&spec.grid, &self.k, n, &mut self.vectors);
            }
            Positions::Continuous => {
                continuous_point(spec.seed, dims, index, &mut self.x);
                continuous_vectors(&self.x, n, &mut self.vectors);
            }
        }
    }
}

/// The smallest N in `lo..=hi` whose first N vectors count under `hull`, if any.
pub fn first_controllable(
    vectors: &[f64],
    dims: usize,
    lo: u32,
    hi: u32,
    hull: Hull,
    ws: &mut Workspace,
) -> Option<u32> {
    // No set of N <= p vectors has 0 in its hull with full rank (dimension bound).
    let lo = lo.max(dims as u32 + 1);
    let mut counts = |n: u32| hull.counts(classify(vectors, dims, n as usize, ws).class);
    if lo > hi || !counts(hi) {
        return None;
    }
    let (mut lo, mut hi) = (lo, hi);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if counts(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(hi)
}

/// Runs samples `range` of the sweep for every (p, N); `progress` hears of finished samples.
pub fn run_sweep(
    spec: &SweepSpec,
    range: (u64, u64),
    method: Method,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<SweepCount> {
    let (n_lo, n_hi) = spec.modes;
    let width = (n_hi - n_lo + 1) as usize;
    let mut out = Vec::new();
    for p in spec.particles.0..=spec.particles.1 {
        let dims = p as usize;
        let chunks: Vec<(u64, u64)> = (range.0..range.1)
            .step_by(CHUNK as usize)
            .map(|s| (s, (s + CHUNK).min(range.1)))
            .collect();
        let hist = chunks
            .par_iter()
            .map_init(
                || Scratch::new(dims, n_hi as usize),
                |scratch, &(s, e)| {
                    // controllable[j]: samples controllable with n_lo + j modes.
                    let mut controllable = vec![0u64; width];
                    for index in s..e {
                        scratch.load(spec, dims, n_hi as usize, index);
                        match method {
                            Method::Threshold => {
                                let first =
                                    first_controllable(&scratch.vectors, dims, n_lo, n_hi, spec.hull, &mut scratch.ws);
                                if let Some(n) = first {
                                    for c in &mut controllable[(n - n_lo) as usize..] {
                                        *c += 1;
                                    }
                                }
                            }
                            Method::Direct => {
                                for (j, c) in controllable.iter_mut().enumerate() {
                                    let n = n_lo as usize + j;
                                    let class = classify(&scratch.vectors, dims, n, &mut scratch.ws).class;
                                    *c += spec.hull.counts(class) as u64;
                                }
                            }
                        }
                    }
                    progress(e - s);
                    controllable
                },
            )
            .reduce(
                || vec![0u64; width],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(b) {
                        *x += y;
                    }
                    a
                },
            );
        out.extend(hist.into_iter().enumerate().map(|(j, controllable)| SweepCount {
            particles: p,
            modes: n_lo + j as u32,
            samples: range.1 - range.0,
            controllable,
        }));
    }
    out
}

/// Classes of `samples` sets of `n` i.i.d. Gaussian vectors in R^dims.
pub fn run_wendel(dims: usize, n: usize, samples: u64, seed: u64, progress: &(dyn Fn(u64) + Sync)) -> ClassCounts {
    let chunks: Vec<(u64, u64)> = (0..samples)
        .step_by(CHUNK as usize)
        .map(|s| (s, (s + CHUNK).min(samples)))
        .collect();
    chunks
        .par_iter()
        .map_init(
            || (Workspace::new(), vec![0.0; dims * n]),
            |(ws, vectors), &(s, e)| {
                let mut counts = ClassCounts::default();
                for index in s..e {
                    gaussian_vectors(seed, dims, n, index, vectors);
                    counts.add(classify(vectors, dims, n, ws).class);
                }
                progress(e - s);
                counts
            },
        )
        .reduce(ClassCounts::default, ClassCounts::merge)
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
