//! The shipped SLURM job scripts (`examples/slurm/`) against a real scheduler: the sweep as
//! a job array of 4 parts, the merge chained after it with `--dependency=afterok`, and the
//! merged result byte for byte against the unsharded run on this machine.
//!
//! It submits jobs, so it runs only under `GRIDMAP_REQUIRE_SLURM=1` (which `.ci/run` sets
//! after starting a one-node cluster with `examples/slurm/local-cluster.sh`); there a missing
//! `sbatch` or a cluster that does not answer is a failure. Without the variable it says
//! SKIPPED. It submits to the default partition (`SBATCH_PARTITION` picks another one) and
//! needs the test's folders on a filesystem the nodes see, so a one-node cluster is what it
//! is meant for.

#![allow(
    clippy::unwrap_used,
    reason = "test code: its helpers and per-backend bodies are not #[test] functions"
)]

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Longest wait for one `sbatch --wait`.
const JOB_TIMEOUT: Duration = Duration::from_secs(300);

/// The sweep the array runs (the issue's: p = 2..6, N = 2..12, 300 samples).
const SWEEP: [(&str, &str); 6] = [
    ("PARTICLES", "2-6"),
    ("MODES", "2-12"),
    ("SAMPLES", "300"),
    ("POSITIONS", "continuous"),
    ("SEED", "7"),
    ("HULL", "strict"),
];
const SHARDS: u64 = 4;

fn say(line: &str) {
    use std::io::Write;
    // Straight to stderr: the test harness captures eprintln!, and a skip must show.
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// Whether `program` is a file in a folder of PATH (looked up, not run: a client without a
/// cluster can take a minute to give up).
fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|path| std::env::split_paths(&path).any(|dir| dir.join(program).is_file()))
}

/// Whether to run: `Some(())` under GRIDMAP_REQUIRE_SLURM=1 with a cluster that answers
/// (else a panic), `None` with a SKIPPED line without the variable.
fn cluster() -> Option<()> {
    let sbatch = on_path("sbatch");
    if std::env::var("GRIDMAP_REQUIRE_SLURM").as_deref() != Ok("1") {
        let why = if sbatch {
            "GRIDMAP_REQUIRE_SLURM=1 not set (it submits jobs to the cluster sinfo answers for)"
        } else {
            "no sbatch on PATH"
        };
        say(&format!("SKIPPED: SLURM job scripts, {why}"));
        return None;
    }
    assert!(sbatch, "GRIDMAP_REQUIRE_SLURM=1 but there is no sbatch on PATH");
    let (out, late) = run_with_timeout(
        Command::new("sinfo").args(["-h", "-o", "%a %D %T"]),
        Duration::from_secs(60),
    );
    assert!(
        !late && out.status.success() && !out.stdout.is_empty(),
        "GRIDMAP_REQUIRE_SLURM=1 but no cluster answers `sinfo`{} (start one with \
         examples/slurm/local-cluster.sh and export its SLURM_CONF): {}",
        if late { " within 60 s" } else { "" },
        text(&out.stderr)
    );
    let states = text(&out.stdout);
    assert!(
        ["idle", "mix", "alloc", "completing"]
            .iter()
            .any(|s| states.contains(s)),
        "GRIDMAP_REQUIRE_SLURM=1 but no node takes jobs: sinfo says {}",
        states.trim()
    );
    say(&format!("slurm: sinfo says {}", states.trim()));
    Some(())
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `cmd` to its end or until `limit`, when it is killed; the output and whether it ran out.
fn run_with_timeout(cmd: &mut Command, limit: Duration) -> (Output, bool) {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    let start = Instant::now();
    let mut late = false;
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            late = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    (child.wait_with_output().unwrap(), late)
}

/// `sbatch` of one of the shipped scripts with the test's settings in its environment
/// (sbatch passes its environment on to the job) and its logs in `dir`.
fn sbatch(dir: &Path, script: &str, options: &[&str]) -> Command {
    let scripts = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/slurm");
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable")
        .arg(format!("--chdir={}", dir.display()))
        .args(options)
        .arg(scripts.join(script))
        .env("GRIDMAP", env!("CARGO_BIN_EXE_gridmap"))
        .env("SHARDS", SHARDS.to_string())
        .env("PARTS", dir.join("parts"))
        .envs(SWEEP);
    cmd
}

/// Runs `sbatch --wait ...` (which returns when the job has ended, with its exit status): the
/// job's success and its id. A job that does not end within JOB_TIMEOUT is cancelled and the
/// test fails.
fn submit_and_wait(mut cmd: Command, what: &str) -> (bool, String) {
    let (out, late) = run_with_timeout(&mut cmd, JOB_TIMEOUT);
    let id = text(&out.stdout).trim().split(';').next().unwrap_or("").to_string();
    if late {
        if !id.is_empty() {
            let _ = Command::new("scancel").arg(&id).status();
        }
        panic!("{what} (job {id}) did not end within {JOB_TIMEOUT:?}; cancelled");
    }
    assert!(
        !id.is_empty(),
        "{what}: sbatch printed no job id: {}",
        text(&out.stderr)
    );
    (out.status.success(), id)
}

fn read_bytes(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The unsharded sweep on this machine, as `--json` prints it.
fn unsharded(seed: &str) -> Vec<u8> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gridmap"));
    cmd.arg("sweep");
    for (name, value) in SWEEP {
        let value = if name == "SEED" { seed } else { value };
        cmd.arg(format!("--{}", name.to_lowercase())).arg(value);
    }
    let out = cmd.arg("--json").output().unwrap();
    assert!(out.status.success(), "unsharded sweep: {}", text(&out.stderr));
    out.stdout
}

#[test]
fn the_job_array_and_its_merge_equal_the_unsharded_sweep() {
    if cluster().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    // The array, not waited for: the merge's dependency orders the two.
    let array = format!("--array=1-{SHARDS}");
    let out = sbatch(dir, "sweep.sbatch", &[&array, "--cpus-per-task=1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "sbatch sweep.sbatch: {}", text(&out.stderr));
    let array_id = text(&out.stdout).trim().split(';').next().unwrap().to_string();
    let dependency = format!("--dependency=afterok:{array_id}");
    let merged = dir.join("merged.json");
    let plot = dir.join("merged.png");
    let merge = |result: &Path, plot: &Path, options: &[&str]| {
        let mut cmd = sbatch(dir, "merge.sbatch", &[&["--wait"], options].concat());
        cmd.env("RESULT", result).env("PLOT", plot);
        submit_and_wait(cmd, "merge.sbatch")
    };
    let (ok, merge_id) = merge(&merged, &plot, &[&dependency]);
    let logs: Vec<_> = (1..=SHARDS)
        .map(|k| dir.join(format!("gridmap-sweep-{array_id}_{k}.out")))
        .collect();
    let merge_log = dir.join(format!("gridmap-merge-{merge_id}.out"));
    let all_logs = || {
        let mut all: String = logs
            .iter()
            .map(|l| std::fs::read_to_string(l).unwrap_or_default())
            .collect();
        all.push_str(&std::fs::read_to_string(&merge_log).unwrap_or_default());
        all
    };
    assert!(ok, "the merge job failed:\n{}", all_logs());
    // Each part ran on the one CPU it was given (RAYON_NUM_THREADS from SLURM_CPUS_PER_TASK).
    for (k, log) in (1..=SHARDS).zip(&logs) {
        let log = read(log);
        assert!(log.contains(&format!("part {k}/{SHARDS} on ")), "{log}");
        assert!(log.contains("threads: 1\n"), "{log}");
    }
    assert!(
        read_bytes(&plot).starts_with(b"\x89PNG"),
        "no plot at {}",
        plot.display()
    );
    let whole = unsharded("7");
    let merged_bytes = read_bytes(&merged);
    assert!(
        merged_bytes == whole,
        "the merged result differs from the unsharded run:\nmerged:    {}\nunsharded: {}\n{}",
        text(&merged_bytes),
        text(&whole),
        all_logs()
    );
    // Negative control: the comparison sees another seed.
    assert_ne!(
        merged_bytes,
        unsharded("8"),
        "the comparison cannot see a change of seed"
    );

    // One part deleted: the merge job fails, naming the missing part, and writes nothing.
    std::fs::remove_file(dir.join("parts/part-3.json")).unwrap();
    let refused = dir.join("merged-without-3.json");
    // PLOT set empty: no plot (not the script's default sweep.png).
    let (ok, id) = merge(&refused, Path::new(""), &[]);
    let log = read(&dir.join(format!("gridmap-merge-{id}.out")));
    assert!(!ok, "the merge of 3 of 4 parts succeeded:\n{log}");
    assert!(log.contains("part 3/4 is missing"), "{log}");
    assert!(!refused.exists(), "the refused merge wrote {}", refused.display());
    assert!(!dir.join("sweep.png").exists(), "PLOT= still drew sweep.png");
}

/// The steering study the array runs: small, so that it takes seconds.
const STUDY: [(&str, &str); 6] = [
    ("PARTICLES", "2"),
    ("MODES", "3-6"),
    ("TRIALS", "80"),
    ("POLICY", "lp,greedy"),
    ("SEED", "7"),
    ("TIMEOUT", "120s"),
];

fn unsharded_study(seed: &str) -> Vec<u8> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gridmap"));
    cmd.arg("steer");
    for (name, value) in STUDY {
        let value = if name == "SEED" { seed } else { value };
        cmd.arg(format!("--{}", name.to_lowercase())).arg(value);
    }
    let out = cmd.arg("--json").output().unwrap();
    assert!(out.status.success(), "unsharded study: {}", text(&out.stderr));
    out.stdout
}

#[test]
fn the_steering_array_and_its_merge_equal_the_unsharded_study() {
    if cluster().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let dir = dir.path();
    let array = format!("--array=1-{SHARDS}");
    let mut cmd = sbatch(dir, "steer.sbatch", &["--wait", &array, "--cpus-per-task=1"]);
    cmd.envs(STUDY);
    let (ok, array_id) = submit_and_wait(cmd, "steer.sbatch");
    let logs: String = (1..=SHARDS)
        .map(|k| std::fs::read_to_string(dir.join(format!("gridmap-steer-{array_id}_{k}.out"))).unwrap_or_default())
        .collect();
    assert!(ok, "the steering array failed:\n{logs}");
    assert!(logs.contains(&format!("part {SHARDS}/{SHARDS} on ")), "{logs}");
    let merged = dir.join("steer.json");
    let mut cmd = sbatch(dir, "merge.sbatch", &["--wait"]);
    cmd.env("RESULT", &merged).env("PLOT", dir.join("steer.png"));
    let (ok, merge_id) = submit_and_wait(cmd, "merge.sbatch");
    let log = std::fs::read_to_string(dir.join(format!("gridmap-merge-{merge_id}.out"))).unwrap_or_default();
    assert!(ok, "the merge of the study failed:\n{log}");
    let merged_bytes = read_bytes(&merged);
    assert!(
        merged_bytes == unsharded_study("7"),
        "the merged study differs from the unsharded one:\n{}\n{log}",
        text(&merged_bytes)
    );
    assert_ne!(
        merged_bytes,
        unsharded_study("8"),
        "the comparison cannot see a change of seed"
    );
    assert!(read_bytes(&dir.join("steer.png")).starts_with(b"\x89PNG"));
}
