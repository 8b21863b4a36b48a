//! `gridmap serve`: the real binary on a free port, its JSON endpoints asked over plain
//! HTTP/1.1 (a `TcpStream`), each answer compared with the command line's `--json` for the
//! same options. Every comparison has a negative control: a different option gives a
//! different answer, and the comparison says so.

#![allow(clippy::unwrap_used, reason = "test code: its helpers are not #[test] functions")]

use serde_json::Value;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_gridmap");

/// A running `gridmap serve --port 0`, killed on drop.
struct Server {
    child: Child,
    addr: String,
}

impl Server {
    fn start(extra: &[&str]) -> Server {
        let mut child = Command::new(BIN)
            .args(["serve", "--port", "0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .trim()
            .strip_prefix("gridmap serve: listening on http://")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"));
        Server {
            child,
            addr: url.trim_end_matches('/').to_string(),
        }
    }

    /// (status, body) of one request.
    fn request(&self, method: &str, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
        let mut s = TcpStream::connect(&self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let head = format!(
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
            self.addr,
            body.len()
        );
        s.write_all(head.as_bytes()).unwrap();
        // A refused upload may close the connection before the whole body is read.
        let _ = s.write_all(body);
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).unwrap();
        let split = raw
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .expect("no end of headers");
        let headers = String::from_utf8_lossy(&raw[..split]).to_string();
        let status: u16 = headers.split_whitespace().nth(1).unwrap().parse().unwrap();
        let mut rest = raw[split + 4..].to_vec();
        if headers.to_ascii_lowercase().contains("transfer-encoding: chunked") {
            rest = dechunk(&rest);
        }
        (status, rest)
    }

    fn json(&self, method: &str, path: &str, body: &[u8]) -> (u16, Value) {
        let (status, bytes) = self.request(method, path, body);
        let v = serde_json::from_slice(&bytes)
            .unwrap_or_else(|e| panic!("{path}: not JSON ({e}): {}", String::from_utf8_lossy(&bytes)));
        (status, v)
    }

    /// A GET that must succeed.
    fn get(&self, path: &str) -> Value {
        let (status, v) = self.json("GET", path, b"");
        assert_eq!(status, 200, "{path}: {v}");
        v
    }
}

impl Server {
    /// The server's temporary folder for uploads (`gridmap-serve-PID-...` in the temp dir).
    fn upload_folder(&self) -> Option<std::path::PathBuf> {
        let prefix = format!("gridmap-serve-{}-", self.child.id());
        std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter_map(Result::ok)
            .find(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .map(|e| e.path())
    }

    /// SIGTERM, as Ctrl-C or a service manager stops it: the server removes its uploads.
    fn terminate(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.terminate();
        }
    }
}

fn dechunk(mut body: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let end = body.windows(2).position(|w| w == b"\r\n").unwrap();
        let size = usize::from_str_radix(std::str::from_utf8(&body[..end]).unwrap().trim(), 16).unwrap();
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&body[end + 2..end + 2 + size]);
        body = &body[end + 2 + size + 2..];
    }
}

/// The command line's JSON (it may exit 1, as `steer` does for a target not reached).
fn cli(args: &[&str]) -> Value {
    let out = Command::new(BIN).args(args).output().unwrap();
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "gridmap {args:?}: not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The keys where `server` differs from `cli` (every key of `cli`, but those in `skip`).
fn differences(cli: &Value, server: &Value, skip: &[&str]) -> Vec<String> {
    let (Value::Object(c), Value::Object(s)) = (cli, server) else {
        return if cli == server {
            vec![]
        } else {
            vec!["(the whole value)".into()]
        };
    };
    c.iter()
        .filter(|(k, _)| !skip.contains(&k.as_str()))
        .filter(|(k, v)| s.get(k.as_str()) != Some(v))
        .map(|(k, v)| format!("{k}: cli {v}, server {}", s.get(k.as_str()).unwrap_or(&Value::Null)))
        .collect()
}

fn same(cli: &Value, server: &Value, skip: &[&str]) {
    let d = differences(cli, server, skip);
    assert!(d.is_empty(), "the server differs from the command line: {d:?}");
}

#[test]
fn the_map_summary_is_the_command_lines_json() {
    let s = Server::start(&[]);
    let expected = cli(&["--modes", "10", "--json"]);
    let got = s.get("/api/map?modes=10");
    same(&expected, &got, &["elapsed_ms"]);
    assert_eq!(got["percent_strict"], expected["percent_strict"]);
    // The cells endpoint's summary counts the same cells (visiting all of them).
    let cells = s.get("/api/map/cells?modes=10");
    same(&expected, &cells["summary"], &["elapsed_ms", "symmetry_fold"]);
    let codes = cells["codes"].as_str().unwrap();
    assert_eq!(codes.len(), 159 * 159);
    assert_eq!(
        codes.bytes().filter(|&b| b == b'0').count() as u64,
        expected["interior"].as_u64().unwrap()
    );
    // Negative control: nine modes are not ten, and the comparison says so.
    let other = s.get("/api/map?modes=9");
    assert!(!differences(&expected, &other, &["elapsed_ms"]).is_empty());
    // A mode set and the other map flags go through as the command line's.
    let set = s.get("/api/map?mode-set=1,3,5-9&hull=closed&radii=1um,3um&spacing=10um");
    same(
        &cli(&[
            "--mode-set",
            "1,3,5-9",
            "--hull",
            "closed",
            "--radii",
            "1um,3um",
            "--spacing",
            "10um",
            "--json",
        ]),
        &set,
        &["elapsed_ms"],
    );
}

#[test]
fn hull_steer_and_modes_are_the_command_lines_json() {
    let s = Server::start(&[]);
    let hull = s.get("/api/hull?at=305um,120um&modes=3,4");
    let expected = cli(&["hull", "--at", "305um,120um", "--modes", "3,4", "--json"]);
    assert_eq!(hull, expected);
    assert_eq!(hull["panels"][0]["class"], "outside");
    // Negative control: another state has other vectors.
    assert_ne!(s.get("/api/hull?at=300um,120um&modes=3,4"), expected);

    let steer = s.get("/api/steer?from=200um,100um&to=300um,150um&modes=10");
    let expected = cli(&[
        "steer",
        "--from",
        "200um,100um",
        "--to",
        "300um,150um",
        "--modes",
        "10",
        "--json",
    ]);
    same(&expected, &steer, &[]);
    assert_eq!(steer["reached"], true);
    let path = steer["path"].as_array().unwrap();
    assert_eq!(path.last().unwrap()[1], expected["end_um"]);
    assert_eq!(path[0][1], expected["from_um"]);
    // Negative control, and the invariant line: across x1 = H/2 the run is not reached and
    // the report says why.
    let across = s.get("/api/steer?from=200um,100um&to=600um,150um&modes=10");
    assert!(!differences(&expected, &across, &[]).is_empty());
    assert_eq!(across["reached"], false);
    let why = across["unreachable"][0].as_str().unwrap();
    assert!(why.contains("400 um"), "{why}");

    let modes = s.get("/api/modes?to=12&hull=closed");
    same(
        &cli(&["modes", "--to", "12", "--hull", "closed", "--json"]),
        &modes,
        &["elapsed_ms"],
    );
    assert!(!differences(&cli(&["modes", "--to", "11", "--json"]), &modes, &["elapsed_ms"]).is_empty());
}

#[test]
fn an_uploaded_field_reads_and_maps_as_the_field_flag() {
    let s = Server::start(&["--max-upload", "1"]);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("chip.csv");
    let status = Command::new(BIN)
        .args(["field", "export", "--modes", "6", "--spacing", "10um", "-o"])
        .arg(&file)
        .status()
        .unwrap();
    assert!(status.success());
    let bytes = std::fs::read(&file).unwrap();
    let (code, up) = s.json("POST", "/api/field?name=chip.csv", &bytes);
    assert_eq!(code, 200, "{up}");
    let path = file.to_str().unwrap();
    let show = cli(&["field", "show", path, "--json"]);
    same(&show, &up["show"], &[]);
    let id = up["field"].as_str().unwrap();
    let map = s.get(&format!("/api/map?modes=6&spacing=10um&field={id}"));
    let expected = cli(&["--modes", "6", "--spacing", "10um", "--field", path, "--json"]);
    same(&expected, &map, &["elapsed_ms"]);
    // Negative control: the ideal field's map differs in its field report.
    let ideal = s.get("/api/map?modes=6&spacing=10um");
    assert!(!differences(&expected, &ideal, &["elapsed_ms"]).is_empty());
    assert_eq!(s.get(&format!("/api/field/{id}"))["show"], up["show"]);

    // A malformed file: the reader's message, as the command line words it, and nothing kept.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "x (um),mode 1 (um/s)\n0,1\nabc,2\n").unwrap();
    let out = Command::new(BIN)
        .current_dir(dir.path())
        .args(["field", "show", "bad.csv"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let want = String::from_utf8_lossy(&out.stderr).trim().replacen("error: ", "", 1);
    let (code, err) = s.json("POST", "/api/field?name=bad.csv", &std::fs::read(&bad).unwrap());
    assert_eq!((code, err["error"].as_str().unwrap()), (400, want.as_str()));
    // Over the cap (1 MB here): refused, whatever it holds.
    let (code, _) = s.request("POST", "/api/field?name=big.csv", &vec![b'1'; 2 << 20]);
    assert_eq!(code, 413);
    let (code, err) = s.json("GET", "/api/map?field=f999", b"");
    assert_eq!(code, 404, "{err}");
    // On disk only in the server's temporary folder, which goes when the server stops: the
    // good upload is there, the refused one is not.
    let folder = s.upload_folder().expect("no upload folder");
    let kept: Vec<String> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(kept, vec![id.to_string()]);
    assert!(folder.join(id).join("chip.csv").is_file());
    let mut s = s;
    s.terminate();
    assert!(!folder.exists(), "{} is left after SIGTERM", folder.display());
}

#[test]
fn bad_requests_get_one_line_naming_the_parameter() {
    let s = Server::start(&[]);
    for (path, needle) in [
        ("/api/map?modes=0", "--modes"),
        ("/api/map?spacing=3", "--spacing"),
        ("/api/map?output=map.png", "unknown parameter 'output'"),
        ("/api/map?spacing=0.1um", "more than the 16000000 cells"),
        ("/api/map/cells?spacing=0.5um", "more than the 1000000 cells"),
        ("/api/hull?at=900um,100um", "--at"),
        (
            "/api/steer?from=200um,100um&to=300um,150um&timeout=1h&step=0.01s",
            "control steps",
        ),
        ("/api/sweep?particles=2-10&samples=1000000", "start it as a job"),
        ("/api/map?no-fold=maybe", "a switch is true or false"),
    ] {
        let (code, v) = s.json("GET", path, b"");
        assert_eq!(code, 400, "{path}: {v}");
        let text = v["error"].as_str().unwrap();
        assert!(text.contains(needle) && !text.contains('\n'), "{path}: {text}");
    }
    // Control: the same endpoints answer a good request.
    assert_eq!(
        s.get("/api/map?modes=3&spacing=20um")["modes"],
        serde_json::json!([1, 2, 3])
    );
    let (code, _) = s.json("GET", "/api/nothing", b"");
    assert_eq!(code, 404);
    // The page and its script are served from the binary.
    let (code, page) = s.request("GET", "/", b"");
    assert_eq!(code, 200);
    assert!(String::from_utf8_lossy(&page).contains("<canvas id=\"map\""));
    let (code, js) = s.request("GET", "/app.js", b"");
    assert!(code == 200 && String::from_utf8_lossy(&js).contains("/api/map/cells"));
    assert!(s.addr.starts_with("127.0.0.1:"), "{}", s.addr);
}

#[test]
fn sweeps_answer_as_the_command_line_and_run_as_cancellable_jobs() {
    let s = Server::start(&[]);
    let q = "particles=3-4&modes=2-8&samples=300&seed=5";
    let expected = cli(&[
        "sweep",
        "--particles",
        "3-4",
        "--modes",
        "2-8",
        "--samples",
        "300",
        "--seed",
        "5",
        "--json",
    ]);
    assert_eq!(s.get(&format!("/api/sweep?{q}")), expected);
    // As a job, in parts merged as `gridmap merge` merges them: the same records.
    let (code, job) = s.json("POST", &format!("/api/sweep?{q}"), b"");
    assert_eq!(code, 202, "{job}");
    let id = job["job"].as_u64().unwrap();
    let start = Instant::now();
    let done = loop {
        let st = s.get(&format!("/api/jobs/{id}"));
        if st["state"] != "running" {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "{st}");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(done["state"], "done", "{done}");
    assert_eq!(done["result"], expected);
    assert_eq!(done["done"], done["total"]);
    // Negative control: another seed gives other records.
    assert_ne!(s.get("/api/sweep?particles=3-4&modes=2-8&samples=300&seed=6"), expected);

    // A long job runs beside other requests, reports progress and stops when cancelled.
    let (code, big) = s.json("POST", "/api/sweep?particles=8-10&modes=2-20&samples=1000000", b"");
    assert_eq!(code, 202, "{big}");
    let id = big["job"].as_u64().unwrap();
    let t = Instant::now();
    let hull = s.get("/api/hull?at=305um,120um&modes=3,4");
    assert_eq!(hull["panels"][1]["class"], "interior");
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "a hull waited {:?} behind the sweep",
        t.elapsed()
    );
    let (code, cancelled) = s.json("DELETE", &format!("/api/jobs/{id}"), b"");
    assert_eq!(code, 200, "{cancelled}");
    let start = Instant::now();
    let end = loop {
        let st = s.get(&format!("/api/jobs/{id}"));
        if st["state"] != "running" {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "not cancelled: {st}");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert_eq!(end["state"], "cancelled", "{end}");
    assert!(end["done"].as_u64().unwrap() < end["total"].as_u64().unwrap());
}

#[test]
fn usage_errors_exit_2_naming_the_flag() {
    let s = Server::start(&[]);
    let port = s.addr.rsplit(':').next().unwrap().to_string();
    for (args, flag) in [
        (vec!["serve", "--port", "70000"], "--port"),
        (vec!["serve", "--bind", "localhost"], "--bind"),
        (vec!["serve", "--max-upload", "0"], "--max-upload"),
        // The port the server above holds.
        (vec!["serve", "--port", port.as_str()], "--port"),
    ] {
        let out = Command::new(BIN).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error:") && err.contains(flag), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    // Control: the server holding that port answers.
    assert_eq!(s.get("/api/info")["version"], env!("CARGO_PKG_VERSION"));
    let help = Command::new(BIN).args(["serve", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("--port") && help.contains("loopback") && help.contains("MB"),
        "{help}"
    );
}

#[test]
fn open_without_a_browser_says_so_and_serves() {
    let mut child = Command::new(BIN)
        .args(["serve", "--port", "0", "--open"])
        .env("PATH", "/nonexistent")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let mut note = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut note)
        .unwrap();
    let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
    let _ = child.wait();
    assert!(
        line.starts_with("gridmap serve: listening on http://127.0.0.1:"),
        "{line}"
    );
    assert!(
        note.contains("--open: no ")
            && note.contains(" on PATH")
            && note.contains(line.trim().rsplit(' ').next().unwrap()),
        "{note}"
    );
}

/// The server computes where the command line does: on a GPU adapter when the global
/// `--backend gpu --adapter F` names one (lavapipe in CI), with the command line's numbers.
/// The adapters: `GRIDMAP_GPU_ADAPTERS` (default `vulkan`); a missing one is SKIPPED, or a
/// failure under `GRIDMAP_REQUIRE_GPU=1`.
#[test]
fn the_map_runs_on_a_gpu_adapter_as_the_command_line_does() {
    let filters = std::env::var("GRIDMAP_GPU_ADAPTERS").unwrap_or_else(|_| "vulkan".into());
    let require = std::env::var("GRIDMAP_REQUIRE_GPU").is_ok_and(|v| v == "1");
    for filter in filters.split(',').map(str::trim).filter(|f| !f.is_empty()) {
        let gpu = ["--backend", "gpu", "--adapter", filter];
        let probe = Command::new(BIN)
            .args(gpu)
            .args(["--modes", "3", "--json"])
            .output()
            .unwrap();
        if !probe.status.success() {
            let why = String::from_utf8_lossy(&probe.stderr);
            assert!(
                !require,
                "GRIDMAP_REQUIRE_GPU=1 but --adapter {filter} does not open: {why}"
            );
            println!("SKIPPED: serve on the GPU adapter {filter}: {}", why.trim());
            continue;
        }
        let s = Server::start(&gpu);
        let got = s.get("/api/map?modes=10");
        let expected = cli(&[&gpu[..], &["--modes", "10", "--json"]].concat());
        same(&expected, &got, &["elapsed_ms"]);
        assert_eq!(got["backend"]["kind"], "gpu", "{filter}: {}", got["backend"]);
        // Control: the CPU's report names another backend, with the same counts.
        let cpu = cli(&["--backend", "cpu", "--modes", "10", "--json"]);
        assert!(!differences(&cpu, &got, &["elapsed_ms"]).is_empty());
        assert_eq!(cpu["interior"], got["interior"], "{filter}");
    }
}
