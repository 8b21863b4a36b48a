//! The grid suite: the paper grid and a large grid on every backend, fields read and
//! mapped, the process as a user runs it, and the Python peer on the paper grid.

use super::*;

pub(super) fn grid_bench(
    args: &BenchArgs,
    request: &gridmap::kernels::backend::BackendPolicy,
) -> Result<Vec<Entry>, AppError> {
    let h = Length::from_um(800);
    let paper = Grid::new(Length::from_um(5), h, 2).map_err(crate::cli::error::failed)?;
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
        crate::cli::print_json(&report)?;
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
