//! LU factorisation with partial pivoting of a dense row-major `p x p` matrix, and its solves
//! with the matrix and with its transpose: the basis factors of the dual simplex, the
//! certificates' approximate inverses and the dense tableau's duals.

crate::kernels::simd::wide! {
    /// In-place LU factorisation with partial pivoting of the row-major p x p matrix `a`
    /// (unit lower L below the diagonal, U on and above). False where a pivot is exactly zero.
    pub fn lu_factor => lu_factor_body(a: &mut [f64], perm: &mut [usize], p: usize) -> bool
}

/// [`lu_factor`]'s body: each elimination a row update by the pivot row (vectorisable).
#[inline(always)]
pub(crate) fn lu_factor_body(a: &mut [f64], perm: &mut [usize], p: usize) -> bool {
    for (i, slot) in perm.iter_mut().enumerate() {
        *slot = i;
    }
    for c in 0..p {
        let mut best = c;
        for r in c + 1..p {
            if a[r * p + c].abs() > a[best * p + c].abs() {
                best = r;
            }
        }
        if a[best * p + c] == 0.0 || !a[best * p + c].is_finite() {
            return false;
        }
        if best != c {
            for k in 0..p {
                a.swap(best * p + k, c * p + k);
            }
            perm.swap(best, c);
        }
        let (head, tail) = a[..p * p].split_at_mut((c + 1) * p);
        let pivot_row = &head[c * p + c..(c + 1) * p];
        let pivot = pivot_row[0];
        for row in tail.chunks_exact_mut(p) {
            let f = row[c] / pivot;
            row[c] = f;
            if f != 0.0 {
                for (x, &y) in row[c + 1..].iter_mut().zip(&pivot_row[1..]) {
                    *x -= f * y;
                }
            }
        }
    }
    true
}

/// Solves `A x = b` for the factors of [`lu_factor`], `b` given in `x` (overwritten).
pub fn lu_solve(a: &[f64], perm: &[usize], p: usize, x: &mut [f64], tmp: &mut [f64]) {
    for i in 0..p {
        tmp[i] = x[perm[i]];
    }
    for i in 0..p {
        let mut s = tmp[i];
        for k in 0..i {
            s -= a[i * p + k] * tmp[k];
        }
        tmp[i] = s;
    }
    for i in (0..p).rev() {
        let mut s = tmp[i];
        for k in i + 1..p {
            s -= a[i * p + k] * tmp[k];
        }
        tmp[i] = s / a[i * p + i];
    }
    x[..p].copy_from_slice(&tmp[..p]);
}

/// `y <- B^-T y` from `P B = L U`: `U^T z = y`, `L^T w = z`, `y = P^T w` (`scratch` of length m).
#[inline(always)]
pub(crate) fn lu_solve_transposed(lu: &[f64], perm: &[usize], m: usize, y: &mut [f64], scratch: &mut [f64]) {
    // U^T z = y, forward: column i of U is row i of U^T; subtract as each z_i is found.
    for i in 0..m {
        let z = y[i] / lu[i * m + i];
        y[i] = z;
        if z != 0.0 {
            for (yk, u) in y[i + 1..m].iter_mut().zip(&lu[i * m + i + 1..(i + 1) * m]) {
                *yk -= z * *u;
            }
        }
    }
    // L^T w = z, backward (unit diagonal).
    for i in (0..m).rev() {
        let w = y[i];
        if w != 0.0 {
            for (yk, l) in y[..i].iter_mut().zip(&lu[i * m..i * m + i]) {
                *yk -= w * *l;
            }
        }
    }
    // y = P^T w: (P y)_k = y_perm[k], so y_perm[k] = w_k.
    scratch[..m].copy_from_slice(&y[..m]);
    for k in 0..m {
        y[perm[k]] = scratch[k];
    }
}
