//! `gridmap reproduce --quick`: every figure file and the report are produced, and the numbers
//! with an exact value (the grid counts, the graph's components) are the ones the commands
//! compute on their own.

mod common;
use common::gridmap_bin;

#[test]
fn quick_reproduce_writes_every_figure_and_exact_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let out = gridmap_bin()
        .args(["--backend", "cpu", "reproduce", "--quick", "-o"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap()).unwrap();
    let figures = report["figures"].as_array().unwrap();
    let labels: Vec<&str> = figures.iter().map(|f| f["figure"].as_str().unwrap()).collect();
    for want in [
        "fig:pattern:k3",
        "fig:steady_switch",
        "fig:u1,N3",
        "fig:noDiag",
        "fig:with-diag N9",
        "fig:example_cvxhull",
        "fig:grid",
        "fig:multiple_part",
    ] {
        assert!(labels.contains(&want), "no {want} in {labels:?}");
    }
    let md = std::fs::read_to_string(dir.path().join("REPORT.md")).unwrap();
    for f in figures {
        let file = f["file"].as_str().unwrap();
        let img = image::open(dir.path().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(
            img.width() >= 400 && img.height() >= 300,
            "{file} is {}x{}",
            img.width(),
            img.height()
        );
        assert!(md.contains(&format!("]({file})")), "REPORT.md does not embed {file}");
        assert!(f.get("seconds").is_none(), "a timing in report.json: {f}");
    }
    for key in ["version", "backend", "seed", "rows"] {
        assert!(report.get(key).is_some(), "report.json lacks {key}");
    }
    // The timings are in timings.json, one per step.
    let timings: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("timings.json")).unwrap()).unwrap();
    assert!(timings["elapsed_s"].as_f64().unwrap() > 0.0);
    let steps = timings["steps"].as_array().unwrap();
    assert!(steps.len() > figures.len());
    assert!(steps.iter().all(|s| s["seconds"].as_f64().unwrap() >= 0.0));
    let rows = report["rows"].as_array().unwrap();
    let row = |figure: &str, claim_part: &str| -> &serde_json::Value {
        rows.iter()
            .find(|r| r["figure"] == figure && r["claim"].as_str().unwrap().contains(claim_part))
            .unwrap_or_else(|| panic!("no row {figure} / {claim_part}"))
    };
    // Exact values, as the map and the graph commands compute them (tests/cli.rs, tests/graph.rs).
    let n5 = row("fig:grid", "N = 5");
    assert_eq!(n5["strict"], "58.13 % (14696 cells)");
    assert_eq!(n5["closed"], "58.42 % (14768 cells)");
    assert_eq!(n5["agrees"], true);
    // "10 modes achieve 80 %" is a threshold claim: gridmap's first N reaching 80 % is 11
    // under either hull (the modes table, tests/cli.rs), so it does not agree.
    let n10 = row("fig:grid", "10 modes reach 80 %");
    assert_eq!(
        (n10["strict"].as_str(), n10["closed"].as_str()),
        (Some("N = 10: 78.19 %"), Some("N = 10: 78.48 %"))
    );
    assert_eq!(n10["gridmap"], "first N reaching 80 %: 11 (strict), 11 (closed)");
    assert_eq!(n10["agrees"], false);
    // The continuous-position row: near 1 - p/N, so the paper's "below 30 %" does not hold.
    let cont = row("fig:multiple_part", "continuous");
    assert_eq!(cont["gridmap"], "1 - p/N = 50.00 %");
    assert_eq!(cont["agrees"], false);
    assert_eq!(
        row("fig:noDiag", "mutually reachable")["gridmap"],
        "20 vertices in 1 SCC(s)"
    );
    assert_eq!(row("fig:noDiag", "invariant")["agrees"], true);
    let four = row("fig:with-diag N9", "four extra edges");
    assert_eq!(four["agrees"], false);
    assert!(
        four["gridmap"].as_str().unwrap().starts_with("58 vertices in 2 SCCs"),
        "{four}"
    );
    // Sampled values: inside their own Wilson interval, which is Wilson's for 300 samples
    // (--quick) recomputed here; and the disagreements say why.
    let mut sampled = 0;
    for r in rows {
        if r["agrees"] == false {
            assert!(!r["note"].as_str().unwrap().is_empty(), "{r} disagrees without a note");
        }
        let text = r["strict"].as_str().unwrap_or("");
        let Some((value, interval)) = text.split_once(" % (95 % Wilson ") else {
            continue;
        };
        let (lo, hi) = interval.trim_end_matches(" %)").split_once('-').unwrap();
        let (v, lo, hi): (f64, f64, f64) = (value.parse().unwrap(), lo.parse().unwrap(), hi.parse().unwrap());
        assert!(lo <= v && v <= hi, "{r}: {v} outside {lo}-{hi}");
        let count = (v * 3.0).round() as u64; // percent of 300 samples
        let (wl, wh) = gridmap::analysis::statistics::wilson_interval(count, 300, gridmap::analysis::statistics::Z_95);
        assert_eq!(
            (format!("{:.1}", 100.0 * wl), format!("{:.1}", 100.0 * wh)),
            (lo.to_string(), hi.to_string()),
            "{r}"
        );
        sampled += 1;
    }
    assert_eq!(sampled, 3, "the p = 2 and p = 10 grid rows and the continuous row");
    // Four of the seed paper's eight claims agree (docs/reproduce.md says so); the ninth row is
    // the follow-up paper's, marked as such.
    assert_eq!(rows.len(), 9);
    let seed_paper = &rows[..8];
    assert!(
        seed_paper
            .iter()
            .all(|r| !r["figure"].as_str().unwrap().contains("follow-up"))
    );
    assert_eq!(seed_paper.iter().filter(|r| r["agrees"] == true).count(), 4);
    // The follow-up's row: 20 steered trials (--quick) at P = 10, M = 100, and whether it
    // agrees is whether 1 - P/M = 90 % lies in S's interval, read back from its own text.
    let follow = &rows[8];
    assert!(
        follow["figure"]
            .as_str()
            .unwrap()
            .contains("follow-up paper (arXiv 2510.06116)"),
        "{follow}"
    );
    assert!(
        follow["claim"].as_str().unwrap().contains("P = 10, M = 100, 20 trials"),
        "{follow}"
    );
    assert_eq!(follow["paper"], "about 90.00 %");
    let text = follow["gridmap"].as_str().unwrap();
    let (s, rest) = text.trim_start_matches("S = ").split_once(" % (95 % Wilson ").unwrap();
    let (lo, hi) = rest.split_once(" %)").unwrap().0.split_once('-').unwrap();
    let (s, lo, hi): (f64, f64, f64) = (s.parse().unwrap(), lo.parse().unwrap(), hi.parse().unwrap());
    let successes = (s / 5.0).round() as u64; // percent of 20 trials
    assert!((s - 5.0 * successes as f64).abs() < 1e-9, "{text}");
    let (wl, wh) = gridmap::analysis::statistics::wilson_interval(successes, 20, gridmap::analysis::statistics::Z_95);
    assert_eq!(
        (format!("{:.1}", 100.0 * wl), format!("{:.1}", 100.0 * wh)),
        (format!("{lo:.1}"), format!("{hi:.1}"))
    );
    assert_eq!(follow["agrees"], lo <= 90.0 && 90.0 <= hi, "{follow}");
}

#[test]
fn reproduce_refuses_an_unwritable_folder() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = gridmap_bin()
        .args(["reproduce", "--quick", "-o"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: -o"));
}

/// Issue 29 item 15: a rerun on the same commit writes the same report: REPORT.md,
/// report.json and every figure are byte for byte those of the first run (the timings, which
/// change, are in timings.json, which git ignores in out/). Negative control: another seed
/// changes report.json, so the comparison sees a change.
#[test]
fn a_rerun_rewrites_the_report_byte_for_byte() {
    // Into the same folder each time, as `reproduce -o out/` on a checkout (the figures'
    // commands in the report name the folder).
    let dir = tempfile::tempdir().unwrap();
    let run = |seed: &str| {
        let out = gridmap_bin()
            .args(["reproduce", "--quick", "--quiet", "--seed", seed, "-o"])
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let timings = std::fs::read(dir.path().join("timings.json")).unwrap();
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n != "timings.json")
            .collect();
        names.sort();
        let files: Vec<(String, Vec<u8>)> = names
            .into_iter()
            .map(|n| {
                let bytes = std::fs::read(dir.path().join(&n)).unwrap();
                (n, bytes)
            })
            .collect();
        (files, timings)
    };
    let ((fa, ta), (fb, tb)) = (run("1"), run("1"));
    assert!(fa.iter().any(|(n, _)| n == "REPORT.md") && fa.iter().any(|(n, _)| n == "report.json"));
    assert!(fa.len() >= 10, "{:?}", fa.iter().map(|(n, _)| n).collect::<Vec<_>>());
    assert_eq!(fa.len(), fb.len());
    for ((na, ba), (nb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between two runs of the same commit");
    }
    assert!(!ta.is_empty() && !tb.is_empty());
    // The committed out/ ignores its timings.
    let ignore = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/.gitignore")).unwrap();
    assert!(ignore.lines().any(|l| l.trim() == "/out/timings.json"), "{ignore}");
    let (fc, _) = run("2");
    let report = |files: &[(String, Vec<u8>)]| files.iter().find(|(n, _)| n == "report.json").unwrap().1.clone();
    assert_ne!(report(&fa), report(&fc), "the comparison cannot see another seed");
}
