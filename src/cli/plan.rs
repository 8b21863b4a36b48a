//! `gridmap plan`: validates the flags, builds the graph, asks the library for the plan and
//! writes it. A target no chain of edges reaches is refused with exit 1 (the request was well
//! formed; the answer is that no schedule exists), one `error:` line naming both components.

use super::args::{LengthArg, PhysicsArgs, PlanArgs, PlanPoint};
use super::error::{AppError, failed, usage};
use super::options::{Contrast, graph_spec, state, two_particle_picture};
use super::{check_files, print_json, say, write_figure, write_file};
use crate::cli::preflight::Format;
use gridmap::analysis::graph_report::GraphAnalysis;
use gridmap::analysis::plan::{Plan, PlanError, Planner, scc};
use gridmap::output::plan_png;
use gridmap::physics::equilibria::{Equilibrium, Fraction};
use gridmap::physics::model::defaults;
use gridmap::physics::units::Length;

/// The exact point of `--from`/`--to`, with `particles` coordinates.
fn point(flag: &str, given: &PlanPoint, particles: usize, height: Length) -> Result<Vec<Fraction>, AppError> {
    let (text, x) = match given {
        PlanPoint::Label(text, e) => (text.clone(), e.0.clone()),
        PlanPoint::State(list) => (list.text.clone(), state(flag, list, height)?),
    };
    if x.len() != particles {
        return Err(usage(
            flag,
            text,
            format!("gives {} coordinates for {particles} particles (--particles)", x.len()),
        ));
    }
    Ok(x)
}

/// The physics flags that differ from the defaults, for the replay command.
fn physics_flags(p: &PhysicsArgs) -> String {
    let mut out = String::new();
    if let Some(r) = &p.radii {
        out += &format!(" --radii {}", r.text);
    }
    if p.contrast != defaults::CONTRAST.to_string() {
        out += &format!(" --contrast {}", p.contrast);
    }
    if p.energy != defaults::ENERGY.to_string() {
        out += &format!(" --energy {}", p.energy);
    }
    if p.viscosity.text != defaults::VISCOSITY_TEXT {
        out += &format!(" --viscosity {}", p.viscosity.text);
    }
    if p.channel.height.text != LengthArg::from(defaults::height()).text {
        out += &format!(" --height {}", p.channel.height.text);
    }
    out
}

pub fn plan_command(args: &PlanArgs) -> Result<(), AppError> {
    let n = args.particles as usize;
    let spec = graph_spec(args.modes, n, args.switching, false)?;
    let height = args.physics.channel.height.value;
    let from = point("--from", &args.from, n, height)?;
    let to = Equilibrium(point("--to", &args.to, n, height)?);
    check_target(args, &to)?;
    let physics = args.physics.physics(n, args.modes as usize, Contrast::Positive)?;
    two_particle_picture(args.output.as_deref(), n, "(X1, X2) plane", true)?;
    check_files(&[
        ("--output", args.output.as_deref(), Format::Figure),
        ("--csv", args.csv.as_deref(), Format::Stream),
    ])?;

    let g = GraphAnalysis::run(spec, &physics, &[]).map_err(failed)?;
    let planner = Planner::new(
        &g.graph,
        &g.sccs,
        &g.coefficients,
        physics.height.micrometers(),
        args.tolerance,
    );
    let mut p = planner.plan(&from, &to, args.first_mode).map_err(|e| match e {
        PlanError::OnBorder { mode, .. } => usage("--first-mode", mode, e),
        PlanError::NoSuchMode { mode, .. } => usage("--first-mode", mode, e),
        PlanError::NotAVertex { .. } => usage("--to", to.to_string(), e),
        PlanError::Unreachable(_) => failed(e),
    })?;
    p.timing.graph_ms = g.elapsed_ms;
    p.replay = if p.schedule.is_empty() {
        "nothing to play: the start is the target".to_string()
    } else {
        format!(
            "gridmap trajectory --from {} --schedule {}{}",
            p.from.exact.join(","),
            p.trajectory_schedule,
            physics_flags(&args.physics)
        )
    };

    if let Some(path) = &args.csv {
        write_schedule_csv(path, &p)?;
    }
    if let Some(path) = &args.output {
        write_figure(path, plan_png::figure(&p))?;
    }
    if args.json {
        print_json(&p)?;
    } else {
        print_plan(&p, &g)?;
        for path in [&args.output, &args.csv].into_iter().flatten() {
            say!("wrote {}", path.display());
        }
    }
    verified(&p)
}

fn um(x: &[f64]) -> String {
    let s: Vec<String> = x.iter().map(|v| format!("{v:.2}")).collect();
    format!("({}) um", s.join(", "))
}

fn print_plan(p: &Plan, g: &GraphAnalysis) -> Result<(), AppError> {
    let c = &p.components;
    say!(
        "plan over G_{}{} ({} particles; {} vertices, {} edges, {} SCCs): from {} = {} to {} = {}",
        p.modes,
        if p.switching {
            " with switching edges"
        } else {
            ", Step-1 edges"
        },
        p.particles,
        g.graph.vertices.len(),
        g.graph.edges.len(),
        c.scc_count,
        p.from.label,
        um(&p.from.x_um),
        p.to.label,
        um(&p.to.x_um)
    );
    say!(
        "  {:>4}  {:>4}  {:>12}  {:>12}  from -> to",
        "step",
        "mode",
        "duration s",
        "cumulative s"
    );
    for (i, s) in p.schedule.iter().enumerate() {
        say!(
            "  {:>4}  {:>4}  {:>12.6}  {:>12.6}  {} -> {}",
            i + 1,
            s.mode,
            s.duration_s,
            s.t_end_s,
            s.from,
            s.to
        );
    }
    let where_ = if c.same {
        format!("start and target both in {}", scc(c.to_scc, c.to_scc_size))
    } else {
        format!(
            "start in {}, target in {}: a one-way trip",
            scc(c.from_scc, c.from_scc_size),
            scc(c.to_scc, c.to_scc_size)
        )
    };
    say!(
        "  total {:.6} s (each hop held until every coordinate is within {:e} H of its equilibrium); {where_}",
        p.total_time_s,
        p.tolerance
    );
    let v = &p.verified;
    let end: Vec<String> = v.end.iter().map(|x| format!("{x:.12}")).collect();
    say!(
        "  verified by simulating the schedule from the start in closed form: ends at ({}) = {}, {:.2e} from {} ({:.2e} um); {}; {}",
        end.join(", "),
        um(&v.end_um),
        v.error,
        p.to.label,
        v.error_um,
        if v.reached {
            "every coordinate within twice the tolerance"
        } else {
            "NOT within twice the tolerance"
        },
        if v.switches_inside {
            "every switch inside the region it aims for"
        } else {
            "a switch OUTSIDE the region it aims for"
        }
    );
    say!("  replay: {}", p.replay);
    say!(
        "  graph {:.1} ms, edge times ({} of {} edges) and search {:.1} ms, simulation {:.2} ms",
        p.timing.graph_ms,
        p.timing.edges_timed,
        g.graph.edges.len(),
        p.timing.search_ms,
        p.timing.verify_ms
    );
    Ok(())
}

/// `--to` must be a vertex of G_N, and `--first-mode` one of the modes.
fn check_target(args: &PlanArgs, to: &Equilibrium) -> Result<(), AppError> {
    // A point of E^N is in E_k for its smallest k, so this is the graph's vertex test.
    if to.first_mode().is_none_or(|(k, _)| k > args.modes) {
        let hint = match to.first_mode() {
            Some((k, _)) => format!(
                "{} is a stable equilibrium of mode {k}: use --modes {k} or more",
                to.label()
            ),
            None => "not a stable equilibrium of any mode (each coordinate (2i-1)/(2k) for one k)".to_string(),
        };
        return Err(usage(
            "--to",
            to.to_string(),
            format!("is not a vertex of G_{}: {hint}", args.modes),
        ));
    }
    if let Some(k) = args.first_mode
        && k > args.modes
    {
        return Err(usage(
            "--first-mode",
            k,
            format!("is not one of the modes 1..{} (--modes)", args.modes),
        ));
    }
    Ok(())
}

/// `--csv`: one row per mode played.
fn write_schedule_csv(path: &std::path::Path, p: &gridmap::analysis::plan::Plan) -> Result<(), AppError> {
    write_file(path, |w| {
        use std::io::Write;
        writeln!(w, "step,mode,duration_s,t_start_s,t_end_s,from,to")?;
        for (i, s) in p.schedule.iter().enumerate() {
            writeln!(
                w,
                "{},{},{},{},{},{},{}",
                i + 1,
                s.mode,
                s.duration_s,
                s.t_start_s,
                s.t_end_s,
                s.from,
                s.to
            )?;
        }
        Ok(())
    })
}

/// The simulated schedule must end at the target, every switch inside the region it aimed for.
fn verified(p: &gridmap::analysis::plan::Plan) -> Result<(), AppError> {
    let v = &p.verified;
    if !(v.reached && v.switches_inside) {
        return Err(failed(format!(
            "the simulated schedule ends {:.3e} from {} (largest coordinate error {:.3e}, more than twice the tolerance {:e}){}",
            v.error,
            p.to.label,
            v.max_coordinate_error,
            p.tolerance,
            if v.switches_inside {
                ""
            } else {
                "; a switch happened outside the region it aimed for"
            }
        )));
    }
    Ok(())
}
