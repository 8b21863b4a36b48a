//! Certificates for the verdicts of the n-dimensional test, checked with rigorous
//! floating-point error bounds on the input vectors themselves (not their normalised copies).
//!
//! - `interior`: weights `w_j > 0` with `sum_j w_j v_j = 0` and p linearly independent
//!   vectors among the `v_j`. Then 0 lies in the interior of co {v_j}. The floating-point
//!   weights leave a residual `r = V w`; it is bounded rigorously, and a correction `d` on p
//!   basic columns with `V_B d = r` exists and is bounded through an approximate inverse `X`
//!   of `V_B` with `||I - X V_B|| < 1` (which also proves `V_B` nonsingular). The verdict is
//!   proven when every corrected weight stays positive.
//! - `outside`: a direction `y` with `y . v_j < 0` for every j, each dot product bounded
//!   rigorously. Then 0 is not in co {v_j} (closed hull), so not in its interior either.
//!
//! Error bounds follow Higham, "Accuracy and Stability of Numerical Algorithms", ch. 3: a
//! dot product of length k computed in floating point is within `gamma(k) sum |x_i y_i|` of
//! the exact one, `gamma(k) = k u / (1 - k u)`, u = 2^-53. Every bound computed here is
//! itself rounded, so each is inflated by a further `1 + gamma(k + 2)`.

use super::cholesky::{cholesky, gram};
use super::lu::{lu_factor, lu_factor_body, lu_solve};
use crate::kernels::grow;

/// The unit roundoff of f64.
const UNIT_ROUNDOFF: f64 = f64::EPSILON / 2.0;

/// `gamma(k) = k u / (1 - k u)`.
pub fn gamma(k: usize) -> f64 {
    let ku = k as f64 * UNIT_ROUNDOFF;
    ku / (1.0 - ku)
}

/// `x` (a nonnegative sum of at most `k` computed terms) rounded up past its own rounding.
fn up(x: f64, k: usize) -> f64 {
    x * (1.0 + gamma(k + 2)) + f64::MIN_POSITIVE
}

/// Scratch of the certificate checks (p x p matrices and p-vectors).
#[derive(Clone, Debug, Default)]
pub struct CertScratch {
    /// The basic columns `V_B`, column-major (column k at `k * dims`).
    basis: Vec<f64>,
    /// Its LU factors (in place, row-major), and the row permutation.
    lu: Vec<f64>,
    perm: Vec<usize>,
    /// The approximate inverse X, row-major.
    inverse: Vec<f64>,
    /// A p-vector.
    column: Vec<f64>,
    /// `V_B` and `|V_B|` row-major, and two p-vectors, for the O(p^3) bound.
    rows: Vec<f64>,
    rows_abs: Vec<f64>,
    prod: Vec<f64>,
    mag: Vec<f64>,
}

impl CertScratch {
    fn prepare(&mut self, dims: usize) {
        for v in [
            &mut self.basis,
            &mut self.lu,
            &mut self.inverse,
            &mut self.rows,
            &mut self.rows_abs,
        ] {
            if v.len() < dims * dims {
                v.resize(dims * dims, 0.0);
            }
        }
        for v in [&mut self.column, &mut self.prod, &mut self.mag] {
            if v.len() < dims {
                v.resize(dims, 0.0);
            }
        }
        if self.perm.len() < dims {
            self.perm.resize(dims, 0);
        }
    }
}

/// Whether `y . v_j < 0` provably for every j (`vectors`: `n` rows of `dims`).
pub fn separates(vectors: &[f64], dims: usize, n: usize, y: &[f64]) -> bool {
    let g = gamma(dims);
    (0..n).all(|j| {
        let v = &vectors[j * dims..(j + 1) * dims];
        let (mut dot, mut abs) = (0.0, 0.0);
        for i in 0..dims {
            dot += y[i] * v[i];
            abs += (y[i] * v[i]).abs();
        }
        dot + up(g * up(abs, dims), 1) < 0.0
    })
}

crate::kernels::simd::wide! {
    /// Whether the weights `w` (all positive) prove 0 interior to co {v_j}: the correction of the
    /// residual on the columns `basic` (p indices) keeps every weight positive.
    pub fn proves_interior(
        vectors: &[f64],
        dims: usize,
        n: usize,
        w: &[f64],
        basic: &[usize],
        s: &mut CertScratch,
    ) -> bool {
        if w[..n].iter().any(|&x| x.is_nan() || x <= 0.0) || basic.len() != dims {
            return false;
        }
        s.prepare(dims);
        let rho = residual_bound(vectors, dims, n, w, &mut s.column[..dims], &mut s.inverse[..dims]);
        for (k, &j) in basic.iter().enumerate() {
            s.basis[k * dims..(k + 1) * dims].copy_from_slice(&vectors[j * dims..(j + 1) * dims]);
        }
        if !factor_basis(dims, s) {
            return false;
        }
        let holds = |inverse_norm: f64| {
            let correction = up(inverse_norm * rho, 1);
            basic.iter().all(|&j| w[j] > correction)
        };
        // The O(p^2) bound from the factors first; the O(p^3) one where that is too loose.
        factor_inverse_norm_bound(dims, s).is_some_and(holds) || inverse_norm_bound(dims, s).is_some_and(holds)
    }
}

/// A rigorous bound `rho >= ||V w||_inf` (the residual summed in the vectors' order, row by
/// row: r in `r`, the absolute sums in `abs`).
#[inline(always)]
fn residual_bound(vectors: &[f64], dims: usize, n: usize, w: &[f64], r: &mut [f64], abs: &mut [f64]) -> f64 {
    r.fill(0.0);
    abs.fill(0.0);
    for (j, v) in vectors[..n * dims].chunks_exact(dims).enumerate() {
        for i in 0..dims {
            let x = w[j] * v[i];
            r[i] += x;
            abs[i] += x.abs();
        }
    }
    let mut rho: f64 = 0.0;
    for i in 0..dims {
        rho = rho.max(r[i].abs() + gamma(n) * up(abs[i], n));
    }
    up(rho, 2)
}

/// Scratch of [`proves_interior_balanced`] (N-vectors and the Gram matrices).
#[derive(Clone, Debug, Default)]
pub struct BalancedScratch {
    unit: Vec<f64>,
    gram: Vec<f64>,
    w: Vec<f64>,
    f: Vec<f64>,
    chol: Vec<f64>,
    r: Vec<f64>,
    abs: Vec<f64>,
}

impl BalancedScratch {
    /// Room for `n` vectors of `dims`, and the n-vectors of `interior_from_gram`.
    pub(crate) fn prepare(&mut self, dims: usize, n: usize) {
        grow(&mut self.unit, n * dims);
        grow(&mut self.gram, (dims + 1) * (dims + 1));
        grow(&mut self.w, n);
        grow(&mut self.f, n);
        grow(&mut self.chol, dims * dims);
        grow(&mut self.r, dims);
        grow(&mut self.abs, dims);
    }
}

/// Whether weights `lambda_j > 0` on the unit vectors (`kernels::lp::projection`'s balanced weights)
/// prove 0 interior to co {v_j}, without a basis: the unit vectors and their Gram matrix are
/// computed here, then `interior_from_gram`.
pub fn proves_interior_balanced(
    vectors: &[f64],
    dims: usize,
    n: usize,
    lambda: &[f64],
    s: &mut BalancedScratch,
) -> bool {
    s.prepare(dims, n);
    let m = dims + 1;
    crate::kernels::cpu::interior_nd::normalise(&vectors[..n * dims], dims, &mut s.unit[..n * dims]);
    gram(&s.unit[..n * dims], dims, n, &mut s.gram[..m * m]);
    let (unit, gram) = (std::mem::take(&mut s.unit), std::mem::take(&mut s.gram));
    let proven = interior_from_gram(vectors, &unit[..n * dims], &gram[..m * m], m, dims, n, lambda, s);
    (s.unit, s.gram) = (unit, gram);
    proven
}

crate::kernels::simd::wide! {
    /// The check of [`proves_interior_balanced`] on given unit vectors `unit` (which must be
    /// `interior_nd::normalise`'s of `vectors`: checked, entry by entry) and `gram`, the lower
    /// triangle of their Gram matrix as `projection::gram` computes it (row stride `stride`; only
    /// its top-left p x p block is read). The argument, all in exact arithmetic on the floating
    /// values:
    /// - `s_j = 1 / sqrt(sum_i v_ij^2)` as `normalise` rounds it, `u_j = fl(s_j v_j)`, so
    ///   `|s_j v_ij - u_ij| <= gamma(1) |u_ij|`; the weights on the input vectors are
    ///   `w_j = fl(lambda_j s_j)`, and `rho >= ||V w||_inf` ([`residual_bound`]).
    /// - `M = sum_j (s_j v_j) u_j^T` against the computed Gram matrix G of the u_j:
    ///   `|M - G|_ik <= gamma(N + 1) sum_j |u_ij| |u_kj|`, so (Cauchy-Schwarz on each entry, then
    ///   Frobenius) `||M - G||_2 <= gamma(N + 1) sum_ij u_ij^2 =: delta`.
    /// - `lambda_min(G) >= c - gamma(p + 1) ||R||_F^2 - gamma(1) max_i |B_ii|` where the
    ///   floating-point Cholesky factor R of `B = fl(G - c I)` runs to completion (Higham, Theorem
    ///   10.3: `R^T R = B + dB`, `|dB| <= gamma(p + 1) |R^T| |R|`, and `R^T R` is positive
    ///   semidefinite). With `ell` that bound minus delta, `sigma_min(M) >= ell > 0` (Weyl):
    ///   M is nonsingular, so the v_j span R^p.
    /// - `z = M^-1 (V w)` has `||z||_2 <= sqrt(p) rho / ell`, and `d_j = s_j u_j . z` gives
    ///   `V d = M z = V w`: the weights `w - d` balance the vectors exactly, and they are positive
    ///   where `w_j > s_j ||u_j||_2 sqrt(p) rho / ell` for every j, which is what is checked.
    ///
    /// The shift c is chosen from what the last line needs (twice it, plus the error terms), so one
    /// Cholesky factorisation (p^3 / 6) decides.
    pub(crate) fn interior_from_gram(
        vectors: &[f64],
        unit: &[f64],
        gram: &[f64],
        stride: usize,
        dims: usize,
        n: usize,
        lambda: &[f64],
        s: &mut BalancedScratch,
    ) -> bool {
        let p = dims;
        grow(&mut s.w, n);
        grow(&mut s.f, n);
        grow(&mut s.chol, p * p);
        grow(&mut s.r, p);
        grow(&mut s.abs, p);
        // Scales, weights on the input vectors, and f_j >= s_j ||u_j||_2; the unit vectors checked
        // to be fl(s_j v_j), and sum u_ij^2.
        let mut squares = 0.0;
        for j in 0..n {
            let v = &vectors[j * p..(j + 1) * p];
            let u = &unit[j * p..(j + 1) * p];
            let mut norm2 = 0.0;
            for &x in v {
                norm2 += x * x;
            }
            if !(norm2 > 0.0) {
                return false;
            }
            let scale = 1.0 / norm2.sqrt();
            let mut u2 = 0.0;
            for (&x, &y) in v.iter().zip(u) {
                if x * scale != y {
                    return false;
                }
                u2 += y * y;
            }
            squares += u2;
            s.w[j] = lambda[j] * scale;
            if !(s.w[j] > 0.0) {
                return false;
            }
            s.f[j] = up(scale * up(up(u2, p).sqrt(), 1), 1);
        }
        let squares = up(squares, n * p);
        let rho = residual_bound(vectors, p, n, &s.w[..n], &mut s.r[..p], &mut s.abs[..p]);
        let root_p = up((p as f64).sqrt(), 1);
        // What ell must reach: w_j > f_j sqrt(p) rho / ell for every j.
        let mut need: f64 = 0.0;
        for j in 0..n {
            need = need.max(s.f[j] / s.w[j]);
        }
        let need = up(up(need, 1) * up(root_p * rho, 1), 1);
        let delta = up(gamma(n + 1) * squares, 1);
        let mut trace = 0.0;
        for i in 0..p {
            trace += gram[i * stride + i];
        }
        let c = 2.0 * need + 2.0 * delta + 4.0 * gamma(p + 1) * up(trace.abs(), p);
        if !c.is_finite() {
            return false;
        }
        // B = fl(G - c I), lower triangle, and its Cholesky factor.
        let chol = &mut s.chol[..p * p];
        let mut b_max: f64 = 0.0;
        for i in 0..p {
            chol[i * p..i * p + i + 1].copy_from_slice(&gram[i * stride..i * stride + i + 1]);
            chol[i * p + i] -= c;
            b_max = b_max.max(chol[i * p + i].abs());
        }
        if !cholesky(chol, p) {
            return false;
        }
        let mut frobenius = 0.0;
        for i in 0..p {
            for &x in &chol[i * p..i * p + i + 1] {
                frobenius += x * x;
            }
        }
        let frobenius = up(frobenius, p * p);
        let errors = up(up(gamma(p + 1) * frobenius, 1) + up(gamma(1) * b_max, 1) + delta, 3);
        // ell = c - errors, rounded down.
        let ell = (c - errors) * (1.0 - gamma(2));
        if !(ell > 0.0) {
            return false;
        }
        let k = up(up(root_p * rho, 1) / ell, 1);
        (0..n).all(|j| s.w[j] > up(s.f[j] * k, 1))
    }
}

/// The LU factors of `V_B` (in `s.basis`, column-major) into `s.lu` and `s.perm`; false where
/// a pivot is exactly zero.
#[inline(always)]
fn factor_basis(dims: usize, s: &mut CertScratch) -> bool {
    let p = dims;
    // Row-major copy of V_B for the factorisation: lu[i * p + k] = V_B[i][k].
    for i in 0..p {
        for k in 0..p {
            s.lu[i * p + k] = s.basis[k * p + i];
        }
    }
    lu_factor_body(&mut s.lu[..p * p], &mut s.perm[..p], p)
}

/// A rigorous bound on `||V_B^-1||_inf` in O(p^2) from the computed factors `L U = P V_B + F`:
/// `|F| <= gamma(p) |L| |U|` (Higham, Theorem 9.3), and for a triangular T,
/// `||T^-1|| <= ||M(T)^-1 e||` with M(T) its comparison matrix (|diagonal|, minus |off-diagonal|),
/// whose inverse is nonnegative. With `beta >= ||U^-1|| ||L^-1||`:
/// `||V_B^-1|| <= beta / (1 - beta ||F||)` where `beta ||F|| < 1`. Often loose where the
/// factors are far from diagonally dominant; `None` there or where it does not apply.
#[inline(always)]
fn factor_inverse_norm_bound(dims: usize, s: &mut CertScratch) -> Option<f64> {
    let p = dims;
    let a = &s.lu[..p * p];
    let x = &mut s.column[..p];
    let g = gamma(p + 3);
    // M(U) x = e by back substitution, every step rounded up.
    let mut u_norm: f64 = 0.0;
    for i in (0..p).rev() {
        let mut num = 1.0;
        for k in i + 1..p {
            num += a[i * p + k].abs() * x[k];
        }
        x[i] = up(num * (1.0 + g) / a[i * p + i].abs(), p);
        u_norm = u_norm.max(x[i]);
    }
    // M(L) x = e (unit diagonal) by forward substitution.
    let mut l_norm: f64 = 0.0;
    for i in 0..p {
        let mut sum = 1.0;
        for k in 0..i {
            sum += a[i * p + k].abs() * x[k];
        }
        x[i] = up(sum * (1.0 + g), p);
        l_norm = l_norm.max(x[i]);
    }
    // ||F|| <= gamma(p) || |L| (|U| e) ||, |L| with its unit diagonal.
    for i in 0..p {
        x[i] = up(a[i * p + i..(i + 1) * p].iter().map(|v| v.abs()).sum::<f64>(), p);
    }
    let mut f_norm: f64 = 0.0;
    for i in 0..p {
        let mut sum = x[i];
        for k in 0..i {
            sum += a[i * p + k].abs() * x[k];
        }
        f_norm = f_norm.max(up(sum, p));
    }
    let beta = up(u_norm * l_norm, 1);
    let f_norm = up(gamma(p) * f_norm, 1);
    let product = up(beta * f_norm, 1);
    if product.is_nan() || product >= 1.0 || !beta.is_finite() {
        return None;
    }
    Some(up(beta / ((1.0 - product) * (1.0 - gamma(2))), 1))
}

/// A rigorous bound on `||V_B^-1||_inf` for the matrix in `s.basis` (column-major, factored
/// by [`factor_basis`]), or `None` where it cannot be shown nonsingular:
/// `||X|| / (1 - ||I - X V_B||)` for the approximate inverse X from the factors (O(p^3)).
#[inline(always)]
fn inverse_norm_bound(dims: usize, s: &mut CertScratch) -> Option<f64> {
    let p = dims;
    // X = U^-1 L^-1 P on whole rows (each step an update of a row of length p by another:
    // vectorisable, no chain of dependent sums).
    let lu = &s.lu[..p * p];
    let x = &mut s.inverse[..p * p];
    x.fill(0.0);
    for i in 0..p {
        x[i * p + s.perm[i]] = 1.0;
    }
    for i in 1..p {
        let (done, rest) = x.split_at_mut(i * p);
        let row = &mut rest[..p];
        for k in 0..i {
            let f = lu[i * p + k];
            if f != 0.0 {
                for (t, v) in row.iter_mut().zip(&done[k * p..(k + 1) * p]) {
                    *t -= f * *v;
                }
            }
        }
    }
    for i in (0..p).rev() {
        let (head, done) = x.split_at_mut((i + 1) * p);
        let row = &mut head[i * p..];
        for k in i + 1..p {
            let f = lu[i * p + k];
            if f != 0.0 {
                let other = &done[(k - i - 1) * p..(k - i) * p];
                for (t, v) in row.iter_mut().zip(other) {
                    *t -= f * *v;
                }
            }
        }
        let d = lu[i * p + i];
        row.iter_mut().for_each(|t| *t /= d);
    }
    // V_B and |V_B| row-major, for X V_B row by row as sums of scaled rows.
    for l in 0..p {
        for k in 0..p {
            let v = s.basis[k * p + l];
            s.rows[l * p + k] = v;
            s.rows_abs[l * p + k] = v.abs();
        }
    }
    // alpha >= ||I - X V_B||_inf and ||X||_inf, both rounded up. Each entry of X V_B is a dot
    // product of length p (in whatever order its terms are summed), within gamma(p) of the
    // sum of its terms' magnitudes (|X| |V_B|).
    let (mut alpha, mut x_norm): (f64, f64) = (0.0, 0.0);
    let g = gamma(p + 1);
    let (prod, mag) = (&mut s.prod[..p], &mut s.mag[..p]);
    for i in 0..p {
        let xi = &s.inverse[i * p..(i + 1) * p];
        prod.fill(0.0);
        mag.fill(0.0);
        for (l, &xl) in xi.iter().enumerate() {
            if xl != 0.0 {
                let axl = xl.abs();
                let (vr, va) = (&s.rows[l * p..(l + 1) * p], &s.rows_abs[l * p..(l + 1) * p]);
                for k in 0..p {
                    prod[k] += xl * vr[k];
                    mag[k] += axl * va[k];
                }
            }
        }
        let mut row = 0.0;
        for k in 0..p {
            let e = if i == k { 1.0 - prod[k] } else { -prod[k] };
            row += e.abs() + g * up(mag[k], p);
        }
        alpha = alpha.max(up(row, p));
        x_norm = x_norm.max(xi.iter().map(|x| x.abs()).sum::<f64>());
    }
    let x_norm = up(x_norm, p);
    if alpha.is_nan() || alpha >= 1.0 {
        return None;
    }
    // 1 - alpha rounded down, the quotient up.
    let denominator = (1.0 - alpha) * (1.0 - gamma(2));
    Some(up(x_norm / denominator, 1))
}

/// For p vectors in R^p (`n == dims`): a `y` with `V^T y = -1`, so that `y . v_j = -1` for
/// every j, from a fresh LU factorisation; `None` where the factorisation breaks down.
pub fn equal_level_direction(vectors: &[f64], dims: usize, s: &mut CertScratch) -> Option<Vec<f64>> {
    let p = dims;
    s.prepare(p);
    // Row j of V^T y = -1 is v_j . y = -1: the matrix is the vectors' rows as they are.
    s.lu[..p * p].copy_from_slice(&vectors[..p * p]);
    if !lu_factor(&mut s.lu[..p * p], &mut s.perm[..p], p) {
        return None;
    }
    let mut y = vec![-1.0; p];
    lu_solve(&s.lu[..p * p], &s.perm[..p], p, &mut y, &mut s.column[..p]);
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_simplex_around_zero_is_proven_interior_and_a_shifted_one_is_not() {
        // v_1 = (1, 0), v_2 = (-1, 1), v_3 = (-1, -1): 0 = 2 v_1 + v_2 + v_3 (all positive).
        let v = [1.0, 0.0, -1.0, 1.0, -1.0, -1.0];
        let mut s = CertScratch::default();
        assert!(proves_interior(&v, 2, 3, &[0.5, 0.25, 0.25], &[0, 1], &mut s));
        // Weights that leave a residual larger than the smallest basic weight: not proven.
        assert!(!proves_interior(&v, 2, 3, &[0.5, 0.25, 1e-3], &[1, 2], &mut s));
        // A zero weight is never a proof.
        assert!(!proves_interior(&v, 2, 3, &[0.5, 0.0, 0.25], &[0, 1], &mut s));
        // A singular basis (v_1 twice) cannot carry the correction.
        let twice = [1.0, 0.0, 1.0, 0.0, -1.0, 1.0, -1.0, -1.0];
        assert!(!proves_interior(&twice, 2, 4, &[0.5, 0.5, 0.5, 0.5], &[0, 1], &mut s));
    }

    #[test]
    fn separation_needs_every_dot_product_below_zero() {
        let v = [1.0, 1.0, 1.0, -0.5];
        assert!(separates(&v, 2, 2, &[-1.0, 0.0]));
        assert!(!separates(&v, 2, 2, &[0.0, -1.0]));
        // An exact zero (a boundary set) is not a strict separation.
        assert!(!separates(&[1.0, 0.0, 0.0, 1.0], 2, 2, &[-1.0, 0.0]));
    }

    #[test]
    fn equal_level_direction_solves_the_system() {
        let v = [2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 4.0];
        let mut s = CertScratch::default();
        let y = equal_level_direction(&v, 3, &mut s).unwrap();
        for j in 0..3 {
            let dot: f64 = (0..3).map(|i| v[j * 3 + i] * y[i]).sum();
            assert!((dot + 1.0).abs() < 1e-14, "{dot}");
        }
        assert!(separates(&v, 3, 3, &y));
        assert!(equal_level_direction(&[1.0, 2.0, 2.0, 4.0], 2, &mut s).is_none());
    }
}

#[cfg(test)]
mod bound_tests {
    use super::*;

    /// Both inverse-norm bounds hold against the exact inverse of a small matrix, and the
    /// O(p^2) one is the looser.
    #[test]
    fn both_inverse_norm_bounds_bound_the_inverse() {
        // V_B = [[2, 1], [1, 3]] (column-major the same, symmetric): inverse [[3, -1], [-1, 2]] / 5.
        let mut s = CertScratch::default();
        s.prepare(2);
        s.basis[..4].copy_from_slice(&[2.0, 1.0, 1.0, 3.0]);
        assert!(factor_basis(2, &mut s));
        let exact = 4.0 / 5.0;
        let cheap = factor_inverse_norm_bound(2, &mut s).unwrap();
        let full = inverse_norm_bound(2, &mut s).unwrap();
        assert!(cheap >= exact && full >= exact, "{cheap} {full}");
        assert!(full < exact * 1.000001, "{full}");
        // A nearly singular matrix: the bounds grow with the inverse.
        s.basis[..4].copy_from_slice(&[1.0, 1.0, 1.0, 1.0 + 1e-9]);
        assert!(factor_basis(2, &mut s));
        let full = inverse_norm_bound(2, &mut s).unwrap();
        assert!(full > 1e9, "{full}");
    }
}

#[cfg(test)]
mod balanced_tests {
    use super::*;

    /// Balanced weights of a set (the projection's own path).
    fn weights(v: &[f64], dims: usize, n: usize) -> Option<Vec<f64>> {
        let mut unit = vec![0.0; n * dims];
        crate::kernels::cpu::interior_nd::normalise(v, dims, &mut unit);
        let mut s = super::super::projection::ProjectionScratch::default();
        super::super::projection::balanced_weights(&unit, dims, n, &mut s).map(|_| s.weights[..n].to_vec())
    }

    #[test]
    fn balanced_weights_prove_a_wide_hull_and_nothing_else() {
        let mut s = BalancedScratch::default();
        let (mut proven, mut tried) = (0, 0);
        for k in 0..40 {
            let (dims, n) = (5 + k % 20, 4 * (5 + k % 20));
            let mut v = vec![0.0; n * dims];
            crate::physics::sampling::gaussian_vectors(11, dims, n, k as u64, &mut v);
            let Some(w) = weights(&v, dims, n) else { continue };
            tried += 1;
            proven += proves_interior_balanced(&v, dims, n, &w, &mut s) as usize;
            // The same weights on the set pushed into a half-space: 0 is outside, the
            // residual stays, nothing is proven.
            let mut shifted = v.clone();
            for x in shifted.chunks_exact_mut(dims) {
                x[0] = x[0].abs() + 0.1;
            }
            assert!(!proves_interior_balanced(&shifted, dims, n, &w, &mut s), "sample {k}");
            // Weights grossly off (a residual far above any correction): not proven.
            let mut off = w.clone();
            off[0] += 10.0;
            assert!(!proves_interior_balanced(&v, dims, n, &off, &mut s), "sample {k}");
        }
        assert!(tried >= 20 && proven == tried, "{proven} of {tried}");
    }

    #[test]
    fn a_set_in_a_subspace_is_not_proven_however_balanced() {
        // +-e1, +-e2 in R^3, and combinations in the same plane: V w = 0 exactly with w > 0,
        // but the vectors span only a plane (M singular).
        let mut v = Vec::new();
        for (a, b) in [
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (0.6, 0.8),
            (-0.6, -0.8),
        ] {
            v.extend_from_slice(&[a, b, 0.0]);
        }
        let w = vec![1.0 / 6.0; 6];
        assert!(!proves_interior_balanced(&v, 3, 6, &w, &mut BalancedScratch::default()));
        // The same set lifted into R^2: proven.
        let flat: Vec<f64> = v.chunks_exact(3).flat_map(|x| [x[0], x[1]]).collect();
        assert!(proves_interior_balanced(
            &flat,
            2,
            6,
            &w,
            &mut BalancedScratch::default()
        ));
    }

    #[test]
    fn the_check_refuses_unit_vectors_that_are_not_the_inputs() {
        let (dims, n) = (6, 30);
        let mut v = vec![0.0; n * dims];
        crate::physics::sampling::gaussian_vectors(12, dims, n, 0, &mut v);
        let w = weights(&v, dims, n).unwrap();
        let mut unit = vec![0.0; n * dims];
        crate::kernels::cpu::interior_nd::normalise(&v, dims, &mut unit);
        let m = dims + 1;
        let mut gram = vec![0.0; m * m];
        super::super::cholesky::gram(&unit, dims, n, &mut gram);
        let mut s = BalancedScratch::default();
        assert!(interior_from_gram(&v, &unit, &gram, m, dims, n, &w, &mut s));
        // One unit vector off by an ulp in one entry: refused, whatever the Gram matrix says.
        let mut bent = unit.clone();
        bent[7] = f64::from_bits(bent[7].to_bits() + 1);
        assert!(!interior_from_gram(&v, &bent, &gram, m, dims, n, &w, &mut s));
    }
}
