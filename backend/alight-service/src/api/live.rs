//! `GET /api/live`: a WebSocket with the status at 10 Hz (`{"type":"status","data":...}`) and
//! events as they happen (`{"type":"event","time_s":...,"event":{...}}`).
//!
//! Each client has its own task: the status comes from a `watch` (a slow client only ever sees
//! the newest), events from a `broadcast` (a slow client skips what it missed). A client that
//! does not take a message within [`SEND_TIMEOUT`] is disconnected. Nothing here can make the
//! loop wait.

use super::auth::{Access, Role};
use super::{ApiError, AppState};
use crate::metrics::Metrics;
use crate::pilot::AbortReason;
use crate::runner::{OperatorRequest, Status};
use alight_autopilot::TickRecord;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{FromRequestParts, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use serde::Serialize;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::broadcast::error::RecvError;

/// A client that cannot take one message in this long is dropped.
const SEND_TIMEOUT: Duration = Duration::from_secs(5);

/// The serialized status message: `data` is the body of `GET /api/status`.
pub fn status_message(status: &Status, metrics: &Metrics) -> Arc<str> {
    #[derive(Serialize)]
    struct StatusMessage<'a> {
        #[serde(rename = "type")]
        kind: &'static str,
        data: StatusBody<'a>,
    }
    let msg = StatusMessage {
        kind: "status",
        data: status_body(status, metrics),
    };
    match serde_json::to_string(&msg) {
        Ok(text) => Arc::from(text),
        Err(e) => {
            tracing::warn!("status message not serialized: {e}");
            Arc::from(r#"{"type":"status","data":null}"#)
        }
    }
}

/// What `GET /api/status` and the live feed's status messages carry: the loop's tick record,
/// and `recorder_fault`, why flight logs are not being written (`null` while they are).
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct StatusBody<'a> {
    #[serde(flatten)]
    pub record: &'a TickRecord,
    pub recorder_fault: Option<String>,
}

pub fn status_body<'a>(status: &'a Status, metrics: &Metrics) -> StatusBody<'a> {
    StatusBody {
        record: &status.record,
        recorder_fault: metrics.recorder_fault(),
    }
}

/// The WebSocket handshake (RFC 6455 section 4.1) on this route, one header per line, as the
/// OpenAPI document gives it (`params` of [`upgrade`], the patterns are the same rules):
/// `Connection` lists the token `upgrade`, `Upgrade` is `websocket` (both case-insensitive),
/// `Sec-WebSocket-Version` is `13` and `Sec-WebSocket-Key` is 16 bytes in base64. A plain GET
/// (a browser's address bar, a generic HTTP client) gets a JSON 400 at once, not a hang.
fn check_handshake(headers: &HeaderMap) -> Result<(), ApiError> {
    let value = |name: &header::HeaderName| headers.get(name).and_then(|v| v.to_str().ok());
    let connection_upgrade = value(&header::CONNECTION).is_some_and(|v| {
        v.split(',')
            .any(|t| t.trim_matches([' ', '\t']).eq_ignore_ascii_case("upgrade"))
    });
    let problem = if !connection_upgrade {
        "`Connection` must list `Upgrade`"
    } else if !value(&header::UPGRADE).is_some_and(|v| v.eq_ignore_ascii_case("websocket")) {
        "`Upgrade` must be `websocket`"
    } else if value(&header::SEC_WEBSOCKET_VERSION) != Some("13") {
        "`Sec-WebSocket-Version` must be 13"
    } else if !value(&header::SEC_WEBSOCKET_KEY).is_some_and(is_websocket_key) {
        "`Sec-WebSocket-Key` must be 16 bytes in base64"
    } else {
        return Ok(());
    };
    Err(ApiError::new(
        StatusCode::BAD_REQUEST,
        "bad_handshake",
        format!("/api/live is a WebSocket: {problem}"),
    ))
}

/// 16 bytes in base64: 22 characters of the alphabet, the last of them with its low 4 bits
/// zero (`A`, `Q`, `g`, `w`), then `==`.
fn is_websocket_key(key: &str) -> bool {
    let b = key.as_bytes();
    let alphabet = |c: &u8| c.is_ascii_alphanumeric() || *c == b'+' || *c == b'/';
    b.len() == 24
        && b[..21].iter().all(alphabet)
        && matches!(b[21], b'A' | b'Q' | b'g' | b'w')
        && &b[22..] == b"=="
}

#[utoipa::path(get, path = "/api/live", tag = "status", security(("bearer" = [])),
    params(
        ("token" = Option<String>, Query, description = "The token, if not sent as a header"),
        ("Connection" = String, Header, description = "Lists the token `Upgrade`",
            pattern = "^([^,]*,)*[ \\t]*[Uu][Pp][Gg][Rr][Aa][Dd][Ee][ \\t]*(,[^,]*)*$",
            example = "Upgrade"),
        ("Upgrade" = String, Header, description = "`websocket`",
            pattern = "^[Ww][Ee][Bb][Ss][Oo][Cc][Kk][Ee][Tt]$", example = "websocket"),
        ("Sec-WebSocket-Version" = String, Header, pattern = "^13$", example = "13"),
        ("Sec-WebSocket-Key" = String, Header, description = "16 random bytes in base64",
            pattern = "^[A-Za-z0-9+/]{21}[AQgw]==$", example = "dGhlIHNhbXBsZSBub25jZQ=="),
    ),
    responses(
        (status = 101, description = "WebSocket: status at 10 Hz and events"),
        (status = 400, description = "Not a WebSocket handshake (a plain GET)",
            body = super::ApiError),
        (status = 401, body = super::ApiError), (status = 403, body = super::ApiError),
        (status = 426, description = "This connection cannot be upgraded", body = super::ApiError),
        (status = 429, body = super::ApiError)))]
pub async fn upgrade(State(state): State<AppState>, req: Request) -> Response {
    let (mut parts, _) = req.into_parts();
    let role = match super::authorize(&state, Access::Live, &parts) {
        Ok(role) => role,
        Err(denied) => return denied.into_response(),
    };
    if let Err(e) = check_handshake(&parts.headers) {
        return e.into_response();
    }
    let ws = match WebSocketUpgrade::from_request_parts(&mut parts, &state).await {
        Ok(ws) => ws,
        Err(rejection) => {
            let detail = rejection.body_text();
            return ApiError::new(rejection.status(), "bad_handshake", detail).into_response();
        }
    };
    let operator = role == Some(Role::Operator);
    ws.max_message_size(super::MAX_BODY_BYTES)
        .on_upgrade(move |socket| client(state, socket, operator))
}

/// Counts the client while it is connected; on the last operator's disconnect during a landing,
/// aborts if the configuration says to hover on client loss (a viewer's screen never keeps a
/// landing going).
struct ClientGuard {
    state: AppState,
    operator: bool,
}

impl ClientGuard {
    fn new(state: AppState, operator: bool) -> Self {
        state.metrics.live_clients.fetch_add(1, Ordering::SeqCst);
        if operator {
            state
                .metrics
                .operator_live_clients
                .fetch_add(1, Ordering::SeqCst);
        }
        ClientGuard { state, operator }
    }
}

impl Drop for ClientGuard {
    fn drop(&mut self) {
        let metrics = &self.state.metrics;
        metrics.live_clients.fetch_sub(1, Ordering::SeqCst);
        if !self.operator {
            return;
        }
        let left = metrics.operator_live_clients.fetch_sub(1, Ordering::SeqCst) - 1;
        let shutting_down = *self.state.shutting_down.borrow();
        if left == 0
            && self.state.hover_on_client_loss
            && !shutting_down
            && self.state.handles.status.borrow().record.armed
        {
            tracing::warn!("last dashboard connection lost during a landing: aborting");
            let req = OperatorRequest::Abort {
                reason: AbortReason::ClientLost,
            };
            if self.state.handles.operator.try_send(req).is_err() {
                tracing::error!("could not queue the client-loss abort");
            }
        }
    }
}

async fn client(state: AppState, socket: WebSocket, operator: bool) {
    let _guard = ClientGuard::new(state.clone(), operator);
    let (mut tx, mut rx) = socket.split();
    let mut status = state.live_status.subscribe();
    let mut events = state.handles.events.subscribe();
    let mut shutting_down = state.shutting_down.clone();
    // The first message is the status as it is now.
    let first = status_message(&state.handles.status.borrow().clone(), &state.metrics);
    if send(&mut tx, &first).await != Sent::Yes {
        return;
    }
    loop {
        let msg: Arc<str> = tokio::select! {
            changed = status.changed() => {
                if changed.is_err() {
                    break;
                }
                status.borrow_and_update().clone()
            }
            ev = events.recv() => match ev {
                Ok(m) => m,
                Err(RecvError::Lagged(n)) => {
                    state.metrics.live_lagged.fetch_add(n, Ordering::Relaxed);
                    continue;
                }
                Err(RecvError::Closed) => break,
            },
            incoming = rx.next() => match incoming {
                // Clients have nothing to say; pings are answered by the library.
                Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break,
                Some(Ok(_)) => continue,
            },
            _ = shutting_down.changed() => break,
        };
        match send(&mut tx, &msg).await {
            Sent::Yes => {}
            Sent::Closed => break,
            Sent::TimedOut => {
                state.metrics.live_dropped.fetch_add(1, Ordering::Relaxed);
                tracing::info!(
                    "live-feed client took no message for {SEND_TIMEOUT:?}: disconnected"
                );
                break;
            }
        }
    }
    let _ = tx.send(Message::Close(None)).await;
}

/// How a send ended.
#[derive(Debug, PartialEq, Eq)]
enum Sent {
    Yes,
    /// The connection is gone.
    Closed,
    /// The client took nothing for [`SEND_TIMEOUT`].
    TimedOut,
}

async fn send<S>(tx: &mut S, msg: &str) -> Sent
where
    S: futures_util::Sink<Message> + Unpin,
{
    let m = Message::Text(msg.into());
    match tokio::time::timeout(SEND_TIMEOUT, tx.send(m)).await {
        Ok(Ok(())) => Sent::Yes,
        Ok(Err(_)) => Sent::Closed,
        Err(_) => Sent::TimedOut,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    #[test]
    fn websocket_keys_are_16_bytes_in_base64() {
        for key in [
            "dGhlIHNhbXBsZSBub25jZQ==",
            "AAAAAAAAAAAAAAAAAAAAAA==",
            "+/+/+/+/+/+/+/+/+/+/+w==",
        ] {
            assert!(is_websocket_key(key), "{key}");
        }
        for key in [
            "",
            "dGhlIHNhbXBsZSBub25jZR==",
            "dGhlIHNhbXBsZSBub25jZQ=",
            "dGhlIHNhbXBsZSBub25jZQ===",
            "dGhlIHNhbXBsZSBub25jZQ",
            "dGhlIHNhbXBsZSBub25j-Q==",
            "dGhlIHNhbXBsZSBub25jZQ\u{e9}=",
        ] {
            assert!(!is_websocket_key(key), "{key}");
        }
    }

    #[test]
    fn the_connection_header_lists_upgrade_as_a_token() {
        let with = |connection: &str| {
            let mut h = HeaderMap::new();
            h.insert(
                header::CONNECTION,
                HeaderValue::from_str(connection).unwrap(),
            );
            h.insert(header::UPGRADE, HeaderValue::from_static("WebSocket"));
            h.insert(
                header::SEC_WEBSOCKET_VERSION,
                HeaderValue::from_static("13"),
            );
            h.insert(
                header::SEC_WEBSOCKET_KEY,
                HeaderValue::from_static("dGhlIHNhbXBsZSBub25jZQ=="),
            );
            check_handshake(&h).is_ok()
        };
        for ok in [
            "Upgrade",
            "upgrade",
            "keep-alive, Upgrade",
            "Upgrade,\tfoo",
            ",UPGRADE,",
        ] {
            assert!(with(ok), "{ok}");
        }
        for refused in ["keep-alive", "upgrades", "up grade", "", "Upgrade-Insecure"] {
            assert!(!with(refused), "{refused}");
        }
    }
}
