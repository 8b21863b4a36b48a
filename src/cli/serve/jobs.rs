//! Sweeps as jobs: each runs on a blocking thread in `PARTS` disjoint parts of its samples
//! (the parts of `gridmap sweep --shard K/M`, added up by `merge_parts` as `gridmap merge`
//! does: the same records as one run), counting samples as they finish; a cancelled job stops
//! before its next part. At most `MAX_RUNNING` run at once, and the last `KEPT` are kept.

use super::super::args::SweepArgs;
use super::super::error::{AppError, failed, usage};
use super::super::{open_backend, run_job, sweep};
use super::Server;
use super::api::ApiError;
use axum::http::StatusCode;
use gridmap::analysis::sweep::{Method, SweepKey, SweepPart, SweepRecord, merge_parts, run_sweep_on, shard_range};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Parts of a job's samples: progress and cancellation happen between them.
const PARTS: u64 = 40;
/// Jobs running at once.
const MAX_RUNNING: usize = 2;
/// Jobs remembered (running or finished).
const KEPT: usize = 16;

/// What a job has come to.
enum State {
    Running,
    Done(Value),
    Failed(String),
    Cancelled,
}

pub(crate) struct Job {
    /// Samples times particle counts.
    total: u64,
    done: AtomicU64,
    cancel: AtomicBool,
    state: Mutex<State>,
}

impl Job {
    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// The server's jobs by id.
#[derive(Default)]
pub(crate) struct Jobs {
    next: AtomicU64,
    jobs: Mutex<BTreeMap<u64, Arc<Job>>>,
}

impl Jobs {
    fn jobs(&self) -> std::sync::MutexGuard<'_, BTreeMap<u64, Arc<Job>>> {
        self.jobs.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// `{"job", "state", "done", "total", "result"|"error"}`.
    pub(crate) fn status(&self, id: u64) -> Option<Value> {
        let job = self.jobs().get(&id)?.clone();
        let (state, extra) = match &*job.state() {
            State::Running => ("running", json!(null)),
            State::Done(v) => ("done", v.clone()),
            State::Failed(e) => ("failed", json!(e)),
            State::Cancelled => ("cancelled", json!(null)),
        };
        let key = if state == "failed" { "error" } else { "result" };
        Some(json!({
            "job": id,
            "state": state,
            "done": job.done.load(Ordering::Relaxed).min(job.total),
            "total": job.total,
            key: extra,
        }))
    }

    /// Asks job `id` to stop; its status.
    pub(crate) fn cancel(&self, id: u64) -> Option<Value> {
        self.jobs().get(&id)?.cancel.store(true, Ordering::Relaxed);
        self.status(id)
    }
}

/// Starts the sweep of `args` as a job: `{"job": ID, "total": ...}`.
pub(crate) fn start(server: &Arc<Server>, args: SweepArgs) -> Result<Value, ApiError> {
    let ps = (args.particles.1 - args.particles.0 + 1) as u64;
    let job = Arc::new(Job {
        total: args.samples * ps,
        done: AtomicU64::new(0),
        cancel: AtomicBool::new(false),
        state: Mutex::new(State::Running),
    });
    let id = {
        let mut jobs = server.jobs.jobs();
        let running = jobs.values().filter(|j| matches!(*j.state(), State::Running)).count();
        if running >= MAX_RUNNING {
            return Err(ApiError::status(
                StatusCode::TOO_MANY_REQUESTS,
                format!("{running} sweeps are running: wait for one or cancel it (DELETE /api/jobs/ID)"),
            ));
        }
        let id = server.jobs.next.fetch_add(1, Ordering::Relaxed) + 1;
        jobs.insert(id, job.clone());
        while jobs.len() > KEPT {
            let Some(old) = jobs
                .iter()
                .find(|(_, j)| !matches!(*j.state(), State::Running))
                .map(|(k, _)| *k)
            else {
                break;
            };
            jobs.remove(&old);
        }
        id
    };
    let server = server.clone();
    let worker = job.clone();
    tokio::task::spawn_blocking(move || {
        let outcome = run_sweep(&server, &args, Some(&worker));
        let mut state = worker.state();
        *state = match outcome {
            Ok(records) => match serde_json::to_value(&records) {
                Ok(v) => State::Done(v),
                Err(e) => State::Failed(format!("JSON output: {e}")),
            },
            Err(_) if worker.cancel.load(Ordering::Relaxed) => State::Cancelled,
            Err(e) => State::Failed(server.uploads.scrub(&super::super::error::flagged(&e.to_string()))),
        };
    });
    Ok(json!({ "job": id, "total": job.total }))
}

/// The records of `gridmap sweep --json` for `args`: in one run without a job, in `PARTS`
/// parts (merged as `gridmap merge` merges) with one.
pub(crate) fn run_sweep(server: &Server, args: &SweepArgs, job: Option<&Job>) -> Result<Vec<SweepRecord>, AppError> {
    let spec = sweep::spec_of(args)?;
    sweep::check_sweep_options(args, &spec)?;
    let field = sweep::sweep_field(args, &spec)?;
    let method = if args.direct { Method::Direct } else { Method::Threshold };
    let work = sweep::sweep_work(&spec, spec.samples, args.direct);
    let mut backend = open_backend(&server.policy, work / 20.0)?;
    let Some(job) = job else {
        let (counts, _) = run_job(&server.policy, backend, |b| {
            run_sweep_on(b, &spec, &field, (0, spec.samples), method, &|_| {})
        })?;
        return Ok(counts.iter().map(|c| SweepRecord::new(&spec, c)).collect());
    };
    let m = PARTS.min(spec.samples);
    let mut parts = Vec::new();
    for k in 1..=m {
        if job.cancel.load(Ordering::Relaxed) {
            return Err(failed("cancelled"));
        }
        let range = shard_range(spec.samples, k, m);
        let (counts, used) = run_job(&server.policy, backend, |b| {
            run_sweep_on(b, &spec, &field, range, method, &|n| {
                job.done.fetch_add(n, Ordering::Relaxed);
            })
        })?;
        backend = used;
        let mut part = SweepPart::new(&spec, (k, m), &counts);
        part.sweep = SweepKey::on(&spec, &field);
        parts.push((format!("part {k}/{m}"), part));
    }
    let (_, counts) = merge_parts(&parts).map_err(|why| usage("merge", "", why))?;
    Ok(counts.iter().map(|c| SweepRecord::new(&spec, c)).collect())
}
