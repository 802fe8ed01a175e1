//! The control loop as the runner drives it.
//!
//! [`Pilot`] is the seam between the service and the landing loop: the runner calls
//! [`Pilot::tick`] once per control period on its own thread, with the operator's requests
//! gathered since the last tick, and publishes what comes back. The implementation for the real
//! loop (`alight-autopilot`'s `ControlLoop` over a `Vehicle`) lives in [`crate::flight`].

use alight_autopilot::{FlightHeader, TickRecord};
use alight_core::{Mode, Sensor};
use alight_vehicle::Frame;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Duration;

/// A pad as the API lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct PadSummary {
    /// Identifier used by `PUT /api/pad`.
    pub id: String,
    pub name: String,
    /// The sensor the pad is landed with.
    #[schema(value_type = String, example = "zoom")]
    pub sensor: Sensor,
    /// The pad's tags as `family:id`.
    pub tags: Vec<String>,
    /// Currently selected.
    pub selected: bool,
}

/// Why autonomy was ended: the service asks with `Operator`, `ClientLost` or `Shutdown`; the
/// loop's own safety gives the others. The reason reaches the loop's event, its record while
/// the landing stays aborted (`abort_reason` of `/api/status`) and the flight log.
pub use alight_autopilot::AbortReason;

/// Why arming was refused (the body of the HTTP 409 and the `reason` of the operator event).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ArmRefused {
    #[error("already armed (mode {0})")]
    Active(Mode),
    /// An arm request earlier in the same tick was accepted.
    #[error("already armed")]
    ArmPending,
    #[error("an abort is pending")]
    AbortPending,
    #[error("vehicle not ready: the loop has not ticked yet")]
    NotTicked,
    #[error("vehicle not ready: the link to the aircraft is down")]
    LinkDown,
    #[error("vehicle not ready: no telemetry received yet")]
    NoTelemetry,
    #[error("vehicle not ready: the aircraft is on the ground")]
    OnGround,
}

/// As its text (the operator event's `reason`).
impl Serialize for ArmRefused {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// The operator's requests gathered for one tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OperatorActions {
    pub arm: bool,
    pub abort: Option<AbortReason>,
    /// A pad id already checked against [`Pilot::pads`].
    pub select_pad: Option<String>,
}

/// The newest frame and what to draw on it, handed to the video stream.
#[derive(Debug, Clone)]
pub struct VideoFrame {
    pub frame: Frame,
    pub mode: Mode,
    /// The newest detector result for the selected pad (it may come from an earlier frame;
    /// `alight_vision::annotate` scales its pixels to the drawn frame).
    pub detections: Option<Arc<alight_vision::FrameDetections>>,
}

/// What one tick produced.
#[derive(Debug, Clone)]
pub struct TickOutput {
    /// The tick's record: the body of `/api/status` and of each flight log line (its `events`:
    /// mode changes, faults, safety and operator actions as the loop saw them).
    pub record: TickRecord,
    /// A frame that arrived this tick, for the video view.
    pub frame: Option<Arc<VideoFrame>>,
    /// Time the detector spent on a result that arrived this tick.
    pub detection_time: Option<Duration>,
    /// When this tick took a new detection of the selected pad while armed: wall time from the
    /// vehicle handing that detection's frame over to this tick's velocity command being sent.
    pub frame_to_command: Option<Duration>,
}

/// The landing loop behind the runner. One owner (the runner's thread) calls it.
pub trait Pilot: Send + 'static {
    /// Every pad the operator can select.
    fn pads(&self) -> Vec<PadSummary>;
    /// `Ok` when arming now would start a landing; otherwise the reason (HTTP 409).
    fn can_arm(&self) -> Result<(), ArmRefused>;
    /// The first line of a flight log started now: the camera, the policy's parameters and
    /// every pad (what `alight replay` needs besides the ticks).
    fn flight_header(&self) -> FlightHeader;
    /// One control tick at `now` on the loop's clock.
    fn tick(&mut self, now: Duration, operator: OperatorActions) -> TickOutput;
    /// Leave the aircraft safe before the service stops: zero velocity, zoom stopped, gimbal
    /// reset, authority released.
    fn shutdown(&mut self, now: Duration) -> TickOutput;
}
