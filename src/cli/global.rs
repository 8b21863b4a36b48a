//! The commands of global controllability and the paper's remaining figures: `trajectory`,
//! `graph`, `potential`, `hull` and `authority`. Each validates every option before any work
//! (usage errors exit 2 and write nothing), calls the library, and writes its outputs.

use super::args::{AuthorityArgs, GraphArgs, HullArgs, PotentialArgs, TrajectoryArgs};
use super::error::{AppError, failed, usage};
use super::options::{Contrast, field_error, first_modes, graph_spec, grid, state, two_particle_picture};
use super::{check_files, check_outputs, print_json, say, write_figure, write_file};
use crate::cli::preflight::{Format, OutputPlan};
use gridmap::analysis::authority::{
    HullPanel, HullReport, authority_report_on, hull_panels_on, robust_count, uncertainty_map,
};
use gridmap::analysis::graph_report::GraphAnalysis;
use gridmap::analysis::region::Region;
use gridmap::analysis::trajectory::{Run, Trajectories};
use gridmap::field::dynamics::{FieldStep, simulate as simulate_on_field};
use gridmap::field::{Field, particle_scale};
use gridmap::kernels::class::Class;
use gridmap::output::{csv, graph_png, heatmap, hull_png, trajectory_png};
use gridmap::physics::grid::Grid;
use gridmap::physics::model::{ModeSet, Physics};

fn fmt_state(x: &[f64], h_um: f64) -> String {
    let s: Vec<String> = x.iter().map(|v| format!("{v:.6}")).collect();
    let um: Vec<String> = x.iter().map(|v| format!("{:.2}", v * h_um)).collect();
    format!("({}) = ({}) um", s.join(", "), um.join(", "))
}

pub fn trajectory_command(args: &TrajectoryArgs) -> Result<(), AppError> {
    if args.schedule.len() != 1 && args.schedule.len() != args.from.len() {
        return Err(usage(
            "--schedule",
            args.schedule
                .iter()
                .map(|s| s.text.as_str())
                .collect::<Vec<_>>()
                .join(" "),
            format!(
                "give one --schedule for all or one per --from ({}), not {}",
                args.from.len(),
                args.schedule.len()
            ),
        ));
    }
    let height = args.physics.channel.height.value;
    let n = args.from[0].items.len();
    let mut starts = Vec::new();
    for f in &args.from {
        let x = state("--from", f, height)?;
        if x.len() != n {
            return Err(usage(
                "--from",
                &f.text,
                format!(
                    "every start needs the same number of coordinates ({n}), this one has {}",
                    x.len()
                ),
            ));
        }
        starts.push(x);
    }
    let schedules: Vec<_> = args.schedule.iter().map(|s| s.steps.clone()).collect();
    let max_mode = schedules.iter().flatten().map(|st| st.mode).max().unwrap_or(1);
    let through = args.through.unwrap_or(max_mode);
    let physics = args
        .physics
        .physics(n, max_mode.max(through) as usize, Contrast::Positive)?;
    two_particle_picture(args.output.as_deref(), n, "(x1, x2) plane", false)?;
    // A CSV row holds at most about 40 bytes of indices and time and 34 per coordinate.
    let rows = starts.len() as u64 * schedules.iter().map(|s| s.len() as u64).max().unwrap_or(1) * args.samples as u64;
    let mut plan = OutputPlan::new();
    plan.figure_opt("--output", args.output.as_deref()).output_opt(
        "--csv",
        args.csv.as_deref(),
        Some(rows * (40 + 34 * n as u64)),
    );
    check_outputs(&plan)?;

    let field = args.field.field(Some(&physics))?;
    if let Some(table) = field.tabulated() {
        return field_trajectory(args, table, &physics, &starts, &schedules);
    }
    let t = Trajectories::simulate(&starts, &schedules, &physics, through);
    let samples = args.samples as usize;
    if let Some(path) = &args.csv {
        write_file(path, |w| csv::write_trajectories(&t, samples, w))?;
    }
    if let Some(path) = &args.output {
        let paths = trajectory_png::Path::of_runs(&t, samples);
        let modes = trajectory_png::modes_drawn(&t, args.draw_modes.as_ref());
        write_figure(path, trajectory_png::figure(&paths, &modes, t.height_um))?;
    }
    if args.json {
        return print_json(&t.report());
    }
    for (r, run) in t.runs.iter().enumerate() {
        print_run(r + 1, run, t.height_um)?;
    }
    for path in [&args.output, &args.csv].into_iter().flatten() {
        say!("wrote {}", path.display());
    }
    Ok(())
}

fn print_run(number: usize, run: &Run, h_um: f64) -> Result<(), AppError> {
    let start = gridmap::physics::equilibria::Equilibrium(run.from.clone());
    say!("trajectory {number} from {start} {}", fmt_state(&start.as_f64(), h_um));
    for seg in &run.segments {
        let at: Vec<f64> = seg.motions.iter().map(|m| m.start.value).collect();
        say!(
            "  t = {:.3} s: mode {} on at {}",
            seg.t0,
            seg.mode,
            fmt_state(&at, h_um)
        );
        for p in &seg.passages {
            let exit = if p.exit.is_finite() {
                format!("{:.3} s", seg.t0 + p.exit)
            } else {
                "on".to_string()
            };
            say!(
                "      in {} from {:.3} s to {exit}: switching to mode {} there reaches {}",
                p.region.label(),
                seg.t0 + p.enter,
                p.region.mode,
                p.region.equilibrium().label()
            );
        }
    }
    if let Some(last) = run.segments.last() {
        let end: Vec<f64> = last.end.iter().map(|c| c.value).collect();
        let exact = run
            .end_exact()
            .map(|e| format!(" = {} {}", e.label(), e))
            .unwrap_or_default();
        say!("  t = {:.3} s: final state {}{exact}", last.t1, fmt_state(&end, h_um));
    }
    Ok(())
}

pub fn graph_command(args: &GraphArgs) -> Result<(), AppError> {
    let n = args.particles as usize;
    let spec = graph_spec(args.modes, n, args.switching, args.paper_edges)?;
    let regions = args
        .region
        .iter()
        .map(|r| Region::parse(r, n).map_err(|why| usage("--region", format!("'{r}'"), why)))
        .collect::<Result<Vec<_>, _>>()?;
    let physics = args.physics.physics(n, args.modes as usize, Contrast::Positive)?;
    two_particle_picture(args.output.as_deref(), n, "unit square", true)?;
    check_files(&[("--output", args.output.as_deref(), Format::Figure)])?;
    let field = args.field.field(Some(&physics))?;
    if let Some(table) = field.tabulated() {
        return field_graph(args, table, &physics);
    }

    let g = GraphAnalysis::run(spec, &physics, &regions).map_err(failed)?;
    if let Some(path) = &args.output {
        write_figure(path, graph_png::figure(&g.graph, &g.sccs))?;
    }
    if args.json {
        return print_json(&g.report());
    }
    print_graph(&g)?;
    if let Some(path) = &args.output {
        say!("wrote {}", path.display());
    }
    Ok(())
}

fn print_graph(g: &GraphAnalysis) -> Result<(), AppError> {
    let spec = &g.graph.spec;
    let e = g.edge_counts();
    say!(
        "controllability graph G_{}: {} particles, {} vertices, {} edges ({} step 1, {} switching, {} paper), {} SCCs, largest {}",
        spec.modes,
        spec.particles,
        g.graph.vertices.len(),
        g.graph.edges.len(),
        e.step1,
        e.switching,
        e.paper,
        g.sccs.components.len(),
        g.sccs.largest()
    );
    if spec.paper_edges && e.paper < 4 {
        say!(
            "  {} of the paper's four edges were already there (added by step 1 or switching)",
            4 - e.paper
        );
    }
    if g.graph.near_ties > 0 {
        say!(
            "  {} near-simultaneous border crossings merged (cubes held for no usable time)",
            g.graph.near_ties
        );
    }
    for r in &g.regions {
        let definition = if r.definition == r.region {
            String::new()
        } else {
            format!(" ({})", r.definition)
        };
        say!(
            "  region {}{definition}: {} vertices in {} SCC{}{}, largest {}; {} edges leave it{}",
            r.region,
            r.vertices,
            r.sccs,
            if r.sccs == 1 { "" } else { "s" },
            if r.one_scc { " (mutually reachable)" } else { "" },
            r.largest,
            r.edges_leaving,
            if r.invariant { " (invariant)" } else { "" }
        );
    }
    say!("  built in {:.1} ms (graph and SCCs)", g.elapsed_ms);
    Ok(())
}

pub fn potential_command(args: &PotentialArgs) -> Result<(), AppError> {
    let physics = args.physics.physics(2, args.mode as usize, Contrast::AnySign)?;
    check_files(&[("--output", Some(&args.output), Format::Figure)])?;
    write_figure(
        &args.output,
        heatmap::potential_figure(&physics, args.mode, args.pixels),
    )?;
    say!("wrote {}", args.output.display());
    Ok(())
}

pub fn hull_command(args: &HullArgs) -> Result<(), AppError> {
    let (x, physics) = hull_state(args)?;
    check_files(&[("--output", args.output.as_deref(), Format::Figure)])?;
    let (report, panels) = hull_at(args, &x, &physics)?;
    if let Some(path) = &args.output {
        write_figure(
            path,
            hull_png::figure(&panels, &report.at, physics.height.micrometers()),
        )?;
    }
    if args.json {
        return print_json(&report);
    }
    say!("x = {}", fmt_state(&report.at, physics.height.micrometers()));
    for p in &panels {
        say!(
            "  modes 1..{}: {}{}, authority {:.4} um/s",
            p.modes,
            p.class.name(),
            if p.class == Class::Interior {
                " (locally controllable)"
            } else {
                " (not locally controllable)"
            },
            p.authority
        );
    }
    if let Some(path) = &args.output {
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// The report of `gridmap hull` (what `--json` prints); `gridmap serve` computes its hulls
/// here too.
pub(crate) fn hull_report(args: &HullArgs) -> Result<HullReport, AppError> {
    let (x, physics) = hull_state(args)?;
    Ok(hull_at(args, &x, &physics)?.0)
}

/// The state of `--at` (two coordinates) and the device.
fn hull_state(args: &HullArgs) -> Result<(Vec<gridmap::physics::equilibria::Fraction>, Physics), AppError> {
    let x = state("--at", &args.at, args.physics.channel.height.value)?;
    if x.len() != 2 {
        return Err(usage(
            "--at",
            &args.at.text,
            format!(
                "the hull is drawn for two particles: give X1,X2 (got {} coordinates)",
                x.len()
            ),
        ));
    }
    let max = args.modes.iter().copied().max().unwrap_or(1);
    let physics = args.physics.physics(2, max as usize, Contrast::AnySign)?;
    Ok((x, physics))
}

/// The panels at `x` on the field of `--field` (or the ideal one) and their report.
fn hull_at(
    args: &HullArgs,
    x: &[gridmap::physics::equilibria::Fraction],
    physics: &Physics,
) -> Result<(HullReport, Vec<HullPanel>), AppError> {
    let field = args.field.field(Some(physics))?;
    let panels = hull_panels_on(x, &args.modes, physics, &field).map_err(|e| field_error(&args.field, e))?;
    let report = HullReport::new(x, physics.height.micrometers(), &panels);
    Ok((report, panels))
}

/// The largest authority grid: a 2000 x 2000 grid takes a few seconds per mode.
const MAX_AUTHORITY_CELLS: u64 = 4_000_000;

pub fn authority_command(args: &AuthorityArgs) -> Result<(), AppError> {
    let modes = first_modes("--modes", args.modes)?;
    let physics = args.physics.physics(2, args.modes as usize, Contrast::AnySign)?;
    let grid = grid(&args.spacing, &args.physics.channel, 2)?;
    if grid.cells().is_none_or(|c| c > MAX_AUTHORITY_CELLS) {
        return Err(usage(
            "--spacing",
            &args.spacing.spacing,
            format!(
                "gives a {} x {} grid, more than the {MAX_AUTHORITY_CELLS} cells the authority map may take",
                grid.points, grid.points
            ),
        ));
    }
    check_files(&[("--output", args.output.as_deref(), Format::Figure)])?;
    let field = args.field.field_for(Some(&physics), &grid, &modes)?;
    let uncertainty = robust_uncertainty(args, &field, &grid, &modes, &physics)?;
    let (values, mut report) =
        authority_report_on(&grid, &modes, &physics, &field, 20).map_err(|e| field_error(&args.field, e))?;
    if let (Some(k), Some(sigma)) = (args.robust, &uncertainty) {
        report.robust = Some(robust_count(&values, sigma, k));
    }
    let s = &report.summary;
    if let Some(path) = &args.output {
        write_figure(path, heatmap::authority_figure(&grid, &values, s, &modes.describe()))?;
    }
    if args.json {
        return print_json(&report);
    }
    say!(
        "control authority, modes {} on a {} x {} grid: {} of {} cells controllable ({:.1} %)",
        modes.describe(),
        grid.points,
        grid.points,
        s.controllable,
        s.points,
        s.percent_controllable
    );
    if let Some([x1, x2]) = s.argmax_um {
        say!(
            "  over them, um/s: max {:.4} at ({x1:.0}, {x2:.0}) um, mean {:.4}, median {:.4}, p10 {:.4}, p90 {:.4}",
            s.max_um_per_s,
            s.mean_um_per_s,
            s.median_um_per_s,
            s.p10_um_per_s,
            s.p90_um_per_s
        );
    } else {
        say!("  no cell is locally controllable: no authority anywhere");
    }
    if let Some(r) = &report.robust {
        say!(
            "  robust (authority > {} sigma of the field's std): {} cells ({:.1} %)",
            r.k,
            r.cells,
            r.percent
        );
    }
    say!("  {:.1} ms", report.elapsed_ms);
    if let Some(path) = &args.output {
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// The uncertainty map `--robust` needs, refused on a field without a std column.
fn robust_uncertainty(
    args: &AuthorityArgs,
    field: &Field,
    grid: &Grid,
    modes: &ModeSet,
    physics: &Physics,
) -> Result<Option<Vec<f64>>, AppError> {
    let (Some(k), Some(t)) = (args.robust, field.tabulated()) else {
        return Ok(None);
    };
    match uncertainty_map(grid, modes, physics, t).map_err(|e| field_error(&args.field, e))? {
        Some(sigma) => Ok(Some(sigma)),
        None => Err(usage(
            "--robust",
            k,
            format!("the field {} has no std column to measure the uncertainty by", t.source),
        )),
    }
}

/// `gridmap trajectory --json` on a tabulated field.
#[derive(serde::Serialize)]
struct FieldTrajectories {
    field: gridmap::field::FieldReport,
    height_um: f64,
    /// Each particle's velocity over the reference particle's, (a_i/a_ref)^2 Phi_i/Phi_1.
    scales: Vec<f64>,
    trajectories: Vec<FieldRun>,
}

#[derive(serde::Serialize)]
struct FieldRun {
    from_um: Vec<f64>,
    steps: Vec<FieldStep>,
    final_um: Vec<f64>,
    t_final_s: f64,
}

/// A schedule on a tabulated field: exact for its linear interpolant (`field::dynamics`).
fn field_trajectory(
    args: &TrajectoryArgs,
    table: &gridmap::field::Tabulated,
    physics: &Physics,
    starts: &[Vec<gridmap::physics::equilibria::Fraction>],
    schedules: &[Vec<gridmap::physics::dynamics::Step>],
) -> Result<(), AppError> {
    let h_um = physics.height.micrometers();
    let not_yet = |flag: &str, given: String| {
        usage(
            flag,
            given,
            "is not drawn for a tabulated field yet: use --csv or --json (the regions of attraction there are in `gridmap field show --json`)",
        )
    };
    if let Some(path) = &args.output {
        return Err(not_yet("--output", path.display().to_string()));
    }
    if let Some(set) = &args.draw_modes {
        return Err(not_yet("--draw-modes", set.describe()));
    }
    if let Some(k) = args.through {
        return Err(not_yet("--through", k.to_string()));
    }
    let scales: Vec<f64> = (0..physics.particles.len())
        .map(|i| particle_scale(physics, i, table.reference_radius_um))
        .collect();
    let settle_um = gridmap::physics::dynamics::SETTLE_TOL * h_um;
    let mut runs = Vec::new();
    for (i, x) in starts.iter().enumerate() {
        let from: Vec<f64> = x
            .iter()
            .map(|&f| gridmap::physics::equilibria::to_f64(f) * h_um)
            .collect();
        let schedule = &schedules[if schedules.len() == 1 { 0 } else { i }];
        let steps =
            simulate_on_field(table, &scales, &from, schedule, settle_um).map_err(|e| field_error(&args.field, e))?;
        let last = steps.last();
        runs.push(FieldRun {
            final_um: last.map_or(from.clone(), |s| s.end_um.clone()),
            t_final_s: last.map_or(0.0, |s| s.t1_s),
            from_um: from,
            steps,
        });
    }
    let modes: Vec<u32> = schedules.iter().flatten().map(|s| s.mode).collect();
    let modes = ModeSet::from_modes(modes).map_err(failed)?;
    let report = FieldTrajectories {
        field: table.report(&modes),
        height_um: h_um,
        scales,
        trajectories: runs,
    };
    if let Some(path) = &args.csv {
        write_file(path, |w| write_field_csv(&report, table, args.samples as usize, w))?;
    }
    if args.json {
        return print_json(&report);
    }
    for (r, run) in report.trajectories.iter().enumerate() {
        say!(
            "trajectory {} from {:?} um on {}",
            r + 1,
            run.from_um,
            report.field.source
        );
        for s in &run.steps {
            say!(
                "  t = {:.3} s: mode {} ('{}') on at {:?} um, heading to {:?}",
                s.t0_s,
                s.mode,
                table.profile(s.mode).map(|p| p.label.as_str()).unwrap_or(""),
                s.start_um,
                s.limit_um
            );
        }
        say!("  t = {:.3} s: final state {:?} um", run.t_final_s, run.final_um);
    }
    if let Some(path) = &args.csv {
        say!("wrote {}", path.display());
    }
    Ok(())
}

fn write_field_csv(
    report: &FieldTrajectories,
    table: &gridmap::field::Tabulated,
    samples: usize,
    w: &mut impl std::io::Write,
) -> std::io::Result<()> {
    let n = report.scales.len();
    let us: Vec<String> = (1..=n).map(|i| format!("x{i}_um")).collect();
    writeln!(w, "trajectory,segment,mode,t_s,{}", us.join(","))?;
    for (r, run) in report.trajectories.iter().enumerate() {
        for (k, step) in run.steps.iter().enumerate() {
            let m = samples.max(2);
            for j in 0..m {
                let t = step.t0_s + (step.t1_s - step.t0_s) * j as f64 / (m - 1) as f64;
                let x = if j + 1 == m {
                    step.end_um.clone()
                } else {
                    step.state_at(table, &report.scales, t)
                };
                let xs: Vec<String> = x.iter().map(|v| format!("{v:.6}")).collect();
                writeln!(w, "{},{},{},{t:.9},{}", r + 1, k + 1, step.mode, xs.join(","))?;
            }
        }
    }
    Ok(())
}

/// `gridmap graph --field`: the graph from the field's own equilibria and travel times.
fn field_graph(args: &GraphArgs, table: &gridmap::field::Tabulated, physics: &Physics) -> Result<(), AppError> {
    let not_yet =
        |flag: &str, given: String| usage(flag, given, "is not available on a tabulated field yet (use --json)");
    if let Some(path) = &args.output {
        return Err(not_yet("--output", path.display().to_string()));
    }
    if let Some(r) = args.region.first() {
        return Err(not_yet("--region", r.clone()));
    }
    if args.paper_edges {
        return Err(usage(
            "--paper-edges",
            "",
            "the paper's hand-picked edges are edges of the ideal field's graph",
        ));
    }
    let n = args.particles as usize;
    let scales: Vec<f64> = (0..n)
        .map(|i| particle_scale(physics, i, table.reference_radius_um))
        .collect();
    let g =
        gridmap::field::graph::FieldGraph::build(table, &scales, args.modes, args.switching).map_err(|e| match e {
            gridmap::field::graph::FieldGraphError::Field(e) => field_error(&args.field, e),
            other => usage("--modes", args.modes, other),
        })?;
    let report = g.report(table, args.modes, n, args.switching);
    if args.json {
        return print_json(&report);
    }
    say!(
        "controllability graph on {}: modes 1..{}, {} particles{}",
        report.field.source,
        args.modes,
        n,
        if args.switching { ", with switching edges" } else { "" }
    );
    say!(
        "  {} vertices; {} Step-1 edges, {} switching edges; {} SCCs, the largest of {}",
        report.vertex_count,
        report.step_one_edges,
        report.switching_edges,
        report.scc_count,
        report.largest_scc
    );
    Ok(())
}
