// interior2d: the two-particle local-controllability test, one cell per grid point.
//
// Mirror of src/kernels/cpu/interior2d.rs: the same cone sweep, the same bindings in the same order,
// the same constants. Change both together.
//
// Each invocation classifies 4 consecutive cells of one row (x1 index) and writes them as one
// u32, one byte per cell (little-endian: cell i2 = 4 * word + c in byte c), so the class
// buffer reads back as one byte per cell with a row stride of `words = ceil(points / 4)` words.
// Counts are reduced per workgroup, then added to the global counters once per workgroup
// (REDUCE_IN_WORKGROUP; software adapters add per invocation instead).
//
// The host substitutes the `alias real` line for an f32 build where the adapter has no
// SHADER_F64, and sets the overrides CROSS_REL_TOL and REDUCE_IN_WORKGROUP for the device
// (src/kernels/gpu/interior2d.rs); the defaults here are those of the double-precision build for
// hardware adapters.

alias real = f64;
override CROSS_REL_TOL: real = 1e-12;

// How the counts are gathered. true: in workgroup memory, then one atomic per class and
// workgroup into the global counters (for GPUs). false: every invocation adds its counts to
// the global counters, with no barrier at all. The host builds a software adapter's kernel
// with false: llvmpipe runs a kernel that has barriers as one coroutine per SIMD group,
// switching at each barrier, which costs it more than the atomics (measured: the 64 M-cell
// grid in 0.7x the time without barriers).
override REDUCE_IN_WORKGROUP: bool = true;

// WGSL struct Interior2dParams == Rust struct kernels::cpu::interior2d::Interior2dParams.
struct Interior2dParams {
    points: u32,
    n_modes: u32,
    row_offset: u32,
    rows: u32,
    folded: u32,
    write_classes: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Interior2dParams;
@group(0) @binding(1) var<storage, read> axis: array<real>;
@group(0) @binding(2) var<storage, read_write> classes: array<u32>;
@group(0) @binding(3) var<storage, read_write> counts: array<atomic<u32>, 4>;

var<workgroup> wg_counts: array<atomic<u32>, 4>;

const INTERIOR: u32 = 0u;
const BOUNDARY: u32 = 1u;
const OUTSIDE: u32 = 2u;
const DEGENERATE: u32 = 3u;

// Sign of a x b with the relative tolerance. Branch-free, which SIMD lanes prefer; the same
// result as the CPU body's, whose fast path (|a x b| > 2 tol: a clear sign) only skips work
// that cannot change it, since coordinates lie in [-1, 1].
fn side(a: vec2<real>, b: vec2<real>) -> i32 {
    let p = a.x * b.y;
    let q = a.y * b.x;
    let d = p - q;
    let collinear = abs(d) <= CROSS_REL_TOL * (abs(p) + abs(q));
    return select(select(-1, 1, d > 0.0), 0, collinear);
}

// The sweep state (Rust struct ConeSweep): w is the first nonzero vector; left / right the
// extreme vectors strictly left / right of its line; opposite: a vector along -w was seen.
struct ConeSweep {
    w: vec2<real>,
    left: vec2<real>,
    right: vec2<real>,
    has_w: bool,
    has_left: bool,
    has_right: bool,
    opposite: bool,
    has_zero: bool,
}

fn is_plane(c: ConeSweep) -> bool {
    return c.has_left && c.has_right && (c.opposite || side(c.left, c.right) > 0);
}

fn sweep_class(c: ConeSweep) -> u32 {
    if !c.has_left && !c.has_right {
        return DEGENERATE;
    }
    var half_plane = c.opposite;
    if c.has_left && c.has_right {
        if is_plane(c) {
            return INTERIOR;
        }
        half_plane = !c.opposite && side(c.left, c.right) == 0;
    }
    if half_plane || c.has_zero {
        return BOUNDARY;
    }
    return OUTSIDE;
}

// Vector v added to the sweep c, by value (the loop body of the CPU body's ConeSweep::push;
// by value, so that the caller's `cs[c] = add(cs[c], v)` passes no pointer into an array
// element).
fn add(c: ConeSweep, v: vec2<real>) -> ConeSweep {
    var n = c;
    if v.x == 0.0 && v.y == 0.0 {
        n.has_zero = true;
    } else if !n.has_w {
        n.w = v;
        n.left = v;
        n.right = v;
        n.has_w = true;
    } else {
        let s = side(n.w, v);
        let into_left = s > 0 && side(n.left, v) > 0;
        let into_right = s < 0 && side(v, n.right) > 0;
        n.left = select(n.left, v, into_left);
        n.right = select(n.right, v, into_right);
        n.has_left = n.has_left || s > 0;
        n.has_right = n.has_right || s < 0;
        n.opposite = n.opposite || (s == 0 && dot(n.w, v) < 0.0);
    }
    return n;
}

// Four cells at once: cell c is (row ib if on_b[c] else ia, column i2[c]), for the c with
// live[c]. They are interleaved mode by mode so that one pass over the modes serves all four;
// each cell's sweep is the CPU body's (interior2d_cell), with its early exit once the cell is
// interior. Returns the four classes (dead cells: DEGENERATE, never counted by the caller).
fn interior2d_cells(ia: u32, ib: u32, on_b: vec4<bool>, i2: vec4<u32>, live: vec4<bool>) -> vec4<u32> {
    let n = params.n_modes;
    let zero = vec2<real>(0.0, 0.0);
    let empty = ConeSweep(zero, zero, zero, false, false, false, false, false);
    var cs = array<ConeSweep, 4>(empty, empty, empty, empty);
    var open = live;
    var verdict = vec4<u32>(DEGENERATE);
    for (var j = 0u; j < n && any(open); j++) {
        // x1 of the four cells: row ia or row ib (the same for every lane of a workgroup).
        let xa = axis[ia * n + j];
        let xb = axis[ib * n + j];
        let x1 = select(vec4<real>(xa), vec4<real>(xb), on_b);
        for (var c = 0u; c < 4u; c++) {
            if open[c] {
                cs[c] = add(cs[c], vec2<real>(x1[c], axis[i2[c] * n + j]));
                if is_plane(cs[c]) {
                    open[c] = false;
                    verdict[c] = INTERIOR;
                }
            }
        }
    }
    for (var c = 0u; c < 4u; c++) {
        if open[c] {
            verdict[c] = sweep_class(cs[c]);
        }
    }
    return verdict;
}

// Cells of the grid one cell of the fundamental domain stands for (see for_each_cell).
fn fold_weight(i: u32) -> u32 {
    if params.points % 2u == 1u && i == params.points / 2u {
        return 1u;
    }
    return 2u;
}

// Cell c of folded dispatch row r (Rust fn fold_cell): grid row r, then grid row half - 1 - r.
// Returns (i1, i2, weight), weight 0 past the row's end.
fn fold_cell(r: u32, c: u32) -> vec3<u32> {
    let half = (params.points + 1u) / 2u;
    let ia = r;
    let ib = half - 1u - r;
    let len_a = half - ia;
    var i1 = ia;
    var i2 = ia + c;
    if c >= len_a {
        if ib == ia || c - len_a >= half - ib {
            return vec3<u32>(0u, 0u, 0u);
        }
        i1 = ib;
        i2 = ib + c - len_a;
    }
    var weight = fold_weight(i1) * fold_weight(i2);
    if i1 != i2 {
        weight *= 2u;
    }
    return vec3<u32>(i1, i2, weight);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    if REDUCE_IN_WORKGROUP {
        if lid < 4u {
            atomicStore(&wg_counts[lid], 0u);
        }
        workgroupBarrier();
    }
    let words = (params.points + 3u) / 4u;
    let word = gid.x;
    let r = gid.y;
    // Folded rows hold ceil(points / 2) + 1 cells (see fold_cell).
    let row_cells = select(params.points, (params.points + 1u) / 2u + 1u, params.folded != 0u);
    if word * 4u < row_cells && r < params.rows {
        let i1 = params.row_offset + r;
        // Per-invocation counts, added to the workgroup's once.
        var local = vec4<u32>(0u, 0u, 0u, 0u);
        var packed = 0u;
        // The folded row r covers grid row r, then grid row half - 1 - r (fold_cell).
        var ib = i1;
        if params.folded != 0u {
            ib = (params.points + 1u) / 2u - 1u - i1;
        }
        var on_b = vec4<bool>(false);
        var b = vec4<u32>(0u);
        var weight = vec4<u32>(0u);
        for (var c = 0u; c < 4u; c++) {
            let i2 = word * 4u + c;
            if params.folded == 0u {
                b[c] = i2;
                weight[c] = select(0u, 1u, i2 < params.points);
            } else {
                let cell = fold_cell(i1, i2);
                on_b[c] = cell.x != i1;
                b[c] = cell.y;
                weight[c] = cell.z;
            }
        }
        let verdict = interior2d_cells(i1, ib, on_b, b, weight > vec4<u32>(0u));
        for (var c = 0u; c < 4u; c++) {
            if weight[c] > 0u {
                local[verdict[c]] += weight[c];
                packed |= verdict[c] << (8u * c);
            }
        }
        for (var k = 0u; k < 4u; k++) {
            if local[k] > 0u {
                if REDUCE_IN_WORKGROUP {
                    atomicAdd(&wg_counts[k], local[k]);
                } else {
                    atomicAdd(&counts[k], local[k]);
                }
            }
        }
        if params.write_classes != 0u {
            classes[r * words + word] = packed;
        }
    }
    if REDUCE_IN_WORKGROUP {
        workgroupBarrier();
        if lid < 4u {
            let c = atomicLoad(&wg_counts[lid]);
            if c > 0u {
                atomicAdd(&counts[lid], c);
            }
        }
    }
}
