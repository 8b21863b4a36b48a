//! The real binary on real arguments.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;
use assert_cmd::Command;
use common::refuses;
use std::fs;
use std::path::Path;

fn gridmap() -> Command {
    common::gridmap_bin()
}

fn json(args: &[&str]) -> serde_json::Value {
    common::gridmap_json(args)
}

#[test]
fn json_summary_has_the_promised_keys_and_consistent_counts() {
    let v = json(&["--modes", "5", "--spacing", "5um"]);
    for key in [
        "modes",
        "grid",
        "points",
        "interior",
        "boundary",
        "outside",
        "degenerate",
        "controllable",
        "percent",
        "hull",
        "backend",
        "elapsed_ms",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["modes"], serde_json::json!([1, 2, 3, 4, 5]));
    assert_eq!(v["grid"], serde_json::json!([159, 159]));
    assert_eq!(v["points"], 25_281);
    assert_eq!(v["backend"]["kind"], "cpu");
    assert_eq!(v["hull"], "strict");
    let sum: u64 = ["interior", "boundary", "outside", "degenerate"]
        .iter()
        .map(|k| v[k].as_u64().unwrap())
        .sum();
    assert_eq!(sum, 25_281);
    assert_eq!(v["controllable"], v["interior"]);
    let closed = json(&["--modes", "5", "--hull", "closed"]);
    assert_eq!(
        closed["controllable"].as_u64().unwrap(),
        v["interior"].as_u64().unwrap() + v["boundary"].as_u64().unwrap()
    );
    assert!(closed["percent"].as_f64().unwrap() > v["percent"].as_f64().unwrap());
}

#[test]
fn mode_set_and_units_are_equivalent_spellings() {
    let a = json(&["--modes", "5"]);
    for args in [
        vec!["--mode-set", "1-5"],
        vec!["--mode-set", "5,4,1-3"],
        vec!["--spacing", "0.005mm"],
        vec!["--spacing", "5\u{b5}m"],
        vec!["--spacing", "5e-6m", "--height", "0.8mm"],
    ] {
        let b = json(&args);
        for key in ["interior", "boundary", "outside", "degenerate"] {
            assert_eq!(a[key], b[key], "{args:?}: {key}");
        }
    }
    let odd = json(&["--mode-set", "1,3,5-9"]);
    assert_eq!(odd["modes"], serde_json::json!([1, 3, 5, 6, 7, 8, 9]));
    assert_ne!(odd["interior"], a["interior"]);
}

#[test]
fn modes_table_matches_single_runs() {
    let table = {
        let out = gridmap()
            .args(["modes", "--from", "1", "--to", "12", "--json"])
            .output()
            .unwrap();
        assert!(out.status.success());
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let rows = table["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    for n in [1usize, 3, 5, 10, 12] {
        let single = json(&["--modes", &n.to_string()]);
        for key in ["interior", "boundary", "outside", "degenerate"] {
            assert_eq!(rows[n - 1][key], single[key], "N {n} {key}");
        }
    }
    // The first N reaching 80 % is the first row whose percentage does.
    let first = rows
        .iter()
        .find(|r| r["percent"].as_f64().unwrap() >= 80.0)
        .map(|r| r["modes"].clone());
    assert_eq!(table["first_reaching_target"], first.unwrap_or(serde_json::Value::Null));
    let text = String::from_utf8(gridmap().args(["modes", "--to", "12"]).output().unwrap().stdout).unwrap();
    assert!(text.contains("smallest N reaching 80 %"), "{text}");
}

#[test]
fn png_csv_and_raw_outputs_agree_with_the_counts() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    let raw = dir.path().join("raw.png");
    let csv = dir.path().join("cells.csv");
    let v = json(&[
        "--modes",
        "5",
        "-o",
        png.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let fig = image::open(&png).unwrap().to_rgb8();
    assert!(fig.width() >= 800 && fig.height() >= 800);
    let text = fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x1_um,x2_um,class"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 25_281);
    for class in ["interior", "boundary", "outside", "degenerate"] {
        assert_eq!(
            rows.iter().filter(|r| r[2] == class).count() as u64,
            v[class].as_u64().unwrap(),
            "{class}"
        );
    }
    assert_eq!(rows[0], vec!["5", "5", "degenerate"]);
    assert_eq!(rows[25_280], vec!["795", "795", "degenerate"]);

    gridmap()
        .args(["--modes", "5", "-o", raw.to_str().unwrap(), "--raw"])
        .assert()
        .success();
    let img = image::open(&raw).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (159, 159));
    // Pixel (col, row) shows cell (x1 = col + 1, x2 = 159 - row): origin bottom-left.
    let colour = |class: &str| match class {
        "interior" => [46u8, 160, 67],
        "degenerate" => [40, 70, 160],
        _ => [214, 39, 40],
    };
    for r in rows.iter().step_by(97) {
        let (x1, x2): (f64, f64) = (r[0].parse().unwrap(), r[1].parse().unwrap());
        let (col, row) = ((x1 / 5.0) as u32 - 1, 159 - (x2 / 5.0) as u32);
        assert_eq!(img.get_pixel(col, row).0, colour(r[2]), "cell {r:?}");
    }
}

#[test]
fn human_summary_names_grid_and_percentages() {
    let out = gridmap().args(["--modes", "5", "--spacing", "5um"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("159 x 159"), "{text}");
    assert!(text.contains("closed 58.42 %"), "{text}");
}

#[test]
fn help_lists_defaults_with_units() {
    let out = gridmap().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for s in [
        "[default: 5um]",
        "[default: 800um]",
        "Default: 1 um and 2 um",
        "[default: 0.17]",
        "J/m^3",
        "Pa s",
        "[default: strict]",
    ] {
        assert!(text.contains(s), "--help lacks {s}:\n{text}");
    }
}

#[test]
fn bad_input_is_refused_with_one_line_and_exit_2() {
    refuses(&["--modes", "0"], "--modes");
    refuses(&["--modes", "-3"], "-3");
    refuses(&["--modes", "five"], "five");
    refuses(&["--spacing", "0um"], "--spacing");
    refuses(&["--spacing", "900um"], "not inside the channel");
    refuses(&["--spacing", "5"], "no unit");
    refuses(&["--spacing", "5parsec"], "parsec");
    refuses(&["--height", "-1mm"], "--height");
    refuses(&["--radii", "1um"], "--radii");
    refuses(&["--radii", "0um,2um"], "positive");
    refuses(&["--contrast", "nan"], "--contrast");
    refuses(&["--contrast", "0"], "--contrast");
    refuses(&["--energy", "1,2"], "--energy");
    refuses(&["--energy", "-1"], "--energy");
    refuses(&["--viscosity", "0"], "--viscosity");
    refuses(&["--mode-set", "3-1"], "backwards");
    refuses(&["--mode-set", "0,1"], "--mode-set");
    refuses(&["--modes", "3", "--mode-set", "1,2"], "cannot be used with");
    refuses(&["--hull", "open"], "open");
    refuses(&["--spacing", "0.003um"], "memory");
    refuses(&["--spacing", "1pm"], "--spacing");
    // Counts only, but far too many cells to finish.
    let out = gridmap().args(["--spacing", "1nm"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cells a run may take"));
}

#[test]
fn output_in_a_missing_folder_is_refused_before_work() {
    let out = gridmap()
        .args(["--modes", "5", "-o", "/no/such/folder/map.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--output") && err.contains("does not exist"), "{err}");
    let out = gridmap().args(["--csv", "/no/such/folder/cells.csv"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_failed_run_leaves_the_old_file_alone() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("map.png");
    fs::write(&png, b"previous map").unwrap();
    let out = gridmap().args(["--spacing", "5", "-o"]).arg(&png).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(fs::read(&png).unwrap(), b"previous map");
    gridmap().arg("-o").arg(&png).assert().success();
    assert!(image::open(&png).is_ok());
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "temporary files left");
    assert!(!Path::new(&format!("{}.tmp", png.display())).exists());
}

#[test]
fn a_run_killed_mid_write_leaves_the_old_file() {
    // A 1999 x 1999 grid: a CSV of about 4 M rows. Deterministic: wait until the temporary
    // file exists (the write has begun), freeze the run (SIGSTOP), check that it is caught
    // mid-write (temporary present, target untouched), then kill it (SIGKILL, which no
    // handler can catch) and check the target again.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cells.csv");
    fs::write(&csv, b"old table\n").unwrap();
    let exe = assert_cmd::cargo::cargo_bin("gridmap");
    let signal = |sig: &str, pid: u32| {
        let ok = std::process::Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {sig} {pid}");
    };
    let mut caught = 0;
    for _ in 0..3 {
        let mut child = std::process::Command::new(&exe)
            .args(["--spacing", "0.4um", "--csv"])
            .arg(&csv)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let tmp = dir.path().join(format!(".cells.csv.gridmap-tmp-{}", child.id()));
        let t0 = std::time::Instant::now();
        while !tmp.exists() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "the run ended before its temporary appeared"
            );
            assert!(t0.elapsed().as_secs() < 120, "no temporary after two minutes");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        signal("-STOP", child.id());
        let mid_write = tmp.exists();
        assert_eq!(
            fs::read(&csv).unwrap(),
            b"old table\n",
            "the target changed before the rename"
        );
        let _ = child.kill();
        let status = child.wait().unwrap();
        assert!(!status.success());
        if mid_write {
            // Frozen and killed with the temporary still there: the rename never ran.
            assert_eq!(fs::read(&csv).unwrap(), b"old table\n", "the kill changed the target");
            fs::remove_file(&tmp).unwrap();
            caught += 1;
        } else {
            // No temporary at the freeze: either the rename ran between the check and the
            // freeze (a whole new table), or what the loop saw was the writability probe of the
            // preflight check, which has the same name and is removed at once, and the freeze
            // came before the write began (the old table, untouched). Either way nothing is lost.
            let lines = fs::read_to_string(&csv).unwrap().lines().count();
            assert!(
                lines == 1 + 1999 * 1999 || fs::read(&csv).unwrap() == b"old table\n",
                "{lines} lines"
            );
            fs::write(&csv, b"old table\n").unwrap();
        }
    }
    assert!(caught >= 1, "no run was caught mid-write");
}

/// Whether a GPU adapter opens here (GRIDMAP_REQUIRE_GPU=1 makes its absence a failure).
fn gpu_available() -> bool {
    let out = gridmap().args(["adapters", "--json"]).output().unwrap();
    assert!(out.status.success());
    let list: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    if list.is_empty() && std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1") {
        panic!("GRIDMAP_REQUIRE_GPU=1 but `gridmap adapters` lists none");
    }
    for a in &list {
        for key in [
            "name",
            "backend",
            "device_type",
            "shader_f64",
            "max_storage_buffer_binding_size",
        ] {
            assert!(a.get(key).is_some(), "adapter entry lacks {key}: {a}");
        }
    }
    if list.is_empty() {
        {
            use std::io::Write;
            // Straight to stderr: the test harness captures eprintln!, and a skip must show.
            let _ = writeln!(std::io::stderr(), "SKIPPED: no GPU adapter");
        }
    }
    !list.is_empty()
}

#[test]
fn backend_options_go_before_or_after_a_gpu_command_and_are_reported() {
    let cpu = json(&["--backend", "cpu", "--modes", "5"]);
    assert_eq!(cpu["backend"]["kind"], "cpu");
    // The backend options go before or after a subcommand with a GPU kernel (`modes` has
    // none and takes none: tests/cli_contract.rs).
    for args in [
        vec!["--backend", "cpu", "wendel", "--samples", "10"],
        vec!["wendel", "--samples", "10", "--backend", "cpu"],
    ] {
        gridmap().args(&args).assert().success();
    }
    // auto on a small job stays on the CPU and says why, on one line of stderr.
    let out = gridmap().args(["--modes", "5", "--json"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("note: backend cpu (auto:"), "{err}");
    if !gpu_available() {
        let out = gridmap().args(["--backend", "gpu", "--json"]).output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: --backend gpu:"));
        return;
    }
    let gpu = json(&["--backend", "gpu", "--modes", "5"]);
    assert_eq!(gpu["backend"]["kind"], "gpu");
    assert!(gpu["backend"]["adapter"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(gpu["backend"]["device_type"].is_string());
    for key in ["interior", "boundary", "outside", "degenerate"] {
        assert_eq!(gpu[key], cpu[key], "{key}");
    }
    // An adapter that does not exist: gpu fails naming what exists, auto falls back.
    let out = gridmap()
        .args(["--backend", "gpu", "--adapter", "no-such-adapter"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-adapter") && err.contains("found:"), "{err}");
    let out = gridmap()
        .args(["--adapter", "no-such-adapter", "--spacing", "1um", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("backend cpu (auto:"));
}

#[test]
fn gpu_map_png_equals_cpu_map_png() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("cpu.png"), dir.path().join("gpu.png"));
    gridmap()
        .args(["--modes", "7", "--backend", "cpu", "--raw", "-o"])
        .arg(&a)
        .assert()
        .success();
    gridmap()
        .args(["--modes", "7", "--backend", "gpu", "--raw", "-o"])
        .arg(&b)
        .assert()
        .success();
    assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
}

#[test]
fn negative_control_png_parity_sees_the_boundary_cells() {
    // The byte comparison above must see a few cells change colour: strict and closed maps
    // differ only in the boundary cells (green under closed).
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("strict.png"), dir.path().join("closed.png"));
    for (hull, path) in [("strict", &a), ("closed", &b)] {
        gridmap()
            .args(["--modes", "7", "--backend", "cpu", "--raw", "--hull", hull, "-o"])
            .arg(path)
            .assert()
            .success();
    }
    assert_ne!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
    let (ia, ib) = (image::open(&a).unwrap().to_rgb8(), image::open(&b).unwrap().to_rgb8());
    let changed = ia.pixels().zip(ib.pixels()).filter(|(p, q)| p != q).count() as u64;
    let v = json(&["--modes", "7"]);
    assert_eq!(changed, v["boundary"].as_u64().unwrap());
}

#[test]
fn map_options_with_a_subcommand_are_refused() {
    let out = gridmap().args(["--modes", "3", "modes"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--modes belongs to the map command"), "{err}");
}

/// The backends `GRIDMAP_GPU_ADAPTERS` names that `gridmap adapters` must list (CI: vulkan and
/// gl), or every backend listed.
fn listed_backends() -> Vec<String> {
    let out = gridmap().args(["adapters", "--json"]).output().unwrap();
    let list: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let have: Vec<String> = list
        .iter()
        .map(|a| a["backend"].as_str().unwrap().to_string())
        .collect();
    if std::env::var("GRIDMAP_REQUIRE_GPU").as_deref() == Ok("1")
        && let Ok(names) = std::env::var("GRIDMAP_GPU_ADAPTERS")
    {
        for f in names.split(',') {
            let backend = f.split(':').next().unwrap().trim();
            assert!(
                have.iter().any(|b| b == backend),
                "`gridmap adapters` lists no {backend} adapter: {have:?}"
            );
        }
    }
    have
}

#[test]
fn adapter_names_a_backend_and_the_json_names_it() {
    // docs/maps.md and docs/gpu.md: `--adapter gl` takes the GL adapter; the JSON `backend` names
    // the wgpu backend, and the paper grid's counts come out on each (the GL one in f32).
    let backends = listed_backends();
    if backends.is_empty() {
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "SKIPPED: no GPU adapter");
        return;
    }
    for b in ["vulkan", "gl", "metal", "dx12"] {
        if !backends.iter().any(|x| x == b) {
            continue;
        }
        let v = json(&["--backend", "gpu", "--adapter", b, "--modes", "5"]);
        assert_eq!(v["backend"]["wgpu_backend"], b, "{}", v["backend"]);
        assert_eq!(v["interior"], 14_696, "--adapter {b}");
        if b == "gl" {
            assert_eq!(v["backend"]["precision"], "f32");
        }
    }
    // Negative control: a backend that is not here is refused, naming what is.
    let absent = ["metal", "dx12", "vulkan", "gl"]
        .into_iter()
        .find(|b| !backends.iter().any(|x| x == b));
    if let Some(b) = absent {
        let out = gridmap()
            .args(["--backend", "gpu", "--adapter", b, "--modes", "5"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("'{b}'")) && err.contains("found:"), "{err}");
    }
}
