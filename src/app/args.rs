//! The command line, parsed into typed values by clap (derive). Every value parser names
//! what is wrong with the value; clap adds the flag.

use crate::class::Hull;
use crate::model::{MAX_MODE, ModeSet, defaults};
use crate::units::{Length, parse_number, parse_with_units};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

const ABOUT: &str = "Which configurations of particles can multi-modal acoustic actuation steer? \
Maps local controllability (0 in the interior of the convex hull of the mode vectors, eq. (13) of the paper) \
over the two-particle state space of a 1-D standing-wave channel.";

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
    /// Use the adapter whose name contains NAME (any case); see `gridmap adapters`.
    #[arg(long, value_name = "NAME", global = true)]
    pub adapter: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    Auto,
    Gpu,
    Cpu,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The controllable percentage for N = FROM..TO (modes 1..N) on one grid, and the smallest
    /// N reaching the target (the paper: about 10 for 80 %).
    Modes(ModesArgs),
    /// Times the paper grid and a 64 M-cell grid (counts only) and prints cells per second,
    /// on the CPU path and on a GPU adapter when one opens; with --peer, runs the Python way
    /// of doing it beside.
    Bench(BenchArgs),
    /// Lists every GPU adapter found (name, backend, device type, the limits that matter).
    Adapters(AdaptersArgs),
    /// Simulates a schedule of modes from a start state in closed form: the state at each
    /// switch, the regions of attraction passed, the final state; PNG and CSV of the path.
    Trajectory(super::global::TrajectoryArgs),
    /// The controllability graph over the assignable stable equilibria E^N, its strongly
    /// connected components, and regions checked against it (section III of the paper).
    Graph(super::global::GraphArgs),
    /// The Gorkov potential of two particles under one mode, with the equilibria marked.
    Potential(super::global::PotentialArgs),
    /// The mode vectors f_u(x) and their convex hull at one state, for several mode counts.
    Hull(super::global::HullArgs),
    /// Control authority over the two-particle grid: the speed (um/s) mode mixing can give in
    /// the worst direction (0 where not locally controllable).
    Authority(super::global::AuthorityArgs),
}

/// Grid geometry, shared by every command.
#[derive(Args, Debug, Clone)]
pub struct GridArgs {
    /// Grid spacing: points at SPACING, 2 SPACING, ... below the channel height, on both axes.
    /// A length with its unit: 5um, 5µm, 0.005mm, 5e-6m.
    #[arg(long, value_name = "LEN", default_value = "5um", value_parser = length, allow_hyphen_values = true)]
    pub spacing: Length,
    /// Channel height H (the wall-to-wall distance of the standing wave).
    #[arg(long, value_name = "LEN", default_value = "800um", value_parser = length, allow_hyphen_values = true)]
    pub height: Length,
    /// Which points count as controllable. strict: 0 in the interior of co F(x), the paper's
    /// definition; closed: also the boundary, what a Delaunay point-in-hull test reports (the
    /// paper's 58.4 % for N = 5).
    #[arg(long, value_enum, default_value_t = Hull::Strict)]
    pub hull: Hull,
    /// Print one JSON object on stdout instead of the human summary.
    #[arg(long)]
    pub json: bool,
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
    /// Particle radii a_i, one per particle (two particles).
    #[arg(long, value_name = "LEN,LEN", default_value = "1um,2um", value_parser = length_list, allow_hyphen_values = true)]
    pub radii: LengthList,
    /// Acoustic contrast factors Phi_i (dimensionless, nonzero, either sign): one for all
    /// particles or one per particle. Default: polystyrene-like in water.
    #[arg(long, value_name = "PHI[,PHI]", default_value_t = defaults::CONTRAST.to_string(), allow_hyphen_values = true)]
    pub contrast: String,
    /// Acoustic energy density E_ac of the modes in J/m^3 (positive): one for all modes or
    /// one per mode of the set.
    #[arg(long, value_name = "E[,E...]", default_value_t = defaults::ENERGY.to_string(), allow_hyphen_values = true)]
    pub energy: String,
    /// Dynamic viscosity eta of the fluid in Pa s (or with a unit: 0.89mPa.s). Default: water.
    #[arg(long, value_name = "ETA", default_value = "0.89mPa.s", value_parser = viscosity, allow_hyphen_values = true)]
    pub viscosity: f64,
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
    #[arg(long, help = NO_FOLD_HELP)]
    pub no_fold: bool,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Also run ../shared/peers/paper_method.py grid (needs python3 with numpy and scipy).
    #[arg(long)]
    pub peer: bool,
    /// Path of the Python peer.
    #[arg(long, value_name = "PATH", default_value = "../shared/peers/paper_method.py")]
    pub peer_path: PathBuf,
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

/// A comma-separated list of lengths.
#[derive(Clone, Debug)]
pub struct LengthList(pub Vec<Length>);

pub(super) fn length(s: &str) -> Result<Length, String> {
    Length::parse(s)
}

pub(super) fn length_list(s: &str) -> Result<LengthList, String> {
    s.split(',')
        .map(Length::parse)
        .collect::<Result<Vec<_>, _>>()
        .map(LengthList)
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
    ModeSet::parse_list(s)
}

fn percent(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if (0.0..=100.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("a percentage runs from 0 to 100, got {s}"))
    }
}

pub(super) fn viscosity(s: &str) -> Result<f64, String> {
    let v = parse_with_units(s, "Pa s", &[("Pas", 1.0), ("mPas", 1e-3), ("cP", 1e-3), ("P", 0.1)])?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("viscosity must be positive, got {s}"))
    }
}

/// One value for all, or exactly `count` values; each checked by `check`.
pub fn number_list(
    text: &str,
    count: usize,
    what: &str,
    check: impl Fn(f64) -> Result<(), String>,
) -> Result<Vec<f64>, String> {
    let values = text
        .split(',')
        .map(parse_number)
        .collect::<Result<Vec<f64>, String>>()?;
    for &v in &values {
        check(v)?;
    }
    match values.len() {
        1 => Ok(vec![values[0]; count]),
        n if n == count => Ok(values),
        n => Err(format!("needs one value or one per {what} ({count}), got {n}")),
    }
}
