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
pub fn run_sweep(spec: &SweepSpec, range: (u64, u64), method: Method, progress: &(dyn Fn(u64) + Sync)) -> Vec<SweepCount> {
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
                                let first = first_controllable(
                                    &scratch.vectors,
                                    dims,
                                    n_lo,
                                    n_hi,
                                    spec.hull,
                                    &mut scratch.ws,
                                );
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
