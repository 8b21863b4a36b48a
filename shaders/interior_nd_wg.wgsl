// interior_nd_wg: the n-dimensional interior test of interior_nd.wgsl for large p and N, with
// one workgroup per sample: the 64 lanes share each elimination column and each simplex pivot
// (cooperative pivoting, tableau in storage). Same verdicts, margins and search.
//
// Mirror: src/kernels/cpu/interior_nd.rs (same steps, constants and bindings 0..6; change both
// together). Every step does the CPU body's arithmetic on the same operands in the same order:
// row operations are element by element, sums stay sequential in one lane, and the choices
// (elimination pivot, entering column, leaving row) are reductions whose ties break exactly as
// the CPU's scans do (lowest index; lowest basic index in the ratio test). So on an adapter
// that does not fuse multiply-adds the result is the CPU's bit for bit.
//
// Resumable: a sample's progress lives in `state`, and one dispatch advances every sample by
// at most `rounds.steps` steps (a step is one normalisation, one elimination column, one
// tableau set-up, one simplex pivot or one artificial driven out), then returns. The host
// dispatches again until `finished` counts every sample. This bounds the loop iterations of
// one invocation, which software adapters cap (llvmpipe: 65,535 per invocation), and keeps
// each dispatch short on hardware.

// The constants, class codes, uniform block, bindings 0..6, `sample`, `fetch`,
// `class_of_margin` and `counts` are in shaders/interior_nd_common.wgsl, which the host puts in
// front of this file.

// Lanes per workgroup (host: WG_LANES; GROUP * GROUP == WG for the reductions), and the most tableau rows (p + 2) it supports
// (host: WG_MAX_DIMS + 2).
const WG: u32 = 64u;
const GROUP: u32 = 8u;
const MAX_ROWS: u32 = 130u;

// Stages of one sample.
const S_FRESH: u32 = 0u;
const S_START: u32 = 1u;
const S_RANK: u32 = 2u;
const S_SETUP: u32 = 3u;
const S_PHASE1: u32 = 4u;
const S_DRIVE: u32 = 5u;
const S_PHASE2: u32 = 6u;
const S_DONE: u32 = 7u;

struct Rounds {
    steps: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// A sample's progress (host: WG_STATE_WORDS u32 per sample, zeroed for a new sample).
struct State {
    stage: u32,
    // The N being classified.
    n: u32,
    // Elimination column, or the row whose artificial is driven out.
    c: u32,
    // Rank found so far.
    r: u32,
    // Pivots in this phase, and degenerate pivots in a row.
    taken: u32,
    streak: u32,
    // Nonzero once the verdict on all n_hi vectors is in and the search runs.
    searching: u32,
    lo: u32,
    hi: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// The winner of a reduction.
struct Pick {
    val: real,
    idx: u32,
}

// Bindings 0..6 as in interior_nd_common.wgsl; the scratch's pivot row goes unused here (see
// pivot).
@group(0) @binding(7) var<storage, read_write> state: array<State>;
// Samples of this batch that are done.
@group(0) @binding(8) var<storage, read_write> finished: atomic<u32>;
@group(0) @binding(9) var<uniform> rounds: Rounds;

var<workgroup> st: State;
var<workgroup> pick: Pick;
var<workgroup> word: u32;
var<workgroup> red_val: array<real, WG>;
var<workgroup> red_key: array<u32, WG>;
var<workgroup> red_idx: array<u32, WG>;
// Column c of every tableau row before a pivot.
var<workgroup> fcol: array<real, MAX_ROWS>;

var<private> lid: u32;
var<private> unit_at: u32;
var<private> elim_at: u32;
var<private> tab_at: u32;
var<private> basis_at: u32;

fn sync() {
    storageBarrier();
    workgroupBarrier();
}

// Whether candidate b beats candidate a: a candidate at all, and the lesser (val, key).
fn beats(bv: real, bk: u32, bi: u32, av: real, ak: u32, ai: u32) -> bool {
    return bi != NONE && (ai == NONE || bv < av || (bv == av && bk < ak));
}

// The least (val, key) over the lanes' candidates (idx NONE: no candidate), read back
// uniformly. Keys are distinct among candidates, so the winner does not depend on the order
// of combination. Two levels (GROUP lanes each combine GROUP entries, then lane 0 the GROUP
// results) take four barriers where a tree takes nine.
fn reduce(val: real, key: u32, idx: u32) -> Pick {
    red_val[lid] = val;
    red_key[lid] = key;
    red_idx[lid] = idx;
    workgroupBarrier();
    if (lid < GROUP) {
        var v = red_val[lid * GROUP];
        var k = red_key[lid * GROUP];
        var i = red_idx[lid * GROUP];
        for (var o = lid * GROUP + 1u; o < lid * GROUP + GROUP; o++) {
            if (beats(red_val[o], red_key[o], red_idx[o], v, k, i)) {
                v = red_val[o];
                k = red_key[o];
                i = red_idx[o];
            }
        }
        red_val[lid * GROUP] = v;
        red_key[lid * GROUP] = k;
        red_idx[lid * GROUP] = i;
    }
    workgroupBarrier();
    if (lid == 0u) {
        var v = red_val[0];
        var k = red_key[0];
        var i = red_idx[0];
        for (var o = GROUP; o < WG; o += GROUP) {
            if (beats(red_val[o], red_key[o], red_idx[o], v, k, i)) {
                v = red_val[o];
                k = red_key[o];
                i = red_idx[o];
            }
        }
        pick = Pick(v, i);
    }
    return workgroupUniformLoad(&pick);
}

// Word `x` of lane 0, uniformly.
fn uniform_word(x: u32) -> u32 {
    if (lid == 0u) {
        word = x;
    }
    return workgroupUniformLoad(&word);
}

// Lane 0: the sample is done, with smallest controllable N `first` (0: none).
fn done(first: u32) {
    codes[2u * sample + 1u] = first;
    st.stage = S_DONE;
    atomicAdd(&finished, 1u);
}

// Lane 0: the next N of the binary search, or the end of it (cpu: first_controllable).
fn next_search() {
    if (st.lo < st.hi) {
        st.n = st.lo + (st.hi - st.lo) / 2u;
        st.stage = S_START;
    } else {
        done(st.hi);
    }
}

// Lane 0: the verdict on the first st.n vectors.
fn finish(verdict: u32, margin: real) {
    if (st.searching == 0u) {
        codes[2u * sample] = verdict;
        margins[sample] = margin;
        let lo = max(params.n_lo, params.dims + 1u);
        if (params.search != 0u && counts(verdict) && lo <= params.n_hi) {
            st.searching = 1u;
            st.lo = lo;
            st.hi = params.n_hi;
            next_search();
        } else {
            done(0u);
        }
        return;
    }
    if (counts(verdict)) {
        st.hi = st.n;
    } else {
        st.lo = st.n + 1u;
    }
    next_search();
}

// Normalise the first n vectors; copy them for the elimination (cpu: normalise, rank).
fn step_start(n: u32) {
    let dims = params.dims;
    for (var j = lid; j < n; j += WG) {
        var norm2: real = 0.0;
        for (var i = 0u; i < dims; i++) {
            let x = fetch(j, i);
            norm2 += x * x;
        }
        var scale: real = 0.0;
        if (norm2 > 0.0) {
            scale = 1.0 / sqrt(norm2);
        }
        for (var i = 0u; i < dims; i++) {
            let v = fetch(j, i) * scale;
            scratch[unit_at + j * dims + i] = v;
            scratch[elim_at + j * dims + i] = v;
        }
    }
    if (lid == 0u) {
        if (n < dims) {
            finish(DEGENERATE, 0.0);
        } else {
            st.c = 0u;
            st.r = 0u;
            st.stage = S_RANK;
        }
    }
}

// Lane 0: the elimination ended with rank r (cpu: classify after rank).
fn rank_done(n: u32, r: u32) {
    if (r < params.dims) {
        finish(DEGENERATE, 0.0);
    } else if (n == params.dims) {
        finish(OUTSIDE, INFEASIBLE_MARGIN);
    } else {
        st.stage = S_SETUP;
    }
}

// One column c of the elimination, with rank r so far (cpu: rank, loop body).
fn step_rank(n: u32, c: u32, r: u32) {
    let dims = params.dims;
    var best: real = 0.0;
    var best_row = NONE;
    for (var row = r + lid; row < n; row += WG) {
        let x = abs(scratch[elim_at + row * dims + c]);
        if (x > best) {
            best = x;
            best_row = row;
        }
    }
    let p = reduce(-best, best_row, best_row);
    if (p.idx == NONE || -p.val <= RANK_REL_TOL) {
        if (lid == 0u) {
            st.c = c + 1u;
            if (c + 1u == dims) {
                rank_done(n, r);
            }
        }
        return;
    }
    if (p.idx != r) {
        for (var k = c + lid; k < dims; k += WG) {
            let a = elim_at + p.idx * dims + k;
            let b = elim_at + r * dims + k;
            let t = scratch[a];
            scratch[a] = scratch[b];
            scratch[b] = t;
        }
        sync();
    }
    let pivot = scratch[elim_at + r * dims + c];
    for (var row = r + 1u + lid; row < n; row += WG) {
        let f = scratch[elim_at + row * dims + c] / pivot;
        if (f != 0.0) {
            for (var k = c + 1u; k < dims; k++) {
                scratch[elim_at + row * dims + k] -= f * scratch[elim_at + r * dims + k];
            }
        }
        scratch[elim_at + row * dims + c] = 0.0;
    }
    if (lid == 0u) {
        st.c = c + 1u;
        st.r = r + 1u;
        if (r + 1u == n || c + 1u == dims) {
            rank_done(n, r + 1u);
        }
    }
}

// The two-phase tableau for the first n unit vectors (cpu: max_margin, set-up).
fn step_setup(n: u32) {
    let dims = params.dims;
    let width = n + dims + 1u;
    let rhs = width - 1u;
    let phase2 = dims;
    let phase1 = dims + 1u;
    for (var x = lid; x < (dims + 2u) * width; x += WG) {
        scratch[tab_at + x] = 0.0;
    }
    sync();
    let inv_n = 1.0 / real(n);
    for (var i = lid; i < dims; i += WG) {
        var mean: real = 0.0;
        for (var j = 0u; j < n; j++) {
            mean += scratch[unit_at + j * dims + i];
        }
        mean *= inv_n;
        var sign: real = 1.0;
        if (mean > 0.0) {
            sign = -1.0;
        }
        for (var j = 0u; j < n; j++) {
            scratch[tab_at + i * width + j] = sign * (scratch[unit_at + j * dims + i] - mean);
        }
        scratch[tab_at + i * width + n + i] = 1.0;
        scratch[tab_at + i * width + rhs] = -sign * mean;
        basis[basis_at + i] = n + i;
    }
    sync();
    for (var j = lid; j < n; j += WG) {
        scratch[tab_at + phase2 * width + j] = 1.0;
        var s: real = 0.0;
        for (var i = 0u; i < dims; i++) {
            s += scratch[tab_at + i * width + j];
        }
        scratch[tab_at + phase1 * width + j] = -s;
    }
    if (lid == 0u) {
        var b: real = 0.0;
        for (var i = 0u; i < dims; i++) {
            b += scratch[tab_at + i * width + rhs];
        }
        scratch[tab_at + phase1 * width + rhs] = -b;
        st.taken = 0u;
        st.streak = 0u;
        st.stage = S_PHASE1;
    }
}

// Gauss-Jordan pivot on (r, c) over all dims + 2 rows (cpu: pivot). Lane k owns column k, so
// the pivot row needs no copy: each lane scales its own entry and uses it at once.
fn pivot(width: u32, r: u32, c: u32) {
    let rows_total = params.dims + 2u;
    let inv = 1.0 / scratch[tab_at + r * width + c];
    for (var i = lid; i < rows_total; i += WG) {
        fcol[i] = scratch[tab_at + i * width + c];
    }
    sync();
    for (var k = lid; k < width; k += WG) {
        let x = scratch[tab_at + r * width + k] * inv;
        if (k == c) {
            scratch[tab_at + r * width + k] = 1.0;
        } else {
            scratch[tab_at + r * width + k] = x;
        }
        for (var i = 0u; i < rows_total; i++) {
            let f = fcol[i];
            if (i == r || f == 0.0) {
                continue;
            }
            if (k == c) {
                scratch[tab_at + i * width + k] = 0.0;
            } else {
                scratch[tab_at + i * width + k] -= f * x;
            }
        }
    }
}

// Lane 0: a simplex phase ended.
fn phase_done(n: u32, stage: u32) {
    let width = n + params.dims + 1u;
    let rhs = width - 1u;
    if (stage == S_PHASE1) {
        if (-scratch[tab_at + (params.dims + 1u) * width + rhs] > FEASIBILITY_TOL) {
            finish(OUTSIDE, INFEASIBLE_MARGIN);
        } else {
            st.c = 0u;
            st.stage = S_DRIVE;
        }
    } else {
        let sum_mu = -scratch[tab_at + params.dims * width + rhs];
        let margin = (1.0 - sum_mu) * (1.0 / real(n));
        finish(class_of_margin(margin), margin);
    }
}

// One pivot of the phase in `stage` (cpu: simplex, loop body).
fn step_simplex(n: u32, stage: u32, taken: u32, streak: u32) {
    let dims = params.dims;
    let width = n + dims + 1u;
    let rhs = width - 1u;
    var obj = dims;
    if (stage == S_PHASE1) {
        obj = dims + 1u;
    }
    if (taken >= PIVOT_CAP_FACTOR * (dims + n)) {
        if (lid == 0u) {
            phase_done(n, stage);
        }
        return;
    }
    // Entering column: Dantzig's rule (most negative reduced cost, lowest index among ties),
    // or Bland's (lowest index with a negative reduced cost).
    let bland = streak >= DEGENERATE_STREAK;
    var col = NONE;
    var best: real = -COST_TOL;
    for (var j = lid; j < n; j += WG) {
        let d = scratch[tab_at + obj * width + j];
        if (d < best) {
            col = j;
            if (bland) {
                break;
            }
            best = d;
        }
    }
    if (bland) {
        best = 0.0;
    }
    let entering = reduce(best, col, col);
    if (entering.idx == NONE) {
        if (lid == 0u) {
            phase_done(n, stage);
        }
        return;
    }
    let c = entering.idx;
    // Ratio test; ties go to the smallest basic index (Bland's leaving rule).
    var row = NONE;
    var ratio_best: real = 0.0;
    var key = NONE;
    for (var i = lid; i < dims; i += WG) {
        let a = scratch[tab_at + i * width + c];
        if (a > PIVOT_TOL) {
            let ratio = max(scratch[tab_at + i * width + rhs] / a, 0.0);
            let b = basis[basis_at + i];
            if (row == NONE || ratio < ratio_best || (ratio == ratio_best && b < key)) {
                ratio_best = ratio;
                row = i;
                key = b;
            }
        }
    }
    let leaving = reduce(ratio_best, key, row);
    if (leaving.idx == NONE) {
        if (lid == 0u) {
            phase_done(n, stage);
        }
        return;
    }
    pivot(width, leaving.idx, c);
    if (lid == 0u) {
        basis[basis_at + leaving.idx] = c;
        st.taken = taken + 1u;
        if (leaving.val <= DEGENERATE_STEP) {
            st.streak = streak + 1u;
        } else {
            st.streak = 0u;
        }
    }
}

// Row i: an artificial still basic (at zero) is swapped for the mu column of its row with the
// largest magnitude, if any (cpu: max_margin, after phase 1).
fn step_drive(n: u32, i: u32) {
    let dims = params.dims;
    let width = n + dims + 1u;
    let b = uniform_word(basis[basis_at + i]);
    if (b >= n) {
        var best: real = PIVOT_TOL;
        var col = NONE;
        for (var j = lid; j < n; j += WG) {
            let x = abs(scratch[tab_at + i * width + j]);
            if (x > best) {
                best = x;
                col = j;
            }
        }
        let p = reduce(-best, col, col);
        if (p.idx != NONE) {
            pivot(width, i, p.idx);
            if (lid == 0u) {
                basis[basis_at + i] = p.idx;
            }
        }
    }
    if (lid == 0u) {
        st.c = i + 1u;
        if (i + 1u == dims) {
            st.taken = 0u;
            st.streak = 0u;
            st.stage = S_PHASE2;
        }
    }
}

@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    lid = lane;
    sample = wid.x;
    let dims = params.dims;
    let n_max = params.n_hi;
    unit_at = sample * params.scratch_stride;
    elim_at = unit_at + n_max * dims;
    tab_at = elim_at + n_max * dims;
    basis_at = sample * dims;
    if (lid == 0u) {
        st = state[sample];
    }
    for (var step = 0u; step < rounds.steps; step++) {
        let s = workgroupUniformLoad(&st);
        if (s.stage == S_DONE) {
            break;
        }
        switch s.stage {
            case 0u: {
                if (lid == 0u) {
                    st.n = n_max;
                    st.stage = S_START;
                }
            }
            case 1u: {
                step_start(s.n);
            }
            case 2u: {
                step_rank(s.n, s.c, s.r);
            }
            case 3u: {
                step_setup(s.n);
            }
            case 5u: {
                step_drive(s.n, s.c);
            }
            default: {
                step_simplex(s.n, s.stage, s.taken, s.streak);
            }
        }
        sync();
    }
    workgroupBarrier();
    if (lid == 0u) {
        state[sample] = st;
    }
}
