//! `steer --trials`: a study of many start/target pairs per (p, N, policy), its shards
//! (`--shard K/M -o part.json`) and their merge, each part checked before anything is written.

use super::*;

/// What must match for parts of a study to merge: every flag that changes a number, each as
/// a plain value with its unit (these are what a refused merge prints).
fn study_key(args: &SteerArgs, physics_text: String, fields: String) -> BTreeMap<String, String> {
    let mut k = BTreeMap::new();
    let mut put = |name: &str, v: String| {
        k.insert(name.to_string(), v);
    };
    let range = |(a, b): (u32, u32)| format!("{a}-{b}");
    put("particles", range(args.particles));
    put("modes", range(args.modes));
    put("policy", policy_list(&args.control.policy));
    put("step_s", auto_text(args.control.step));
    put("substep_s", auto_text(args.substep));
    put("objective", args.control.objective.name().to_string());
    put("mixing", args.mixing.name().to_string());
    put("tolerance_um", args.tolerance.value.micrometers().to_string());
    put("timeout_s", args.timeout.to_string());
    put(
        "brownian",
        match args.brownian {
            OnOff::On => "on",
            OnOff::Off => "off",
        }
        .to_string(),
    );
    put("temperature_k", args.temperature.to_string());
    put("tracking_noise_um", args.tracking_noise.value.micrometers().to_string());
    put("seed", args.seed.to_string());
    put("trials", args.trials.unwrap_or(0).to_string());
    put("positions", args.positions.name().to_string());
    put("targets", args.targets.name().to_string());
    put("spacing_um", args.spacing.spacing.value.micrometers().to_string());
    put("physics", physics_text);
    put("fields", fields);
    k
}

/// The policies as the key writes them: their names, comma-separated, in the order given.
fn policy_list(policies: &[Policy]) -> String {
    policies.iter().map(|p| p.name()).collect::<Vec<_>>().join(",")
}

/// The device as the key writes it: plain values with their units, e.g. `height 800 um,
/// viscosity 0.00089 Pa s, radii 1, 2 um, contrast 0.17, 0.17, energy 10, 10, 10 J/m^3`.
fn physics_words(physics: &Physics) -> String {
    let list = |values: Vec<String>| values.join(", ");
    format!(
        "height {} um, viscosity {} Pa s, radii {} um, contrast {}, energy {} J/m^3",
        physics.height.micrometers_exact(),
        physics.viscosity,
        list(physics.particles.iter().map(|p| p.radius.micrometers_exact()).collect()),
        list(physics.particles.iter().map(|p| p.contrast.to_string()).collect()),
        list(physics.energy.iter().map(|e| e.to_string()).collect()),
    )
}

const PART_FORMAT: &str = "gridmap steer trials part";

/// A part file; one with a field this version does not know is refused (a merge would drop it).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrialPart {
    format: String,
    key: BTreeMap<String, String>,
    shard: (u64, u64),
    cells: Vec<Cell>,
}

pub(super) fn trials_command(args: &SteerArgs) -> Result<(), AppError> {
    let trials = args.trials.unwrap_or(1);
    let (p0, p1) = args.particles;
    let (n0, n1) = args.modes;
    let mut policies = args.control.policy.clone();
    policies.dedup();
    let mut plan = OutputPlan::new();
    // -o is the figure, or with --shard the part's JSON.
    let format = if args.shard.is_some() {
        Format::Stream
    } else {
        Format::Figure
    };
    plan.output_as("--output", args.output.as_deref(), format)
        .output_opt("--csv", args.csv.as_deref(), None);
    check_outputs(&plan)?;
    let range = match args.shard {
        Some((k, m)) => shard_range(trials, k, m),
        None => (0, trials),
    };
    let cells_total = (p1 - p0 + 1) as u64 * (n1 - n0 + 1) as u64 * policies.len() as u64;
    // The work, in cell-modes, for the progress's "under about a second": a trial takes
    // hundreds to thousands of decisions of p x N each (automatic steps at many modes are
    // microseconds, so the timeout over the step says nothing about it: a p = 60 / N = 600
    // study under SLURM printed no progress line in minutes).
    let bar = Progress::new(
        cells_total * (range.1 - range.0),
        (cells_total * (range.1 - range.0)) as f64 * f64::from(p1) * f64::from(n1) * 1e3,
        "gridmap steer",
        "trials",
    );
    let mut cells = Vec::new();
    let mut physics_text = String::new();
    let mut fields = String::new();
    for p in p0..=p1 {
        for n in n0..=n1 {
            let (physics, model, plant) = models(args, p as usize, n)?;
            if physics_text.is_empty() {
                physics_text = physics_words(&physics);
                fields = format!(
                    "{} / {}",
                    fingerprint(&args.control.field, &physics),
                    args.plant_field
                        .as_ref()
                        .map_or("same".to_string(), |f| f.display().to_string())
                );
            }
            let cell_setup = setup(args, &physics)?;
            let study = Study {
                setup: cell_setup,
                positions: args.positions,
                grid: grid(&args.spacing, &args.control.physics.channel, p as usize)?,
                targets: args.targets,
                seed: args.seed,
                objective: args.control.objective,
                trials,
            };
            for &policy in &policies {
                let cell = run_cell(&study, &model, &plant, policy, range, &|k| bar.tick(k));
                warn_outside_rule(cell.steps_outside_rule, &format!("p = {p}, N = {n}, {}", policy.name()));
                cells.push(cell);
            }
        }
    }
    drop(bar);
    if let Some((k, m)) = args.shard {
        // clap requires -o with --shard.
        let path = args.output.as_ref().expect("--shard requires --output");
        let part = TrialPart {
            format: PART_FORMAT.into(),
            key: study_key(args, physics_text, fields),
            shard: (k, m),
            cells,
        };
        write_file(path, |w| {
            serde_json::to_writer(&mut *w, &part).map_err(std::io::Error::other)?;
            writeln!(w)
        })?;
        say!(
            "wrote part {k} of {m} (trials {}..{}) to {}",
            range.0,
            range.1,
            path.display()
        );
        return Ok(());
    }
    let outputs = StudyOutputs {
        figure: args.output.as_deref(),
        csv: args.csv.as_deref(),
        json: if args.json { Json::Stdout } else { Json::None },
    };
    finish_study(&cells, outputs, &format!("{trials} trials per row"))
}

fn fingerprint(field: &FieldArgs, physics: &Physics) -> String {
    match field.field(Some(physics)) {
        Ok(Field::Tabulated(t)) => t.fingerprint(),
        _ => "ideal".to_string(),
    }
}

#[derive(Serialize)]
struct StudyReport<'a> {
    cells: &'a [CellReport],
    /// Pearson's r of S against R over the rows, per policy.
    correlation_s_r: BTreeMap<&'static str, Option<f64>>,
}

/// Where a study's results go: the figure, the table, the JSON (stdout, or a file for merge).
struct StudyOutputs<'a> {
    figure: Option<&'a std::path::Path>,
    csv: Option<&'a std::path::Path>,
    json: Json<'a>,
}

enum Json<'a> {
    None,
    Stdout,
    File(&'a std::path::Path),
}

fn finish_study(cells: &[Cell], outputs: StudyOutputs, what: &str) -> Result<(), AppError> {
    let (output, csv) = (outputs.figure, outputs.csv);
    let reports: Vec<CellReport> = cells.iter().map(CellReport::new).collect();
    let mut corr = BTreeMap::new();
    for policy in [Policy::Lp, Policy::Greedy] {
        let pairs: Vec<(f64, f64)> = reports
            .iter()
            .filter(|r| r.cell.policy == policy)
            .map(|r| (r.controllable, r.success))
            .collect();
        if !pairs.is_empty() {
            corr.insert(policy.name(), correlation(&pairs));
        }
    }
    if let Some(path) = csv {
        write_file(path, |w| {
            writeln!(
                w,
                "particles,modes,policy,trials,successes,S,S_lo,S_hi,controllable_starts,R,R_lo,R_hi,one_minus_p_over_n,stuck,mean_success_time_s"
            )?;
            for r in &reports {
                let c = &r.cell;
                writeln!(
                    w,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    c.particles,
                    c.modes,
                    c.policy.name(),
                    c.trials,
                    c.successes,
                    r.success,
                    r.success_ci95.0,
                    r.success_ci95.1,
                    c.controllable_starts,
                    r.controllable,
                    r.controllable_ci95.0,
                    r.controllable_ci95.1,
                    r.one_minus_p_over_n,
                    c.stuck,
                    r.mean_success_time_s.map_or(String::new(), |t| t.to_string())
                )?;
            }
            Ok(())
        })?;
    }
    if let Some(path) = output {
        let notes: Vec<String> = corr
            .iter()
            .map(|(p, r)| format!("r(S, R), {p}: {}", r.map_or("n/a".into(), |r| format!("{r:.3}"))))
            .chain([what.to_string()])
            .collect();
        write_figure(path, trials_figure(&reports, "steering trials", &notes))?;
    }
    let report = StudyReport {
        cells: &reports,
        correlation_s_r: corr.clone(),
    };
    match outputs.json {
        Json::Stdout => return print_json(&report),
        // The merged result: the same line `--json` prints for the unsharded study.
        Json::File(path) => write_file(path, |w| {
            serde_json::to_writer(&mut *w, &report).map_err(std::io::Error::other)?;
            writeln!(w)
        })?,
        Json::None => {}
    }
    say!(
        "steering trials ({what}); S: success rate, R: locally controllable share of the starts, 95 % Wilson intervals"
    );
    say!("   p     N  policy  trials         S [95 % CI]          R [95 % CI]   1-p/N  stuck  mean time (s)");
    for r in &reports {
        let c = &r.cell;
        say!(
            "{:>4}  {:>4}  {:<6}  {:>6}  {:>6.3} [{:.3}, {:.3}]  {:>6.3} [{:.3}, {:.3}]  {:>6.3}  {:>5}  {}",
            c.particles,
            c.modes,
            c.policy.name(),
            c.trials,
            r.success,
            r.success_ci95.0,
            r.success_ci95.1,
            r.controllable,
            r.controllable_ci95.0,
            r.controllable_ci95.1,
            r.one_minus_p_over_n,
            c.stuck,
            r.mean_success_time_s.map_or("-".into(), |t| format!("{t:.1}"))
        );
    }
    for (p, r) in &corr {
        say!(
            "correlation of S with R over the rows, {p}: {}",
            r.map_or("n/a (fewer than 3 rows or no spread)".into(), |r| format!("{r:.3}"))
        );
    }
    for path in [output, csv].into_iter().flatten() {
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// `gridmap merge` on parts of a steering study: `None` when the first part is not one.
pub fn merge_trials(args: &MergeArgs, texts: &[(String, String)]) -> Option<Result<(), AppError>> {
    let first: serde_json::Value = serde_json::from_str(&texts.first()?.1).ok()?;
    if first.get("format").and_then(|f| f.as_str()) != Some(PART_FORMAT) {
        return None;
    }
    Some(merge_parts(args, texts))
}

fn merge_parts(args: &MergeArgs, texts: &[(String, String)]) -> Result<(), AppError> {
    let mut parts = Vec::new();
    for (name, text) in texts {
        let part: TrialPart = serde_json::from_str(text).map_err(|e| {
            usage(
                "PARTS",
                name,
                format!("not a part written by `gridmap steer --trials --shard`: {e}"),
            )
        })?;
        parts.push((name, part));
    }
    for (name, part) in &parts {
        check_part(part).map_err(|why| usage("PARTS", name, why))?;
    }
    let (_, first) = &parts[0];
    let m = first.shard.1;
    let mut seen = vec![false; m as usize];
    let mut cells: Vec<Cell> = first.cells.iter().map(Cell::emptied).collect();
    for (name, part) in &parts {
        if part.key != first.key {
            let keys: std::collections::BTreeSet<&String> = part.key.keys().chain(first.key.keys()).collect();
            let value = |key: &BTreeMap<String, String>, k: &String| key.get(k).cloned().unwrap_or("(none)".into());
            let differs: Vec<String> = keys
                .into_iter()
                .filter(|k| part.key.get(*k) != first.key.get(*k))
                .map(|k| format!("its {k} is {}, not {}", value(&part.key, k), value(&first.key, k)))
                .collect();
            return Err(usage(
                "PARTS",
                name,
                format!("is a part of another study than {}: {}", parts[0].0, differs.join("; ")),
            ));
        }
        let (k, mk) = part.shard;
        if mk != m || k == 0 || k > m {
            return Err(usage(
                "PARTS",
                name,
                format!("is part {k} of {mk}, the first part is of {m}"),
            ));
        }
        if std::mem::replace(&mut seen[k as usize - 1], true) {
            return Err(usage("PARTS", name, format!("part {k} of {m} is given twice")));
        }
        if part.cells.len() != cells.len() {
            return Err(usage("PARTS", name, "has other rows than the first part"));
        }
        for (c, add) in cells.iter_mut().zip(&part.cells) {
            c.add(add);
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(AppError::Usage(format!(
            "merge: part {} of {m} is missing",
            missing + 1
        )));
    }
    let outputs = StudyOutputs {
        figure: args.plot.as_deref(),
        csv: args.csv.as_deref(),
        json: Json::File(&args.output),
    };
    finish_study(&cells, outputs, &format!("merged from {} parts", parts.len()))?;
    say!("wrote {}", args.output.display());
    Ok(())
}

/// `a-b` as `study_key` writes a range.
fn key_range(key: &BTreeMap<String, String>, name: &str) -> Result<(u32, u32), String> {
    let text = key.get(name).ok_or_else(|| format!("its key has no {name}"))?;
    let parsed = text
        .split_once('-')
        .and_then(|(a, b)| Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((a, b)) if a >= 1 && a <= b => Ok((a, b)),
        _ => Err(format!("its key's {name} '{text}' is not a range")),
    }
}

/// A part checked against its own key, as strictly as `SweepPart::validate` checks a sweep's:
/// its shard, its rows (one per (p, N, policy) of the study, in the study's order), each with
/// this part's share of the trials, no more successes, controllable starts or stuck runs than
/// trials, the key's control step, and no more steps than the timeout allows.
fn check_part(part: &TrialPart) -> Result<(), String> {
    let key = &part.key;
    let number = |name: &str| -> Result<f64, String> {
        let text = key.get(name).ok_or_else(|| format!("its key has no {name}"))?;
        text.parse::<f64>()
            .map_err(|_| format!("its key's {name} '{text}' is not a number"))
    };
    let (k, m) = part.shard;
    if k == 0 || k > m {
        return Err(format!("is part {k} of {m}: K must lie in 1..=M"));
    }
    let trials = number("trials")?;
    if !(trials >= 1.0 && trials.fract() == 0.0 && trials <= u64::MAX as f64) {
        return Err(format!("its key's trial count {trials} is not a positive integer"));
    }
    let trials = trials as u64;
    // "auto", or a positive duration in seconds.
    let duration = |name: &str| -> Result<Option<f64>, String> {
        if key.get(name).map(String::as_str) == Some("auto") {
            return Ok(None);
        }
        let v = number(name)?;
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("its key's {name} is {v}, not a positive duration or auto"));
        }
        Ok(Some(v))
    };
    let step = duration("step_s")?;
    duration("substep_s")?;
    let timeout = duration("timeout_s")?.ok_or("its key's timeout_s is auto, not a duration")?;
    let (p0, p1) = key_range(key, "particles")?;
    let (n0, n1) = key_range(key, "modes")?;
    let policies_text = key.get("policy").ok_or("its key has no policy")?;
    // The policies' names as typed ("lp,greedy"), run in that order, repeats dropped as
    // `trials_command` drops them.
    let mut policies = Vec::new();
    for name in policies_text.split(',').map(str::trim) {
        let policy = [Policy::Lp, Policy::Greedy]
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| format!("its key's policy '{policies_text}' is not a list of policies"))?;
        policies.push(policy);
    }
    policies.dedup();
    let expected: Vec<(u32, u32, Policy)> = (p0..=p1)
        .flat_map(|p| (n0..=n1).map(move |n| (p, n)))
        .flat_map(|(p, n)| policies.iter().map(move |&policy| (p, n, policy)))
        .collect();
    if part.cells.len() != expected.len() {
        return Err(format!(
            "has {} rows; its study (p {p0}..{p1}, N {n0}..{n1}, policies {policies_text}) has {}",
            part.cells.len(),
            expected.len()
        ));
    }
    let (start, end) = shard_range(trials, k, m);
    let share = end - start;
    let max_steps = step.map_or(MAX_CONTROL_STEPS as f64, |step| (timeout / step).ceil() + 1.0);
    for (c, (p, n, policy)) in part.cells.iter().zip(expected) {
        let row = format!("row p {} N {} {}", c.particles, c.modes, c.policy.name());
        if (c.particles, c.modes, c.policy) != (p, n, policy) {
            return Err(format!("{row}: the study's row here is p {p} N {n} {}", policy.name()));
        }
        if c.trials != share {
            return Err(format!(
                "{row}: {} trials, but part {k} of {m} of a {trials}-trial study holds {share}",
                c.trials
            ));
        }
        for (what, count) in [
            ("successes", c.successes),
            ("controllable starts", c.controllable_starts),
            ("stuck runs", c.stuck),
        ] {
            if count > c.trials {
                return Err(format!("{row}: {count} {what} in {} trials", c.trials));
            }
        }
        if c.successes + c.stuck > c.trials {
            return Err(format!(
                "{row}: {} successes and {} stuck runs in {} trials",
                c.successes, c.stuck, c.trials
            ));
        }
        if c.step_s.map(f64::to_bits) != step.map(f64::to_bits) {
            let text = |v: Option<f64>| v.map_or("auto".to_string(), |v| format!("{v} s"));
            return Err(format!(
                "{row}: control step {}, its study's is {}",
                text(c.step_s),
                text(step)
            ));
        }
        if c.success_steps as f64 > c.successes as f64 * max_steps {
            return Err(format!(
                "{row}: {} control steps over {} successes, more than the timeout allows",
                c.success_steps, c.successes
            ));
        }
    }
    Ok(())
}
