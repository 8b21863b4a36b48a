//! The physics: quantities with units (`units`), the model of eq. (4) (`model`), the sample
//! grid and exact mode values (`grid`, `sampling`), the motion under one mode (`dynamics`)
//! and its stable equilibria (`equilibria`).

pub mod dynamics;
pub mod equilibria;
pub mod grid;
pub mod model;
pub mod sampling;
pub mod units;
