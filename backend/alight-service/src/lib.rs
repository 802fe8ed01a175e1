//! alight's onboard service (`alight serve`): the landing loop on its own thread at 20 Hz, an
//! HTTP/WebSocket API for the operator, a flight recorder, and flight plots.
//!
//! The loop thread owns the vehicle; the HTTP side only reads snapshots (`watch`), sends
//! operator requests (`mpsc`) and fans events out (`broadcast`), so no client can slow it.
//!
//! # Layout
//! - [`settings`]: [`ServiceSettings`], [`LoopOptions`], the token rules.
//! - [`pilot`]: the [`Pilot`] seam between the runner and the landing loop; operator actions,
//!   video frames, tick output.
//! - [`flight`]: the [`Pilot`] over `alight-autopilot`'s control loop and any vehicle,
//!   detection on its own thread. The concrete vehicles (the simulator, the DJI Payload SDK,
//!   MAVLink) and `alight serve` as a library call are `alight-onboard`'s.
//! - [`jpeg`]: the video view's annotation and JPEG encoding (OpenCV).
//! - [`runner`]: the loop thread: pacing, operator requests, publishing.
//! - [`recorder`]: one JSON-lines flight log per armed flight, written off the loop thread.
//! - [`metrics`]: lock-free Prometheus metrics.
//! - [`notify`]: systemd notifications: ready, the loop's watchdog keep-alive, stopping.
//! - [`api`]: the axum router: handlers, auth, errors, WebSocket, MJPEG, OpenAPI.
//! - [`server`]: start / run / stop the whole service.
//! - [`plot`]: `alight plot`: a flight log drawn as the paper's figures.
//! - [`error`]: [`ServiceError`], the typed start-up and run errors.

pub mod api;
pub mod error;
pub mod event;
pub mod flight;
pub mod jpeg;
pub mod metrics;
pub mod notify;
pub mod pilot;
pub mod plot;
pub mod recorder;
pub mod runner;
pub mod server;
pub mod settings;
pub mod tls;
pub mod transport;

pub use error::ServiceError;
pub use pilot::{ArmRefused, OperatorActions, Pilot, TickOutput};
pub use server::{serve, shutdown_signal, start, Running, StartOptions};
pub use settings::{LoopOptions, ServiceSettings};
