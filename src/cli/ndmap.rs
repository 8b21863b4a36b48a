//! The main command for p > 2 particles: the full p-dimensional grid on the n-dimensional
//! test (`fullgrid`). Counts only, it visits one cell per symmetry orbit; with a picture or
//! a table, every cell.

use super::args::MapArgs;
use super::error::{AppError, usage};
use super::map::{MapOptions, print_map_summary};
use super::options::grid as grid_of;
use super::write_file;
use super::{Progress, human_bytes, memory_budget, open_backend, print_json, run_job, say, write_figure};
use gridmap::analysis::fullgrid::{NdVisit, cells_visited, progress_steps, run_full_grid_on};
use gridmap::analysis::map::{MapOutcome, MapSummary};
use gridmap::kernels::backend::BackendPolicy;
use gridmap::output::figure::thousands;
use gridmap::output::{csv, fraction_png};
use gridmap::physics::grid::Grid;

/// The most cells a p-dimensional run classifies: about ten minutes on two cores at the
/// ~10^6 small tests per second the CPU body manages.
pub const MAX_ND_VISITS: u64 = 500_000_000;

fn visit_of(args: &MapArgs) -> NdVisit {
    if args.output.is_some() || args.csv.is_some() {
        NdVisit::Cells {
            classes: args.csv.is_some(),
        }
    } else {
        NdVisit::Counts {
            fold: !args.no_fold && args.field.field.is_none(),
        }
    }
}

/// The p-dimensional grid of the main command, refused when too large to finish.
pub fn nd_grid(args: &MapArgs) -> Result<Grid, AppError> {
    let spacing = &args.grid.spacing.spacing;
    let dims = args.particles as usize;
    let grid = grid_of(&args.grid.spacing, &args.physics.channel, dims)?;
    let visit = visit_of(args);
    let size = match grid.cells() {
        Some(c) => thousands(c),
        None => format!("more than {}", thousands(u64::MAX)),
    };
    match cells_visited(&grid, visit) {
        Some(v) if v <= MAX_ND_VISITS => Ok(grid),
        visited => Err(usage(
            "--particles",
            args.particles,
            format!(
                "with --spacing {} the grid has {}^{dims} = {size} cells; a run would classify {}, more than the {} it may take; use a coarser spacing, fewer particles{}, or `gridmap sweep` to sample",
                spacing,
                grid.points,
                visited.map(thousands).unwrap_or_else(|| "too many".into()),
                thousands(MAX_ND_VISITS),
                if matches!(visit, NdVisit::Cells { .. }) {
                    ", drop -o/--csv to count only (folded)"
                } else {
                    ""
                },
            ),
        )),
    }
}

/// Memory of a p-dimensional run: one byte per cell for a table, per-(x1, x2) counts.
pub fn check_nd(grid: &Grid, args: &MapArgs) -> Result<(), AppError> {
    if args.raw {
        return Err(usage(
            "--raw",
            format!("with --particles {}", args.particles),
            "the bare one-pixel-per-cell map is for two particles; for p > 2 the picture shows shares",
        ));
    }
    let cells = grid.cells().unwrap_or(u64::MAX) as u128;
    // The CSV: a byte per cell in memory.
    let need = if args.csv.is_some() { cells } else { 0 } + 32 * (grid.points as u128).pow(2);
    let budget = memory_budget();
    if need > budget {
        return Err(usage(
            "--csv",
            args.csv.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
            format!(
                "a table of {} cells needs {} of memory, more than the {} this run may use",
                thousands(cells as u64),
                human_bytes(need),
                human_bytes(budget)
            ),
        ));
    }
    Ok(())
}

pub(crate) fn nd_map_command(args: &MapArgs, opts: &MapOptions, policy: &BackendPolicy) -> Result<(), AppError> {
    let visit = visit_of(args);
    let grid = &opts.grid;
    let work = cells_visited(grid, visit).unwrap_or(u64::MAX) as f64 * opts.modes.len() as f64 * 20.0;
    let backend = open_backend(policy, work)?;
    let (out, backend) = run_job(policy, backend, |b| {
        let bar = Progress::new(progress_steps(grid, visit), work, "gridmap", "planes");
        run_full_grid_on(b, grid, &opts.modes, &opts.field, visit, &|n| bar.tick(n))
    })?;
    let outcome = MapOutcome {
        counts: out.counts,
        classes: None,
        elapsed: out.elapsed,
    };
    let mut summary = MapSummary::new(
        grid,
        &opts.modes,
        &opts.physics,
        opts.hull,
        backend.info_nd(),
        visit.folds(grid),
        &outcome,
    );
    summary.field = opts.field.tabulated().map(|t| t.report(&opts.modes));
    if let (Some(path), Some(plane)) = (&args.output, &out.plane) {
        let labels = fraction_png::FractionLabels {
            modes: &super::map::modes_label(&opts.modes, &opts.field),
            hull: opts.hull,
            counts: out.counts,
        };
        write_figure(path, fraction_png::fraction_map(grid, plane, &labels))?;
    }
    if let (Some(path), Some(classes)) = (&args.csv, &out.classes) {
        write_file(path, |w| csv::write_cells(grid, classes, w))?;
    }
    if args.grid.json {
        return print_json(&summary);
    }
    print_map_summary(&summary, opts, args)?;
    if visit.folds(grid) {
        say!("  visited {} cells (one per symmetry orbit)", thousands(out.visited));
    }
    Ok(())
}
