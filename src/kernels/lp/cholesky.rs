//! The Gram matrix of a set of unit vectors with a row of ones, `G = A A^T` for `A = [U; 1^T]`,
//! and its Cholesky factor and solve: the balanced-weights projection's normal equations and
//! the basis-free certificate's bound on the smallest eigenvalue (Higham, Theorem 10.3).

use crate::kernels::simd::dot4;

/// A Cholesky pivot below this share of its diagonal entry counts as zero.
const PIVOT_SHARE: f64 = 1e-12;

crate::kernels::simd::wide! {
    /// The lower triangle of `G = A A^T`, `A = [U; 1^T]` (row-major `m x m`, `m = dims + 1`).
    pub fn gram => gram_portable(unit: &[f64], dims: usize, n: usize, g: &mut [f64]) -> ()
}

/// Vectors per pass over the triangle (a chunk of them stays in L1 while every 4 x 4 block of
/// G takes its sums over it).
const CHUNK: usize = 64;

/// The triangle in 4 x 4 blocks, each summed in registers over a chunk of vectors (then added
/// to G): every entry is still a sum over j in order, so one `gamma(N)` bounds its error.
#[inline(always)]
fn gram_portable(unit: &[f64], dims: usize, n: usize, g: &mut [f64]) {
    let m = dims + 1;
    let g = &mut g[..m * m];
    g.fill(0.0);
    for chunk in unit[..n * dims].chunks(CHUNK * dims) {
        for i0 in (0..dims).step_by(4) {
            let bi = 4.min(dims - i0);
            for k0 in (0..=i0).step_by(4) {
                let bk = 4.min(dims - k0);
                let mut acc = [[0.0f64; 4]; 4];
                for a in 0..bi {
                    acc[a][..bk].copy_from_slice(&g[(i0 + a) * m + k0..(i0 + a) * m + k0 + bk]);
                }
                if bi == 4 && bk == 4 {
                    for u in chunk.chunks_exact(dims) {
                        let b: [f64; 4] = u[k0..k0 + 4].try_into().unwrap_or([0.0; 4]);
                        let f: [f64; 4] = u[i0..i0 + 4].try_into().unwrap_or([0.0; 4]);
                        for a in 0..4 {
                            for l in 0..4 {
                                acc[a][l] += f[a] * b[l];
                            }
                        }
                    }
                } else {
                    for u in chunk.chunks_exact(dims) {
                        for a in 0..bi {
                            for l in 0..bk {
                                acc[a][l] += u[i0 + a] * u[k0 + l];
                            }
                        }
                    }
                }
                // (Entries above the diagonal of a diagonal block land in the unused upper
                // triangle.)
                for a in 0..bi {
                    g[(i0 + a) * m + k0..(i0 + a) * m + k0 + bk].copy_from_slice(&acc[a][..bk]);
                }
            }
        }
        for u in chunk.chunks_exact(dims) {
            for (x, &y) in g[dims * m..dims * m + dims].iter_mut().zip(u) {
                *x += y;
            }
        }
    }
    g[dims * m + dims] = n as f64;
}

/// In-place Cholesky factor `G = L L^T` of the lower triangle; false where a pivot is not
/// clearly positive. The inner products in four independent sums (vectorisable, and no chain
/// of dependent adds): any order keeps Higham's bound (Theorem 10.3), which the certificate
/// uses.
#[inline(always)]
pub fn cholesky(g: &mut [f64], m: usize) -> bool {
    for k in 0..m {
        let diagonal = g[k * m + k];
        let row_k = &g[k * m..k * m + k];
        let d = diagonal - dot4(row_k, row_k);
        if !(d > PIVOT_SHARE * diagonal) {
            return false;
        }
        let d = d.sqrt();
        g[k * m + k] = d;
        for i in k + 1..m {
            let (head, tail) = g.split_at_mut(i * m);
            let dot = dot4(&tail[..k], &head[k * m..k * m + k]);
            tail[k] = (tail[k] - dot) / d;
        }
    }
    true
}

/// `z <- G^-1 z` from the factor of [`cholesky`].
#[inline(always)]
pub fn cholesky_solve(l: &[f64], m: usize, z: &mut [f64]) {
    for i in 0..m {
        let dot = dot4(&l[i * m..i * m + i], &z[..i]);
        z[i] = (z[i] - dot) / l[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = z[i];
        for k in i + 1..m {
            s -= l[k * m + i] * z[k];
        }
        z[i] = s / l[i * m + i];
    }
}
