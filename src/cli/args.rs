//! The command line, parsed into typed values by clap (derive). Every value parser names
//! what is wrong with the value; clap adds the flag.

use clap::{Args, Parser, Subcommand};
use gridmap::backend::BackendChoice;
use gridmap::class::Hull;
use gridmap::dynamics::{Hold, Step};
use gridmap::equilibria::{Fraction, parse_fraction};
use gridmap::field::Outside;
use gridmap::gpu::interior_nd::NdLayout;
use gridmap::model::{MAX_MODE, ModeSet, defaults};
use gridmap::sampling::Positions;
use gridmap::units::{Length, parse_number, parse_with_units};
use std::path::PathBuf;

const ABOUT: &str = "Which configurations of particles can multi-modal acoustic actuation steer? \
Maps local controllability (0 in the interior of the convex hull of the mode vectors, eq. (13) of the paper) \
over the state space of p particles in a 1-D standing-wave channel (two by default), samples it for many \
particles, and builds the global controllability graph of section III.";

#[derive(Parser, Debug)]
#[command(name = "gridmap", version, about = ABOUT, subcommand_negates_reqs = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub map: MapArgs,
    /// Where the kernels run. auto: a GPU adapter when one works and the grid is large enough
    /// to gain from it (software adapters only when named with --adapter), else the CPU path,
    /// with a one-line note saying which and why; gpu: a GPU adapter or an error; cpu: the CPU path.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto, global = true)]
    pub backend: BackendChoice,
    /// Use the adapter NAME names (any case): a backend (vulkan, metal, dx12, gl), BACKEND:TEXT
    /// (gl:llvmpipe), or part of the adapter's name; see `gridmap adapters`.
    #[arg(long, value_name = "NAME", global = true)]
    pub adapter: Option<String>,
    /// Layout of the n-dimensional GPU kernel (p-particle grids, sweep, wendel). auto: one
    /// invocation per sample for small tests (tableau up to 1024 entries), one workgroup of
    /// 64 lanes per sample for larger ones or where one invocation cannot run them.
    #[arg(long, value_enum, default_value_t = NdLayout::Auto, global = true)]
    pub nd_layout: NdLayout,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The controllable percentage for N = FROM..TO (modes 1..N) on one grid, and the smallest
    /// N reaching the target (the paper: about 10 for 80 %).
    Modes(ModesArgs),
    /// Times the paper grid and a 64 M-cell grid (--suite grid), the paper's sweep, p = 60 /
    /// N = 600 and Wendel (--suite sweep), or both, on the CPU path and on a GPU adapter when
    /// one opens, with one summary table; with --peer, runs the Python way of doing it beside.
    Bench(BenchArgs),
    /// Lists every GPU adapter found (name, backend, device type, the limits that matter).
    Adapters(AdaptersArgs),
    /// The paper's multi-particle sweep (fig:multiple_part): for each particle count p and mode
    /// count N, the share of sampled states that are locally controllable, with 95 % Wilson
    /// score intervals. Shardable (--shard K/M, then `gridmap merge`).
    Sweep(SweepArgs),
    /// Adds up the parts of a sharded sweep (`gridmap sweep --shard K/M -o part.json`) or of a
    /// sharded steering study (`gridmap steer --trials K --shard K/M -o part.json`) into the
    /// result of the unsharded run.
    Merge(MergeArgs),
    /// Checks the n-dimensional test against Wendel's theorem: the share of N Gaussian vectors
    /// in R^P that positively span, measured, with its Wilson interval and the exact value.
    Wendel(WendelArgs),
    /// Regenerates every figure of the paper that has data behind it and writes REPORT.md and
    /// report.json: each number the paper states beside gridmap's, and whether they agree.
    Reproduce(ReproduceArgs),
    /// Simulates a schedule of modes from a start state in closed form: the state at each
    /// switch, the regions of attraction passed, the final state; PNG and CSV of the path.
    Trajectory(TrajectoryArgs),
    /// The controllability graph over the assignable stable equilibria E^N, its strongly
    /// connected components, and regions checked against it (section III of the paper).
    Graph(GraphArgs),
    /// The shortest-time open-loop schedule of modes from a start to a target equilibrium
    /// over the controllability graph (Dijkstra), checked by simulating it in closed form;
    /// refuses a target no chain of edges reaches, saying why.
    Plan(PlanArgs),
    /// The Gorkov potential of two particles under one mode, with the equilibria marked.
    Potential(PotentialArgs),
    /// The mode vectors f_u(x) and their convex hull at one state, for several mode counts.
    Hull(HullArgs),
    /// Control authority over the two-particle grid: the speed (um/s) mode mixing can give in
    /// the worst direction (0 where not locally controllable).
    Authority(AuthorityArgs),
    /// Closed-loop steering, simulated: from --from to --to, a controller (lp: the fastest mix
    /// of modes exactly toward the target; greedy: the single mode whose one-step prediction
    /// lands nearest) picks what to play each --step, the plant moves (exact dynamics, with
    /// Brownian motion and tracking noise if asked). With --trials K: the success rate S over
    /// random start/target pairs beside the controllable share R, per (p, N) and policy.
    /// Exit status of one run, as `plan`'s: 0 when the target is reached, 1 when it is not
    /// (stuck or timed out; the report and files are still written), 2 for a usage error. A
    /// study (--trials) exits 0 whatever its success rate.
    Steer(SteerArgs),
    /// A long-running controller for a lab's own tracking loop: one JSON request per tracked
    /// frame ({"positions_um": [...], "targets_um": [...]}) on stdin or a TCP socket, one JSON
    /// reply per line ({"mode": u, "weights": [...], "speed_um_s": ..., "margin": ...,
    /// "class": ..., "controllable": ..., "authority_um_s": ...}). Bad requests get
    /// {"error": "..."} and the controller keeps serving. Positions must lie strictly inside
    /// the channel (the walls are refused, as by `steer` and `hull`); a request line may hold
    /// at most 1 MB (a longer one gets an error reply and is skipped; on a socket the
    /// connection is closed). Threshold on authority_um_s (the speed available in every
    /// direction, two particles), not on margin (a shape measure on unit vectors).
    Controller(ControllerArgs),
    /// Measured or simulated mode fields (the input of --field): write the ideal model in the
    /// input format (`field export`), or plot a file's profiles and equilibria (`field show`).
    #[command(subcommand)]
    Field(FieldCommand),
}

#[derive(Subcommand, Debug)]
pub enum FieldCommand {
    /// Writes the ideal field (the paper's modes) as a field file: the velocity of the
    /// reference particle (particle 1: --radii's first, 1 um by default) in um/s, at X = k
    /// SPACING (k = 0, 1, ... up to the channel height: the grid's points and the walls) or
    /// at K evenly spaced samples from wall to wall. Read back with --field, it gives the
    /// ideal analyses' verdicts cell for cell.
    Export(FieldExportArgs),
    /// Plots every mode's profile of a field file (each scaled to its peak), its std band and
    /// its equilibria (stable, unstable, uncertain), and lists the equilibria with their
    /// regions of attraction; --json prints the same data.
    Show(FieldShowArgs),
}

#[derive(Args, Debug)]
pub struct FieldExportArgs {
    /// Modes 1..N.
    #[arg(long, value_name = "N", default_value = "5", value_parser = mode_count, allow_hyphen_values = true, conflicts_with = "mode_set")]
    pub modes: u32,
    /// An explicit set of modes instead, e.g. 1,3,5-9.
    #[arg(long, value_name = "LIST", value_parser = mode_list, allow_hyphen_values = true)]
    pub mode_set: Option<ModeSet>,
    /// Sample spacing: X = k SPACING, k = 0, 1, ..., up to the channel height.
    #[arg(long, value_name = "LEN", value_parser = length_arg, allow_hyphen_values = true, conflicts_with = "samples")]
    pub spacing: Option<LengthArg>,
    /// K evenly spaced samples from wall to wall instead (K >= 4).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(4..=10_000_000))]
    pub samples: Option<u64>,
    /// The file's layout: wide (x, then a column per mode) or long (mode,x,value).
    #[arg(long, value_enum, default_value_t = gridmap::field::export::Layout::Wide)]
    pub layout: gridmap::field::export::Layout,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// The field file to write.
    #[arg(short, long, value_name = "PATH", required = true)]
    pub output: PathBuf,
}

#[derive(Args, Debug)]
pub struct FieldShowArgs {
    /// The field file (the layouts --field reads).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Units where the file's header does not name them (as --field-units).
    #[arg(long, value_name = "x=LEN,value=UNIT")]
    pub field_units: Option<String>,
    /// Radius of the reference particle (as --field-radius).
    #[arg(long, value_name = "LEN", value_parser = length_arg, allow_hyphen_values = true)]
    pub field_radius: Option<LengthArg>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Write the plot of the profiles as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print one JSON object (the profiles' samples and their equilibria) instead of the text.
    #[arg(long)]
    pub json: bool,
}

/// The channel, shared by every command.
#[derive(Args, Debug, Clone)]
pub struct ChannelArgs {
    /// Channel height H (the wall-to-wall distance of the standing wave).
    #[arg(long, value_name = "LEN", default_value_t = LengthArg::from(defaults::height()), value_parser = length_arg, allow_hyphen_values = true)]
    pub height: LengthArg,
}

/// The grid spacing, shared by every gridded command.
#[derive(Args, Debug, Clone)]
pub struct SpacingArg {
    /// Grid spacing: points at SPACING, 2 SPACING, ... below the channel height, on every axis.
    /// A length with its unit: 5um, 5µm, 0.005mm, 5e-6m.
    #[arg(long, value_name = "LEN", default_value_t = LengthArg::from(Length::from_um(defaults::SPACING_UM)), value_parser = length_arg, allow_hyphen_values = true)]
    pub spacing: LengthArg,
}

/// Grid geometry and verdict counting, shared by the counting commands.
#[derive(Args, Debug, Clone)]
pub struct GridArgs {
    #[command(flatten)]
    pub spacing: SpacingArg,
    /// Which points count as controllable. strict: 0 in the interior of co F(x), the paper's
    /// definition; closed: also the boundary, what a Delaunay point-in-hull test reports (the
    /// paper's 58.4 % for N = 5).
    #[arg(long, value_enum, default_value_t = Hull::Strict)]
    pub hull: Hull,
    /// Print one JSON object on stdout instead of the human summary.
    #[arg(long)]
    pub json: bool,
}

/// A measured or simulated field instead of the ideal sinusoids (README "Your own device").
#[derive(Args, Debug, Clone)]
pub struct FieldArgs {
    /// Read the modes' velocity profiles from FILE instead of the ideal sin(2 pi u x): a wide
    /// table (x, then one column per mode, separated by commas, tabs or spaces; COMSOL's
    /// cut-line export is one) or a long CSV (mode,x,value[,std]). The modes are the file's
    /// columns, numbered 1, 2, ... in file order (--modes N plays the first N). The profile is
    /// that of a reference particle; particle i moves (a_i/a_ref)^2 Phi_i/Phi_1 times as fast
    /// (radiation force ~ a^3 Phi, Stokes drag ~ a), which changes speeds, not verdicts.
    /// Values between samples are interpolated linearly; a tabulated field is never folded
    /// (it lacks the grid's symmetries).
    #[arg(long, value_name = "FILE")]
    pub field: Option<PathBuf>,
    /// Units of the field file where its header does not name them: x=LEN (m, mm, um, nm) and
    /// value=UNIT, one of a speed (um/s, mm/s: a velocity), a force (N, pN, fN: divided by the
    /// Stokes drag 6 pi eta a_ref), a potential energy (J, fJ: the force is -dU/dx) or a
    /// displacement per actuation step (um/step, with step=DURATION such as step=0.2s). Units
    /// in the file's header (`x (um)`, `(pN)`, COMSOL's `% Length unit`) need no flag; a file
    /// with neither is refused.
    #[arg(long, value_name = "x=LEN,value=UNIT", requires = "field")]
    pub field_units: Option<String>,
    /// Radius of the reference particle the field describes (its Stokes drag, and the scale
    /// of every other particle). Default: the first particle's radius (1 um).
    #[arg(long, value_name = "LEN", value_parser = length_arg, requires = "field", allow_hyphen_values = true)]
    pub field_radius: Option<LengthArg>,
    /// Grid points or samples outside the field's measured range: refuse (no extrapolation;
    /// the error names the range) or zero (no motion there).
    #[arg(long, value_enum, default_value_t = Outside::Refuse, requires = "field")]
    pub field_outside: Outside,
}

/// The device of eq. (4), shared by every command that computes speeds, times or the graph.
/// Defaults come from `model::defaults`.
#[derive(Args, Debug, Clone)]
pub struct PhysicsArgs {
    /// Particle radii a_i, one per particle. Default: 1 um and 2 um, and 1.5 um for every
    /// further particle. Radii change speeds, not which states are controllable.
    #[arg(long, value_name = "LEN,...", value_parser = length_list, allow_hyphen_values = true)]
    pub radii: Option<LengthList>,
    /// Acoustic contrast factors Phi_i (dimensionless, nonzero): one for all particles or one
    /// per particle. Default: polystyrene-like in water. The graph and trajectories need
    /// positive ones (particles gather at the pressure nodes, as E_k assumes).
    #[arg(long, value_name = "PHI[,PHI]", default_value_t = defaults::CONTRAST.to_string(), allow_hyphen_values = true)]
    pub contrast: String,
    /// Acoustic energy density E_ac of the modes in J/m^3 (positive): one for all modes or
    /// one per mode played.
    #[arg(long, value_name = "E[,E...]", default_value_t = defaults::ENERGY.to_string(), allow_hyphen_values = true)]
    pub energy: String,
    /// Dynamic viscosity eta of the fluid in Pa s (or with a unit: 0.89mPa.s). Default: water.
    #[arg(long, value_name = "ETA", default_value = defaults::VISCOSITY_TEXT, value_parser = viscosity_arg, allow_hyphen_values = true)]
    pub viscosity: NumberArg,
    #[command(flatten)]
    pub channel: ChannelArgs,
}

/// Shared by the counting commands.
const NO_FOLD_HELP: &str = "Visit every cell even when counting only. By default a count on a grid that \
x -> 1 - x maps onto itself visits one eighth of it: the verdict is exactly invariant under \
reflecting either coordinate and under swapping the particles, so the counts are the same.";

#[derive(Args, Debug)]
pub struct MapArgs {
    /// Play modes 1..N.
    #[arg(long, value_name = "N", default_value = "5", value_parser = mode_count, allow_hyphen_values = true, conflicts_with = "mode_set")]
    pub modes: u32,
    /// Play an explicit set of modes instead, e.g. 1,3,5-9.
    #[arg(long, value_name = "LIST", value_parser = mode_list, allow_hyphen_values = true)]
    pub mode_set: Option<ModeSet>,
    #[command(flatten)]
    pub grid: GridArgs,
    /// Number of particles p: the map covers the full p-dimensional grid (p^dims cells). For
    /// p > 2 the picture shows, over (x1, x2), the controllable share across the other
    /// coordinates.
    #[arg(long, value_name = "P", default_value = "2", value_parser = map_particles, allow_hyphen_values = true)]
    pub particles: u32,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub field: FieldArgs,
    /// Write the map as PNG (axes in µm, legend). Without it only the counts are computed.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// With -o: write the bare map instead, one pixel per cell, origin bottom-left.
    #[arg(long, requires = "output")]
    pub raw: bool,
    /// Write one row per cell: x1_um,x2_um,class.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    #[arg(long, help = NO_FOLD_HELP)]
    pub no_fold: bool,
}

#[derive(Args, Debug)]
pub struct ModesArgs {
    /// Smallest mode count N of the table.
    #[arg(long, value_name = "N", default_value = "1", value_parser = mode_count, allow_hyphen_values = true)]
    pub from: u32,
    /// Largest mode count N of the table.
    #[arg(long, value_name = "N", default_value = "20", value_parser = mode_count, allow_hyphen_values = true)]
    pub to: u32,
    /// The percentage to reach, under --hull.
    #[arg(long, value_name = "PCT", default_value = "80", value_parser = percent, allow_hyphen_values = true)]
    pub target: f64,
    #[command(flatten)]
    pub grid: GridArgs,
    #[command(flatten)]
    pub channel: ChannelArgs,
    #[command(flatten)]
    pub field: FieldArgs,
    #[arg(long, help = NO_FOLD_HELP)]
    pub no_fold: bool,
}

/// Which workloads `gridmap bench` times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchSuite {
    /// The two-particle grids.
    Grid,
    /// The sampled p-particle workloads: the paper's sweep, p = 60 / N = 600, Wendel.
    Sweep,
    /// Steering: the controller's latency per decision (p = 2 / N = 10, p = 60 / N = 600) and
    /// a 1,000-trial p = 2 study.
    Steer,
    /// All of them.
    All,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Workloads to time.
    #[arg(long, value_enum, default_value_t = BenchSuite::Grid)]
    pub suite: BenchSuite,
    /// Also run ../shared/peers/paper_method.py on the same work (needs python3 with numpy
    /// and scipy): `grid` beside the grid suite, `sweep` on a subset beside the sweep suite.
    #[arg(long)]
    pub peer: bool,
    /// Samples per (p, N) the peer's sweep runs (its time is scaled to the full sweep's
    /// tests by its measured tests per second).
    #[arg(long, value_name = "S", default_value = "20", value_parser = sample_count)]
    pub peer_samples: u64,
    /// Path of the Python peer.
    #[arg(long, value_name = "PATH", default_value = "../shared/peers/paper_method.py")]
    pub peer_path: PathBuf,
    /// Path of the LP peer that `--peer` runs beside the sweep suite's p = 60 and p = 30
    /// rows (HiGHS's dual simplex through highspy: needs python3 with numpy and highspy).
    #[arg(long, value_name = "PATH", default_value = "../shared/peers/highs_tuned.py")]
    pub lp_peer_path: PathBuf,
    /// Repetitions of each workload; the median is reported.
    #[arg(long, value_name = "R", default_value = "5", value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeat: u32,
    /// Spacing of the large grid (counts only).
    #[arg(long, value_name = "LEN", default_value = "0.1um", value_parser = length)]
    pub large_spacing: Length,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct AdaptersArgs {
    /// Print one JSON list instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Shared by the sampled commands.
const SEED_HELP: &str = "Seed of the random samples: the same seed gives the same numbers, whatever the \
thread count or the shard split.";

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Particle counts p: a range FROM-TO or one count.
    #[arg(long, value_name = "P|FROM-TO", default_value = "2-10", value_parser = particle_range)]
    pub particles: (u32, u32),
    /// Mode counts N (modes 1..N played): a range FROM-TO or one count.
    #[arg(long, value_name = "N|FROM-TO", default_value = "2-20", value_parser = mode_range)]
    pub modes: (u32, u32),
    /// Sample points per particle count (the same points for every N, as in the paper).
    #[arg(long, value_name = "S", default_value = "3000", value_parser = sample_count, allow_hyphen_values = true)]
    pub samples: u64,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP)]
    pub seed: u64,
    /// Where the samples lie. grid: uniform over the points of the p-dimensional grid (the
    /// paper's figure; many fall on the grid's degenerate hyperplanes at large p, see DESIGN.md
    /// section 3); continuous: positions X_i uniform in ]0, H[ (x_i = X_i/H in ]0, 1[) per
    /// coordinate.
    #[arg(long, value_enum, default_value_t = Positions::Grid)]
    pub positions: Positions,
    #[command(flatten)]
    pub grid: GridArgs,
    #[command(flatten)]
    pub channel: ChannelArgs,
    #[command(flatten)]
    pub field: FieldArgs,
    /// Write the plot (percentage against N, one line per p, Wilson bounds dashed) as PNG;
    /// with --shard, write this part's counts as JSON instead (for `gridmap merge`).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Write one row per (p, N).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Run only the K-th of M disjoint parts of the samples (1 <= K <= M) and write it to -o.
    #[arg(long, value_name = "K/M", value_parser = shard, requires = "output")]
    pub shard: Option<(u64, u64)>,
    /// Solve one LP per (sample, N) instead of searching each sample's smallest controllable N
    /// (same numbers: the verdict is monotone in N; slower, for checking and timing).
    #[arg(long)]
    pub direct: bool,
}

/// What the controller believes and how it steers, shared by `steer` and `controller`.
#[derive(Args, Debug, Clone)]
pub struct ControlArgs {
    /// The policy: lp (the fastest mix of modes moving the state exactly toward the target,
    /// a linear program; where none exists, the single mode with the best angle to the
    /// target) or greedy (the single mode whose exact one-step prediction lands nearest the
    /// target). With --trials, a comma list runs each (lp,greedy).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "lp")]
    pub policy: Vec<gridmap::steer::policy::Policy>,
    /// Control step: the controller decides once per step (a tracked frame), s (or ms).
    #[arg(long, value_name = "DURATION", default_value = "0.2s", value_parser = duration_arg)]
    pub step: f64,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub field: FieldArgs,
}

#[derive(Args, Debug)]
pub struct SteerArgs {
    /// Start state X1,X2,...: lengths (100um) or scaled coordinates in ]0,1[. One run; not
    /// with --trials.
    #[arg(long, value_name = "X1,X2,...", value_parser = position_list, allow_hyphen_values = true, required_unless_present = "trials", conflicts_with = "trials")]
    pub from: Option<PositionList>,
    /// Target state, as --from.
    #[arg(long, value_name = "X1,X2,...", value_parser = position_list, allow_hyphen_values = true, required_unless_present = "trials", conflicts_with = "trials")]
    pub to: Option<PositionList>,
    /// Modes 1..N; with --trials a range FROM-TO (each N is a row of the study).
    #[arg(long, value_name = "N|FROM-TO", default_value = "5", value_parser = mode_range)]
    pub modes: (u32, u32),
    #[command(flatten)]
    pub control: ControlArgs,
    /// How weights become motion. multiplex: one mode at a time, each --substep, chosen by a
    /// duty-cycle accumulator (what a one-frequency source does); continuous: the weighted
    /// average of the modes' velocities for the whole step (the limit of fast switching).
    #[arg(long, value_enum, default_value_t = gridmap::steer::simulate::Mixing::Multiplex)]
    pub mixing: gridmap::steer::simulate::Mixing,
    /// Sub-step of the multiplexed mix (how long one mode plays before the next is chosen);
    /// default 20ms, and no longer than --step.
    #[arg(long, value_name = "DURATION", value_parser = duration_arg)]
    pub substep: Option<f64>,
    /// Reached when every particle is within this distance of its target (positive).
    #[arg(long, value_name = "LEN", default_value = "5um", value_parser = length_arg, allow_hyphen_values = true)]
    pub tolerance: LengthArg,
    /// Give up after this long (simulated time).
    #[arg(long, value_name = "DURATION", default_value = "600s", value_parser = duration_arg)]
    pub timeout: f64,
    /// Brownian motion of the particles, D = k_B T / (6 pi eta a_i) (about 0.3 um per 0.2 s
    /// for a 1 um particle in water).
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    pub brownian: OnOff,
    /// Temperature of the fluid for the Brownian motion, K.
    #[arg(long, value_name = "T", default_value = "298K", value_parser = temperature_arg)]
    pub temperature: f64,
    /// Standard deviation of the tracked positions the controller sees, per coordinate.
    #[arg(long, value_name = "LEN", default_value = "0um", value_parser = length_arg)]
    pub tracking_noise: LengthArg,
    /// The plant's field, where it differs from the controller's (--field, or the ideal
    /// modes): model error. Read like --field (units from its header, or --field-units).
    #[arg(long, value_name = "FILE")]
    pub plant_field: Option<PathBuf>,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP)]
    pub seed: u64,
    /// Run K trials per (p, N) and policy between random start/target pairs (trial k starts
    /// at the sample k of `gridmap sweep`) and report the success rate S beside R. Without
    /// --radii the particles' radii are the sweep's (1 um, 2 um, then uniform in [1, 2] um from
    /// the seed): particles of equal radius keep their order under every mode.
    #[arg(long, value_name = "K", value_parser = sample_count)]
    pub trials: Option<u64>,
    /// With --trials: particle counts p, a range FROM-TO or one count.
    #[arg(long, value_name = "P|FROM-TO", default_value = "2", value_parser = particle_range, requires = "trials")]
    pub particles: (u32, u32),
    /// With --trials: where the starts lie (as `gridmap sweep --positions`).
    #[arg(long, value_enum, default_value_t = Positions::Continuous, requires = "trials")]
    pub positions: Positions,
    /// With --trials: where the targets lie. same-side: uniform, then moved to the start's side
    /// of every node common to all modes (for modes 1..N the channel's middle, which no
    /// noise-free trajectory crosses); anywhere: uniform over the channel.
    #[arg(long, value_enum, default_value_t = gridmap::steer::trials::Targets::SameSide, requires = "trials")]
    pub targets: gridmap::steer::trials::Targets,
    /// The grid of --positions grid and of the map under the path in the figure.
    #[command(flatten)]
    pub spacing: SpacingArg,
    /// One run: the path over the local-controllability map as PNG (two particles), or the
    /// coordinates against time (more). With --trials: S against R and against 1 - p/N; with
    /// --shard, this part's counts as JSON (for `gridmap merge`).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// One run: one row per control step (time, positions, modes played, weights, margin).
    /// With --trials: one row per (p, N, policy).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// With --trials: run only the K-th of M disjoint parts of the trials and write it to -o.
    #[arg(long, value_name = "K/M", value_parser = shard, requires_all = ["output", "trials"])]
    pub shard: Option<(u64, u64)>,
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Args, Debug)]
pub struct ControllerArgs {
    /// Modes 1..N the controller may play (a request may ask for fewer with "modes").
    #[arg(long, value_name = "N", default_value = "5", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Number of particles the field's physics describes (their radii: --radii).
    #[arg(long, value_name = "P", default_value = "2", value_parser = particle_count)]
    pub particles: u32,
    #[command(flatten)]
    pub control: ControlArgs,
    /// Serve JSON lines on a TCP socket at ADDRESS (e.g. 127.0.0.1:7878) instead of stdin and
    /// stdout. Clients are served concurrently, at most --max-clients at once (one more is
    /// told so in an error reply and closed), each with its own controller state; a client
    /// silent for --idle-timeout is closed; a line may hold at most 1 MB (a longer one gets an
    /// error reply and the connection is closed).
    #[arg(long, value_name = "ADDRESS")]
    pub listen: Option<String>,
    /// With --listen: stop after this many connections (default: serve until killed).
    #[arg(long, value_name = "K", requires = "listen")]
    pub connections: Option<u64>,
    /// With --listen: the most clients served at once.
    #[arg(long, value_name = "K", default_value = "8", value_parser = clap::value_parser!(u32).range(1..=1024), requires = "listen")]
    pub max_clients: u32,
    /// With --listen: how long a client may stay silent before it is closed.
    #[arg(long, value_name = "DURATION", default_value = "60s", value_parser = duration_arg, requires = "listen")]
    pub idle_timeout: f64,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The part files written by `gridmap sweep --shard K/M -o PART` (or `gridmap steer --trials`).
    #[arg(value_name = "PARTS", required = true)]
    pub parts: Vec<PathBuf>,
    /// Where to write the merged result (JSON, the records of `gridmap sweep --json`).
    #[arg(short, long, value_name = "PATH")]
    pub output: PathBuf,
    /// Also write the merged table as CSV.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Also draw the merged sweep's plot.
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct WendelArgs {
    /// Dimension p of the vectors (particles).
    #[arg(long, value_name = "P", default_value = "10", value_parser = particle_count, allow_hyphen_values = true)]
    pub particles: u32,
    /// Number N of vectors (modes).
    #[arg(long, value_name = "N", default_value = "20", value_parser = mode_count, allow_hyphen_values = true)]
    pub modes: u32,
    /// Random sets drawn.
    #[arg(long, value_name = "S", default_value = "10000", value_parser = sample_count, allow_hyphen_values = true)]
    pub samples: u64,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP)]
    pub seed: u64,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Folder for the figures, REPORT.md and report.json.
    #[arg(short, long, value_name = "DIR", default_value = "out")]
    pub output: PathBuf,
    /// Fewer samples (300 per (p, N) instead of the paper's 3,000): seconds instead of a minute.
    #[arg(long)]
    pub quick: bool,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP)]
    pub seed: u64,
}

/// The most particles a sampled command takes (the tableau of one test grows as p N).
pub const MAX_PARTICLES: u32 = 256;
/// The most particles of a full grid: even 3 points per axis give 3^16 = 4.3e7 cells.
pub const MAX_GRID_PARTICLES: u32 = 16;
/// The most samples per (p, N) of a sweep: 10^9 is hours of work already.
pub const MAX_SAMPLES: u64 = 1_000_000_000;

fn whole_number(s: &str, what: &str) -> Result<u64, String> {
    let v = parse_number(s).map_err(|_| format!("'{s}' is not a whole number of {what}"))?;
    if v.fract() != 0.0 || v < 0.0 {
        return Err(format!("'{s}' is not a whole number of {what}"));
    }
    if v >= u64::MAX as f64 {
        return Err(format!("{s} {what} is far too many"));
    }
    Ok(v as u64)
}

fn particle_count(s: &str) -> Result<u32, String> {
    let p = whole_number(s, "particles")?;
    if p == 0 {
        return Err("needs at least one particle".into());
    }
    if p > MAX_PARTICLES as u64 {
        return Err(format!("at most {MAX_PARTICLES} particles are supported, got {p}"));
    }
    Ok(p as u32)
}

fn map_particles(s: &str) -> Result<u32, String> {
    let p = particle_count(s)?;
    if p < 2 {
        return Err("a map needs at least two particles (its picture is over (x1, x2))".into());
    }
    if p > MAX_GRID_PARTICLES {
        return Err(format!(
            "a full grid of {p} particles has at least 3^{p} cells; at most {MAX_GRID_PARTICLES} particles (use `gridmap sweep` to sample more)"
        ));
    }
    Ok(p)
}

/// `A-B` or `A`, each checked by `one`.
fn range_of(s: &str, one: fn(&str) -> Result<u32, String>) -> Result<(u32, u32), String> {
    match s.split_once('-') {
        Some((a, b)) if !a.trim().is_empty() => {
            let (a, b) = (a.trim(), b.trim());
            if let (Ok(x), Ok(y)) = (a.parse::<u64>(), b.parse::<u64>())
                && x > y
            {
                return Err(format!("the range {s} runs backwards (write FROM-TO with FROM <= TO)"));
            }
            Ok((one(a)?, one(b)?))
        }
        _ => {
            let v = one(s.trim())?;
            Ok((v, v))
        }
    }
}

fn particle_range(s: &str) -> Result<(u32, u32), String> {
    range_of(s, particle_count)
}

fn mode_range(s: &str) -> Result<(u32, u32), String> {
    range_of(s, mode_count)
}

/// A duration: `0.2s`, `20ms`, `10min` (a bare number is seconds), positive and at most a year.
fn duration_arg(s: &str) -> Result<f64, String> {
    let v = parse_with_units(
        s,
        "s",
        &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0), ("h", 3600.0)],
    )
    .map_err(|e| e.to_string())?;
    if !(v > 0.0) {
        return Err(format!("a duration must be positive, got {s}"));
    }
    if v > MAX_HOLD_S {
        return Err(format!("'{s}' is longer than a year"));
    }
    Ok(v)
}

/// A temperature: `298K`, `25C` (a bare number is kelvin), above 0 K.
fn temperature_arg(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let v = if let Some(c) = t.strip_suffix('C') {
        parse_number(c).map_err(|e| e.to_string())? + 273.15
    } else {
        parse_number(t.strip_suffix('K').unwrap_or(t)).map_err(|e| e.to_string())?
    };
    if !(v > 0.0 && v < 1e4) {
        return Err(format!("a temperature must be above 0 K (and below 10^4 K), got {s}"));
    }
    Ok(v)
}

fn sample_count(s: &str) -> Result<u64, String> {
    let n = whole_number(s, "samples")?;
    if n == 0 {
        return Err("needs at least one sample".into());
    }
    if n > MAX_SAMPLES {
        return Err(format!(
            "more than {} samples per count; at about 10^6 tests per second that is days of work",
            gridmap::output::figure::thousands(MAX_SAMPLES)
        ));
    }
    Ok(n)
}

fn shard(s: &str) -> Result<(u64, u64), String> {
    let (k, m) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}' is not K/M (part K of M)"))?;
    let parse = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("'{s}' is not K/M with whole numbers"))
    };
    let (k, m) = (parse(k)?, parse(m)?);
    if m == 0 || k == 0 || k > m {
        return Err(format!("part {k} of {m} does not exist: K runs from 1 to M"));
    }
    Ok((k, m))
}

/// A length as typed and its exact value: errors echo the text, not the normalised value.
#[derive(Clone, Debug)]
pub struct LengthArg {
    pub text: String,
    pub value: Length,
}

impl From<Length> for LengthArg {
    fn from(value: Length) -> LengthArg {
        LengthArg {
            text: value.to_string(),
            value,
        }
    }
}

impl std::fmt::Display for LengthArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

fn length_arg(s: &str) -> Result<LengthArg, String> {
    Ok(LengthArg {
        text: s.to_string(),
        value: Length::parse(s).map_err(|e| e.to_string())?,
    })
}

/// A number as typed and its value in SI units: errors echo the text.
#[derive(Clone, Debug)]
pub struct NumberArg {
    pub text: String,
    pub value: f64,
}

impl std::fmt::Display for NumberArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

fn viscosity_arg(s: &str) -> Result<NumberArg, String> {
    Ok(NumberArg {
        text: s.to_string(),
        value: viscosity(s)?,
    })
}

/// A comma-separated list of lengths, with the text as typed (errors echo it).
#[derive(Clone, Debug)]
pub struct LengthList {
    pub text: String,
    pub values: Vec<Length>,
}

pub(super) fn length(s: &str) -> Result<Length, String> {
    Length::parse(s).map_err(|e| e.to_string())
}

pub(super) fn length_list(s: &str) -> Result<LengthList, String> {
    let values = s
        .split(',')
        .map(Length::parse)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    Ok(LengthList {
        text: s.to_string(),
        values,
    })
}

pub(super) fn mode_count(s: &str) -> Result<u32, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if (1..=MAX_MODE as i64).contains(&n) => Ok(n as u32),
        Ok(n) if n < 1 => Err(format!("needs a whole number of modes from 1 to {MAX_MODE}, got {n}")),
        Ok(n) => Err(format!("at most {MAX_MODE} modes are supported, got {n}")),
        Err(_) => Err(format!("'{s}' is not a whole number of modes")),
    }
}

fn mode_list(s: &str) -> Result<ModeSet, String> {
    ModeSet::parse_list(s).map_err(|e| e.to_string())
}

fn percent(s: &str) -> Result<f64, String> {
    let v = parse_number(s).map_err(|e| e.to_string())?;
    if (0.0..=100.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("a percentage runs from 0 to 100, got {s}"))
    }
}

pub(super) fn viscosity(s: &str) -> Result<f64, String> {
    let v = parse_with_units(s, "Pa s", &[("Pas", 1.0), ("mPas", 1e-3), ("cP", 1e-3), ("P", 0.1)])
        .map_err(|e| e.to_string())?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("viscosity must be positive, got {s}"))
    }
}

/// A coordinate as given: scaled (`1/6`, `0.25`) or a length (`200um`), resolved against H.
#[derive(Clone, Debug)]
pub enum Position {
    Scaled(Fraction),
    Physical(Length),
}

/// A state as typed: its coordinates, and the text (errors echo it).
#[derive(Clone, Debug)]
pub struct PositionList {
    pub text: String,
    pub items: Vec<Position>,
}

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
        .map_err(|e| e.to_string())
        .map(|items| PositionList {
            text: s.to_string(),
            items,
        })
}

/// `1:2.0s,3:until-settled`.
#[derive(Clone, Debug)]
pub struct Schedule {
    pub text: String,
    pub steps: Vec<Step>,
}

/// The longest a step may hold its mode: a year, far past any settling time.
pub const MAX_HOLD_S: f64 = 3.15e7;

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
                let v = parse_with_units(d, "s", &[("s", 1.0), ("ms", 1e-3), ("min", 60.0), ("h", 3600.0)])
                    .map_err(|e| e.to_string())?;
                if v < 0.0 {
                    return Err(format!("negative duration '{d}' in '{part}'"));
                }
                if v > MAX_HOLD_S {
                    return Err(format!(
                        "duration '{d}' in '{part}' is longer than a year ({MAX_HOLD_S:.3e} s); use until-settled to wait for the equilibrium"
                    ));
                }
                Hold::For(v)
            }
        };
        steps.push(Step { mode, hold });
    }
    Ok(Schedule {
        text: s.to_string(),
        steps,
    })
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
    #[arg(long, value_name = "LIST", value_parser = mode_list)]
    pub draw_modes: Option<ModeSet>,
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub field: FieldArgs,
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
    #[arg(long, value_name = "PX", default_value = "600", value_parser = clap::value_parser!(u32).range(16..=4000))]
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
    #[arg(long, value_name = "K", value_parser = robust_k, requires = "field")]
    pub robust: Option<f64>,
    /// Write the authority map with a colour bar (um/s) as PNG.
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Print the JSON summary (distribution) instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Text near what the parsers take: digits, units, separators, signs, exponents.
    fn near_miss() -> impl Strategy<Value = String> {
        proptest::collection::vec(
            prop_oneof![
                "[0-9]{1,25}",
                Just("-".to_string()),
                Just("/".to_string()),
                Just(":".to_string()),
                Just(",".to_string()),
                Just(".".to_string()),
                Just("e".to_string()),
                Just("e-400".to_string()),
                Just("um".to_string()),
                Just("s".to_string()),
                Just("until-settled".to_string()),
                Just("18446744073709551615".to_string()),
                Just("340282366920938463463374607431768211456".to_string()),
                ".{0,3}",
            ],
            0..8,
        )
        .prop_map(|parts| parts.concat())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]

        /// Every parser of the command line answers `Err` to nonsense, never a panic.
        #[test]
        fn cli_parsers_never_panic(text in prop_oneof![near_miss(), ".{0,40}"]) {
            let _ = schedule(&text);
            let _ = shard(&text);
            let _ = position_list(&text);
            let _ = particle_range(&text);
            let _ = mode_range(&text);
            let _ = sample_count(&text);
            let _ = mode_count(&text);
            let _ = map_particles(&text);
            let _ = percent(&text);
            let _ = viscosity(&text);
            let _ = length_list(&text);
            let _ = length_arg(&text);
            let _ = mode_list(&text);
        }
    }

    #[test]
    fn the_parsers_accept_what_the_help_shows() {
        assert_eq!(shard("2/5"), Ok((2, 5)));
        assert!(shard("0/5").is_err() && shard("6/5").is_err() && shard("1/0").is_err());
        assert_eq!(schedule("1:2.5s,3:until-settled").unwrap().steps.len(), 2);
        assert!(schedule("1:1e300s").is_err());
        assert_eq!(particle_range("2-10"), Ok((2, 10)));
        assert!(particle_range("10-2").is_err());
        assert_eq!(position_list("1/6,240um").unwrap().items.len(), 2);
    }
}

fn robust_k(text: &str) -> Result<f64, String> {
    let k = parse_number(text).map_err(|e| e.to_string())?;
    if !(k >= 0.0 && k <= 1e6) {
        return Err(format!("'{text}' is not a number of standard deviations in 0..1e6"));
    }
    Ok(k)
}

/// A start or target of `gridmap plan`: an equilibrium label or a state.
#[derive(Clone, Debug)]
pub enum PlanPoint {
    /// `E6(3,2)`.
    Label(String, gridmap::equilibria::Equilibrium),
    State(PositionList),
}

fn plan_point(s: &str) -> Result<PlanPoint, String> {
    if s.trim_start().starts_with(['E', 'e']) {
        gridmap::plan::parse_label(s).map(|e| PlanPoint::Label(s.trim().to_string(), e))
    } else {
        position_list(s).map(PlanPoint::State)
    }
}

fn plan_tolerance(s: &str) -> Result<f64, String> {
    let v = parse_number(s).map_err(|e| e.to_string())?;
    if !(1e-14..=1e-3).contains(&v) {
        return Err(format!(
            "a tolerance is a fraction of H from 1e-14 (near the rounding of the coordinates) to 1e-3, got {s}"
        ));
    }
    Ok(v)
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
    #[arg(long, value_name = "2|3", default_value = "2", value_parser = clap::value_parser!(u32).range(2..=3))]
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
