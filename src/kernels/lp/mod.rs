//! The linear programs, in one place: the certified dense two-phase tableau of the
//! n-dimensional interior test (`interior_nd_certified`), the revised dual simplex
//! (`dual_simplex`), LU, Cholesky and the Gram matrix, the balanced-weights projection
//! (`projection`), and the certificates that prove a verdict in exact arithmetic
//! (`certificate`).

pub(crate) mod certificate;
pub(crate) mod cholesky;
pub(crate) mod dual_simplex;
pub mod interior_nd_certified;
pub(crate) mod lu;
pub(crate) mod projection;
pub mod search;
pub(crate) mod tableau;
