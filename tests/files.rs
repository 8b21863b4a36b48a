//! The command line's contract on files (issue 13), through the real binary: interrupted
//! runs leave no temporary file and the old output untouched; FIFOs and symbolic links are
//! written, not replaced; sweep parts whose rows disagree with their header are refused.
//! Everything happens inside each test's own temporary folder.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]
#![cfg(unix)]

use nix::sys::signal::{Signal, kill};
use nix::sys::stat::Mode;
use nix::unistd::{Pid, mkfifo};
use std::fs;
use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn gridmap() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gridmap"))
}

fn temporaries(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".gridmap-tmp-"))
        .collect()
}

/// Waits for `child` at most `limit`; kills it and fails past that.
fn wait_at_most(child: &mut std::process::Child, limit: Duration) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("gridmap did not exit within {limit:?} of the signal");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A map whose cell table is large enough to be still being written when the signal comes:
/// 0.25 um over 800 um is 3199^2 = 10.2 M cells, about 210 MB of CSV (see the report of
/// issue 13 for the timings). The signal is sent as soon as the temporary has data, a few
/// milliseconds into a write of seconds.
const SPACING: &str = "0.25um";

fn interrupted_csv_leaves_the_old_file_and_no_temporary(signal: Signal, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("big.csv");
    let old = b"x1_um,x2_um,class\n1,2,interior\n".to_vec();
    fs::write(&csv, &old).unwrap();
    let log = dir.path().join("stderr.txt");
    let mut child = gridmap()
        .args(["--spacing", SPACING, "--csv"])
        .arg(&csv)
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    // Until the temporary holds data: the table is being written (the empty probe that the
    // output check makes and removes at once is not it).
    let start = Instant::now();
    let seen = loop {
        let growing = fs::read_dir(dir.path()).unwrap().find_map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let len = e.metadata().map(|m| m.len()).unwrap_or(0);
            (name.contains(".gridmap-tmp-") && len > 0).then_some((name, len))
        });
        if let Some(found) = growing {
            break found;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!(
                "gridmap ended ({status}) before its temporary file had data: {}",
                fs::read_to_string(&log).unwrap_or_default()
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no temporary file after 300 s"
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    kill(Pid::from_raw(child.id() as i32), signal).unwrap();
    let status = wait_at_most(&mut child, Duration::from_secs(30));
    let stderr = fs::read_to_string(&log).unwrap_or_default();
    // A run that finished before the signal exits 0 and replaces big.csv: both fail here.
    assert_eq!(
        status.code(),
        Some(code),
        "{signal:?} while writing ({} had {} bytes): {status}; {stderr}",
        seen.0,
        seen.1
    );
    assert_eq!(temporaries(dir.path()), Vec::<String>::new(), "temporary left behind");
    assert_eq!(fs::read(&csv).unwrap(), old, "the old big.csv was changed");
}

#[test]
fn sigint_while_writing_a_large_csv_removes_the_temporary_and_exits_130() {
    interrupted_csv_leaves_the_old_file_and_no_temporary(Signal::SIGINT, 130);
}

#[test]
fn sigterm_while_writing_a_large_csv_removes_the_temporary_and_exits_143() {
    interrupted_csv_leaves_the_old_file_and_no_temporary(Signal::SIGTERM, 143);
}

/// The same cell table, written to a regular file, for comparison with what went elsewhere.
fn small_map_csv(dir: &Path) -> Vec<u8> {
    let plain = dir.join("plain.csv");
    let out = gridmap()
        .args(["--spacing", "50um", "--csv"])
        .arg(&plain)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = fs::read(&plain).unwrap();
    fs::remove_file(&plain).unwrap();
    bytes
}

#[test]
fn a_fifo_output_is_streamed_to_its_reader_and_stays_a_fifo() {
    let dir = tempfile::tempdir().unwrap();
    let expected = small_map_csv(dir.path());
    assert!(expected.len() > 1000);
    let fifo = dir.path().join("cells.csv");
    mkfifo(&fifo, Mode::S_IRUSR | Mode::S_IWUSR).unwrap();
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut got = Vec::new();
            fs::File::open(&fifo).unwrap().read_to_end(&mut got).unwrap();
            got
        })
    };
    let mut child = gridmap()
        .args(["--spacing", "50um", "--csv"])
        .arg(&fifo)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = wait_at_most(&mut child, Duration::from_secs(120));
    assert!(status.success(), "{status}");
    assert_eq!(reader.join().unwrap(), expected);
    assert!(
        fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(),
        "the FIFO was replaced"
    );
    assert_eq!(temporaries(dir.path()), Vec::<String>::new());
}

#[test]
fn a_symlinked_output_writes_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let expected = small_map_csv(d);
    fs::create_dir(d.join("real")).unwrap();
    fs::write(d.join("real/cells.csv"), b"old").unwrap();
    let link = d.join("cells.csv");
    std::os::unix::fs::symlink("real/cells.csv", &link).unwrap();
    let out = gridmap()
        .args(["--spacing", "50um", "--csv"])
        .arg(&link)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        fs::symlink_metadata(&link).unwrap().file_type().is_symlink(),
        "the link was replaced"
    );
    assert_eq!(fs::read(d.join("real/cells.csv")).unwrap(), expected);
    assert_eq!(temporaries(d), Vec::<String>::new());
    assert_eq!(temporaries(&d.join("real")), Vec::<String>::new());
}

// ---- merge: every part's rows checked against its header -------------------------------

const SWEEP: [&str; 9] = [
    "sweep",
    "--particles",
    "2-3",
    "--modes",
    "3-5",
    "--samples",
    "40",
    "--seed",
    "4",
];

/// Parts 1/2 and 2/2 of a small sweep, written by the binary.
fn parts(dir: &Path) -> Vec<PathBuf> {
    (1..=2)
        .map(|k| {
            let path = dir.join(format!("part{k}.json"));
            let out = gridmap()
                .args(SWEEP)
                .args(["--shard", &format!("{k}/2"), "-o"])
                .arg(&path)
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            path
        })
        .collect()
}

fn merge(dir: &Path, parts: &[PathBuf]) -> (Option<i32>, String, PathBuf) {
    let target = dir.join("merged.json");
    let out = gridmap()
        .arg("merge")
        .args(parts)
        .arg("-o")
        .arg(&target)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        target,
    )
}

fn edit(path: &Path, change: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap();
    change(&mut v);
    fs::write(path, serde_json::to_string(&v).unwrap()).unwrap();
}

/// A broken part: what is wrong, the edit that breaks it, and the error expected.
type Case = (&'static str, fn(&mut serde_json::Value), &'static str);

#[test]
fn parts_whose_rows_disagree_with_their_header_are_refused_by_name_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = parts(d);
    // Negative control: the parts as written merge.
    let (code, err, target) = merge(d, &good);
    assert_eq!(code, Some(0), "{err}");
    assert!(target.exists());
    fs::remove_file(&target).unwrap();
    // Row 0 of part 2 is (p = 2, N = 3), 20 samples (40 split in two).
    let cases: [Case; 4] = [
        (
            // More controllable samples than samples: merge panicked here before (exit 101).
            "controllable > samples",
            |v| v["counts"][0][3] = serde_json::json!(25),
            "row (p = 2, N = 3) counts 25 controllable of only 20 samples",
        ),
        (
            "samples disagree with the header",
            |v| v["counts"][0][2] = serde_json::json!(19),
            "row (p = 2, N = 3) has 19 samples, but part 2/2 of a 40-sample sweep has 20",
        ),
        (
            "a row missing",
            |v| {
                v["counts"].as_array_mut().unwrap().pop();
            },
            "has 5 rows, but a sweep over p = 2..3, N = 3..5 has 6",
        ),
        (
            "a row for another cell",
            |v| v["counts"][1][1] = serde_json::json!(7),
            "row 1 is (p = 2, N = 7), expected (p = 2, N = 4)",
        ),
    ];
    for (what, change, needle) in cases {
        let bad = d.join("bad.json");
        fs::copy(&good[1], &bad).unwrap();
        edit(&bad, change);
        let (code, err, target) = merge(d, &[good[0].clone(), bad.clone()]);
        assert_eq!(code, Some(2), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: not one line: {err}");
        assert!(err.starts_with("error:"), "{what}: {err}");
        assert!(
            err.contains(&bad.display().to_string()),
            "{what}: does not name the part: {err}"
        );
        assert!(err.contains(needle), "{what}: {err} lacks {needle}");
        assert!(!target.exists(), "{what}: merged anyway");
    }
}

#[test]
fn help_and_version_into_a_full_disk_fail() {
    // Issue 29, item 11: `gridmap --help > /dev/full` used to exit 0.
    if !std::path::Path::new("/dev/full").exists() {
        eprintln!("SKIPPED: no /dev/full on this system");
        return;
    }
    for flag in ["--help", "--version"] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridmap"))
            .arg(flag)
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{flag}: {err}");
        assert!(
            err.starts_with("error: writing to standard output failed"),
            "{flag}: {err}"
        );
        // Control: the same into /dev/null succeeds.
        let null = std::fs::OpenOptions::new().write(true).open("/dev/null").unwrap();
        let ok = std::process::Command::new(env!("CARGO_BIN_EXE_gridmap"))
            .arg(flag)
            .stdout(null)
            .output()
            .unwrap();
        assert_eq!(ok.status.code(), Some(0), "{flag} into /dev/null");
    }
}
