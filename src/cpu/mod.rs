//! CPU bodies of the kernels, one file per kernel, written to be read beside the WGSL of the
//! same name. They are the fallback where no GPU works and the oracle of the GPU path.

pub mod certificate;
pub mod dual_simplex;
pub mod interior2d;
pub mod interior_nd;
pub mod interior_nd_certified;
pub mod projection;
pub mod simd;
