//! Sample points of the sampled sweeps and the Gaussian vectors of `gridmap wendel`.
//!
//! Every sample has its own random stream, a function of (seed, what, index) only, so the
//! numbers of a run do not depend on the thread count, the backend or how a sweep is cut
//! into shards.

use crate::physics::grid::{Grid, exact_sine};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

crate::choice! {
    /// Where the sample points of a sweep lie.
    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Positions ("sampling of positions") {
        Grid = "grid": "Uniform over the points of the p-dimensional grid (the paper's figure).",
        Continuous = "continuous": "Positions X_i uniform in ]0, H[ (x_i = X_i/H in ]0, 1[) per coordinate: off the grid's degenerate hyperplanes.",
    }
}

/// Tags that keep the streams of different uses apart.
pub(crate) mod stream_tag {
    pub const GRID_SAMPLE: u64 = 1;
    pub const CONTINUOUS_SAMPLE: u64 = 2;
    pub const GAUSSIAN: u64 = 3;
    pub const RADII: u64 = 4;
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The random stream of one sample.
pub fn stream(seed: u64, tag: u64, dims: u64, index: u64) -> StdRng {
    StdRng::seed_from_u64(mix(mix(mix(seed) ^ tag) ^ dims.rotate_left(32)) ^ index)
}

/// Grid indices `k_i` in `1..=points` of sample `index` of a p-particle sweep.
pub fn grid_point(seed: u64, dims: usize, index: u64, points: u64, k: &mut [u64]) {
    let mut rng = stream(seed, stream_tag::GRID_SAMPLE, dims as u64, index);
    for ki in k.iter_mut().take(dims) {
        *ki = rng.random_range(1..=points);
    }
}

/// Scaled positions `x_i` in ]0, 1[ of sample `index` (continuous positions).
pub fn continuous_point(seed: u64, dims: usize, index: u64, x: &mut [f64]) {
    let mut rng = stream(seed, stream_tag::CONTINUOUS_SAMPLE, dims as u64, index);
    for xi in x.iter_mut().take(dims) {
        let mut v: f64 = rng.random();
        while v == 0.0 {
            v = rng.random();
        }
        *xi = v;
    }
}

/// Mode vectors `g_u(x)` for modes `1..=n` at grid point `k`, rows of `dims` (the layout of
/// `kernels::cpu::interior_nd`), evaluated exactly through the residues `u k s mod M`.
pub fn grid_vectors(grid: &Grid, k: &[u64], n: usize, out: &mut [f64]) {
    let dims = k.len();
    for u in 1..=n {
        for (i, &ki) in k.iter().enumerate() {
            out[(u - 1) * dims + i] = exact_sine(grid.residue(u as u32, ki), grid.period);
        }
    }
}

/// Modes between two direct evaluations of the sines in [`continuous_vectors`].
pub const SINE_RESYNC: usize = 32;

/// A bound on `|continuous_vectors(x)[u] - sin(2 pi u x)|` for mode `u`, in units of the
/// unit roundoff 2^-53 (module-level derivation in [`continuous_vectors`]).
pub fn sine_error_bound(u: usize) -> f64 {
    let tau = std::f64::consts::TAU;
    (tau * (u as f64 + 1.0) + 1.0 + SINE_RESYNC as f64 * (8.0 + tau)) * (f64::EPSILON / 2.0)
}

/// Mode vectors `sin(2 pi u x_i)` for modes `1..=n` at continuous positions `x` (rows of
/// `dims`).
///
/// Every [`SINE_RESYNC`]-th mode is evaluated directly, `sin(2 pi fract(u x))` (the phase
/// reduced to one period, accurate for large u; error at most `(2 pi (u + 1) + 1) u_r` with
/// u_r = 2^-53, from rounding u x, the product with 2 pi and the sine); the modes between
/// follow by the rotation `(s, c) <- (s c_1 + c s_1, c c_1 - s s_1)` with `(s_1, c_1)` the
/// sine and cosine of `2 pi x`. A rotation step adds at most about `4 u_r` to the error and
/// rotates by an angle off by at most `(2 pi + 1) u_r`, so [`SINE_RESYNC`] steps add at most
/// `SINE_RESYNC (8 + 2 pi) u_r`: [`sine_error_bound`] (checked against the sine in a test).
pub fn continuous_vectors(x: &[f64], n: usize, out: &mut [f64]) {
    let dims = x.len();
    let tau = std::f64::consts::TAU;
    let mut state = vec![0.0; 4 * dims];
    let (step, rest) = state.split_at_mut(2 * dims);
    for (i, &xi) in x.iter().enumerate() {
        let (s1, c1) = (tau * xi.fract()).sin_cos();
        step[2 * i] = s1;
        step[2 * i + 1] = c1;
    }
    for u in 1..=n {
        let row = &mut out[(u - 1) * dims..u * dims];
        if (u - 1) % SINE_RESYNC == 0 {
            for (i, &xi) in x.iter().enumerate() {
                // The phase reduced to one period first: accurate for large u.
                let (s, c) = (tau * (u as f64 * xi).fract()).sin_cos();
                rest[2 * i] = s;
                rest[2 * i + 1] = c;
                row[i] = s;
            }
        } else {
            for i in 0..dims {
                let (s, c) = (rest[2 * i], rest[2 * i + 1]);
                let (s1, c1) = (step[2 * i], step[2 * i + 1]);
                let next = s * c1 + c * s1;
                rest[2 * i + 1] = c * c1 - s * s1;
                rest[2 * i] = next;
                row[i] = next;
            }
        }
    }
}

/// `n` i.i.d. standard Gaussian vectors in R^dims of sample `index`, rows of `dims`.
pub fn gaussian_vectors(seed: u64, dims: usize, n: usize, index: u64, out: &mut [f64]) {
    let mut rng = stream(seed, stream_tag::GAUSSIAN, dims as u64, index);
    for v in out.iter_mut().take(n * dims) {
        *v = rng.sample(StandardNormal);
    }
}

/// Radii of a sweep's particles, micrometres: 1 and 2, each further one uniform in [1, 2]
/// from the seed (the paper's section IV.C).
pub fn sweep_radii_um(seed: u64, particles: usize) -> Vec<f64> {
    let mut rng = stream(seed, stream_tag::RADII, 0, 0);
    (0..particles)
        .map(|i| match i {
            0 => 1.0,
            1 => 2.0,
            _ => rng.random_range(1.0..=2.0),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_seed_tag_dims_and_index_and_repeat() {
        let draw = |s, t, d, i| stream(s, t, d, i).random::<u64>();
        assert_eq!(draw(1, 1, 2, 3), draw(1, 1, 2, 3));
        let base = draw(1, 1, 2, 3);
        for other in [draw(2, 1, 2, 3), draw(1, 2, 2, 3), draw(1, 1, 3, 3), draw(1, 1, 2, 4)] {
            assert_ne!(base, other);
        }
    }

    #[test]
    fn grid_points_cover_the_range() {
        let mut k = [0u64; 3];
        let mut seen = [false; 10];
        for i in 0..500 {
            grid_point(7, 3, i, 9, &mut k);
            for &ki in &k {
                assert!((1..=9).contains(&ki));
                seen[ki as usize] = true;
            }
        }
        assert!(seen[1..].iter().all(|&s| s));
    }
}

#[cfg(test)]
mod sine_tests {
    use super::*;

    /// Positions `k / 2^12`: `u x` is exact for u < 2^40, so `sin(2 pi fract(u x))` is the
    /// sine to within `(2 pi + 1) 2^-53`, a reference for the recurrence.
    #[test]
    fn recurrence_sines_stay_within_their_bound() {
        let n = 1024;
        let mut worst: f64 = 0.0;
        for k in (1..4096u32).step_by(37) {
            let x = k as f64 / 4096.0;
            let mut out = vec![0.0; n];
            continuous_vectors(&[x], n, &mut out);
            for u in 1..=n {
                let exact = (std::f64::consts::TAU * (u as f64 * x).fract()).sin();
                let err = (out[u - 1] - exact).abs();
                let allowed = sine_error_bound(u) + 8.0 * f64::EPSILON;
                assert!(err <= allowed, "x = {x}, u = {u}: error {err:e} above {allowed:e}");
                worst = worst.max(err / (f64::EPSILON / 2.0));
            }
        }
        // The bound is not vacuous: the recurrence does drift by some ulps.
        assert!(
            worst > 0.0 && worst < sine_error_bound(n) / (f64::EPSILON / 2.0),
            "{worst}"
        );
    }

    #[test]
    fn recurrence_and_direct_rows_line_up_across_particles() {
        let x = [0.1234, 0.5, 0.987654321];
        let n = 100;
        let mut out = vec![0.0; n * 3];
        continuous_vectors(&x, n, &mut out);
        for u in 1..=n {
            for (i, &xi) in x.iter().enumerate() {
                let direct = (std::f64::consts::TAU * (u as f64 * xi).fract()).sin();
                assert!(
                    (out[(u - 1) * 3 + i] - direct).abs() <= 2.0 * sine_error_bound(u),
                    "u {u} i {i}"
                );
            }
        }
    }
}
