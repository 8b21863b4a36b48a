//! The command line's contract under bad input (issue 13): every refusal is exit 2 with one
//! `error:` line that names the flag and echoes the value as typed, written before any work,
//! and options a command cannot honour are refused, not ignored.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

mod common;

use common::{gridmap_bin as gridmap, gridmap_json as json};
use std::fs;

/// Runs `args`, expects exit 2 and one `error:` line starting with `prefix`; returns it.
fn refused(args: &[&str], prefix: &str) -> String {
    let out = gridmap().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with(prefix), "{args:?}: wanted '{prefix}...', got {err}");
    assert!(
        out.stdout.is_empty(),
        "{args:?} printed {:?}",
        String::from_utf8_lossy(&out.stdout)
    );
    err
}

#[test]
fn missing_required_arguments_are_named_with_the_usage_line() {
    for (args, missing) in [
        (vec!["trajectory"], "--from"),
        (vec!["potential"], "--output"),
        (vec!["hull"], "--at"),
        (vec!["merge", "a.json"], "--output"),
        (vec!["sweep", "--shard", "1/3"], "--output"),
        (vec!["--raw"], "--output"),
    ] {
        let out = gridmap().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(missing), "{args:?}: {missing} not named in {err}");
        assert!(err.contains("Usage:"), "{args:?}: no usage line in {err}");
    }
}

#[test]
fn the_flag_named_is_the_flag_at_fault() {
    // The height, not the spacing, is negative.
    refused(&["sweep", "--height", "-1um"], "error: --height -1um:");
    refused(&["--height", "-800um"], "error: --height -800um:");
    refused(&["modes", "--height", "0um"], "error: --height 0um:");
    // Negative control: a bad spacing is still the spacing's.
    refused(&["sweep", "--spacing", "-5um"], "error: --spacing -5um:");
}

#[test]
fn the_value_echoed_is_the_value_typed() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("t.png");
    let p = png.to_str().unwrap();
    let err = refused(
        &["trajectory", "--from", "1/6,1/6,1/3", "--schedule", "1:1s", "-o", p],
        "error: --output ",
    );
    assert!(err.contains(p) && err.contains("got 3"), "{err}");
    let err = refused(&["hull", "--at", "0.3"], "error: --at 0.3:");
    assert!(err.contains("got 1 coordinates"), "{err}");
    refused(
        &[
            "trajectory",
            "--from",
            "0.2,0.3",
            "--from",
            "0.1,0.2,0.3",
            "--schedule",
            "1:1s",
        ],
        "error: --from 0.1,0.2,0.3:",
    );
    refused(
        &[
            "trajectory",
            "--from",
            "0.2,0.3",
            "--from",
            "0.1,0.2",
            "--from",
            "0.4,0.4",
            "--schedule",
            "1:1s",
            "--schedule",
            "2:1s",
        ],
        "error: --schedule 1:1s 2:1s:",
    );
    refused(&["--spacing", "1e-30m"], "error: --spacing 1e-30m:");
    let err = refused(
        &["trajectory", "--from", "200,1/4", "--schedule", "1:1s"],
        "error: --from 200,1/4:",
    );
    assert!(err.contains("a length needs its unit, e.g. 200um"), "{err}");
    refused(&["sweep", "--height", "-0.8mm"], "error: --height -0.8mm:");
    let err = refused(
        &["--particles", "3", "--spacing", "100um", "-o", p, "--raw"],
        "error: --raw with --particles 3:",
    );
    assert!(!png.exists(), "{err}");
}

#[test]
fn options_a_command_cannot_honour_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let part = dir.path().join("p.json");
    let csv = dir.path().join("p.csv");
    let (part_s, csv_s) = (part.to_str().unwrap(), csv.to_str().unwrap());
    let base = [
        "sweep",
        "--particles",
        "2",
        "--modes",
        "3",
        "--samples",
        "30",
        "--shard",
        "1/3",
        "-o",
        part_s,
    ];
    let mut with_csv = base.to_vec();
    with_csv.extend(["--csv", csv_s]);
    refused(&with_csv, "error: --csv with --shard 1/3:");
    let mut with_json = base.to_vec();
    with_json.push("--json");
    refused(&with_json, "error: --json with --shard 1/3:");
    assert!(!part.exists() && !csv.exists());
    // Negative control: the part alone is written.
    let out = gridmap().args(base).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(part.exists());

    for cmd in [
        vec!["authority", "--modes", "3", "--spacing", "100um"],
        vec!["graph", "--modes", "3"],
        vec!["modes", "--to", "3"],
        vec!["hull", "--at", "0.3,0.2"],
        vec!["potential", "-o", csv_s],
        vec!["trajectory", "--from", "0.2,0.3", "--schedule", "1:1s"],
    ] {
        let mut args = vec!["--backend", "gpu"];
        args.extend(&cmd);
        let err = refused(&args, "error: --backend gpu:");
        assert!(err.contains("no GPU kernel"), "{err}");
    }
    let err = refused(
        &["--adapter", "nvidia", "graph", "--modes", "3"],
        "error: --adapter nvidia:",
    );
    assert!(err.contains("no GPU kernel"), "{err}");
    // Negative control: the same command runs (on the CPU) without the backend flags, which
    // it does not take at all (issue 29 item 8: `--backend cpu graph` is refused too).
    let v = json(&["graph", "--modes", "3"]);
    assert!(v["vertex_count"].as_u64().unwrap() > 0);
}

#[test]
fn extreme_constants_are_refused_naming_the_range() {
    for (flag, value) in [
        ("--viscosity", "1e-200"),
        ("--viscosity", "1e9"),
        ("--energy", "1e-200"),
        ("--energy", "1e12"),
        ("--contrast", "1e-9"),
        ("--radii", "0.5nm,2um"),
    ] {
        let err = refused(
            &["authority", "--modes", "5", "--spacing", "100um", flag, value],
            &format!("error: {flag} "),
        );
        assert!(err.contains("physical range"), "{flag} {value}: {err}");
    }
    refused(
        &["hull", "--at", "0.3,0.2", "--viscosity", "1e-300"],
        "error: --viscosity ",
    );
    // Inside the range the verdict does not move (the invariance of DESIGN.md section 2):
    // the strict count is the map's whatever the constants.
    let base = json(&["authority", "--modes", "5"]);
    for (flag, value) in [("--viscosity", "1e-6"), ("--viscosity", "1e3"), ("--energy", "1e6")] {
        let v = json(&["authority", "--modes", "5", flag, value]);
        assert_eq!(v["controllable"], base["controllable"], "{flag} {value}");
        assert!(v["max_um_per_s"].as_f64().unwrap().is_finite(), "{flag} {value}");
    }
    assert_eq!(base["controllable"], 14_696);
}

#[test]
fn durations_are_capped_and_nothing_controllable_has_no_location() {
    // A value parser's refusal: clap's line names the flag and the value.
    let err = refused(
        &["trajectory", "--from", "0.2,0.3", "--schedule", "1:1e300s"],
        "error: ",
    );
    assert!(
        err.contains("--schedule") && err.contains("1:1e300s") && err.contains("longer than a year"),
        "{err}"
    );
    let v = json(&["authority", "--modes", "2", "--spacing", "20um"]);
    assert_eq!(v["controllable"], 0);
    assert!(v["argmax_um"].is_null(), "{v}");
    let out = gridmap()
        .args(["authority", "--modes", "2", "--spacing", "20um"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("no cell is locally controllable") && !text.contains(" at ("),
        "{text}"
    );
}

#[test]
fn messages_say_what_they_mean() {
    let out = gridmap()
        .args(["modes", "--from", "6", "--to", "12", "--target", "50"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("(of N = 6..12)"), "{text}");
    let out = gridmap()
        .args(["graph", "--modes", "9", "--paper-edges"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("2 paper") && text.contains("2 of the paper's four edges were already there"),
        "{text}"
    );
}

#[test]
fn merge_says_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    for k in 1..=2 {
        let out = gridmap()
            .args(["sweep", "--particles", "2", "--modes", "3", "--samples", "20"])
            .args(["--shard", &format!("{k}/2"), "-o", &path(&format!("p{k}.json"))])
            .output()
            .unwrap();
        assert!(out.status.success());
    }
    let out = gridmap()
        .args(["merge", &path("p1.json"), &path("p2.json"), "-o", &path("m.json")])
        .args(["--csv", &path("m.csv"), "--plot", &path("m.png")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for f in ["m.json", "m.csv", "m.png"] {
        assert!(text.contains(&format!("wrote {}", path(f))), "{f}: {text}");
        assert!(fs::metadata(path(f)).is_ok(), "{f}");
    }
}

#[test]
fn a_closed_stdout_ends_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    for args in [
        vec!["sweep", "--particles", "2-4", "--modes", "2-20", "--samples", "200"],
        vec!["graph", "--json", "--switching", "--modes", "12"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gridmap"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Read a little, as `head -c 50` does, then close the pipe.
        let mut first = Vec::new();
        let mut reader = BufReader::new(child.stdout.take().unwrap());
        reader.read_until(b',', &mut first).unwrap();
        drop(reader);
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!first.is_empty());
    }
}

#[test]
fn a_full_stdout_is_one_error_line() {
    // A device node of our own with /dev/full's numbers (1, 7), in the test's folder: the
    // real /dev is not touched. Needs root (CI runs as root); elsewhere this says so.
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let made = std::process::Command::new("mknod")
        .arg(&full)
        .args(["c", "1", "7"])
        .status()
        .is_ok_and(|s| s.success());
    if !made {
        eprintln!("SKIPPED: cannot make a device node here (not root)");
        return;
    }
    let sink = fs::OpenOptions::new().write(true).open(&full).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gridmap"))
        .args(["--modes", "5", "--backend", "cpu"])
        .stdout(sink)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.starts_with("error: writing to standard output failed"), "{err}");
}

#[test]
fn outputs_are_checked_together_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    // Two outputs on one path: both flags named.
    let err = refused(&["-o", &path("same.png"), "--csv", &path("same.png")], "error: --csv ");
    assert!(err.contains("--output"), "{err}");
    // An unwritable output is refused before the work, and the good one is not written.
    let err = refused(
        &["-o", &path("good.png"), "--csv", "/proc/x.csv"],
        "error: --csv /proc/x.csv:",
    );
    assert!(!std::path::Path::new(&path("good.png")).exists(), "{err}");
    // A table larger than the free space of its file system (about 1.7 TB).
    let err = refused(&["--spacing", "0.003um", "--csv", &path("big.csv")], "error: --csv ");
    assert!(err.contains("free"), "{err}");
    // merge refuses to overwrite its own parts, by any name.
    for k in 1..=2 {
        let out = gridmap()
            .args(["sweep", "--particles", "2", "--modes", "3", "--samples", "20"])
            .args(["--shard", &format!("{k}/2"), "-o", &path(&format!("a{k}.json"))])
            .output()
            .unwrap();
        assert!(out.status.success());
    }
    let before = fs::read(path("a1.json")).unwrap();
    let other_name = format!("{}/./a1.json", dir.path().display());
    for (flag, target) in [("-o", path("a1.json")), ("-o", other_name), ("--csv", path("a2.json"))] {
        let mut args = vec!["merge".to_string(), path("a1.json"), path("a2.json")];
        if flag == "--csv" {
            args.extend(["-o".into(), path("m.json")]);
        }
        args.extend([flag.to_string(), target]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let err = refused(&args, "error: ");
        assert!(err.contains("is also the input PARTS"), "{err}");
    }
    assert_eq!(fs::read(path("a1.json")).unwrap(), before);
    // bench --peer-path is checked before the benchmarks run.
    refused(
        &["bench", "--peer", "--peer-path", &path("no-such.py")],
        "error: --peer-path ",
    );
}

#[test]
fn a_step_held_for_no_time_is_one_row() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out = gridmap()
        .args(["trajectory", "--from", "0.2,0.3", "--schedule", "1:0s,2:1s", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = fs::read_to_string(&csv).unwrap();
    let segment = |k: &str| text.lines().filter(|l| l.starts_with(&format!("1,{k},"))).count();
    assert_eq!(segment("1"), 1, "{text}");
    assert_eq!(segment("2"), 400);
}

/// The subcommands `gridmap --help` lists (without `help`), and for each nested group its own.
fn subcommands(path: &[&str]) -> Vec<Vec<String>> {
    let mut args: Vec<&str> = path.to_vec();
    args.push("--help");
    let out = gridmap().args(&args).output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    let mut found = Vec::new();
    let mut inside = false;
    for line in help.lines() {
        if line.starts_with("Commands:") {
            inside = true;
            continue;
        }
        if inside {
            let Some(name) = line.strip_prefix("  ").and_then(|l| l.split_whitespace().next()) else {
                break;
            };
            if line.starts_with("   ") || name == "help" {
                continue;
            }
            let mut here: Vec<String> = path.iter().map(|s| s.to_string()).collect();
            here.push(name.to_string());
            let borrowed: Vec<&str> = here.iter().map(String::as_str).collect();
            let nested = subcommands(&borrowed);
            if nested.is_empty() {
                found.push(here);
            } else {
                found.extend(nested);
            }
        }
    }
    found
}

/// `--flag <VALUE>` of every option a command's help lists: (flag, value name).
fn value_flags(command: &[String]) -> Vec<(String, String)> {
    let out = gridmap().args(command).arg("--help").output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    help.lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.strip_prefix("-o, ").or_else(|| l.strip_prefix("-q, ")).unwrap_or(l);
            let rest = l.strip_prefix("--")?;
            let (flag, rest) = rest.split_once(' ')?;
            let value = rest.strip_prefix('<')?.split('>').next()?;
            Some((format!("--{flag}"), value.to_string()))
        })
        .collect()
}

/// Issue 29 item 8: the commands without a GPU kernel do not offer --backend, --adapter or
/// --nd-layout in their help, and refuse them, before or after their name, with one line
/// naming the flag and the value; the GPU commands offer and take them.
#[test]
fn cpu_only_commands_neither_offer_nor_take_the_backend_flags() {
    let gpu_commands = ["sweep", "wendel", "bench", "reproduce", "serve"];
    let all = subcommands(&[]);
    assert!(all.len() >= 15, "{all:?}");
    let backend_flags = ["--backend", "--adapter", "--nd-layout"];
    for command in &all {
        let flags: Vec<String> = value_flags(command).into_iter().map(|(f, _)| f).collect();
        let gpu = gpu_commands.contains(&command[0].as_str());
        for flag in backend_flags {
            assert_eq!(flags.iter().any(|f| f == flag), gpu, "{command:?} --help and {flag}");
        }
        if gpu {
            continue;
        }
        let name = command.join(" ");
        let top = command[0].as_str();
        for (flag, value) in [
            ("--adapter", "nvidia"),
            ("--backend", "cpu"),
            ("--nd-layout", "workgroup"),
        ] {
            let mut after: Vec<&str> = command.iter().map(String::as_str).collect();
            after.extend([flag, value]);
            let mut before = vec![flag, value];
            before.extend(command.iter().map(String::as_str));
            for args in [after, before] {
                let err = refused(&args, &format!("error: {flag} {value}: gridmap {top} "));
                assert!(err.contains(&format!("takes no {flag}")), "{name}: {err}");
            }
        }
    }
    // The case, with its negative control: `modes` runs without the flag.
    let err = refused(
        &["modes", "--adapter", "nvidia", "--to", "3"],
        "error: --adapter nvidia:",
    );
    assert!(err.contains("no GPU kernel"), "{err}");
    let v = json(&["modes", "--to", "3"]);
    assert_eq!(v["backend"]["kind"], "cpu");
    // The map's own help offers them, and a GPU command takes them before or after its name,
    // but not both at once.
    let top: Vec<String> = value_flags(&[]).into_iter().map(|(f, _)| f).collect();
    for flag in backend_flags {
        assert!(top.iter().any(|f| f == flag), "gridmap --help lacks {flag}");
    }
    let wendel = ["wendel", "--samples", "20", "--particles", "3", "--modes", "5"];
    let a = json(&[&["--backend", "cpu"][..], &wendel[..]].concat());
    let b = json(&[&wendel[..], &["--backend", "cpu"][..]].concat());
    assert_eq!(a["interior"], b["interior"]);
    assert_eq!(a["backend"]["kind"], "cpu");
    refused(
        &[&["--backend", "cpu"][..], &wendel[..], &["--backend", "gpu"][..]].concat(),
        "error: --backend gpu: given before the command's name too (--backend cpu)",
    );
}

/// Issue 29 item 9: a value that starts with '-' reaches the flag's own check, whatever the
/// flag (clap used to take `-1` for a flag and name none): every option with a value, of
/// every command, given `-1`, fails naming that flag, or is accepted.
#[test]
fn negative_values_reach_the_flags_own_check() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    let mut commands = subcommands(&[]);
    commands.push(Vec::new());
    for command in &commands {
        for (flag, value_name) in value_flags(command) {
            // Paths and names: '-' there is another story (standard output, item 10).
            if ["PATH", "FILE", "DIR", "NAME", "ADDRESS", "PARTS"].contains(&value_name.as_str()) {
                continue;
            }
            for value in ["-1", "-1um"] {
                let out = gridmap()
                    .args(command)
                    .args([&flag, value])
                    .current_dir(dir.path())
                    .write_stdin("")
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&out.stderr);
                assert!(
                    !err.contains("unexpected argument"),
                    "{command:?} {flag} {value}: {err}"
                );
                if !out.status.success() {
                    let first = err.lines().next().unwrap_or("");
                    assert!(
                        first.contains(&flag) || first.contains("required"),
                        "{command:?} {flag} {value}: the error names another flag: {err}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} flags checked");
    // The cases, each with its message.
    let err = refused(
        &[
            "steer",
            "--from",
            "100um,200um",
            "--to",
            "300um,400um",
            "--tolerance",
            "-1um",
        ],
        "error: --tolerance -1um:",
    );
    assert!(err.contains("positive"), "{err}");
    refused(
        &["steer", "--trials", "3", "--tracking-noise", "-1um"],
        "error: --tracking-noise -1um:",
    );
    for (flag, value, range) in [
        ("--energy", "1e308", "1e-6..1e6 J/m^3"),
        ("--viscosity", "1e308", "1e-6..1e3 Pa s"),
        ("--viscosity", "1e308mPas", "1e-6..1e3 Pa s"),
        ("--contrast", "-1e400", "1e-6..1e5"),
    ] {
        let args = ["hull", "--at", "0.3,0.2", flag, value];
        let out = gridmap().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(flag) && err.contains(value), "{err}");
        assert!(
            err.contains(&format!("physical range {range}")),
            "{flag} {value}: {err}"
        );
        assert!(
            !err.contains("not a finite number") && !err.contains("not a number"),
            "{err}"
        );
    }
    // Negative control: garbage is still garbage, not out of range.
    let err = refused(
        &["hull", "--at", "0.3,0.2", "--energy", "lots"],
        "error: --energy lots:",
    );
    assert!(err.contains("not a finite number") && !err.contains("range"), "{err}");
}

/// Issue 29 item 10: `-` is standard output where the output streams (CSV, JSON, a field
/// file): the bytes are those of the same output written to a file, no file named `-`
/// appears, and the text the command prints goes to stderr. A PNG to `-`, `-` twice, `-`
/// beside --json and `reproduce -o -` are refused before any work.
#[test]
fn dash_is_standard_output_where_the_output_streams() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run_in = |args: &[&str]| gridmap().args(args).current_dir(d).output().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--modes", "3", "--spacing", "100um"], "--csv"),
        (
            vec![
                "trajectory",
                "--from",
                "0.2,0.3",
                "--schedule",
                "1:1s",
                "--samples",
                "5",
            ],
            "--csv",
        ),
        (
            vec![
                "sweep",
                "--particles",
                "2",
                "--modes",
                "3-4",
                "--samples",
                "40",
                "--shard",
                "1/2",
            ],
            "-o",
        ),
        (
            vec!["sweep", "--particles", "2", "--modes", "3-4", "--samples", "40"],
            "--csv",
        ),
        (vec!["field", "export", "--modes", "2", "--samples", "9"], "-o"),
    ];
    for (args, flag) in &cases {
        let file = d.join("file.out");
        let mut to_file = args.clone();
        to_file.extend([*flag, file.to_str().unwrap()]);
        let out = run_in(&to_file);
        assert!(
            out.status.success(),
            "{to_file:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary = out.stdout;
        let mut to_dash = args.clone();
        to_dash.extend([*flag, "-"]);
        let out = run_in(&to_dash);
        assert!(
            out.status.success(),
            "{to_dash:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout),
            fs::read_to_string(&file).unwrap(),
            "{to_dash:?}"
        );
        assert!(!d.join("-").exists(), "{to_dash:?} wrote a file named -");
        // The text printed with a file goes to stderr with `-` (where there is any).
        let err = String::from_utf8_lossy(&out.stderr);
        // (Lines with the path or a wall time differ between the runs.)
        let same = |l: &&str| !l.contains("file.out") && !l.contains(" ms") && !l.contains(" s (");
        for line in String::from_utf8_lossy(&summary).lines().filter(same) {
            assert!(err.contains(line), "{to_dash:?}: '{line}' not on stderr: {err}");
        }
        fs::remove_file(&file).unwrap();
    }
    // Negative control: the comparison sees another output.
    let a = run_in(&["--modes", "3", "--spacing", "100um", "--csv", "-"]);
    let b = run_in(&["--modes", "4", "--spacing", "100um", "--csv", "-"]);
    assert_ne!(a.stdout, b.stdout);
    // Refused before any work, nothing written.
    for (args, prefix) in [
        (vec!["--modes", "3", "-o", "-"], "error: --output -: a PNG figure"),
        (
            vec![
                "sweep",
                "--particles",
                "2",
                "--modes",
                "3",
                "--samples",
                "40",
                "-o",
                "-",
            ],
            "error: --output -: a PNG figure",
        ),
        (
            vec!["--modes", "3", "--csv", "-", "--json"],
            "error: --csv -: --json prints to standard output too",
        ),
        (
            vec!["reproduce", "--quick", "-o", "-"],
            "error: -o -: reproduce writes a folder",
        ),
    ] {
        let out = run_in(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with(prefix), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
        assert!(!d.join("-").exists(), "{args:?}");
    }
    let parts: Vec<String> = (1..=2)
        .map(|k| {
            let path = d.join(format!("p{k}.json"));
            let shard = format!("{k}/2");
            let out = run_in(&[
                "sweep",
                "--particles",
                "2",
                "--modes",
                "3",
                "--samples",
                "40",
                "--shard",
                &shard,
                "-o",
                path.to_str().unwrap(),
            ]);
            assert!(out.status.success());
            path.to_str().unwrap().to_string()
        })
        .collect();
    let out = run_in(&["merge", &parts[0], &parts[1], "-o", "-", "--csv", "-"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: --csv -: standard output (-) is already the output of --output"),
        "{err}"
    );
    let out = run_in(&["merge", &parts[0], &parts[1], "-o", "-"]);
    assert!(out.status.success());
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rows.len(), 1);
}

/// Issue 29 item 13: where stderr is not a terminal (here a pipe; a SLURM log is a file), a
/// long run prints plain progress lines (every 5 s; GRIDMAP_PROGRESS_SECONDS=0 here, so at
/// every step), and none with --quiet; stdout is the same either way.
#[test]
fn progress_lines_go_to_a_log_and_quiet_silences_them() {
    let args = [
        "sweep",
        "--backend",
        "cpu",
        "--particles",
        "2-3",
        "--modes",
        "2-20",
        "--samples",
        "17000",
        "--json",
    ];
    let run = |quiet: bool| {
        let mut cmd = gridmap();
        cmd.args(args).env("GRIDMAP_PROGRESS_SECONDS", "0");
        if quiet {
            cmd.arg("--quiet");
        }
        cmd.output().unwrap()
    };
    let loud = run(false);
    assert!(loud.status.success());
    let err = String::from_utf8_lossy(&loud.stderr);
    let total = 2 * 17000;
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("gridmap sweep: ")).collect();
    assert!(lines.len() >= 2, "{err}");
    for l in &lines {
        assert!(
            l.contains(&format!("/{total} samples (")) && l.contains(" s elapsed"),
            "{l}"
        );
    }
    assert!(
        lines
            .last()
            .unwrap()
            .starts_with(&format!("gridmap sweep: {total}/{total} samples (100 %)")),
        "{err}"
    );
    let quiet = run(true);
    assert!(quiet.status.success());
    let quiet_err = String::from_utf8_lossy(&quiet.stderr);
    assert!(!quiet_err.contains("gridmap sweep: "), "{quiet_err}");
    assert_eq!(loud.stdout, quiet.stdout);
}
