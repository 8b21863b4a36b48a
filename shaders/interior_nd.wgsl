// interior_nd: where 0 lies with respect to the convex hull of N vectors in R^p, with the
// signed margin t* of the LP "maximise t subject to V lambda = 0, sum lambda = 1,
// lambda_j >= t" (DESIGN.md section 2). One invocation per sample.
//
// Mirror: src/kernels/cpu/interior_nd.rs (same steps, constants and bindings; change both together).
// Steps: normalise each vector to unit length; rank by Gaussian elimination with partial
// pivoting (rank < p: degenerate); N = p independent vectors: outside; else the LP as
// `min sum mu, sum_j mu_j (v_j - c) = -c, mu >= 0` (c the centroid), t* = (1 - min) / N, by a
// dense two-phase tableau simplex (Dantzig's rule, Bland's after a run of degenerate pivots).
// With `search`, a binary search over N finds the smallest controllable N (the verdict is
// monotone in N).

// The constants, class codes, uniform block, bindings 0..6, `sample`, `fetch`,
// `class_of_margin` and `counts` are in shaders/interior_nd_common.wgsl, which the host puts in
// front of this file.

struct Verdict {
    verdict: u32,
    margin: real,
}

// The offsets of this invocation's scratch regions.
var<private> unit_at: u32;
var<private> elim_at: u32;
var<private> tab_at: u32;
var<private> prow_at: u32;
var<private> basis_at: u32;

// Scales every nonzero vector to unit Euclidean norm (cpu: normalise).
fn normalise(n: u32) {
    let dims = params.dims;
    for (var j = 0u; j < n; j++) {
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
            scratch[unit_at + j * dims + i] = fetch(j, i) * scale;
        }
    }
}

// Rank of the n x dims unit matrix (cpu: rank).
fn rank(n: u32) -> u32 {
    let dims = params.dims;
    for (var x = 0u; x < n * dims; x++) {
        scratch[elim_at + x] = scratch[unit_at + x];
    }
    var r = 0u;
    for (var c = 0u; c < dims; c++) {
        var best: real = 0.0;
        var best_row = r;
        for (var row = r; row < n; row++) {
            let x = abs(scratch[elim_at + row * dims + c]);
            if (x > best) {
                best = x;
                best_row = row;
            }
        }
        if (best <= RANK_REL_TOL) {
            continue;
        }
        if (best_row != r) {
            for (var k = c; k < dims; k++) {
                let a = elim_at + best_row * dims + k;
                let b = elim_at + r * dims + k;
                let t = scratch[a];
                scratch[a] = scratch[b];
                scratch[b] = t;
            }
        }
        let pivot = scratch[elim_at + r * dims + c];
        for (var row = r + 1u; row < n; row++) {
            let f = scratch[elim_at + row * dims + c] / pivot;
            if (f != 0.0) {
                for (var k = c + 1u; k < dims; k++) {
                    scratch[elim_at + row * dims + k] -= f * scratch[elim_at + r * dims + k];
                }
            }
            scratch[elim_at + row * dims + c] = 0.0;
        }
        r += 1u;
        if (r == n) {
            break;
        }
    }
    return r;
}

// Gauss-Jordan pivot on (r, c) over all rows_total rows (cpu: pivot).
fn pivot(rows_total: u32, width: u32, r: u32, c: u32) {
    let inv = 1.0 / scratch[tab_at + r * width + c];
    for (var k = 0u; k < width; k++) {
        scratch[prow_at + k] = scratch[tab_at + r * width + k] * inv;
        scratch[tab_at + r * width + k] = scratch[prow_at + k];
    }
    scratch[tab_at + r * width + c] = 1.0;
    for (var i = 0u; i < rows_total; i++) {
        if (i == r) {
            continue;
        }
        let f = scratch[tab_at + i * width + c];
        if (f != 0.0) {
            for (var k = 0u; k < width; k++) {
                scratch[tab_at + i * width + k] -= f * scratch[prow_at + k];
            }
            scratch[tab_at + i * width + c] = 0.0;
        }
    }
}

// Minimises the objective in row obj over the first cols columns; returns whether the cap
// stopped it (cpu: simplex).
fn simplex(rows: u32, width: u32, obj: u32, cols: u32, cap: u32) -> bool {
    let rhs = width - 1u;
    var streak = 0u;
    for (var taken = 0u; taken < cap; taken++) {
        let bland = streak >= DEGENERATE_STREAK;
        var col = NONE;
        var best: real = -COST_TOL;
        for (var j = 0u; j < cols; j++) {
            let d = scratch[tab_at + obj * width + j];
            if (d < best) {
                col = j;
                if (bland) {
                    break;
                }
                best = d;
            }
        }
        if (col == NONE) {
            return false;
        }
        // Ratio test; ties go to the smallest basic index (Bland's leaving rule).
        var row = NONE;
        var best_ratio: real = 0.0;
        for (var i = 0u; i < rows; i++) {
            let a = scratch[tab_at + i * width + col];
            if (a > PIVOT_TOL) {
                let ratio = max(scratch[tab_at + i * width + rhs] / a, 0.0);
                if (row == NONE || ratio < best_ratio || (ratio == best_ratio && basis[basis_at + i] < basis[basis_at + row])) {
                    best_ratio = ratio;
                    row = i;
                }
            }
        }
        if (row == NONE) {
            return false;
        }
        if (best_ratio <= DEGENERATE_STEP) {
            streak += 1u;
        } else {
            streak = 0u;
        }
        pivot(rows + 2u, width, row, col);
        basis[basis_at + row] = col;
    }
    return true;
}

// The LP optimum t* for the unit vectors (cpu: max_margin).
fn max_margin(n: u32) -> real {
    let dims = params.dims;
    let width = n + dims + 1u;
    let rhs = width - 1u;
    let phase2 = dims;
    let phase1 = dims + 1u;
    for (var x = 0u; x < (dims + 2u) * width; x++) {
        scratch[tab_at + x] = 0.0;
    }
    let inv_n = 1.0 / real(n);
    for (var i = 0u; i < dims; i++) {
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
    for (var j = 0u; j < n; j++) {
        scratch[tab_at + phase2 * width + j] = 1.0;
        var s: real = 0.0;
        for (var i = 0u; i < dims; i++) {
            s += scratch[tab_at + i * width + j];
        }
        scratch[tab_at + phase1 * width + j] = -s;
    }
    var b: real = 0.0;
    for (var i = 0u; i < dims; i++) {
        b += scratch[tab_at + i * width + rhs];
    }
    scratch[tab_at + phase1 * width + rhs] = -b;

    let cap = PIVOT_CAP_FACTOR * (dims + n);
    _ = simplex(dims, width, phase1, n, cap);
    if (-scratch[tab_at + phase1 * width + rhs] > FEASIBILITY_TOL) {
        return INFEASIBLE_MARGIN;
    }
    // Artificials still basic (at zero): swap them for a mu column of their row if any.
    for (var i = 0u; i < dims; i++) {
        if (basis[basis_at + i] < n) {
            continue;
        }
        var best: real = PIVOT_TOL;
        var col = NONE;
        for (var j = 0u; j < n; j++) {
            let x = abs(scratch[tab_at + i * width + j]);
            if (x > best) {
                best = x;
                col = j;
            }
        }
        if (col != NONE) {
            pivot(dims + 2u, width, i, col);
            basis[basis_at + i] = col;
        }
    }
    _ = simplex(dims, width, phase2, n, cap);
    let sum_mu = -scratch[tab_at + phase2 * width + rhs];
    return (1.0 - sum_mu) * inv_n;
}

// The first n vectors of this sample (cpu: classify).
fn classify(n: u32) -> Verdict {
    let dims = params.dims;
    normalise(n);
    if (n < dims || rank(n) < dims) {
        return Verdict(DEGENERATE, 0.0);
    }
    if (n == dims) {
        return Verdict(OUTSIDE, INFEASIBLE_MARGIN);
    }
    let margin = max_margin(n);
    return Verdict(class_of_margin(margin), margin);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.samples) {
        return;
    }
    sample = gid.x;
    let dims = params.dims;
    let n_max = params.n_hi;
    unit_at = sample * params.scratch_stride;
    elim_at = unit_at + n_max * dims;
    tab_at = elim_at + n_max * dims;
    prow_at = tab_at + (dims + 2u) * (n_max + dims + 1u);
    basis_at = sample * dims;

    // cpu: first_controllable when searching.
    let top = classify(n_max);
    var first = 0u;
    if (params.search != 0u && counts(top.verdict)) {
        var lo = max(params.n_lo, dims + 1u);
        var hi = n_max;
        if (lo <= hi) {
            while (lo < hi) {
                let mid = lo + (hi - lo) / 2u;
                if (counts(classify(mid).verdict)) {
                    hi = mid;
                } else {
                    lo = mid + 1u;
                }
            }
            first = hi;
        }
    }
    codes[2u * sample] = top.verdict;
    codes[2u * sample + 1u] = first;
    margins[sample] = top.margin;
}
