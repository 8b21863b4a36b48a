//! The n-dimensional interior test as the CPU runs it (`kernels::lp::interior_nd_certified`, exact
//! margins, certificates checked) against independent checks: the clarabel LP + SVD oracle on
//! thousands of random and degenerate instances, the two-particle kernel on every cell of the
//! paper grid, and the exact degenerate hyperplanes of the grid. Each comparison has a
//! negative control. A certified verdict that disagrees with the oracle is a failure like any
//! other disagreement.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use common::grid;
use common::oracle::{OracleVerdict, lp_oracle, plain_sine};
use gridmap::kernels::class::Class;
use gridmap::kernels::cpu::interior2d::interior2d_cell_prefixes;
use gridmap::kernels::lp::interior_nd_certified::{Certainty, MarginMode, Verdict, Workspace};
use gridmap::physics::grid::{AxisTable, Grid};
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::{gaussian_vectors, grid_point, grid_vectors};
use gridmap::physics::units::Length;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// The CPU path's verdict with the exact margin and its certificate checked.
fn classify(vectors: &[f64], dims: usize, n: usize, ws: &mut Workspace) -> Verdict {
    gridmap::kernels::lp::interior_nd_certified::classify(vectors, dims, n, MarginMode::Exact, true, ws)
}

/// Margins of the simplex and the interior-point oracle agree to this (relative beyond 1).
const MARGIN_AGREE: f64 = 1e-6;

/// One instance: rows of `dims`.
struct Instance {
    dims: usize,
    vectors: Vec<f64>,
    /// What the oracle sees when it must not share the program's input: the grid instances'
    /// vectors from the plain f64 `sin(2 pi u k s / M)` (`common::oracle::plain_sine`)
    /// instead of the program's sine table.
    oracle_vectors: Option<Vec<f64>>,
    what: &'static str,
}

fn gaussian(rng: &mut StdRng, len: usize) -> Vec<f64> {
    let seed = rng.random::<u64>();
    let mut v = vec![0.0; len];
    gaussian_vectors(seed, 1, len, 0, &mut v);
    v
}

/// Random and deliberately degenerate instances, `per_kind` of each kind.
fn instances(per_kind: usize, seed: u64) -> Vec<Instance> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::new();
    for _ in 0..per_kind {
        let dims = rng.random_range(1..=7usize);
        let n = rng.random_range(1..=3 * dims + 4);
        // Gaussian vectors in general position.
        out.push(Instance {
            dims,
            vectors: gaussian(&mut rng, n * dims),
            oracle_vectors: None,
            what: "gaussian",
        });
        // Repeated vectors (and repeated with a positive scale).
        let mut v = gaussian(&mut rng, n * dims);
        for _ in 0..rng.random_range(1..=n) {
            let j = rng.random_range(0..n);
            let scale = rng.random_range(0.1..3.0);
            let row: Vec<f64> = v[j * dims..(j + 1) * dims].iter().map(|x| x * scale).collect();
            v.extend(row);
        }
        out.push(Instance {
            dims,
            vectors: v,
            oracle_vectors: None,
            what: "repeated",
        });
        // Zero vectors mixed in.
        let mut v = gaussian(&mut rng, n * dims);
        for _ in 0..rng.random_range(1..=3) {
            let at = rng.random_range(0..=v.len() / dims) * dims;
            v.splice(at..at, std::iter::repeat_n(0.0, dims));
        }
        out.push(Instance {
            dims,
            vectors: v,
            oracle_vectors: None,
            what: "zero",
        });
        // Rank-deficient: vectors in a random subspace of dimension < p.
        if dims >= 2 {
            let r = rng.random_range(1..dims);
            let basis = gaussian(&mut rng, r * dims);
            let coef = gaussian(&mut rng, n.max(dims + 1) * r);
            let v: Vec<f64> = (0..n.max(dims + 1))
                .flat_map(|j| {
                    let (basis, coef) = (&basis, &coef);
                    (0..dims).map(move |i| (0..r).map(|k| coef[j * r + k] * basis[k * dims + i]).sum::<f64>())
                })
                .collect();
            out.push(Instance {
                dims,
                vectors: v,
                oracle_vectors: None,
                what: "rank-deficient",
            });
        }
        // Boundary by construction: a positively spanning set of a hyperplane (the first
        // p-1 coordinates) plus vectors strictly on one side of it.
        if dims >= 2 {
            let k = rng.random_range(dims..=2 * dims + 2);
            let mut v = Vec::new();
            let mut sum = vec![0.0; dims - 1];
            for _ in 0..k - 1 {
                let w = gaussian(&mut rng, dims - 1);
                for (s, x) in sum.iter_mut().zip(&w) {
                    *s += x;
                }
                v.extend(w);
                v.push(0.0);
            }
            v.extend(sum.iter().map(|s| -s));
            v.push(0.0);
            for _ in 0..rng.random_range(1..=3) {
                let mut w = gaussian(&mut rng, dims);
                w[dims - 1] = w[dims - 1].abs() + 0.1;
                v.extend(w);
            }
            out.push(Instance {
                dims,
                vectors: v,
                oracle_vectors: None,
                what: "boundary",
            });
        }
    }
    out
}

/// Points on the grid's symmetry hyperplanes: mode vectors where x_i = 1/2, x_i = x_j or
/// x_i + x_j = 1 for some i, j (and some that are on none), modes 1..N.
fn hyperplane_instances(count: usize, seed: u64) -> Vec<Instance> {
    let g = Grid::new(Length::parse("5um").unwrap(), Length::parse("800um").unwrap(), 2).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..count)
        .map(|i| {
            let dims = rng.random_range(2..=6usize);
            let n = rng.random_range(dims..=3 * dims + 3);
            let mut k: Vec<u64> = (0..dims).map(|_| rng.random_range(1..=g.points)).collect();
            let (a, b) = (rng.random_range(0..dims), rng.random_range(0..dims));
            match i % 4 {
                0 => k[a] = g.period / 2,
                1 if a != b => k[a] = k[b],
                2 if a != b => k[a] = g.period - k[b],
                _ => {}
            }
            let mut v = vec![0.0; n * dims];
            grid_vectors(&g, &k, n, &mut v);
            let plain: Vec<f64> = (1..=n as u64)
                .flat_map(|u| k.iter().map(move |&ki| plain_sine(u, ki, g.step, g.period)))
                .collect();
            Instance {
                dims,
                vectors: v,
                oracle_vectors: Some(plain),
                what: "hyperplane",
            }
        })
        .collect()
}

/// Instances where the simplex and the oracle disagree on the class, or on the margin by
/// more than `MARGIN_AGREE`, with `perturb` applied to what the simplex sees.
fn disagreements(cases: &[Instance], perturb: impl Fn(&mut [f64], usize) + Sync) -> Vec<String> {
    cases
        .par_iter()
        .map_init(Workspace::new, |ws, case| {
            let n = case.vectors.len() / case.dims;
            let mut seen = case.vectors.clone();
            perturb(&mut seen, case.dims);
            let got = classify(&seen, case.dims, n, ws);
            assert!(!ws.capped, "pivot cap reached on {}", case.what);
            let want: OracleVerdict =
                lp_oracle(case.oracle_vectors.as_ref().unwrap_or(&case.vectors), case.dims, false);
            let margin_bad = match want.margin {
                Some(m) if got.class != Class::Degenerate => (got.margin - m).abs() > MARGIN_AGREE * m.abs().max(1.0),
                _ => false,
            };
            // Interior and outside verdicts carry a certificate that verifies here (none of
            // these instances is ill-conditioned); boundary and degenerate are tolerance classes.
            let certificate_bad = match got.class {
                Class::Interior | Class::Outside => got.certainty != Certainty::Certified,
                _ => got.certainty == Certainty::Uncertain,
            };
            (got.class != want.class || margin_bad || certificate_bad).then(|| {
                format!(
                    "{} p={} n={}: simplex {:?} {:.3e} {:?}, oracle {:?} {:?}",
                    case.what, case.dims, n, got.class, got.margin, got.certainty, want.class, want.margin
                )
            })
        })
        .flatten()
        .collect()
}

#[test]
fn simplex_agrees_with_the_lp_oracle_on_random_and_degenerate_instances() {
    let mut cases = instances(800, 11);
    cases.extend(hyperplane_instances(1000, 12));
    let mut kinds: Vec<&str> = cases.iter().map(|c| c.what).collect();
    kinds.sort_unstable();
    kinds.dedup();
    assert_eq!(
        kinds,
        [
            "boundary",
            "gaussian",
            "hyperplane",
            "rank-deficient",
            "repeated",
            "zero"
        ],
        "every kind of instance is generated"
    );
    // docs/many-particles.md: "4,700 random, repeated, zero-vector, rank-deficient,
    // boundary-by-construction and symmetry-hyperplane instances".
    assert_eq!((cases.len() + 50) / 100, 47, "{} instances", cases.len());
    let bad = disagreements(&cases, |_, _| {});
    assert!(
        bad.is_empty(),
        "{} of {} disagree, first: {:#?}",
        bad.len(),
        cases.len(),
        &bad[..bad.len().min(8)]
    );
    // The instances reach every class.
    let mut ws = Workspace::new();
    for class in Class::ALL {
        assert!(
            cases
                .iter()
                .any(|c| classify(&c.vectors, c.dims, c.vectors.len() / c.dims, &mut ws).class == class),
            "no {class:?} instance"
        );
    }
}

#[test]
fn negative_control_a_flipped_vector_disagrees() {
    let cases = instances(300, 13);
    // The simplex sees the first vector reversed.
    let bad = disagreements(&cases, |v, dims| v[..dims].iter_mut().for_each(|x| *x = -*x));
    assert!(bad.len() > 100, "only {} of {} disagree", bad.len(), cases.len());
}

/// Cells (N, k1, k2) where the n-D test and the two-particle kernel differ on the grid.
fn grid_disagreements(spacing: &str, max_n: u32, flip_mode: Option<usize>) -> Vec<(usize, u64, u64)> {
    let g = grid(spacing);
    let axis = AxisTable::new(&g, &ModeSet::first(max_n).unwrap());
    let n = max_n as usize;
    (1..=g.points)
        .into_par_iter()
        .flat_map_iter(|k1| {
            let axis = &axis;
            let mut ws = Workspace::new();
            (1..=g.points).flat_map(move |k2| {
                let (a, b) = (axis.row(k1), axis.row(k2));
                let mut kernel2d = vec![Class::Degenerate; n];
                interior2d_cell_prefixes(a, b, &mut kernel2d);
                let mut v: Vec<f64> = a.iter().zip(b).flat_map(|(&x, &y)| [x, y]).collect();
                if let Some(j) = flip_mode {
                    v[2 * j] = -v[2 * j];
                }
                (1..=n)
                    .filter(|&j| classify(&v, 2, j, &mut ws).class != kernel2d[j - 1])
                    .map(|j| (j, k1, k2))
                    .collect::<Vec<_>>()
            })
        })
        .collect()
}

#[test]
fn agrees_with_the_two_particle_kernel_on_every_cell_for_n_1_to_20() {
    let bad = grid_disagreements("5um", 20, None);
    assert!(
        bad.is_empty(),
        "{} disagreements, first {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
    let bad = grid_disagreements("7um", 12, None);
    assert!(
        bad.is_empty(),
        "7um: {} disagreements, first {:?}",
        bad.len(),
        &bad[..bad.len().min(10)]
    );
}

#[test]
fn negative_control_two_particle_comparison_can_fail() {
    assert!(grid_disagreements("16um", 8, Some(2)).len() > 50);
}

/// Whether grid point `k` lies on a degenerate hyperplane: some x_i = 1/2, x_i = x_j or
/// x_i + x_j = 1 (exact integer tests).
fn on_degenerate_hyperplane(g: &Grid, k: &[u64]) -> bool {
    let m = g.period;
    let x: Vec<u64> = k.iter().map(|&ki| ki * g.step).collect();
    x.iter()
        .enumerate()
        .any(|(i, &a)| 2 * a == m || x[..i].iter().any(|&b| a == b || a + b == m))
}

/// Samples (p = 2..10, 1500 each, N = 2p) where `degenerate` and the exact-integer hyperplane
/// test differ, and how many samples lie on a hyperplane. With `shift`, the classifier sees
/// the first particle one grid point further on (a negative control).
fn hyperplane_mismatches(shift: bool) -> (Vec<(usize, Vec<u64>, bool)>, usize) {
    let g = Grid::new(Length::parse("5um").unwrap(), Length::parse("800um").unwrap(), 2).unwrap();
    let mut wrong = Vec::new();
    let mut on = 0;
    let mut ws = Workspace::new();
    for p in 2..=10usize {
        let n = 2 * p;
        let mut k = vec![0u64; p];
        let mut v = vec![0.0; n * p];
        for index in 0..1500 {
            grid_point(99, p, index, g.points, &mut k);
            let mut seen = k.clone();
            if shift {
                seen[0] = seen[0] % g.points + 1;
            }
            grid_vectors(&g, &seen, n, &mut v);
            let degenerate = classify(&v, p, n, &mut ws).class == Class::Degenerate;
            let want = on_degenerate_hyperplane(&g, &k);
            on += want as usize;
            if degenerate != want {
                wrong.push((p, k.clone(), degenerate));
            }
        }
    }
    (wrong, on)
}

#[test]
fn degenerate_exactly_on_the_grids_hyperplanes() {
    // With N >= p modes, the sines are Chebyshev polynomials in cos(2 pi x_i) times
    // sin(2 pi x_i): full rank iff the cosines differ and no sine is 0. So on the 5 um grid
    // `degenerate` must be exactly the points on the hyperplanes, at every p.
    let (wrong, on) = hyperplane_mismatches(false);
    assert!(on > 1000, "only {on} samples on hyperplanes");
    assert!(
        wrong.is_empty(),
        "{} wrong, first {:?}",
        wrong.len(),
        &wrong[..wrong.len().min(5)]
    );
}

#[test]
fn negative_control_a_shifted_particle_breaks_the_hyperplane_check() {
    let (wrong, _) = hyperplane_mismatches(true);
    assert!(wrong.len() > 300, "only {} mismatches", wrong.len());
}

/// Verdict-mode classifications on sizes where balanced weights are tried first
/// (`interior_nd_certified::tries_balance`): (those decided by balanced weights, the
/// disagreements with the oracle). The oracle sees `oracle_shift` added to every vector's first
/// coordinate (0: the same sets).
fn balanced_against_oracle(oracle_shift: f64) -> (usize, Vec<String>) {
    let sizes = [
        (16usize, 48usize, 30u64, false),
        (20, 80, 30, true),
        (40, 60, 6, false),
        (60, 240, 4, false),
    ];
    let mut decided = 0;
    let mut bad = Vec::new();
    for (dims, n, samples, gaussian) in sizes {
        assert!(gridmap::kernels::lp::interior_nd_certified::tries_balance(dims, n));
        let mut ws = Workspace::new();
        let mut v = vec![0.0; n * dims];
        let mut x = vec![0.0; dims];
        for k in 0..samples {
            if gaussian {
                gaussian_vectors(31, dims, n, k, &mut v);
            } else {
                gridmap::physics::sampling::continuous_point(31, dims, k, &mut x);
                gridmap::physics::sampling::continuous_vectors(&x, n, &mut v);
            }
            let before = ws.balanced;
            let got =
                gridmap::kernels::lp::interior_nd_certified::classify(&v, dims, n, MarginMode::Verdict, true, &mut ws);
            if ws.balanced == before {
                continue;
            }
            decided += 1;
            let mut seen = v.clone();
            seen.chunks_exact_mut(dims).for_each(|c| c[0] += oracle_shift);
            let want = lp_oracle(&seen, dims, false);
            // Balanced weights decide interior only, certified, with a margin that bounds t*
            // from below.
            let margin_bad = want
                .margin
                .is_none_or(|m| got.margin > m * (1.0 + MARGIN_AGREE) + 1e-12);
            if got.class != want.class || got.certainty != Certainty::Certified || !got.margin_is_bound || margin_bad {
                bad.push(format!(
                    "p={dims} n={n} sample {k}: {:?} {:.3e} {:?}, oracle {:?} {:?}",
                    got.class, got.margin, got.certainty, want.class, want.margin
                ));
            }
        }
    }
    (decided, bad)
}

#[test]
fn balanced_weights_agree_with_the_lp_oracle() {
    let (decided, bad) = balanced_against_oracle(0.0);
    assert!(decided >= 40, "{decided} decided by balanced weights");
    assert!(
        bad.is_empty(),
        "{} of {decided} disagree: {:#?}",
        bad.len(),
        &bad[..bad.len().min(8)]
    );
}

#[test]
fn negative_control_the_oracle_on_shifted_sets_disagrees_with_balanced_weights() {
    let (decided, bad) = balanced_against_oracle(0.5);
    assert!(decided >= 40 && bad.len() * 4 >= decided, "{} of {decided}", bad.len());
}
