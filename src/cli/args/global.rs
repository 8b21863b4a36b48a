//! The flags of the commands about one state or the whole state space: `trajectory`, `graph`,
//! `potential`, `hull`, `authority`, `plan`.

use super::*;
use clap::Args;
use std::path::PathBuf;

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
    #[arg(long, value_name = "LIST", value_parser = mode_list, allow_hyphen_values = true)]
    pub draw_modes: Option<ModeSet>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub field: FieldArgs,
    /// Samples per step in the CSV and the figure.
    #[arg(long, value_name = "N", default_value = "400", value_parser = clap::value_parser!(u32).range(2..=100_000), allow_hyphen_values = true)]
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

#[derive(Args, Debug)]
pub struct GraphArgs {
    /// Modes 1..N: the vertices are E^N, the union of E_1..E_N.
    #[arg(long, value_name = "N", default_value = "9", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Number of particles (the dimension of the state).
    #[arg(long, value_name = "2|3", default_value = "2", value_parser = clap::value_parser!(u32).range(2..=3), allow_hyphen_values = true)]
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
    #[command(flatten)]
    pub field: FieldArgs,
    /// Write the vertices in the unit square coloured by SCC as PNG (two particles).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print one JSON object (vertices, edges, sccs, regions) instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct PotentialArgs {
    /// The mode u whose Gorkov potential is drawn.
    #[arg(long, value_name = "U", default_value = "3", value_parser = mode_count, allow_hyphen_values = true)]
    pub mode: u32,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Pixels per side of the map.
    #[arg(long, value_name = "PX", default_value = "600", value_parser = clap::value_parser!(u32).range(16..=4000), allow_hyphen_values = true)]
    pub pixels: u32,
    /// The PNG to write.
    #[arg(short, long, value_name = "PATH", required = true)]
    pub output: PathBuf,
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
    #[command(flatten)]
    pub field: FieldArgs,
    /// Write the vectors f_u(x) and their convex hull, one panel per N, as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct AuthorityArgs {
    /// Play modes 1..N.
    #[arg(long, value_name = "N", default_value = "5", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    #[command(flatten)]
    pub spacing: SpacingArg,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub field: FieldArgs,
    /// With a field that has a std column: also count the cells where the hull keeps a ball
    /// around 0 larger than K times the uncertainty of the mode vectors (the largest
    /// |(s_1 std_u(X_1), s_2 std_u(X_2))| over the modes), i.e. authority > K sigma.
    #[arg(long, value_name = "K", value_parser = robust_k, requires = "field", allow_hyphen_values = true)]
    pub robust: Option<f64>,
    /// Write the authority map with a colour bar (um/s) as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print the JSON summary (distribution) instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Start: an equilibrium label such as E3(1,1) (mode 3, cells 1 and 1: (1/6, 1/6)), or a
    /// state X1,X2 in scaled coordinates (1/6) or lengths (100um). A start that is not a
    /// vertex of G_N first settles under the fastest mode (or --first-mode).
    #[arg(long, value_name = "E3(1,1)|X1,X2", required = true, value_parser = plan_point, allow_hyphen_values = true)]
    pub from: PlanPoint,
    /// Target: a vertex of G_N, as a label (E6(3,2)) or its exact coordinates (5/12,1/4, or
    /// lengths such as 500um,200um).
    #[arg(long, value_name = "E6(3,2)|X1,X2", required = true, value_parser = plan_point, allow_hyphen_values = true)]
    pub to: PlanPoint,
    /// Modes 1..N: the graph G_N over E^N, the union of E_1..E_N.
    #[arg(long, value_name = "N", default_value = "9", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Number of particles (the dimension of the state).
    #[arg(long, value_name = "2|3", default_value = "2", value_parser = clap::value_parser!(u32).range(2..=3), allow_hyphen_values = true)]
    pub particles: u32,
    /// Also use the one-switch edges: play u, switch to k while the trajectory is inside
    /// R_k(q). The switch time is the fastest of 65 times in the middle 80 % of the window.
    #[arg(long)]
    pub switching: bool,
    /// Settle the start under mode K first [default: the fastest mode, for a start that is
    /// not a vertex; none for a vertex].
    #[arg(long, value_name = "K", value_parser = mode_count, allow_hyphen_values = true)]
    pub first_mode: Option<u32>,
    /// Per-hop tolerance as a fraction of H: each mode is held until every coordinate is
    /// within TOL of the hop's equilibrium (1e-10 H = 0.08 pm at H = 800 um: far below any
    /// measurement, so that the end of the simulated schedule lands within 1e-9 of the target).
    #[arg(long, value_name = "TOL", default_value = "1e-10", value_parser = plan_tolerance, allow_hyphen_values = true)]
    pub tolerance: f64,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Write the path in the (X1, X2) plane in um, with the equilibria visited, as PNG (two
    /// particles).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Write the schedule: step,mode,duration_s,t_start_s,t_end_s,from,to.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Print one JSON object (schedule, total time, verified end state, components) instead
    /// of the text.
    #[arg(long)]
    pub json: bool,
}
