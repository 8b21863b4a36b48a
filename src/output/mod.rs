//! Everything the tool writes: atomic files, PNG maps, CSV tables.

pub mod atomic;
pub mod csv;
pub mod figure;
pub mod fraction_png;
pub mod map_png;
pub mod sweep_png;
