//! The JSON endpoints. Each takes the flags of one command as query parameters (`modes=10`
//! is `--modes 10`, `mode-set=1,3,5-9` or `mode_set=...` is `--mode-set 1,3,5-9`, a bare
//! `no-fold` or `no-fold=true` a switch), runs them through the command line's parser and
//! the command's own validation, and answers with the command's `--json` report. Parameters
//! that write files (`-o`, `--csv`, `--shard`) are not accepted; `field=ID` names an upload
//! (`POST /api/field`). Errors answer `{"error": "..."}`: 400 for a bad parameter (the
//! message names it as its flag), 404 for an unknown upload or job, 413 for a body over the
//! cap, 429 for too many running sweeps, 500 for failed work.

use super::super::args::{Cli, Command, FieldCommand, SweepArgs};
use super::super::error::{AppError, flagged};
use super::super::{clap_message, field, global, map, steer, sweep};
use super::Server;
use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use clap::Parser;
use serde_json::{Value, json};
use std::sync::Arc;

/// The largest grid the map summary takes (a 4000 x 4000 grid: about a second at N = 20).
pub(crate) const MAX_MAP_CELLS: u64 = 16_000_000;
/// The largest grid whose every class is sent (a 1000 x 1000 grid, 1 MB of JSON).
pub(crate) const MAX_CLASS_CELLS: u64 = 1_000_000;
/// The most control steps of one steered run (--timeout / --step).
pub(crate) const MAX_STEER_STEPS: f64 = 20_000.0;
/// The most work (`sweep::sweep_work` units, about 3e9 a second on two cores) of a sweep
/// answered at once by `GET /api/sweep`: a few seconds.
pub(crate) const MAX_SYNC_SWEEP_WORK: f64 = 2e10;
/// The most work of a sweep job (`POST /api/sweep`): about ten minutes.
pub(crate) const MAX_JOB_SWEEP_WORK: f64 = 2e12;

/// A failed request: its status and one line.
#[derive(Debug)]
pub(crate) struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    pub(crate) fn bad(message: impl Into<String>) -> ApiError {
        ApiError {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
        }
    }

    pub(crate) fn status(status: StatusCode, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            message: message.into(),
        }
    }

    /// A command's error, in the command line's words, without the temporary folders.
    fn of(server: &Server, e: AppError) -> ApiError {
        let status = match e {
            AppError::Usage(_) => StatusCode::BAD_REQUEST,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        };
        ApiError::status(status, server.uploads.scrub(&flagged(&e.to_string())))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, Json(json!({ "error": self.message }))).into_response()
    }
}

type Params = Query<Vec<(String, String)>>;
type Answer = Result<Json<Value>, ApiError>;

/// Which parameters an endpoint takes: flags with a value, and switches.
struct Accepts {
    values: &'static [&'static str],
    switches: &'static [&'static str],
}

const MAP: Accepts = Accepts {
    values: &[
        "modes",
        "mode-set",
        "hull",
        "radii",
        "contrast",
        "energy",
        "viscosity",
        "height",
        "spacing",
        "field",
        "field-units",
        "field-radius",
        "field-outside",
    ],
    switches: &["no-fold"],
};
const MODES: Accepts = Accepts {
    values: &[
        "from",
        "to",
        "target",
        "hull",
        "height",
        "spacing",
        "field",
        "field-units",
        "field-radius",
        "field-outside",
    ],
    switches: &["no-fold"],
};
const HULL: Accepts = Accepts {
    values: &[
        "at",
        "modes",
        "radii",
        "contrast",
        "energy",
        "viscosity",
        "height",
        "field",
        "field-units",
        "field-radius",
        "field-outside",
    ],
    switches: &[],
};
const STEER: Accepts = Accepts {
    values: &[
        "from",
        "to",
        "modes",
        "policy",
        "step",
        "mixing",
        "substep",
        "tolerance",
        "timeout",
        "brownian",
        "temperature",
        "tracking-noise",
        "seed",
        "radii",
        "contrast",
        "energy",
        "viscosity",
        "height",
        "spacing",
        "field",
        "field-units",
        "field-radius",
        "field-outside",
        "plant-field",
    ],
    switches: &[],
};
const FIELD_SHOW: Accepts = Accepts {
    values: &[
        "field-units",
        "field-radius",
        "radii",
        "contrast",
        "energy",
        "viscosity",
        "height",
    ],
    switches: &[],
};
const SWEEP: Accepts = Accepts {
    values: &[
        "particles",
        "modes",
        "samples",
        "seed",
        "positions",
        "hull",
        "height",
        "spacing",
        "field",
        "field-units",
        "field-radius",
        "field-outside",
    ],
    switches: &["direct"],
};

/// The command line of `command` (after `gridmap`) with `params` as its flags, then `--json`
/// where the command takes it. Upload ids become their files.
fn command_line(
    server: &Server,
    command: &[&str],
    params: &[(String, String)],
    accepts: &Accepts,
    json: bool,
) -> Result<Vec<String>, ApiError> {
    let mut argv: Vec<String> = std::iter::once("gridmap")
        .chain(command.iter().copied())
        .map(String::from)
        .collect();
    for (key, value) in params {
        let flag = key.trim().replace('_', "-");
        if accepts.switches.contains(&flag.as_str()) {
            match value.trim() {
                "" | "true" | "1" | "on" => argv.push(format!("--{flag}")),
                "false" | "0" | "off" => {}
                other => return Err(ApiError::bad(format!("{flag}={other}: a switch is true or false"))),
            }
            continue;
        }
        if !accepts.values.contains(&flag.as_str()) {
            let mut known: Vec<&str> = accepts.values.iter().chain(accepts.switches).copied().collect();
            known.sort_unstable();
            return Err(ApiError::bad(format!(
                "unknown parameter '{key}' (this endpoint takes {})",
                known.join(", ")
            )));
        }
        let value = if flag == "field" || flag == "plant-field" {
            let path = server.uploads.path(value.trim()).ok_or_else(|| {
                ApiError::status(
                    StatusCode::NOT_FOUND,
                    format!("{flag}={value}: no such upload (the server keeps the last {} uploads until it stops): upload the file again", super::uploads::MAX_UPLOADS),
                )
            })?;
            path.display().to_string()
        } else {
            value.clone()
        };
        argv.push(format!("--{flag}={value}"));
    }
    if json {
        argv.push("--json".into());
    }
    Ok(argv)
}

/// Parses a command line as the binary does; clap's one-line message on error.
fn parse(argv: &[String]) -> Result<Cli, ApiError> {
    Cli::try_parse_from(argv).map_err(|e| {
        let text = clap_message(&e);
        ApiError::bad(text.strip_prefix("error: ").unwrap_or(&text).to_string())
    })
}

/// Runs CPU work off the async threads.
async fn blocking<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(work)
        .await
        .map_err(|e| ApiError::status(StatusCode::INTERNAL_SERVER_ERROR, format!("the work failed: {e}")))?
}

fn to_json(value: &impl serde::Serialize) -> Answer {
    serde_json::to_value(value)
        .map(Json)
        .map_err(|e| ApiError::status(StatusCode::INTERNAL_SERVER_ERROR, format!("JSON output: {e}")))
}

pub(crate) async fn not_found() -> ApiError {
    ApiError::status(StatusCode::NOT_FOUND, "no such page or endpoint (see docs/serve.md)")
}

/// `GET /api/info`: the version and the limits.
pub(crate) async fn info(State(server): State<Arc<Server>>) -> Answer {
    Ok(Json(json!({
        "version": env!("CARGO_PKG_VERSION"),
        "max_upload_bytes": server.uploads.max_bytes,
        "max_map_cells": MAX_MAP_CELLS,
        "max_class_cells": MAX_CLASS_CELLS,
        "max_steer_steps": MAX_STEER_STEPS,
        "max_sync_sweep_work": MAX_SYNC_SWEEP_WORK,
        "max_job_sweep_work": MAX_JOB_SWEEP_WORK,
    })))
}

/// The two-particle map's options of a request, validated as the map command validates them.
fn map_options(
    server: &Server,
    params: &[(String, String)],
    max_cells: u64,
) -> Result<(map::MapOptions, bool), ApiError> {
    let cli = parse(&command_line(server, &[], params, &MAP, true)?)?;
    let args = &cli.map;
    let opts = map::MapOptions::try_from(args).map_err(|e| ApiError::of(server, e))?;
    let cells = opts.grid.cells().unwrap_or(u64::MAX);
    if cells > max_cells {
        return Err(ApiError::bad(format!(
            "spacing={}: a {} x {} grid has {cells} cells, more than the {max_cells} cells this endpoint takes (the command line takes more)",
            args.grid.spacing.spacing, opts.grid.points, opts.grid.points
        )));
    }
    Ok((opts, args.no_fold))
}

/// `GET /api/map`: the summary of `gridmap [flags] --json`.
pub(crate) async fn map(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let (opts, no_fold) = map_options(&server, &params, MAX_MAP_CELLS)?;
        let (summary, _) =
            map::two_particle_map(&opts, no_fold, false, &server.policy).map_err(|e| ApiError::of(&server, e))?;
        to_json(&summary)
    })
    .await
}

/// `GET /api/map/cells`: every cell's class (`gridmap --csv`'s column, as one string of
/// codes 0..3, cell (i1, i2) at `i1 * points + i2`, x1 = (i1 + 1) spacing), and the summary.
pub(crate) async fn cells(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let (opts, _) = map_options(&server, &params, MAX_CLASS_CELLS)?;
        let (summary, outcome) = map::two_particle_map(&opts, true, true, &server.policy).map_err(|e| ApiError::of(&server, e))?;
        let codes: String = outcome
            .classes
            .unwrap_or_default()
            .iter()
            .map(|&c| char::from(b'0' + (c & 3)))
            .collect();
        let names: Vec<&str> = gridmap::kernels::class::Class::ALL.iter().map(|c| c.name()).collect();
        Ok(Json(json!({
            "points": opts.grid.points,
            "spacing_um": opts.grid.spacing.micrometers(),
            "height_um": opts.grid.height.micrometers(),
            "classes": names,
            "codes": codes,
            "summary": serde_json::to_value(&summary).map_err(|e| ApiError::status(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?,
        })))
    })
    .await
}

/// `GET /api/modes`: `gridmap modes --json`.
pub(crate) async fn modes(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let cli = parse(&command_line(&server, &["modes"], &params, &MODES, true)?)?;
        let Some(Command::Modes(args)) = cli.command else {
            unreachable!("the modes command was given")
        };
        let g = super::super::options::grid(&args.space.grid.spacing, &args.space.channel, 2)
            .map_err(|e| ApiError::of(&server, e))?;
        if g.cells().is_none_or(|c| c > MAX_MAP_CELLS) {
            return Err(ApiError::bad(format!(
                "spacing={}: a {} x {} grid is more than the {MAX_MAP_CELLS} cells this endpoint takes",
                args.space.grid.spacing.spacing, g.points, g.points
            )));
        }
        let summary = map::modes_summary(&args).map_err(|e| ApiError::of(&server, e))?;
        to_json(&summary)
    })
    .await
}

/// `GET /api/hull`: `gridmap hull --json`.
pub(crate) async fn hull(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let cli = parse(&command_line(&server, &["hull"], &params, &HULL, true)?)?;
        let Some(Command::Hull(args)) = cli.command else {
            unreachable!("the hull command was given")
        };
        let report = global::hull_report(&args).map_err(|e| ApiError::of(&server, e))?;
        to_json(&report)
    })
    .await
}

/// `GET /api/steer`: `gridmap steer --json` of one run (200 whether or not it reached the
/// target: the report says, with `unreachable` naming why where a node of every mode played
/// lies between start and target), plus `path`: `[t_s, [x1_um, x2_um]]` per control step
/// and at the end (the states of `--csv`), for drawing.
pub(crate) async fn steer(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let cli = parse(&command_line(&server, &["steer"], &params, &STEER, true)?)?;
        let Some(Command::Steer(args)) = cli.command else {
            unreachable!("the steer command was given")
        };
        // A given step bounds the run's steps in advance; automatic steps are bounded by
        // the stall rule (`steer::simulate::STALL_STEPS`) and the page's two particles and
        // at most 20 modes (steps of milliseconds and more).
        if let Some(step) = args.control.step.0 {
            let steps = args.timeout / step;
            if steps > MAX_STEER_STEPS {
                return Err(ApiError::bad(format!(
                    "timeout={}s: {steps:.0} control steps of {step} s, more than the {MAX_STEER_STEPS} one request may run",
                    args.timeout
                )));
            }
        }
        let one = steer::steer_one(&args).map_err(|e| ApiError::of(&server, e))?;
        let Json(mut report) = to_json(&one.report(&args))?;
        // The path to draw: each control step's time and true state (the rows of --csv),
        // then the end.
        let mut path: Vec<Value> = one.run.steps.iter().map(|s| json!([s.t_s, s.x_um])).collect();
        path.push(json!([one.run.time_s, one.run.end_um]));
        if let Some(object) = report.as_object_mut() {
            object.insert("path".into(), Value::Array(path));
        }
        Ok(Json(report))
    })
    .await
}

/// `field show --json` of an upload.
fn show(server: &Server, path: &std::path::Path, params: &[(String, String)]) -> Result<Value, ApiError> {
    let file = path.display().to_string();
    let mut argv = command_line(server, &["field", "show"], params, &FIELD_SHOW, true)?;
    argv.insert(3, file);
    let cli = parse(&argv)?;
    let Some(Command::Field(FieldCommand::Show(args))) = cli.command else {
        unreachable!("the field show command was given")
    };
    field::show_json(&args).map_err(|e| ApiError::of(server, e))
}

/// `POST /api/field?name=chip.csv[&field-units=...]`: the body is a field file (as `--field`
/// reads it). Answers `{"field": ID, "name": ..., "show": <gridmap field show --json>}`; the
/// ID is the `field` parameter of the other endpoints. A file the reader refuses is not kept.
pub(crate) async fn upload_field(State(server): State<Arc<Server>>, Query(params): Params, body: Bytes) -> Answer {
    blocking(move || {
        let mut name = "field.csv".to_string();
        let mut rest = Vec::new();
        for (k, v) in params {
            if k == "name" {
                name = v;
            } else {
                rest.push((k, v));
            }
        }
        if body.is_empty() {
            return Err(ApiError::bad(format!("{name}: the upload is empty")));
        }
        let (id, path) = server
            .uploads
            .add(&name, &body)
            .map_err(|e| ApiError::status(StatusCode::INTERNAL_SERVER_ERROR, format!("storing the upload: {e}")))?;
        let answer = show(&server, &path, &rest);
        match answer {
            Ok(report) => {
                let kept = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                Ok(Json(json!({ "field": id, "name": kept, "show": report })))
            }
            Err(e) => {
                server.uploads.remove(&id);
                Err(e)
            }
        }
    })
    .await
}

/// `GET /api/field/{id}`: an upload's `field show --json` again (a page restored from its URL).
pub(crate) async fn field(State(server): State<Arc<Server>>, Path(id): Path<String>, Query(params): Params) -> Answer {
    blocking(move || {
        let path = server.uploads.path(&id).ok_or_else(|| {
            ApiError::status(
                StatusCode::NOT_FOUND,
                format!("field={id}: no such upload: upload the file again"),
            )
        })?;
        let report = show(&server, &path, &params)?;
        let kept = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Json(json!({ "field": id, "name": kept, "show": report })))
    })
    .await
}

/// A sweep's options, validated as `gridmap sweep` validates them, and its work.
fn sweep_options(server: &Server, params: &[(String, String)]) -> Result<(SweepArgs, f64), ApiError> {
    let cli = parse(&command_line(server, &["sweep"], params, &SWEEP, true)?)?;
    let Some(Command::Sweep(args)) = cli.command else {
        unreachable!("the sweep command was given")
    };
    let spec = sweep::spec_of(&args).map_err(|e| ApiError::of(server, e))?;
    sweep::check_sweep_options(&args, &spec).map_err(|e| ApiError::of(server, e))?;
    let work = sweep::sweep_work(&spec, spec.samples, args.direct);
    Ok((args, work))
}

/// `GET /api/sweep`: `gridmap sweep --json` (the records), for sweeps of a few seconds;
/// longer ones run as jobs (`POST`).
pub(crate) async fn sweep(State(server): State<Arc<Server>>, Query(params): Params) -> Answer {
    blocking(move || {
        let (args, work) = sweep_options(&server, &params)?;
        if work > MAX_SYNC_SWEEP_WORK {
            return Err(ApiError::bad(format!(
                "this sweep is about {:.0} s of work, more than one request waits for: start it as a job (POST /api/sweep) to see its progress and cancel it",
                work / 3e9
            )));
        }
        let records = super::jobs::run_sweep(&server, &args, None).map_err(|e| ApiError::of(&server, e))?;
        to_json(&records)
    })
    .await
}

/// `POST /api/sweep`: starts the sweep as a job; `{"job": ID, "total": samples x particle
/// counts}`. Poll `GET /api/jobs/ID`, cancel with `DELETE /api/jobs/ID`.
pub(crate) async fn start_sweep(
    State(server): State<Arc<Server>>,
    Query(params): Params,
) -> Result<Response, ApiError> {
    let (args, work) = {
        let server = server.clone();
        blocking(move || sweep_options(&server, &params)).await?
    };
    if work > MAX_JOB_SWEEP_WORK {
        return Err(ApiError::bad(format!(
            "this sweep is about {:.0} minutes of work, more than the server runs (about 10): use fewer samples or `gridmap sweep --shard` on a cluster",
            work / 3e9 / 60.0
        )));
    }
    let job = super::jobs::start(&server, args)?;
    Ok((StatusCode::ACCEPTED, Json(job)).into_response())
}

/// `GET /api/jobs/{id}`: a job's state, progress and, once done, its result.
pub(crate) async fn job(State(server): State<Arc<Server>>, Path(id): Path<u64>) -> Answer {
    server
        .jobs
        .status(id)
        .map(Json)
        .ok_or_else(|| ApiError::status(StatusCode::NOT_FOUND, format!("no job {id}")))
}

/// `DELETE /api/jobs/{id}`: cancels a running job (it stops at its next part).
pub(crate) async fn cancel_job(State(server): State<Arc<Server>>, Path(id): Path<u64>) -> Answer {
    server
        .jobs
        .cancel(id)
        .map(Json)
        .ok_or_else(|| ApiError::status(StatusCode::NOT_FOUND, format!("no job {id}")))
}
