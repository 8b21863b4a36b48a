//! gridmap: controllability analysis of multi-modal acoustic particle manipulation in a
//! one-dimensional standing wave (the paper in `shared/paper/`, the mathematics in
//! `shared/DESIGN.md`).
//!
//! Layout: `units` and `model` (the physics) -> `grid` (sampling, exact mode values) ->
//! kernels (`cpu/`, mirrored by `shaders/`) run by a `backend` -> `analysis` (counts,
//! summaries) -> `output` (PNG, CSV, atomic files). `app` is the command line.

pub mod analysis;
pub mod app;
pub mod authority;
pub mod backend;
pub mod class;
pub mod cpu;
pub mod dynamics;
pub mod equilibria;
pub mod fullgrid;
pub mod gpu;
pub mod graph;
pub mod grid;
pub mod model;
pub mod output;
pub mod region;
pub mod sampling;
pub mod statistics;
pub mod sweep;
pub mod units;
