//! `gridmap bench`: times the paper grid and a large grid on this machine, side by side in
//! one run, and optionally the Python peer (`shared/peers/paper_method.py`, scipy Delaunay)
//! on the paper grid. Medians of repeated runs; ratios are within this one run.

use super::AppError;
use super::args::BenchArgs;
use crate::analysis::{Visit, run_map};
use crate::backend::Backend;
use crate::class::Hull;
use crate::grid::Grid;
use crate::model::ModeSet;
use crate::units::Length;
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

pub fn bench_command(args: &BenchArgs, request: &super::BackendRequest) -> Result<(), AppError> {
    let h = Length::from_um(800);
    let paper = Grid::new(Length::from_um(5), h, 2).map_err(AppError::Failed)?;
    let large = Grid::new(args.large_spacing, h, 2)
        .map_err(|why| AppError::Usage(format!("--large-spacing {}: {why}", args.large_spacing)))?;
    if large.points > 20_000 {
        return Err(AppError::Usage(format!(
            "--large-spacing {}: a {} x {} grid is too large to benchmark",
            args.large_spacing, large.points, large.points
        )));
    }
    // The CPU path always; a GPU adapter too when one opens (software ones included: the
    // point is to measure them), unless --backend cpu.
    let mut backends = vec![("cpu".to_string(), Backend::Cpu)];
    if request.choice != super::args::BackendChoice::Cpu {
        match crate::backend::GpuBackend::open(request.adapter.as_deref(), true) {
            Ok(g) => backends.push((
                format!("gpu {}", g.ctx.adapter.name.split(' ').next().unwrap_or("")),
                Backend::Gpu(std::sync::Arc::new(g)),
            )),
            Err(why) if request.choice == super::args::BackendChoice::Gpu => {
                return Err(AppError::Failed(format!("--backend gpu: {why}")));
            }
            Err(why) => super::note(&format!("benchmarking the CPU path only: {why}")),
        }
    }
    let mut rows = Vec::new();
    let mut run = |name: String, backend: &Backend, grid: &Grid, n: u32, visit: Visit, repeat: u32| -> f64 {
        let modes = ModeSet::first(n).expect("valid mode count");
        let (t, out) = time(repeat, || {
            run_map(backend, grid, &modes, visit, &|_| {}).expect("benchmark run")
        });
        let cells = out.counts.total();
        rows.push(Row {
            workload: name,
            cells,
            median_s: t.as_secs_f64(),
            cells_per_s: cells as f64 / t.as_secs_f64(),
            closed: out.counts.controllable(Hull::Closed),
        });
        t.as_secs_f64()
    };
    let small_repeat = args.repeat.max(5) * 20;
    let mut paper_s = f64::NAN;
    let p = large.points;
    for (name, backend) in &backends {
        let all = Visit::Counts { fold: false };
        let fold = Visit::Counts { fold: true };
        let s = run(
            format!("{name}: paper grid 159^2, N=5, counts, all cells"),
            backend,
            &paper,
            5,
            all,
            small_repeat,
        );
        if name == "cpu" {
            paper_s = s;
        }
        run(
            format!("{name}: paper grid 159^2, N=5, counts, 8-fold"),
            backend,
            &paper,
            5,
            fold,
            small_repeat,
        );
        run(
            format!("{name}: paper grid 159^2, N=5, per-cell classes"),
            backend,
            &paper,
            5,
            Visit::Classes,
            small_repeat,
        );
        for n in [5u32, 20] {
            run(
                format!("{name}: {p}^2 grid, N={n}, counts, all cells"),
                backend,
                &large,
                n,
                all,
                args.repeat,
            );
            if large.is_symmetric() {
                run(
                    format!("{name}: {p}^2 grid, N={n}, counts, 8-fold"),
                    backend,
                    &large,
                    n,
                    fold,
                    args.repeat,
                );
            }
        }
    }
    // The whole process, as a user runs it.
    let exe = std::env::current_exe().map_err(|e| AppError::Failed(format!("cannot find the gridmap binary: {e}")))?;
    for (name, extra) in [
        ("process: gridmap --modes 5 --json", vec![]),
        ("process: ... -o map.png", vec!["-o".to_string()]),
    ] {
        let dir = std::env::temp_dir().join(format!("gridmap-bench-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let png = dir.join("map.png");
        let (t, ok) = time(small_repeat / 4, || {
            let mut cmd = Command::new(&exe);
            cmd.args(["--modes", "5", "--json", "--backend", "cpu"]);
            if !extra.is_empty() {
                cmd.arg("-o").arg(&png);
            }
            cmd.output().map(|o| o.status.success()).unwrap_or(false)
        });
        let _ = std::fs::remove_dir_all(&dir);
        if !ok {
            return Err(AppError::Failed(format!("benchmark run of {} failed", exe.display())));
        }
        rows.push(Row {
            workload: name.into(),
            cells: paper.points * paper.points,
            median_s: t.as_secs_f64(),
            cells_per_s: (paper.points * paper.points) as f64 / t.as_secs_f64(),
            closed: rows[0].closed,
        });
    }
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
    if args.json {
        println!("{}", serde_json::to_string(&report).expect("report serialises"));
        return Ok(());
    }
    println!("gridmap bench on {} ({} threads)", report.machine, report.threads);
    let width = report.rows.iter().map(|r| r.workload.len()).max().unwrap_or(40);
    println!(
        "{:<width$} {:>12} {:>12} {:>14}",
        "workload", "cells", "median", "cells/s"
    );
    for r in &report.rows {
        println!(
            "{:<width$} {:>12} {:>10.3}ms {:>14.3e}",
            r.workload,
            r.cells,
            r.median_s * 1e3,
            r.cells_per_s
        );
    }
    println!("peak resident memory: {:.1} MB", report.peak_rss_mb);
    if let Some(p) = &report.peer {
        println!(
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
