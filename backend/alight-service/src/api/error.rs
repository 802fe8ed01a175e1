//! The API's error body: `{"error": CODE, "detail": SENTENCE}` with a 4xx status, plus extra
//! fields where a client can act on them (`valid_ids`).

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;

/// An error answer.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct ApiError {
    #[serde(skip)]
    pub status: StatusCode,
    /// Machine-readable code (`unauthorized`, `forbidden`, `malformed_json`, ...).
    pub error: &'static str,
    /// A sentence for humans.
    pub detail: String,
    /// For `unknown_pad`: the ids that exist.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub valid_ids: Option<Vec<String>>,
}

impl ApiError {
    pub fn new(status: StatusCode, error: &'static str, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            error,
            detail: detail.into(),
            valid_ids: None,
        }
    }

    pub fn unauthorized(detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", detail)
    }

    pub fn forbidden(detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::FORBIDDEN, "forbidden", detail)
    }

    pub fn not_found(detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::NOT_FOUND, "not_found", detail)
    }

    pub fn conflict(detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::CONFLICT, "conflict", detail)
    }

    pub fn unavailable(detail: impl Into<String>) -> Self {
        ApiError::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", detail)
    }

    /// A generic error body for a bare status produced outside the handlers (405, 413, ...).
    pub fn for_status(status: StatusCode) -> Self {
        let (code, detail) = match status {
            StatusCode::METHOD_NOT_ALLOWED => ("method_not_allowed", "this method is not allowed"),
            StatusCode::NOT_FOUND => ("not_found", "no such route"),
            StatusCode::PAYLOAD_TOO_LARGE => ("body_too_large", "the body is over 16 KiB"),
            StatusCode::UNSUPPORTED_MEDIA_TYPE => {
                ("unsupported_media_type", "send application/json")
            }
            StatusCode::UNPROCESSABLE_ENTITY => ("invalid_body", "the body does not fit"),
            StatusCode::UPGRADE_REQUIRED | StatusCode::BAD_REQUEST => {
                ("bad_request", "the request is malformed")
            }
            s if s.is_client_error() => ("bad_request", "the request was refused"),
            _ => ("internal", "the request could not be served"),
        };
        ApiError::new(status, code, detail)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.status, Json(&self)).into_response()
    }
}
