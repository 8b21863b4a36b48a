//! The statistics of the sampled sweeps: Wilson score intervals (DESIGN.md section 3) and
//! Wendel's theorem, the exact probability that N symmetric random vectors positively span
//! R^p (DESIGN.md section 2), the independent oracle of the n-dimensional test.

/// z of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959963984540054;

/// The Wilson score interval of `successes` out of `trials` at normal quantile `z`, as
/// fractions in [0, 1].
pub fn wilson_interval(successes: u64, trials: u64, z: f64) -> (f64, f64) {
    if trials == 0 {
        return (0.0, 1.0);
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z2 = z * z;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    // Clamped to [0, 1] and to contain p against rounding at p = 0 and p = 1.
    ((centre - half).clamp(0.0, p), (centre + half).clamp(p, 1.0))
}

/// Wendel (1962): N i.i.d. vectors from a distribution symmetric about 0 (and in general
/// position almost surely) positively span R^p with probability
/// `1 - 2^-(N-1) sum_{k<p} C(N-1, k)`, i.e. `P(Bin(N-1, 1/2) >= p)`.
pub fn wendel_probability(dims: u32, n: u32) -> f64 {
    if n <= dims {
        return 0.0;
    }
    let m = n - 1;
    if m <= 120 {
        // Exactly, in integers: C(m, k) (m - k) <= C(120, 60) 60 < 2^128.
        let mut c: u128 = 1;
        let mut below: u128 = 0;
        for k in 0..dims.min(m + 1) {
            below += c;
            c = c * (m - k) as u128 / (k + 1) as u128;
        }
        let total: u128 = 1 << m;
        return (total - below) as f64 / total as f64;
    }
    // Binomial(m, 1/2) probabilities in log space (C(m, k) 2^-m underflows past m ~ 1074).
    let ln2 = std::f64::consts::LN_2;
    let mut log_term = -(m as f64) * ln2; // k = 0
    let mut below = 0.0; // P(X < dims)
    let mut above = 0.0; // P(X >= dims)
    for k in 0..=m {
        let t = log_term.exp();
        if k < dims {
            below += t;
        } else {
            above += t;
        }
        log_term += ((m - k) as f64).ln() - ((k + 1) as f64).ln();
    }
    // The smaller tail is the accurate one.
    if above < below { above } else { 1.0 - below }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wendel_matches_the_values_of_design_md() {
        assert_eq!(wendel_probability(10, 20), 0.5);
        assert_eq!(wendel_probability(2, 5), 11.0 / 16.0);
        // The exact branch and the log-space branch meet smoothly.
        let (a, b) = (wendel_probability(64, 128), wendel_probability(64, 129));
        assert!(a < b && (b - a) < 0.05, "{a} {b}");
        assert!((wendel_probability(65, 130) - 0.5).abs() < 1e-12);
        assert_eq!(wendel_probability(3, 3), 0.0);
        // One dimension: both signs among N, 1 - 2^-(N-1).
        assert!((wendel_probability(1, 4) - 7.0 / 8.0).abs() < 1e-15);
        // Large N stays finite and close to 1.
        let p = wendel_probability(60, 600);
        assert!(p > 0.999_999 && p <= 1.0, "{p}");
    }

    #[test]
    fn wilson_interval_known_values() {
        // 50 of 100 at 95 %: 0.4038 .. 0.5962.
        let (lo, hi) = wilson_interval(50, 100, Z_95);
        assert!(
            (lo - 0.403_831).abs() < 1e-5 && (hi - 0.596_169).abs() < 1e-5,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson_interval(0, 10, Z_95);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.277_5).abs() < 1e-3, "{hi}");
    }
}
