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

mod grid;
mod steer;
mod sweep;

use grid::grid_bench;
use steer::steer_bench;
use sweep::sweep_bench;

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
