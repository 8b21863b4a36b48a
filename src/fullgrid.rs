//! The full p-dimensional grid (`gridmap --particles P`, P >= 3): every cell of
//! `]0, H[^p` classified by the n-dimensional test.
//!
//! Counting only, on a grid that `x -> 1 - x` maps onto itself, the run visits one cell per
//! orbit of the grid's symmetry group: reflecting any coordinate (flips the sign of one
//! coordinate of every mode vector, exactly, by the sine table's antisymmetry) and permuting
//! the particles (permutes the coordinates) leave the verdict unchanged (DESIGN.md section 2,
//! invariance). That is the group of order 2^p p!, so a 4-particle grid needs ~1/384 of the
//! work. Each visited cell carries the size of its orbit as its weight.

use crate::class::{Class, ClassCounts};
use crate::cpu::interior_nd::{Workspace, classify};
use crate::grid::{AxisTable, Grid};
use crate::model::ModeSet;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// How a run visits the p-dimensional grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NdVisit {
    /// Counts only, one cell per symmetry orbit when `fold` and the grid is symmetric.
    Counts { fold: bool },
    /// Every cell; per-(x1, x2) counts over the other coordinates (for the picture), and the
    /// class of every cell when `classes` is set (for a table).
    Cells { classes: bool },
}

impl NdVisit {
    pub fn folds(self, grid: &Grid) -> bool {
        matches!(self, NdVisit::Counts { fold: true }) && grid.is_symmetric()
    }
}

/// The result of one p-dimensional run.
pub struct NdOutcome {
    pub counts: ClassCounts,
    /// Counts over the other coordinates at each (k1, k2), index `(k1 - 1) * points + k2 - 1`.
    pub plane: Option<Vec<ClassCounts>>,
    /// Class code of every cell, index `sum_i (k_i - 1) points^(p - 1 - i)`.
    pub classes: Option<Vec<u8>>,
    /// Cells classified (fewer than the grid's cells when folded).
    pub visited: u64,
    pub elapsed: Duration,
}

/// Orbits of the folded visit, or `None` past `u64`: multisets of size p from
/// `ceil(points / 2)` values.
pub fn orbit_count(points: u64, dims: usize) -> Option<u64> {
    let h = points.div_ceil(2);
    // C(h + p - 1, p)
    let mut c: u128 = 1;
    for i in 0..dims as u128 {
        c = c.checked_mul(h as u128 + i)? / (i + 1);
    }
    u64::try_from(c).ok()
}

/// Cells a run of this kind classifies.
pub fn cells_visited(grid: &Grid, visit: NdVisit) -> Option<u64> {
    if visit.folds(grid) {
        orbit_count(grid.points, grid.dims)
    } else {
        grid.cells()
    }
}

/// Per-worker buffers.
struct Scratch {
    ws: Workspace,
    vectors: Vec<f64>,
    k: Vec<u64>,
}

impl Scratch {
    fn new(dims: usize, n: usize) -> Scratch {
        Scratch {
            ws: Workspace::new(),
            vectors: vec![0.0; dims * n],
            k: vec![1; dims],
        }
    }

    /// Class of the cell at `self.k`.
    fn classify(&mut self, axis: &AxisTable) -> Class {
        let dims = self.k.len();
        for (i, &ki) in self.k.iter().enumerate() {
            for (j, &value) in axis.row(ki).iter().enumerate() {
                self.vectors[j * dims + i] = value;
            }
        }
        classify(&self.vectors, dims, axis.n_modes, &mut self.ws).class
    }
}

/// Steps `k[from..]` to the next tuple in `lo..=hi` per coordinate (odometer, last fastest).
/// With `sorted`, only non-decreasing tuples, each coordinate at least the one before.
fn advance(k: &mut [u64], from: usize, lo: u64, hi: u64, sorted: bool) -> bool {
    let mut i = k.len();
    while i > from {
        i -= 1;
        if k[i] < hi {
            k[i] += 1;
            for j in i + 1..k.len() {
                k[j] = if sorted { k[i] } else { lo };
            }
            return true;
        }
    }
    false
}

/// Size of the orbit of the sorted canonical tuple `r` (values in `1..=ceil(points/2)`):
/// the distinct orderings times 2 for every coordinate whose mirror is another point.
fn orbit_weight(r: &[u64], points: u64) -> u64 {
    let p = r.len() as u64;
    let mut w: u64 = (1..=p).product();
    let mut run = 1u64;
    for i in 1..=r.len() {
        if i < r.len() && r[i] == r[i - 1] {
            run += 1;
        } else {
            w /= (1..=run).product::<u64>();
            run = 1;
        }
    }
    for &ri in r {
        if 2 * ri != points + 1 {
            w *= 2;
        }
    }
    w
}

/// Classifies the p-dimensional grid under the mode set.
pub fn run_full_grid(grid: &Grid, modes: &ModeSet, visit: NdVisit, progress: &(dyn Fn(u64) + Sync)) -> NdOutcome {
    let start = Instant::now();
    let dims = grid.dims;
    assert!(dims >= 2, "the p-dimensional grid needs p >= 2");
    let axis = AxisTable::new(grid, modes);
    let points = grid.points;
    let n = modes.len();
    let fold = visit.folds(grid);
    let hi = if fold { points.div_ceil(2) } else { points };
    // One task per (k1, k2); the rest of the coordinates inside it.
    let tasks: Vec<(u64, u64)> = (1..=hi)
        .flat_map(|a| ((if fold { a } else { 1 })..=hi).map(move |b| (a, b)))
        .collect();
    let keep_classes = matches!(visit, NdVisit::Cells { classes: true });
    let per_task = if fold { 0 } else { points.pow(dims as u32 - 2) as usize };
    let results: Vec<(ClassCounts, Vec<u8>, u64)> = tasks
        .par_iter()
        .map_init(
            || Scratch::new(dims, n),
            |s, &(a, b)| {
                let mut counts = ClassCounts::default();
                let mut classes = Vec::with_capacity(if keep_classes { per_task } else { 0 });
                let mut visited = 0u64;
                s.k[0] = a;
                s.k[1] = b;
                for i in 2..dims {
                    s.k[i] = if fold { b } else { 1 };
                }
                loop {
                    let class = s.classify(&axis);
                    visited += 1;
                    if fold {
                        counts.add_weighted(class, orbit_weight(&s.k, points));
                    } else {
                        counts.add(class);
                    }
                    if keep_classes {
                        classes.push(class as u8);
                    }
                    if !advance(&mut s.k, 2, 1, hi, fold) {
                        break;
                    }
                }
                progress(1);
                (counts, classes, visited)
            },
        )
        .collect();
    let mut counts = ClassCounts::default();
    let mut visited = 0;
    for (c, _, v) in &results {
        counts = counts.merge(*c);
        visited += v;
    }
    let (plane, classes) = match visit {
        NdVisit::Counts { .. } => (None, None),
        NdVisit::Cells { classes } => {
            let plane = results.iter().map(|r| r.0).collect();
            let all = classes.then(|| results.into_iter().flat_map(|r| r.1).collect());
            (Some(plane), all)
        }
    };
    NdOutcome {
        counts,
        plane,
        classes,
        visited,
        elapsed: start.elapsed(),
    }
}

/// Tasks `run_full_grid` reports to `progress` in all.
pub fn progress_steps(grid: &Grid, visit: NdVisit) -> u64 {
    let hi = if visit.folds(grid) {
        grid.points.div_ceil(2)
    } else {
        grid.points
    };
    if visit.folds(grid) { hi * (hi + 1) / 2 } else { hi * hi }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_weights_add_up_to_the_grid() {
        for (points, dims) in [(7u64, 3usize), (8, 3), (5, 4), (6, 2)] {
            let h = points.div_ceil(2);
            let mut r = vec![1u64; dims];
            let mut total = 0;
            let mut orbits = 0;
            loop {
                total += orbit_weight(&r, points);
                orbits += 1;
                if !advance(&mut r, 0, 1, h, true) {
                    break;
                }
            }
            assert_eq!(total, points.pow(dims as u32), "points {points} dims {dims}");
            assert_eq!(Some(orbits), orbit_count(points, dims));
        }
    }
}
