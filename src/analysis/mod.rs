//! The analyses, each returning a `Serialize` report: the two-particle map and the modes
//! table (`map`), the full p-dimensional grid (`fullgrid`), the sampled sweep and Wendel's
//! check (`sweep`), control authority (`authority`), the controllability graph (`graph`,
//! `graph_report`), regions of the state space (`region`), trajectories (`trajectory`),
//! plans over the graph (`plan`), the paper's claims (`reproduce`) and their statistics
//! (`statistics`).

pub mod authority;
pub mod fullgrid;
pub mod graph;
pub mod graph_report;
pub mod map;
mod merge;
pub mod plan;
mod plan_report;
pub mod region;
pub mod reproduce;
pub mod statistics;
pub mod sweep;
pub mod trajectory;
