//! The main command (the map of the paper's fig:grid, or for p > 2 the full p-dimensional
//! grid in `ndmap`) and `gridmap modes` (the percentage for every mode count).

use super::args::{MapArgs, ModesArgs};
use super::error::{AppError, failed, usage};
use super::options::{Contrast, first_modes, grid};
use super::{Progress, check_outputs, human_bytes, memory_budget, ndmap, open_backend, print_json, run_job, say};
use super::{write_figure, write_file};
use crate::cli::preflight::OutputPlan;
use gridmap::analysis::map::{
    MapOutcome, MapSummary, ModesSummary, Visit, memory_needed, run_map_on, run_mode_counts_on,
};
use gridmap::field::Field;
use gridmap::kernels::backend::{Backend, BackendPolicy};
use gridmap::kernels::class::{Class, Hull};
use gridmap::output::csv::cells_csv_bytes;
use gridmap::output::figure::thousands;
use gridmap::output::{csv, map_png};
use gridmap::physics::grid::Grid;
use gridmap::physics::model::{ModeSet, Physics};
use std::time::Instant;

/// The largest grid accepted even for counts only: 10^11 cells, about a quarter of an hour at
/// 10^8 cells/s; beyond it a run would take hours.
pub const MAX_CELLS: u64 = 100_000_000_000;

/// Everything the map command needs, validated.
pub(crate) struct MapOptions {
    pub(crate) grid: Grid,
    pub(crate) modes: ModeSet,
    pub(crate) physics: Physics,
    pub(crate) hull: Hull,
    pub(crate) field: Field,
}

impl TryFrom<&MapArgs> for MapOptions {
    type Error = AppError;

    fn try_from(args: &MapArgs) -> Result<MapOptions, AppError> {
        let dims = args.particles as usize;
        let grid = if dims == 2 {
            two_particle_grid(args)?
        } else {
            ndmap::nd_grid(args)?
        };
        let modes = match &args.mode_set {
            Some(set) => set.clone(),
            None => first_modes("--modes", args.modes)?,
        };
        let physics = args.physics.physics(dims, modes.len(), Contrast::AnySign)?;
        let field = args.field.field_for(Some(&physics), &grid, &modes)?;
        let mut plan = OutputPlan::new();
        plan.figure_opt("--output", args.output.as_deref()).output_opt(
            "--csv",
            args.csv.as_deref(),
            Some(cells_csv_bytes(&grid)),
        );
        check_outputs(&plan)?;
        let keep = args.output.is_some() || args.csv.is_some();
        if dims == 2 {
            check_memory(&grid, modes.len(), keep, args.raw)?;
        } else {
            ndmap::check_nd(&grid, args)?;
        }
        Ok(MapOptions {
            grid,
            modes,
            physics,
            hull: args.grid.hull,
            field,
        })
    }
}

/// The two-particle grid, refused past `MAX_CELLS`.
fn two_particle_grid(args: &MapArgs) -> Result<Grid, AppError> {
    let g = grid(&args.grid.spacing, &args.physics.channel, 2)?;
    check_cells(&g, &args.grid.spacing.spacing)
}

fn check_cells(grid: &Grid, spacing: &super::args::LengthArg) -> Result<Grid, AppError> {
    match grid.cells() {
        Some(c) if c <= MAX_CELLS => Ok(grid.clone()),
        _ => Err(usage(
            "--spacing",
            spacing,
            format!(
                "gives a {} x {} grid ({} cells), more than the {} cells a run may take (hours of work); use a coarser spacing",
                grid.points,
                grid.points,
                grid.cells().map(thousands).unwrap_or_else(|| "more than 2^64".into()),
                thousands(MAX_CELLS)
            ),
        )),
    }
}

fn check_memory(grid: &Grid, n_modes: usize, keep: bool, raw: bool) -> Result<(), AppError> {
    let need = memory_needed(grid, n_modes, keep, raw);
    let budget = memory_budget();
    if need > budget {
        let hint = if keep {
            "use a coarser --spacing, or drop -o/--csv to count only"
        } else {
            "use a coarser --spacing"
        };
        return Err(AppError::Usage(format!(
            "--spacing {}: a {} x {} grid would need {} of memory, more than the {} this run may use; {hint}",
            grid.spacing,
            grid.points,
            grid.points,
            human_bytes(need),
            human_bytes(budget)
        )));
    }
    Ok(())
}

pub(crate) fn map_command(args: &MapArgs, policy: &BackendPolicy) -> Result<(), AppError> {
    let opts = MapOptions::try_from(args)?;
    if args.particles > 2 {
        return ndmap::nd_map_command(args, &opts, policy);
    }
    let keep = args.output.is_some() || args.csv.is_some();
    let (summary, outcome) = two_particle_map(&opts, args.no_fold, keep, policy)?;
    let classes = outcome.classes.as_deref().unwrap_or(&[]);
    if let Some(path) = &args.output {
        if args.raw {
            let img = map_png::raw_map(&opts.grid, classes, opts.hull);
            write_file(path, |w| gridmap::output::figure::write_png(&img, w))?;
        } else {
            let labels = map_png::MapLabels {
                modes: &modes_label(&opts.modes, &opts.field),
                hull: opts.hull,
                counts: outcome.counts,
            };
            write_figure(path, map_png::figure_map(&opts.grid, classes, &labels))?;
        }
    }
    if let Some(path) = &args.csv {
        write_file(path, |w| csv::write_cells(&opts.grid, classes, w))?;
    }
    if args.grid.json {
        return print_json(&summary);
    }
    print_map_summary(&summary, &opts, args)
}

/// The two-particle map of `opts` and its summary (what `--json` prints): every class kept
/// when `keep` (a picture or a table), else counts only, folded unless `no_fold` or the field
/// is tabulated. `gridmap serve` computes its maps here too.
pub(crate) fn two_particle_map(
    opts: &MapOptions,
    no_fold: bool,
    keep: bool,
    policy: &BackendPolicy,
) -> Result<(MapSummary, MapOutcome), AppError> {
    let visit = if keep {
        Visit::Classes
    } else {
        Visit::Counts {
            fold: !no_fold && opts.field.is_ideal(),
        }
    };
    let p = opts.grid.points;
    let work = (p * p) as f64 * opts.modes.len() as f64 / if visit.folds(&opts.grid) { 8.0 } else { 1.0 };
    let backend = open_backend(policy, work)?;
    let (outcome, backend) = run_job(policy, backend, |b| {
        let bar = Progress::new(visit.progress_rows(&opts.grid), work, "gridmap", "grid rows");
        run_map_on(b, &opts.grid, &opts.modes, &opts.field, visit, &|rows| bar.tick(rows))
    })?;
    let mut summary = MapSummary::new(
        &opts.grid,
        &opts.modes,
        &opts.physics,
        opts.hull,
        backend.info(),
        visit.folds(&opts.grid),
        &outcome,
    );
    summary.field = opts.field.tabulated().map(|t| t.report(&opts.modes));
    Ok((summary, outcome))
}

/// The modes as a figure names them: `1-5`, or `1-5 of chip.csv` on a tabulated field.
pub(crate) fn modes_label(modes: &ModeSet, field: &Field) -> String {
    match field.tabulated() {
        None => modes.describe(),
        Some(t) => {
            let name = std::path::Path::new(&t.source)
                .file_name()
                .map_or(t.source.clone(), |n| n.to_string_lossy().into_owned());
            format!("{} of {name}", modes.describe())
        }
    }
}

pub(crate) fn print_map_summary(s: &MapSummary, opts: &MapOptions, args: &MapArgs) -> Result<(), AppError> {
    let g = &opts.grid;
    say!(
        "gridmap: modes {} on a {} grid (spacing {}, height {}), {} hull",
        modes_label(&opts.modes, &opts.field),
        if g.dims == 2 {
            format!("{} x {}", g.points, g.points)
        } else {
            format!("{}^{} ({} particles)", g.points, g.dims, g.dims)
        },
        g.spacing,
        g.height,
        s.hull.name()
    );
    for class in Class::ALL {
        let n = s.count(class);
        say!(
            "  {:<11} {:>12}  {:>5.1} %",
            class.name(),
            thousands(n),
            100.0 * n as f64 / s.points.max(1) as f64
        );
    }
    say!(
        "  locally controllable ({}): {} of {} = {:.2} %   (strict {:.2} %, closed {:.2} %)",
        s.hull.name(),
        thousands(s.tally.controllable),
        thousands(s.points),
        s.tally.percent,
        s.tally.percent_strict,
        s.tally.percent_closed
    );
    let fold = match (s.symmetry_fold, g.dims) {
        (false, _) => String::new(),
        (true, 2) => ", 8-fold symmetry".to_string(),
        (true, p) => format!(", {}-fold symmetry", (1..=p as u64).product::<u64>() << p),
    };
    let on = match (&s.backend.adapter, s.backend.threads) {
        (Some(a), _) => format!(
            "{a}, {}, {}",
            s.backend.wgpu_backend.as_deref().unwrap_or("?"),
            s.backend.precision
        ),
        (None, Some(t)) => format!("{t} threads"),
        (None, None) => String::new(),
    };
    say!("  backend {} ({on}{fold}), {:.1} ms", s.backend.kind, s.elapsed_ms);
    for path in [&args.output, &args.csv].into_iter().flatten() {
        say!("  wrote {}", path.display());
    }
    Ok(())
}

pub(crate) fn modes_command(args: &ModesArgs) -> Result<(), AppError> {
    let summary = modes_summary(args)?;
    if args.space.grid.json {
        return print_json(&summary);
    }
    print_modes(&summary, &summary_grid(args)?, args)
}

fn summary_grid(args: &ModesArgs) -> Result<Grid, AppError> {
    grid(&args.space.grid.spacing, &args.space.channel, 2)
}

/// The table of `gridmap modes` (what `--json` prints); `gridmap serve` computes it here too.
pub(crate) fn modes_summary(args: &ModesArgs) -> Result<ModesSummary, AppError> {
    if args.from > args.to {
        return Err(usage("--from", args.from, format!("is larger than --to {}", args.to)));
    }
    // The per-N counts have no GPU kernel: they run on the CPU (the command line refuses the
    // backend flags before this).
    let grid = check_cells(&summary_grid(args)?, &args.space.grid.spacing.spacing)?;
    check_memory(&grid, args.to as usize, false, false)?;
    let all = first_modes("--to", args.to)?;
    let field = args.space.field.field_for(None, &grid, &all)?;
    let backend = Backend::Cpu;
    let start = Instant::now();
    let p = grid.points;
    let visit = Visit::Counts {
        fold: !args.no_fold && field.is_ideal(),
    };
    let work = (p * p) as f64 * args.to as f64 / if visit.folds(&grid) { 8.0 } else { 1.0 };
    let counts = {
        let bar = Progress::new(visit.progress_rows(&grid), work, "gridmap modes", "grid rows");
        let fold = !args.no_fold && field.is_ideal();
        run_mode_counts_on(&backend, &grid, &field, args.to, fold, &|rows| bar.tick(rows)).map_err(failed)?
    };
    let hull = args.space.grid.hull;
    let mut summary = ModesSummary::new(
        &grid,
        args.from,
        &counts,
        hull,
        args.target,
        backend.info(),
        start.elapsed(),
    );
    summary.field = field.tabulated().map(|t| t.report(&all));
    Ok(summary)
}

fn print_modes(summary: &ModesSummary, grid: &Grid, args: &ModesArgs) -> Result<(), AppError> {
    let hull = args.space.grid.hull;
    say!(
        "gridmap modes: {} x {} grid (spacing {}, height {}), modes 1..N",
        grid.points,
        grid.points,
        grid.spacing,
        grid.height
    );
    say!(
        "{:>4} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "N",
        "interior",
        "boundary",
        "outside",
        "degenerate",
        "strict %",
        "closed %"
    );
    for r in &summary.rows {
        say!(
            "{:>4} {:>10} {:>10} {:>10} {:>10} {:>9.2} {:>9.2}",
            r.modes,
            r.tally.interior,
            r.tally.boundary,
            r.tally.outside,
            r.tally.degenerate,
            r.tally.percent_strict,
            r.tally.percent_closed
        );
    }
    match summary.first_reaching_target {
        Some(n) => say!(
            "smallest N reaching {} % ({} hull): {n} (of N = {}..{})",
            args.target,
            hull.name(),
            args.from,
            args.to
        ),
        None => say!(
            "no N in {}..{} reaches {} % ({} hull)",
            args.from,
            args.to,
            args.target,
            hull.name()
        ),
    }
    say!(
        "backend {} ({} threads), {:.1} ms",
        summary.backend.kind,
        summary.backend.threads.unwrap_or(1),
        summary.elapsed_ms
    );
    Ok(())
}
