//! The command line, parsed into typed values by clap (derive). Every value parser names
//! what is wrong with the value; clap adds the flag.

use super::choice::choice;
use clap::{Args, Parser, Subcommand};
use gridmap::field::Outside;
use gridmap::kernels::backend::BackendChoice;
use gridmap::kernels::class::Hull;
use gridmap::kernels::gpu::interior_nd::NdLayout;
use gridmap::physics::model::{ModeSet, defaults};
use gridmap::physics::sampling::Positions;
use gridmap::physics::units::Length;
use std::path::PathBuf;

mod global;
mod map;
mod parse;

pub use global::*;
pub use map::*;
pub use parse::*;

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
    /// Where the map's kernels run. Also given before a subcommand that has a GPU kernel
    /// (`gridmap --backend cpu sweep ...`), which takes them after its name too.
    #[command(flatten)]
    pub gpu: BackendArgs,
    /// No progress on stderr: neither the bar on a terminal nor the plain lines printed every
    /// few seconds where stderr is a file or a pipe (a SLURM log).
    #[arg(long, short, global = true)]
    pub quiet: bool,
}

/// Where the kernels run: the flags of the commands with a GPU kernel (the map, `bench`,
/// `sweep`, `wendel`, `reproduce`). The CPU-only commands do not take them.
#[derive(Args, Debug, Clone, Default)]
pub struct BackendArgs {
    /// Where the kernels run [default: auto]. auto: a GPU adapter when one works and the job
    /// is large enough to gain from it (software adapters only when named with --adapter),
    /// else the CPU path, with a one-line note saying which and why; gpu: a GPU adapter or an
    /// error; cpu: the CPU path.
    #[arg(long, value_parser = choice::<BackendChoice>(), allow_hyphen_values = true)]
    pub backend: Option<BackendChoice>,
    /// Use the adapter NAME names (any case): a backend (vulkan, metal, dx12, gl), BACKEND:TEXT
    /// (gl:llvmpipe), or part of the adapter's name; see `gridmap adapters`.
    #[arg(long, value_name = "NAME")]
    pub adapter: Option<String>,
    /// Layout of the n-dimensional GPU kernel (p-particle grids, sweep, wendel) [default:
    /// auto]. auto: one invocation per sample for small tests (tableau up to 1024 entries),
    /// one workgroup of 64 lanes per sample for larger ones or where one invocation cannot
    /// run them.
    #[arg(long, value_parser = choice::<NdLayout>(), allow_hyphen_values = true)]
    pub nd_layout: Option<NdLayout>,
}

#[derive(Subcommand, Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "parsed once per run: boxing the big variants buys nothing"
)]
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
    /// The explorer in the browser: a local HTTP server with a page (embedded in the binary,
    /// no network) that draws the map as the modes change, the hull of any cell, the
    /// percentage against N, steered paths, uploaded fields and sweeps. Its JSON endpoints
    /// (/api/map, /api/map/cells, /api/modes, /api/hull, /api/steer, /api/field, /api/sweep)
    /// take the commands' flags as parameters, with the same units (spacing=5um,
    /// at=305um,120um, step=0.2s), and answer the commands' --json reports (docs/serve.md).
    /// Prints one line, `gridmap serve: listening on http://ADDRESS/`, then serves until
    /// interrupted (the uploads' temporary folder is removed then).
    Serve(ServeArgs),
}

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// TCP port to listen on; 0 picks a free one (the line printed names it).
    #[arg(long, value_name = "PORT", default_value_t = 8000, allow_hyphen_values = true)]
    pub port: u16,
    /// Address to listen on. The default is the loopback interface only: another address
    /// (0.0.0.0, a LAN address) lets other machines use the server and its CPU, and the
    /// server has no authentication.
    #[arg(long, value_name = "IP", default_value = "127.0.0.1", allow_hyphen_values = true)]
    pub bind: std::net::IpAddr,
    /// Open the page in the default browser (xdg-open, or open on macOS) once listening.
    #[arg(long)]
    pub open: bool,
    /// The largest field file the page may upload, in MB (1 to 512); each upload is kept in
    /// a temporary folder removed when the server stops.
    #[arg(long, value_name = "MB", default_value_t = 16, value_parser = clap::value_parser!(u64).range(1..=512), allow_hyphen_values = true)]
    pub max_upload: u64,
    #[command(flatten)]
    pub gpu: BackendArgs,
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
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(4..=10_000_000), allow_hyphen_values = true)]
    pub samples: Option<u64>,
    /// The file's layout: wide (x, then a column per mode) or long (mode,x,value).
    #[arg(long, value_parser = choice::<gridmap::field::export::Layout>(), default_value_t = gridmap::field::export::Layout::Wide, allow_hyphen_values = true)]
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
    #[arg(long, value_name = "x=LEN,value=UNIT", allow_hyphen_values = true)]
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
    #[arg(long, value_parser = choice::<Hull>(), default_value_t = Hull::Strict, allow_hyphen_values = true)]
    pub hull: Hull,
    /// Print one JSON object on stdout instead of the human summary.
    #[arg(long)]
    pub json: bool,
}

/// The grid, the channel and the field of a command that counts cells or samples without the
/// particles' physics (`modes`, `sweep`).
#[derive(Args, Debug, Clone)]
pub struct SpaceArgs {
    #[command(flatten)]
    pub grid: GridArgs,
    #[command(flatten)]
    pub channel: ChannelArgs,
    #[command(flatten)]
    pub field: FieldArgs,
}

/// A measured or simulated field instead of the ideal sinusoids (docs/fields.md "Your own device").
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
    #[arg(
        long,
        value_name = "x=LEN,value=UNIT",
        requires = "field",
        allow_hyphen_values = true
    )]
    pub field_units: Option<String>,
    /// Radius of the reference particle the field describes (its Stokes drag, and the scale
    /// of every other particle). Default: the first particle's radius (1 um).
    #[arg(long, value_name = "LEN", value_parser = length_arg, requires = "field", allow_hyphen_values = true)]
    pub field_radius: Option<LengthArg>,
    /// Grid points or samples outside the field's measured range: refuse (no extrapolation;
    /// the error names the range) or zero (no motion there).
    #[arg(long, value_parser = choice::<Outside>(), default_value_t = Outside::Refuse, requires = "field", allow_hyphen_values = true)]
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

/// What the controller believes and how it steers, shared by `steer` and `controller`.
#[derive(Args, Debug, Clone)]
pub struct ControlArgs {
    /// The policy: lp (the fastest mix of modes moving the state exactly toward the target,
    /// a linear program; where none exists, the single mode with the best angle to the
    /// target) or greedy (the single mode whose exact one-step prediction lands nearest the
    /// target). With --trials, a comma list runs each (lp,greedy).
    #[arg(long, value_parser = choice::<gridmap::steer::policy::Policy>(), value_delimiter = ',', default_value = "lp", allow_hyphen_values = true)]
    pub policy: Vec<gridmap::steer::policy::Policy>,
    /// Control step: the controller decides once per step (a tracked frame), s (or ms), or
    /// auto: from the physics of the modes each decision plays, so that the mix's net motion
    /// moves no particle more than a tenth of the smallest played mode's node spacing H/(2u),
    /// and at most 0.2 s (and at most 4,096 sub-steps). A given step longer than that rule is
    /// played as given, with a warning.
    #[arg(long, value_name = "DURATION|auto", default_value = "auto", value_parser = auto_duration_arg, allow_hyphen_values = true)]
    pub step: AutoDuration,
    /// What the lp policy's mix optimises: relaxed (the fastest mix toward the target that may
    /// leave the exact direction where that direction crawls, each unit of deviation costing
    /// 1,000 times the fastest mode's time per unit distance), fastest (exactly toward the
    /// target) or coarse (least time x mode number per unit distance: modes with large spatial
    /// scales, so that automatic steps are longer and fewer).
    #[arg(long, value_parser = choice::<gridmap::steer::policy::Objective>(), default_value_t = gridmap::steer::policy::Objective::Relaxed, allow_hyphen_values = true)]
    pub objective: gridmap::steer::policy::Objective,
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
    #[arg(long, value_name = "N|FROM-TO", default_value = "5", value_parser = mode_range, allow_hyphen_values = true)]
    pub modes: (u32, u32),
    #[command(flatten)]
    pub control: ControlArgs,
    /// How weights become motion. multiplex: one mode at a time, each --substep, chosen by a
    /// duty-cycle accumulator (what a one-frequency source does); continuous: the weighted
    /// average of the modes' velocities for the whole step (the limit of fast switching).
    #[arg(long, value_parser = choice::<gridmap::steer::simulate::Mixing>(), default_value_t = gridmap::steer::simulate::Mixing::Multiplex, allow_hyphen_values = true)]
    pub mixing: gridmap::steer::simulate::Mixing,
    /// Sub-step of the multiplexed mix (how long one mode plays before the next is chosen),
    /// no longer than --step; or auto: at most a tenth of the relaxation time
    /// 1/(2 pi A u^2) of the fastest mode played, short enough that one sub-step of each
    /// played mode (their speeds added as independent errors, sqrt(sum f_u^2)) moves no
    /// particle more than a tenth of the smallest node spacing H/(2u), at most 20 ms, and at
    /// least one sub-step per mode in the mix.
    #[arg(long, value_name = "DURATION|auto", default_value = "auto", value_parser = auto_duration_arg, allow_hyphen_values = true)]
    pub substep: AutoDuration,
    /// Reached when every particle is within this distance of its target (positive).
    #[arg(long, value_name = "LEN", default_value = "5um", value_parser = length_arg, allow_hyphen_values = true)]
    pub tolerance: LengthArg,
    /// Give up after this long (simulated time).
    #[arg(long, value_name = "DURATION", default_value = "600s", value_parser = duration_arg, allow_hyphen_values = true)]
    pub timeout: f64,
    /// Brownian motion of the particles, D = k_B T / (6 pi eta a_i) (about 0.3 um per 0.2 s
    /// for a 1 um particle in water).
    #[arg(long, value_enum, default_value_t = OnOff::Off, allow_hyphen_values = true)]
    pub brownian: OnOff,
    /// Temperature of the fluid for the Brownian motion, K.
    #[arg(long, value_name = "T", default_value = "298K", value_parser = temperature_arg, allow_hyphen_values = true)]
    pub temperature: f64,
    /// Standard deviation of the tracked positions the controller sees, per coordinate.
    #[arg(long, value_name = "LEN", default_value = "0um", value_parser = length_arg, allow_hyphen_values = true)]
    pub tracking_noise: LengthArg,
    /// The plant's field, where it differs from the controller's (--field, or the ideal
    /// modes): model error. Read like --field (units from its header, or --field-units).
    #[arg(long, value_name = "FILE")]
    pub plant_field: Option<PathBuf>,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP, allow_hyphen_values = true)]
    pub seed: u64,
    /// Run K trials per (p, N) and policy between random start/target pairs (trial k starts
    /// at the sample k of `gridmap sweep`) and report the success rate S beside R. Without
    /// --radii the particles' radii are the sweep's (1 um, 2 um, then uniform in [1, 2] um from
    /// the seed): particles of equal radius keep their order under every mode.
    #[arg(long, value_name = "K", value_parser = sample_count, allow_hyphen_values = true)]
    pub trials: Option<u64>,
    /// With --trials: particle counts p, a range FROM-TO or one count.
    #[arg(long, value_name = "P|FROM-TO", default_value = "2", value_parser = particle_range, requires = "trials", allow_hyphen_values = true)]
    pub particles: (u32, u32),
    /// With --trials: where the starts lie (as `gridmap sweep --positions`).
    #[arg(long, value_parser = choice::<Positions>(), default_value_t = Positions::Continuous, requires = "trials", allow_hyphen_values = true)]
    pub positions: Positions,
    /// With --trials: where the targets lie. same-side: uniform, then moved to the start's side
    /// of every node common to all modes (for modes 1..N the channel's middle, which no
    /// noise-free trajectory crosses); anywhere: uniform over the channel.
    #[arg(long, value_parser = choice::<gridmap::steer::trials::Targets>(), default_value_t = gridmap::steer::trials::Targets::SameSide, requires = "trials", allow_hyphen_values = true)]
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
    #[arg(long, value_name = "K/M", value_parser = shard, requires_all = ["output", "trials"], allow_hyphen_values = true)]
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
    #[arg(long, value_name = "P", default_value = "2", value_parser = particle_count, allow_hyphen_values = true)]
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
    /// With --listen: stop after this many connections, at least 1 (default: serve until killed).
    #[arg(long, value_name = "K", requires = "listen", value_parser = connection_count, allow_hyphen_values = true)]
    pub connections: Option<u64>,
    /// With --listen: the most clients served at once.
    #[arg(long, value_name = "K", default_value = "8", value_parser = clap::value_parser!(u32).range(1..=1024), requires = "listen", allow_hyphen_values = true)]
    pub max_clients: u32,
    /// With --listen: how long a client may stay silent before it is closed.
    #[arg(long, value_name = "DURATION", default_value = "60s", value_parser = duration_arg, requires = "listen", allow_hyphen_values = true)]
    pub idle_timeout: f64,
}
