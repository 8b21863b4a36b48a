//! The p-particle analyses: full p-dimensional grids, the sampled sweep (threshold search,
//! determinism, shards and merge), Wendel's theorem, and their command-line errors.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

#[macro_use]
mod common;
use assert_cmd::Command;
use common::refuses;
use gridmap::analysis::fullgrid::{NdVisit, run_full_grid};
use gridmap::analysis::statistics::{Z_95, wendel_probability, wilson_interval};
use gridmap::analysis::sweep::{Method, SweepSpec, run_sweep, run_wendel_certified};
use gridmap::kernels::backend::Backend;
use gridmap::kernels::class::{Class, ClassCounts, Hull};
use gridmap::physics::grid::Grid;
use gridmap::physics::model::ModeSet;
use gridmap::physics::sampling::Positions;
use gridmap::physics::units::Length;

fn grid(spacing: &str, dims: usize) -> Grid {
    Grid::new(Length::parse(spacing).unwrap(), Length::parse("800um").unwrap(), dims).unwrap()
}

fn spec(particles: (u32, u32), modes: (u32, u32), samples: u64, positions: Positions, hull: Hull) -> SweepSpec {
    SweepSpec {
        particles,
        modes,
        samples,
        seed: 5,
        positions,
        hull,
        grid: grid("5um", 2),
    }
}

// ---- bodies, run on every backend ---------------------------------------------------------

fn body_folded_p_dimensional_counts_equal_the_full_grid(backend: &Backend) {
    for (spacing, dims, n) in [
        ("20um", 3, 5),
        ("20um", 3, 9),
        ("25um", 3, 7),
        ("50um", 4, 6),
        ("40um", 4, 8),
    ] {
        let g = grid(spacing, dims);
        let modes = ModeSet::first(n).unwrap();
        let folded = run_full_grid(backend, &g, &modes, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
        let full = run_full_grid(backend, &g, &modes, NdVisit::Counts { fold: false }, &|_| {}).unwrap();
        assert!(
            folded.visited * 10 < full.visited,
            "{spacing} p={dims}: fold visited {}",
            folded.visited
        );
        assert_eq!(folded.counts, full.counts, "{spacing} p={dims} N={n}");
        assert_eq!(full.counts.total(), g.cells().unwrap());
    }
}

fn body_negative_control_fold_on_an_asymmetric_grid_differs(backend: &Backend) {
    // Reflection x -> 1 - x flips the sign of every sine; permutation symmetry holds for any
    // mode set, so the fold stays exact. On a grid whose mirror is not a grid point (7 um:
    // 114 points, (114 + 1) 7 != 800) the fold is refused and both runs visit everything.
    let g = grid("7um", 3);
    assert!(!g.is_symmetric());
    let m = ModeSet::first(4).unwrap();
    let f = run_full_grid(backend, &g, &m, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
    assert_eq!(f.visited, g.cells().unwrap());
}

/// The folded counts rebuilt here from every cell's class (a full visit) and the orbit sizes
/// counted by brute force (`common::orbits`). `wrong_mirror` also doubles the weight of
/// cells with a coordinate on the middle point, whose mirror is itself: the wrong orbit
/// weight a fold could have.
fn folded_by_orbits(classes: &[u8], points: u64, dims: usize, wrong_mirror: bool) -> ClassCounts {
    let mut counts = ClassCounts::default();
    for r in common::orbits::canonical_cells(points, dims) {
        let mut weight = common::orbits::orbit_size(&r, points);
        if wrong_mirror && r.iter().any(|&k| 2 * k == points + 1) {
            weight *= 2;
        }
        counts.add_weighted(
            Class::from_code(classes[common::orbits::cell_index(&r, points)]),
            weight,
        );
    }
    counts
}

fn body_fold_weights_equal_brute_force_orbits_and_a_wrong_weight_fails(backend: &Backend) {
    // 40 um: 19 points per axis, the middle point k = 10 is its own mirror.
    let g = grid("40um", 3);
    let m = ModeSet::first(6).unwrap();
    let all = run_full_grid(backend, &g, &m, NdVisit::Cells { classes: true }, &|_| {}).unwrap();
    let classes = all.classes.unwrap();
    let folded = run_full_grid(backend, &g, &m, NdVisit::Counts { fold: true }, &|_| {}).unwrap();
    let by_orbits = folded_by_orbits(&classes, g.points, 3, false);
    assert_eq!(by_orbits.total(), g.cells().unwrap());
    assert_eq!(folded.counts, by_orbits);
    assert_eq!(folded.counts, all.counts);
    // Negative control: the wrong orbit weight breaks the fold's comparison with the full visit.
    let wrong = folded_by_orbits(&classes, g.points, 3, true);
    assert_ne!(wrong, all.counts);
    assert_ne!(wrong.total(), g.cells().unwrap());
}

fn body_plane_counts_add_up_and_p2_matches_the_two_particle_map(backend: &Backend) {
    let g = grid("20um", 3);
    let m = ModeSet::first(6).unwrap();
    let cells = run_full_grid(backend, &g, &m, NdVisit::Cells { classes: true }, &|_| {}).unwrap();
    let plane = cells.plane.unwrap();
    assert_eq!(plane.len(), 39 * 39);
    let total: u64 = plane.iter().map(|c| c.total()).sum();
    assert_eq!(total, 39u64.pow(3));
    assert_eq!(cells.classes.unwrap().len(), 39usize.pow(3));
    // p = 2 through the n-dimensional path equals the two-particle kernel's counts.
    let g2 = grid("5um", 2);
    let m5 = ModeSet::first(5).unwrap();
    let nd = run_full_grid(backend, &g2, &m5, NdVisit::Counts { fold: false }, &|_| {}).unwrap();
    assert_eq!(nd.counts.get(Class::Interior), 14_696);
    assert_eq!(nd.counts.controllable(Hull::Closed), 14_768);
}

fn body_threshold_search_equals_one_lp_per_test(backend: &Backend) {
    for (positions, hull) in [
        (Positions::Grid, Hull::Strict),
        (Positions::Grid, Hull::Closed),
        (Positions::Continuous, Hull::Strict),
    ] {
        // The paper's ranges: at p = 8..10 the grid has nearly singular (full-rank) sets
        // that once made N = p look interior to the LP.
        let s = spec((2, 10), (2, 20), 1000, positions, hull);
        let fast = run_sweep(backend, &s, (0, 1000), Method::Threshold, &|_| {}).unwrap();
        let direct = run_sweep(backend, &s, (0, 1000), Method::Direct, &|_| {}).unwrap();
        // The same counts; the search certifies by monotonicity what one N alone may leave
        // uncertain, so it never counts more uncertain verdicts than the direct method.
        let counts = |c: &[gridmap::analysis::sweep::SweepCount]| {
            c.iter()
                .map(|c| (c.particles, c.modes, c.samples, c.controllable))
                .collect::<Vec<_>>()
        };
        assert_eq!(counts(&fast), counts(&direct), "{positions:?} {hull:?}");
        for (f, d) in fast.iter().zip(&direct) {
            // Both counted on the CPU, neither on a GPU (whose kernels check no certificate).
            assert_eq!(f.uncertain.is_some(), d.uncertain.is_some());
            assert!(f.uncertain <= d.uncertain, "{f:?} {d:?}");
        }
        // Monotone in N, as the search assumes; and something is controllable.
        for w in fast.windows(2) {
            if w[0].particles == w[1].particles {
                assert!(w[0].controllable <= w[1].controllable);
            }
        }
        assert!(fast.iter().any(|c| c.controllable > 0));
    }
    // Negative control: the equality resolves a small difference, strict against closed (the
    // boundary cells of the grid).
    let strict = spec((2, 3), (3, 9), 1000, Positions::Grid, Hull::Strict);
    let closed = spec((2, 3), (3, 9), 1000, Positions::Grid, Hull::Closed);
    let fast = run_sweep(backend, &strict, (0, 1000), Method::Threshold, &|_| {}).unwrap();
    let direct = run_sweep(backend, &closed, (0, 1000), Method::Direct, &|_| {}).unwrap();
    assert_ne!(fast, direct);
}

fn body_negative_control_different_seeds_differ(backend: &Backend) {
    let a = spec((3, 3), (4, 10), 500, Positions::Grid, Hull::Strict);
    let mut b = a.clone();
    b.seed += 1;
    assert_ne!(
        run_sweep(backend, &a, (0, 500), Method::Threshold, &|_| {}).unwrap(),
        run_sweep(backend, &b, (0, 500), Method::Threshold, &|_| {}).unwrap()
    );
}

fn body_same_seed_same_numbers_whatever_the_thread_count_and_split(backend: &Backend) {
    let s = spec((2, 5), (2, 12), 600, Positions::Grid, Hull::Strict);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let serial = one.install(|| run_sweep(backend, &s, (0, 600), Method::Threshold, &|_| {}).unwrap());
    let parallel = run_sweep(backend, &s, (0, 600), Method::Threshold, &|_| {}).unwrap();
    assert_eq!(serial, parallel);
    // Three uneven parts add up to the whole.
    let mut sum = run_sweep(backend, &s, (0, 77), Method::Threshold, &|_| {}).unwrap();
    for r in [(77, 400), (400, 600)] {
        for (a, b) in sum
            .iter_mut()
            .zip(run_sweep(backend, &s, r, Method::Threshold, &|_| {}).unwrap())
        {
            a.samples += b.samples;
            a.controllable += b.controllable;
            a.uncertain = a.uncertain.zip(b.uncertain).map(|(x, y)| x + y);
        }
    }
    assert_eq!(sum, serial);
}

fn body_wendel_fraction_matches_the_theorem_at_small_and_large_sizes(backend: &Backend) {
    for (p, n, samples) in [
        (1, 3, 4000),
        (2, 5, 6000),
        (3, 6, 6000),
        (5, 12, 4000),
        (10, 20, 3000),
        (30, 64, 600),
    ] {
        if let Err(why) = backend.nd_fits(p as u32, n as u32) {
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "SKIPPED: wendel p={p} N={n} on this backend: {why}");
            continue;
        }
        let c = run_wendel_certified(backend, p, n, samples, 17, &|_| {})
            .unwrap()
            .classes;
        let hits = c.get(Class::Interior);
        // 99.9 % interval: one failure in a thousand runs of a correct test.
        let (lo, hi) = wilson_interval(hits, samples, 3.29);
        let exact = wendel_probability(p as u32, n as u32);
        assert!(
            lo <= exact && exact <= hi,
            "p={p} N={n}: {hits}/{samples}, exact {exact}"
        );
        // Gaussian vectors are in general position: no boundary, no degenerate set.
        assert_eq!(c.get(Class::Boundary) + c.get(Class::Degenerate), 0, "p={p} N={n}");
    }
}

fn body_negative_control_wendel_check_detects_a_wrong_dimension(backend: &Backend) {
    // Measured at p = 4, compared with the theorem at p = 3: far outside the interval.
    let c = run_wendel_certified(backend, 4, 8, 4000, 17, &|_| {}).unwrap().classes;
    let (lo, hi) = wilson_interval(c.get(Class::Interior), 4000, Z_95);
    let wrong = wendel_probability(3, 8);
    assert!(wrong < lo || wrong > hi);
}

on_every_backend!(
    body_folded_p_dimensional_counts_equal_the_full_grid,
    body_negative_control_fold_on_an_asymmetric_grid_differs,
    body_fold_weights_equal_brute_force_orbits_and_a_wrong_weight_fails,
    body_plane_counts_add_up_and_p2_matches_the_two_particle_map,
    body_threshold_search_equals_one_lp_per_test,
    body_negative_control_different_seeds_differ,
    body_same_seed_same_numbers_whatever_the_thread_count_and_split,
    body_wendel_fraction_matches_the_theorem_at_small_and_large_sizes,
    body_negative_control_wendel_check_detects_a_wrong_dimension
);

on_the_f32_adapters!(
    body_negative_control_fold_on_an_asymmetric_grid_differs,
    body_negative_control_different_seeds_differ,
    body_negative_control_wendel_check_detects_a_wrong_dimension
);

on_the_workgroup_layout!(
    body_negative_control_different_seeds_differ,
    body_same_seed_same_numbers_whatever_the_thread_count_and_split,
    body_negative_control_wendel_check_detects_a_wrong_dimension
);

// ---- the command line ---------------------------------------------------------------------

fn gridmap() -> Command {
    Command::cargo_bin("gridmap").unwrap()
}

fn stdout_of(args: &[&str]) -> String {
    let out = gridmap().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn sweep_json_records_have_the_promised_keys() {
    let text = stdout_of(&[
        "sweep",
        "--particles",
        "2-3",
        "--modes",
        "2-6",
        "--samples",
        "300",
        "--seed",
        "4",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2 * 5);
    for r in rows {
        for key in [
            "particles",
            "modes",
            "samples",
            "controllable",
            "percent",
            "wilson_low",
            "wilson_high",
            "seed",
        ] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(r["seed"], 4);
        assert_eq!(r["samples"], 300);
        let (lo, pct, hi) = (
            r["wilson_low"].as_f64().unwrap(),
            r["percent"].as_f64().unwrap(),
            r["wilson_high"].as_f64().unwrap(),
        );
        assert!(lo <= pct && pct <= hi);
        assert_eq!(
            r["radii_um"].as_array().unwrap().len() as u64,
            r["particles"].as_u64().unwrap()
        );
    }
    // N = 2 cannot be controllable for p = 2 (dimension bound N >= p + 1).
    assert_eq!(rows[0]["controllable"], 0);
}

#[test]
fn large_p_sweep_on_the_workgroup_layout_equals_the_cpu_path() {
    // The command line's --nd-layout reaches the kernel: a sweep past what one invocation can
    // run on a software adapter gives the CPU path's numbers, and `invocation` is refused there.
    if common::gpu().is_none() {
        return;
    }
    let args = [
        "sweep",
        "--particles",
        "20",
        "--modes",
        "40-44",
        "--samples",
        "30",
        "--positions",
        "continuous",
        "--seed",
        "3",
        "--json",
    ];
    let records = |extra: &[&str]| -> Vec<(u64, u64)> {
        let mut all: Vec<&str> = args.to_vec();
        all.extend_from_slice(extra);
        let v: serde_json::Value = serde_json::from_str(&stdout_of(&all)).unwrap();
        v.as_array()
            .unwrap()
            .iter()
            .map(|r| (r["modes"].as_u64().unwrap(), r["controllable"].as_u64().unwrap()))
            .collect()
    };
    let cpu = records(&["--backend", "cpu"]);
    let gpu = records(&["--backend", "gpu", "--nd-layout", "workgroup"]);
    assert_eq!(cpu, gpu);
    assert!(
        cpu.iter().any(|&(_, c)| c > 0) && cpu.iter().any(|&(_, c)| c < 30),
        "{cpu:?}"
    );
    let software = match common::gpu() {
        Some(Backend::Gpu(g)) => g.ctx.software,
        _ => false,
    };
    if software {
        let out = gridmap()
            .args(args)
            .args(["--backend", "gpu", "--nd-layout", "invocation"])
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("65,535"));
    }
}

#[test]
fn merged_shards_equal_the_unsharded_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "sweep",
        "--particles",
        "2-4",
        "--modes",
        "3-9",
        "--samples",
        "250",
        "--seed",
        "9",
    ];
    let whole = stdout_of(&[&base[..], &["--json"]].concat());
    let mut parts = Vec::new();
    for k in 1..=3 {
        let path = dir.path().join(format!("part{k}.json"));
        let shard = format!("{k}/3");
        let out = gridmap()
            .args(base)
            .args(["--shard", &shard, "-o"])
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        parts.push(path);
    }
    let merged = dir.path().join("merged.json");
    // Given out of order on purpose.
    let out = gridmap()
        .arg("merge")
        .args([&parts[2], &parts[0], &parts[1]])
        .arg("-o")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let a: serde_json::Value = serde_json::from_str(&whole).unwrap();
    let b: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(a, b);
    // Negative control: one verdict more in one part (same parameters, so merge accepts it)
    // must show in the comparison.
    let mut part: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&parts[1]).unwrap()).unwrap();
    let cell = part["counts"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|c| c[3].as_u64() > Some(0))
        .unwrap();
    cell[3] = serde_json::json!(cell[3].as_u64().unwrap() - 1);
    let edited = dir.path().join("part2-edited.json");
    std::fs::write(&edited, serde_json::to_string(&part).unwrap()).unwrap();
    let off = dir.path().join("merged-off.json");
    let out = gridmap()
        .arg("merge")
        .args([&parts[0], &edited, &parts[2]])
        .arg("-o")
        .arg(&off)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&off).unwrap()).unwrap();
    assert_ne!(a, c, "the merge comparison cannot see one verdict less");
    // A missing part, a repeated part and a part of another sweep are refused.
    let other = dir.path().join("other.json");
    let out = gridmap()
        .args([
            "sweep",
            "--particles",
            "2-4",
            "--modes",
            "3-9",
            "--samples",
            "250",
            "--seed",
            "10",
        ])
        .args(["--shard", "1/3", "-o"])
        .arg(&other)
        .output()
        .unwrap();
    assert!(out.status.success());
    for (set, needle) in [
        (vec![&parts[0], &parts[1]], "missing"),
        (vec![&parts[0], &parts[0], &parts[1], &parts[2]], "twice"),
        (vec![&other, &parts[1], &parts[2]], "different sweep than"),
    ] {
        let target = dir.path().join("bad.json");
        let out = gridmap()
            .arg("merge")
            .args(set)
            .arg("-o")
            .arg(&target)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err} lacks {needle}");
        assert!(!target.exists());
    }
}

#[test]
fn sweep_writes_plot_and_csv_and_the_p3_map_writes_its_picture() {
    let dir = tempfile::tempdir().unwrap();
    let (png, csv) = (dir.path().join("sweep.png"), dir.path().join("sweep.csv"));
    let out = gridmap()
        .args([
            "sweep",
            "--particles",
            "2-3",
            "--modes",
            "2-8",
            "--samples",
            "200",
            "-o",
        ])
        .arg(&png)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&png).unwrap();
    assert!(img.width() > 800);
    let table = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(table.lines().count(), 1 + 2 * 7);
    assert!(table.starts_with("particles,modes,samples,controllable,percent,wilson_low,wilson_high,seed"));
    let map = dir.path().join("p3.png");
    let cells = dir.path().join("p3.csv");
    let out = gridmap()
        .args(["--particles", "3", "--spacing", "40um", "--modes", "6", "-o"])
        .arg(&map)
        .arg("--csv")
        .arg(&cells)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(image::open(&map).unwrap().width() > 800);
    let rows = std::fs::read_to_string(&cells).unwrap();
    assert_eq!(rows.lines().count(), 1 + 19usize.pow(3));
    assert!(
        rows.starts_with("x1_um,x2_um,x3_um,class\n40,40,40,degenerate\n"),
        "{}",
        &rows[..60]
    );
}

#[test]
fn p_dimensional_json_summary_matches_the_library() {
    let text = stdout_of(&["--particles", "3", "--spacing", "20um", "--modes", "5", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["grid"], serde_json::json!([39, 39, 39]));
    let g = grid("20um", 3);
    let lib = run_full_grid(
        &Backend::Cpu,
        &g,
        &ModeSet::first(5).unwrap(),
        NdVisit::Counts { fold: false },
        &|_| {},
    )
    .unwrap();
    assert_eq!(v["points"], 39u64.pow(3));
    assert_eq!(v["interior"].as_u64().unwrap(), lib.counts.get(Class::Interior));
    assert_eq!(v["degenerate"].as_u64().unwrap(), lib.counts.get(Class::Degenerate));
    assert_eq!(v["particles"].as_array().unwrap().len(), 3);
}

#[test]
fn wendel_json_has_the_promised_keys() {
    let text = stdout_of(&[
        "wendel",
        "--particles",
        "10",
        "--modes",
        "20",
        "--samples",
        "2000",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["measured", "wilson_low", "wilson_high", "exact"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["exact"], 0.5);
}

#[test]
fn bad_p_particle_input_is_refused() {
    refuses(&["sweep", "--particles", "0"], "--particles");
    refuses(&["sweep", "--particles", "1-0"], "backwards");
    refuses(&["sweep", "--modes", "2-1"], "backwards");
    refuses(&["sweep", "--samples", "0"], "at least one sample");
    refuses(&["sweep", "--samples", "1e12"], "days of work");
    refuses(&["sweep", "--shard", "3/2"], "K runs from 1 to M");
    refuses(&["sweep", "--shard", "x"], "K/M");
    refuses(&["--particles", "0"], "--particles");
    refuses(&["--particles", "6", "--spacing", "5um"], "cells");
    refuses(
        &["--particles", "3", "--radii", "1um,2um"],
        "one radius per particle (3)",
    );
    refuses(&["wendel", "--particles", "0"], "--particles");
    refuses(&["wendel", "--samples", "0"], "--samples");
}

/// Issue 29 item 5: a merge keeps every field of every part or refuses. Parts without
/// `uncertain` (what a GPU writes) beside parts with it, an `uncertain` list of the wrong
/// length, more uncertain samples than samples and a field the format does not know are all
/// refused, naming the part, with nothing written; the parts as written merge, and the merged
/// `uncertain` of each row is the sum of the parts'.
#[test]
fn merge_keeps_every_field_of_every_part_or_refuses() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "sweep",
        "--particles",
        "2-3",
        "--modes",
        "3-6",
        "--samples",
        "300",
        "--seed",
        "4",
    ];
    let mut parts = Vec::new();
    let mut texts = Vec::new();
    for k in 1..=3 {
        let path = dir.path().join(format!("part{k}.json"));
        let out = gridmap()
            .args(base)
            .args(["--backend", "cpu", "--shard", &format!("{k}/3"), "-o"])
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        texts.push(serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&path).unwrap()).unwrap());
        parts.push(path);
    }
    let merge = |set: &[&std::path::Path], target: &std::path::Path| {
        gridmap().arg("merge").args(set).arg("-o").arg(target).output().unwrap()
    };
    // Control: the parts as written merge, and every row keeps its uncertain count, the sum
    // of the parts' counts for that row.
    let merged = dir.path().join("merged.json");
    let out = merge(&[&parts[0], &parts[1], &parts[2]], &merged);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(rows.len(), 8);
    for (i, row) in rows.iter().enumerate() {
        let sum: u64 = texts.iter().map(|t| t["uncertain"][i].as_u64().unwrap()).sum();
        assert_eq!(row["uncertain"].as_u64(), Some(sum), "row {i}: {row}");
    }
    let edit = |k: usize, name: &str, change: &dyn Fn(&mut serde_json::Value)| {
        let mut v = texts[k].clone();
        change(&mut v);
        let path = dir.path().join(name);
        std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
        path
    };
    let gpu_like = edit(1, "gpu-like.json", &|v| {
        v.as_object_mut().unwrap().remove("uncertain");
    });
    let short = edit(1, "short.json", &|v| {
        v["uncertain"].as_array_mut().unwrap().pop();
    });
    let too_many = edit(1, "too-many.json", &|v| v["uncertain"][0] = serde_json::json!(500));
    let unknown = edit(1, "unknown.json", &|v| v["certified"] = serde_json::json!([1, 2]));
    let unknown_key = edit(1, "unknown-key.json", &|v| {
        v["sweep"]["backend"] = serde_json::json!("gl")
    });
    for (bad, needle) in [
        (&gpu_like, "has no uncertain counts"),
        (&short, "uncertain list has 7 counts, but it has 8 rows"),
        (&too_many, "counts 500 uncertain of only 100 samples"),
        (&unknown, "unknown field `certified`"),
        (&unknown_key, "unknown field `backend`"),
    ] {
        let target = dir.path().join("bad.json");
        let out = merge(&[&parts[0], bad, &parts[2]], &target);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(needle), "{err} lacks {needle}");
        assert!(
            err.contains(bad.file_name().unwrap().to_str().unwrap()),
            "{err} names no part"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(!target.exists());
    }
    // Control: parts that all lack uncertain counts (all from a GPU) merge, without them.
    let all_gpu: Vec<_> = (0..3)
        .map(|k| {
            edit(k, &format!("gpu{k}.json"), &|v| {
                v.as_object_mut().unwrap().remove("uncertain");
            })
        })
        .collect();
    let target = dir.path().join("gpu-merged.json");
    let out = merge(&[&all_gpu[0], &all_gpu[1], &all_gpu[2]], &target);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    assert!(rows.iter().all(|r| r.get("uncertain").is_none()));
}
