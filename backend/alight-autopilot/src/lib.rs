//! alight's landing loop, shared by the headless simulator runner (`alight-trials`) and the
//! onboard service (`alight-service`).
//!
//! One [`ControlLoop::tick`] reads the vehicle's telemetry and events, turns a new detector
//! result into the policy's angles (with the gimbal and zoom at the frame's capture), applies
//! the safety monitors (staleness, pilot override, authority and link loss), steps the pure
//! policy and sends its command to the [`alight_vehicle::Vehicle`]. It returns a
//! [`TickRecord`]: one line of a flight log, the body of `/api/status`. The loop is paced from
//! outside and never reads a clock.
//!
//! # Layout
//! - [`control`]: [`ControlLoop`], [`LoopConfig`], [`OperatorInput`]: the tick and its safety.
//! - [`detection`]: [`Detected`] (a detector result beside its frame's metadata) and the
//!   conversion to [`alight_core::PadDetection`] (SPEC §3).
//! - [`pacing`]: when the detector runs: [`DetectionPacer`] (lock-step, simulated latency) and
//!   [`DetectionWorker`] (a thread with a single-slot mailbox, real time).
//! - [`record`]: [`TickRecord`] and its parts, [`LoopEvent`], [`Fault`].
//! - [`replay`]: a flight log's [`FlightHeader`] and [`replay`] of its policy steps.

pub mod control;
pub mod detection;
pub mod history;
pub mod pacing;
pub mod record;
pub mod replay;

pub use control::{ControlLoop, LoopConfig, OperatorInput};
pub use detection::{to_pad_detection, Detected, DetectionError, FrameMeta};
pub use pacing::{DetectionPacer, DetectionWorker, PadDetector, WorkerError};
pub use record::{
    AbortReason, Angles, CommandRecord, DetectionRecord, EstimateRecord, Fault, LoopEvent,
    PolicyStep, TickRecord, VehicleRecord,
};
pub use replay::{
    read_log, replay, FlightHeader, ReplayError, ReplayReport, ReplayTick, FLIGHT_LOG_VERSION,
};

#[cfg(test)]
mod tests;
