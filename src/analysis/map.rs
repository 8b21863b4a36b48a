//! The analyses the tool runs, as a library: the two-particle map (`fig:grid`) and the
//! percentage as the mode count grows. The binary only parses, reports and writes.

use crate::field::{Field, FieldError};
use crate::kernels::backend::{Backend, BackendInfo};
use crate::kernels::class::{Class, ClassCounts, Hull};
use crate::kernels::gpu::error::GpuError;
use crate::physics::grid::{AxisTable, Grid};
use crate::physics::model::{ModeSet, ModeSetError, Physics};
use serde::Serialize;
use std::time::{Duration, Instant};

/// Bytes of host memory a run needs beyond a few megabytes: the axis table, plus one byte per
/// cell when classes are kept, plus an RGB pixel per cell for a raw map.
pub fn memory_needed(grid: &Grid, n_modes: usize, keep_classes: bool, raw_png: bool) -> u128 {
    let cells = grid.points as u128 * grid.points as u128;
    AxisTable::bytes(grid.points, n_modes) + if keep_classes { cells } else { 0 } + if raw_png { 3 * cells } else { 0 }
}

/// The result of one map.
pub struct MapOutcome {
    /// Cells per class.
    pub counts: ClassCounts,
    /// One class code per cell, `i1 * points + i2`, when asked for.
    pub classes: Option<Vec<u8>>,
    /// Wall time of the run.
    pub elapsed: Duration,
}

/// How a run visits the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Visit {
    /// Every cell, classes kept (for a picture or a table).
    Classes,
    /// Counts only; on a symmetric grid (`Grid::is_symmetric`) only the fundamental domain
    /// of its 8-fold symmetry when `fold` is set (exact: see `kernels::cpu::interior2d`).
    Counts {
        /// Visit only the fundamental domain where the grid is symmetric.
        fold: bool,
    },
}

impl Visit {
    /// Whether this visit folds on this grid.
    pub fn folds(self, grid: &Grid) -> bool {
        matches!(self, Visit::Counts { fold: true }) && grid.is_symmetric()
    }

    /// Rows the progress callback will be told about in all.
    pub fn progress_rows(self, grid: &Grid) -> u64 {
        Backend::dispatch_rows(grid.points as usize, self.folds(grid)) as u64
    }
}

/// Classifies every cell of the two-particle grid under the mode set.
pub fn run_map(
    backend: &Backend,
    grid: &Grid,
    modes: &ModeSet,
    visit: Visit,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapOutcome, RunError> {
    run_map_on(backend, grid, modes, &Field::Ideal, visit, progress)
}

/// `run_map` on a field: the ideal one, or a tabulated one (never folded: its values do not
/// have the grid's symmetries).
pub fn run_map_on(
    backend: &Backend,
    grid: &Grid,
    modes: &ModeSet,
    field: &Field,
    visit: Visit,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<MapOutcome, RunError> {
    let start = Instant::now();
    let axis = field.axis_table(grid, modes)?;
    let visit = match visit {
        Visit::Counts { fold } => Visit::Counts {
            fold: fold && axis.symmetric,
        },
        v => v,
    };
    let p = grid.points as usize;
    let (counts, classes) = match visit {
        Visit::Classes => {
            let mut classes = vec![0u8; p * p];
            (backend.interior2d(p, &axis, &mut classes, progress)?, Some(classes))
        }
        Visit::Counts { .. } => (backend.interior2d_counts(p, &axis, visit.folds(grid), progress)?, None),
    };
    Ok(MapOutcome {
        counts,
        classes,
        elapsed: start.elapsed(),
    })
}

/// Counts for modes `1..=n` for every `n` in `1..=to`, in one pass over the grid.
pub fn run_mode_counts(
    backend: &Backend,
    grid: &Grid,
    to: u32,
    fold: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<ClassCounts>, RunError> {
    run_mode_counts_on(backend, grid, &Field::Ideal, to, fold, progress)
}

/// `run_mode_counts` on a field (a tabulated one is never folded).
pub fn run_mode_counts_on(
    backend: &Backend,
    grid: &Grid,
    field: &Field,
    to: u32,
    fold: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<ClassCounts>, RunError> {
    let modes = ModeSet::first(to)?;
    let axis = field.axis_table(grid, &modes)?;
    let fold = fold && grid.is_symmetric() && axis.symmetric;
    Ok(backend.interior2d_prefixes(grid.points as usize, &axis, fold, progress))
}

/// Why an analysis did not run to its end: the GPU failed (the CPU path does not fail), or a
/// mode count is out of range.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The GPU failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A mode set out of range.
    #[error(transparent)]
    Modes(#[from] ModeSetError),
    /// The tabulated field does not cover the grid or lacks a mode.
    #[error(transparent)]
    Field(#[from] FieldError),
}

/// One particle of a map's summary: its radius, contrast and coefficients.
#[derive(Serialize)]
pub struct ParticleSummary {
    /// Radius, um.
    pub radius_um: f64,
    /// Acoustic contrast factor.
    pub contrast: f64,
    /// `A_{i,u}` of eq. (5) for each mode of the set, 1/s.
    pub coefficient_per_s: Vec<f64>,
}

/// The JSON summary of a map (keys fixed by the issue: modes, grid, points, the four class
/// counts, controllable, percent, hull, backend, elapsed_ms).
#[derive(Serialize)]
pub struct MapSummary {
    /// The modes of the set.
    pub modes: Vec<u32>,
    /// Points per axis, one entry per particle.
    pub grid: Vec<u64>,
    /// Grid spacing, um.
    pub spacing_um: f64,
    /// Height H, um.
    pub height_um: f64,
    /// Cells classified (the whole grid, folded or not).
    pub points: u64,
    /// The four counts and the percentages (flattened into the JSON).
    #[serde(flatten)]
    pub tally: Tally,
    /// The hull definition counted.
    pub hull: Hull,
    /// The backend that ran the map.
    pub backend: BackendInfo,
    /// Whether only the fundamental domain of the grid's symmetry was visited (8-fold for
    /// two particles, 2^p p! for p).
    pub symmetry_fold: bool,
    /// Wall time of the classification, ms.
    pub elapsed_ms: f64,
    /// Radius, contrast and coefficients of each particle.
    pub particles: Vec<ParticleSummary>,
    /// Viscosity of the medium, Pa s.
    pub viscosity_pa_s: f64,
    /// Energy density of each mode, J/m^3.
    pub energy_j_per_m3: Vec<f64>,
    /// The tabulated field the map ran on (absent for the ideal field).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<crate::field::FieldReport>,
}

impl MapSummary {
    /// The cells of one class.
    pub fn count(&self, class: Class) -> u64 {
        match class {
            Class::Interior => self.tally.interior,
            Class::Boundary => self.tally.boundary,
            Class::Outside => self.tally.outside,
            Class::Degenerate => self.tally.degenerate,
        }
    }

    /// The summary of `outcome`, a map of `modes` on `grid` (folded if `folded`).
    pub fn new(
        grid: &Grid,
        modes: &ModeSet,
        physics: &Physics,
        hull: Hull,
        backend: BackendInfo,
        folded: bool,
        outcome: &MapOutcome,
    ) -> MapSummary {
        let c = &outcome.counts;
        MapSummary {
            modes: modes.modes().to_vec(),
            grid: vec![grid.points; grid.dims],
            spacing_um: grid.spacing.micrometers(),
            height_um: grid.height.micrometers(),
            points: c.total(),
            tally: Tally::of(c, hull),
            hull,
            backend,
            symmetry_fold: folded,
            elapsed_ms: outcome.elapsed.as_secs_f64() * 1e3,
            particles: physics
                .particles
                .iter()
                .enumerate()
                .map(|(i, p)| ParticleSummary {
                    radius_um: p.radius.micrometers(),
                    contrast: p.contrast,
                    coefficient_per_s: (0..modes.len()).map(|j| physics.coefficient(i, j)).collect(),
                })
                .collect(),
            viscosity_pa_s: physics.viscosity,
            energy_j_per_m3: physics.energy.clone(),
            field: None,
        }
    }
}

/// A map's four counts, what counts under the hull, and the percentages under both hulls.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Tally {
    /// Cells with 0 in the interior of the hull of F(x) (eq. (13)).
    pub interior: u64,
    /// Cells with 0 on the hull's boundary.
    pub boundary: u64,
    /// Cells with 0 outside the hull.
    pub outside: u64,
    /// Cells whose vectors do not span the plane.
    pub degenerate: u64,
    /// Cells counted under `hull`.
    pub controllable: u64,
    /// `controllable` in % of the cells.
    pub percent: f64,
    /// The percentage under the other hull, for comparison.
    pub percent_strict: f64,
    /// The percentage under the closed hull.
    pub percent_closed: f64,
}

impl Tally {
    /// The tally of `c` under `hull`.
    pub fn of(c: &ClassCounts, hull: Hull) -> Tally {
        Tally {
            interior: c.get(Class::Interior),
            boundary: c.get(Class::Boundary),
            outside: c.get(Class::Outside),
            degenerate: c.get(Class::Degenerate),
            controllable: c.controllable(hull),
            percent: c.percent(hull),
            percent_strict: c.percent(Hull::Strict),
            percent_closed: c.percent(Hull::Closed),
        }
    }
}

/// One row of `gridmap modes`.
#[derive(Serialize)]
pub struct ModesRow {
    /// The mode count N (modes 1..=N).
    pub modes: u32,
    /// The four counts and the percentages (flattened into the JSON).
    #[serde(flatten)]
    pub tally: Tally,
}

/// The JSON summary of `gridmap modes`: one row per mode count N on one grid.
#[derive(Serialize)]
pub struct ModesSummary {
    /// Points per axis, one entry per particle.
    pub grid: Vec<u64>,
    /// Grid spacing, um.
    pub spacing_um: f64,
    /// Height H, um.
    pub height_um: f64,
    /// Cells per map.
    pub points: u64,
    /// The hull definition counted.
    pub hull: Hull,
    /// The percentage asked for.
    pub target_percent: f64,
    /// The smallest N whose percentage under `hull` reaches the target, if any in range.
    pub first_reaching_target: Option<u32>,
    /// One row per N in range.
    pub rows: Vec<ModesRow>,
    /// The backend that ran the maps.
    pub backend: BackendInfo,
    /// Wall time of all the maps, ms.
    pub elapsed_ms: f64,
    /// The tabulated field the table ran on (absent for the ideal field).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<crate::field::FieldReport>,
}

impl ModesSummary {
    /// The table of `counts` (index N - 1) from N = `from`, with the first N reaching `target`.
    pub fn new(
        grid: &Grid,
        from: u32,
        counts: &[ClassCounts],
        hull: Hull,
        target: f64,
        backend: BackendInfo,
        elapsed: Duration,
    ) -> ModesSummary {
        let rows: Vec<ModesRow> = counts
            .iter()
            .enumerate()
            .skip(from as usize - 1)
            .map(|(j, c)| ModesRow {
                modes: j as u32 + 1,
                tally: Tally::of(c, hull),
            })
            .collect();
        ModesSummary {
            grid: vec![grid.points; 2],
            spacing_um: grid.spacing.micrometers(),
            height_um: grid.height.micrometers(),
            points: counts.first().map(|c| c.total()).unwrap_or(0),
            hull,
            target_percent: target,
            first_reaching_target: rows.iter().find(|r| r.tally.percent >= target).map(|r| r.modes),
            rows,
            backend,
            elapsed_ms: elapsed.as_secs_f64() * 1e3,
            field: None,
        }
    }
}
