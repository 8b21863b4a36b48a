//! The CPU path's batch over an `interior_nd` binding (`interior_nd`, the same bindings as the
//! mirror's dispatch), and the threshold search of the sampled sweep it runs per sample: the
//! smallest mode count N at which a sample's first N vectors hold 0 in their hull, by
//! bisection or galloping over N, every verdict on the way certified (or the sample counted
//! uncertain).

use super::interior_nd_certified::*;
use crate::kernels::class::{Class, Hull};
use crate::kernels::cpu::interior_nd::{InteriorNdParams, sample_vectors};
use rayon::prelude::*;

/// The result of a threshold search on one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Search {
    /// The verdict on all `hi` vectors.
    pub top: Verdict,
    /// The smallest N whose first N vectors count under the hull (floating-point verdicts).
    pub first: Option<u32>,
    /// The mode counts `uncertain.0..uncertain.1` whose verdict no certificate decides (empty
    /// where both sides of the threshold are decided; by monotonicity a decided verdict at N
    /// decides every N beyond it on its side).
    pub uncertain: (u32, u32),
}

/// Evidence kept across the probes of a search: the smallest controllable N probed and the
/// largest one not controllable.
#[derive(Clone, Debug, Default)]
pub struct SearchScratch {
    above: Evidence,
    below: Evidence,
    walk: Evidence,
}

/// The smallest N in `lo..=hi` whose first N vectors count under `hull`, by binary search
/// (the verdict is monotone in N), with the verdicts on either side of it certified when
/// `check`: where one is uncertain, the search walks on from it until a decided verdict.
pub fn first_controllable(
    vectors: &[f64],
    dims: usize,
    (lo, hi): (u32, u32),
    hull: Hull,
    check: bool,
    ws: &mut Workspace,
    keep: &mut SearchScratch,
) -> Search {
    let mut top = probe(vectors, dims, hi, ws);
    // No set of N <= p vectors has 0 in its hull with full rank (dimension bound).
    let lo = lo.max(dims as u32 + 1);
    if lo > hi || !hull.counts(top.class) {
        return no_threshold(vectors, dims, hi, top, check, ws);
    }
    keep.above.clone_from(&ws.evidence);
    keep.below.set(EvidenceKind::Exact, lo as usize - 1);
    let first = threshold(vectors, dims, (lo, hi), hull, ws, keep);
    if !check {
        return Search {
            top,
            first: Some(first),
            uncertain: (0, 0),
        };
    }
    let (certainty, uncertain) = certify_threshold(vectors, dims, (lo, hi), first, top.class, ws, keep);
    top.certainty = certainty;
    Search {
        top,
        first: Some(first),
        uncertain,
    }
}

/// The floating-point verdict on the first `n` vectors, its evidence left in `ws`.
fn probe(vectors: &[f64], dims: usize, n: u32, ws: &mut Workspace) -> Verdict {
    classify_unchecked(vectors, dims, n as usize, MarginMode::Verdict, ws)
}

/// The search's answer where no N in range counts (`top`, the verdict on all `hi` vectors,
/// does not, or the range is below the dimension bound): `top` certified when `check`.
fn no_threshold(vectors: &[f64], dims: usize, hi: u32, mut top: Verdict, check: bool, ws: &mut Workspace) -> Search {
    if check {
        top.certainty = verify_own(vectors, dims, ws);
    }
    Search::without_threshold(top, hi)
}

impl Search {
    /// No threshold: `top`, the verdict on all `n` vectors, is the answer, and the sample
    /// is uncertain at `n` where `top` is.
    fn without_threshold(top: Verdict, n: u32) -> Search {
        let uncertain = if top.certainty == Certainty::Uncertain {
            (n, n + 1)
        } else {
            (0, 0)
        };
        Search {
            top,
            first: None,
            uncertain,
        }
    }
}

/// The threshold in `lo..=hi` (the verdict at `hi` counts), by galloping when `ws.gallop`
/// and then bisection; `keep` holds the evidence of the last probes on either side of it.
fn threshold(
    vectors: &[f64],
    dims: usize,
    (lo, hi): (u32, u32),
    hull: Hull,
    ws: &mut Workspace,
    keep: &mut SearchScratch,
) -> u32 {
    let (mut a, mut b) = (lo, hi);
    if ws.gallop {
        // Galloping up from lo (steps 1, 2, 4, ...) brackets the threshold with probes at
        // small N, where the LPs are cheap and most thresholds lie; the bisection then runs
        // inside the bracket.
        let mut step = 1;
        while a < b {
            let probe_n = (a + step - 1).min(b - 1);
            if hull.counts(probe(vectors, dims, probe_n, ws).class) {
                b = probe_n;
                keep.above.clone_from(&ws.evidence);
                break;
            }
            a = probe_n + 1;
            keep.below.clone_from(&ws.evidence);
            step *= 2;
        }
    }
    while a < b {
        let mid = a + (b - a) / 2;
        if hull.counts(probe(vectors, dims, mid, ws).class) {
            b = mid;
            keep.above.clone_from(&ws.evidence);
        } else {
            a = mid + 1;
            keep.below.clone_from(&ws.evidence);
        }
    }
    b
}

/// Certifies the verdicts on either side of the threshold `first`, walking on from an
/// uncertain one until a decided verdict: the top verdict's certainty (`top_class` is its
/// class) and the mode counts no certificate decides.
fn certify_threshold(
    vectors: &[f64],
    dims: usize,
    (lo, hi): (u32, u32),
    first: u32,
    top_class: Class,
    ws: &mut Workspace,
    keep: &mut SearchScratch,
) -> (Certainty, (u32, u32)) {
    // The smallest N >= first with a decided verdict, and the largest N < first (the
    // dimension bound decides N < lo exactly).
    let mut upper = first;
    let evidence = &mut keep.walk;
    evidence.clone_from(&keep.above);
    let mut decided = recheck(vectors, dims, evidence, ws);
    while decided == Certainty::Uncertain && upper < hi {
        upper += 1;
        probe(vectors, dims, upper, ws);
        evidence.clone_from(&ws.evidence);
        decided = recheck(vectors, dims, evidence, ws);
    }
    if decided == Certainty::Uncertain {
        upper = hi + 1;
    }
    let mut lower = first - 1;
    evidence.clone_from(&keep.below);
    while lower >= lo && recheck(vectors, dims, evidence, ws) == Certainty::Uncertain {
        lower -= 1;
        if lower >= lo {
            probe(vectors, dims, lower, ws);
            evidence.clone_from(&ws.evidence);
        }
    }
    // A decided controllable verdict at upper <= hi decides the top one (monotone in N).
    let certainty = if upper > hi {
        Certainty::Uncertain
    } else if top_class == Class::Boundary {
        Certainty::Tolerance
    } else {
        decided
    };
    let uncertain = if upper == lower + 1 { (0, 0) } else { (lower + 1, upper) };
    (certainty, uncertain)
}

/// [`verify`], unless the classification that recorded `evidence` (on these vectors, within
/// one search) proved it already.
fn recheck(vectors: &[f64], dims: usize, evidence: &Evidence, ws: &mut Workspace) -> Certainty {
    if evidence.proven {
        Certainty::Certified
    } else {
        verify(vectors, dims, evidence, ws)
    }
}

/// `codes[2 s]` of a sample whose class (the low byte) is not certified.
pub const UNCERTAIN_FLAG: u32 = 1 << 8;

/// The dispatch of `kernels::cpu::interior_nd::interior_nd` (same bindings) on this path: every
/// sample of `params` in parallel, each verdict stopped as soon as it is decided, so that the
/// margin of an `interior` verdict is a lower bound on t*. With `spans` (two u32 per
/// sample) the verdicts are certified: a sample whose class is uncertain gets
/// [`UNCERTAIN_FLAG`] in its code, and `spans` the mode counts `[from, to)` no certificate
/// decides (empty: 0, 0).
pub fn interior_nd(
    params: &InteriorNdParams,
    vectors: &[f64],
    indices: &[u32],
    codes: &mut [u32],
    margins: &mut [f64],
    spans: Option<&mut [u32]>,
) {
    let dims = params.dims as usize;
    let n = params.n_hi as usize;
    let hull = if params.closed != 0 { Hull::Closed } else { Hull::Strict };
    let samples = params.samples as usize;
    let check = spans.is_some();
    let mut none = Vec::new();
    let spans = match spans {
        Some(s) => &mut s[..2 * samples],
        None => {
            none.resize(2 * samples, 0u32);
            &mut none[..]
        }
    };
    codes[..2 * samples]
        .par_chunks_mut(2)
        .zip(margins[..samples].par_iter_mut())
        .zip(spans.par_chunks_mut(2))
        .enumerate()
        .for_each_init(
            || (Workspace::new(), SearchScratch::default(), vec![0.0; n * dims]),
            |(ws, keep, set), (sample, ((code, margin), span))| {
                let own = sample_vectors(params, vectors, indices, sample, set);
                let search = if params.search != 0 {
                    first_controllable(own, dims, (params.n_lo, params.n_hi), hull, check, ws, keep)
                } else {
                    Search::without_threshold(classify(own, dims, n, MarginMode::Verdict, check, ws), n as u32)
                };
                let flag = if search.top.certainty == Certainty::Uncertain {
                    UNCERTAIN_FLAG
                } else {
                    0
                };
                code[0] = search.top.class as u32 | flag;
                code[1] = search.first.unwrap_or(0);
                *margin = search.top.margin;
                span[0] = search.uncertain.0;
                span[1] = search.uncertain.1;
            },
        );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn galloping_finds_the_bisection_threshold_where_every_verdict_is_certified() {
        let (dims, hi) = (10, 24u32);
        let mut v = vec![0.0; hi as usize * dims];
        let (mut bisect, mut gallop) = (Workspace::new(), Workspace::new());
        gallop.gallop = true;
        let (mut kb, mut kg) = (SearchScratch::default(), SearchScratch::default());
        let mut spread = std::collections::BTreeSet::new();
        for k in 0..300 {
            crate::physics::sampling::gaussian_vectors(5, dims, hi as usize, k, &mut v);
            let a = first_controllable(&v, dims, (2, hi), Hull::Strict, true, &mut bisect, &mut kb);
            let b = first_controllable(&v, dims, (2, hi), Hull::Strict, true, &mut gallop, &mut kg);
            assert_eq!((a.first, a.uncertain), (b.first, b.uncertain), "sample {k}");
            spread.insert(a.first);
        }
        // Thresholds spread over many N (and some samples have none), so both searches were
        // exercised over their whole range.
        assert!(spread.len() > 8 && spread.contains(&None), "{spread:?}");
    }
}
