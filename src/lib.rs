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
//! use gridmap::analysis::{Visit, run_map};
//! use gridmap::backend::Backend;
//! use gridmap::class::{Class, Hull};
//! use gridmap::grid::Grid;
//! use gridmap::model::ModeSet;
//! use gridmap::units::Length;
//! // The paper's grid (fig:grid): 159 x 159 cells, modes 1..5.
//! let grid = Grid::new(Length::from_um(5), Length::from_um(800), 2).unwrap();
//! let modes = ModeSet::first(5).unwrap();
//! let map = run_map(&Backend::Cpu, &grid, &modes, Visit::Counts { fold: true }, &|_| {}).unwrap();
//! assert_eq!(map.counts.controllable(Hull::Closed), 14_768); // the paper's 58.4 %
//! assert_eq!(map.counts.get(Class::Interior), 14_696);
//! ```

pub mod analysis;
pub mod authority;
pub mod backend;
pub mod class;
pub mod cpu;
pub mod dynamics;
pub mod equilibria;
pub mod field;
pub mod fullgrid;
pub mod gpu;
pub mod graph;
pub mod graph_report;
pub mod grid;
pub mod model;
pub mod output;
pub mod plan;
pub mod region;
pub mod reproduce;
pub mod sampling;
pub mod statistics;
pub mod steer;
pub mod sweep;
pub mod trajectory;
pub mod units;
