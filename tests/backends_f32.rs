//! The f32 kernels, which every GPU without SHADER_F64 runs (most laptop, AMD, Intel and
//! Apple GPUs, and GL llvmpipe), on every adapter here in turn: natively f32 on GL, forced on
//! Vulkan's lavapipe (`GRIDMAP_FORCE_F32=1`, read when a device opens). Held to the CPU's f64
//! body, and every disagreement must lie inside the f32 build's band:
//! - 2-D: degenerate verdicts agree cell for cell (the sine table is exact in f32 too); a cell
//!   whose class differs has a pair of mode vectors whose relative cross product is within
//!   `CROSS_REL_TOL_F32` (plus f32 rounding, `BAND_2D`) of collinear, where f32 cannot decide
//!   the side.
//! - n-D: at least 99.9 % of the classes agree, and a sample whose class differs has its CPU
//!   margin within the f32 `margin_tol`, or its CPU elimination's smallest pivot within
//!   `CONDITION_BAND` (a set that close to rank deficiency is beyond f32): on the paper's sweep (p = 2..10, N = 2..20,
//!   3,000 grid samples each, one LP per (p, N)), on Gaussian sets up to Wendel's p = 30,
//!   N = 64 (1,000 sets), and on every cell of the 3-D 20 um grid.
//!
//! The figures are printed (`--nocapture` not needed). Negative controls show each check can
//! fail.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;

use gridmap::analysis::map::{Visit, run_map};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, Hull};
use gridmap::kernels::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use gridmap::kernels::gpu::interior2d::CROSS_REL_TOL_F32;
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::{gaussian_vectors, grid_point};
use gridmap::physics::units::Length;

use common::say;

/// The 2-D band: the f32 tolerance, and the rounding of the f32 operands and products (a few
/// units of 6e-8 relative).
const BAND_2D: f64 = CROSS_REL_TOL_F32 as f64 + 1e-6;

/// The conditioning band of the n-D test in f32: a set whose smallest elimination pivot (unit
/// vectors, `smallest_pivot`) is at most this is close enough to rank deficiency that the f32
/// LP cannot be trusted on it (its condition is about 1e4 and more; the measured disagreements
/// on such sets are rank verdicts, or, rarely, wrong LP optima). 100 times the f32
/// `RANK_REL_TOL`, and the f32 build's first rank tolerance, which called all of them
/// degenerate.
const CONDITION_BAND: f64 = 1e-4;

/// One test body: the environment is set once, before any other thread of this binary reads
/// it, and each device opens once.
#[test]
fn f32_kernels_agree_with_the_cpu_within_their_band() {
    // SAFETY: this file's only test; no other thread of the process reads the environment yet.
    unsafe { std::env::set_var("GRIDMAP_FORCE_F32", "1") };
    for (label, gpu) in common::gpus() {
        assert_eq!(
            gpu.info().precision,
            "f32",
            "{label}: GRIDMAP_FORCE_F32 did not select f32"
        );
        two_particle_grid(&label, &gpu);
        let sets = [
            (2usize, 5usize, 2000usize),
            (3, 8, 2000),
            (5, 12, 2000),
            (10, 20, 2000),
            (6, 13, 2000),
        ];
        for (p, n, m) in sets {
            gaussian_sets(&label, &gpu, p, n, m, false);
        }
        gaussian_sets(&label, &gpu, 30, 64, 1000, true);
        paper_sweep(&label, &gpu);
        grid_3d(&label, &gpu);
    }
}

/// The smallest relative cross product `|a x b| / (|a.x b.y| + |a.y b.x|)` over the pairs of
/// the cell's mode vectors `(u_j(x1), u_j(x2))` (the measure `side` compares with its
/// tolerance), pairs with a zero vector left out.
fn min_relative_cross(axis: &AxisTable, i1: usize, i2: usize) -> f64 {
    let n = axis.n_modes;
    let v = |j: usize| (axis.values[i1 * n + j], axis.values[i2 * n + j]);
    let mut best = f64::INFINITY;
    for j in 0..n {
        for l in j + 1..n {
            let (a, b) = (v(j), v(l));
            let (p, q) = (a.0 * b.1, a.1 * b.0);
            if p.abs() + q.abs() > 0.0 {
                best = best.min((p - q).abs() / (p.abs() + q.abs()));
            }
        }
    }
    best
}

fn two_particle_grid(label: &str, gpu: &Backend) {
    let g = common::grid("5um");
    let p = g.points as usize;
    let (mut total, mut widest, mut tight_band_misses) = (0, 0.0f64, 0);
    for n in 1..=20 {
        let modes = ModeSet::first(n).unwrap();
        let axis = AxisTable::new(&g, &modes);
        let cpu = run_map(&Backend::Cpu, &g, &modes, Visit::Classes, &|_| {}).unwrap();
        let got = run_map(gpu, &g, &modes, Visit::Classes, &|_| {}).unwrap();
        let (a, b) = (cpu.classes.unwrap(), got.classes.unwrap());
        let degenerate = Class::Degenerate as u8;
        for (i, (&x, &y)) in a.iter().zip(&b).enumerate() {
            if x == degenerate || y == degenerate {
                assert_eq!(x, y, "{label}: N = {n}, cell {i}: a degenerate verdict differs in f32");
            } else if x != y {
                let r = min_relative_cross(&axis, i / p, i % p);
                assert!(
                    r <= BAND_2D,
                    "{label}: N = {n}, cell {i}: classes {x} (CPU) and {y} differ with every pair {r:e} from collinear, outside the band {BAND_2D:e}"
                );
                widest = widest.max(r);
                // Negative control of the band check: the f64 tolerance as the band.
                tight_band_misses += (r > gridmap::kernels::cpu::interior2d::CROSS_REL_TOL) as usize;
                total += 1;
            }
        }
    }
    say(&format!(
        "f32 2-D on {label}: {total} of 20 x 25,281 cell verdicts differ from the CPU's f64, each within the band {BAND_2D:e} (widest {widest:e})"
    ));
    assert_eq!(
        tight_band_misses, total,
        "{label}: the check would pass disagreements at the f64 band too"
    );
    // Negative control: a different mode count is seen as different.
    let m5 = run_map(gpu, &g, &ModeSet::first(5).unwrap(), Visit::Classes, &|_| {}).unwrap();
    let m6 = run_map(&Backend::Cpu, &g, &ModeSet::first(6).unwrap(), Visit::Classes, &|_| {}).unwrap();
    assert_ne!(m5.classes, m6.classes);
}

/// The smallest pivot that the CPU body's rank step (unit rows, partial pivoting, pivots at or
/// below 1e-10 skipped) accepts for `n` vectors in R^dims (`vectors[j * dims + i]`).
fn smallest_pivot(vectors: &[f64], dims: usize, n: usize) -> f64 {
    let mut e = Vec::with_capacity(n * dims);
    for row in vectors.chunks(dims).take(n) {
        let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
        e.extend(row.iter().map(|&x| if norm > 0.0 { x / norm } else { 0.0 }));
    }
    let (mut rank, mut smallest) = (0, f64::INFINITY);
    for c in 0..dims {
        let best_row = (rank..n).max_by(|&a, &b| e[a * dims + c].abs().total_cmp(&e[b * dims + c].abs()));
        let Some(best_row) = best_row.filter(|&r| e[r * dims + c].abs() > 1e-10) else {
            continue;
        };
        smallest = smallest.min(e[best_row * dims + c].abs());
        for k in c..dims {
            e.swap(best_row * dims + k, rank * dims + k);
        }
        for r in rank + 1..n {
            let f = e[r * dims + c] / e[rank * dims + c];
            for k in c..dims {
                e[r * dims + k] -= f * e[rank * dims + k];
            }
        }
        rank += 1;
        if rank == n {
            break;
        }
    }
    smallest
}

/// The classes and margins of `m` samples on `backend`.
fn classify(
    backend: &Backend,
    (dims, stride, n, m): (usize, usize, usize, usize),
    input: NdInput,
    data: &[f64],
    idx: &[u32],
) -> (Vec<u32>, Vec<f64>) {
    let task = NdTask::Classify { n: n as u32 };
    let params = InteriorNdParams::new(dims, stride, m, input, task, Hull::Strict);
    let (mut codes, mut margins) = (vec![0u32; 2 * m], vec![0.0; m]);
    backend
        .interior_nd(&params, data, idx, &mut codes, &mut margins)
        .unwrap();
    (codes, margins)
}

/// What a comparison found: samples compared, disagreeing, and disagreeing outside the band.
#[derive(Default, Debug)]
struct Tally {
    samples: usize,
    differ: usize,
    outside: Vec<String>,
}

impl Tally {
    /// Compares the classes of `m` samples; `vectors_of(s)` gives sample s's vectors.
    fn add(
        &mut self,
        gpu: &Backend,
        cpu: &(Vec<u32>, Vec<f64>),
        got: &(Vec<u32>, Vec<f64>),
        shape: (usize, usize),
        vectors_of: &dyn Fn(usize) -> Vec<f64>,
    ) {
        let (dims, n) = shape;
        let margin_band = gpu.margin_tol();
        let degenerate = Class::Degenerate as u32;
        self.samples += cpu.1.len();
        for s in 0..cpu.1.len() {
            let (x, y) = (cpu.0[2 * s], got.0[2 * s]);
            if x == y {
                continue;
            }
            self.differ += 1;
            // f32 missing an exact rank deficiency (the CPU's degenerate) is outside the band;
            // any other disagreement is inside where the CPU's margin is within the margin
            // band, or where the set is within `CONDITION_BAND` of rank deficiency.
            let inside = x != degenerate
                && (cpu.1[s].abs() <= margin_band || smallest_pivot(&vectors_of(s), dims, n) <= CONDITION_BAND);
            if !inside {
                self.outside.push(format!(
                    "p = {dims}, N = {n}, sample {s}: class {x} margin {:e} on the CPU, {y} margin {:e} here, smallest pivot {:e}",
                    cpu.1[s],
                    got.1[s],
                    smallest_pivot(&vectors_of(s), dims, n)
                ));
            }
        }
    }

    /// Asserts 99.9 % agreement and every disagreement in the band; prints the figures.
    fn check(&self, label: &str, what: &str, band: f64) {
        say(&format!(
            "f32 n-D on {label}: {what}: {} of {} classes differ from the CPU's f64 ({:.3} % agree), {} outside the band (margin {band:e}, or pivot {CONDITION_BAND:e})",
            self.differ,
            self.samples,
            100.0 * (1.0 - self.differ as f64 / self.samples as f64),
            self.outside.len(),
        ));
        assert!(
            self.outside.is_empty(),
            "{label}: {what}: outside the band: {:?}",
            &self.outside[..self.outside.len().min(20)]
        );
        assert!(
            self.differ * 1000 <= self.samples,
            "{label}: {what}: {} of {} classes differ",
            self.differ,
            self.samples
        );
    }
}

/// Gaussian sets: `m` sets of `n` vectors in R^p (Wendel's setting with `wendel`).
fn gaussian_sets(label: &str, gpu: &Backend, p: usize, n: usize, m: usize, wendel: bool) {
    let seed = if wendel { 1 } else { 3 };
    let mut v = vec![0.0; m * n * p];
    for s in 0..m {
        gaussian_vectors(seed, p, n, s as u64, &mut v[s * n * p..(s + 1) * n * p]);
    }
    let shape = (p, n, n, m);
    let (cpu, got) = (
        classify(&Backend::Cpu, shape, NdInput::Vectors, &v, &[]),
        classify(gpu, shape, NdInput::Vectors, &v, &[]),
    );
    let mut tally = Tally::default();
    tally.add(gpu, &cpu, &got, (p, n), &|s| v[s * n * p..(s + 1) * n * p].to_vec());
    let kinds = (0..4).filter(|&c| cpu.0.chunks(2).any(|x| x[0] == c)).count();
    assert!(kinds >= 2, "p = {p}, N = {n}: only one class to compare");
    let what = if wendel {
        format!("Wendel p = {p}, N = {n}, {m} sets")
    } else {
        format!("Gaussian p = {p}, N = {n}, {m} sets")
    };
    tally.check(label, &what, gpu.margin_tol());
    if wendel {
        // Negative control: the same sets with every first vector reversed are seen to differ
        // far outside the band.
        let mut flipped = v.clone();
        for s in 0..m {
            for i in 0..p {
                flipped[s * n * p + i] = -flipped[s * n * p + i];
            }
        }
        let wrong = classify(gpu, shape, NdInput::Vectors, &flipped, &[]);
        let mut control = Tally::default();
        control.add(gpu, &cpu, &wrong, (p, n), &|s| v[s * n * p..(s + 1) * n * p].to_vec());
        assert!(
            control.outside.len() > 10,
            "{label}: the band check misses reversed vectors: {control:?}"
        );
    }
}

/// The paper's sweep, one LP per (p, N): 3,000 grid samples for each p = 2..10, classified
/// with the first N = 2..20 modes, as `gridmap sweep --direct` does (seed 1).
fn paper_sweep(label: &str, gpu: &Backend) {
    let g = Grid::new(Length::from_um(5), Length::from_um(800), 2).unwrap();
    let axis = AxisTable::new(&g, &ModeSet::first(20).unwrap());
    let m = 3000;
    let mut tally = Tally::default();
    for p in 2..=10usize {
        let mut idx = vec![0u32; m * p];
        let mut k = vec![0u64; p];
        for s in 0..m {
            grid_point(1, p, s as u64, g.points, &mut k);
            for i in 0..p {
                idx[s * p + i] = k[i] as u32;
            }
        }
        for n in 2..=20usize {
            let shape = (p, 20, n, m);
            let cpu = classify(&Backend::Cpu, shape, NdInput::GridIndices, &axis.values, &idx);
            let got = classify(gpu, shape, NdInput::GridIndices, &axis.values, &idx);
            let vectors_of = |s: usize| -> Vec<f64> {
                (0..n)
                    .flat_map(|j| (0..p).map(move |i| (i, j)))
                    .map(|(i, j)| axis.values[(idx[s * p + i] as usize - 1) * 20 + j])
                    .collect()
            };
            tally.add(gpu, &cpu, &got, (p, n), &vectors_of);
        }
    }
    tally.check(
        label,
        "paper sweep p = 2..10, N = 2..20, 3,000 grid samples each",
        gpu.margin_tol(),
    );
}

/// Every cell of the 3-D 20 um grid (39^3), for N = 3, 5, 9.
fn grid_3d(label: &str, gpu: &Backend) {
    let g = Grid::new(Length::from_um(20), Length::from_um(800), 3).unwrap();
    let pts = g.points as u32;
    let idx: Vec<u32> = (0..pts * pts * pts)
        .flat_map(|c| [c / (pts * pts) + 1, c / pts % pts + 1, c % pts + 1])
        .collect();
    let m = idx.len() / 3;
    let mut tally = Tally::default();
    for n in [3usize, 5, 9] {
        let axis = AxisTable::new(&g, &ModeSet::first(n as u32).unwrap());
        let shape = (3, n, n, m);
        let cpu = classify(&Backend::Cpu, shape, NdInput::GridIndices, &axis.values, &idx);
        let got = classify(gpu, shape, NdInput::GridIndices, &axis.values, &idx);
        let vectors_of = |s: usize| -> Vec<f64> {
            (0..n)
                .flat_map(|j| (0..3).map(move |i| (i, j)))
                .map(|(i, j)| axis.values[(idx[s * 3 + i] as usize - 1) * n + j])
                .collect()
        };
        tally.add(gpu, &cpu, &got, (3, n), &vectors_of);
    }
    tally.check(label, "3-D 20 um grid, every cell, N = 3, 5, 9", gpu.margin_tol());
}
