//! Tests of the certified n-dimensional test: against the mirror, against balanced weights,
//! the dual simplex against the dense tableau, and small cases by hand.

use super::*;

/// Both algorithms on the same samples (every verdict from an LP): every pair of certified
/// verdicts agrees.
fn compare(dims: usize, n: usize, samples: u64, gaussian: bool, flip: bool) -> (usize, usize, usize) {
    let (mut dense, mut dual) = (Workspace::new(), Workspace::new());
    dense.algorithm = Algorithm::Dense;
    dual.algorithm = Algorithm::Dual;
    dense.lp_only = true;
    dual.lp_only = true;
    compare_with(&mut dense, &mut dual, dims, n, samples, gaussian, flip)
}

/// `dense` and `dual` (any two configurations) on the same samples.
fn compare_with(
    dense: &mut Workspace,
    dual: &mut Workspace,
    dims: usize,
    n: usize,
    samples: u64,
    gaussian: bool,
    flip: bool,
) -> (usize, usize, usize) {
    let mut v = vec![0.0; n * dims];
    let mut x = vec![0.0; dims];
    let (mut both, mut differ, mut interior) = (0, 0, 0);
    for k in 0..samples {
        if gaussian {
            crate::physics::sampling::gaussian_vectors(3, dims, n, k, &mut v);
        } else {
            crate::physics::sampling::continuous_point(3, dims, k, &mut x);
            crate::physics::sampling::continuous_vectors(&x, n, &mut v);
        }
        let a = classify(&v, dims, n, MarginMode::Verdict, true, dense);
        if flip {
            // The negative control: the dual simplex sees the first vector reversed.
            for c in &mut v[..dims] {
                *c = -*c;
            }
        }
        let b = classify(&v, dims, n, MarginMode::Verdict, true, dual);
        if a.certainty == Certainty::Certified && b.certainty == Certainty::Certified {
            both += 1;
            differ += (a.class != b.class) as usize;
            interior += (a.class == Class::Interior) as usize;
        }
    }
    (both, differ, interior)
}

#[test]
fn balanced_weights_agree_with_the_lp_wherever_both_are_certified() {
    for (dims, n, samples, gaussian) in [
        (16, 48, 200, false),
        (20, 80, 200, true),
        (40, 60, 40, false),
        (40, 160, 40, true),
        (60, 240, 10, false),
    ] {
        assert!(tries_balance(dims, n));
        let (mut lp, mut first) = (Workspace::new(), Workspace::new());
        lp.lp_only = true;
        let (both, differ, interior) = compare_with(&mut lp, &mut first, dims, n, samples, gaussian, false);
        assert_eq!(differ, 0, "p = {dims}, N = {n}");
        assert!(
            both * 10 >= samples as usize * 9 && interior > 0,
            "p = {dims}, N = {n}: {both}"
        );
        // Balanced weights decided a good share (and the LP side never tried them).
        assert!(
            first.balanced * 5 >= samples as usize,
            "p = {dims}, N = {n}: {}",
            first.balanced
        );
        assert_eq!(lp.balanced + lp.balance_misses, 0);
    }
    // Negative control: the balanced side sees every vector pushed along the first axis
    // (the hull moves toward a half-space), and the comparison sees it.
    let (dims, n) = (16, 48);
    let (mut lp, mut first) = (Workspace::new(), Workspace::new());
    lp.lp_only = true;
    let mut v = vec![0.0; n * dims];
    let mut differ = 0;
    for k in 0..200 {
        fill(&mut v, dims, n, k, false);
        let a = classify(&v, dims, n, MarginMode::Verdict, true, &mut lp);
        v.chunks_exact_mut(dims).for_each(|x| x[0] += 0.3);
        let b = classify(&v, dims, n, MarginMode::Verdict, true, &mut first);
        differ += (a.class != b.class) as usize;
    }
    assert!(differ > 0 && first.balanced > 0, "{differ}");
    // Exact margins never come from balanced weights.
    let mut ws = Workspace::new();
    let mut v = vec![0.0; 48 * 16];
    fill(&mut v, 16, 48, 0, false);
    classify(&v, 16, 48, MarginMode::Exact, true, &mut ws);
    assert_eq!(ws.balanced + ws.balance_misses, 0);
}

fn fill(v: &mut [f64], dims: usize, n: usize, k: u64, gaussian: bool) {
    if gaussian {
        crate::physics::sampling::gaussian_vectors(3, dims, n, k, v);
    } else {
        let mut x = vec![0.0; dims];
        crate::physics::sampling::continuous_point(3, dims, k, &mut x);
        crate::physics::sampling::continuous_vectors(&x, n, v);
    }
}

#[test]
fn the_dual_simplex_agrees_with_the_dense_tableau_wherever_both_are_certified() {
    for (dims, n, samples, gaussian) in [
        (8, 12, 300, false),
        (8, 16, 300, true),
        (20, 40, 100, true),
        (20, 40, 100, false),
        (40, 80, 20, false),
        (60, 100, 6, false),
    ] {
        let (both, differ, interior) = compare(dims, n, samples, gaussian, false);
        assert_eq!(differ, 0, "p = {dims}, N = {n}");
        // Most verdicts are certified on both sides, and both classes occur.
        assert!(both * 10 >= samples as usize * 9, "p = {dims}, N = {n}: {both}");
        assert!(
            interior > 0 && interior < both,
            "p = {dims}, N = {n}: {interior} of {both}"
        );
    }
    // The comparison sees a difference: one vector reversed for the dual simplex only.
    let (_, differ, _) = compare(8, 12, 300, false, true);
    assert!(differ > 0);
}

fn verdict(vs: &[&[f64]], mode: MarginMode) -> Verdict {
    let dims = vs[0].len();
    let flat: Vec<f64> = vs.iter().flat_map(|v| v.iter().copied()).collect();
    classify(&flat, dims, vs.len(), mode, true, &mut Workspace::new())
}

#[test]
fn small_cases_by_hand_with_their_certificates() {
    let tri: [&[f64]; 3] = [&[1.0, 0.0], &[-0.5, 0.75f64.sqrt()], &[-0.5, -0.75f64.sqrt()]];
    let exact = verdict(&tri, MarginMode::Exact);
    assert_eq!((exact.class, exact.certainty), (Class::Interior, Certainty::Certified));
    assert!(
        (exact.margin - 1.0 / 3.0).abs() < 1e-12 && !exact.margin_is_bound,
        "{exact:?}"
    );
    let early = verdict(&tri, MarginMode::Verdict);
    assert_eq!((early.class, early.certainty), (Class::Interior, Certainty::Certified));
    assert!(
        early.margin > MARGIN_TOL && early.margin <= exact.margin + 1e-15,
        "{early:?}"
    );
    let boundary = verdict(&[&[1.0, 0.0], &[-1.0, 0.0], &[0.0, 1.0]], MarginMode::Verdict);
    assert_eq!(
        (boundary.class, boundary.certainty),
        (Class::Boundary, Certainty::Tolerance)
    );
    let cone = verdict(&[&[1.0, 0.0], &[1.0, 1.0], &[0.0, 1.0]], MarginMode::Verdict);
    assert_eq!((cone.class, cone.certainty), (Class::Outside, Certainty::Certified));
    let line = verdict(&[&[1.0, 2.0], &[-2.0, -4.0]], MarginMode::Verdict);
    assert_eq!(line.class, Class::Degenerate);
    let few = verdict(&[&[1.0, 0.0, 0.0], &[-1.0, 0.0, 0.0]], MarginMode::Verdict);
    assert_eq!((few.class, few.certainty), (Class::Degenerate, Certainty::Certified));
    let independent = verdict(
        &[&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[-1.0, -1.0, 1e-9]],
        MarginMode::Verdict,
    );
    assert_eq!(
        (independent.class, independent.certainty),
        (Class::Outside, Certainty::Certified)
    );
    let affine = verdict(&[&[1.0, 0.0], &[1.0, 1.0]], MarginMode::Verdict);
    assert_eq!((affine.class, affine.certainty), (Class::Outside, Certainty::Certified));
    // Infeasible LP (N > p, the affine hull misses 0): outside, with a phase-1 certificate.
    let r = 0.75f64.sqrt();
    let circle: [&[f64]; 4] = [&[r, 0.0, 0.5], &[0.0, r, 0.5], &[-r, 0.0, 0.5], &[0.0, -r, 0.5]];
    let far = verdict(&circle, MarginMode::Verdict);
    assert_eq!((far.class, far.margin), (Class::Outside, f64::NEG_INFINITY));
    assert_eq!(far.certainty, Certainty::Certified);
    let shifted = verdict(&[&[1.0, 0.1], &[1.0, 1.0], &[1.0, -1.0]], MarginMode::Verdict);
    assert_eq!(
        (shifted.class, shifted.certainty),
        (Class::Outside, Certainty::Certified)
    );
}
