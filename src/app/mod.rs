//! The command line: options are parsed into typed structs (`args`), validated in one place
//! (`Options::from_args` and friends) before any work, then the analysis runs and the
//! outputs are written atomically. Usage errors exit 2, other failures 1, each as one line.

pub mod args;
pub mod bench;
pub mod global;
pub mod ndmap;
pub mod reproduce;
pub mod sweep;

use crate::analysis::{MapSummary, ModesSummary, Visit, memory_needed, run_map, run_mode_counts};
use crate::backend::{Backend, GpuBackend};
use crate::class::{Class, Hull};
use crate::grid::Grid;
use crate::model::{ModeSet, Particle, Physics};
use crate::output::atomic::{check_writable, write_atomic};
use crate::output::figure::{thousands, write_png};
use crate::output::{csv, map_png};
use args::{AdaptersArgs, BackendChoice, Cli, Command, GridArgs, MapArgs, ModesArgs, number_list};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// A failure, with the exit code it calls for.
#[derive(Debug)]
pub enum AppError {
    /// Bad input: exit 2.
    Usage(String),
    /// The work failed: exit 1.
    Failed(String),
}

impl AppError {
    pub fn code(&self) -> i32 {
        match self {
            AppError::Usage(_) => 2,
            AppError::Failed(_) => 1,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            AppError::Usage(m) | AppError::Failed(m) => m,
        }
    }
}

pub(crate) fn usage(flag: &str, value: impl std::fmt::Display, why: impl std::fmt::Display) -> AppError {
    AppError::Usage(format!("{flag} {value}: {why}"))
}

/// Parses the command line. The map's options belong to the map command alone: given with a
/// subcommand they are refused (the global --backend and --adapter go anywhere).
fn parse() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let mut cmd = Cli::command();
    let matches = cmd.try_get_matches_from_mut(std::env::args_os())?;
    if let Some((sub, _)) = matches.subcommand() {
        for id in matches.ids() {
            let id = id.as_str();
            if !matches!(id, "backend" | "adapter" | "nd_layout")
                && matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
            {
                let flag = id.replace('_', "-");
                return Err(cmd.error(
                    clap::error::ErrorKind::ArgumentConflict,
                    format!("--{flag} belongs to the map command; put the options of '{sub}' after it"),
                ));
            }
        }
    }
    Cli::from_arg_matches(&matches)
}

/// Entry point of the binary: returns the process exit code.
pub fn main() -> i32 {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return 0;
            }
            // clap's message, on one line: its first line names the flag and the value.
            let text = e.render().to_string();
            let mut line = text.lines().next().unwrap_or("error: bad arguments").to_string();
            if let Some(values) = text.lines().map(str::trim).find(|l| l.starts_with("[possible values")) {
                line = format!("{line} {values}");
            }
            eprintln!("{line}");
            return 2;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {}", e.message());
            e.code()
        }
    }
}

pub fn run(cli: Cli) -> Result<(), AppError> {
    let choice = BackendRequest {
        choice: cli.backend,
        adapter: cli.adapter.clone(),
        nd_layout: cli.nd_layout,
    };
    match cli.command {
        None => map_command(&cli.map, &choice),
        Some(Command::Modes(args)) => modes_command(&args, &choice),
        Some(Command::Bench(args)) => bench::bench_command(&args, &choice),
        Some(Command::Adapters(args)) => adapters_command(&args),
        Some(Command::Sweep(args)) => sweep::sweep_command(&args, &choice),
        Some(Command::Merge(args)) => sweep::merge_command(&args),
        Some(Command::Wendel(args)) => sweep::wendel_command(&args, &choice),
        Some(Command::Reproduce(args)) => reproduce::reproduce_command(&args, &choice),
        Some(Command::Trajectory(args)) => global::trajectory_command(&args),
        Some(Command::Graph(args)) => global::graph_command(&args),
        Some(Command::Potential(args)) => global::potential_command(&args),
        Some(Command::Hull(args)) => global::hull_command(&args),
        Some(Command::Authority(args)) => global::authority_command(&args),
    }
}

/// The global `--backend`, `--adapter` and `--nd-layout` options.
pub struct BackendRequest {
    pub choice: BackendChoice,
    pub adapter: Option<String>,
    pub nd_layout: crate::gpu::interior_nd::NdLayout,
}

/// Below this many cell-modes, `auto` does not open a GPU: the work is done on the CPU
/// sooner than a device opens (about a tenth of a second of CPU work).
const AUTO_GPU_MIN_WORK: f64 = 2e7;

pub(crate) fn note(text: &str) {
    eprintln!("note: {text}");
}

impl BackendRequest {
    /// The backend to run a job of `work` cell-modes on.
    pub(crate) fn open(&self, work: f64) -> Result<Backend, AppError> {
        let adapter = self.adapter.as_deref();
        match self.choice {
            BackendChoice::Cpu => Ok(Backend::Cpu),
            BackendChoice::Gpu => GpuBackend::open(adapter, true)
                .map(|g| Backend::Gpu(Arc::new(g.with_nd_layout(self.nd_layout))))
                .map_err(|why| AppError::Failed(format!("--backend gpu: {why}"))),
            BackendChoice::Auto => {
                if adapter.is_none() && work < AUTO_GPU_MIN_WORK {
                    note("backend cpu (auto: a job this small finishes on the CPU before a GPU device opens)");
                    return Ok(Backend::Cpu);
                }
                match GpuBackend::open(adapter, adapter.is_some()) {
                    Ok(g) => {
                        let (precision, _) = g.ctx.precision();
                        note(&format!(
                            "backend gpu: {} ({}, {precision})",
                            g.ctx.adapter.name, g.ctx.adapter.device_type
                        ));
                        Ok(Backend::Gpu(Arc::new(g.with_nd_layout(self.nd_layout))))
                    }
                    Err(why) => {
                        note(&format!("backend cpu (auto: {why})"));
                        Ok(Backend::Cpu)
                    }
                }
            }
        }
    }

    /// Runs `job` on `backend`; under `auto` a GPU failure reruns it on the CPU path.
    pub(crate) fn run<T>(
        &self,
        backend: Backend,
        job: impl Fn(&Backend) -> Result<T, String>,
    ) -> Result<(T, Backend), AppError> {
        match job(&backend) {
            Ok(v) => Ok((v, backend)),
            Err(why) if self.choice == BackendChoice::Auto && matches!(backend, Backend::Gpu(_)) => {
                note(&format!("the GPU run failed ({why}); finishing on the CPU path"));
                let cpu = Backend::Cpu;
                let v = job(&cpu).map_err(AppError::Failed)?;
                Ok((v, cpu))
            }
            Err(why) => Err(AppError::Failed(why)),
        }
    }
}

fn adapters_command(args: &AdaptersArgs) -> Result<(), AppError> {
    let adapters = crate::gpu::list_adapters();
    if args.json {
        println!("{}", serde_json::to_string(&adapters).expect("adapters serialise"));
        return Ok(());
    }
    if adapters.is_empty() {
        println!("no GPU adapter found (Vulkan); gridmap runs on the CPU path");
        return Ok(());
    }
    for a in &adapters {
        println!("{} [{}, {}] driver: {}", a.name, a.backend, a.device_type, a.driver);
        println!(
            "    f64: {}, max storage binding {} MB, max buffer {} MB, workgroups/dim {}, invocations/workgroup {}",
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
    Ok(())
}

/// The largest grid accepted even for counts only: 10^11 cells, about a quarter of an hour at
/// 10^8 cells/s; beyond it a run would take hours.
pub const MAX_CELLS: u64 = 100_000_000_000;

fn grid_from(args: &GridArgs) -> Result<Grid, AppError> {
    if !args.height.is_positive() {
        return Err(usage("--height", args.height, "the channel height must be positive"));
    }
    if !args.spacing.is_positive() {
        return Err(usage("--spacing", args.spacing, "the grid spacing must be positive"));
    }
    let grid = Grid::new(args.spacing, args.height, 2).map_err(|why| usage("--spacing", args.spacing, why))?;
    match grid.cells() {
        Some(c) if c <= MAX_CELLS => Ok(grid),
        _ => Err(usage(
            "--spacing",
            args.spacing,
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

/// Memory this machine can give a run: half of what the kernel reports available.
pub fn memory_budget() -> u128 {
    let avail_kb = std::fs::read_to_string("/proc/meminfo").ok().and_then(|m| {
        m.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u128>().ok())
    });
    avail_kb.map(|kb| kb * 1024 / 2).unwrap_or(4 << 30)
}

pub(crate) fn human_bytes(b: u128) -> String {
    let units = ["B", "KB", "MB", "GB", "TB", "PB"];
    let mut v = b as f64;
    let mut i = 0;
    while v >= 1000.0 && i + 1 < units.len() {
        v /= 1000.0;
        i += 1;
    }
    format!("{v:.1} {}", units[i])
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

pub(crate) fn check_output(flag: &str, path: &Option<PathBuf>) -> Result<(), AppError> {
    if let Some(p) = path {
        check_writable(p).map_err(|why| usage(flag, p.display(), why))?;
    }
    Ok(())
}

/// A progress bar on stderr for long work (hidden when stderr is not a terminal).
pub(crate) fn progress_bar(rows: u64, work: f64, what: &str) -> Option<ProgressBar> {
    // About a second of work on two cores.
    if work < 2e8 {
        return None;
    }
    let bar = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% {elapsed} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(what.to_string());
    Some(bar)
}

/// Everything the map command needs, validated.
pub(crate) struct MapOptions {
    pub(crate) grid: Grid,
    pub(crate) modes: ModeSet,
    pub(crate) physics: Physics,
    pub(crate) hull: Hull,
}

/// The device of eq. (4) from the physics options, validated: one radius per particle,
/// contrast factors (one or one per particle, nonzero), mode energies (one or one per mode,
/// positive).
fn physics_from(
    radii: &[crate::units::Length],
    contrast: &str,
    energy: &str,
    viscosity: f64,
    height: crate::units::Length,
    particles: usize,
    n_modes: usize,
) -> Result<Physics, AppError> {
    let list = |v: &[crate::units::Length]| v.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(",");
    if radii.len() != particles {
        return Err(usage(
            "--radii",
            list(radii),
            format!("needs one radius per particle ({particles}), got {}", radii.len()),
        ));
    }
    if let Some(bad) = radii.iter().find(|r| !r.is_positive()) {
        return Err(usage(
            "--radii",
            list(radii),
            format!("radii must be positive, got {bad}"),
        ));
    }
    let contrast_factors = number_list(contrast, particles, "particle", |v| {
        if v == 0.0 {
            Err("a contrast factor of 0 means the particle does not move; give a nonzero value".into())
        } else {
            Ok(())
        }
    })
    .map_err(|why| usage("--contrast", contrast, why))?;
    let energies = number_list(energy, n_modes, "mode", |v| {
        if v > 0.0 {
            Ok(())
        } else {
            Err(format!("acoustic energy densities must be positive, got {v}"))
        }
    })
    .map_err(|why| usage("--energy", energy, why))?;
    Ok(Physics {
        height,
        viscosity,
        particles: radii
            .iter()
            .zip(&contrast_factors)
            .map(|(&radius, &contrast)| Particle { radius, contrast })
            .collect(),
        energy: energies,
    })
}

/// The default radii of `particles` particles: 1 um and 2 um, then 1.5 um.
fn default_radii(particles: usize) -> Vec<crate::units::Length> {
    (0..particles)
        .map(|i| match i {
            0 => crate::units::Length::from_um(1),
            1 => crate::units::Length::from_um(2),
            _ => crate::units::Length::parse("1.5um").expect("a valid length"),
        })
        .collect()
}

fn map_options(args: &MapArgs) -> Result<MapOptions, AppError> {
    let grid = if args.particles == 2 {
        grid_from(&args.grid)?
    } else {
        ndmap::nd_grid(args)?
    };
    let modes = match &args.mode_set {
        Some(set) => set.clone(),
        None => ModeSet::first(args.modes).map_err(|why| usage("--modes", args.modes, why))?,
    };
    let dims = args.particles as usize;
    let radii = match &args.radii {
        Some(list) => list.0.clone(),
        None => default_radii(dims),
    };
    let physics = physics_from(
        &radii,
        &args.contrast,
        &args.energy,
        args.viscosity,
        args.grid.height,
        dims,
        modes.len(),
    )?;
    check_output("--output", &args.output)?;
    check_output("--csv", &args.csv)?;
    let keep = args.output.is_some() || args.csv.is_some();
    if args.particles == 2 {
        check_memory(&grid, modes.len(), keep, args.raw)?;
    } else {
        ndmap::check_nd(&grid, args)?;
    }
    Ok(MapOptions {
        grid,
        modes,
        physics,
        hull: args.grid.hull,
    })
}

pub(crate) fn write_file(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), AppError> {
    write_atomic(path, fill).map_err(|e| AppError::Failed(format!("writing '{}' failed: {e}", path.display())))
}

fn map_command(args: &MapArgs, request: &BackendRequest) -> Result<(), AppError> {
    let opts = map_options(args)?;
    if args.particles > 2 {
        return ndmap::nd_map_command(args, &opts, request);
    }
    let keep = args.output.is_some() || args.csv.is_some();
    let visit = if keep {
        Visit::Classes
    } else {
        Visit::Counts { fold: !args.no_fold }
    };
    let p = opts.grid.points;
    let work = (p * p) as f64 * opts.modes.len() as f64 / if visit.folds(&opts.grid) { 8.0 } else { 1.0 };
    let backend = request.open(work)?;
    let (outcome, backend) = request.run(backend, |b| {
        let bar = progress_bar(visit.progress_rows(&opts.grid), work, "classifying");
        let tick = |rows: u64| {
            if let Some(b) = &bar {
                b.inc(rows)
            }
        };
        let out = run_map(b, &opts.grid, &opts.modes, visit, &tick);
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        out
    })?;
    let summary = MapSummary::new(
        &opts.grid,
        &opts.modes,
        &opts.physics,
        opts.hull,
        backend.info(),
        visit.folds(&opts.grid),
        &outcome,
    );
    let classes = outcome.classes.as_deref().unwrap_or(&[]);
    if let Some(path) = &args.output {
        let img = if args.raw {
            map_png::raw_map(&opts.grid, classes, opts.hull)
        } else {
            let labels = map_png::MapLabels {
                modes: &opts.modes.describe(),
                hull: opts.hull,
                counts: outcome.counts,
            };
            map_png::figure_map(&opts.grid, classes, &labels).map_err(|e| AppError::Failed(e.to_string()))?
        };
        write_file(path, |w| write_png(&img, w))?;
    }
    if let Some(path) = &args.csv {
        write_file(path, |w| csv::write_cells(&opts.grid, classes, w))?;
    }
    if args.grid.json {
        println!("{}", serde_json::to_string(&summary).expect("summary serialises"));
    } else {
        print_map_summary(&summary, &opts, args);
    }
    Ok(())
}

pub(crate) fn print_map_summary(s: &MapSummary, opts: &MapOptions, args: &MapArgs) {
    let g = &opts.grid;
    println!(
        "gridmap: modes {} on a {} grid (spacing {}, height {}), {} hull",
        opts.modes.describe(),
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
        let n = opts_count(s, class);
        println!(
            "  {:<11} {:>12}  {:>5.1} %",
            class.name(),
            thousands(n),
            100.0 * n as f64 / s.points.max(1) as f64
        );
    }
    println!(
        "  locally controllable ({}): {} of {} = {:.2} %   (strict {:.2} %, closed {:.2} %)",
        s.hull.name(),
        thousands(s.controllable),
        thousands(s.points),
        s.percent,
        s.percent_strict,
        s.percent_closed
    );
    let fold = match (s.symmetry_fold, g.dims) {
        (false, _) => String::new(),
        (true, 2) => ", 8-fold symmetry".to_string(),
        (true, p) => format!(", {}-fold symmetry", (1..=p as u64).product::<u64>() << p),
    };
    let on = match (&s.backend.adapter, s.backend.threads) {
        (Some(a), _) => format!("{a}, {}", s.backend.precision),
        (None, Some(t)) => format!("{t} threads"),
        (None, None) => String::new(),
    };
    println!("  backend {} ({on}{fold}), {:.1} ms", s.backend.kind, s.elapsed_ms);
    for path in [&args.output, &args.csv].into_iter().flatten() {
        println!("  wrote {}", path.display());
    }
}

fn opts_count(s: &MapSummary, class: Class) -> u64 {
    match class {
        Class::Interior => s.interior,
        Class::Boundary => s.boundary,
        Class::Outside => s.outside,
        Class::Degenerate => s.degenerate,
    }
}

fn modes_command(args: &ModesArgs, request: &BackendRequest) -> Result<(), AppError> {
    if args.from > args.to {
        return Err(usage("--from", args.from, format!("is larger than --to {}", args.to)));
    }
    let grid = grid_from(&args.grid)?;
    check_memory(&grid, args.to as usize, false, false)?;
    if request.choice == BackendChoice::Gpu {
        note("gridmap modes runs on the CPU path: there is no GPU kernel for the per-N counts yet");
    }
    let backend = Backend::Cpu;
    let start = Instant::now();
    let p = grid.points;
    let visit = Visit::Counts { fold: !args.no_fold };
    let work = (p * p) as f64 * args.to as f64 / if visit.folds(&grid) { 8.0 } else { 1.0 };
    let bar = progress_bar(visit.progress_rows(&grid), work, "classifying");
    let tick = |rows: u64| {
        if let Some(b) = &bar {
            b.inc(rows)
        }
    };
    let counts =
        run_mode_counts(&backend, &grid, args.to, !args.no_fold, &tick).map_err(|why| usage("--to", args.to, why))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let hull = args.grid.hull;
    let summary = ModesSummary::new(
        &grid,
        args.from,
        &counts,
        hull,
        args.target,
        backend.info(),
        start.elapsed(),
    );
    if args.grid.json {
        println!("{}", serde_json::to_string(&summary).expect("summary serialises"));
        return Ok(());
    }
    println!(
        "gridmap modes: {} x {} grid (spacing {}, height {}), modes 1..N",
        p, p, grid.spacing, grid.height
    );
    println!(
        "{:>4} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}",
        "N", "interior", "boundary", "outside", "degenerate", "strict %", "closed %"
    );
    for r in &summary.rows {
        println!(
            "{:>4} {:>10} {:>10} {:>10} {:>10} {:>9.2} {:>9.2}",
            r.modes, r.interior, r.boundary, r.outside, r.degenerate, r.percent_strict, r.percent_closed
        );
    }
    match summary.first_reaching_target {
        Some(n) => println!("smallest N reaching {} % ({} hull): {n}", args.target, hull.name()),
        None => println!(
            "no N in {}..{} reaches {} % ({} hull)",
            args.from,
            args.to,
            args.target,
            hull.name()
        ),
    }
    println!(
        "backend {} ({} threads), {:.1} ms",
        summary.backend.kind,
        summary.backend.threads.unwrap_or(1),
        summary.elapsed_ms
    );
    Ok(())
}
