//! `GET /api/video.mjpeg`: the newest camera frame, annotated and JPEG-encoded, as
//! `multipart/x-mixed-replace`, at most [`MAX_FPS`] frames per second.
//!
//! The loop only drops an `Arc` of the newest frame into a `watch` slot; each client waits for
//! a new frame, then encodes it on the blocking pool (never on the loop thread, never on an
//! async worker). A slow client simply sees fewer frames.

use super::error::ApiError;
use super::AppState;
use crate::pilot::VideoFrame;
use axum::body::{Body, Bytes};
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;
use tokio::time::Instant;

/// Frames per second sent at most.
pub const MAX_FPS: u32 = 10;
const BOUNDARY: &str = "alightframe";

/// Draws the overlay on a frame and encodes it as JPEG (downscaled).
pub type JpegEncoder = Arc<dyn Fn(&VideoFrame) -> Result<Vec<u8>, String> + Send + Sync>;

struct VideoClient {
    state: AppState,
    frames: watch::Receiver<Option<Arc<VideoFrame>>>,
    shutting_down: watch::Receiver<bool>,
    encoder: JpegEncoder,
    next_at: Instant,
}

impl Drop for VideoClient {
    fn drop(&mut self) {
        self.state
            .metrics
            .video_clients
            .fetch_sub(1, Ordering::SeqCst);
    }
}

#[utoipa::path(get, path = "/api/video.mjpeg", tag = "status",
    responses(
        (status = 200, description = "multipart/x-mixed-replace JPEG stream",
            content_type = "multipart/x-mixed-replace"),
        (status = 503, description = "This build has no video encoder", body = ApiError)))]
pub async fn stream(State(state): State<AppState>) -> Response {
    let Some(encoder) = state.video_encoder.clone() else {
        return ApiError::unavailable("this service was started without a video encoder")
            .into_response();
    };
    state.metrics.video_clients.fetch_add(1, Ordering::SeqCst);
    let mut frames = state.handles.video.clone();
    // Send the current frame (if any) right away.
    frames.mark_changed();
    let client = VideoClient {
        shutting_down: state.shutting_down.clone(),
        state,
        frames,
        encoder,
        next_at: Instant::now(),
    };
    let body = futures_util::stream::unfold(client, next_part);
    (
        [(
            header::CONTENT_TYPE,
            format!("multipart/x-mixed-replace; boundary={BOUNDARY}"),
        )],
        Body::from_stream(body),
    )
        .into_response()
}

async fn next_part(mut c: VideoClient) -> Option<(Result<Bytes, std::io::Error>, VideoClient)> {
    loop {
        tokio::select! {
            _ = tokio::time::sleep_until(c.next_at) => {}
            _ = c.shutting_down.changed() => return None,
        }
        tokio::select! {
            changed = c.frames.changed() => changed.ok()?,
            _ = c.shutting_down.changed() => return None,
        }
        let Some(frame) = c.frames.borrow_and_update().clone() else {
            continue;
        };
        c.next_at = Instant::now() + Duration::from_secs(1) / MAX_FPS;
        let encoder = c.encoder.clone();
        let jpeg = match tokio::task::spawn_blocking(move || encoder(&frame)).await {
            Ok(Ok(jpeg)) => jpeg,
            Ok(Err(e)) => {
                tracing::warn!("video frame not encoded: {e}");
                continue;
            }
            Err(_) => return None,
        };
        let mut part = format!(
            "--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
            jpeg.len()
        )
        .into_bytes();
        part.extend_from_slice(&jpeg);
        part.extend_from_slice(b"\r\n");
        return Some((Ok(Bytes::from(part)), c));
    }
}
