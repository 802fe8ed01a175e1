//! Request handlers: snapshots out, operator requests in.

use super::error::ApiError;
use super::{AppState, MAX_BODY_BYTES};
use crate::pilot::{AbortReason, PadSummary};
use crate::recorder::{self, FlightSummary};
use crate::runner::OperatorRequest;
use alight_core::PolicyParams;
use axum::body::{Body, Bytes};
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// How long an arm request waits for the loop's verdict (the loop answers at its next tick).
const ARM_REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// `PUT /api/pad` body.
#[derive(Debug, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SelectPad {
    /// A pad id from `GET /api/pads`.
    pub id: String,
}

/// The answer to an accepted operator request.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Accepted {
    pub accepted: bool,
    /// What happens next, in words.
    pub detail: String,
}

/// `GET /api/pads` body.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct PadList {
    pub selected: String,
    pub pads: Vec<PadSummary>,
}

/// `GET /api/flights` body.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct FlightList {
    pub flights: Vec<FlightSummary>,
}

/// `GET /healthz` body.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Health {
    pub ok: bool,
    /// Control ticks since start.
    pub tick: u64,
    pub mode: String,
}

/// The latest tick record: mode, armed, pad, sensor, zoom, angles, detection, command, vehicle;
/// and `recorder_fault`, why flight logs are not being written (`null` while they are).
#[utoipa::path(get, path = "/api/status", tag = "status",
    responses((status = 200, description = "The latest control tick's record, and `recorder_fault`", body = super::live::StatusBody)))]
pub async fn status(State(state): State<AppState>) -> Response {
    let status = state.handles.status.borrow().clone();
    Json(super::live::status_body(&status, &state.metrics)).into_response()
}

fn selected_pad(state: &AppState) -> String {
    let status = state.handles.status.borrow().clone();
    status.record.pad.clone()
}

/// The state timeouts of the policy the loop runs (SPEC §5 rule 2), seconds: the dashboard's
/// state diagram labels its timed transitions with them.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct StateTimeouts {
    /// Static Search -> Search Down.
    pub static_search: f64,
    /// Search Down -> Search Up.
    pub search_down: f64,
    /// Search Up -> Search Down.
    pub search_up: f64,
    /// Zoom Out 1 -> Static Search.
    pub zoom_out_1: f64,
    /// Zoom Out 2 -> Ascent.
    pub zoom_out_2: f64,
    /// Ascent -> Static Search.
    pub ascent: f64,
}

/// `GET /api/policy`: what the dashboard shows of the running policy.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct PolicySummary {
    pub timeouts_s: StateTimeouts,
}

impl PolicySummary {
    pub fn of(params: &PolicyParams) -> PolicySummary {
        let t = &params.timeouts;
        PolicySummary {
            timeouts_s: StateTimeouts {
                static_search: t.static_search.as_secs_f64(),
                search_down: t.search_down.as_secs_f64(),
                search_up: t.search_up.as_secs_f64(),
                zoom_out_1: t.zoom_out_1.as_secs_f64(),
                zoom_out_2: t.zoom_out_2.as_secs_f64(),
                ascent: t.ascent.as_secs_f64(),
            },
        }
    }
}

/// The running policy (fixed at start-up: a pad selected later changes none of it).
#[utoipa::path(get, path = "/api/policy", tag = "policy",
    responses((status = 200, body = PolicySummary)))]
pub async fn policy(State(state): State<AppState>) -> Json<PolicySummary> {
    Json(PolicySummary::clone(&state.policy))
}

/// The pads the operator can select.
#[utoipa::path(get, path = "/api/pads", tag = "pads",
    responses((status = 200, body = PadList)))]
pub async fn pads(State(state): State<AppState>) -> Json<PadList> {
    let selected = selected_pad(&state);
    let pads = state
        .pads
        .iter()
        .map(|p| PadSummary {
            selected: p.id == selected,
            ..p.clone()
        })
        .collect();
    Json(PadList { selected, pads })
}

/// Select the pad to land on; during a landing the landing restarts from Static Search.
#[utoipa::path(put, path = "/api/pad", tag = "pads", request_body = SelectPad,
    security(("bearer" = [])),
    responses(
        (status = 200, body = Accepted),
        (status = 400, description = "Malformed JSON", body = ApiError),
        (status = 401, body = ApiError), (status = 403, body = ApiError),
        (status = 429, description = "Too many wrong tokens from this address: see Retry-After",
            body = ApiError),
        (status = 413, body = ApiError), (status = 415, body = ApiError),
        (status = 422, description = "Unknown pad (with `valid_ids`) or wrong fields",
            body = ApiError)))]
pub async fn select_pad(State(state): State<AppState>, headers: HeaderMap, body: Body) -> Response {
    let req: SelectPad = match json_body(&headers, body).await {
        Ok(r) => r,
        Err(e) => return e.into_response(),
    };
    if !state.pads.iter().any(|p| p.id == req.id) {
        let mut e = ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "unknown_pad",
            format!("no pad has the id {:?}", req.id),
        );
        e.valid_ids = Some(state.pads.iter().map(|p| p.id.clone()).collect());
        return e.into_response();
    }
    let armed = state.handles.status.borrow().record.armed;
    let id = req.id.clone();
    if let Err(e) = send(&state, OperatorRequest::SelectPad { id }).await {
        return e.into_response();
    }
    let detail = if armed {
        format!(
            "pad {} selected; the landing restarts from static_search",
            req.id
        )
    } else {
        format!("pad {} selected", req.id)
    };
    Json(Accepted {
        accepted: true,
        detail,
    })
    .into_response()
}

/// Start the landing from Idle (authority, Static Search).
#[utoipa::path(post, path = "/api/arm", tag = "operator", security(("bearer" = [])),
    responses(
        (status = 200, body = Accepted),
        (status = 401, body = ApiError), (status = 403, body = ApiError),
        (status = 429, description = "Too many wrong tokens from this address: see Retry-After",
            body = ApiError),
        (status = 409, description = "Already armed or the vehicle is not ready",
            body = ApiError)))]
pub async fn arm(State(state): State<AppState>) -> Response {
    let (reply, verdict) = tokio::sync::oneshot::channel();
    if let Err(e) = send(&state, OperatorRequest::Arm { reply }).await {
        return e.into_response();
    }
    match tokio::time::timeout(ARM_REPLY_TIMEOUT, verdict).await {
        Ok(Ok(Ok(()))) => Json(Accepted {
            accepted: true,
            detail: "armed: the landing starts with static_search at the next tick".into(),
        })
        .into_response(),
        Ok(Ok(Err(refused))) => ApiError::conflict(refused.to_string()).into_response(),
        Ok(Err(_)) | Err(_) => {
            ApiError::unavailable("the control loop did not answer").into_response()
        }
    }
}

/// Abort from any state: zero velocity, zoom stopped, authority released, mode Aborted, at the
/// next tick.
#[utoipa::path(post, path = "/api/abort", tag = "operator", security(("bearer" = [])),
    responses(
        (status = 202, body = Accepted),
        (status = 401, body = ApiError), (status = 403, body = ApiError),
        (status = 429, description = "Too many wrong tokens from this address (never for the \
            operator's token): see Retry-After", body = ApiError)))]
pub async fn abort(State(state): State<AppState>) -> Response {
    let req = OperatorRequest::Abort {
        reason: AbortReason::Operator,
    };
    match send(&state, req).await {
        Ok(()) => (
            StatusCode::ACCEPTED,
            Json(Accepted {
                accepted: true,
                detail: "aborting at the next tick: hover, authority released".into(),
            }),
        )
            .into_response(),
        Err(e) => e.into_response(),
    }
}

async fn send(state: &AppState, req: OperatorRequest) -> Result<(), ApiError> {
    match tokio::time::timeout(Duration::from_secs(1), state.handles.operator.send(req)).await {
        Ok(Ok(())) => Ok(()),
        Ok(Err(_)) => Err(ApiError::unavailable("the control loop has stopped")),
        Err(_) => Err(ApiError::unavailable("the control loop is busy")),
    }
}

/// The recorder's flight logs.
#[utoipa::path(get, path = "/api/flights", tag = "flights",
    responses((status = 200, body = FlightList)))]
pub async fn flights(State(state): State<AppState>) -> Response {
    let dir = state.flights_dir.clone();
    let index = state.flight_index.clone();
    match tokio::task::spawn_blocking(move || index.list(&dir)).await {
        Ok(Ok(flights)) => Json(FlightList { flights }).into_response(),
        Ok(Err(e)) => ApiError::unavailable(format!("cannot list flights: {e}")).into_response(),
        Err(_) => ApiError::unavailable("cannot list flights").into_response(),
    }
}

/// One flight log as JSON lines (one control tick per line), without a torn last line.
#[utoipa::path(get, path = "/api/flights/{id}", tag = "flights",
    params(("id" = String, Path, description = "A flight id from `GET /api/flights`")),
    responses(
        (status = 200, description = "JSON lines", content_type = "application/x-ndjson",
            body = String),
        (status = 404, body = ApiError)))]
pub async fn flight(State(state): State<AppState>, Path(id): Path<String>) -> Response {
    let Some(path) = recorder::flight_path(&state.flights_dir, &id) else {
        return ApiError::not_found(format!("no flight {id:?}")).into_response();
    };
    match tokio::fs::read(&path).await {
        Ok(mut bytes) => {
            let (lines, torn) = recorder::without_torn_line(&bytes);
            if torn > 0 {
                tracing::warn!(path = %path.display(), torn_bytes = torn, "the flight log ends in a torn line (the writer was cut off): serving the complete lines");
                bytes.truncate(lines.len());
            }
            (
                [(header::CONTENT_TYPE, "application/x-ndjson")],
                Bytes::from(bytes),
            )
                .into_response()
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            ApiError::not_found(format!("no flight {id:?}")).into_response()
        }
        Err(e) => ApiError::unavailable(format!("cannot read flight {id}: {e}")).into_response(),
    }
}

/// Prometheus text exposition.
#[utoipa::path(get, path = "/metrics", tag = "service",
    responses((status = 200, description = "Prometheus text format", body = String)))]
pub async fn metrics(State(state): State<AppState>) -> Response {
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        state.metrics.render(),
    )
        .into_response()
}

/// Liveness: the loop is ticking. 503 when the loop thread stopped.
#[utoipa::path(get, path = "/healthz", tag = "service",
    responses((status = 200, body = Health), (status = 503, body = Health)))]
pub async fn healthz(State(state): State<AppState>) -> Response {
    let status = state.handles.status.borrow().clone();
    let running = !state.handles.operator.is_closed();
    let body = Health {
        ok: running,
        tick: status.tick,
        mode: status.record.mode.to_string(),
    };
    let code = if running {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (code, Json(body)).into_response()
}

/// Read a JSON body of at most [`MAX_BODY_BYTES`]: 415 without a JSON content type, 413 when
/// too large, 400 when not JSON, 422 when JSON of the wrong shape (types, unknown fields).
async fn json_body<T: serde::de::DeserializeOwned>(
    headers: &HeaderMap,
    body: Body,
) -> Result<T, ApiError> {
    let json = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.split(';').next())
        .is_some_and(|v| v.trim().eq_ignore_ascii_case("application/json"));
    if !json {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            "send the body as Content-Type: application/json",
        ));
    }
    let bytes = axum::body::to_bytes(body, MAX_BODY_BYTES)
        .await
        .map_err(|_| ApiError::for_status(StatusCode::PAYLOAD_TOO_LARGE))?;
    let invalid =
        |detail: String| ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_body", detail);
    let value: serde_json::Value = serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::new(StatusCode::BAD_REQUEST, "malformed_json", e.to_string()))?;
    // serde would read a struct from an array too; the API takes objects only.
    if !value.is_object() {
        return Err(invalid("the body must be a JSON object".into()));
    }
    serde_json::from_value(value).map_err(|e| invalid(e.to_string()))
}
