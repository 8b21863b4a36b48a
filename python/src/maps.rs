//! `gridmap.map`, `gridmap.modes_table` and `gridmap.sweep`: the calls of the command line's
//! map, `modes` and `sweep` commands (`src/cli/map.rs`, `src/cli/sweep.rs`), results as numpy
//! arrays and dicts.

use crate::edge::{
    Device, Len, Lens, Modes, Numbers, Progress, Range, bad, choice, field_error, grid, report, runtime_error,
    value_error,
};
use crate::field::{PyField, field_of};
use gridmap::analysis::map::{MapSummary, ModesSummary, RunError, Visit, run_map_on, run_mode_counts_on};
use gridmap::analysis::sweep::{Method, SweepRecord, SweepSpec, run_sweep_on};
use gridmap::kernels::backend::{Backend, BackendChoice, BackendPolicy};
use gridmap::kernels::class::{Class, Hull};
use gridmap::kernels::gpu::interior_nd::NdLayout;
use gridmap::physics::model::{MAX_MODE, ModeSet};
use gridmap::physics::sampling::Positions;
use numpy::ndarray::Array2;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Instant;

/// The most particles a sweep takes (the command line's `MAX_PARTICLES`).
const MAX_PARTICLES: u32 = 256;

/// The backend of `backend=` and `adapter=` for a job of `work` cell-modes, and the note
/// saying which and why.
pub fn open_backend(
    backend: &str,
    adapter: Option<String>,
    work: f64,
) -> PyResult<(BackendPolicy, Backend, Option<String>)> {
    let policy = BackendPolicy {
        choice: choice::<BackendChoice>("backend", backend)?,
        adapter,
        nd_layout: NdLayout::Auto,
    };
    let (b, note) = policy.open(work).map_err(runtime_error)?;
    Ok((policy, b, note))
}

fn run_error(field: &gridmap::field::Field, e: RunError) -> PyErr {
    match e {
        RunError::Gpu(g) => runtime_error(g),
        RunError::Modes(m) => value_error(m),
        RunError::Field(f) => field_error(field, f),
    }
}

/// The result of `gridmap.map`.
#[pyclass(module = "gridmap._gridmap", name = "MapResult", frozen)]
pub struct MapResult {
    /// One class code per cell, `classes[i1, i2]` for particle 1 at `x_um[i1]` and particle 2
    /// at `x_um[i2]`: 0 interior, 1 boundary, 2 outside, 3 degenerate (`CLASS_NAMES`); `None`
    /// when the map ran with `classes=False`.
    #[pyo3(get)]
    classes: Option<Py<PyArray2<u8>>>,
    /// The cells of each class: interior, boundary, outside, degenerate.
    #[pyo3(get)]
    counts: Py<PyDict>,
    /// Locally controllable cells under `hull`, in %.
    #[pyo3(get)]
    percent: f64,
    #[pyo3(get)]
    percent_strict: f64,
    #[pyo3(get)]
    percent_closed: f64,
    #[pyo3(get)]
    controllable: u64,
    #[pyo3(get)]
    hull: String,
    /// Grid point positions along each axis, um.
    #[pyo3(get)]
    x_um: Py<PyArray1<f64>>,
    /// The command line's `--json` report of the same map.
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// Which backend ran and why (`None` where it was named and opened).
    #[pyo3(get)]
    note: Option<String>,
    #[pyo3(get)]
    elapsed_ms: f64,
}

#[pymethods]
impl MapResult {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "MapResult(counts={}, percent={:.2}, hull={:?})",
            self.counts.bind(py).repr().map(|r| r.to_string()).unwrap_or_default(),
            self.percent,
            self.hull
        )
    }
}

fn counts_dict<'py>(py: Python<'py>, get: impl Fn(Class) -> u64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for c in Class::ALL {
        d.set_item(c.name(), get(c))?;
    }
    Ok(d)
}

/// The two-particle map of the paper's fig:grid.
#[pyfunction]
#[pyo3(signature = (modes=Modes::First(5), spacing=Len::Um(5.0), height=Len::Um(800.0), radii=None, hull="strict", field=None, backend="auto", adapter=None, classes=true, fold=true, contrast=None, energy=None, viscosity=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn map(
    py: Python<'_>,
    modes: Modes,
    spacing: Len,
    height: Len,
    radii: Option<Lens>,
    hull: &str,
    field: Option<PyRef<'_, PyField>>,
    backend: &str,
    adapter: Option<String>,
    classes: bool,
    fold: bool,
    contrast: Option<Numbers>,
    energy: Option<Numbers>,
    viscosity: Option<crate::edge::Viscosity>,
    progress: Option<Py<PyAny>>,
) -> PyResult<MapResult> {
    let hull = choice::<Hull>("hull", hull)?;
    let g = grid(&spacing, &height, 2)?;
    let modes = modes.set()?;
    let physics = Device::new(radii, contrast, energy, viscosity).physics(g.height, 2, modes.len())?;
    let field = field_of(field.as_deref());
    field.check_grid(&g, &modes).map_err(|e| field_error(&field, e))?;
    if g.cells().is_none_or(|c| c > 100_000_000_000) {
        return Err(bad(
            "spacing",
            g.spacing,
            "gives more than the 10^11 cells a run may take (hours of work); use a coarser spacing",
        ));
    }
    let visit = if classes {
        Visit::Classes
    } else {
        Visit::Counts {
            fold: fold && field.is_ideal(),
        }
    };
    let p = g.points;
    let work = (p * p) as f64 * modes.len() as f64 / if visit.folds(&g) { 8.0 } else { 1.0 };
    let (policy, b, note) = open_backend(backend, adapter, work)?;
    let bar = Progress::new(progress, visit.progress_rows(&g));
    let out = py.detach(|| policy.run(b, |b| run_map_on(b, &g, &modes, &field, visit, &|rows| bar.tick(rows))));
    let (outcome, b, note2) = out.map_err(|e| run_error(&field, e))?;
    bar.finish();
    let mut summary = MapSummary::new(&g, &modes, &physics, hull, b.info(), visit.folds(&g), &outcome);
    summary.field = field.tabulated().map(|t| t.report(&modes));
    let n = p as usize;
    let classes = outcome
        .classes
        .map(|c| Array2::from_shape_vec((n, n), c).map(|a| a.into_pyarray(py).unbind()))
        .transpose()
        .map_err(runtime_error)?;
    let x: Vec<f64> = (1..=p).map(|k| g.position_um(k)).collect();
    Ok(MapResult {
        classes,
        counts: counts_dict(py, |c| summary.count(c))?.unbind(),
        percent: summary.tally.percent,
        percent_strict: summary.tally.percent_strict,
        percent_closed: summary.tally.percent_closed,
        controllable: summary.tally.controllable,
        hull: hull.name().to_string(),
        x_um: PyArray1::from_vec(py, x).unbind(),
        elapsed_ms: summary.elapsed_ms,
        summary: report(py, &summary)?,
        note: note2.or(note),
    })
}

/// The percentage against the mode count: one row per N in `start..=to` (the command line's
/// `gridmap modes --json` rows), on the CPU.
#[pyfunction]
#[pyo3(signature = (to=20, start=1, spacing=Len::Um(5.0), height=Len::Um(800.0), hull="strict", target=80.0, field=None, fold=true, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn modes_table(
    py: Python<'_>,
    to: u32,
    start: u32,
    spacing: Len,
    height: Len,
    hull: &str,
    target: f64,
    field: Option<PyRef<'_, PyField>>,
    fold: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    if start > to || start == 0 {
        return Err(bad("start", start, format!("must lie in 1..to ({to})")));
    }
    let hull = choice::<Hull>("hull", hull)?;
    let g = grid(&spacing, &height, 2)?;
    let all = ModeSet::first(to).map_err(|e| bad("to", to, e))?;
    let field = field_of(field.as_deref());
    field.check_grid(&g, &all).map_err(|e| field_error(&field, e))?;
    let fold = fold && field.is_ideal();
    let visit = Visit::Counts { fold };
    let bar = Progress::new(progress, visit.progress_rows(&g));
    let t0 = Instant::now();
    let counts = py
        .detach(|| run_mode_counts_on(&Backend::Cpu, &g, &field, to, fold, &|rows| bar.tick(rows)))
        .map_err(|e| run_error(&field, e))?;
    bar.finish();
    let mut summary = ModesSummary::new(&g, start, &counts, hull, target, Backend::Cpu.info(), t0.elapsed());
    summary.field = field.tabulated().map(|t| t.report(&all));
    let rows = report(py, &summary.rows)?;
    Ok(rows)
}

/// The sampled sweep over particle and mode counts (the command line's `gridmap sweep`).
#[pyfunction]
#[pyo3(signature = (particles=Range::Pair((2, 10)), modes=Range::Pair((2, 20)), samples=3000, positions="continuous", seed=1, hull="strict", spacing=Len::Um(5.0), height=Len::Um(800.0), field=None, backend="auto", adapter=None, direct=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    particles: Range,
    modes: Range,
    samples: u64,
    positions: &str,
    seed: u64,
    hull: &str,
    spacing: Len,
    height: Len,
    field: Option<PyRef<'_, PyField>>,
    backend: &str,
    adapter: Option<String>,
    direct: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Vec<Py<PyAny>>> {
    if samples == 0 {
        return Err(bad("samples", samples, "needs at least one sample"));
    }
    let spec = SweepSpec {
        particles: particles.bounds("particles", 1, MAX_PARTICLES)?,
        modes: modes.bounds("modes", 1, MAX_MODE)?,
        samples,
        seed,
        positions: choice::<Positions>("positions", positions)?,
        hull: choice::<Hull>("hull", hull)?,
        grid: grid(&spacing, &height, 2)?,
    };
    let field = field_of(field.as_deref());
    let top = ModeSet::first(spec.modes.1).map_err(|e| bad("modes", spec.modes.1, e))?;
    match spec.positions {
        Positions::Grid => field.check_grid(&spec.grid, &top),
        Positions::Continuous => field.check_channel(spec.grid.height.micrometers(), spec.modes.1),
    }
    .map_err(|e| field_error(&field, e))?;
    let ps = (spec.particles.1 - spec.particles.0 + 1) as u64;
    let ns = (spec.modes.1 - spec.modes.0 + 1) as f64;
    // The command line's estimate of the work, in cell-mode units.
    let lps = if direct { ns } else { ns.log2().ceil() + 1.0 };
    let mean_p = (spec.particles.0 + spec.particles.1) as f64 / 2.0;
    let work = (samples * ps) as f64 * lps * mean_p * spec.modes.1 as f64;
    let method = if direct { Method::Direct } else { Method::Threshold };
    let (policy, b, _note) = open_backend(backend, adapter, work)?;
    let bar = Progress::new(progress, samples * ps);
    let (counts, _, _) = py
        .detach(|| {
            policy.run(b, |b| {
                run_sweep_on(b, &spec, &field, (0, samples), method, &|n| bar.tick(n))
            })
        })
        .map_err(|e| run_error(&field, e))?;
    bar.finish();
    counts.iter().map(|c| report(py, &SweepRecord::new(&spec, c))).collect()
}
