//! Where the interior test runs: the four verdicts (`class`), the CPU bodies written beside
//! their WGSL (`cpu`), the GPU hosts (`gpu`), the linear programs and certificates of the
//! certified CPU path (`lp`), the AVX2 builds (`simd`), and the dispatch between them
//! (`backend`).

pub mod backend;
pub mod class;
pub mod cpu;
pub mod gpu;
pub mod lp;
pub(crate) mod simd;

/// Lengthens a scratch vector to at least `len` (new entries zero, as the mirrors' buffers
/// start); never shortens it, so a workspace reused across sizes keeps its allocation.
pub(crate) fn grow<T: Copy + Default>(v: &mut Vec<T>, len: usize) {
    if v.len() < len {
        v.resize(len, T::default());
    }
}
