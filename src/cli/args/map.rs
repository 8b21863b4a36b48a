//! The flags of the grid and sampled commands: the map, `modes`, `bench`, `adapters`, `sweep`,
//! `merge`, `wendel`, `reproduce`.

use super::super::choice::choice;
use super::*;
use clap::Args;
use std::path::PathBuf;

/// Shared by the counting commands.
pub(crate) const NO_FOLD_HELP: &str = "Visit every cell even when counting only. By default a count on a grid that \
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
    pub space: SpaceArgs,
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
    #[arg(long, value_enum, default_value_t = BenchSuite::Grid, allow_hyphen_values = true)]
    pub suite: BenchSuite,
    /// Also run ../shared/peers/paper_method.py on the same work (needs python3 with numpy
    /// and scipy): `grid` beside the grid suite, `sweep` on a subset beside the sweep suite.
    #[arg(long)]
    pub peer: bool,
    /// Samples per (p, N) the peer's sweep runs (its time is scaled to the full sweep's
    /// tests by its measured tests per second).
    #[arg(long, value_name = "S", default_value = "20", value_parser = sample_count, allow_hyphen_values = true)]
    pub peer_samples: u64,
    /// Path of the Python peer.
    #[arg(long, value_name = "PATH", default_value = "../shared/peers/paper_method.py")]
    pub peer_path: PathBuf,
    /// Path of the LP peer that `--peer` runs beside the sweep suite's p = 60 and p = 30
    /// rows (HiGHS's dual simplex through highspy: needs python3 with numpy and highspy).
    #[arg(long, value_name = "PATH", default_value = "../shared/peers/highs_tuned.py")]
    pub lp_peer_path: PathBuf,
    /// Repetitions of each workload; the median is reported.
    #[arg(long, value_name = "R", default_value = "5", value_parser = clap::value_parser!(u32).range(1..=100), allow_hyphen_values = true)]
    pub repeat: u32,
    /// Spacing of the large grid (counts only).
    #[arg(long, value_name = "LEN", default_value = "0.1um", value_parser = length, allow_hyphen_values = true)]
    pub large_spacing: Length,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub gpu: BackendArgs,
}

#[derive(Args, Debug)]
pub struct AdaptersArgs {
    /// Print one JSON list instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Shared by the sampled commands.
pub(crate) const SEED_HELP: &str = "Seed of the random samples: the same seed gives the same numbers, whatever the \
thread count or the shard split.";

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Particle counts p: a range FROM-TO or one count.
    #[arg(long, value_name = "P|FROM-TO", default_value = "2-10", value_parser = particle_range, allow_hyphen_values = true)]
    pub particles: (u32, u32),
    /// Mode counts N (modes 1..N played): a range FROM-TO or one count.
    #[arg(long, value_name = "N|FROM-TO", default_value = "2-20", value_parser = mode_range, allow_hyphen_values = true)]
    pub modes: (u32, u32),
    /// Sample points per particle count (the same points for every N, as in the paper).
    #[arg(long, value_name = "S", default_value = "3000", value_parser = sample_count, allow_hyphen_values = true)]
    pub samples: u64,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP, allow_hyphen_values = true)]
    pub seed: u64,
    /// Where the samples lie. grid: uniform over the points of the p-dimensional grid (the
    /// paper's figure; many fall on the grid's degenerate hyperplanes at large p, see DESIGN.md
    /// section 3); continuous: positions X_i uniform in ]0, H[ (x_i = X_i/H in ]0, 1[) per
    /// coordinate.
    #[arg(long, value_parser = choice::<Positions>(), default_value_t = Positions::Grid, allow_hyphen_values = true)]
    pub positions: Positions,
    #[command(flatten)]
    pub space: SpaceArgs,
    /// Write the plot (percentage against N, one line per p, Wilson bounds dashed) as PNG;
    /// with --shard, write this part's counts as JSON instead (for `gridmap merge`).
    #[arg(short, long, value_name = "PATH")]
    pub output: Option<PathBuf>,
    /// Write one row per (p, N).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Run only the K-th of M disjoint parts of the samples (1 <= K <= M) and write it to -o.
    #[arg(long, value_name = "K/M", value_parser = shard, requires = "output", allow_hyphen_values = true)]
    pub shard: Option<(u64, u64)>,
    /// Solve one LP per (sample, N) instead of searching each sample's smallest controllable N
    /// (same numbers: the verdict is monotone in N; slower, for checking and timing).
    #[arg(long)]
    pub direct: bool,
    #[command(flatten)]
    pub gpu: BackendArgs,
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
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP, allow_hyphen_values = true)]
    pub seed: u64,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub gpu: BackendArgs,
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Folder for the figures, REPORT.md and report.json.
    #[arg(short, long, value_name = "DIR", default_value = "out")]
    pub output: PathBuf,
    /// Fewer samples (300 per (p, N) instead of the paper's 3,000): seconds instead of a minute.
    #[arg(long)]
    pub quick: bool,
    #[arg(long, value_name = "SEED", default_value = "1", help = SEED_HELP, allow_hyphen_values = true)]
    pub seed: u64,
    #[command(flatten)]
    pub gpu: BackendArgs,
}
