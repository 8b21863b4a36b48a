//! Everything the tool writes: atomic files, PNG maps, CSV tables.

pub mod atomic;
pub mod csv;
pub mod field_png;
pub mod figure;
pub mod fraction_png;
pub mod graph_png;
pub mod heatmap;
pub mod hull_png;
pub mod map_png;
pub mod plan_png;
pub(crate) mod plot2d;
pub mod steer_png;
pub mod sweep_png;
pub mod trajectory_png;
