//! Where the kernels run. Everything above this module (analysis, outputs) is written once;
//! a `Backend` picks the body that executes a dispatch.

use crate::class::ClassCounts;
use crate::cpu::interior2d::{Interior2dParams, interior2d, interior2d_counts, interior2d_prefixes};
use crate::grid::AxisTable;
use rayon::prelude::*;
use serde::Serialize;

/// The execution engine of the kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The CPU bodies in `src/cpu/`, parallel over grid rows with rayon.
    Cpu,
}

/// What ran the analysis, for the JSON summary.
#[derive(Clone, Debug, Serialize)]
pub struct BackendInfo {
    pub kind: &'static str,
    pub threads: usize,
}

/// Rows per dispatch: enough work per task to amortise scheduling, small enough to balance
/// the load on two cores and to report progress often.
const ROWS_PER_DISPATCH: usize = 8;

impl Backend {
    pub fn info(&self) -> BackendInfo {
        match self {
            Backend::Cpu => BackendInfo {
                kind: "cpu",
                threads: rayon::current_num_threads(),
            },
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
    ) -> ClassCounts {
        match self {
            Backend::Cpu => classes
                .par_chunks_mut(ROWS_PER_DISPATCH * points)
                .enumerate()
                .map(|(c, chunk)| {
                    let params = Self::params(points, axis, c * ROWS_PER_DISPATCH, chunk.len() / points, false);
                    let counts = interior2d(&params, &axis.values, Some(chunk));
                    progress(params.rows as u64);
                    counts
                })
                .reduce(ClassCounts::default, ClassCounts::merge),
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
    ) -> ClassCounts {
        match self {
            Backend::Cpu => Self::dispatches(points, fold)
                .into_par_iter()
                .map(|(start, rows)| {
                    let params = Self::params(points, axis, start, rows, fold);
                    let counts = interior2d_counts(&params, &axis.values);
                    progress(rows as u64);
                    counts
                })
                .reduce(ClassCounts::default, ClassCounts::merge),
        }
    }

    /// The prefix variant of `interior2d`: counts for modes `u_1..u_j`, every `j`.
    pub fn interior2d_prefixes(
        &self,
        points: usize,
        axis: &AxisTable,
        fold: bool,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Vec<ClassCounts> {
        let n = axis.n_modes;
        match self {
            Backend::Cpu => Self::dispatches(points, fold)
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
                ),
        }
    }

    fn params(points: usize, axis: &AxisTable, row_offset: usize, rows: usize, fold: bool) -> Interior2dParams {
        Interior2dParams {
            points: points as u32,
            n_modes: axis.n_modes as u32,
            row_offset: row_offset as u32,
            rows: rows as u32,
            folded: fold as u32,
            _pad: [0; 3],
        }
    }

    /// Rows the dispatches of a counts-only run cover.
    pub fn dispatch_rows(points: usize, fold: bool) -> usize {
        if fold { points.div_ceil(2) } else { points }
    }

    /// `(row_offset, rows)` of every dispatch: all rows, or the first half when folded.
    fn dispatches(points: usize, fold: bool) -> Vec<(usize, usize)> {
        let rows = Self::dispatch_rows(points, fold);
        (0..rows)
            .step_by(ROWS_PER_DISPATCH)
            .map(|s| (s, ROWS_PER_DISPATCH.min(rows - s)))
            .collect()
    }
}
