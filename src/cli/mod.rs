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
use args::{AdaptersArgs, BackendArgs, Cli, Command};
use error::{AppError, usage};
use gridmap::kernels::backend::BackendChoice;
use gridmap::kernels::backend::{Backend, BackendPolicy};
use gridmap::kernels::gpu::interior_nd::NdLayout;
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
    if STDOUT_TAKEN.load(std::sync::atomic::Ordering::Relaxed) {
        // Standard output carries an output given as `-`: the text goes to stderr.
        let mut err = std::io::stderr().lock();
        return err
            .write_fmt(args)
            .and_then(|()| err.write_all(b"\n"))
            .map_err(|e| AppError::Failed(format!("writing to standard error failed: {e}")));
    }
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(AppError::Stdout)
}

/// Whether an output goes to standard output (`-`): the text the command prints goes to stderr.
static STDOUT_TAKEN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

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
/// subcommand they are refused (--backend, --adapter and --nd-layout before a subcommand go
/// to it, which refuses them if it has no GPU kernel; --quiet goes anywhere).
fn parse() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let mut cmd = Cli::command();
    let matches = cmd.try_get_matches_from_mut(std::env::args_os())?;
    if let Some((sub, _)) = matches.subcommand() {
        for id in matches.ids() {
            let id = id.as_str();
            // Flattened groups (`BackendArgs`) are ids too; only arguments are flags.
            let is_arg = cmd.get_arguments().any(|a| a.get_id() == id);
            if is_arg
                && !matches!(id, "backend" | "adapter" | "nd_layout" | "quiet")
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
    // `-` for an output is standard output, which --json prints to as well: refused.
    let mut leaf = &matches;
    while let Some((_, sub)) = leaf.subcommand() {
        leaf = sub;
    }
    if leaf.try_get_one::<bool>("json").ok().flatten() == Some(&true) {
        for id in ["output", "csv", "plot"] {
            if let Ok(Some(path)) = leaf.try_get_one::<std::path::PathBuf>(id)
                && preflight::is_stdout(path)
            {
                return Err(cmd.error(
                    clap::error::ErrorKind::ArgumentConflict,
                    format!("--{id} -: --json prints to standard output too: give --{id} a file or drop --json"),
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
            match cpu_only_flag(&e).or_else(backend_before_cpu_command) {
                Some(line) => eprintln!("error: {line}"),
                None => eprintln!("{}", clap_message(&e)),
            }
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
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    let top = &cli.gpu;
    let cpu = |command: &str| cpu_only(top, command);
    match cli.command {
        None => map::map_command(&cli.map, &policy(top, &BackendArgs::default())?),
        Some(Command::Modes(args)) => cpu("modes").and_then(|()| map::modes_command(&args)),
        Some(Command::Bench(args)) => bench::bench_command(&args, &policy(top, &args.gpu)?),
        Some(Command::Adapters(args)) => cpu("adapters").and_then(|()| adapters_command(&args)),
        Some(Command::Sweep(args)) => sweep::sweep_command(&args, &policy(top, &args.gpu)?),
        Some(Command::Merge(args)) => cpu("merge").and_then(|()| sweep::merge_command(&args)),
        Some(Command::Wendel(args)) => sweep::wendel_command(&args, &policy(top, &args.gpu)?),
        Some(Command::Reproduce(args)) => reproduce::reproduce_command(&args, &policy(top, &args.gpu)?),
        Some(Command::Trajectory(args)) => cpu("trajectory").and_then(|()| global::trajectory_command(&args)),
        Some(Command::Graph(args)) => cpu("graph").and_then(|()| global::graph_command(&args)),
        Some(Command::Steer(args)) => cpu("steer").and_then(|()| steer::steer_command(&args)),
        Some(Command::Controller(args)) => cpu("controller").and_then(|()| steer::controller_command(&args)),
        Some(Command::Plan(args)) => cpu("plan").and_then(|()| plan::plan_command(&args)),
        Some(Command::Potential(args)) => cpu("potential").and_then(|()| global::potential_command(&args)),
        Some(Command::Hull(args)) => cpu("hull").and_then(|()| global::hull_command(&args)),
        Some(Command::Field(action)) => cpu("field").and_then(|()| field::field_command(&action)),
        Some(Command::Authority(args)) => cpu("authority").and_then(|()| global::authority_command(&args)),
        Some(Command::Serve(args)) => serve::serve_command(&args, &policy(top, &args.gpu)?),
    }
}

/// Whether `--quiet` was given: no progress on stderr.
pub(crate) static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The backend flags given, each with its value as typed: (flag, value).
fn given(gpu: &BackendArgs) -> Vec<(&'static str, String)> {
    let mut given = Vec::new();
    if let Some(b) = gpu.backend {
        given.push(("--backend", b.name().to_string()));
    }
    if let Some(a) = &gpu.adapter {
        given.push(("--adapter", a.clone()));
    }
    if let Some(l) = gpu.nd_layout {
        given.push(("--nd-layout", l.name().to_string()));
    }
    given
}

/// The policy of a command with a GPU kernel from its backend flags, given before its name
/// (`before`) or after it (`after`); one flag given in both places is refused.
fn policy(before: &BackendArgs, after: &BackendArgs) -> Result<BackendPolicy, AppError> {
    let first = given(before);
    for (flag, value) in given(after) {
        if let Some((_, earlier)) = first.iter().find(|(f, _)| *f == flag) {
            return Err(usage(
                flag,
                value,
                format!("given before the command's name too ({flag} {earlier}): give it once"),
            ));
        }
    }
    Ok(BackendPolicy {
        choice: after.backend.or(before.backend).unwrap_or(BackendChoice::Auto),
        adapter: after.adapter.clone().or_else(|| before.adapter.clone()),
        nd_layout: after.nd_layout.or(before.nd_layout).unwrap_or(NdLayout::Auto),
    })
}

/// Why a command without a GPU kernel takes no backend flag, after `error: FLAG VALUE: `.
fn no_backend_words(command: &str, flag: &str) -> String {
    if command == "adapters" {
        format!("gridmap adapters lists every GPU adapter; it takes no {flag}")
    } else {
        format!("gridmap {command} has no GPU kernel: it runs on the CPU and takes no {flag} (drop it)")
    }
}

/// Commands without a GPU kernel take no --backend, --adapter or --nd-layout: given before
/// the command's name, they are refused here (after it, clap refuses them: `cpu_only_flag`).
fn cpu_only(before: &BackendArgs, command: &str) -> Result<(), AppError> {
    match given(before).into_iter().next() {
        Some((flag, value)) => Err(usage(flag, value, no_backend_words(command, flag))),
        None => Ok(()),
    }
}

/// The commands with a GPU kernel beside the map: the ones that take the backend flags.
const GPU_COMMANDS: [&str; 5] = ["bench", "sweep", "wendel", "reproduce", "serve"];

/// The names of gridmap's commands, as clap knows them.
fn command_names() -> Vec<String> {
    use clap::CommandFactory;
    Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .collect()
}

/// A backend flag before the name of a command without a GPU kernel, said as `cpu_only` says
/// it, for a command line clap refused for another reason (a missing required argument): the
/// flag the command does not take is the first thing to fix.
fn backend_before_cpu_command() -> Option<String> {
    let argv: Vec<String> = std::env::args().collect();
    let commands = command_names();
    let at = argv.iter().skip(1).position(|a| commands.contains(a))? + 1;
    let command = &argv[at];
    if GPU_COMMANDS.contains(&command.as_str()) {
        return None;
    }
    let i = (1..at).find(|&i| {
        ["--backend", "--adapter", "--nd-layout"]
            .iter()
            .any(|f| argv[i] == *f || argv[i].starts_with(&format!("{f}=")))
    })?;
    let (flag, value) = match argv[i].split_once('=') {
        Some((f, v)) => (f.to_string(), v.to_string()),
        None => (argv[i].clone(), argv.get(i + 1).cloned().unwrap_or_default()),
    };
    Some(format!("{flag} {value}: {}", no_backend_words(command, &flag)))
}

/// clap's "unexpected argument" for a backend flag after the name of a command without a GPU
/// kernel, said as `cpu_only` says it: `--adapter nvidia: gridmap modes has no GPU kernel ...`.
fn cpu_only_flag(e: &clap::Error) -> Option<String> {
    use clap::error::{ContextKind, ContextValue};
    if e.kind() != clap::error::ErrorKind::UnknownArgument {
        return None;
    }
    let Some(ContextValue::String(arg)) = e.get(ContextKind::InvalidArg) else {
        return None;
    };
    let flag = arg.split('=').next().unwrap_or(arg);
    if !matches!(flag, "--backend" | "--adapter" | "--nd-layout") {
        return None;
    }
    let argv: Vec<String> = std::env::args().collect();
    let commands = command_names();
    let command = argv.iter().skip(1).find(|a| commands.contains(a))?;
    let at = argv
        .iter()
        .position(|a| a == flag || a.starts_with(&format!("{flag}=")))?;
    let value = match argv[at].split_once('=') {
        Some((_, v)) => v.to_string(),
        None => argv.get(at + 1).cloned().unwrap_or_default(),
    };
    Some(format!("{flag} {value}: {}", no_backend_words(command, flag)))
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
    plan.check().map_err(|e| AppError::Usage(e.to_string()))?;
    if plan.stdout_output().is_some() {
        STDOUT_TAKEN.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    Ok(())
}

/// `check_outputs` for commands whose outputs are only optional files (PNG figures, or tables
/// of unknown, small size), each of its format.
pub(crate) fn check_files(outputs: &[(&'static str, Option<&Path>, preflight::Format)]) -> Result<(), AppError> {
    let mut plan = OutputPlan::new();
    for &(flag, path, format) in outputs {
        plan.output_as(flag, path, format);
    }
    check_outputs(&plan)
}

/// How often the plain progress lines come where stderr is not a terminal, s.
const PROGRESS_SECONDS: f64 = 5.0;

/// Progress on stderr for work of `steps` steps. Where stderr is a terminal, a bar
/// (indicatif); where it is not (a file, a pipe, a SLURM log), a plain line every 5 s
/// (`GRIDMAP_PROGRESS_SECONDS` sets another interval), such as `gridmap sweep: 1200/5000
/// samples (24 %), 12 s elapsed`, and a last one at the end if any was printed. Nothing with
/// --quiet, and nothing for work under about a second (`work` is in cell-modes).
pub(crate) struct Progress(Option<Shown>);

enum Shown {
    Bar(ProgressBar),
    Lines(Lines),
}

/// The plain progress lines: what is counted, how far, and when the next line is due.
struct Lines {
    what: String,
    unit: String,
    total: u64,
    done: std::sync::atomic::AtomicU64,
    start: std::time::Instant,
    every_ms: u64,
    next_ms: std::sync::atomic::AtomicU64,
    printed: std::sync::atomic::AtomicBool,
    /// The count the last line showed.
    shown: std::sync::atomic::AtomicU64,
    message: std::sync::Mutex<String>,
}

impl Lines {
    fn new(total: u64, what: &str, unit: &str) -> Lines {
        let seconds = std::env::var("GRIDMAP_PROGRESS_SECONDS")
            .ok()
            .and_then(|t| t.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .unwrap_or(PROGRESS_SECONDS);
        let every_ms = (seconds * 1e3).min(u64::MAX as f64) as u64;
        Lines {
            what: what.to_string(),
            unit: unit.to_string(),
            total,
            done: Default::default(),
            start: std::time::Instant::now(),
            every_ms,
            next_ms: std::sync::atomic::AtomicU64::new(every_ms),
            printed: Default::default(),
            shown: Default::default(),
            message: Default::default(),
        }
    }

    fn tick(&self, steps: u64) {
        use std::sync::atomic::Ordering::Relaxed;
        let done = self.done.fetch_add(steps, Relaxed) + steps;
        let now = u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX);
        let due = self.next_ms.load(Relaxed);
        // One thread of those that find the line due prints it.
        if now >= due
            && self
                .next_ms
                .compare_exchange(due, now.saturating_add(self.every_ms), Relaxed, Relaxed)
                .is_ok()
        {
            self.print(done);
        }
    }

    fn print(&self, done: u64) {
        use std::io::Write;
        self.printed.store(true, std::sync::atomic::Ordering::Relaxed);
        self.shown.store(done, std::sync::atomic::Ordering::Relaxed);
        let percent = if self.total == 0 {
            100
        } else {
            (done as u128 * 100 / self.total as u128) as u64
        };
        let message = self.message.lock().map(|m| m.clone()).unwrap_or_default();
        let message = if message.is_empty() {
            String::new()
        } else {
            format!(", {message}")
        };
        // A failed write of a progress line is no reason to stop the work.
        let _ = writeln!(
            std::io::stderr().lock(),
            "{}: {done}/{} {} ({percent} %), {} s elapsed{message}",
            self.what,
            self.total,
            self.unit,
            self.start.elapsed().as_secs()
        );
    }
}

impl Progress {
    /// Progress over `steps` steps of `unit` (`samples`), named `what` (`gridmap sweep`).
    pub(crate) fn new(steps: u64, work: f64, what: &str, unit: &str) -> Progress {
        if work < 2e8 {
            return Progress(None);
        }
        Progress::shown(steps, what, unit, "{msg} [{bar:40}] {percent:>3}% {elapsed} eta {eta}")
    }

    /// Progress over `steps` named steps, shown whatever their size: `what [bar] 3/10 msg`.
    pub(crate) fn steps(steps: u64, what: &str) -> Progress {
        let template = format!("{what} [{{bar:30}}] {{pos}}/{{len}} {{msg}}");
        Progress::shown(steps, what, "steps", &template)
    }

    fn shown(steps: u64, what: &str, unit: &str, template: &str) -> Progress {
        use std::io::IsTerminal;
        if QUIET.load(std::sync::atomic::Ordering::Relaxed) {
            return Progress(None);
        }
        if !std::io::stderr().is_terminal() {
            return Progress(Some(Shown::Lines(Lines::new(steps, what, unit))));
        }
        let bar = ProgressBar::with_draw_target(Some(steps), ProgressDrawTarget::stderr());
        bar.set_style(ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()));
        bar.set_message(what.to_string());
        Progress(Some(Shown::Bar(bar)))
    }

    /// Names the step under way.
    pub(crate) fn message(&self, text: &str) {
        match &self.0 {
            Some(Shown::Bar(b)) => b.set_message(text.to_string()),
            Some(Shown::Lines(l)) => {
                if let Ok(mut m) = l.message.lock() {
                    *m = text.to_string();
                }
            }
            None => {}
        }
    }

    pub(crate) fn tick(&self, steps: u64) {
        match &self.0 {
            Some(Shown::Bar(b)) => b.inc(steps),
            Some(Shown::Lines(l)) => l.tick(steps),
            None => {}
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        match &self.0 {
            Some(Shown::Bar(b)) => b.finish_and_clear(),
            // The end, where the log shows progress at all and its last line is not it.
            Some(Shown::Lines(l)) => {
                use std::sync::atomic::Ordering::Relaxed;
                let done = l.done.load(Relaxed);
                if l.printed.load(Relaxed) && l.shown.load(Relaxed) != done {
                    l.print(done);
                }
            }
            None => {}
        }
    }
}

pub(crate) fn write_file(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), AppError> {
    if preflight::is_stdout(path) {
        // `-`: standard output, streamed; a closed pipe ends the run quietly, as for text.
        return gridmap::output::atomic::write_stdout(fill).map_err(AppError::Stdout);
    }
    write_atomic(path, fill).map_err(|e| AppError::Failed(format!("writing '{}' failed: {e}", path.display())))
}

/// Writes a rendered figure as PNG.
pub(crate) fn write_figure(path: &Path, img: std::io::Result<image::RgbImage>) -> Result<(), AppError> {
    if preflight::is_stdout(path) {
        // Refused before any work (`OutputPlan::figure_opt`); never a PNG on a terminal.
        return Err(AppError::Usage(format!(
            "{}: a PNG figure cannot go to standard output (-): name a file",
            path.display()
        )));
    }
    let img = img.map_err(|e| AppError::Failed(format!("drawing '{}' failed: {e}", path.display())))?;
    write_file(path, |w| write_png(&img, w))
}
