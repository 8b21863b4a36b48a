//! gridmap: controllability analysis of multi-modal acoustic particle manipulation in a
//! one-dimensional standing wave (the paper in `shared/paper/`, the mathematics in
//! `shared/DESIGN.md`).
//!
//! Layout, top-down: `units` and `model` (the physics of eq. (4)) -> `grid` and `sampling`
//! (exact mode values, sample points) -> the kernels (`cpu/`, mirrored by `shaders/`, hosted
//! by `gpu/`) run by a `backend` -> the analyses, each returning a `Serialize` report
//! (`analysis` for maps and mode tables, `fullgrid`, `sweep` and wendel, `trajectory`,
//! `graph_report`, `authority` and its hulls) -> `output` (PNG, CSV, atomic files). The
//! command line is the binary crate (`src/main.rs`, `src/cli/`): it parses, validates, calls
//! these and writes.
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
