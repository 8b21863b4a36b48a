//! Issue 27, item 6: the rough edges of `steer`, `controller` and `merge` found by trying them
//! as a new user would. Each test holds a case that was accepted (or hung, or panicked) beside
//! one that must still work.
#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use assert_cmd::Command;
use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// A change made to a part's JSON before it is merged.
type Tamper = Box<dyn Fn(&mut Value)>;

fn gridmap() -> Command {
    Command::cargo_bin("gridmap").unwrap()
}

/// Runs and returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let out = gridmap().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A usage error: exit 2, one line on stderr starting with `error: FLAG`.
fn assert_usage(args: &[&str], flag: &str) -> String {
    let (code, _, err) = run(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(err.starts_with(&format!("error: {flag}")), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    err
}

// (a) merge of steer parts.

/// Two parts of a small study, written by the binary.
fn parts(dir: &std::path::Path) -> [std::path::PathBuf; 2] {
    [1, 2].map(|k| {
        let path = dir.join(format!("part{k}.json"));
        let (code, _, err) = run(&[
            "steer",
            "--trials",
            "6",
            "--modes",
            "3",
            "--timeout",
            "20s",
            "--shard",
            &format!("{k}/2"),
            "-o",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        path
    })
}

/// The part at `path` with `edit` applied to its JSON, written beside it.
fn tampered(path: &std::path::Path, name: &str, edit: impl Fn(&mut Value)) -> std::path::PathBuf {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    edit(&mut v);
    let out = path.with_file_name(name);
    std::fs::write(&out, v.to_string()).unwrap();
    out
}

#[test]
fn merge_refuses_steer_parts_that_cannot_come_from_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let [one, two] = parts(dir.path());
    let merged = dir.path().join("merged.json");
    // Positive control: the parts as written merge.
    let (code, _, err) = run(&[
        "merge",
        one.to_str().unwrap(),
        two.to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(v["cells"][0]["trials"], 6);
    std::fs::remove_file(&merged).unwrap();
    let cases: [(&str, Tamper, &str); 7] = [
        (
            "successes.json",
            Box::new(|v| v["cells"][0]["successes"] = 99.into()),
            "99 successes in 3 trials",
        ),
        (
            "stuck.json",
            Box::new(|v| v["cells"][0]["stuck"] = 99.into()),
            "99 stuck runs",
        ),
        (
            "controllable.json",
            Box::new(|v| v["cells"][0]["controllable_starts"] = 4.into()),
            "4 controllable starts",
        ),
        (
            "policy.json",
            Box::new(|v| v["cells"][0]["policy"] = "greedy".into()),
            "the study's row here is p 2 N 3 lp",
        ),
        (
            "step.json",
            Box::new(|v| v["cells"][0]["step_s"] = (-1.0).into()),
            "control step -1 s",
        ),
        (
            "trials.json",
            Box::new(|v| v["cells"][0]["trials"] = 4.into()),
            "4 trials, but part 2 of 2",
        ),
        (
            "keystep.json",
            Box::new(|v| v["key"]["step_s"] = "-1".into()),
            "not a positive duration",
        ),
    ];
    for (name, edit, why) in cases {
        let bad = tampered(&two, name, edit);
        let (code, _, err) = run(&[
            "merge",
            one.to_str().unwrap(),
            bad.to_str().unwrap(),
            "-o",
            merged.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.starts_with("error: PARTS") && err.contains(name), "{name}: {err}");
        assert!(err.contains(why), "{name}: wanted '{why}' in {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!merged.exists(), "{name}: a merge was written");
    }
}

/// Issue 29 items 5 and 7: parts of different studies are refused with every differing
/// value named, both sides, in plain words with units (no Rust debug text); a part with a
/// field the format does not know is refused, not dropped.
#[test]
fn merge_names_both_values_of_every_difference_in_plain_words() {
    let dir = tempfile::tempdir().unwrap();
    let [one, _] = parts(dir.path());
    let other = dir.path().join("other.json");
    let (code, _, err) = run(&[
        "steer",
        "--trials",
        "6",
        "--modes",
        "3",
        "--timeout",
        "20s",
        "--shard",
        "2/2",
        "--seed",
        "2",
        "--viscosity",
        "1mPas",
        "-o",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let key: Value = serde_json::from_str::<Value>(&std::fs::read_to_string(&one).unwrap()).unwrap()["key"].clone();
    for (name, value) in key.as_object().unwrap() {
        let text = value.as_str().unwrap();
        for debug in ["{", "Some(", "mantissa", "Length", "[", "(", "Lp", "Multiplex"] {
            assert!(!text.contains(debug), "key {name} = {text} holds debug text");
        }
    }
    let physics = key["physics"].as_str().unwrap();
    assert!(physics.starts_with("height 800 um, viscosity "), "{physics}");
    assert!(
        physics.contains(" Pa s, radii 1, 2 um, ") && physics.ends_with(" J/m^3"),
        "{physics}"
    );
    let merged = dir.path().join("merged.json");
    let err = assert_usage(
        &[
            "merge",
            one.to_str().unwrap(),
            other.to_str().unwrap(),
            "-o",
            merged.to_str().unwrap(),
        ],
        "PARTS",
    );
    assert!(err.contains("its seed is 2, not 1"), "{err}");
    assert!(err.contains("viscosity 0.001 Pa s") && err.contains(physics), "{err}");
    assert!(!err.contains("differs in") && !err.contains("[\""), "{err}");
    assert!(!merged.exists());
    // A field the format does not know, in the part or in a row, is refused, naming it.
    let [_, two] = parts(dir.path());
    for (name, field) in [("extra.json", "certified"), ("extra-cell.json", "uncertain")] {
        let bad = tampered(&two, name, |v| {
            if name == "extra.json" {
                v[field] = 1.into();
            } else {
                v["cells"][0][field] = 1.into();
            }
        });
        let err = assert_usage(
            &[
                "merge",
                one.to_str().unwrap(),
                bad.to_str().unwrap(),
                "-o",
                merged.to_str().unwrap(),
            ],
            "PARTS",
        );
        assert!(err.contains(&format!("unknown field `{field}`")), "{err}");
        assert!(!merged.exists());
    }
    // Control: the two parts of one study merge.
    let (code, _, err) = run(&[
        "merge",
        one.to_str().unwrap(),
        two.to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}

// (b) controller --listen.

/// Starts `controller --listen 127.0.0.1:0` with `extra` flags; returns the child and its
/// address (read from its first stderr line).
fn listen(extra: &[&str]) -> (std::process::Child, String) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_gridmap"))
        .args(["controller", "--modes", "5", "--listen", "127.0.0.1:0"])
        .args(extra)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let address = first
        .strip_prefix("listening on ")
        .and_then(|t| t.split_whitespace().next())
        .unwrap_or_else(|| panic!("{first}"))
        .to_string();
    (child, address)
}

fn connect(address: &str) -> (TcpStream, BufReader<TcpStream>) {
    let s = TcpStream::connect(address).unwrap();
    // A reply that never comes fails the test instead of hanging it.
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let r = BufReader::new(s.try_clone().unwrap());
    (s, r)
}

fn reply(r: &mut BufReader<TcpStream>) -> Value {
    let mut line = String::new();
    r.read_line(&mut line).expect("a reply line");
    serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: '{line}'"))
}

const REQUEST: &[u8] = b"{\"positions_um\":[100.5,300.25],\"targets_um\":[300,200]}\n";

#[test]
fn the_listening_controller_serves_clients_at_once_closes_idle_ones_and_caps_lines() {
    let (mut child, address) = listen(&["--max-clients", "2", "--idle-timeout", "2s", "--connections", "4"]);
    // A first client connects and says nothing; a second is answered all the same.
    let (_idle, mut idle_r) = connect(&address);
    let (mut busy, mut busy_r) = connect(&address);
    busy.write_all(REQUEST).unwrap();
    let v = reply(&mut busy_r);
    assert!(v["weights"].is_array(), "{v}");
    // Two are served: a third is told so and closed.
    let (_third, mut third_r) = connect(&address);
    let v = reply(&mut third_r);
    assert!(v["error"].as_str().unwrap().contains("busy"), "{v}");
    // The silent ones are closed after the idle timeout, with a reason.
    for r in [&mut idle_r, &mut busy_r] {
        let v = reply(r);
        assert!(v["error"].as_str().unwrap().contains("idle"), "{v}");
        let mut rest = String::new();
        assert_eq!(r.read_line(&mut rest).unwrap(), 0, "still open: {rest}");
    }
    // A line one byte past 1 MB without a newline: an error reply, then the connection
    // closes (exactly one byte over, so that the server reads all of it and closes cleanly).
    let (mut big, mut big_r) = connect(&address);
    big.write_all(&vec![b' '; (1 << 20) + 1]).unwrap();
    let v = reply(&mut big_r);
    assert!(v["error"].as_str().unwrap().contains("at most 1048576 bytes"), "{v}");
    let mut rest = Vec::new();
    let _ = big_r.read_to_end(&mut rest);
    assert!(rest.is_empty());
    let status = child.wait().unwrap();
    assert!(status.success());
}

#[test]
fn a_long_line_on_stdin_gets_an_error_reply_and_serving_goes_on() {
    let mut input = vec![b'x'; (1 << 20) + 10];
    input.push(b'\n');
    input.extend_from_slice(REQUEST);
    let out = gridmap()
        .args(["controller", "--modes", "5"])
        .write_stdin(input)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(lines[0]["error"].as_str().unwrap().contains("at most"), "{text}");
    assert!(lines[1]["weights"].is_array(), "{text}");
}

#[test]
fn the_listen_help_states_the_limits() {
    let (_, out, _) = run(&["controller", "--help"]);
    for needle in ["--max-clients", "--idle-timeout", "1 MB"] {
        assert!(out.contains(needle), "{needle} not in the help");
    }
}

// (c) one rule for positions at the walls.

#[test]
fn controller_steer_and_hull_all_refuse_the_walls_and_all_take_a_micron_inside() {
    for wall in ["0", "800"] {
        let out = gridmap()
            .args(["controller", "--modes", "5"])
            .write_stdin(format!("{{\"positions_um\":[{wall},300],\"targets_um\":[300,200]}}\n"))
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["error"].as_str().unwrap().contains("strictly inside"), "{wall}: {v}");
        let at = format!("{wall}um,300um");
        assert_usage(&["steer", "--from", &at, "--to", "300um,200um"], "--from");
        assert_usage(&["hull", "--at", &at], "--at");
    }
    // Negative control: 1 um from each wall is inside for all three.
    for inside in ["1", "799"] {
        let out = gridmap()
            .args(["controller", "--modes", "5"])
            .write_stdin(format!(
                "{{\"positions_um\":[{inside},300],\"targets_um\":[300,200]}}\n"
            ))
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v.get("error").is_none(), "{inside}: {v}");
        let at = format!("{inside}um,300um");
        assert_eq!(run(&["hull", "--at", &at]).0, 0);
        let code = run(&["steer", "--from", &at, "--to", "300um,200um", "--timeout", "2s"]).0;
        assert!(code == 0 || code == 1, "{code}");
    }
}

// (d) exit status of one run.

#[test]
fn steer_exits_1_when_the_target_is_not_reached_and_0_when_it_is() {
    // Across the middle (a node of every mode): never reached, noise off.
    let (code, out, err) = run(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "500um,200um",
        "--timeout",
        "20s",
        "--json",
    ]);
    assert_eq!(code, 1, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["reached"], false);
    assert!(err.starts_with("error: the target was not reached"), "{err}");
    // Reached: exit 0.
    let (code, out, err) = run(&["steer", "--from", "100um,300um", "--to", "300um,200um", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["reached"], true);
    let (_, help, _) = run(&["steer", "--help"]);
    assert!(help.contains("1 when it is not"), "the exit status is not in --help");
}

// (e) flags that were accepted or blamed wrongly.

#[test]
fn a_negative_tolerance_is_refused_naming_the_flag() {
    for tol in ["--tolerance=-1um", "--tolerance=0um"] {
        assert_usage(
            &["steer", "--from", "100um,300um", "--to", "300um,200um", tol],
            "--tolerance",
        );
    }
    assert_usage(
        &[
            "steer",
            "--from",
            "100um,300um",
            "--to",
            "300um,200um",
            "--tracking-noise=-1um",
        ],
        "--tracking-noise",
    );
    // Negative control: a positive tolerance runs.
    let (code, _, err) = run(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--tolerance=2um",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_step_shorter_than_the_default_substep_names_the_step_not_an_untyped_substep() {
    // The default sub-step is automatic (cut to fit the step): a short step alone runs, and
    // no error names a --substep that was not typed.
    let (code, _, err) = run(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--step",
        "10ms",
        "--timeout",
        "20s",
    ]);
    assert!(code == 0 || code == 1, "{err}");
    assert!(!err.contains("--substep"), "{err}");
    // Typed, the sub-step is named.
    assert_usage(
        &[
            "steer",
            "--from",
            "100um,300um",
            "--to",
            "300um,200um",
            "--step",
            "10ms",
            "--substep",
            "30ms",
        ],
        "--substep",
    );
    // Negative control: both given and consistent runs.
    let (code, _, err) = run(&[
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--step",
        "10ms",
        "--substep",
        "5ms",
        "--timeout",
        "60s",
    ]);
    assert!(code == 0 || code == 1, "{err}");
    assert!(!err.starts_with("error: --"), "{err}");
}

// Item 1 (only its warning): a sub-step longer than the fastest mode's relaxation time.

#[test]
fn a_substep_longer_than_the_fastest_modes_relaxation_is_noted() {
    let base = [
        "steer",
        "--from",
        "100um,300um",
        "--to",
        "300um,200um",
        "--modes",
        "600",
        "--timeout",
        "0.4s",
    ];
    // Mode 600 relaxes in about 2e-5 s: the old fixed 0.2 s step with 20 ms sub-steps snaps
    // onto its nodes, and the run says how many of its steps broke the rule.
    let (_, _, err) = run(&[&base[..], &["--step", "0.2s", "--substep", "20ms"]].concat());
    assert!(
        err.contains("warning: this run:") && err.contains("longer than the physics rule"),
        "{err}"
    );
    // Negative controls: the automatic defaults follow the rule, and so do modes 1..5 at the
    // old fixed values (mode 5 relaxes in about 0.3 s).
    // (10 ms of simulated time: automatic steps at mode 600 are some 1e-5 s.)
    let (_, _, err) = run(&[&base[..7], &["--timeout", "10ms"]].concat());
    assert!(!err.contains("physics rule"), "{err}");
    let five = [
        &base[..5],
        &[
            "--modes",
            "5",
            "--timeout",
            "0.4s",
            "--step",
            "0.2s",
            "--substep",
            "20ms",
        ],
    ]
    .concat();
    let (_, _, err) = run(&five);
    assert!(!err.contains("physics rule"), "{err}");
}

#[test]
fn zero_connections_are_refused_naming_the_flag() {
    // Issue 29, item 12: `--connections 0` used to serve one client.
    let out = Command::cargo_bin("gridmap")
        .unwrap()
        .args([
            "controller",
            "--modes",
            "5",
            "--listen",
            "127.0.0.1:0",
            "--connections",
            "0",
        ])
        .timeout(Duration::from_secs(20))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--connections") && err.contains('0'), "{err}");
    // Control: the parser takes 1 (the flag's value is not what stops this run: --help does).
    let ok = Command::cargo_bin("gridmap")
        .unwrap()
        .args(["controller", "--connections", "1", "--listen", "127.0.0.1:0", "--help"])
        .output()
        .unwrap();
    assert_eq!(ok.status.code(), Some(0));
}
