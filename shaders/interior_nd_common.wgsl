// interior_nd_common: what both n-dimensional kernels share. The host puts this file in front
// of shaders/interior_nd.wgsl and shaders/interior_nd_wg.wgsl (src/kernels/gpu/interior_nd/mod.rs);
// WGSL module scope is order-independent, so the kernels use it as if written in place.
//
// Mirror: src/kernels/cpu/interior_nd.rs (the same constants, class codes, uniform block and bindings
// 0..6; change all three together).
//
// The host substitutes the `alias real` line for an f32 build where the adapter has no
// SHADER_F64, and sets the five tolerance overrides for the precision (F64_TOLERANCES or
// F32_TOLERANCES); the defaults here are the CPU body's.

alias real = f64;

override RANK_REL_TOL: real = 1e-10;
override MARGIN_TOL: real = 1e-9;
override PIVOT_TOL: real = 1e-11;
override COST_TOL: real = 1e-12;
override FEASIBILITY_TOL: real = 1e-9;
const DEGENERATE_STREAK: u32 = 8u;
const DEGENERATE_STEP: real = 1e-12;
const PIVOT_CAP_FACTOR: u32 = 50u;
const INFEASIBLE_MARGIN: real = -1e30;
const INPUT_GRID: u32 = 1u;
const NONE: u32 = 0xffffffffu;

const INTERIOR: u32 = 0u;
const BOUNDARY: u32 = 1u;
const OUTSIDE: u32 = 2u;
const DEGENERATE: u32 = 3u;

// WGSL struct InteriorNdParams == Rust struct kernels::cpu::interior_nd::InteriorNdParams.
struct InteriorNdParams {
    dims: u32,
    stride: u32,
    samples: u32,
    input: u32,
    search: u32,
    n_lo: u32,
    n_hi: u32,
    closed: u32,
    scratch_stride: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: InteriorNdParams;
// INPUT_VECTORS: samples * stride * dims; INPUT_GRID: the axis table, points * stride.
@group(0) @binding(1) var<storage, read> vectors: array<real>;
// INPUT_GRID: samples * dims grid indices, 1-based.
@group(0) @binding(2) var<storage, read> indices: array<u32>;
// Per sample: unit vectors, elimination copy, tableau, pivot row.
@group(0) @binding(3) var<storage, read_write> scratch: array<real>;
@group(0) @binding(4) var<storage, read_write> basis: array<u32>;
// Two per sample: class of the first n_hi vectors, smallest controllable N (0: none).
@group(0) @binding(5) var<storage, read_write> codes: array<u32>;
@group(0) @binding(6) var<storage, read_write> margins: array<real>;

// The sample this invocation (or workgroup) works on.
var<private> sample: u32;

// Coordinate i of vector j of this sample (the CPU body gathers the same way).
fn fetch(j: u32, i: u32) -> real {
    let dims = params.dims;
    if (params.input == INPUT_GRID) {
        let k = indices[sample * dims + i];
        return vectors[(k - 1u) * params.stride + j];
    }
    return vectors[(sample * params.stride + j) * dims + i];
}

fn class_of_margin(margin: real) -> u32 {
    if (margin > MARGIN_TOL) {
        return INTERIOR;
    }
    if (margin >= -MARGIN_TOL) {
        return BOUNDARY;
    }
    return OUTSIDE;
}

// Whether a verdict counts under the hull of the run (cpu: Hull::counts).
fn counts(verdict: u32) -> bool {
    return verdict == INTERIOR || (params.closed != 0u && verdict == BOUNDARY);
}
