//! `gridmap steer` (one closed-loop run, or a study with --trials) and `gridmap controller`
//! (one decision per request, for a lab's own tracking loop).

use super::args::{ControlArgs, ControllerArgs, FieldArgs, MergeArgs, OnOff, SteerArgs};
use super::error::{AppError, usage};
use super::options::{Contrast, field_error, first_modes, grid, state};
use super::{Progress, check_outputs, print_json, say, write_figure, write_file};
use gridmap::analysis::map::{Visit, run_map_on};
use gridmap::kernels::backend::Backend;
use gridmap::physics::equilibria::to_f64;
use gridmap::field::Field;
use gridmap::physics::model::{ModeSet, Physics};
use crate::cli::preflight::OutputPlan;
use gridmap::output::steer_png::{RunLabels, coordinates_over_time, path_over_map, trials_figure};
use gridmap::physics::sampling::stream;
use gridmap::steer::policy::{Controller, Multiplexer, Policy};
use gridmap::steer::simulate::{Mixing, Noise, Run, Setup, run};
use gridmap::steer::trials::{Cell, CellReport, Study, correlation, run_cell, stream_tag};
use gridmap::steer::{Model, diffusion_um2_s};
use gridmap::analysis::sweep::shard_range;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, Write};

/// The physics, the controller's model and the plant's for `p` particles and modes 1..n.
/// A study without --radii draws them as the sweep does (1 um, 2 um, then uniform in
/// [1, 2] um from the seed): particles of equal radius keep their order, which would rule out
/// most random targets (docs/steering.md "Steering").
fn models(args: &SteerArgs, p: usize, n: u32) -> Result<(Physics, Model, Model), AppError> {
    let modes = first_modes("--modes", n)?;
    let mut physics_args = args.control.physics.clone();
    if args.trials.is_some() && physics_args.radii.is_none() {
        let values = gridmap::physics::sampling::sweep_radii_um(args.seed, p)
            .iter()
            .map(|r| gridmap::physics::units::Length::parse(&format!("{r:.9}um")))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| AppError::Failed(format!("sweep radii: {e}")))?;
        physics_args.radii = Some(super::args::LengthList {
            text: "the sweep's radii".into(),
            values,
        });
    }
    let physics = physics_args.physics(p, modes.len(), Contrast::AnySign)?;
    let controller = model_of(&args.control.field, &physics, &modes)?;
    let plant = match &args.plant_field {
        None => controller.clone(),
        Some(path) => {
            let plant_args = FieldArgs {
                field: Some(path.clone()),
                ..args.control.field.clone()
            };
            let field = plant_args.field(Some(&physics)).map_err(|e| match e {
                AppError::Usage(m) => AppError::Usage(m.replacen("--field ", "--plant-field ", 1)),
                other => other,
            })?;
            Model::new(&field, &physics, &modes).map_err(|e| match field_error(&plant_args, e) {
                AppError::Usage(m) => AppError::Usage(m.replacen("--field", "--plant-field", 1)),
                other => other,
            })?
        }
    };
    Ok((physics, controller, plant))
}

fn model_of(field_args: &FieldArgs, physics: &Physics, modes: &ModeSet) -> Result<Model, AppError> {
    let field = field_args.field(Some(physics))?;
    Model::new(&field, physics, modes).map_err(|e| field_error(field_args, e))
}

/// The multiplexing sub-step where --substep is not given, s.
const DEFAULT_SUBSTEP_S: f64 = 0.02;

/// --substep as given, or its default.
fn substep_s(args: &SteerArgs) -> f64 {
    args.substep.unwrap_or(DEFAULT_SUBSTEP_S)
}

fn setup(args: &SteerArgs, physics: &Physics) -> Result<Setup, AppError> {
    let step = args.control.step;
    let substep = substep_s(args);
    match args.substep {
        Some(typed) if typed > step => {
            return Err(usage(
                "--substep",
                format!("{typed}s"),
                format!("is longer than the control step --step ({step} s)"),
            ));
        }
        // Not typed: the default is what does not fit, so the flag typed is named.
        None if args.mixing == Mixing::Multiplex && substep > step => {
            return Err(usage(
                "--step",
                format!("{step}s"),
                format!(
                    "is shorter than the default multiplexing sub-step ({substep} s): give --substep no longer than the step, or --mixing continuous"
                ),
            ));
        }
        _ => {}
    }
    let tolerance = &args.tolerance;
    if !(tolerance.value.micrometers() > 0.0) {
        return Err(usage("--tolerance", &tolerance.text, "must be a positive length"));
    }
    let tracking = &args.tracking_noise;
    if tracking.value.micrometers() < 0.0 {
        return Err(usage(
            "--tracking-noise",
            &tracking.text,
            "is a standard deviation: it cannot be negative",
        ));
    }
    if step > args.timeout {
        return Err(usage(
            "--timeout",
            format!("{}s", args.timeout),
            format!("is shorter than one control step ({step} s)"),
        ));
    }
    let steps = args.timeout / step;
    if steps > 1e7 {
        return Err(usage(
            "--timeout",
            format!("{}s", args.timeout),
            format!("is {steps:.0} control steps of {step} s; at most 10^7"),
        ));
    }
    let diffusion = match args.brownian {
        OnOff::Off => Vec::new(),
        OnOff::On => physics
            .particles
            .iter()
            .map(|q| diffusion_um2_s(args.temperature, physics.viscosity, q.radius.micrometers()))
            .collect(),
    };
    Ok(Setup {
        step_s: step,
        substep_s: substep.min(step),
        mixing: args.mixing,
        tolerance_um: args.tolerance.value.micrometers(),
        timeout_s: args.timeout,
        noise: Noise {
            diffusion_um2_s: diffusion,
            tracking_um: args.tracking_noise.value.micrometers(),
        },
    })
}

pub fn steer_command(args: &SteerArgs) -> Result<(), AppError> {
    if args.trials.is_some() {
        return trials_command(args);
    }
    // clap requires --from and --to without --trials.
    let (Some(from), Some(to)) = (&args.from, &args.to) else {
        return Err(AppError::Usage("--from and --to are needed for one run".into()));
    };
    let (n0, n1) = args.modes;
    if n0 != n1 {
        return Err(usage(
            "--modes",
            format!("{n0}-{n1}"),
            "one run plays one mode count: give N, not a range (ranges are for --trials)",
        ));
    }
    let policy = one_policy(&args.control)?;
    let height = args.control.physics.channel.height.value;
    let h_um = height.micrometers();
    let from_um: Vec<f64> = state("--from", from, height)?
        .iter()
        .map(|&x| to_f64(x) * h_um)
        .collect();
    let to_um: Vec<f64> = state("--to", to, height)?.iter().map(|&x| to_f64(x) * h_um).collect();
    if from_um.len() != to_um.len() {
        return Err(usage(
            "--to",
            &to.text,
            format!("has {} coordinates, --from has {}", to_um.len(), from_um.len()),
        ));
    }
    let p = from_um.len();
    let mut plan = OutputPlan::new();
    plan.output_opt("--output", args.output.as_deref(), None)
        .output_opt("--csv", args.csv.as_deref(), None);
    check_outputs(&plan)?;
    let (physics, model, plant) = models(args, p, n0)?;
    let setup = setup(args, &physics)?;
    warn_time_scales(&setup, &model);
    let mut controller = Controller::new(model.clone(), policy, setup.step_s);
    let mut rng = stream(args.seed, stream_tag::NOISE, p as u64, 0);
    let r = run(&mut controller, &plant, &setup, &from_um, &to_um, &mut rng, true);
    let barriers = plant.obstacles(&from_um, &to_um);
    if let Some(path) = &args.csv {
        write_file(path, |w| write_steps_csv(&r, &model, w))?;
    }
    if let Some(path) = &args.output {
        let title = format!(
            "steer, modes 1..{n0}, policy {}: {}",
            policy.name(),
            if r.reached {
                format!("reached in {:.1} s", r.time_s)
            } else {
                format!("not reached ({})", ending_name(&r))
            }
        );
        let mut notes = vec![
            format!(
                "step {} s, {}",
                setup.step_s,
                mixing_name(setup.mixing, setup.substep_s)
            ),
            format!("tolerance {} \u{b5}m", setup.tolerance_um),
            format!("path {:.1} \u{b5}m", r.path_length_um),
            format!("smallest margin {:.2e}", r.min_margin),
        ];
        if !barriers.is_empty() {
            notes.push("unreachable without noise: see the text output".to_string());
        }
        let labels = RunLabels { title, notes };
        if p == 2 {
            let g = grid(&args.spacing, &args.control.physics.channel, 2)?;
            let field = args.control.field.field(Some(&physics))?;
            let map = run_map_on(
                &Backend::Cpu,
                &g,
                &first_modes("--modes", n0)?,
                &field,
                Visit::Classes,
                &|_| {},
            )
            .map_err(|e| AppError::Failed(e.to_string()))?;
            let classes = map.classes.unwrap_or_default();
            write_figure(path, path_over_map(&g, &classes, &r, setup.tolerance_um, &labels))?;
        } else {
            write_figure(path, coordinates_over_time(&r, h_um, &labels))?;
        }
    }
    let report = SteerReport {
        policy,
        modes: n0,
        mixing: setup.mixing,
        step_s: setup.step_s,
        substep_s: setup.substep_s,
        tolerance_um: setup.tolerance_um,
        brownian: args.brownian == OnOff::On,
        tracking_noise_um: setup.noise.tracking_um,
        seed: args.seed,
        steps: r.steps.len(),
        schedule: r.schedule(),
        replay: replay_text(&r.schedule()),
        unreachable: barriers.clone(),
        run: &r,
    };
    if args.json {
        print_json(&report)?;
        return not_reached(&r);
    }
    say!(
        "{} from ({}) um to ({}) um: {}",
        policy.name(),
        join(&r.from_um, 1),
        join(&r.to_um, 1),
        if r.reached {
            format!("reached in {:.2} s ({} control steps)", r.time_s, r.steps.len())
        } else {
            format!("NOT reached: {} after {:.2} s", ending_name(&r), r.time_s)
        }
    );
    say!(
        "end state ({}) um, largest distance to the target {:.3} um (tolerance {} um)",
        join(&r.end_um, 3),
        r.end_error_um,
        setup.tolerance_um
    );
    say!(
        "path length {:.1} um; smallest margin along the path {:.3e}; locally controllable at {:.1} % of the steps",
        r.path_length_um,
        r.min_margin,
        100.0 * r.controllable_share
    );
    for b in &barriers {
        say!("unreachable without noise: {b}");
    }
    say!(
        "modes played: {} runs; replay with `gridmap trajectory --from {} --schedule {}`",
        report.schedule.len(),
        join(&r.from_um, 6).replace(", ", "um,") + "um",
        if report.replay.len() > 200 {
            "... (see --json)".to_string()
        } else {
            report.replay.clone()
        }
    );
    for path in [&args.output, &args.csv].into_iter().flatten() {
        say!("wrote {}", path.display());
    }
    not_reached(&r)
}

/// A note on stderr where the multiplexed sub-step is longer than a tenth of the relaxation
/// time `1 / (2 pi max_i |A_i,u| u^2)` of the fastest mode the controller may play (issue 27,
/// item 1): a sub-step of that mode then snaps the particles onto its nodes instead of
/// moving them a little, and the duty-cycle mix is no longer the motion the LP asked for.
/// Only a note: the LP may never play that mode. (Time steps derived from the modes each
/// decision plays are not built yet.)
fn warn_time_scales(setup: &Setup, model: &Model) {
    if setup.mixing != Mixing::Multiplex {
        return;
    }
    let n = model.modes().len();
    let mut fastest = (0.0f64, 0u32);
    for j in 0..n {
        let mut one = vec![0.0; n];
        one[j] = 1.0;
        let rate = model.stiffness(&one);
        if rate > fastest.0 {
            fastest = (rate, model.modes()[j]);
        }
    }
    let (rate, mode) = fastest;
    if rate > 0.0 && setup.substep_s > 0.1 / rate {
        eprintln!(
            "note: mode {mode} relaxes in {:.3e} s, and the sub-step is {} s: where the controller plays it, a sub-step snaps the particles onto its nodes (a sub-step below {:.1e} s follows it)",
            1.0 / rate,
            setup.substep_s,
            0.1 / rate
        );
    }
}

/// Exit 1 where the target was not reached (as `plan` refuses an unreachable target), after
/// the report is out.
fn not_reached(r: &Run) -> Result<(), AppError> {
    if r.reached {
        return Ok(());
    }
    Err(AppError::Failed(format!(
        "the target was not reached ({} after {:.2} s)",
        ending_name(r),
        r.time_s
    )))
}

fn one_policy(control: &ControlArgs) -> Result<Policy, AppError> {
    match control.policy.as_slice() {
        [p] => Ok(*p),
        more => Err(usage(
            "--policy",
            more.iter().map(|p| p.name()).collect::<Vec<_>>().join(","),
            "one run (and the controller) uses one policy; lists are for --trials",
        )),
    }
}

fn ending_name(r: &Run) -> &'static str {
    match r.ending {
        gridmap::steer::simulate::Ending::Reached => "reached",
        gridmap::steer::simulate::Ending::Timeout => "timeout",
        gridmap::steer::simulate::Ending::Stuck => "stuck: nothing moves the state closer",
    }
}

fn mixing_name(m: Mixing, substep: f64) -> String {
    match m {
        Mixing::Multiplex => format!("multiplexed every {substep} s"),
        Mixing::Continuous => "continuous mix".to_string(),
    }
}

fn join(v: &[f64], digits: usize) -> String {
    v.iter().map(|x| format!("{x:.digits$}")).collect::<Vec<_>>().join(", ")
}

/// The schedule in `gridmap trajectory --schedule` form.
fn replay_text(schedule: &[(u32, f64)]) -> String {
    schedule
        .iter()
        .map(|(u, t)| format!("{u}:{t:e}s"))
        .collect::<Vec<_>>()
        .join(",")
}

#[derive(Serialize)]
struct SteerReport<'a> {
    policy: Policy,
    modes: u32,
    mixing: Mixing,
    step_s: f64,
    substep_s: f64,
    tolerance_um: f64,
    brownian: bool,
    tracking_noise_um: f64,
    seed: u64,
    steps: usize,
    /// The modes played as (mode, seconds), silence left out.
    schedule: Vec<(u32, f64)>,
    /// The same as `gridmap trajectory --schedule` reads it.
    replay: String,
    unreachable: Vec<String>,
    #[serde(flatten)]
    run: &'a Run,
}

fn write_steps_csv(r: &Run, model: &Model, w: &mut impl Write) -> std::io::Result<()> {
    let p = r.from_um.len();
    let mut header = vec!["step".to_string(), "t_s".to_string()];
    header.extend((1..=p).map(|i| format!("x{i}_um")));
    header.extend((1..=p).map(|i| format!("seen{i}_um")));
    header.extend(["played".to_string(), "rule".to_string()]);
    header.extend(model.modes().iter().map(|u| format!("w{u}")));
    header.extend([
        "speed_um_s".to_string(),
        "margin".to_string(),
        "controllable".to_string(),
    ]);
    writeln!(w, "{}", header.join(","))?;
    for (k, s) in r.steps.iter().enumerate() {
        let mut row = vec![k.to_string(), format!("{}", s.t_s)];
        row.extend(s.x_um.iter().map(|x| format!("{x}")));
        row.extend(s.seen_um.iter().map(|x| format!("{x}")));
        row.push(
            s.played
                .iter()
                .map(|(u, t)| format!("{u}:{t}"))
                .collect::<Vec<_>>()
                .join(" "),
        );
        row.push(serde_json::to_value(s.decision.rule).map_or(String::new(), |v| v.as_str().unwrap_or("").to_string()));
        row.extend(s.decision.weights.iter().map(|x| format!("{x}")));
        row.extend([
            format!("{}", s.decision.speed_um_s),
            format!("{}", s.decision.margin),
            s.decision.controllable.to_string(),
        ]);
        writeln!(w, "{}", row.join(","))?;
    }
    writeln!(w, "end,{},{}", r.time_s, join(&r.end_um, 9).replace(", ", ","))
}

/// What must match for parts of a study to merge: every flag that changes a number.
fn study_key(args: &SteerArgs, physics_text: String, fields: String) -> BTreeMap<String, String> {
    let mut k = BTreeMap::new();
    let mut put = |name: &str, v: String| {
        k.insert(name.to_string(), v);
    };
    put("particles", format!("{:?}", args.particles));
    put("modes", format!("{:?}", args.modes));
    put("policy", format!("{:?}", args.control.policy));
    put("step_s", args.control.step.to_string());
    put("substep_s", substep_s(args).to_string());
    put("mixing", format!("{:?}", args.mixing));
    put("tolerance_um", args.tolerance.value.micrometers().to_string());
    put("timeout_s", args.timeout.to_string());
    put("brownian", format!("{:?}", args.brownian));
    put("temperature_k", args.temperature.to_string());
    put("tracking_noise_um", args.tracking_noise.value.micrometers().to_string());
    put("seed", args.seed.to_string());
    put("trials", args.trials.unwrap_or(0).to_string());
    put("positions", args.positions.name().to_string());
    put("targets", format!("{:?}", args.targets));
    put("spacing_um", args.spacing.spacing.value.micrometers().to_string());
    put("physics", physics_text);
    put("fields", fields);
    k
}

const PART_FORMAT: &str = "gridmap steer trials part";

#[derive(Serialize, Deserialize)]
struct TrialPart {
    format: String,
    key: BTreeMap<String, String>,
    shard: (u64, u64),
    cells: Vec<Cell>,
}

fn trials_command(args: &SteerArgs) -> Result<(), AppError> {
    let trials = args.trials.unwrap_or(1);
    let (p0, p1) = args.particles;
    let (n0, n1) = args.modes;
    let mut policies = args.control.policy.clone();
    policies.dedup();
    let mut plan = OutputPlan::new();
    plan.output_opt("--output", args.output.as_deref(), None)
        .output_opt("--csv", args.csv.as_deref(), None);
    check_outputs(&plan)?;
    let range = match args.shard {
        Some((k, m)) => shard_range(trials, k, m),
        None => (0, trials),
    };
    let cells_total = (p1 - p0 + 1) as u64 * (n1 - n0 + 1) as u64 * policies.len() as u64;
    let bar = Progress::new(
        cells_total * (range.1 - range.0),
        (cells_total * (range.1 - range.0)) as f64 * (args.timeout / args.control.step) * 1e3,
        "steering",
    );
    let mut cells = Vec::new();
    let mut physics_text = String::new();
    let mut fields = String::new();
    for p in p0..=p1 {
        for n in n0..=n1 {
            let (physics, model, plant) = models(args, p as usize, n)?;
            if physics_text.is_empty() {
                physics_text = format!("{:?}", physics);
                fields = format!(
                    "{} / {}",
                    fingerprint(&args.control.field, &physics),
                    args.plant_field
                        .as_ref()
                        .map_or("same".to_string(), |f| f.display().to_string())
                );
            }
            let cell_setup = setup(args, &physics)?;
            if p == p0 && n == n1 {
                warn_time_scales(&cell_setup, &model);
            }
            let study = Study {
                setup: cell_setup,
                positions: args.positions,
                grid: grid(&args.spacing, &args.control.physics.channel, p as usize)?,
                targets: args.targets,
                seed: args.seed,
                trials,
            };
            for &policy in &policies {
                cells.push(run_cell(&study, &model, &plant, policy, range, &|k| bar.tick(k)));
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
    let mut cells: Vec<Cell> = first
        .cells
        .iter()
        .map(|c| Cell {
            trials: 0,
            successes: 0,
            controllable_starts: 0,
            stuck: 0,
            success_steps: 0,
            ..c.clone()
        })
        .collect();
    for (name, part) in &parts {
        if part.key != first.key {
            let differs: Vec<&String> = part
                .key
                .keys()
                .filter(|k| part.key.get(*k) != first.key.get(*k))
                .collect();
            return Err(usage(
                "PARTS",
                name,
                format!("is a part of another study (it differs in {differs:?})"),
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

/// `(a, b)` as `study_key` writes a range.
fn key_range(key: &BTreeMap<String, String>, name: &str) -> Result<(u32, u32), String> {
    let text = key.get(name).ok_or_else(|| format!("its key has no {name}"))?;
    let inner = text.trim().strip_prefix('(').and_then(|t| t.strip_suffix(')'));
    let parsed = inner.and_then(|t| {
        let (a, b) = t.split_once(',')?;
        Some((a.trim().parse::<u32>().ok()?, b.trim().parse::<u32>().ok()?))
    });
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
    let step = number("step_s")?;
    let timeout = number("timeout_s")?;
    for (name, v) in [
        ("step_s", step),
        ("timeout_s", timeout),
        ("substep_s", number("substep_s")?),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("its key's {name} is {v}, not a positive duration"));
        }
    }
    let (p0, p1) = key_range(key, "particles")?;
    let (n0, n1) = key_range(key, "modes")?;
    let policies_text = key.get("policy").ok_or("its key has no policy")?;
    // `{:?}` of the policies as typed ("[Lp, Greedy]"), run in that order, repeats dropped
    // as `trials_command` drops them.
    let mut policies = Vec::new();
    let inner = policies_text.trim().strip_prefix('[').and_then(|t| t.strip_suffix(']'));
    for name in inner.unwrap_or("").split(',').map(str::trim) {
        let policy = [Policy::Lp, Policy::Greedy]
            .into_iter()
            .find(|p| format!("{p:?}") == name)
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
    let max_steps = (timeout / step).ceil() + 1.0;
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
        if c.step_s.to_bits() != step.to_bits() {
            return Err(format!("{row}: control step {} s, its study's is {step} s", c.step_s));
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

/// One request of the controller's protocol.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Request {
    positions_um: Vec<f64>,
    targets_um: Vec<f64>,
    #[serde(default)]
    modes: Option<u32>,
    #[serde(default)]
    policy: Option<Policy>,
    #[serde(default)]
    id: Option<serde_json::Value>,
}

#[derive(Serialize)]
struct Reply<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    id: Option<&'a serde_json::Value>,
    /// The mode to play for this step (null: silence), from the duty-cycle accumulator.
    mode: Option<u32>,
    weights: &'a [f64],
    speed_um_s: f64,
    margin: Option<f64>,
    /// The margin is a bound toward zero (the test stops once sure): a lower bound for a
    /// locally controllable state, an upper bound for one that is not.
    margin_is_bound: bool,
    /// The verdict at the seen state (for two particles `gridmap hull`'s test).
    class: gridmap::kernels::class::Class,
    controllable: bool,
    /// The speed available in every direction, um/s (two particles; null for more): the
    /// physical number to threshold on, where `margin` is on unit vectors.
    authority_um_s: Option<f64>,
    rule: gridmap::steer::policy::Rule,
}

/// The controller's state: one controller (and multiplexer) per mode count asked for.
struct Server {
    model: Model,
    policy: Policy,
    step_s: f64,
    per_n: BTreeMap<usize, (Controller, Multiplexer)>,
}

impl Server {
    fn answer(&mut self, line: &str) -> String {
        match self.try_answer(line) {
            Ok(text) => text,
            Err(why) => serde_json::json!({ "error": why }).to_string(),
        }
    }

    fn try_answer(&mut self, line: &str) -> Result<String, String> {
        let req: Request = serde_json::from_str(line.trim()).map_err(|e| format!("bad request: {e}"))?;
        let p = self.model.particles();
        let h = self.model.height_um();
        for (name, v) in [("positions_um", &req.positions_um), ("targets_um", &req.targets_um)] {
            if v.len() != p {
                return Err(format!(
                    "{name} has {} values; the controller steers {p} particles",
                    v.len()
                ));
            }
            // The walls are refused, as `steer` and `hull` refuse them (strictly inside).
            if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x > 0.0 && **x < h)) {
                return Err(format!(
                    "{name} holds {bad}, not a position strictly inside the channel (between the walls 0 and {h} um)"
                ));
            }
        }
        let all = self.model.modes().len();
        let n = match req.modes {
            None => all,
            Some(k) if k >= 1 && k as usize <= all => k as usize,
            Some(k) => return Err(format!("modes {k}: the controller holds modes 1..{all}")),
        };
        let (model, policy, step) = (&self.model, self.policy, self.step_s);
        let (controller, mux) = self
            .per_n
            .entry(n)
            .or_insert_with(|| (Controller::new(model.first(n), policy, step), Multiplexer::new()));
        let d = controller.decide(&req.positions_um, &req.targets_um, req.policy);
        let mode = mux.next(&d.weights).map(|j| controller.model.modes()[j]);
        let reply = Reply {
            id: req.id.as_ref(),
            mode,
            weights: &d.weights,
            speed_um_s: d.speed_um_s,
            margin: d.margin.is_finite().then_some(d.margin),
            margin_is_bound: d.margin_is_bound,
            class: d.class,
            controllable: d.controllable,
            authority_um_s: d.authority_um_s,
            rule: d.rule,
        };
        serde_json::to_string(&reply).map_err(|e| e.to_string())
    }

    /// A server with the same model and settings and no state of its own (another client's).
    fn fresh(&self) -> Server {
        Server {
            model: self.model.clone(),
            policy: self.policy,
            step_s: self.step_s,
            per_n: BTreeMap::new(),
        }
    }

    /// Answers every line of `input` on `output`, one reply per line, flushed each time. A
    /// line longer than [`MAX_LINE_BYTES`] gets an error reply; then, with `skip_long`, its
    /// rest is dropped and serving goes on, else serving ends (a socket is closed).
    fn serve(&mut self, mut input: impl BufRead, output: &mut impl Write, skip_long: bool) -> std::io::Result<u64> {
        let mut count = 0;
        let mut line = Vec::new();
        loop {
            match read_line_capped(&mut input, &mut line, MAX_LINE_BYTES, skip_long)? {
                LineRead::End => return Ok(count),
                LineRead::TooLong => {
                    let why = format!("bad request: a line may hold at most {MAX_LINE_BYTES} bytes (1 MB)");
                    writeln!(output, "{}", serde_json::json!({ "error": why }))?;
                    output.flush()?;
                    if !skip_long {
                        return Ok(count);
                    }
                }
                LineRead::Line => {
                    let reply = match std::str::from_utf8(&line) {
                        Ok(text) => self.answer(text),
                        Err(_) => serde_json::json!({ "error": "bad request: not UTF-8" }).to_string(),
                    };
                    writeln!(output, "{reply}")?;
                    output.flush()?;
                    count += 1;
                }
            }
        }
    }
}

/// The longest request line the controller reads, bytes (1 MB): a client cannot grow the
/// process by sending no newline.
const MAX_LINE_BYTES: usize = 1 << 20;

enum LineRead {
    /// A line is in the buffer (without its newline).
    Line,
    /// The line was longer than the cap (its rest dropped up to the newline where asked).
    TooLong,
    /// End of input.
    End,
}

/// Reads one line into `line`, holding at most `cap` bytes of it.
fn read_line_capped(
    input: &mut impl BufRead,
    line: &mut Vec<u8>,
    cap: usize,
    skip_rest: bool,
) -> std::io::Result<LineRead> {
    line.clear();
    let mut too_long = false;
    loop {
        let chunk = match input.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            return Ok(if too_long {
                LineRead::TooLong
            } else if line.is_empty() {
                LineRead::End
            } else {
                LineRead::Line
            });
        }
        let newline = chunk.iter().position(|&b| b == b'\n');
        let take = newline.unwrap_or(chunk.len());
        if !too_long {
            if line.len() + take > cap {
                too_long = true;
                line.clear();
            } else {
                line.extend_from_slice(&chunk[..take]);
            }
        }
        input.consume(take + newline.is_some() as usize);
        if newline.is_some() || (too_long && !skip_rest) {
            return Ok(if too_long { LineRead::TooLong } else { LineRead::Line });
        }
    }
}

/// A line on stderr that is dropped, not a panic, where stderr is closed (a client that read
/// the "listening on" line and went away).
macro_rules! note {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// One client of `--listen`: served until it closes, stays silent for the idle timeout, or
/// sends an over-long line.
fn serve_client(mut server: Server, stream: std::net::TcpStream, idle: std::time::Duration) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_read_timeout(Some(idle));
    let _ = stream.set_write_timeout(Some(idle));
    let reader = match stream.try_clone() {
        Ok(r) => std::io::BufReader::new(r),
        Err(e) => {
            note!("note: a connection failed: {e}");
            return;
        }
    };
    let mut writer = std::io::BufWriter::new(stream);
    match server.serve(reader, &mut writer, false) {
        Ok(_) => {}
        Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
            let why = format!("idle for {} s: connection closed", idle.as_secs_f64());
            let _ = writeln!(writer, "{}", serde_json::json!({ "error": why }));
            let _ = writer.flush();
        }
        Err(e) => note!("note: the connection ended: {e}"),
    }
}

pub fn controller_command(args: &ControllerArgs) -> Result<(), AppError> {
    let policy = one_policy(&args.control)?;
    let modes = first_modes("--modes", args.modes)?;
    let physics = args
        .control
        .physics
        .physics(args.particles as usize, modes.len(), Contrast::AnySign)?;
    let model = model_of(&args.control.field, &physics, &modes)?;
    let mut server = Server {
        model,
        policy,
        step_s: args.control.step,
        per_n: BTreeMap::new(),
    };
    let Some(address) = &args.listen else {
        let stdin = std::io::stdin();
        server
            .serve(stdin.lock(), &mut std::io::stdout().lock(), true)
            .map_err(AppError::Stdout)?;
        return Ok(());
    };
    let listener = std::net::TcpListener::bind(address)
        .map_err(|e| usage("--listen", address, format!("cannot listen there: {e}")))?;
    let local = listener.local_addr().map_err(|e| AppError::Failed(e.to_string()))?;
    // The first line is what clients parse: "listening on ADDRESS".
    eprintln!("listening on {local}");
    // Later notes must not take the server down where nobody reads stderr any more.
    note!(
        "note: at most {} clients at once; one silent for {} s is closed",
        args.max_clients,
        args.idle_timeout
    );
    let idle = std::time::Duration::from_secs_f64(args.idle_timeout);
    let active = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let mut clients: Vec<std::thread::JoinHandle<()>> = Vec::new();
    let mut served = 0u64;
    for stream in listener.incoming() {
        let mut stream = match stream {
            Ok(s) => s,
            Err(e) => {
                note!("note: a connection failed: {e}");
                continue;
            }
        };
        clients.retain(|c| !c.is_finished());
        if active.load(std::sync::atomic::Ordering::SeqCst) >= args.max_clients as usize {
            let why = format!("busy: {} clients are served already; try again later", args.max_clients);
            let _ = writeln!(stream, "{}", serde_json::json!({ "error": why }));
        } else {
            active.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let (client, active) = (server.fresh(), active.clone());
            clients.push(std::thread::spawn(move || {
                serve_client(client, stream, idle);
                active.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
            }));
        }
        served += 1;
        if args.connections.is_some_and(|k| served >= k) {
            break;
        }
    }
    for client in clients {
        let _ = client.join();
    }
    Ok(())
}
