//! gridmap: controllability analysis of multi-modal acoustic particle manipulation in a
//! one-dimensional standing wave (the paper in `shared/paper/`, the mathematics in
//! `shared/DESIGN.md`).
//!
//! The layers, top-down (a module uses only those below it):
//!
//! - [`steer`]: what an experimenter does once the map says a state is controllable
//!   (policies, the steering LP, the closed loop, trials);
//! - [`analysis`]: the analyses, each returning a `Serialize` report (the map and the modes
//!   table, the sampled sweep and Wendel's check, the full grid, authority and hulls, the
//!   graph, plans, trajectories, the paper's claims); [`output`] draws and writes them;
//! - [`field`]: a lab's mode profiles in place of the ideal sinusoids;
//! - [`kernels`]: where the interior test runs: the four verdicts, the CPU bodies beside
//!   their WGSL (`shaders/`), the GPU hosts, the linear programs, the backend between them;
//! - [`physics`]: units, the model of eq. (4), the grid, the sample points, the motion.
//!
//! [`choice`](mod@choice) and [`wording`] are how the library speaks to a front end: enums chosen by
//! name, and its words for the options a caller sets. The command line (`src/main.rs`,
//! `src/cli/`) and the Python package (`python/`) are two callers of this library; neither
//! is part of it. The entry points most callers need are re-exported here.
//!
//! ```
//! use gridmap::analysis::map::{Visit, run_map};
//! use gridmap::kernels::backend::Backend;
//! use gridmap::kernels::class::{Class, Hull};
//! use gridmap::physics::grid::Grid;
//! use gridmap::physics::model::ModeSet;
//! use gridmap::physics::units::Length;
//! // The paper's grid (fig:grid): 159 x 159 cells, modes 1..5.
//! let grid = Grid::new(Length::from_um(5), Length::from_um(800), 2).unwrap();
//! let modes = ModeSet::first(5).unwrap();
//! let map = run_map(&Backend::Cpu, &grid, &modes, Visit::Counts { fold: true }, &|_| {}).unwrap();
//! assert_eq!(map.counts.controllable(Hull::Closed), 14_768); // the paper's 58.4 %
//! assert_eq!(map.counts.get(Class::Interior), 14_696);
//! ```

#![warn(missing_docs)]

pub mod analysis;
pub mod choice;
pub mod field;
pub mod kernels;
pub mod output;
pub mod physics;
pub mod steer;
pub mod wording;

pub use analysis::map::{MapSummary, Visit, run_map, run_mode_counts};
pub use analysis::sweep::{SweepSpec, run_sweep};
pub use field::Field;
pub use kernels::backend::{Backend, BackendChoice};
pub use kernels::class::{Class, ClassCounts, Hull};
pub use kernels::lp::interior_nd_certified::{Certainty, MarginMode, Verdict, classify};
pub use physics::grid::Grid;
pub use physics::model::{ModeSet, Physics};
pub use physics::units::Length;
