//! `gridmap sweep`, `gridmap merge` and `gridmap wendel`: the sampled analyses.

use super::args::{MergeArgs, SweepArgs, WendelArgs};
use super::error::{AppError, usage};
use super::options::{field_error, grid};
use super::{Progress, check_outputs, open_backend, print_json, run_job, say, write_figure, write_file};
use crate::cli::preflight::{Format, OutputPlan};
use gridmap::analysis::sweep::{
    Method, SweepKey, SweepPart, SweepRecord, SweepSpec, WendelReport, merge_parts, run_sweep_on, shard_range,
};
use gridmap::field::Field;
use gridmap::kernels::backend::{Backend, BackendPolicy};
use gridmap::output::csv;
use gridmap::output::figure::thousands;
use gridmap::output::sweep_png;
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::Positions;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

pub(crate) fn spec_of(args: &SweepArgs) -> Result<SweepSpec, AppError> {
    Ok(SweepSpec {
        particles: args.particles,
        modes: args.modes,
        samples: args.samples,
        seed: args.seed,
        positions: args.positions,
        hull: args.space.grid.hull,
        grid: grid(&args.space.grid.spacing, &args.space.channel, 2)?,
    })
}

fn print_table(records: &[SweepRecord], header: &str) -> Result<(), AppError> {
    say!("{header}");
    say!(
        "{:>4} {:>5} {:>9} {:>13} {:>8}   {:<17}",
        "p",
        "N",
        "samples",
        "controllable",
        "%",
        "95 % Wilson (%)"
    );
    for r in records {
        say!(
            "{:>4} {:>5} {:>9} {:>13} {:>8.2}   {:>6.2} .. {:>6.2}",
            r.particles,
            r.modes,
            r.samples,
            r.controllable,
            r.percent,
            r.wilson_low,
            r.wilson_high
        );
    }
    Ok(())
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
        write_figure(path, sweep_png::sweep_figure(records, &plot_note(key)))?;
    }
    if let Some(path) = csv_path {
        write_file(path, |w| csv::write_sweep(records, w))?;
    }
    Ok(())
}

/// The work of `samples` samples per p of a sweep, in LP-sized units: a search costs about
/// log2(range) + 1 tests of p x N (every N with `direct`).
pub(crate) fn sweep_work(spec: &SweepSpec, samples: u64, direct: bool) -> f64 {
    let ps = (spec.particles.1 - spec.particles.0 + 1) as u64;
    let ns = (spec.modes.1 - spec.modes.0 + 1) as f64;
    let lps = if direct { ns } else { ns.log2().ceil() + 1.0 };
    let mean_p = (spec.particles.0 + spec.particles.1) as f64 / 2.0;
    (samples * ps) as f64 * lps * mean_p * spec.modes.1 as f64 * 20.0
}

/// What a sweep refuses before any work: a part with a table or JSON, unwritable or clashing
/// outputs, more parts than samples.
pub(crate) fn check_sweep_options(args: &SweepArgs, spec: &SweepSpec) -> Result<(), AppError> {
    if let Some((k, m)) = args.shard {
        for (flag, given) in [("--csv", args.csv.is_some()), ("--json", args.space.grid.json)] {
            if given {
                return Err(usage(
                    flag,
                    format!("with --shard {k}/{m}"),
                    "a part holds counts only: give it to the merged result (`gridmap merge PARTS -o result.json --csv t.csv`)",
                ));
            }
        }
    }
    let ps = (spec.particles.1 - spec.particles.0 + 1) as u64;
    let ns = (spec.modes.1 - spec.modes.0 + 1) as u64;
    // A CSV row is at most about 120 bytes.
    let mut plan = OutputPlan::new();
    // -o is the plot, or with --shard the part's JSON.
    let format = if args.shard.is_some() {
        Format::Stream
    } else {
        Format::Figure
    };
    plan.output_as("--output", args.output.as_deref(), format).output_opt(
        "--csv",
        args.csv.as_deref(),
        Some(120 * (ps * ns + 1)),
    );
    check_outputs(&plan)?;
    let (k, m) = args.shard.unwrap_or((1, 1));
    if m > spec.samples {
        return Err(usage(
            "--shard",
            format!("{k}/{m}"),
            format!("more parts than samples ({})", spec.samples),
        ));
    }
    Ok(())
}

/// The field of `--field`, checked for the sweep's modes and positions before any work.
pub(crate) fn sweep_field(args: &SweepArgs, spec: &SweepSpec) -> Result<Field, AppError> {
    let field = args.space.field.field(None)?;
    let modes = ModeSet::first(spec.modes.1).map_err(|e| usage("--modes", spec.modes.1, e))?;
    let checked = match spec.positions {
        Positions::Grid => field.check_grid(&spec.grid, &modes),
        Positions::Continuous => field.check_channel(spec.grid.height.micrometers(), spec.modes.1),
    };
    checked.map_err(|e| field_error(&args.space.field, e))?;
    Ok(field)
}

pub fn sweep_command(args: &SweepArgs, policy: &BackendPolicy) -> Result<(), AppError> {
    let spec = spec_of(args)?;
    check_sweep_options(args, &spec)?;
    let (k, m) = args.shard.unwrap_or((1, 1));
    let range = shard_range(spec.samples, k, m);
    let ps = (spec.particles.1 - spec.particles.0 + 1) as u64;
    let ns = (spec.modes.1 - spec.modes.0 + 1) as f64;
    let samples_here = range.1 - range.0;
    let work = sweep_work(&spec, samples_here, args.direct);
    let method = if args.direct { Method::Direct } else { Method::Threshold };
    let field = sweep_field(args, &spec)?;
    let backend = open_backend(policy, work / 20.0)?;
    let start = Instant::now();
    let (counts, backend) = run_job(policy, backend, |b| {
        let bar = Progress::new(samples_here * ps, work, "gridmap sweep", "samples");
        run_sweep_on(b, &spec, &field, range, method, &|n| bar.tick(n))
    })?;
    let elapsed = start.elapsed();
    if let (Some((k, m)), Some(path)) = (args.shard, &args.output) {
        let mut part = SweepPart::new(&spec, (k, m), &counts);
        part.sweep = SweepKey::on(&spec, &field);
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
    let key = SweepKey::on(&spec, &field);
    let records: Vec<SweepRecord> = counts.iter().map(|c| SweepRecord::new(&spec, c)).collect();
    write_outputs(&records, &key, args.output.as_deref(), args.csv.as_deref())?;
    if args.space.grid.json {
        return print_json(&records);
    }
    print_table(&records, &header_of(&key))?;
    print_uncertain(&records)?;
    let tests = samples_here * ps * ns as u64;
    say!(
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
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// A line naming the (p, N) cells with uncertain verdicts, where there are any.
fn print_uncertain(records: &[SweepRecord]) -> Result<(), AppError> {
    let cells: Vec<String> = records
        .iter()
        .filter(|r| r.uncertain.is_some_and(|u| u > 0))
        .map(|r| format!("p={} N={}: {}", r.particles, r.modes, r.uncertain.unwrap_or(0)))
        .collect();
    if !cells.is_empty() {
        say!(
            "uncertain verdicts (no certificate verified; counted by the floating-point verdict): {}",
            cells.join(", ")
        );
    }
    Ok(())
}

pub fn merge_command(args: &MergeArgs) -> Result<(), AppError> {
    let mut plan = OutputPlan::new();
    plan.output("--output", &args.output, None)
        .output_opt("--csv", args.csv.as_deref(), None)
        .figure_opt("--plot", args.plot.as_deref());
    for part in &args.parts {
        plan.input("PARTS", part);
    }
    check_outputs(&plan)?;
    let mut texts = Vec::new();
    for path in &args.parts {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| usage("PARTS", &name, format!("cannot read it: {e}")))?;
        texts.push((name, text));
    }
    if let Some(done) = super::steer::merge_trials(args, &texts) {
        return done;
    }
    let mut parts = Vec::new();
    for (name, text) in texts {
        let part = SweepPart::from_json(&text).map_err(|why| usage("PARTS", &name, why))?;
        parts.push((name, part));
    }
    let (key, counts) = merge_parts(&parts).map_err(|why| AppError::Usage(format!("merge: {why}")))?;
    let spec = key.spec().map_err(|why| usage("PARTS", &key.spacing, why))?;
    let records: Vec<SweepRecord> = counts.iter().map(|c| SweepRecord::new(&spec, c)).collect();
    write_file(&args.output, |w| {
        serde_json::to_writer(&mut *w, &records).map_err(std::io::Error::other)?;
        writeln!(w)
    })?;
    write_outputs(&records, &key, args.plot.as_deref(), args.csv.as_deref())?;
    print_table(
        &records,
        &format!("{} (merged from {} parts)", header_of(&key), parts.len()),
    )?;
    print_uncertain(&records)?;
    for path in [Some(&args.output), args.csv.as_ref(), args.plot.as_ref()]
        .into_iter()
        .flatten()
    {
        say!("wrote {}", path.display());
    }
    Ok(())
}

pub fn wendel_command(args: &WendelArgs, policy: &BackendPolicy) -> Result<(), AppError> {
    let (p, n) = (args.particles as usize, args.modes as usize);
    let work = args.samples as f64 * (p * n) as f64 * 20.0;
    let backend = open_backend(policy, work / 20.0)?;
    let start = Instant::now();
    let (counts, backend) = run_job(policy, backend, |b| {
        let bar = Progress::new(args.samples, work, "gridmap wendel", "sets");
        gridmap::analysis::sweep::run_wendel_certified(b, p, n, args.samples, args.seed, &|k| bar.tick(k))
    })?;
    let s = WendelReport::new(
        (args.particles, args.modes),
        (args.samples, args.seed),
        &counts.classes,
        &backend,
        start.elapsed(),
    )
    .with_uncertain(counts.uncertain);
    if args.json {
        return print_json(&s);
    }
    say!(
        "gridmap wendel: {} sets of {n} Gaussian vectors in R^{p} (seed {})",
        thousands(args.samples),
        args.seed
    );
    say!(
        "  positively spanning: {} = {:.5}  (95 % Wilson {:.5} .. {:.5})",
        thousands(s.interior),
        s.measured,
        s.wilson_low,
        s.wilson_high
    );
    say!(
        "  Wendel's exact value: {:.5}  ({})",
        s.exact,
        if s.within {
            "inside the interval"
        } else {
            "OUTSIDE the interval"
        }
    );
    say!(
        "  boundary {}, outside {}, degenerate {}; {:.1} ms, {:.3e} tests/s, {}",
        s.boundary,
        s.outside,
        s.degenerate,
        s.elapsed_ms,
        s.tests_per_second,
        backend_words(&backend)
    );
    if let Some(u) = s.uncertain {
        say!("  uncertain (no certificate verified, counted above by the floating-point verdict): {u}");
    }
    Ok(())
}

/// "cpu (2 threads)" or "gpu llvmpipe (...) (vulkan), f64, margin tolerance 1e-9".
fn backend_words(backend: &Backend) -> String {
    let info = backend.info();
    match (&info.adapter, info.threads) {
        (Some(a), _) => format!(
            "gpu {a} ({}), {}, margin tolerance {:e}",
            info.wgpu_backend.as_deref().unwrap_or("?"),
            info.precision,
            backend.margin_tol()
        ),
        (None, t) => format!("cpu ({} threads)", t.unwrap_or(1)),
    }
}
