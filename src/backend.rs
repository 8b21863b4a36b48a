//! Where the kernels run. Everything above this module (analysis, outputs) is written once;
//! a `Backend` picks the body that executes a dispatch.

use crate::class::ClassCounts;
use crate::cpu::interior2d::{interior2d, interior2d_prefixes, Interior2dParams};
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
            Backend::Cpu => BackendInfo { kind: "cpu", threads: rayon::current_num_threads() },
        }
    }

    /// Runs `interior2d` over the whole `points x points` grid. With `classes`, fills it
    /// (`points * points` bytes, index `i1 * points + i2`). `progress` is told the rows done.
    pub fn interior2d(
        &self,
        points: usize,
        axis: &AxisTable,
        classes: Option<&mut [u8]>,
        progress: &(dyn Fn(u64) + Sync),
    ) -> ClassCounts {
        let n = axis.n_modes;
        let dispatch = |row_offset: usize, rows: usize, out: Option<&mut [u8]>| {
            let params = Interior2dParams {
                points: points as u32,
                n_modes: n as u32,
                row_offset: row_offset as u32,
                rows: rows as u32,
            };
            let counts = interior2d(&params, &axis.values, out);
            progress(rows as u64);
            counts
        };
        match self {
            Backend::Cpu => match classes {
                Some(out) => out
                    .par_chunks_mut(ROWS_PER_DISPATCH * points)
                    .enumerate()
                    .map(|(c, chunk)| dispatch(c * ROWS_PER_DISPATCH, chunk.len() / points, Some(chunk)))
                    .reduce(ClassCounts::default, ClassCounts::merge),
                None => (0..points.div_ceil(ROWS_PER_DISPATCH))
                    .into_par_iter()
                    .map(|c| {
                        let start = c * ROWS_PER_DISPATCH;
                        dispatch(start, ROWS_PER_DISPATCH.min(points - start), None)
                    })
                    .reduce(ClassCounts::default, ClassCounts::merge),
            },
        }
    }

    /// Runs the prefix variant of `interior2d`: counts for modes `u_1..u_j`, every `j`.
    pub fn interior2d_prefixes(&self, points: usize, axis: &AxisTable, progress: &(dyn Fn(u64) + Sync)) -> Vec<ClassCounts> {
        let n = axis.n_modes;
        match self {
            Backend::Cpu => (0..points.div_ceil(ROWS_PER_DISPATCH))
                .into_par_iter()
                .map(|c| {
                    let start = c * ROWS_PER_DISPATCH;
                    let rows = ROWS_PER_DISPATCH.min(points - start);
                    let params = Interior2dParams {
                        points: points as u32,
                        n_modes: n as u32,
                        row_offset: start as u32,
                        rows: rows as u32,
                    };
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
}
