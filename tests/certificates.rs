//! The certified verdicts of the n-dimensional CPU path (`kernels::lp::interior_nd_certified`):
//! constructed sets whose class is known exactly, near the boundary from both sides, must be
//! certified and right; the study's ill-conditioned band (p = 60, N = 61..63, continuous
//! positions) must come out `uncertain` where floating point cannot decide, and be counted so
//! in the sweep and wendel reports; a wrong certificate is refused (negative controls).

use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep, run_wendel_certified};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, Hull};
use gridmap::kernels::lp::interior_nd_certified::{Certainty, MarginMode, Workspace, classify};
use gridmap::kernels::lp::search::{SearchScratch, first_controllable};
use gridmap::physics::sampling::{Positions, continuous_point, continuous_vectors, gaussian_vectors};

/// A random orthogonal p x p matrix (Gram-Schmidt on Gaussian columns), row-major.
fn rotation(p: usize, seed: u64) -> Vec<f64> {
    let mut q = vec![0.0; p * p];
    gaussian_vectors(seed, p, p, 0, &mut q);
    for r in 0..p {
        for _ in 0..2 {
            for s in 0..r {
                let dot: f64 = (0..p).map(|i| q[r * p + i] * q[s * p + i]).sum();
                for i in 0..p {
                    q[r * p + i] -= dot * q[s * p + i];
                }
            }
        }
        let norm = (0..p).map(|i| q[r * p + i] * q[r * p + i]).sum::<f64>().sqrt();
        for i in 0..p {
            q[r * p + i] /= norm;
        }
    }
    q
}

/// `e_1 .. e_p` and `w = -(1, .., 1) + eta e_p`, rotated by `q`: `sum_j e_j + w = eta e_p`,
/// and 0 is interior exactly when eta < 1 (weights 1 on e_1..e_{p-1}, 1 - eta on e_p, 1 on
/// w), on the boundary at eta = 1 and outside beyond (every vector then has a nonnegative
/// p-th coordinate).
fn near_boundary_set(p: usize, eta: f64, q: &[f64]) -> Vec<f64> {
    let mut raw = vec![0.0; (p + 1) * p];
    for j in 0..p {
        raw[j * p + j] = 1.0;
    }
    for i in 0..p {
        raw[p * p + i] = -1.0;
    }
    raw[p * p + p - 1] += eta;
    let mut out = vec![0.0; (p + 1) * p];
    for j in 0..=p {
        for i in 0..p {
            out[j * p + i] = (0..p).map(|k| q[i * p + k] * raw[j * p + k]).sum();
        }
    }
    out
}

#[test]
fn near_boundary_sets_are_certified_on_both_sides() {
    let mut ws = Workspace::new();
    let mut checked = 0;
    for p in [2usize, 3, 5, 10, 30, 60] {
        let q = rotation(p, p as u64);
        for gap in [0.5, 1e-2, 1e-4, 1e-6] {
            for (eta, want) in [(1.0 - gap, Class::Interior), (1.0 + gap, Class::Outside)] {
                let v = near_boundary_set(p, eta, &q);
                for mode in [MarginMode::Verdict, MarginMode::Exact] {
                    let got = classify(&v, p, p + 1, mode, true, &mut ws);
                    assert_eq!(
                        (got.class, got.certainty),
                        (want, Certainty::Certified),
                        "p = {p}, eta = 1 {} {gap:e}, {mode:?}: {got:?}",
                        if eta < 1.0 { "-" } else { "+" }
                    );
                    checked += 1;
                }
            }
        }
        // On the boundary itself: a tolerance verdict, never a certified one.
        let got = classify(
            &near_boundary_set(p, 1.0, &q),
            p,
            p + 1,
            MarginMode::Verdict,
            true,
            &mut ws,
        );
        assert_ne!(got.certainty, Certainty::Certified, "p = {p} on the boundary: {got:?}");
    }
    assert_eq!(checked, 6 * 4 * 2 * 2);
}

#[test]
fn negative_control_a_certificate_for_the_wrong_side_does_not_verify() {
    // The evidence of an interior set checked against the outside set it was not made for.
    let (p, q) = (10usize, rotation(10, 3));
    let mut ws = Workspace::new();
    let inside = near_boundary_set(p, 1.0 - 1e-3, &q);
    let outside = near_boundary_set(p, 1.0 + 1e-3, &q);
    let v = classify(&inside, p, p + 1, MarginMode::Verdict, false, &mut ws);
    assert_eq!(v.class, Class::Interior);
    let evidence = ws.evidence.clone();
    let on_own = gridmap::kernels::lp::interior_nd_certified::verify(&inside, p, &evidence, &mut ws);
    let on_other = gridmap::kernels::lp::interior_nd_certified::verify(&outside, p, &evidence, &mut ws);
    assert_eq!((on_own, on_other), (Certainty::Certified, Certainty::Uncertain));
    // And an outside direction does not separate the inside set.
    let v = classify(&outside, p, p + 1, MarginMode::Verdict, false, &mut ws);
    assert_eq!(v.class, Class::Outside);
    let evidence = ws.evidence.clone();
    assert_eq!(
        gridmap::kernels::lp::interior_nd_certified::verify(&inside, p, &evidence, &mut ws),
        Certainty::Uncertain
    );
}

/// `m` continuous samples of p = 60 with `n` modes.
fn band(n: usize, m: usize) -> Vec<Vec<f64>> {
    let p = 60;
    let mut x = vec![0.0; p];
    (0..m as u64)
        .map(|s| {
            continuous_point(1, p, s, &mut x);
            let mut v = vec![0.0; n * p];
            continuous_vectors(&x, n, &mut v);
            v
        })
        .collect()
}

#[test]
fn the_ill_conditioned_band_is_uncertain_and_counted() {
    // p = 60, N = 61..63: [V^T; 1] has condition 1e10..1e17, and the floating-point verdicts
    // are noise. Some must come out uncertain; away from the band (N = 600) none.
    let mut ws = Workspace::new();
    let mut uncertain = 0;
    for n in 61..=63 {
        for v in band(n, 40) {
            let got = classify(&v, 60, n, MarginMode::Verdict, true, &mut ws);
            uncertain += (got.certainty == Certainty::Uncertain) as usize;
        }
    }
    assert!(uncertain > 0, "no uncertain verdict in the band");
    for v in band(600, 10) {
        let got = classify(&v, 60, 600, MarginMode::Verdict, true, &mut ws);
        assert_eq!((got.class, got.certainty), (Class::Interior, Certainty::Certified));
    }
    // The same samples through the sweep (direct, N = 61..63): counted per N.
    let spec = SweepSpec {
        particles: (60, 60),
        modes: (61, 63),
        samples: 40,
        seed: 1,
        positions: Positions::Continuous,
        hull: Hull::Strict,
        grid: gridmap::physics::grid::Grid::new(
            gridmap::physics::units::Length::from_um(5),
            gridmap::physics::units::Length::from_um(800),
            2,
        )
        .unwrap(),
    };
    let direct = run_sweep(&Backend::Cpu, &spec, (0, 40), Method::Direct, &|_| {}).unwrap();
    let counted: u64 = direct.iter().map(|c| c.uncertain.unwrap()).sum();
    assert_eq!(counted as usize, uncertain, "{direct:?}");
}

#[test]
fn certified_verdicts_never_contradict_the_threshold_search() {
    // Per sample over N = 61..72: the search's threshold and its uncertain span against the
    // checked verdict at every N. Outside the span the search decides every N (by
    // monotonicity from its two certified sides); no certified verdict may say otherwise, and
    // inside the span the search claims nothing.
    let (lo, hi) = (61u32, 72u32);
    let mut ws = Workspace::new();
    let mut keep = SearchScratch::default();
    let (mut spans, mut certified) = (0, 0);
    for v in band(hi as usize, 30) {
        let s = first_controllable(&v, 60, (lo, hi), Hull::Strict, true, &mut ws, &mut keep);
        spans += (s.uncertain.0 < s.uncertain.1) as usize;
        for n in lo..=hi {
            if (s.uncertain.0..s.uncertain.1).contains(&n) {
                continue;
            }
            let claimed = s.first.is_some_and(|f| n >= f);
            let got = classify(&v, 60, n as usize, MarginMode::Verdict, true, &mut ws);
            if got.certainty == Certainty::Certified {
                certified += 1;
                assert_eq!(got.class == Class::Interior, claimed, "N = {n}: {s:?} {got:?}");
            }
        }
    }
    assert!(certified > 100, "only {certified} certified verdicts");
    assert!(spans > 0, "no sample with an uncertain span");
}

#[test]
fn the_threshold_search_walks_past_uncertain_verdicts() {
    // Over N = 61..600: the top verdict is certified (N = 600 is far from the band), and the
    // threshold's span of uncertain N, where there is one, holds the threshold and ends on
    // decided verdicts on both sides.
    let mut ws = Workspace::new();
    let mut keep = SearchScratch::default();
    let mut empty = 0;
    for v in band(600, 12) {
        let s = first_controllable(&v, 60, (61, 600), Hull::Strict, true, &mut ws, &mut keep);
        let first = s.first.expect("p = 60, N = 600 continuous samples are interior");
        assert_eq!(s.top.certainty, Certainty::Certified, "{s:?}");
        let (from, to) = if s.uncertain.0 < s.uncertain.1 {
            assert!(s.uncertain.0 <= first && first <= s.uncertain.1, "{s:?}");
            s.uncertain
        } else {
            empty += 1;
            (first, first)
        };
        let above = classify(&v, 60, to as usize, MarginMode::Verdict, true, &mut ws);
        assert_eq!(
            (above.class, above.certainty),
            (Class::Interior, Certainty::Certified),
            "{s:?}"
        );
        if from > 61 {
            let below = classify(&v, 60, from as usize - 1, MarginMode::Verdict, true, &mut ws);
            assert!(below.class != Class::Interior && below.decided(), "{s:?} {below:?}");
        }
    }
    assert!(empty > 0, "every sample had an uncertain span");
}

#[test]
fn wendel_reports_count_uncertain_sets() {
    // Gaussian sets at p = 60, N = 61: ill-conditioned like the band; the count is reported.
    let w = run_wendel_certified(&Backend::Cpu, 60, 61, 60, 5, &|_| {}).unwrap();
    assert_eq!(w.classes.total(), 60);
    assert!(w.uncertain.is_some());
    // Well-conditioned sets: every verdict decided.
    let w = run_wendel_certified(&Backend::Cpu, 5, 12, 2000, 5, &|_| {}).unwrap();
    assert_eq!(w.uncertain, Some(0));
}
