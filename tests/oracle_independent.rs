//! The p-particle numbers of docs/many-particles.md against checks that share nothing with the
//! program's kernels: full grids cell by cell (or orbit by orbit, with orbit sizes counted by
//! brute force) through the clarabel + SVD oracle fed plain f64 sines; the sampled sweep's Wilson
//! intervals against the full-grid shares; Wendel's theorem with the power to see a bias of a few
//! points. Every comparison has a negative control.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use common::oracle::{lp_oracle, plain_sine};
use common::orbits::{canonical_cells, orbit_size};
use gridmap::analysis::fullgrid::{NdVisit, run_full_grid};
use gridmap::analysis::statistics::{Z_95, wendel_probability, wilson_interval};
use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, ClassCounts, Hull};
use gridmap::kernels::lp::interior_nd_certified::{Certainty, MarginMode, Workspace, classify};
use gridmap::kernels::lp::search::{SearchScratch, first_controllable};
use gridmap::physics::grid::Grid;
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::{Positions, gaussian_vectors, grid_point};
use gridmap::physics::units::Length;
use rayon::prelude::*;

fn grid(spacing: &str, dims: usize) -> Grid {
    Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), dims).unwrap()
}

/// Mode vectors for modes 1..=n at grid cell `k`, rows of `dims`, from the plain f64
/// `sin(2 pi u k s / M)` (`common::oracle::plain_sine`), with mode `flip` reversed if given.
fn plain_vectors(g: &Grid, k: &[u64], n: u64, flip: Option<u64>) -> Vec<f64> {
    (1..=n)
        .flat_map(|u| {
            let sign = if flip == Some(u) { -1.0 } else { 1.0 };
            k.iter().map(move |&ki| sign * plain_sine(u, ki, g.step, g.period))
        })
        .collect()
}

/// Every cell of a p-dimensional grid, in `fullgrid`'s row-major order.
fn all_cells(points: u64, dims: usize) -> Vec<Vec<u64>> {
    (0..points.pow(dims as u32))
        .map(|flat| {
            (0..dims as u32)
                .rev()
                .map(|j| flat / points.pow(j) % points + 1)
                .collect()
        })
        .collect()
}

/// The oracle's class of every cell, against the program's full visit: (disagreements, oracle
/// counts).
fn full_grid_against_oracle(spacing: &str, dims: usize, n: u32, flip: Option<u64>) -> (usize, ClassCounts) {
    let g = grid(spacing, dims);
    let program = run_full_grid(
        &Backend::Cpu,
        &g,
        &ModeSet::first(n).unwrap(),
        NdVisit::Cells { classes: true },
        &|_| {},
    )
    .unwrap()
    .classes
    .unwrap();
    let cells = all_cells(g.points, dims);
    let oracle: Vec<Class> = cells
        .par_iter()
        .map(|k| lp_oracle(&plain_vectors(&g, k, n as u64, flip), dims, true).class)
        .collect();
    let mut counts = ClassCounts::default();
    let mut bad = 0;
    for (i, &class) in oracle.iter().enumerate() {
        counts.add(class);
        bad += (Class::from_code(program[i]) != class) as usize;
    }
    (bad, counts)
}

#[test]
fn p3_grid_at_20um_cell_by_cell_through_clarabel() {
    // docs/many-particles.md: p = 3 at 20 um (39^3 = 59,319 cells), N = 5: 30.83 % strict, 32.69 %
    // closed.
    let (bad, counts) = full_grid_against_oracle("20um", 3, 5, None);
    assert_eq!(bad, 0, "{bad} cells differ from the oracle");
    assert_eq!(counts.total(), 59_319);
    let pct = |h| format!("{:.2}", counts.percent(h));
    assert_eq!((pct(Hull::Strict), pct(Hull::Closed)), ("30.83".into(), "32.69".into()));
    // The binary's folded run gives the same counts.
    let v = common::gridmap_json(&["--particles", "3", "--spacing", "20um", "--modes", "5"]);
    for class in Class::ALL {
        assert_eq!(v[class.name()].as_u64().unwrap(), counts.get(class), "{class:?}");
    }
}

#[test]
fn negative_control_a_reversed_mode_disagrees_with_the_p3_grid() {
    let (bad, _) = full_grid_against_oracle("40um", 3, 6, Some(3));
    assert!(bad > 500, "only {bad} cells see mode 3 reversed");
}

/// The oracle on one cell per orbit, weighted by the orbit size counted by brute force.
fn folded_oracle_counts(g: &Grid, n: u32, cells: &[Vec<u64>], flip: Option<u64>) -> ClassCounts {
    cells
        .par_iter()
        .map(|k| {
            let mut c = ClassCounts::default();
            let class = lp_oracle(&plain_vectors(g, k, n as u64, flip), g.dims, true).class;
            c.add_weighted(class, orbit_size(k, g.points));
            c
        })
        .reduce(ClassCounts::default, ClassCounts::merge)
}

#[test]
fn p4_grid_at_20um_orbit_by_orbit_through_clarabel() {
    // docs/many-particles.md: p = 4 at 20 um (39^4 = 2.3 M cells), N = 5: 13.98 % strict. One cell
    // per orbit of the 384-element symmetry group (8,855 orbits) through the oracle, each weighted
    // by its orbit's size counted by brute force.
    let g = grid("20um", 4);
    let reps = canonical_cells(g.points, 4);
    assert_eq!(reps.len(), 8_855);
    let oracle = folded_oracle_counts(&g, 5, &reps, None);
    assert_eq!(oracle.total(), 39u64.pow(4));
    assert_eq!(format!("{:.2}", oracle.percent(Hull::Strict)), "13.98");
    let modes = ModeSet::first(5).unwrap();
    let folded = run_full_grid(&Backend::Cpu, &g, &modes, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
    assert_eq!(folded.counts, oracle);
    // Negative control: the oracle with mode 3 reversed gives other counts.
    assert_ne!(folded_oracle_counts(&g, 5, &reps, Some(3)), oracle);
}

#[test]
fn p4_grid_at_5um_folded_share() {
    // docs/many-particles.md: p = 4 at 5 um (159^4 = 639 M cells): 20.54 % strict, N = 5. This
    // share is the program's own folded count (a regression guard: 1.9 M orbits are too many for
    // the oracle here); the oracle checks the classes of a deterministic subset of the orbit cells
    // (every 997th), and the fold itself is checked against the full visit and against brute-force
    // orbit sizes in tests/sweep.rs.
    let g = grid("5um", 4);
    let modes = ModeSet::first(5).unwrap();
    let folded = run_full_grid(&Backend::Cpu, &g, &modes, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
    assert_eq!(folded.counts.total(), 159u64.pow(4));
    assert_eq!(format!("{:.2}", folded.counts.percent(Hull::Strict)), "20.54");
    let reps: Vec<Vec<u64>> = canonical_cells(g.points, 4).into_iter().step_by(997).collect();
    assert!(reps.len() > 1500);
    let mut ws = Workspace::new();
    let mut v = vec![0.0; 5 * 4];
    let (mut bad, mut uncertain) = (0, 0);
    for k in &reps {
        gridmap::physics::sampling::grid_vectors(&g, k, 5, &mut v);
        let want = lp_oracle(&plain_vectors(&g, k, 5, None), 4, true).class;
        let got = classify(&v, 4, 5, MarginMode::Verdict, true, &mut ws);
        bad += (got.class != want) as usize;
        uncertain += (got.certainty == Certainty::Uncertain) as usize;
    }
    assert_eq!(bad, 0, "{bad} of {} orbit cells differ from the oracle", reps.len());
    // Every interior and outside verdict here carries a certificate that verifies.
    assert_eq!(uncertain, 0, "{uncertain} of {} orbit cells uncertain", reps.len());
}

fn sweep_spec(spacing: &str, particles: (u32, u32), samples: u64) -> SweepSpec {
    SweepSpec {
        particles,
        modes: (2, 20),
        samples,
        seed: 1,
        positions: Positions::Grid,
        hull: Hull::Strict,
        grid: grid(spacing, 2),
    }
}

/// Whether the Wilson interval of `count` of `samples` at `z` contains `share`.
fn brackets(count: u64, samples: u64, z: f64, share: f64) -> bool {
    let (lo, hi) = wilson_interval(count, samples, z);
    lo <= share && share <= hi
}

#[test]
fn sampled_sweep_brackets_the_full_grid_share() {
    // p = 2: the sampled sweep's 95 % Wilson interval for N = 3 must contain the whole
    // grid's 33.42 %; every N = 3..20 must at 99.9 % (19 intervals at once).
    let s = sweep_spec("5um", (2, 2), 3000);
    let sampled = run_sweep(&Backend::Cpu, &s, (0, 3000), Method::Threshold, &|_| {}).unwrap();
    let full = gridmap::analysis::map::run_mode_counts(&Backend::Cpu, &grid("5um", 2), 20, false, &|_| {}).unwrap();
    let share = |n: u32| full[n as usize - 1].percent(Hull::Strict) / 100.0;
    assert_eq!(format!("{:.2}", 100.0 * share(3)), "33.42");
    let count = |n: u32| sampled.iter().find(|c| c.modes == n).unwrap().controllable;
    assert!(brackets(count(3), 3000, Z_95, share(3)), "N = 3: {} / 3000", count(3));
    for n in 3..=20 {
        assert!(brackets(count(n), 3000, 3.29, share(n)), "p = 2, N = {n}");
    }
    // p = 3 on the 20 um grid, against the full (folded) grid: N = 5 at 95 %, every N at 99.9 %.
    let s3 = sweep_spec("20um", (3, 3), 3000);
    let sampled3 = run_sweep(&Backend::Cpu, &s3, (0, 3000), Method::Threshold, &|_| {}).unwrap();
    let g3 = grid("20um", 3);
    for n in 4..=20u32 {
        let full = run_full_grid(
            &Backend::Cpu,
            &g3,
            &ModeSet::first(n).unwrap(),
            NdVisit::Counts { fold: true },
            &|_| {},
        )
        .unwrap();
        let share = full.counts.percent(Hull::Strict) / 100.0;
        let c = sampled3.iter().find(|c| c.modes == n).unwrap().controllable;
        if n == 5 {
            assert_eq!(format!("{:.2}", 100.0 * share), "30.83");
            assert!(brackets(c, 3000, Z_95, share), "p = 3, N = 5: {c} / 3000");
        }
        assert!(brackets(c, 3000, 3.29, share), "p = 3, N = {n}: {c} / 3000 vs {share}");
        // Negative control: the 20 um p = 3 grid's share is far outside the p = 2 interval
        // at the same N (different numbers must not pass).
        if (5..=12).contains(&n) {
            assert!(
                !brackets(count(n), 3000, 3.29, share),
                "p = 2 passes for p = 3 at N = {n}"
            );
        }
    }
}

#[test]
fn readme_sweep_figures() {
    // docs/many-particles.md (`gridmap sweep -o out/sweep.png`, 3,000 grid samples, seed 1): p =
    // 2, N = 3: 34.2 % (32.6-36.0 %); p = 10, N = 20: 26.7 % (25.1-28.3 %); both methods give
    // 177,327 controllable verdicts in all. These counts are the program's own output (regression
    // guards); the threshold search is held to one LP per test here and the p = 2 value to the
    // full grid above, and the intervals are recomputed from Wilson's formula.
    let s = sweep_spec("5um", (2, 10), 3000);
    let fast = run_sweep(&Backend::Cpu, &s, (0, 3000), Method::Threshold, &|_| {}).unwrap();
    let direct = run_sweep(&Backend::Cpu, &s, (0, 3000), Method::Direct, &|_| {}).unwrap();
    assert_eq!(fast, direct);
    assert_eq!(fast.iter().map(|c| c.controllable).sum::<u64>(), 177_327);
    let figure = |p: u32, n: u32| {
        let c = fast
            .iter()
            .find(|c| c.particles == p && c.modes == n)
            .unwrap()
            .controllable;
        // Wilson's score interval, written out.
        let (ph, m, z) = (c as f64 / 3000.0, 3000.0, Z_95);
        let centre = (ph + z * z / (2.0 * m)) / (1.0 + z * z / m);
        let half = z * (ph * (1.0 - ph) / m + z * z / (4.0 * m * m)).sqrt() / (1.0 + z * z / m);
        let (lo, hi) = wilson_interval(c, 3000, Z_95);
        assert!((lo - (centre - half)).abs() < 1e-12 && (hi - (centre + half)).abs() < 1e-12);
        format!("{:.1} ({:.1}-{:.1})", 100.0 * ph, 100.0 * lo, 100.0 * hi)
    };
    assert_eq!(figure(2, 3), "34.2 (32.6-36.0)");
    assert_eq!(figure(10, 20), "26.7 (25.1-28.3)");
    // "About half of the p = 10 samples are degenerate": by exact integers on the samples'
    // grid indices, against DESIGN.md's prod_{j<p} (158 - 2j) / 159 non-degenerate share.
    let g = grid("5um", 2);
    let mut k = vec![0u64; 10];
    let on = (0..3000u64)
        .filter(|&i| {
            grid_point(1, 10, i, g.points, &mut k);
            let x: Vec<u64> = k.iter().map(|&ki| ki * g.step).collect();
            x.iter()
                .enumerate()
                .any(|(i, &a)| 2 * a == g.period || x[..i].iter().any(|&b| a == b || a + b == g.period))
        })
        .count() as u64;
    let clean: f64 = (0..10).map(|j| (158.0 - 2.0 * j as f64) / 159.0).product();
    assert_eq!(format!("{:.1}", 100.0 * clean), "51.8");
    assert!(brackets(on, 3000, 3.29, 1.0 - clean), "{on} of 3000 degenerate");
    assert!(
        (0.4..0.6).contains(&(on as f64 / 3000.0)),
        "{on} of 3000: not about half"
    );
}

/// Gaussian sets through the threshold search: for each N in `lo..=hi`, how many of the
/// `sets` first-N prefixes positively span R^p (prefixes of i.i.d. vectors are i.i.d. sets).
fn wendel_by_threshold(p: usize, lo: u32, hi: u32, sets: u64, seed: u64) -> Vec<u64> {
    let first: Vec<Option<u32>> = (0..sets)
        .into_par_iter()
        .map_init(
            || (Workspace::new(), SearchScratch::default(), vec![0.0; hi as usize * p]),
            |(ws, keep, v), i| {
                gaussian_vectors(seed, p, hi as usize, i, v);
                let search = first_controllable(v, p, (lo, hi), Hull::Strict, true, ws, keep);
                // The threshold's two sides are certified on i.i.d. Gaussian sets.
                assert_eq!(search.uncertain, (0, 0), "set {i}: {search:?}");
                search.first
            },
        )
        .collect();
    (lo..=hi)
        .map(|n| first.iter().filter(|f| f.is_some_and(|f| f <= n)).count() as u64)
        .collect()
}

#[test]
fn wendel_with_the_power_to_see_a_bias_of_three_points() {
    // p = 10, N = 11..40 from one threshold search per set. 40,000 sets: at z = 4 (30
    // intervals at once, about 0.2 % of runs would fail by chance) each interval is at most
    // +-1 point wide, so a classifier 3 points off fails (the negative control).
    let (p, lo, hi, sets) = (10, 11, 40, 40_000);
    let counts = wendel_by_threshold(p, lo, hi, sets, 2026);
    let z = 4.0;
    for (n, &c) in (lo..=hi).zip(&counts) {
        let exact = wendel_probability(p as u32, n);
        let (l, h) = wilson_interval(c, sets, z);
        assert!(h - l <= 0.02, "N = {n}: interval {l}-{h} wider than 2 points");
        assert!(l <= exact && exact <= h, "N = {n}: {c} / {sets}, exact {exact}");
        if (0.1..=0.9).contains(&exact) {
            for biased in [exact - 0.03, exact + 0.03] {
                assert!(!(l <= biased && biased <= h), "N = {n}: a 3-point bias passes");
            }
        }
    }
    // p = 30, N = 64 (the bench's size), one LP per set: 27,000 sets, +-1 point at z = 3.29.
    let sets = 27_000;
    let w = gridmap::analysis::sweep::run_wendel_certified(&Backend::Cpu, 30, 64, sets, 2026, &|_| {}).unwrap();
    // Every verdict at this size is certified (or a tolerance class).
    assert_eq!(w.uncertain, Some(0));
    let c = w.classes;
    let hits = c.get(Class::Interior);
    let (l, h) = wilson_interval(hits, sets, 3.29);
    let exact = wendel_probability(30, 64);
    assert!(h - l <= 0.02, "interval {l}-{h}");
    assert!(
        l <= exact && exact <= h,
        "p = 30, N = 64: {hits} / {sets}, exact {exact}"
    );
    for biased in [exact - 0.03, exact + 0.03] {
        assert!(!(l <= biased && biased <= h), "p = 30: a 3-point bias passes");
    }
}
