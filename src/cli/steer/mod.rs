//! `gridmap steer` (one closed-loop run, or a study with --trials) and `gridmap controller`
//! (one decision per request, for a lab's own tracking loop).

use super::args::{AutoDuration, ControlArgs, ControllerArgs, FieldArgs, MergeArgs, OnOff, SteerArgs};
use super::error::{AppError, usage};
use super::options::{Contrast, field_error, first_modes, grid, state};
use super::{Progress, check_outputs, print_json, say, write_figure, write_file};
use crate::cli::preflight::{Format, OutputPlan};
use gridmap::analysis::map::{Visit, run_map_on};
use gridmap::analysis::sweep::shard_range;
use gridmap::field::Field;
use gridmap::kernels::backend::Backend;
use gridmap::output::steer_png::{RunLabels, coordinates_over_time, path_over_map, trials_figure};
use gridmap::physics::equilibria::to_f64;
use gridmap::physics::model::{ModeSet, Physics};
use gridmap::physics::sampling::stream;
use gridmap::steer::policy::{Controller, Multiplexer, Objective, Policy};
use gridmap::steer::simulate::MAX_CONTROL_STEPS;
use gridmap::steer::simulate::{Mixing, Noise, Run, Setup, run};
use gridmap::steer::timing::Timing;
use gridmap::steer::trials::{Cell, CellReport, Study, correlation, run_cell, stream_tag};
use gridmap::steer::{Model, diffusion_um2_s};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, Write};

mod controller;
mod trials;

pub use controller::controller_command;
pub use trials::merge_trials;
use trials::trials_command;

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

/// The timing as given: each of --step and --substep a duration or auto.
fn timing(args: &SteerArgs) -> Timing {
    Timing {
        step_s: args.control.step.0,
        substep_s: args.substep.0,
    }
}

fn setup(args: &SteerArgs, physics: &Physics) -> Result<Setup, AppError> {
    if let (Some(step), Some(sub)) = (args.control.step.0, args.substep.0)
        && sub > step
    {
        return Err(usage(
            "--substep",
            format!("{sub}s"),
            format!("is longer than the control step --step ({step} s)"),
        ));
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
    if let Some(step) = args.control.step.0 {
        if step > args.timeout {
            return Err(usage(
                "--timeout",
                format!("{}s", args.timeout),
                format!("is shorter than one control step ({step} s)"),
            ));
        }
        let steps = args.timeout / step;
        if steps > MAX_CONTROL_STEPS as f64 {
            return Err(usage(
                "--timeout",
                format!("{}s", args.timeout),
                format!("is {steps:.0} control steps of {step} s; at most 10^7"),
            ));
        }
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
        timing: timing(args),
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
    let one = steer_one(args)?;
    let (r, setup, barriers) = (&one.run, &one.setup, &one.barriers);
    if let Some(path) = &args.csv {
        write_file(path, |w| write_steps_csv(r, &one.model, w))?;
    }
    if let Some(path) = &args.output {
        write_run_figure(args, path, r, setup, &one.physics, barriers, one.policy)?;
    }
    let report = one.report(args);
    if args.json {
        print_json(&report)?;
        return not_reached(r);
    }
    print_run(&report, r, setup, barriers)?;
    for path in [&args.output, &args.csv].into_iter().flatten() {
        say!("wrote {}", path.display());
    }
    not_reached(r)
}

/// One closed-loop run of `gridmap steer` (not --trials): the run and what its report and
/// figures need. `gridmap serve` steers here too.
pub(crate) struct OneRun {
    pub(crate) run: Run,
    setup: Setup,
    physics: Physics,
    model: Model,
    barriers: Vec<String>,
    policy: Policy,
}

/// Validates the options of one run, its outputs included, and runs it.
pub(crate) fn steer_one(args: &SteerArgs) -> Result<OneRun, AppError> {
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
    let (from_um, to_um) = endpoints(args, from, to)?;
    let p = from_um.len();
    let mut plan = OutputPlan::new();
    plan.figure_opt("--output", args.output.as_deref())
        .output_opt("--csv", args.csv.as_deref(), None);
    check_outputs(&plan)?;
    let (physics, model, plant) = models(args, p, n0)?;
    let setup = setup(args, &physics)?;
    let mut controller = Controller::new(model.clone(), policy, setup.timing).with_objective(args.control.objective);
    let mut rng = stream(args.seed, stream_tag::NOISE, p as u64, 0);
    let run = run(&mut controller, &plant, &setup, &from_um, &to_um, &mut rng, true);
    warn_outside_rule(run.steps_outside_rule as u64, "this run");
    let barriers = plant.obstacles(&from_um, &to_um);
    Ok(OneRun {
        run,
        setup,
        physics,
        model,
        barriers,
        policy,
    })
}

impl OneRun {
    /// What `gridmap steer --json` prints.
    pub(crate) fn report(&self, args: &SteerArgs) -> SteerReport<'_> {
        let (r, setup) = (&self.run, &self.setup);
        SteerReport {
            policy: self.policy,
            modes: args.modes.0,
            mixing: setup.mixing,
            step: auto_text(args.control.step),
            substep: auto_text(args.substep),
            objective: args.control.objective,
            tolerance_um: setup.tolerance_um,
            brownian: args.brownian == OnOff::On,
            tracking_noise_um: setup.noise.tracking_um,
            seed: args.seed,
            steps: r.steps.len(),
            schedule: r.schedule(),
            replay: replay_text(&r.schedule()),
            unreachable: self.barriers.clone(),
            run: r,
        }
    }
}

/// A note on stderr where given steps or sub-steps broke the physics rule
/// (`steer::timing`): a sub-step longer than a tenth of the played mode's relaxation time
/// snaps the particles onto its nodes instead of moving them a little, and a step that moves
/// a particle across much of a node spacing plays a mix the LP did not ask for.
fn warn_outside_rule(steps: u64, what: &str) {
    if steps > 0 {
        eprintln!(
            "warning: {what}: {steps} control steps had a --step or --substep longer than the physics rule allows for the modes played (--step auto and --substep auto follow it; see --help)"
        );
    }
}

/// `auto` or the duration in seconds.
fn auto_text(d: AutoDuration) -> String {
    d.0.map_or("auto".to_string(), |v| v.to_string())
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

/// A given step, or the range the automatic steps took.
fn step_text(given: Option<f64>, range: (f64, f64)) -> String {
    match given {
        Some(s) => format!("{s} s"),
        None => format!("auto ({:.2e}-{:.2e} s)", range.0, range.1),
    }
}

fn mixing_name(m: Mixing, substep: Option<f64>) -> String {
    match (m, substep) {
        (Mixing::Multiplex, Some(substep)) => format!("multiplexed every {substep} s"),
        (Mixing::Multiplex, None) => "multiplexed, sub-steps auto".to_string(),
        (Mixing::Continuous, _) => "continuous mix".to_string(),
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
pub(crate) struct SteerReport<'a> {
    policy: Policy,
    modes: u32,
    mixing: Mixing,
    /// The given control step in seconds, or "auto" (each step's length is in the CSV and
    /// `step_range_s`).
    step: String,
    /// The given sub-step in seconds, or "auto".
    substep: String,
    objective: Objective,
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

/// `--from` and `--to` in um, with as many coordinates each.
fn endpoints(
    args: &SteerArgs,
    from: &super::args::PositionList,
    to: &super::args::PositionList,
) -> Result<(Vec<f64>, Vec<f64>), AppError> {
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
    Ok((from_um, to_um))
}

/// `-o`: the path over the map of the (X1, X2) plane (two particles) or the coordinates over
/// time (more), titled with the outcome.
fn write_run_figure(
    args: &SteerArgs,
    path: &std::path::Path,
    r: &Run,
    setup: &Setup,
    physics: &Physics,
    barriers: &[String],
    policy: Policy,
) -> Result<(), AppError> {
    let (n0, p, h_um) = (
        args.modes.0,
        r.from_um.len(),
        args.control.physics.channel.height.value.micrometers(),
    );
    let title = format!(
        "steer, modes 1..{n0}, policy {}: {}",
        policy.name(),
        if r.reached {
            format!("reached in {:.1} s", r.time_s)
        } else {
            format!("not reached ({})", ending_name(r))
        }
    );
    let mut notes = vec![
        format!(
            "step {}, {}",
            step_text(setup.timing.step_s, r.step_range_s),
            mixing_name(setup.mixing, setup.timing.substep_s)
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
        let field = args.control.field.field(Some(physics))?;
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
        write_figure(path, path_over_map(&g, &classes, r, setup.tolerance_um, &labels))?;
    } else {
        write_figure(path, coordinates_over_time(r, h_um, &labels))?;
    }
    Ok(())
}

/// The text report of one run.
fn print_run(report: &SteerReport, r: &Run, setup: &Setup, barriers: &[String]) -> Result<(), AppError> {
    let policy = report.policy;
    say!(
        "{} from ({}) um to ({}) um: {}",
        policy.name(),
        join(&r.from_um, 1),
        join(&r.to_um, 1),
        if r.reached {
            format!("reached in {:.2} s ({} control steps)", r.time_s, r.steps.len())
        } else {
            format!("NOT reached: {} after {:.2} s", ending_name(r), r.time_s)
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
    for b in barriers {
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
    Ok(())
}
