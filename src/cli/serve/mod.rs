//! `gridmap serve`: the explorer in the browser. A local HTTP server (axum on tokio) serves
//! the page (`page/`, embedded with `include_str!`: no network, no CDN) and JSON endpoints
//! that are the commands' `--json` reports. A request's parameters are the command's flags,
//! parsed by the command line's own parser and validated by the same code (`api`), so the
//! page, a notebook and the command line cannot read an option differently. CPU work runs in
//! `spawn_blocking`, so a long request does not hold up the others; sweeps run as jobs with
//! progress and cancellation (`jobs`); uploaded field files live in a temporary folder
//! (`uploads`) removed when the server stops.

mod api;
mod jobs;
mod uploads;

use super::args::ServeArgs;
use super::error::{AppError, failed, usage};
use super::say;
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::{get, post};
use gridmap::kernels::backend::BackendPolicy;
use std::sync::Arc;

/// What every handler shares.
pub(crate) struct Server {
    /// Where the kernels run (the global --backend and --adapter).
    pub(crate) policy: BackendPolicy,
    pub(crate) uploads: uploads::Uploads,
    pub(crate) jobs: jobs::Jobs,
}

const INDEX_HTML: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const STYLE_CSS: &str = include_str!("page/style.css");

fn asset(kind: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, kind), (header::CACHE_CONTROL, "no-cache")],
        body,
    )
}

/// The routes: the page and its assets, and the API (docs/serve.md lists it).
pub(crate) fn router(server: Arc<Server>, max_upload: usize) -> Router {
    Router::new()
        .route("/", get(|| async { asset("text/html; charset=utf-8", INDEX_HTML) }))
        .route(
            "/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/style.css",
            get(|| async { asset("text/css; charset=utf-8", STYLE_CSS) }),
        )
        .route("/api/info", get(api::info))
        .route("/api/map", get(api::map))
        .route("/api/map/cells", get(api::cells))
        .route("/api/modes", get(api::modes))
        .route("/api/hull", get(api::hull))
        .route("/api/steer", get(api::steer))
        .route(
            "/api/field",
            post(api::upload_field).layer(DefaultBodyLimit::max(max_upload)),
        )
        .route("/api/field/{id}", get(api::field))
        .route("/api/sweep", get(api::sweep).post(api::start_sweep))
        .route("/api/jobs/{id}", get(api::job).delete(api::cancel_job))
        .fallback(api::not_found)
        .with_state(server)
}

pub fn serve_command(args: &ServeArgs, policy: &BackendPolicy) -> Result<(), AppError> {
    super::QUIET_NOTES.store(true, std::sync::atomic::Ordering::Relaxed);
    let max_upload = args.max_upload << 20;
    let uploads =
        uploads::Uploads::new(max_upload).map_err(|e| failed(format!("a temporary folder for uploads: {e}")))?;
    super::interrupt::remove_on_interrupt(uploads.root());
    let server = Arc::new(Server {
        policy: policy.clone(),
        uploads,
        jobs: jobs::Jobs::default(),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| failed(format!("starting the server's runtime: {e}")))?;
    let result = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind((args.bind, args.port))
            .await
            .map_err(|e| {
                usage(
                    "--port",
                    args.port,
                    format!("cannot listen on {}:{}: {e}", args.bind, args.port),
                )
            })?;
        let addr = listener
            .local_addr()
            .map_err(|e| failed(format!("the listening address: {e}")))?;
        let url = format!("http://{addr}/");
        say!("gridmap serve: listening on {url}");
        if !args.bind.is_loopback() {
            eprintln!(
                "note: --bind {}: the server is reachable from other machines and has no authentication",
                args.bind
            );
        }
        if args.open {
            open_browser(&url);
        }
        axum::serve(listener, router(server.clone(), max_upload as usize))
            .await
            .map_err(|e| failed(format!("the server stopped: {e}")))
    });
    super::interrupt::remove_folders();
    result
}

/// Opens `url` in the desktop's browser, or says why not (the server keeps running).
fn open_browser(url: &str) {
    let opener = if cfg!(target_os = "macos") { "open" } else { "xdg-open" };
    let found = std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(opener).is_file()));
    if !found {
        eprintln!("note: --open: no {opener} on PATH; open {url} in a browser");
        return;
    }
    if let Err(e) = std::process::Command::new(opener)
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
    {
        eprintln!("note: --open: {opener} did not start ({e}); open {url} in a browser");
    }
}
