//! The command line, a thin layer over the library: `args` holds every flag as typed,
//! `options` validates them once (before any work) and names the flag of every library
//! error, each command calls the library and writes its outputs atomically. Usage errors
//! exit 2, other failures 1, each as one `error:` line; a closed stdout ends quietly.

pub mod args;
pub mod bench;
pub mod choice;
pub mod error;
pub mod field;
pub mod global;
pub mod interrupt;
pub mod map;
pub mod ndmap;
pub mod options;
pub mod plan;
pub mod preflight;
pub mod reproduce;
pub mod serve;
pub mod steer;
pub mod sweep;

use crate::cli::preflight::OutputPlan;
use args::{AdaptersArgs, Cli, Command};
use error::{AppError, usage};
use gridmap::kernels::backend::{Backend, BackendPolicy};
use gridmap::output::atomic::write_atomic;
use gridmap::output::figure::write_png;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::Path;

/// Prints one line on stdout; a failed write (a closed pipe, a full disk) returns from the
/// command with `AppError::Stdout`.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::print_line(format_args!($($arg)*))?
    };
}
pub(crate) use say;

pub(crate) fn print_line(args: std::fmt::Arguments<'_>) -> Result<(), AppError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(AppError::Stdout)
}

/// One JSON object on one line of stdout.
pub(crate) fn print_json(value: &impl serde::Serialize) -> Result<(), AppError> {
    let text = serde_json::to_string(value).map_err(|e| AppError::Failed(format!("JSON output: {e}")))?;
    say!("{text}");
    Ok(())
}

/// Set by `gridmap serve`: its maps run many times a second, and each report names its
/// backend, so the per-run backend notes are not printed.
pub(crate) static QUIET_NOTES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A one-line note on stderr: which backend ran and why, fallbacks.
pub(crate) fn note(text: &str) {
    if !QUIET_NOTES.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("note: {}", error::flagged(text));
    }
}

/// Parses the command line. The map's options belong to the map command alone: given with a
/// subcommand they are refused (the global --backend, --adapter and --nd-layout go anywhere).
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

/// clap's message for a usage error: one line naming the flag and value (with the possible
/// values where it lists them), or its whole text where it names missing arguments.
pub(crate) fn clap_message(e: &clap::Error) -> String {
    use clap::error::ErrorKind;
    let text = e.render().to_string();
    if e.kind() == ErrorKind::MissingRequiredArgument {
        return text.trim_end().to_string();
    }
    let mut line = text.lines().next().unwrap_or("error: bad arguments").to_string();
    if let Some(values) = text.lines().map(str::trim).find(|l| l.starts_with("[possible values")) {
        line = format!("{line} {values}");
    }
    line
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
                // The help is the output asked for: a failed write of it is a failure (a full
                // disk, /dev/full), a closed pipe is not (`gridmap --help | head -1`).
                return match e.print().and_then(|()| std::io::Write::flush(&mut std::io::stdout())) {
                    Ok(()) => 0,
                    Err(w) if w.kind() == std::io::ErrorKind::BrokenPipe => 0,
                    Err(w) => {
                        eprintln!("error: writing to standard output failed: {w}");
                        1
                    }
                };
            }
            eprintln!("{}", clap_message(&e));
            return 2;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(AppError::Stdout(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: {}", error::flagged(&e.to_string()));
            e.code()
        }
    }
}

pub fn run(cli: Cli) -> Result<(), AppError> {
    let policy = BackendPolicy {
        choice: cli.backend,
        adapter: cli.adapter.clone(),
        nd_layout: cli.nd_layout,
    };
    match cli.command {
        None => map::map_command(&cli.map, &policy),
        Some(Command::Modes(args)) => map::modes_command(&args, &policy),
        Some(Command::Bench(args)) => bench::bench_command(&args, &policy),
        Some(Command::Adapters(args)) => adapters_command(&args),
        Some(Command::Sweep(args)) => sweep::sweep_command(&args, &policy),
        Some(Command::Merge(args)) => sweep::merge_command(&args),
        Some(Command::Wendel(args)) => sweep::wendel_command(&args, &policy),
        Some(Command::Reproduce(args)) => reproduce::reproduce_command(&args, &policy),
        Some(Command::Trajectory(args)) => {
            cpu_only(&policy, "trajectory").and_then(|()| global::trajectory_command(&args))
        }
        Some(Command::Graph(args)) => cpu_only(&policy, "graph").and_then(|()| global::graph_command(&args)),
        Some(Command::Steer(args)) => cpu_only(&policy, "steer").and_then(|()| steer::steer_command(&args)),
        Some(Command::Controller(args)) => {
            cpu_only(&policy, "controller").and_then(|()| steer::controller_command(&args))
        }
        Some(Command::Plan(args)) => cpu_only(&policy, "plan").and_then(|()| plan::plan_command(&args)),
        Some(Command::Potential(args)) => {
            cpu_only(&policy, "potential").and_then(|()| global::potential_command(&args))
        }
        Some(Command::Hull(args)) => cpu_only(&policy, "hull").and_then(|()| global::hull_command(&args)),
        Some(Command::Field(action)) => cpu_only(&policy, "field").and_then(|()| field::field_command(&action)),
        Some(Command::Authority(args)) => {
            cpu_only(&policy, "authority").and_then(|()| global::authority_command(&args))
        }
        Some(Command::Serve(args)) => serve::serve_command(&args, &policy),
    }
}

/// Commands without a GPU kernel refuse `--backend gpu` and `--adapter`, which promise one.
fn cpu_only(policy: &BackendPolicy, command: &str) -> Result<(), AppError> {
    use gridmap::kernels::backend::BackendChoice;
    if policy.choice == BackendChoice::Gpu {
        return Err(usage(
            "--backend",
            "gpu",
            format!("gridmap {command} has no GPU kernel: it runs on the CPU (drop --backend gpu)"),
        ));
    }
    if let Some(a) = &policy.adapter {
        return Err(usage(
            "--adapter",
            a,
            format!("gridmap {command} has no GPU kernel: it runs on the CPU (drop --adapter)"),
        ));
    }
    Ok(())
}

/// The backend for a job of `work` cell-modes under the policy, its note shown.
pub(crate) fn open_backend(policy: &BackendPolicy, work: f64) -> Result<Backend, AppError> {
    let (backend, said) = policy.open(work).map_err(|e| AppError::Failed(e.to_string()))?;
    if let Some(text) = said {
        note(&text);
    }
    Ok(backend)
}

/// Runs `job` under the policy (a failed GPU run under `auto` reruns on the CPU), its note
/// shown.
pub(crate) fn run_job<T, E: std::fmt::Display>(
    policy: &BackendPolicy,
    backend: Backend,
    job: impl Fn(&Backend) -> Result<T, E>,
) -> Result<(T, Backend), AppError> {
    let (v, backend, said) = policy.run(backend, job).map_err(error::failed)?;
    if let Some(text) = said {
        note(&text);
    }
    Ok((v, backend))
}

fn adapters_command(args: &AdaptersArgs) -> Result<(), AppError> {
    let adapters = gridmap::kernels::gpu::list_adapters();
    if args.json {
        return print_json(&adapters);
    }
    if adapters.is_empty() {
        say!("no GPU adapter found (Vulkan, Metal, DX12, GL); gridmap runs on the CPU path");
        return Ok(());
    }
    for a in &adapters {
        say!("{} [{}, {}] driver: {}", a.name, a.backend, a.device_type, a.driver);
        say!(
            "    f64: {}, max storage binding {} MB, max buffer {} MB, workgroups/dim {}, invocations/workgroup {}, storage buffers/stage {}",
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup,
            a.max_storage_buffers_per_shader_stage
        );
    }
    Ok(())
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

/// A byte count for messages, in decimal units.
pub(crate) fn human_bytes(b: u128) -> String {
    indicatif::DecimalBytes(u64::try_from(b).unwrap_or(u64::MAX)).to_string()
}

/// Checks every output of a command before any work: each can be written, no two are one
/// file, none is an input, they fit the free space. A refusal is a usage error naming the flag.
pub(crate) fn check_outputs(plan: &OutputPlan) -> Result<(), AppError> {
    plan.check().map_err(|e| AppError::Usage(e.to_string()))
}

/// `check_outputs` for commands whose outputs are only optional PNG files and tables of
/// unknown, small size.
pub(crate) fn check_files(outputs: &[(&'static str, Option<&Path>)]) -> Result<(), AppError> {
    let mut plan = OutputPlan::new();
    for &(flag, path) in outputs {
        plan.output_opt(flag, path, None);
    }
    check_outputs(&plan)
}

/// A progress bar on stderr for work of `steps` steps (hidden when stderr is not a terminal,
/// and for work under about a second: `work` is in cell-modes).
pub(crate) struct Progress(Option<ProgressBar>);

impl Progress {
    pub(crate) fn new(steps: u64, work: f64, what: &str) -> Progress {
        if work < 2e8 {
            return Progress(None);
        }
        let bar = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% {elapsed} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(what.to_string());
        Progress(Some(bar))
    }

    /// A bar over `steps` named steps, shown whatever their size: `what [bar] 3/10 msg`.
    pub(crate) fn steps(steps: u64, what: &str) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::stderr());
        let template = format!("{what} [{{bar:30}}] {{pos}}/{{len}} {{msg}}");
        bar.set_style(ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()));
        Progress(Some(bar))
    }

    /// Names the step under way.
    pub(crate) fn message(&self, text: &str) {
        if let Some(b) = &self.0 {
            b.set_message(text.to_string())
        }
    }

    pub(crate) fn tick(&self, steps: u64) {
        if let Some(b) = &self.0 {
            b.inc(steps)
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

pub(crate) fn write_file(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), AppError> {
    write_atomic(path, fill).map_err(|e| AppError::Failed(format!("writing '{}' failed: {e}", path.display())))
}

/// Writes a rendered figure as PNG.
pub(crate) fn write_figure(path: &Path, img: std::io::Result<image::RgbImage>) -> Result<(), AppError> {
    let img = img.map_err(|e| AppError::Failed(format!("drawing '{}' failed: {e}", path.display())))?;
    write_file(path, |w| write_png(&img, w))
}
