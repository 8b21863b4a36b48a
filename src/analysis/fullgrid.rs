//! The full p-dimensional grid (`gridmap --particles P`, P >= 3): every cell of
//! `]0, H[^p` classified by the n-dimensional test.
//!
//! Counting only, on a grid that `x -> 1 - x` maps onto itself, the run visits one cell per
//! orbit of the grid's symmetry group: reflecting any coordinate (flips the sign of one
//! coordinate of every mode vector, exactly, by the sine table's antisymmetry) and permuting
//! the particles (permutes the coordinates) leave the verdict unchanged (DESIGN.md section 2,
//! invariance). That is the group of order 2^p p!, so a 4-particle grid needs ~1/384 of the
//! work. Each visited cell carries the size of its orbit as its weight.
//!
//! The host enumerates the cells in batches of grid indices; a `Backend` runs the kernel
//! `interior_nd` on them (gathering the vectors from the exact axis table).

use crate::field::Field;
use crate::kernels::backend::Backend;
use crate::kernels::class::{Class, ClassCounts, Hull};
use crate::kernels::cpu::interior_nd::{InteriorNdParams, NdInput, NdTask};
use crate::physics::grid::Grid;
use crate::physics::model::ModeSet;
use std::time::{Duration, Instant};

/// How a run visits the p-dimensional grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NdVisit {
    /// Counts only, one cell per symmetry orbit when `fold` and the grid is symmetric.
    Counts {
        /// Fold by the grid's symmetry.
        fold: bool,
    },
    /// Every cell; per-(x1, x2) counts over the other coordinates (for the picture), and the
    /// class of every cell when `classes` is set (for a table).
    Cells {
        /// Keep the class of every cell.
        classes: bool,
    },
}

impl NdVisit {
    /// Whether this visit folds on this grid.
    pub fn folds(self, grid: &Grid) -> bool {
        matches!(self, NdVisit::Counts { fold: true }) && grid.is_symmetric()
    }
}

/// The result of one p-dimensional run.
pub struct NdOutcome {
    /// Cells per class, over the whole grid (a folded visit's orbits weighted).
    pub counts: ClassCounts,
    /// Counts over the other coordinates at each (k1, k2), index `(k1 - 1) * points + k2 - 1`.
    pub plane: Option<Vec<ClassCounts>>,
    /// Class code of every cell, index `sum_i (k_i - 1) points^(p - 1 - i)`.
    pub classes: Option<Vec<u8>>,
    /// Cells classified (fewer than the grid's cells when folded).
    pub visited: u64,
    /// Wall time of the run.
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

/// Cells per kernel dispatch.
const BATCH_CELLS: usize = 1 << 16;

/// Classifies the p-dimensional grid under the mode set, on `backend`.
pub fn run_full_grid(
    backend: &Backend,
    grid: &Grid,
    modes: &ModeSet,
    visit: NdVisit,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<NdOutcome, crate::analysis::map::RunError> {
    run_full_grid_on(backend, grid, modes, &Field::Ideal, visit, progress)
}

/// `run_full_grid` on a field (a tabulated one is never folded).
pub fn run_full_grid_on(
    backend: &Backend,
    grid: &Grid,
    modes: &ModeSet,
    field: &Field,
    visit: NdVisit,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<NdOutcome, crate::analysis::map::RunError> {
    let start = Instant::now();
    let dims = grid.dims;
    assert!(dims >= 2, "the p-dimensional grid needs p >= 2");
    let axis = field.axis_table(grid, modes)?;
    let points = grid.points;
    let n = modes.len();
    let fold = visit.folds(grid) && axis.symmetric;
    let hi = if fold { points.div_ceil(2) } else { points };
    let keep_plane = matches!(visit, NdVisit::Cells { .. });
    let keep_classes = matches!(visit, NdVisit::Cells { classes: true });
    let mut counts = ClassCounts::default();
    let mut plane = vec![ClassCounts::default(); if keep_plane { (points * points) as usize } else { 0 }];
    let mut classes = Vec::new();
    let mut visited = 0u64;
    // One batch: the cells' grid indices, their orbit weights and their (k1, k2) pixel.
    let mut indices: Vec<u32> = Vec::with_capacity(BATCH_CELLS * dims);
    let mut weights: Vec<u64> = Vec::with_capacity(BATCH_CELLS);
    let mut pixels: Vec<u32> = Vec::with_capacity(BATCH_CELLS);
    let mut codes = vec![0u32; 2 * BATCH_CELLS];
    let mut margins = vec![0.0; BATCH_CELLS];
    let mut flush = |indices: &mut Vec<u32>,
                     weights: &mut Vec<u64>,
                     pixels: &mut Vec<u32>|
     -> Result<(), crate::kernels::gpu::error::GpuError> {
        let m = weights.len();
        if m == 0 {
            return Ok(());
        }
        let task = NdTask::Classify { n: n as u32 };
        let params = InteriorNdParams::new(dims, n, m, NdInput::GridIndices, task, Hull::Strict);
        backend.interior_nd(&params, &axis.values, indices, &mut codes, &mut margins)?;
        for c in 0..m {
            let class = Class::from_code(codes[2 * c] as u8);
            counts.add_weighted(class, weights[c]);
            if keep_plane {
                plane[pixels[c] as usize].add(class);
            }
            if keep_classes {
                classes.push(class as u8);
            }
        }
        visited += m as u64;
        indices.clear();
        weights.clear();
        pixels.clear();
        Ok(())
    };
    let mut k = vec![1u64; dims];
    for a in 1..=hi {
        for b in (if fold { a } else { 1 })..=hi {
            k[0] = a;
            k[1] = b;
            for ki in k.iter_mut().skip(2) {
                *ki = if fold { b } else { 1 };
            }
            loop {
                indices.extend(k.iter().map(|&x| x as u32));
                weights.push(if fold { orbit_weight(&k, points) } else { 1 });
                pixels.push(((a - 1) * points + (b - 1)) as u32);
                if weights.len() == BATCH_CELLS {
                    flush(&mut indices, &mut weights, &mut pixels)?;
                }
                if !advance(&mut k, 2, 1, hi, fold) {
                    break;
                }
            }
            progress(1);
        }
    }
    flush(&mut indices, &mut weights, &mut pixels)?;
    Ok(NdOutcome {
        counts,
        plane: keep_plane.then_some(plane),
        classes: keep_classes.then_some(classes),
        visited,
        elapsed: start.elapsed(),
    })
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
