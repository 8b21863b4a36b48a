//! The sweep suite: the paper's sampled sweep and the large n-dimensional workloads on every
//! backend, with the Python peer and the HiGHS LP peer beside them.

use super::*;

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
        crate::cli::note(&format!(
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
    use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep, run_wendel_certified};
    let mut sweep_row = |what: &str, spec: &SweepSpec, method: Method, repeat: u32| -> Result<f64, AppError> {
        if let Err(why) = backend.nd_fits(spec.particles.1, spec.modes.1) {
            crate::cli::note(&format!("skipping {what} on {name}: {why}"));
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
        crate::cli::note(&format!("skipping wendel p=30, N=64 on {name}: {why}"));
        return Ok(rate);
    }
    let what = "wendel p=30, N=64, 10^5 sets";
    let layout = backend.nd_layout(30, 64);
    let sets = software_share(backend, layout, 100_000, name, what);
    let (t, counts) = time(1, || {
        run_wendel_certified(backend, 30, 64, sets, 1, &|_| {}).map(|c| c.classes)
    });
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

pub(super) fn sweep_bench(
    args: &BenchArgs,
    request: &gridmap::kernels::backend::BackendPolicy,
) -> Result<Vec<Entry>, AppError> {
    use gridmap::analysis::sweep::SweepSpec;
    use gridmap::physics::sampling::Positions;
    let grid = Grid::new(Length::from_um(5), Length::from_um(800), 2).map_err(crate::cli::error::failed)?;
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
        crate::cli::print_json(&report)?;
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
