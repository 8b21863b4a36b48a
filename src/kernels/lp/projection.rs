//! Balanced weights: the cheap way to an `interior` verdict of the n-dimensional test where the
//! hull holds 0 with room to spare (CPU only; the kernels and their mirror run the LP).
//!
//! The test asks for weights `lambda > 0` with `U lambda = 0` and `sum lambda = 1` (U the unit
//! vectors as columns). Of all weights meeting the two equations, the ones closest to uniform
//! are one least-squares step away: with `A = [U; 1^T]` and `G = A A^T` (`(p + 1)^2`),
//! `lambda = 1/N + A^T G^-1 (b - A 1/N)`, `b = (0, ..., 0, 1)`. Where every weight of that
//! point is positive, 0 is interior, and the weights are the certificate's (checked on the
//! input vectors without a basis, by `certificate::interior_from_gram` on this Gram
//! matrix, or `proves_interior_balanced` afresh). Where some are not,
//! a few rounds clip the point into `lambda >= 1 / (10 N)` and project it back (alternating
//! projections, which reach the intersection where t* is at least that); and where that does
//! not do it, the caller solves the LP. The rounds cost `O(p N)` each, the Gram matrix
//! `O(p^2 N)` once, against some `p` simplex iterations of `O(p N)` each.
//!
//! Numerics: G squares the condition of A, so near-degenerate sets give inaccurate weights, or a
//! Cholesky pivot at zero (`None`): neither can make a wrong verdict, since only a verified
//! certificate is kept.

use super::cholesky::{cholesky, cholesky_solve, gram};
use crate::kernels::grow;
use crate::kernels::simd::dot4;

/// Rounds of clip-and-project after the first projection.
pub const ROUNDS: usize = 4;
/// Refinement steps on weights found positive.
pub const REFINE: usize = 2;
/// The clip level of a round, times `1 / N`.
const CLIP: f64 = 0.1;
/// After the first projection, more than this share of negative weights gives up at once
/// (the hull is tight or misses 0: the LP decides).
const HOPELESS_SHARE: f64 = 0.25;

/// Memory of [`balanced_weights`], grown to the largest problem seen.
#[derive(Clone, Debug, Default)]
pub struct ProjectionScratch {
    /// `G` (lower triangle, row-major `(p + 1)^2`), and its Cholesky factor.
    pub gram: Vec<f64>,
    factor: Vec<f64>,
    /// Residual, then correction (`p + 1`).
    z: Vec<f64>,
    /// The weights of the last projection (`N`).
    pub weights: Vec<f64>,
    /// The clipped point of a round (`N`).
    point: Vec<f64>,
    /// Rounds taken by the last call (0: the first projection did it).
    pub rounds: usize,
    /// `(dims, n)` of the vectors `gram` was last computed for (`None`: stale; the caller
    /// resets it when the vectors change).
    pub gram_of: Option<(usize, usize)>,
}

impl ProjectionScratch {
    /// `gram` for the first `n` unit vectors, computed unless it is current.
    pub fn ensure_gram(&mut self, unit: &[f64], dims: usize, n: usize) {
        if self.gram_of != Some((dims, n)) {
            let m = dims + 1;
            grow(&mut self.gram, m * m);
            gram(&unit[..n * dims], dims, n, &mut self.gram[..m * m]);
            self.gram_of = Some((dims, n));
        }
    }
}

crate::kernels::simd::wide! {
    /// Weights on the `n` unit vectors (`unit`: n rows of `dims`) with `U lambda = 0`,
    /// `sum lambda = 1` up to rounding, in `s.weights[..n]`; returns their smallest where it is
    /// positive, `None` where no round made them all positive (or G is numerically singular).
    pub fn balanced_weights => balanced_weights_body(
        unit: &[f64],
        dims: usize,
        n: usize,
        s: &mut ProjectionScratch,
    ) -> Option<f64>
}

#[inline(always)]
fn balanced_weights_body(unit: &[f64], dims: usize, n: usize, s: &mut ProjectionScratch) -> Option<f64> {
    let m = dims + 1;
    grow(&mut s.gram, m * m);
    grow(&mut s.factor, m * m);
    grow(&mut s.z, m);
    grow(&mut s.weights, n);
    grow(&mut s.point, n);
    s.rounds = 0;
    let unit = &unit[..n * dims];
    // Always afresh (the vectors are new); `gram_of` then lets the caller's certificate reuse it.
    s.gram_of = None;
    s.ensure_gram(unit, dims, n);
    s.factor[..m * m].copy_from_slice(&s.gram[..m * m]);
    if !cholesky(&mut s.factor[..m * m], m) {
        return None;
    }
    s.point[..n].fill(1.0 / n as f64);
    let clip = CLIP / n as f64;
    loop {
        project(unit, dims, n, s);
        let (mut low, mut negative) = (f64::INFINITY, 0usize);
        for &w in &s.weights[..n] {
            low = low.min(w);
            negative += (w <= 0.0) as usize;
        }
        if low > 0.0 {
            // Iterative refinement: G squares the condition of A, so the first solve leaves
            // a residual far above rounding; projecting the weights again removes most of it.
            for _ in 0..REFINE {
                s.point[..n].copy_from_slice(&s.weights[..n]);
                project(unit, dims, n, s);
            }
            let low = s.weights[..n].iter().fold(f64::INFINITY, |a, &w| a.min(w));
            return (low > 0.0).then_some(low);
        }
        if s.rounds == ROUNDS || (s.rounds == 0 && negative as f64 > HOPELESS_SHARE * n as f64) {
            return None;
        }
        s.rounds += 1;
        for (x, &w) in s.point[..n].iter_mut().zip(&s.weights[..n]) {
            *x = w.max(clip);
        }
    }
}

/// `weights = point + A^T G^-1 (b - A point)` (the projection onto the two equations).
#[inline(always)]
fn project(unit: &[f64], dims: usize, n: usize, s: &mut ProjectionScratch) {
    let m = dims + 1;
    let z = &mut s.z[..m];
    z.fill(0.0);
    let mut total = 0.0;
    for (u, &x) in unit.chunks_exact(dims).zip(&s.point[..n]) {
        for (zi, &ui) in z[..dims].iter_mut().zip(u) {
            *zi -= x * ui;
        }
        total += x;
    }
    z[dims] = 1.0 - total;
    cholesky_solve(&s.factor[..m * m], m, z);
    let (zu, z1) = (&z[..dims], z[dims]);
    for ((w, u), &x) in s.weights[..n]
        .iter_mut()
        .zip(unit.chunks_exact(dims))
        .zip(&s.point[..n])
    {
        *w = x + z1 + dot4(u, zu);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn unit_set(dims: usize, n: usize, k: u64) -> Vec<f64> {
        let mut v = vec![0.0; n * dims];
        crate::physics::sampling::gaussian_vectors(21, dims, n, k, &mut v);
        let mut u = vec![0.0; n * dims];
        crate::kernels::cpu::interior_nd::normalise(&v, dims, &mut u);
        u
    }

    /// `[U; 1^T]` as nalgebra sees it.
    fn augmented(u: &[f64], dims: usize, n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(dims + 1, n, |r, c| if r < dims { u[c * dims + r] } else { 1.0 })
    }

    /// A unit set's Gram matrix by [`gram`] (row-major `m x m`), and nalgebra's `A A^T`.
    fn both_grams(dims: usize, n: usize, seed: u64) -> (Vec<f64>, DMatrix<f64>) {
        let u = unit_set(dims, n, seed);
        let m = dims + 1;
        let mut g = vec![0.0; m * m];
        gram(&u, dims, n, &mut g);
        let a = augmented(&u, dims, n);
        (g, &a * a.transpose())
    }

    #[test]
    fn the_blocked_gram_matrix_is_nalgebras_product() {
        // Sizes off the 4 x 4 blocks and past one chunk of vectors.
        for (dims, n) in [(1, 3), (3, 7), (5, 64), (7, 65), (13, 200), (60, 130)] {
            let m = dims + 1;
            let (g, want) = both_grams(dims, n, 1);
            for i in 0..m {
                for k in 0..=i {
                    let e = (g[i * m + k] - want[(i, k)]).abs();
                    assert!(e <= 1e-13 * n as f64, "p {dims} N {n} ({i}, {k}): {e}");
                }
            }
        }
    }

    #[test]
    fn cholesky_solves_as_nalgebra_does_and_refuses_a_singular_matrix() {
        let (dims, n) = (9, 40);
        let m = dims + 1;
        let (mut g, full) = both_grams(dims, n, 2);
        let rhs: Vec<f64> = (0..m).map(|i| (i as f64 * 0.7).sin()).collect();
        let want = full.clone().cholesky().unwrap().solve(&DVector::from_vec(rhs.clone()));
        assert!(cholesky(&mut g, m));
        let mut z = rhs;
        cholesky_solve(&g, m, &mut z);
        for i in 0..m {
            assert!((z[i] - want[i]).abs() < 1e-9 * (1.0 + want[i].abs()), "{i}");
        }
        // Two equal vectors in R^2 and nothing else: G is singular.
        let same = [1.0, 0.0, 1.0, 0.0];
        let mut g = vec![0.0; 9];
        gram(&same, 2, 2, &mut g);
        assert!(!cholesky(&mut g, 3));
    }

    #[test]
    fn the_first_projection_is_the_least_squares_solution_nearest_uniform() {
        let mut s = ProjectionScratch::default();
        let mut compared = 0;
        for k in 0..20 {
            let (dims, n) = (8, 40);
            let u = unit_set(dims, n, 100 + k);
            let got = balanced_weights(&u, dims, n, &mut s);
            let a = augmented(&u, dims, n);
            // lambda = 1/N + A^T (A A^T)^-1 (b - A 1/N), b = (0, .., 0, 1), through nalgebra's SVD.
            let start = DVector::from_element(n, 1.0 / n as f64);
            let mut b = DVector::zeros(dims + 1);
            b[dims] = 1.0;
            let step = a.clone().svd(true, true).solve(&(b - &a * &start), 1e-14).unwrap();
            let want = start + step;
            let low = want.min();
            match got {
                Some(w) if s.rounds == 0 => {
                    compared += 1;
                    assert!((w - low).abs() < 1e-12, "sample {k}");
                    for j in 0..n {
                        assert!((s.weights[j] - want[j]).abs() < 1e-12, "sample {k}, {j}");
                    }
                }
                // Later rounds start from a clipped point: positive weights meeting both
                // equations is all they promise.
                Some(_) => {
                    let w = DVector::from_column_slice(&s.weights[..n]);
                    let r = &a * &w;
                    assert!(r.rows(0, dims).norm() < 1e-12 && (r[dims] - 1.0).abs() < 1e-12);
                    assert!(w.min() > 0.0);
                }
                // Nothing found: then the least-squares point is not all positive either.
                None => assert!(low <= 0.0, "sample {k}: {low}"),
            }
        }
        assert!(compared >= 5, "{compared}");
    }
}
