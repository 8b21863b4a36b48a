//! `gridmap sweep`, `gridmap merge` and `gridmap wendel`: the sampled analyses.

use super::args::{MergeArgs, SweepArgs, WendelArgs};
use super::{AppError, BackendRequest, check_output, progress_bar, usage, write_file};
use crate::backend::Backend;
use crate::class::Class;
use crate::grid::Grid;
use crate::output::figure::{thousands, write_png};
use crate::output::{csv, sweep_png};
use crate::sampling::Positions;
use crate::statistics::{Z_95, wendel_probability, wilson_interval};
use crate::sweep::{
    Method, SweepCount, SweepKey, SweepPart, SweepRecord, SweepSpec, merge_parts, run_sweep, shard_range,
};
use crate::units::Length;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

fn spec_of(args: &SweepArgs) -> Result<SweepSpec, AppError> {
    let g = &args.grid;
    let grid = Grid::new(g.spacing, g.height, 2).map_err(|why| usage("--spacing", g.spacing, why))?;
    Ok(SweepSpec {
        particles: args.particles,
        modes: args.modes,
        samples: args.samples,
        seed: args.seed,
        positions: args.positions,
        hull: g.hull,
        grid,
    })
}

fn print_table(records: &[SweepRecord], header: &str) {
    println!("{header}");
    println!(
        "{:>4} {:>5} {:>9} {:>13} {:>8}   {:<17}",
        "p", "N", "samples", "controllable", "%", "95 % Wilson (%)"
    );
    for r in records {
        println!(
            "{:>4} {:>5} {:>9} {:>13} {:>8.2}   {:>6.2} .. {:>6.2}",
            r.particles, r.modes, r.samples, r.controllable, r.percent, r.wilson_low, r.wilson_high
        );
    }
}

fn header_of(key: &SweepKey) -> String {
    let at = match key.positions {
        Positions::Grid => format!("from the {} grid (height {})", key.spacing, key.height),
        Positions::Continuous => "uniform in ]0, H[ per coordinate".to_string(),
    };
    format!(
        "gridmap sweep: {} samples per (p, N) {at}, seed {}, {} hull",
        thousands(key.samples),
        key.seed,
        key.hull.name()
    )
}

fn plot_note(key: &SweepKey) -> String {
    format!(
        "{} samples, {} positions, seed {}",
        thousands(key.samples),
        key.positions.name(),
        key.seed
    )
}

fn write_outputs(
    records: &[SweepRecord],
    key: &SweepKey,
    plot: Option<&Path>,
    csv_path: Option<&Path>,
) -> Result<(), AppError> {
    if let Some(path) = plot {
        let img = sweep_png::sweep_figure(records, &plot_note(key)).map_err(|e| AppError::Failed(e.to_string()))?;
        write_file(path, |w| write_png(&img, w))?;
    }
    if let Some(path) = csv_path {
        write_file(path, |w| csv::write_sweep(records, w))?;
    }
    Ok(())
}

pub fn sweep_command(args: &SweepArgs, request: &BackendRequest) -> Result<(), AppError> {
    let spec = spec_of(args)?;
    check_output("--output", &args.output)?;
    check_output("--csv", &args.csv)?;
    let (k, m) = args.shard.unwrap_or((1, 1));
    if m > spec.samples {
        return Err(usage(
            "--shard",
            format!("{k}/{m}"),
            format!("more parts than samples ({})", spec.samples),
        ));
    }
    let range = shard_range(spec.samples, k, m);
    let ps = (spec.particles.1 - spec.particles.0 + 1) as u64;
    let ns = (spec.modes.1 - spec.modes.0 + 1) as f64;
    let samples_here = range.1 - range.0;
    // Work in LP-sized units: a search costs about log2(range) + 1 tests of p x N.
    let lps = if args.direct { ns } else { ns.log2().ceil() + 1.0 };
    let mean_p = (spec.particles.0 + spec.particles.1) as f64 / 2.0;
    let work = (samples_here * ps) as f64 * lps * mean_p * spec.modes.1 as f64 * 20.0;
    let method = if args.direct { Method::Direct } else { Method::Threshold };
    let backend = request.open(work / 20.0)?;
    let start = Instant::now();
    let (counts, backend) = request.run(backend, |b| {
        let bar = progress_bar(samples_here * ps, work, "sampling");
        let tick = |n: u64| {
            if let Some(b) = &bar {
                b.inc(n)
            }
        };
        let out = run_sweep(b, &spec, range, method, &tick);
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        out
    })?;
    let elapsed = start.elapsed();
    let key = SweepKey::of(&spec);
    if let Some((k, m)) = args.shard {
        let part = SweepPart::new(&spec, (k, m), &counts);
        let path = args.output.as_ref().expect("clap requires -o with --shard");
        write_file(path, |w| {
            serde_json::to_writer(&mut *w, &part).map_err(std::io::Error::other)?;
            writeln!(w)
        })?;
        eprintln!(
            "wrote part {k}/{m} ({} samples per p) to {} in {:.1} s",
            thousands(samples_here),
            path.display(),
            elapsed.as_secs_f64()
        );
        return Ok(());
    }
    let records: Vec<SweepRecord> = counts.iter().map(|c| SweepRecord::new(&spec, c)).collect();
    write_outputs(&records, &key, args.output.as_deref(), args.csv.as_deref())?;
    if args.grid.json {
        println!("{}", serde_json::to_string(&records).expect("records serialise"));
    } else {
        print_table(&records, &header_of(&key));
        let tests = samples_here * ps * ns as u64;
        println!(
            "{} tests in {:.3} s ({:.3e} tests/s, {}, {})",
            thousands(tests),
            elapsed.as_secs_f64(),
            tests as f64 / elapsed.as_secs_f64().max(1e-9),
            backend_words(&backend),
            if args.direct {
                "one LP per test"
            } else {
                "threshold search per sample"
            }
        );
        for path in [&args.output, &args.csv].into_iter().flatten() {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

use std::io::Write;

pub fn merge_command(args: &MergeArgs) -> Result<(), AppError> {
    check_output("--output", &Some(args.output.clone()))?;
    check_output("--csv", &args.csv)?;
    check_output("--plot", &args.plot)?;
    let mut parts = Vec::new();
    for path in &args.parts {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| usage("PARTS", &name, format!("cannot read it: {e}")))?;
        let part: SweepPart = serde_json::from_str(&text).map_err(|e| {
            usage(
                "PARTS",
                &name,
                format!("not a part written by `gridmap sweep --shard`: {e}"),
            )
        })?;
        parts.push((name, part));
    }
    let (key, counts) = merge_parts(&parts).map_err(|why| AppError::Usage(format!("merge: {why}")))?;
    let spec = SweepSpec {
        particles: key.particles,
        modes: key.modes,
        samples: key.samples,
        seed: key.seed,
        positions: key.positions,
        hull: key.hull,
        grid: Grid::new(
            Length::parse(&key.spacing).map_err(|why| usage("PARTS", &key.spacing, why))?,
            Length::parse(&key.height).map_err(|why| usage("PARTS", &key.height, why))?,
            2,
        )
        .map_err(|why| usage("PARTS", &key.spacing, why))?,
    };
    let records: Vec<SweepRecord> = counts.iter().map(|c: &SweepCount| SweepRecord::new(&spec, c)).collect();
    write_file(&args.output, |w| {
        serde_json::to_writer(&mut *w, &records).map_err(std::io::Error::other)?;
        writeln!(w)
    })?;
    write_outputs(&records, &key, args.plot.as_deref(), args.csv.as_deref())?;
    print_table(
        &records,
        &format!("{} (merged from {} parts)", header_of(&key), parts.len()),
    );
    println!("wrote {}", args.output.display());
    Ok(())
}

/// `gridmap wendel --json` (keys fixed by the issue: measured, wilson_low, wilson_high, exact).
#[derive(Serialize)]
struct WendelSummary {
    particles: u32,
    modes: u32,
    samples: u64,
    seed: u64,
    interior: u64,
    boundary: u64,
    outside: u64,
    degenerate: u64,
    /// Share of the sets whose vectors positively span R^p (interior), in [0, 1].
    measured: f64,
    wilson_low: f64,
    wilson_high: f64,
    /// Wendel's exact probability.
    exact: f64,
    /// Whether the exact value lies in the 95 % interval.
    within: bool,
    elapsed_ms: f64,
    tests_per_second: f64,
    backend: crate::backend::BackendInfo,
    /// The margin band of the boundary class on that backend.
    margin_tol: f64,
}

pub fn wendel_command(args: &WendelArgs, request: &BackendRequest) -> Result<(), AppError> {
    let (p, n) = (args.particles as usize, args.modes as usize);
    let work = args.samples as f64 * (p * n) as f64 * 20.0;
    let backend = request.open(work / 20.0)?;
    let start = Instant::now();
    let (counts, backend) = request.run(backend, |b| {
        let bar = progress_bar(args.samples, work, "testing");
        let tick = |k: u64| {
            if let Some(b) = &bar {
                b.inc(k)
            }
        };
        let out = crate::sweep::run_wendel(b, p, n, args.samples, args.seed, &tick);
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        out
    })?;
    let elapsed = start.elapsed();
    let hits = counts.get(Class::Interior);
    let (lo, hi) = wilson_interval(hits, args.samples, Z_95);
    let exact = wendel_probability(args.particles, args.modes);
    let s = WendelSummary {
        particles: args.particles,
        modes: args.modes,
        samples: args.samples,
        seed: args.seed,
        interior: hits,
        boundary: counts.get(Class::Boundary),
        outside: counts.get(Class::Outside),
        degenerate: counts.get(Class::Degenerate),
        measured: hits as f64 / args.samples as f64,
        wilson_low: lo,
        wilson_high: hi,
        exact,
        within: lo <= exact && exact <= hi,
        elapsed_ms: elapsed.as_secs_f64() * 1e3,
        tests_per_second: args.samples as f64 / elapsed.as_secs_f64().max(1e-9),
        backend: backend.info_nd(),
        margin_tol: backend.margin_tol(),
    };
    if args.json {
        println!("{}", serde_json::to_string(&s).expect("summary serialises"));
        return Ok(());
    }
    println!(
        "gridmap wendel: {} sets of {n} Gaussian vectors in R^{p} (seed {})",
        thousands(args.samples),
        args.seed
    );
    println!(
        "  positively spanning: {} = {:.5}  (95 % Wilson {:.5} .. {:.5})",
        thousands(hits),
        s.measured,
        lo,
        hi
    );
    println!(
        "  Wendel's exact value: {exact:.5}  ({})",
        if s.within {
            "inside the interval"
        } else {
            "OUTSIDE the interval"
        }
    );
    println!(
        "  boundary {}, outside {}, degenerate {}; {:.1} ms, {:.3e} tests/s, {}",
        s.boundary,
        s.outside,
        s.degenerate,
        s.elapsed_ms,
        s.tests_per_second,
        backend_words(&backend)
    );
    Ok(())
}

/// "cpu (2 threads)" or "gpu llvmpipe (..., f64, margin tolerance 1e-9)".
fn backend_words(backend: &Backend) -> String {
    let info = backend.info();
    match (&info.adapter, info.threads) {
        (Some(a), _) => format!(
            "gpu {a}, {}, margin tolerance {:e}",
            info.precision,
            backend.margin_tol()
        ),
        (None, t) => format!("cpu ({} threads)", t.unwrap_or(1)),
    }
}
