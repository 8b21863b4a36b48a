//! `gridmap bench`: times the paper grid and a large grid on this machine, side by side in
//! one run, and optionally the Python peer (`shared/peers/paper_method.py`, scipy Delaunay)
//! on the paper grid. Medians of repeated runs; ratios are within this one run.

use super::args::BenchArgs;
use super::error::AppError;
use super::say;
use gridmap::analysis::map::{Visit, run_map};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::Hull;
use gridmap::physics::grid::Grid;
use gridmap::physics::model::ModeSet;
use gridmap::physics::units::Length;
use serde::Serialize;
use std::process::Command;
use std::time::{Duration, Instant};

#[derive(Serialize)]
struct Row {
    workload: String,
    cells: u64,
    median_s: f64,
    cells_per_s: f64,
    /// Controllable cells under the closed hull (to compare with the peer).
    closed: u64,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    threads: usize,
    rows: Vec<Row>,
    peak_rss_mb: f64,
    peer: Option<PeerResult>,
}

#[derive(Serialize)]
struct PeerResult {
    seconds: f64,
    controllable: u64,
    agrees: bool,
    /// Peer seconds over gridmap's in-process seconds, same grid (N = 5, 159 x 159).
    speedup: f64,
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn time<T>(repeat: u32, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        last = Some(f());
        times.push(t.elapsed());
    }
    // Cannot fail: --repeat is at least 1 (clap's range), and the callers pass 1 or more.
    (median(times), last.expect("repeat >= 1"))
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cpu}, {} cores",
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
    )
}

/// One measured workload on one engine, for the summary table.
struct Entry {
    /// "cpu", "gpu <backend> <adapter>", or "peer".
    engine: String,
    what: String,
    seconds: f64,
    rate: f64,
    unit: &'static str,
}

/// Splits "engine: what" as the rows are named.
fn entries_of<'a>(rows: impl Iterator<Item = (&'a str, f64, f64)>, unit: &'static str) -> Vec<Entry> {
    rows.map(|(name, seconds, rate)| {
        let (engine, what) = name.split_once(": ").unwrap_or(("cpu", name));
        let engine = if engine == "process" { "cpu" } else { engine };
        Entry {
            engine: engine.to_string(),
            what: what.to_string(),
            seconds,
            rate,
            unit,
        }
    })
    .collect()
}

pub fn bench_command(args: &BenchArgs, request: &gridmap::kernels::backend::BackendPolicy) -> Result<(), AppError> {
    use super::args::BenchSuite;
    if args.peer && !args.peer_path.is_file() {
        return Err(super::error::usage(
            "--peer-path",
            args.peer_path.display(),
            "no such file: --peer runs this Python script (../shared/peers/paper_method.py from the project's root)",
        ));
    }
    if args.peer && matches!(args.suite, BenchSuite::Sweep | BenchSuite::All) && !args.lp_peer_path.is_file() {
        return Err(super::error::usage(
            "--lp-peer-path",
            args.lp_peer_path.display(),
            "no such file: --peer with the sweep suite runs this Python script (../shared/peers/highs_tuned.py from the project's root)",
        ));
    }
    let mut entries = Vec::new();
    if matches!(args.suite, BenchSuite::Sweep | BenchSuite::All) {
        entries.extend(sweep_bench(args, request)?);
    }
    if matches!(args.suite, BenchSuite::Grid | BenchSuite::All) {
        entries.extend(grid_bench(args, request)?);
    }
    if matches!(args.suite, BenchSuite::Steer | BenchSuite::All) {
        entries.extend(steer_bench(args)?);
    }
    if !args.json {
        print_summary(&entries)?;
    }
    Ok(())
}

fn short_time(s: f64) -> String {
    if s < 1.0 {
        format!("{:.2} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// One table: every workload, each engine's time and rate, and the ratios, all from this run.
fn print_summary(entries: &[Entry]) -> Result<(), AppError> {
    let mut whats: Vec<&str> = Vec::new();
    let mut gpus: Vec<&str> = Vec::new();
    for e in entries {
        if !whats.contains(&e.what.as_str()) {
            whats.push(&e.what);
        }
        if e.engine.starts_with("gpu") && !gpus.contains(&e.engine.as_str()) {
            gpus.push(&e.engine);
        }
    }
    let find = |engine: &str, what: &str| entries.iter().find(|e| e.engine == engine && e.what == what);
    let gpu_columns = if gpus.is_empty() {
        "gpu: none opened".to_string()
    } else {
        gpus.join(" | ")
    };
    let ratios: Vec<String> = gpus
        .iter()
        .map(|g| format!("{}/cpu", g.trim_start_matches("gpu ")))
        .collect();
    say!("");
    say!(
        "summary (one run): workload | cpu | {gpu_columns} | python peer | {} | cpu/peer (rates)",
        if ratios.is_empty() {
            "gpu/cpu".to_string()
        } else {
            ratios.join(" | ")
        }
    );
    let width = whats.iter().map(|w| w.len()).max().unwrap_or(30);
    let cell = |e: Option<&Entry>| {
        e.map(|e| format!("{} ({:.2e} {}/s)", short_time(e.seconds), e.rate, e.unit))
            .unwrap_or_else(|| "-".into())
    };
    let ratio = |a: Option<&Entry>, b: Option<&Entry>| match (a, b) {
        (Some(a), Some(b)) => format!("{:.2}", a.rate / b.rate),
        _ => "-".into(),
    };
    for what in whats {
        let cpu = find("cpu", what);
        let peer = find("peer", what);
        let mut line = format!("{what:<width$} | {:>26}", cell(cpu));
        for g in &gpus {
            line += &format!(" | {:>26}", cell(find(g, what)));
        }
        if gpus.is_empty() {
            line += &format!(" | {:>26}", "-");
        }
        line += &format!(" | {:>26}", cell(peer));
        for g in &gpus {
            line += &format!(" | {:>7}", ratio(find(g, what), cpu));
        }
        if gpus.is_empty() {
            line += &format!(" | {:>7}", "-");
        }
        say!("{line} | {:>8}", ratio(cpu, peer));
    }
    Ok(())
}

/// The CPU path always, and every GPU adapter that opens, one per backend and name (software
/// ones included: the point is to measure them; only the one --adapter names, if given), unless
/// --backend cpu. Each is named "gpu BACKEND NAME" by the first word of its name.
fn bench_backends(request: &gridmap::kernels::backend::BackendPolicy) -> Result<Vec<(String, Backend)>, AppError> {
    use gridmap::kernels::backend::{BackendChoice, GpuBackend};
    let mut backends = vec![("cpu".to_string(), Backend::Cpu)];
    if request.choice == BackendChoice::Cpu {
        return Ok(backends);
    }
    let filters: Vec<String> = match &request.adapter {
        Some(a) => vec![a.clone()],
        None => gridmap::kernels::gpu::list_adapters()
            .iter()
            .map(|a| format!("{}:{}", a.backend, a.name))
            .collect(),
    };
    let mut failed = Vec::new();
    for f in &filters {
        match GpuBackend::open(Some(f), true) {
            Ok(g) => {
                let a = &g.ctx.adapter;
                let name = format!("gpu {} {}", a.backend, a.name.split(' ').next().unwrap_or(""));
                if !backends.iter().any(|(n, _)| *n == name) {
                    let g = g.with_nd_layout(request.nd_layout);
                    backends.push((name, Backend::Gpu(std::sync::Arc::new(g))));
                }
            }
            Err(why) => failed.push(why.to_string()),
        }
    }
    if backends.len() == 1 {
        let why = failed
            .first()
            .cloned()
            .unwrap_or_else(|| gridmap::kernels::gpu::GpuError::NoAdapter.to_string());
        if request.choice == BackendChoice::Gpu {
            return Err(AppError::Failed(format!("--backend gpu: {why}")));
        }
        super::note(&format!("benchmarking the CPU path only: {why}"));
    }
    Ok(backends)
}

fn grid_bench(args: &BenchArgs, request: &gridmap::kernels::backend::BackendPolicy) -> Result<Vec<Entry>, AppError> {
    let h = Length::from_um(800);
    let paper = Grid::new(Length::from_um(5), h, 2).map_err(super::error::failed)?;
    let large = Grid::new(args.large_spacing, h, 2)
        .map_err(|why| AppError::Usage(format!("--large-spacing {}: {why}", args.large_spacing)))?;
    if large.points > 20_000 {
        return Err(AppError::Usage(format!(
            "--large-spacing {}: a {} x {} grid is too large to benchmark",
            args.large_spacing, large.points, large.points
        )));
    }
    let backends = bench_backends(request)?;
    let small_repeat = args.repeat.max(5) * 20;
    let (mut rows, paper_s) = time_grids(&backends, &paper, &large, small_repeat, args.repeat)?;
    rows.extend(time_fields(&backends, &large, args.repeat)?);
    rows.extend(time_process(&paper, small_repeat / 4, rows[0].closed)?);
    let peer = if args.peer {
        Some(run_peer(args, rows[0].closed, paper_s)?)
    } else {
        None
    };
    let report = Report {
        machine: machine(),
        threads: rayon::current_num_threads(),
        rows,
        peak_rss_mb: peak_rss_mb(),
        peer,
    };
    let mut entries = entries_of(
        report
            .rows
            .iter()
            .map(|r| (r.workload.as_str(), r.median_s, r.cells_per_s)),
        "cells",
    );
    if let Some(p) = &report.peer {
        entries.push(Entry {
            engine: "peer".into(),
            what: "paper grid 159^2, N=5, counts, all cells".into(),
            seconds: p.seconds,
            rate: (paper.points * paper.points) as f64 / p.seconds,
            unit: "cells",
        });
    }
    if args.json {
        super::print_json(&report)?;
    } else {
        print_grid_report(&report)?;
    }
    Ok(entries)
}

/// The grid workloads on every backend; the CPU's time of the paper grid comes back too.
fn time_grids(
    backends: &[(String, Backend)],
    paper: &Grid,
    large: &Grid,
    small_repeat: u32,
    repeat: u32,
) -> Result<(Vec<Row>, f64), AppError> {
    let mut rows = Vec::new();
    let mut run = |name: String, backend: &Backend, grid: &Grid, n: u32, visit: Visit, repeat: u32| {
        // Cannot fail: 5 and 20 are valid mode counts.
        let modes = ModeSet::first(n).expect("5 and 20 are valid mode counts");
        let (t, out) = time(repeat, || run_map(backend, grid, &modes, visit, &|_| {}));
        let out = out.map_err(|e| AppError::Failed(format!("benchmark {name} failed: {e}")))?;
        let cells = out.counts.total();
        rows.push(Row {
            workload: name,
            cells,
            median_s: t.as_secs_f64(),
            cells_per_s: cells as f64 / t.as_secs_f64(),
            closed: out.counts.controllable(Hull::Closed),
        });
        Ok::<f64, AppError>(t.as_secs_f64())
    };
    let mut paper_s = f64::NAN;
    let p = large.points;
    let (all, fold) = (Visit::Counts { fold: false }, Visit::Counts { fold: true });
    for (name, backend) in backends {
        let s = run(
            format!("{name}: paper grid 159^2, N=5, counts, all cells"),
            backend,
            paper,
            5,
            all,
            small_repeat,
        )?;
        if name == "cpu" {
            paper_s = s;
        }
        run(
            format!("{name}: paper grid 159^2, N=5, counts, 8-fold"),
            backend,
            paper,
            5,
            fold,
            small_repeat,
        )?;
        let classes = Visit::Classes;
        run(
            format!("{name}: paper grid 159^2, N=5, per-cell classes"),
            backend,
            paper,
            5,
            classes,
            small_repeat,
        )?;
        for n in [5u32, 20] {
            run(
                format!("{name}: {p}^2 grid, N={n}, counts, all cells"),
                backend,
                large,
                n,
                all,
                repeat,
            )?;
            if large.is_symmetric() {
                run(
                    format!("{name}: {p}^2 grid, N={n}, counts, 8-fold"),
                    backend,
                    large,
                    n,
                    fold,
                    repeat,
                )?;
            }
        }
    }
    Ok((rows, paper_s))
}

/// The large grid on a tabulated field (the ideal field exported at the grid's spacing and
/// read back: the same verdicts, no fold), beside the ideal rows of `time_grids`; and the time
/// to read a 10 MB wide field file.
fn time_fields(backends: &[(String, Backend)], large: &Grid, repeat: u32) -> Result<Vec<Row>, AppError> {
    use gridmap::analysis::map::run_map_on;
    use gridmap::field::export::{Export, Layout, Sampling};
    use gridmap::field::read::{ReadOptions, parse_field, read_field};
    use gridmap::field::{Field, Outside};
    let failed = |what: &str, e: &dyn std::fmt::Display| AppError::Failed(format!("benchmark {what} failed: {e}"));
    let physics = gridmap::physics::model::Physics::with_defaults(1, 20).map_err(|e| failed("field", &e))?;
    let all = ModeSet::first(20).expect("20 is a valid mode count");
    let options = ReadOptions {
        units: Default::default(),
        viscosity_pa_s: physics.viscosity,
        reference_radius_um: 1.0,
        outside: Outside::Refuse,
    };
    let export = |sampling| Export::ideal(&physics, &all, sampling).ok_or_else(|| failed("field export", &"sampling"));
    let text = export(Sampling::Spacing(large.spacing))?.text(Layout::Wide, "bench");
    let field = Field::Tabulated(std::sync::Arc::new(
        parse_field(text.as_bytes(), "bench", &options).map_err(|e| failed("field", &e))?,
    ));
    let mut rows = Vec::new();
    let p = large.points;
    for (name, backend) in backends {
        for n in [5u32, 20] {
            let modes = ModeSet::first(n).expect("5 and 20 are valid mode counts");
            let visit = Visit::Counts { fold: false };
            let (t, out) = time(repeat, || run_map_on(backend, large, &modes, &field, visit, &|_| {}));
            let out = out.map_err(|e| failed("tabulated field", &e))?;
            rows.push(Row {
                workload: format!("{name}: {p}^2 grid, N={n}, tabulated field, counts, all cells"),
                cells: out.counts.total(),
                median_s: t.as_secs_f64(),
                cells_per_s: out.counts.total() as f64 / t.as_secs_f64(),
                closed: out.counts.controllable(Hull::Closed),
            });
        }
    }
    // A 10 MB file: 20 modes at 25,500 samples.
    let big = export(Sampling::Samples(25_500))?.text(Layout::Wide, "bench: 10 MB");
    let dir = tempfile_dir().map_err(|e| failed("field file", &e))?;
    let path = dir.join("field-10MB.csv");
    std::fs::write(&path, &big).map_err(|e| failed("field file", &e))?;
    let (t, read) = time(repeat, || read_field(&path, &options));
    let _ = std::fs::remove_dir_all(&dir);
    read.map_err(|e| failed("field file", &e))?;
    rows.push(Row {
        workload: format!(
            "read a {:.1} MB wide field file (25,500 x 20 values)",
            big.len() as f64 / 1e6
        ),
        cells: 25_500 * 20,
        median_s: t.as_secs_f64(),
        cells_per_s: 25_500.0 * 20.0 / t.as_secs_f64(),
        closed: 0,
    });
    Ok(rows)
}

/// A fresh private folder under the system's temporary directory.
fn tempfile_dir() -> std::io::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("gridmap-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// The whole process on the paper grid, as a user runs it.
fn time_process(paper: &Grid, repeat: u32, closed: u64) -> Result<Vec<Row>, AppError> {
    let exe = std::env::current_exe().map_err(|e| AppError::Failed(format!("cannot find the gridmap binary: {e}")))?;
    let mut rows = Vec::new();
    for (name, picture) in [
        ("process: gridmap --modes 5 --json", false),
        ("process: ... -o map.png", true),
    ] {
        let dir = std::env::temp_dir().join(format!("gridmap-bench-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let png = dir.join("map.png");
        let (t, ok) = time(repeat, || {
            let mut cmd = Command::new(&exe);
            cmd.args(["--modes", "5", "--json", "--backend", "cpu"]);
            if picture {
                cmd.arg("-o").arg(&png);
            }
            cmd.output().map(|o| o.status.success()).unwrap_or(false)
        });
        let _ = std::fs::remove_dir_all(&dir);
        if !ok {
            return Err(AppError::Failed(format!("benchmark run of {} failed", exe.display())));
        }
        let cells = paper.points * paper.points;
        rows.push(Row {
            workload: name.into(),
            cells,
            median_s: t.as_secs_f64(),
            cells_per_s: cells as f64 / t.as_secs_f64(),
            closed,
        });
    }
    Ok(rows)
}

fn print_grid_report(report: &Report) -> Result<(), AppError> {
    say!("gridmap bench on {} ({} threads)", report.machine, report.threads);
    let width = report.rows.iter().map(|r| r.workload.len()).max().unwrap_or(40);
    say!(
        "{:<width$} {:>12} {:>12} {:>14}",
        "workload",
        "cells",
        "median",
        "cells/s"
    );
    for r in &report.rows {
        say!(
            "{:<width$} {:>12} {:>10.3}ms {:>14.3e}",
            r.workload,
            r.cells,
            r.median_s * 1e3,
            r.cells_per_s
        );
    }
    say!("peak resident memory: {:.1} MB", report.peak_rss_mb);
    if let Some(p) = &report.peer {
        say!(
            "python peer (scipy Delaunay, paper grid N=5): {:.3} s, {} controllable ({}); gridmap is {:.0}x faster on the same grid",
            p.seconds,
            p.controllable,
            if p.agrees {
                "same count as gridmap --hull closed"
            } else {
                "DIFFERENT from gridmap --hull closed"
            },
            p.speedup
        );
    }
    Ok(())
}

fn run_peer(args: &BenchArgs, ours: u64, ours_s: f64) -> Result<PeerResult, AppError> {
    let out = Command::new("python3")
        .arg(&args.peer_path)
        .args(["grid", "--modes", "5", "--spacing-um", "5", "--height-um", "800"])
        .output()
        .map_err(|e| AppError::Failed(format!("--peer: cannot run python3: {e}")))?;
    if !out.status.success() {
        return Err(AppError::Failed(format!(
            "--peer: {} failed: {}",
            args.peer_path.display(),
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        )));
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| AppError::Failed(format!("--peer: unreadable output: {e}")))?;
    let seconds = v["seconds"].as_f64().unwrap_or(f64::NAN);
    let controllable = v["controllable"].as_u64().unwrap_or(0);
    Ok(PeerResult {
        seconds,
        controllable,
        agrees: controllable == ours,
        speedup: seconds / ours_s,
    })
}

/// One sampled workload.
#[derive(Serialize)]
struct SweepRow {
    workload: String,
    /// The n-dimensional GPU kernel's layout for this workload (GPU rows).
    #[serde(skip_serializing_if = "Option::is_none")]
    layout: Option<gridmap::kernels::gpu::interior_nd::NdLayout>,
    /// Verdicts produced: (sample, p, N) triples.
    tests: u64,
    seconds: f64,
    tests_per_s: f64,
    /// Controllable verdicts in all (a checksum across runs and methods).
    controllable: u64,
}

#[derive(Serialize)]
struct SweepReport {
    machine: String,
    threads: usize,
    rows: Vec<SweepRow>,
    #[serde(skip_serializing_if = "Option::is_none")]
    peer: Option<SweepPeer>,
    /// The LP peer (`highs_tuned.py`), with `--peer`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    lp_peer: Vec<LpPeerRow>,
}

#[derive(Serialize)]
struct SweepPeer {
    samples_per_cell: u64,
    tests: u64,
    seconds: f64,
    tests_per_s: f64,
    /// gridmap's paper-sweep tests per second over the peer's.
    speedup: f64,
    /// The peer's time scaled to the whole paper sweep.
    full_sweep_s: f64,
}

/// Samples a workload runs with on `backend`: all of them, except on the workgroup layout of a
/// software adapter, which is slower than the CPU by orders of magnitude (each of its many
/// barriers switches every lane's coroutine), so it gets one in `SOFTWARE_WORKGROUP_SHARE`;
/// rates stay comparable per test, and a note says so.
fn software_share(
    backend: &Backend,
    layout: Option<gridmap::kernels::gpu::interior_nd::NdLayout>,
    samples: u64,
    name: &str,
    what: &str,
) -> u64 {
    let software = matches!(backend, Backend::Gpu(g) if g.ctx.software);
    if software && layout == Some(gridmap::kernels::gpu::interior_nd::NdLayout::Workgroup) {
        let share = (samples / SOFTWARE_WORKGROUP_SHARE).max(1);
        super::note(&format!(
            "{what} on {name}: workgroup layout on a software adapter, {share} of {samples} samples"
        ));
        share
    } else {
        samples
    }
}

const SOFTWARE_WORKGROUP_SHARE: u64 = 100;

/// The sampled workloads on one backend, their rows pushed onto `rows`; returns the paper
/// sweep's tests per second.
fn time_sweeps(
    name: &str,
    backend: &Backend,
    paper: &gridmap::analysis::sweep::SweepSpec,
    large: &gridmap::analysis::sweep::SweepSpec,
    repeat: u32,
    rows: &mut Vec<SweepRow>,
) -> Result<f64, AppError> {
    let large_search = SweepSpec {
        modes: (large.particles.1 + 1, large.modes.1),
        ..large.clone()
    };
    let medium = SweepSpec {
        particles: (30, 30),
        modes: (64, 64),
        samples: 10_000,
        ..large.clone()
    };
    use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep, run_wendel};
    let mut sweep_row = |what: &str, spec: &SweepSpec, method: Method, repeat: u32| -> Result<f64, AppError> {
        if let Err(why) = backend.nd_fits(spec.particles.1, spec.modes.1) {
            super::note(&format!("skipping {what} on {name}: {why}"));
            return Ok(f64::NAN);
        }
        let layout = backend.nd_layout(spec.particles.1, spec.modes.1);
        let spec = &SweepSpec {
            samples: software_share(backend, layout, spec.samples, name, what),
            ..spec.clone()
        };
        let mut failed = None;
        let (t, counts) = time(repeat, || {
            run_sweep(backend, spec, (0, spec.samples), method, &|_| {}).unwrap_or_else(|e| {
                failed = Some(e);
                Vec::new()
            })
        });
        if let Some(e) = failed {
            return Err(AppError::Failed(format!("benchmark on {name} failed: {e}")));
        }
        let tests = counts.iter().map(|c| c.samples).sum::<u64>();
        rows.push(SweepRow {
            workload: format!("{name}: {what}"),
            layout,
            tests,
            seconds: t.as_secs_f64(),
            tests_per_s: tests as f64 / t.as_secs_f64(),
            controllable: counts.iter().map(|c| c.controllable).sum(),
        });
        Ok(tests as f64 / t.as_secs_f64())
    };
    let rate = sweep_row(
        "paper sweep p=2..10, N=2..20, 3000 grid samples (threshold search)",
        paper,
        Method::Threshold,
        repeat,
    )?;
    sweep_row(
        "paper sweep, one LP per test (--direct)",
        paper,
        Method::Direct,
        repeat.min(3),
    )?;
    sweep_row("p=60, N=600, 1000 continuous samples", large, Method::Direct, 1)?;
    sweep_row(
        "threshold search p=60, N=61..600, 1000 continuous samples",
        &large_search,
        Method::Threshold,
        1,
    )?;
    sweep_row(LP_PEER_SMALL, &medium, Method::Direct, 1)?;
    if let Err(why) = backend.nd_fits(30, 64) {
        super::note(&format!("skipping wendel p=30, N=64 on {name}: {why}"));
        return Ok(rate);
    }
    let what = "wendel p=30, N=64, 10^5 sets";
    let layout = backend.nd_layout(30, 64);
    let sets = software_share(backend, layout, 100_000, name, what);
    let (t, counts) = time(1, || run_wendel(backend, 30, 64, sets, 1, &|_| {}));
    let counts = counts.map_err(|e| AppError::Failed(format!("benchmark on {name} failed: {e}")))?;
    rows.push(SweepRow {
        workload: format!("{name}: {what}"),
        layout,
        tests: sets,
        seconds: t.as_secs_f64(),
        tests_per_s: sets as f64 / t.as_secs_f64(),
        controllable: counts.get(gridmap::kernels::class::Class::Interior),
    });
    Ok(rate)
}

/// The workloads the LP peer (`highs_tuned.py`) runs too: (name, p, N, samples per
/// `--peer-samples`).
const LP_PEER_LARGE: &str = "p=60, N=600, 1000 continuous samples";
const LP_PEER_SMALL: &str = "p=30, N=64, 10^4 continuous samples";

/// One workload of the LP peer.
#[derive(Serialize)]
struct LpPeerRow {
    workload: &'static str,
    samples: u64,
    ms_per_test: f64,
    iterations_per_test: f64,
    /// Its interior count (on its own samples, not gridmap's).
    interior: u64,
}

/// The LP peer (`--lp-peer-path`, HiGHS's dual simplex through highspy, one thread) on the
/// p = 60 / N = 600 and p = 30 / N = 64 continuous workloads, `args.peer_samples` and 50 times
/// as many samples.
fn run_lp_peer(args: &BenchArgs) -> Result<Vec<LpPeerRow>, AppError> {
    let mut out = Vec::new();
    for (workload, p, n, samples) in [
        (LP_PEER_LARGE, 60, 600, args.peer_samples),
        (LP_PEER_SMALL, 30, 64, 50 * args.peer_samples),
    ] {
        let run = Command::new("python3")
            .arg(&args.lp_peer_path)
            .args(["--particles", &p.to_string(), "--modes", &n.to_string()])
            .args(["--samples", &samples.to_string(), "--seed", "1"])
            .output()
            .map_err(|e| AppError::Failed(format!("--lp-peer-path: cannot run python3: {e}")))?;
        if !run.status.success() {
            return Err(AppError::Failed(format!(
                "--lp-peer-path: {} failed (it needs python3 with numpy and highspy): {}",
                args.lp_peer_path.display(),
                String::from_utf8_lossy(&run.stderr).lines().last().unwrap_or("")
            )));
        }
        // HiGHS prints its banner on stdout too: the result is the last line.
        let stdout = String::from_utf8_lossy(&run.stdout);
        let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or("");
        let v: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| AppError::Failed(format!("--lp-peer-path: unreadable output: {e}")))?;
        out.push(LpPeerRow {
            workload,
            samples,
            ms_per_test: v["ms_per_test"].as_f64().unwrap_or(f64::NAN),
            iterations_per_test: v["iterations_per_test"].as_f64().unwrap_or(f64::NAN),
            interior: v["interior"].as_u64().unwrap_or(0),
        });
    }
    Ok(out)
}

/// The Python peer's sweep on `args.peer_samples` samples per (p, N), beside gridmap's rate.
fn run_sweep_peer(args: &BenchArgs, paper_rate: f64) -> Result<SweepPeer, AppError> {
    let s = args.peer_samples;
    let out = Command::new("python3")
        .arg(&args.peer_path)
        .args([
            "sweep",
            "--particles",
            "2",
            "10",
            "--modes",
            "2",
            "20",
            "--samples",
            &s.to_string(),
            "--seed",
            "1",
        ])
        .output()
        .map_err(|e| AppError::Failed(format!("--peer: cannot run python3: {e}")))?;
    if !out.status.success() {
        return Err(AppError::Failed(format!(
            "--peer: {} sweep failed: {}",
            args.peer_path.display(),
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        )));
    }
    let mut seconds = 0.0;
    let mut tests = 0;
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: serde_json::Value =
            serde_json::from_str(line).map_err(|e| AppError::Failed(format!("--peer: unreadable output: {e}")))?;
        seconds += v["seconds"].as_f64().unwrap_or(f64::NAN);
        tests += v["samples"].as_u64().unwrap_or(0);
    }
    let rate = tests as f64 / seconds;
    Ok(SweepPeer {
        samples_per_cell: s,
        tests,
        seconds,
        tests_per_s: rate,
        speedup: paper_rate / rate,
        full_sweep_s: 513_000.0 / rate,
    })
}

fn sweep_bench(args: &BenchArgs, request: &gridmap::kernels::backend::BackendPolicy) -> Result<Vec<Entry>, AppError> {
    use gridmap::physics::sampling::Positions;
    use gridmap::analysis::sweep::SweepSpec;
    let grid = Grid::new(Length::from_um(5), Length::from_um(800), 2).map_err(super::error::failed)?;
    let paper = SweepSpec {
        particles: (2, 10),
        modes: (2, 20),
        samples: 3000,
        seed: 1,
        positions: Positions::Grid,
        hull: Hull::Strict,
        grid: grid.clone(),
    };
    let large = SweepSpec {
        particles: (60, 60),
        modes: (600, 600),
        samples: 1000,
        positions: Positions::Continuous,
        ..paper.clone()
    };
    let backends = bench_backends(request)?;
    let mut rows = Vec::new();
    let mut paper_rate = f64::NAN;
    for (name, backend) in &backends {
        let rate = time_sweeps(name, backend, &paper, &large, args.repeat, &mut rows)?;
        if name == "cpu" {
            paper_rate = rate;
        }
    }
    let peer = if args.peer {
        Some(run_sweep_peer(args, paper_rate)?)
    } else {
        None
    };
    let lp_peer = if args.peer { run_lp_peer(args)? } else { Vec::new() };
    let report = SweepReport {
        machine: machine(),
        threads: rayon::current_num_threads(),
        rows,
        peer,
        lp_peer,
    };
    let mut entries = entries_of(
        report
            .rows
            .iter()
            .map(|r| (r.workload.as_str(), r.seconds, r.tests_per_s)),
        "tests",
    );
    if let Some(p) = &report.peer {
        entries.push(Entry {
            engine: "peer".into(),
            what: "paper sweep p=2..10, N=2..20, 3000 grid samples (threshold search)".into(),
            seconds: p.full_sweep_s,
            rate: p.tests_per_s,
            unit: "tests",
        });
    }
    for l in &report.lp_peer {
        // Its rate per test, its time scaled to the workload's sample count.
        let samples = if l.workload == LP_PEER_LARGE { 1000.0 } else { 10_000.0 };
        entries.push(Entry {
            engine: "peer".into(),
            what: l.workload.into(),
            seconds: l.ms_per_test * 1e-3 * samples,
            rate: 1e3 / l.ms_per_test,
            unit: "tests",
        });
    }
    if args.json {
        super::print_json(&report)?;
    } else {
        print_sweep_report(&report)?;
    }
    Ok(entries)
}

fn print_sweep_report(report: &SweepReport) -> Result<(), AppError> {
    say!(
        "gridmap bench --suite sweep on {} ({} threads)",
        report.machine,
        report.threads
    );
    let width = report.rows.iter().map(|r| r.workload.len()).max().unwrap_or(40);
    say!(
        "{:<width$} {:>10} {:>10} {:>12} {:>12} {:>10}",
        "workload",
        "tests",
        "seconds",
        "tests/s",
        "controllable",
        "layout"
    );
    for r in &report.rows {
        say!(
            "{:<width$} {:>10} {:>10.3} {:>12.3e} {:>12} {:>10}",
            r.workload,
            r.tests,
            r.seconds,
            r.tests_per_s,
            r.controllable,
            r.layout.map_or("-", |l| l.name())
        );
    }
    if let Some(p) = &report.peer {
        say!(
            "python peer (scipy HiGHS per test, paper sweep with {} samples per (p, N)): {} tests in {:.2} s = {:.3e} tests/s; \
             the whole sweep would take it {:.0} s; gridmap's threshold search is {:.0}x its tests per second",
            p.samples_per_cell,
            p.tests,
            p.seconds,
            p.tests_per_s,
            p.full_sweep_s,
            p.speedup
        );
    }
    for l in &report.lp_peer {
        let cpu = report
            .rows
            .iter()
            .find(|r| r.workload == format!("cpu: {}", l.workload))
            .map_or(f64::NAN, |r| 1e3 * r.seconds / r.tests as f64);
        say!(
            "LP peer (HiGHS dual simplex via highspy, 1 thread), {}: {:.3} ms/test on {} samples, {:.0} iterations/test; \
             gridmap's CPU path {:.3} ms/test on {} threads: {:.1}x per core",
            l.workload,
            l.ms_per_test,
            l.samples,
            l.iterations_per_test,
            cpu,
            report.threads,
            l.ms_per_test / (cpu * report.threads as f64)
        );
    }
    Ok(())
}

/// Steering on the CPU: the median time of one controller decision (lp, one thread: the margin
/// and the LP at a random state toward a random target, as `gridmap controller` answers a
/// request, without the JSON), and the wall time of a 1,000-trial p = 2 study on every thread.
fn steer_bench(args: &BenchArgs) -> Result<Vec<Entry>, AppError> {
    use gridmap::physics::sampling::{Positions, continuous_point};
    use gridmap::steer::Model;
    use gridmap::steer::policy::{Controller, Policy};
    use gridmap::steer::simulate::{Mixing, Noise, Setup};
    use gridmap::steer::trials::{Study, Targets, run_cell};
    let failed = |e: &dyn std::fmt::Display| AppError::Failed(format!("steering benchmark failed: {e}"));
    let mut entries = Vec::new();
    for (p, n, decisions) in [(2usize, 10u32, 2000usize), (60, 600, 40)] {
        let physics = gridmap::physics::model::Physics::with_defaults(p, n as usize).map_err(|e| failed(&e))?;
        let modes = ModeSet::first(n).map_err(|e| failed(&e))?;
        let mut c = Controller::new(Model::ideal(&physics, &modes), Policy::Lp, 0.2);
        // Independent random states (every LP starts cold), then a tracked path: each state
        // 0.5 um from the last along the line to the target, as a tracking loop sees them
        // (the LP starts from the last basis).
        let (mut x, mut t) = (vec![0.0; p], vec![0.0; p]);
        let mut velocities = vec![0.0; p * n as usize];
        let mut ws = gridmap::kernels::lp::interior_nd_certified::Workspace::new();
        let (mut cold, mut warm, mut margin) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..decisions as u64 {
            continuous_point(11, p, k, &mut x);
            continuous_point(12, p, k, &mut t);
            let (xu, tu): (Vec<f64>, Vec<f64>) = (
                x.iter().map(|v| v * 800.0).collect(),
                t.iter().map(|v| v * 800.0).collect(),
            );
            c.reset();
            let start = Instant::now();
            std::hint::black_box(c.decide(&xu, &tu, None));
            cold.push(start.elapsed());
            c.model.velocities(&xu, &mut velocities);
            let start = Instant::now();
            std::hint::black_box(gridmap::kernels::lp::interior_nd_certified::classify(
                &velocities,
                p,
                n as usize,
                gridmap::kernels::lp::interior_nd_certified::MarginMode::Verdict,
                false,
                &mut ws,
            ));
            margin.push(start.elapsed());
        }
        continuous_point(11, p, 0, &mut x);
        continuous_point(12, p, 0, &mut t);
        let (mut xu, tu): (Vec<f64>, Vec<f64>) = (
            x.iter().map(|v| v * 800.0).collect(),
            t.iter().map(|v| v * 800.0).collect(),
        );
        c.reset();
        for _ in 0..decisions {
            let start = Instant::now();
            std::hint::black_box(c.decide(&xu, &tu, None));
            warm.push(start.elapsed());
            let dist = xu.iter().zip(&tu).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            for (a, b) in xu.iter_mut().zip(&tu) {
                *a += 0.5 * (b - *a) / dist.max(0.5);
            }
        }
        for (what, v) in [
            ("controller decision, independent states", cold),
            ("controller decision, along a tracked path", warm),
            ("of which the margin (independent states)", margin),
        ] {
            let m = median(v).as_secs_f64();
            entries.push(Entry {
                engine: "cpu".into(),
                what: format!("{what}, p={p}, N={n}, lp, 1 thread (median of {decisions})"),
                seconds: m,
                rate: 1.0 / m,
                unit: "decisions",
            });
        }
    }
    let physics = gridmap::physics::model::Physics::with_defaults(2, 5).map_err(|e| failed(&e))?;
    let model = Model::ideal(&physics, &ModeSet::first(5).map_err(|e| failed(&e))?);
    let study = Study {
        setup: Setup {
            step_s: 0.2,
            substep_s: 0.02,
            mixing: Mixing::Multiplex,
            tolerance_um: 5.0,
            timeout_s: 600.0,
            noise: Noise::default(),
        },
        positions: Positions::Continuous,
        grid: Grid::new(Length::from_um(5), Length::from_um(800), 2).map_err(super::error::failed)?,
        targets: Targets::SameSide,
        seed: 1,
        trials: 1000,
    };
    let (t, cell) = time(args.repeat, || {
        run_cell(&study, &model, &model, Policy::Lp, (0, 1000), &|_| {})
    });
    entries.push(Entry {
        engine: "cpu".into(),
        what: format!(
            "steering study, p=2, N=5, 1,000 trials, lp, {} threads (S = {:.3})",
            rayon::current_num_threads(),
            cell.successes as f64 / 1000.0
        ),
        seconds: t.as_secs_f64(),
        rate: 1000.0 / t.as_secs_f64(),
        unit: "trials",
    });
    if !args.json {
        for e in &entries {
            say!("{}: {} ({:.3e} {}/s)", e.what, short_time(e.seconds), e.rate, e.unit);
        }
    }
    Ok(entries)
}
