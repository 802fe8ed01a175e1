//! The HTTP/WebSocket API, in JSON, with one name per concept shared with the policy and the
//! dashboard (modes by their SPEC §5 wire names). Handlers only read snapshots and send requests
//! to the loop; nothing here can block the loop thread.
//!
//! Every response gets the security headers; every 4xx/5xx is a JSON [`ApiError`]; unknown
//! routes and methods are JSON 404 / 405; bodies over [`MAX_BODY_BYTES`] are 413.

pub mod auth;
pub mod error;
pub(crate) mod handlers;
pub mod live;
pub mod openapi;
pub mod video;

use crate::metrics::Metrics;
use crate::pilot::PadSummary;
use crate::runner::LoopHandles;
use auth::{Access, Auth, Denied, Role};
use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, put};
use axum::Router;
pub use error::ApiError;
use std::path::PathBuf;
use std::sync::Arc;
use tokio::sync::watch;
use tower_http::set_header::SetResponseHeaderLayer;

/// The largest request body accepted (16 KiB); a larger one is refused with a JSON 413.
pub const MAX_BODY_BYTES: usize = 16 * 1024;

/// What every handler shares.
#[derive(Clone)]
pub struct AppState {
    pub handles: LoopHandles,
    pub auth: Auth,
    /// The pads the operator can choose from (fixed at start-up).
    pub pads: Arc<Vec<PadSummary>>,
    /// The policy the loop runs (fixed at start-up).
    pub policy: Arc<handlers::PolicySummary>,
    pub flights_dir: PathBuf,
    /// What `GET /api/flights` has counted of the logs in `flights_dir`.
    pub flight_index: Arc<crate::recorder::FlightIndex>,
    pub metrics: Arc<Metrics>,
    pub hover_on_client_loss: bool,
    /// Serialized `{"type":"status", ...}` at 10 Hz for `/api/live`.
    pub live_status: watch::Sender<Arc<str>>,
    /// Becomes true when the service stops; streaming handlers end.
    pub shutting_down: watch::Receiver<bool>,
    /// Annotates and encodes video frames; `None` serves 503 on the video route.
    pub video_encoder: Option<video::JpegEncoder>,
}

/// The full router: API, metrics, health, and the dashboard's static files if a directory is
/// given.
pub fn router(state: AppState, static_dir: Option<PathBuf>) -> Router {
    let reads = Router::new()
        .route("/api/status", get(handlers::status))
        .route("/api/pads", get(handlers::pads))
        .route("/api/policy", get(handlers::policy))
        .route("/api/flights", get(handlers::flights))
        .route("/api/flights/{id}", get(handlers::flight))
        .route("/api/video.mjpeg", get(video::stream))
        .route("/api/openapi.json", get(openapi::serve))
        .route("/metrics", get(handlers::metrics))
        .route_layer(middleware::from_fn_with_state(state.clone(), read_guard));
    let writes = Router::new()
        .route("/api/arm", post(handlers::arm))
        .route("/api/pad", put(handlers::select_pad))
        .route_layer(middleware::from_fn_with_state(state.clone(), write_guard));
    let abort = Router::new()
        .route("/api/abort", post(handlers::abort))
        .route_layer(middleware::from_fn_with_state(state.clone(), abort_guard));
    let mut app = Router::new()
        .merge(reads)
        .merge(writes)
        .merge(abort)
        // The WebSocket checks its own token (header or `?token=`) before upgrading.
        .route("/api/live", get(live::upgrade))
        .route("/healthz", get(handlers::healthz));
    app = match static_dir {
        Some(dir) => {
            let files = tower_http::services::ServeDir::new(dir).fallback(tower::service_fn(
                |_req: Request| async {
                    Ok::<_, std::convert::Infallible>(
                        ApiError::not_found("no such route").into_response(),
                    )
                },
            ));
            app.fallback_service(files)
        }
        None => app.fallback(|| async { ApiError::not_found("no such route") }),
    };
    app.with_state(state)
        .layer(middleware::from_fn(json_errors))
        .layer(middleware::from_fn(limit_body))
        .layer(tower_http::catch_panic::CatchPanicLayer::new())
        .layer(security_header(header::X_CONTENT_TYPE_OPTIONS, "nosniff"))
        .layer(security_header(header::X_FRAME_OPTIONS, "DENY"))
        .layer(security_header(
            header::CONTENT_SECURITY_POLICY,
            "default-src 'self'",
        ))
        .layer(security_header(header::REFERRER_POLICY, "no-referrer"))
        .layer(security_header(header::CACHE_CONTROL, "no-store"))
}

fn security_header(
    name: header::HeaderName,
    value: &'static str,
) -> SetResponseHeaderLayer<HeaderValue> {
    SetResponseHeaderLayer::overriding(name, HeaderValue::from_static(value))
}

async fn read_guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    guard(Access::Read, &state, req, next).await
}

async fn write_guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    guard(Access::Write, &state, req, next).await
}

async fn abort_guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    guard(Access::Abort, &state, req, next).await
}

async fn guard(access: Access, state: &AppState, req: Request, next: Next) -> Response {
    let (parts, body) = req.into_parts();
    match authorize(state, access, &parts) {
        Ok(_) => next.run(Request::from_parts(parts, body)).await,
        Err(denied) => denied.into_response(),
    }
}

/// Check a request's credential from its peer's address, now, counting refusals in the metrics.
pub(crate) fn authorize(
    state: &AppState,
    access: Access,
    parts: &axum::http::request::Parts,
) -> Result<Option<Role>, Denied> {
    use std::sync::atomic::Ordering;
    let client = parts
        .extensions
        .get::<axum::extract::ConnectInfo<crate::transport::ClientAddr>>()
        .map(|info| info.0 .0.ip());
    let result = state.auth.check(
        access,
        &parts.method,
        &parts.headers,
        parts.uri.query(),
        client,
        std::time::Instant::now(),
    );
    match &result {
        Err(Denied::WrongToken) => {
            state.metrics.auth_failures.fetch_add(1, Ordering::Relaxed);
            tracing::warn!(client = ?client, "wrong API token");
        }
        Err(Denied::Limited { .. }) => {
            state.metrics.auth_limited.fetch_add(1, Ordering::Relaxed);
        }
        _ => {}
    }
    result
}

/// Refuse a declared body over the limit before anything reads it (chunked bodies are limited
/// where they are read).
async fn limit_body(req: Request, next: Next) -> Response {
    let declared = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .map(|v| v.parse::<u64>());
    match declared {
        Some(Ok(n)) if n > MAX_BODY_BYTES as u64 => {
            ApiError::for_status(StatusCode::PAYLOAD_TOO_LARGE).into_response()
        }
        Some(Err(_)) => ApiError::new(StatusCode::BAD_REQUEST, "bad_request", "bad Content-Length")
            .into_response(),
        _ => next.run(req).await,
    }
}

/// Turn any error answer that is not JSON yet (axum's 405, a refused WebSocket upgrade, a
/// caught panic) into the JSON error body, keeping its status and headers such as `Allow`.
async fn json_errors(req: Request, next: Next) -> Response {
    let r = next.run(req).await;
    let status = r.status();
    if !(status.is_client_error() || status.is_server_error()) {
        return r;
    }
    let is_json = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if is_json {
        return r;
    }
    let (mut parts, _) = r.into_parts();
    let body = ApiError::for_status(status).into_response();
    let (body_parts, body) = body.into_parts();
    parts.headers.remove(header::CONTENT_LENGTH);
    if let Some(ct) = body_parts.headers.get(header::CONTENT_TYPE) {
        parts.headers.insert(header::CONTENT_TYPE, ct.clone());
    }
    Response::from_parts(parts, Body::new(body))
}

/// Keep `/api/live`'s status message fresh at 10 Hz, serialized once for every client.
pub async fn live_sampler(state: AppState) {
    let mut tick = tokio::time::interval(std::time::Duration::from_millis(100));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut shutting_down = state.shutting_down.clone();
    let mut last = u64::MAX;
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            _ = shutting_down.changed() => return,
        }
        if state.live_status.receiver_count() == 0 {
            continue;
        }
        let status = state.handles.status.borrow().clone();
        if status.tick == last {
            continue;
        }
        last = status.tick;
        state
            .live_status
            .send_replace(live::status_message(&status, &state.metrics));
    }
}
