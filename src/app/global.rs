//! The commands of global controllability and the paper's remaining figures: `trajectory`,
//! `graph`, `potential`, `hull` and `authority`. Each validates every option before any work
//! (usage errors exit 2 and write nothing), then calls the library and writes its outputs
//! atomically.

use super::args::{LengthList, length, length_list, mode_count, viscosity};
use super::{AppError, check_output, physics_from, usage, write_file};
use crate::authority::{authority_map, convex_hull, physical_vectors, summarise};
use crate::class::Class;
use crate::cpu::interior2d::classify_vectors;
use crate::dynamics::{Coefficients, Coord, Hold, Segment, Step, simulate};
use crate::equilibria::{Equilibrium, Fraction, parse_fraction, to_f64};
use crate::graph::{ControllabilityGraph, GraphSpec, Witness};
use crate::grid::Grid;
use crate::model::{MAX_MODE, ModeSet, Physics, defaults};
use crate::output::figure::write_png;
use crate::output::{graph_png, heatmap, hull_png, trajectory_png};
use crate::region::{Region, report};
use crate::units::{Length, parse_with_units};
use clap::Args;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// The device, shared by the global commands (eq. (4)).
#[derive(Args, Debug, Clone)]
pub struct PhysicsArgs {
    /// Particle radii a_i, one per particle [default: 1um,2um; three particles: 1um,2um,1.5um].
    #[arg(long, value_name = "LEN,...", value_parser = length_list, allow_hyphen_values = true)]
    pub radii: Option<LengthList>,
    /// Acoustic contrast factors Phi_i (dimensionless, positive: the particles gather at the
    /// pressure nodes, as E_k assumes): one for all particles or one per particle.
    #[arg(long, value_name = "PHI[,PHI]", default_value_t = defaults::CONTRAST.to_string(), allow_hyphen_values = true)]
    pub contrast: String,
    /// Acoustic energy density E_ac in J/m^3 (positive): one for all modes or one per mode
    /// 1..M (M the largest mode the command plays).
    #[arg(long, value_name = "E[,E...]", default_value_t = defaults::ENERGY.to_string(), allow_hyphen_values = true)]
    pub energy: String,
    /// Dynamic viscosity eta in Pa s (or with a unit: 0.89mPa.s). Default: water.
    #[arg(long, value_name = "ETA", default_value = "0.89mPa.s", value_parser = viscosity, allow_hyphen_values = true)]
    pub viscosity: f64,
    /// Channel height H.
    #[arg(long, value_name = "LEN", default_value = "800um", value_parser = length, allow_hyphen_values = true)]
    pub height: Length,
}

impl PhysicsArgs {
    /// The physics of `particles` particles under modes `1..=max_mode`.
    fn physics(&self, particles: usize, max_mode: u32, positive: bool) -> Result<Physics, AppError> {
        let radii = match &self.radii {
            Some(r) => r.0.clone(),
            None => ["1um", "2um", "1.5um"]
                .iter()
                .take(particles)
                .map(|s| Length::parse(s).expect("the default radii parse"))
                .collect(),
        };
        if !self.height.is_positive() {
            return Err(usage("--height", self.height, "the channel height must be positive"));
        }
        let physics = physics_from(
            &radii,
            &self.contrast,
            &self.energy,
            self.viscosity,
            self.height,
            particles,
            max_mode as usize,
        )?;
        if positive && let Some(p) = physics.particles.iter().find(|p| p.contrast < 0.0) {
            return Err(usage(
                "--contrast",
                &self.contrast,
                format!(
                    "a negative contrast factor ({}) sends particles to the pressure antinodes; the equilibria E_k and regions R_k of the paper assume positive ones",
                    p.contrast
                ),
            ));
        }
        Ok(physics)
    }
}

/// `A_{i,u}` for modes `1..=n`.
fn coefficients(physics: &Physics, n: u32) -> Coefficients {
    Coefficients::new(physics, &ModeSet::first(n).expect("n >= 1 was checked"))
}

/// A coordinate as given: scaled (`1/6`, `0.25`) or a length (`200um`), resolved against H.
#[derive(Clone, Debug)]
pub enum Position {
    Scaled(Fraction),
    Physical(Length),
}

#[derive(Clone, Debug)]
pub struct PositionList(pub Vec<Position>);

fn position_list(s: &str) -> Result<PositionList, String> {
    s.split(',')
        .map(|part| {
            let t = part.trim();
            if t.ends_with('m') {
                Length::parse(t).map(Position::Physical)
            } else {
                parse_fraction(t).map(Position::Scaled)
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map(PositionList)
}

/// The exact scaled state, each coordinate in `]0, 1[`.
fn resolve_state(flag: &str, text: &PositionList, height: Length) -> Result<Vec<Fraction>, AppError> {
    let shown = || {
        text.0
            .iter()
            .map(|p| match p {
                Position::Scaled(f) => f.to_string(),
                Position::Physical(l) => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut out = Vec::new();
    for p in &text.0 {
        let x = match p {
            Position::Scaled(f) => *f,
            Position::Physical(l) => match l.ratio(&height) {
                Some((n, d)) if n <= i64::MAX as u128 && d <= i64::MAX as u128 => Fraction::new(n as i64, d as i64),
                _ => {
                    return Err(usage(
                        flag,
                        shown(),
                        format!("{l} is not a position inside the channel (height {height})"),
                    ));
                }
            },
        };
        if x <= Fraction::from_integer(0) || x >= Fraction::from_integer(1) {
            return Err(usage(
                flag,
                shown(),
                format!("every coordinate must lie strictly inside ]0, 1[ (between the walls), got {x}"),
            ));
        }
        out.push(x);
    }
    Ok(out)
}

/// `1:2.0s,3:until-settled`.
#[derive(Clone, Debug)]
pub struct Schedule(pub Vec<Step>);

fn schedule(s: &str) -> Result<Schedule, String> {
    let mut steps = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        let (mode, hold) = part
            .split_once(':')
            .ok_or_else(|| format!("'{part}' is not MODE:DURATION (like 1:2.5s or 3:until-settled)"))?;
        let mode = match mode.trim().parse::<i64>() {
            Ok(u) if (1..=MAX_MODE as i64).contains(&u) => u as u32,
            _ => {
                return Err(format!(
                    "unknown mode '{}' in '{part}': modes run from 1 to {MAX_MODE}",
                    mode.trim()
                ));
            }
        };
        let hold = match hold.trim() {
            "until-settled" | "settle" => Hold::UntilSettled,
            d => {
                let v = parse_with_units(d, "s", &[("s", 1.0), ("ms", 1e-3), ("min", 60.0), ("h", 3600.0)])?;
                if v < 0.0 {
                    return Err(format!("negative duration '{d}' in '{part}'"));
                }
                Hold::For(v)
            }
        };
        steps.push(Step { mode, hold });
    }
    Ok(Schedule(steps))
}

#[derive(Args, Debug)]
pub struct TrajectoryArgs {
    /// Start state X1,X2[,...]: scaled coordinates in ]0,1[ (0.25, 1/6) or lengths (200um).
    /// Repeat --from with --schedule to draw several trajectories in one figure.
    #[arg(long, value_name = "X1,X2", required = true, value_parser = position_list, allow_hyphen_values = true)]
    pub from: Vec<PositionList>,
    /// Modes and how long each is held: MODE:DURATION,... with DURATION in s (or ms, min, h)
    /// or 'until-settled' (every coordinate within 1e-6 H of its equilibrium, which the state
    /// then is, exactly). One per --from, or one for all.
    #[arg(long, value_name = "U:T,...", required = true, value_parser = schedule, allow_hyphen_values = true)]
    pub schedule: Vec<Schedule>,
    /// List the regions of attraction R_k passed, for k = 1..K [default: the largest mode of the schedules].
    #[arg(long, value_name = "K", value_parser = mode_count, allow_hyphen_values = true)]
    pub through: Option<u32>,
    /// Also draw the equilibria and region borders of these modes in the figure (e.g. 6)
    /// [default: only the modes played].
    #[arg(long, value_name = "LIST", value_parser = ModeSet::parse_list)]
    pub draw_modes: Option<ModeSet>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Samples per step in the CSV and the figure.
    #[arg(long, value_name = "N", default_value = "400", value_parser = clap::value_parser!(u32).range(2..=100_000))]
    pub samples: u32,
    /// Write the path in the (x1, x2) plane as PNG (two particles).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Write time samples: trajectory,segment,mode,t_s,x1..xn,x1_um..xn_um.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

fn fmt_state(x: &[f64], h_um: f64) -> String {
    let s: Vec<String> = x.iter().map(|v| format!("{v:.6}")).collect();
    let um: Vec<String> = x.iter().map(|v| format!("{:.2}", v * h_um)).collect();
    format!("({}) = ({}) um", s.join(", "), um.join(", "))
}

fn coord_json(c: &[Coord]) -> serde_json::Value {
    json!({
        "x": c.iter().map(|c| c.value).collect::<Vec<_>>(),
        "exact": c.iter().map(|c| c.exact.map(|f| f.to_string())).collect::<Vec<_>>(),
    })
}

pub fn trajectory_command(args: &TrajectoryArgs) -> Result<(), AppError> {
    let n = args.from[0].0.len();
    if args.schedule.len() != 1 && args.schedule.len() != args.from.len() {
        return Err(usage(
            "--schedule",
            args.schedule.len(),
            format!(
                "give one --schedule for all or one per --from ({}), not {}",
                args.from.len(),
                args.schedule.len()
            ),
        ));
    }
    let height = args.physics.height;
    let mut starts = Vec::new();
    for f in &args.from {
        let x = resolve_state("--from", f, height)?;
        if x.len() != n || n < 1 {
            return Err(usage(
                "--from",
                x.len(),
                format!("every start needs the same number of coordinates ({n})"),
            ));
        }
        starts.push(x);
    }
    let max_mode = args
        .schedule
        .iter()
        .flat_map(|s| s.0.iter().map(|st| st.mode))
        .max()
        .unwrap_or(1);
    let through = args.through.unwrap_or(max_mode);
    let physics = args.physics.physics(n, max_mode.max(through), true)?;
    if args.output.is_some() && n != 2 {
        return Err(usage(
            "--output",
            n,
            "the picture is of the (x1, x2) plane: it needs two particles",
        ));
    }
    check_output("--output", &args.output)?;
    check_output("--csv", &args.csv)?;

    let a = coefficients(&physics, max_mode.max(through));
    let h_um = height.micrometers();
    let runs: Vec<Vec<Segment>> = starts
        .iter()
        .enumerate()
        .map(|(i, x)| {
            let sched = &args.schedule[if args.schedule.len() == 1 { 0 } else { i }].0;
            let start: Vec<Coord> = x.iter().map(|&f| Coord::exact(f)).collect();
            simulate(&start, sched, &a, through)
        })
        .collect();

    let samples = |seg: &Segment| -> Vec<(f64, Vec<f64>)> {
        let m = args.samples as usize;
        (0..m)
            .map(|s| {
                let t = seg.t0 + (seg.t1 - seg.t0) * s as f64 / (m - 1) as f64;
                (t, seg.state_at(t))
            })
            .collect()
    };
    if let Some(path) = &args.csv {
        write_file(path, |w| {
            use std::io::Write;
            let xs: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
            let us: Vec<String> = (1..=n).map(|i| format!("x{i}_um")).collect();
            writeln!(w, "trajectory,segment,mode,t_s,{},{}", xs.join(","), us.join(","))?;
            for (r, run) in runs.iter().enumerate() {
                for (s, seg) in run.iter().enumerate() {
                    for (t, x) in samples(seg) {
                        let a: Vec<String> = x.iter().map(|v| format!("{v:.12}")).collect();
                        let b: Vec<String> = x.iter().map(|v| format!("{:.6}", v * h_um)).collect();
                        writeln!(
                            w,
                            "{},{},{},{t:.9},{},{}",
                            r + 1,
                            s + 1,
                            seg.mode,
                            a.join(","),
                            b.join(",")
                        )?;
                    }
                }
            }
            Ok(())
        })?;
    }
    if let Some(path) = &args.output {
        let paths: Vec<trajectory_png::Path> = runs
            .iter()
            .zip(&starts)
            .map(|(run, x)| trajectory_png::Path {
                label: format!(
                    "from {} ({})",
                    Equilibrium(x.clone()).label(),
                    run.iter()
                        .map(|s| format!("u={}", s.mode))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                segments: run
                    .iter()
                    .map(|seg| (seg.mode, samples(seg).into_iter().map(|(_, x)| (x[0], x[1])).collect()))
                    .collect(),
            })
            .collect();
        let mut modes: Vec<u32> = runs.iter().flatten().map(|s| s.mode).collect();
        modes.extend(args.draw_modes.iter().flat_map(|m| m.modes().iter().copied()));
        modes.sort_unstable();
        modes.dedup();
        let img = trajectory_png::figure(&paths, &modes, h_um).map_err(|e| AppError::Failed(e.to_string()))?;
        write_file(path, |w| write_png(&img, w))?;
    }

    if args.json {
        let trajectories: Vec<serde_json::Value> = runs
            .iter()
            .zip(&starts)
            .map(|(run, x)| {
                json!({
                    "from": x.iter().map(|f| to_f64(*f)).collect::<Vec<_>>(),
                    "from_exact": x.iter().map(|f| f.to_string()).collect::<Vec<_>>(),
                    "segments": run.iter().map(|seg| json!({
                        "mode": seg.mode,
                        "t0_s": seg.t0,
                        "t1_s": seg.t1,
                        "start": seg.motions.iter().map(|m| m.start.value).collect::<Vec<_>>(),
                        "end": coord_json(&seg.end),
                        "passages": seg.passages.iter().map(|p| json!({
                            "region": p.region.label(),
                            "equilibrium": p.region.equilibrium().label(),
                            "enter_s": seg.t0 + p.enter,
                            "exit_s": p.exit.is_finite().then_some(seg.t0 + p.exit),
                        })).collect::<Vec<_>>(),
                    })).collect::<Vec<_>>(),
                    "final": coord_json(&run.last().map(|s| s.end.clone()).unwrap_or_default()),
                    "t_final_s": run.last().map_or(0.0, |s| s.t1),
                })
            })
            .collect();
        let v = json!({
            "particles": n,
            "height_um": h_um,
            "coefficients_per_s": (1..=max_mode).map(|u| a.of_mode(u).to_vec()).collect::<Vec<_>>(),
            "trajectories": trajectories,
        });
        println!("{v}");
        return Ok(());
    }
    for (r, (run, x)) in runs.iter().zip(&starts).enumerate() {
        let start = Equilibrium(x.clone());
        println!(
            "trajectory {} from {} {}",
            r + 1,
            start,
            fmt_state(&start.as_f64(), h_um)
        );
        for seg in run {
            let at: Vec<f64> = seg.motions.iter().map(|m| m.start.value).collect();
            println!(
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
                println!(
                    "      in {} from {:.3} s to {exit}: switching to mode {} there reaches {}",
                    p.region.label(),
                    seg.t0 + p.enter,
                    p.region.mode,
                    p.region.equilibrium().label()
                );
            }
        }
        if let Some(last) = run.last() {
            let end: Vec<f64> = last.end.iter().map(|c| c.value).collect();
            let exact = if last.end.iter().all(|c| c.exact.is_some()) {
                let e = Equilibrium(last.end.iter().map(|c| c.exact.unwrap()).collect());
                format!(" = {} {}", e.label(), e)
            } else {
                String::new()
            };
            println!("  t = {:.3} s: final state {}{exact}", last.t1, fmt_state(&end, h_um));
        }
    }
    for path in [&args.output, &args.csv].into_iter().flatten() {
        println!("wrote {}", path.display());
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct GraphArgs {
    /// Modes 1..N: the vertices are E^N, the union of E_1..E_N.
    #[arg(long, value_name = "N", default_value = "9", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Number of particles (the dimension of the state).
    #[arg(long, value_name = "2|3", default_value = "2", value_parser = clap::value_parser!(u32).range(2..=3))]
    pub particles: u32,
    /// Add every one-switch edge: from p play mode u, and wherever the trajectory passes
    /// through an open cube R_k(q), switching to k reaches q. Depends on the particles' A_i.
    #[arg(long)]
    pub switching: bool,
    /// Add the paper's four hand-picked edges (fig:with-diag N9; two particles, N >= 6).
    #[arg(long)]
    pub paper_edges: bool,
    /// Report how many vertices lie in a region and in how many SCCs, and whether an edge leaves
    /// it: constraints like "0<x1<1/2, x2<x1", or triangle, quarter, diagonal, anti-diagonal,
    /// x1-half, x2-half, x3-half. Repeatable.
    #[arg(long, value_name = "REGION", allow_hyphen_values = true)]
    pub region: Vec<String>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Write the vertices in the unit square coloured by SCC as PNG (two particles).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print one JSON object (vertices, edges, sccs, regions) instead of the text.
    #[arg(long)]
    pub json: bool,
}

pub fn graph_command(args: &GraphArgs) -> Result<(), AppError> {
    let n = args.particles as usize;
    let spec = GraphSpec {
        modes: args.modes,
        particles: n,
        switching: args.switching,
        paper_edges: args.paper_edges,
    };
    spec.check_size().map_err(|why| {
        if args.paper_edges && (n != 2 || args.modes < 6) {
            usage(
                "--paper-edges",
                format!("with --modes {} --particles {n}", args.modes),
                why,
            )
        } else {
            usage("--modes", args.modes, why)
        }
    })?;
    let regions = args
        .region
        .iter()
        .map(|r| Region::parse(r, n).map_err(|why| usage("--region", format!("'{r}'"), why)))
        .collect::<Result<Vec<_>, _>>()?;
    let physics = args.physics.physics(n, args.modes, true)?;
    if args.output.is_some() && n != 2 {
        return Err(usage(
            "--output",
            n,
            "the picture is of the unit square: it needs two particles (use --json)",
        ));
    }
    check_output("--output", &args.output)?;

    let a = coefficients(&physics, args.modes);
    let started = Instant::now();
    let graph = ControllabilityGraph::build(spec, Some(&a)).map_err(AppError::Failed)?;
    let sccs = graph.sccs();
    let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
    let reports: Vec<_> = regions.iter().map(|r| report(&graph, &sccs, r)).collect();

    if let Some(path) = &args.output {
        let img = graph_png::figure(&graph, &sccs).map_err(|e| AppError::Failed(e.to_string()))?;
        write_file(path, |w| write_png(&img, w))?;
    }
    if args.json {
        let v = json!({
            "modes": args.modes,
            "particles": n,
            "switching": args.switching,
            "paper_edges": args.paper_edges,
            "vertex_count": graph.vertices.len(),
            "edge_count": graph.edges.len(),
            "scc_count": sccs.components.len(),
            "largest_scc": sccs.largest(),
            "near_ties": graph.near_ties,
            "elapsed_ms": elapsed_ms,
            "coefficients_per_s": (1..=args.modes).map(|u| a.of_mode(u).to_vec()).collect::<Vec<_>>(),
            "vertices": graph.vertices.iter().enumerate().map(|(i, v)| json!({
                "id": i,
                "label": v.label(),
                "x": v.exact(),
                "x_f64": v.as_f64(),
                "scc": sccs.of_vertex[i],
            })).collect::<Vec<_>>(),
            "edges": graph.edges,
            "sccs": sccs.components.iter().enumerate().map(|(i, m)| json!({
                "id": i,
                "size": m.len(),
                "members": m,
            })).collect::<Vec<_>>(),
            "regions": reports,
        });
        println!("{v}");
        return Ok(());
    }
    let count = |f: fn(&Witness) -> bool| graph.edges.iter().filter(|e| f(&e.witness)).count();
    println!(
        "controllability graph G_{}: {} particles, {} vertices, {} edges ({} step 1, {} switching, {} paper), {} SCCs, largest {}",
        args.modes,
        n,
        graph.vertices.len(),
        graph.edges.len(),
        count(|w| matches!(w, Witness::Settle { .. })),
        count(|w| matches!(w, Witness::Switch { .. })),
        count(|w| matches!(w, Witness::Paper)),
        sccs.components.len(),
        sccs.largest()
    );
    if graph.near_ties > 0 {
        println!(
            "  {} near-simultaneous border crossings merged (cubes held for no usable time)",
            graph.near_ties
        );
    }
    for r in &reports {
        let definition = if r.definition == r.region {
            String::new()
        } else {
            format!(" ({})", r.definition)
        };
        println!(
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
    println!("  built in {elapsed_ms:.1} ms (graph and SCCs)");
    if let Some(path) = &args.output {
        println!("wrote {}", path.display());
    }
    Ok(())
}

#[derive(Args, Debug)]
pub struct PotentialArgs {
    /// The mode u whose Gorkov potential is drawn.
    #[arg(long, value_name = "U", default_value = "3", value_parser = mode_count, allow_hyphen_values = true)]
    pub mode: u32,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Pixels per side of the map.
    #[arg(long, value_name = "PX", default_value = "600", value_parser = clap::value_parser!(u32).range(16..=4000))]
    pub pixels: u32,
    /// The PNG to write.
    #[arg(short, long, value_name = "PATH", required = true)]
    pub output: PathBuf,
}

pub fn potential_command(args: &PotentialArgs) -> Result<(), AppError> {
    let physics = args.physics.physics(2, args.mode, false)?;
    check_output("--output", &Some(args.output.clone()))?;
    let img =
        heatmap::potential_figure(&physics, args.mode, args.pixels).map_err(|e| AppError::Failed(e.to_string()))?;
    write_file(&args.output, |w| write_png(&img, w))?;
    println!("wrote {}", args.output.display());
    Ok(())
}

#[derive(Args, Debug)]
pub struct HullArgs {
    /// The state x: X1,X2 scaled in ]0,1[ (0.3, 1/6) or lengths (240um).
    #[arg(long, value_name = "X1,X2", required = true, value_parser = position_list, allow_hyphen_values = true)]
    pub at: PositionList,
    /// Mode counts N to compare, one panel each (modes 1..N), e.g. 3,4.
    #[arg(long, value_name = "N,...", default_value = "3,4", value_delimiter = ',', value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: Vec<u32>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Write the vectors f_u(x) and their convex hull, one panel per N, as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

pub fn hull_command(args: &HullArgs) -> Result<(), AppError> {
    let x = resolve_state("--at", &args.at, args.physics.height)?;
    if x.len() != 2 {
        return Err(usage(
            "--at",
            x.len(),
            "the hull is drawn for two particles: give X1,X2",
        ));
    }
    let max = *args.modes.iter().max().expect("clap requires a value");
    let physics = args.physics.physics(2, max, false)?;
    check_output("--output", &args.output)?;
    let xf: Vec<f64> = x.iter().map(|f| to_f64(*f)).collect();
    let panels: Vec<hull_png::Panel> = args
        .modes
        .iter()
        .map(|&n| {
            let modes = ModeSet::first(n).expect("checked");
            let sines: Vec<[f64; 2]> = (1..=n)
                .map(|u| {
                    let s = |f: Fraction| crate::grid::exact_sine(exact_residue(f, u), *f.denom() as u64);
                    [s(x[0]), s(x[1])]
                })
                .collect();
            let vectors = physical_vectors(&physics, &modes, &sines);
            let class = classify_vectors(vectors.iter().copied());
            hull_png::Panel {
                modes: n,
                hull: convex_hull(&vectors),
                authority: crate::authority::authority(&vectors),
                vectors,
                class,
            }
        })
        .collect();
    let h_um = args.physics.height.micrometers();
    if let Some(path) = &args.output {
        let img = hull_png::figure(&panels, &xf, h_um).map_err(|e| AppError::Failed(e.to_string()))?;
        write_file(path, |w| write_png(&img, w))?;
    }
    if args.json {
        let v = json!({
            "at": xf,
            "at_um": xf.iter().map(|v| v * h_um).collect::<Vec<_>>(),
            "panels": panels.iter().map(|p| json!({
                "modes": p.modes,
                "class": p.class,
                "locally_controllable": p.class == Class::Interior,
                "authority_um_per_s": p.authority,
                "vectors_um_per_s": p.vectors.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        });
        println!("{v}");
        return Ok(());
    }
    println!("x = {}", fmt_state(&xf, h_um));
    for p in &panels {
        println!(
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
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// `u * num mod den` for `x = num / den`: `sin(2 pi u x) = exact_sine(r, den)`, exact zeros.
fn exact_residue(x: Fraction, u: u32) -> u64 {
    ((*x.numer() as i128 * u as i128).rem_euclid(*x.denom() as i128)) as u64
}

#[derive(Args, Debug)]
pub struct AuthorityArgs {
    /// Play modes 1..N.
    #[arg(long, value_name = "N", default_value = "5", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Grid spacing on both axes (points at SPACING, 2 SPACING, ... below H).
    #[arg(long, value_name = "LEN", default_value = "5um", value_parser = length, allow_hyphen_values = true)]
    pub spacing: Length,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Write the authority map with a colour bar (um/s) as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print the JSON summary (distribution) instead of the text.
    #[arg(long)]
    pub json: bool,
}

/// The largest authority grid: a 2000 x 2000 grid takes a few seconds per mode.
const MAX_AUTHORITY_CELLS: u64 = 4_000_000;

pub fn authority_command(args: &AuthorityArgs) -> Result<(), AppError> {
    let modes = ModeSet::first(args.modes).map_err(|why| usage("--modes", args.modes, why))?;
    let physics = args.physics.physics(2, args.modes, false)?;
    let grid = Grid::new(args.spacing, args.physics.height, 2).map_err(|why| usage("--spacing", args.spacing, why))?;
    if grid.cells().is_none_or(|c| c > MAX_AUTHORITY_CELLS) {
        return Err(usage(
            "--spacing",
            args.spacing,
            format!(
                "gives a {} x {} grid, more than the {MAX_AUTHORITY_CELLS} cells the authority map may take",
                grid.points, grid.points
            ),
        ));
    }
    check_output("--output", &args.output)?;
    let started = Instant::now();
    let values = authority_map(&grid, &modes, &physics);
    let summary = summarise(&grid, &values, 20);
    let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
    if let Some(path) = &args.output {
        let img = heatmap::authority_figure(&grid, &values, &summary, &modes.describe())
            .map_err(|e| AppError::Failed(e.to_string()))?;
        write_file(path, |w| write_png(&img, w))?;
    }
    if args.json {
        let mut v = serde_json::to_value(&summary).expect("summary serialises");
        v["modes"] = json!(modes.modes());
        v["grid"] = json!([grid.points, grid.points]);
        v["elapsed_ms"] = json!(elapsed_ms);
        println!("{v}");
        return Ok(());
    }
    let s = &summary;
    println!(
        "control authority, modes {} on a {} x {} grid: {} of {} cells controllable ({:.1} %)",
        modes.describe(),
        grid.points,
        grid.points,
        s.controllable,
        s.points,
        s.percent_controllable
    );
    println!(
        "  over them, um/s: max {:.4} at ({:.0}, {:.0}) um, mean {:.4}, median {:.4}, p10 {:.4}, p90 {:.4}",
        s.max_um_per_s,
        s.argmax_um[0],
        s.argmax_um[1],
        s.mean_um_per_s,
        s.median_um_per_s,
        s.p10_um_per_s,
        s.p90_um_per_s
    );
    println!("  {elapsed_ms:.1} ms");
    if let Some(path) = &args.output {
        println!("wrote {}", path.display());
    }
    Ok(())
}
