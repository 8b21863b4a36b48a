//! CPU bodies of the kernels, one file per WGSL shader of the same name (`shaders/`), written
//! loop for loop beside it. They are the fallback where no GPU works and the oracle of the GPU
//! path. The certified CPU solver of the n-dimensional test, which has no shader, is in
//! [`super::lp`].

pub mod interior2d;
pub mod interior_nd;
