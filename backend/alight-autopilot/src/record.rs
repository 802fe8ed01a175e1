//! What one control tick did, as data: [`TickRecord`] is one JSON line of a flight log and the
//! body of the service's `/api/status`. Names follow SPEC §3-5 (`phi`, `theta`, `psi`, `phi_g`,
//! `theta_g`, `phi_u`, `theta_v`; `S_p` is `area_fraction`; modes by wire name).

use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::estimate::EstimateUpdate;
use alight_core::observation::{GroundOffset, GroundVelocity};
use alight_core::{Command, Mode, Observation, PadDetection, Sensor, TagFamily};
use alight_vehicle::VehicleCall;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// One control tick.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// The loop's clock, seconds.
    pub time_s: f64,
    /// The mode after this tick.
    pub mode: Mode,
    /// The policy is flying the aircraft (an active mode).
    pub armed: bool,
    /// The selected pad's id.
    pub pad: String,
    /// The streaming sensor (from telemetry), if telemetry was ever received.
    pub sensor: Option<Sensor>,
    /// Zoom factor of the streaming sensor (1 for wide and IR).
    pub zoom: f64,
    /// Angles of the current detection; `None` when the pad is not present.
    pub angles: Option<Angles>,
    /// The current detection; `None` when the pad is not present.
    pub detection: Option<DetectionRecord>,
    /// The pad estimator's estimate now, while the current detection is part of it.
    pub estimate: Option<EstimateRecord>,
    /// What the estimator did with this tick's detection, if one came.
    pub estimate_update: Option<EstimateUpdate>,
    /// What was sent to the vehicle this tick.
    pub command: CommandRecord,
    pub vehicle: VehicleRecord,
    /// What happened this tick (mode changes, operator actions, safety actions).
    pub events: Vec<LoopEvent>,
    /// Why the landing was aborted, while it stays aborted (none in every other mode).
    pub abort_reason: Option<AbortReason>,
    /// Faults active this tick.
    pub faults: Vec<Fault>,
    /// What the policy was given this tick and what it decided (before the loop's safety
    /// holds): what `alight replay` feeds a policy again.
    pub policy: PolicyStep,
}

/// One step of the policy: its input and its output, exactly as the loop handed them over.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyStep {
    /// The loop's clock at the tick (`time_s` to the nanosecond).
    #[cfg_attr(feature = "schema", schema(value_type = alight_core::schema::Duration))]
    pub now: Duration,
    /// The loop built a fresh policy for the selected pad before this step (a pad was
    /// selected this tick).
    pub restarted: bool,
    pub observation: Observation,
    pub command: Command,
}

/// SPEC §3's angles of one detection, degrees. `phi_g` and `theta_g` are the gimbal's at the
/// frame's capture.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Angles {
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    pub phi_g: f64,
    pub theta_g: f64,
    pub phi_u: f64,
    pub theta_v: f64,
}

/// The pad estimator's state as the policy reads it.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimateRecord {
    /// Uncertainty of the pad's direction now, degrees (1 sigma).
    pub sigma_deg: f64,
    /// The height above the pad the aircraft's motion implies, m (none until it does).
    pub height_m: Option<f64>,
    /// The pad's ground position relative to the aircraft, along the heading (none until the
    /// height was learnt).
    #[serde(default)]
    pub ground: Option<GroundOffset>,
    /// The pad's own velocity over the ground, along the heading, and whether it moves (none
    /// until the height was learnt).
    #[serde(default)]
    pub pad_velocity: Option<GroundVelocity>,
}

/// A tag seen as part of the selected pad.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TagRecord {
    pub family: TagFamily,
    pub id: u32,
}

/// The current detection of the selected pad.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionRecord {
    pub tags: Vec<TagRecord>,
    /// Pad centre, pixels of the detected frame.
    pub center: [f64; 2],
    /// Pad corners, pixels of the detected frame (top-left, top-right, bottom-right,
    /// bottom-left as drawn).
    pub corners: [[f64; 2]; 4],
    /// `S_p`: the pad's area as a fraction of the frame's.
    pub area_fraction: f64,
    /// Age of the frame it came from, milliseconds.
    pub age_ms: f64,
}

/// The commands sent this tick. Velocity is what the aircraft was told (zero when nothing was
/// sent or the loop held position); gimbal, zoom and stream are `None` when nothing was sent.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandRecord {
    /// m/s.
    pub forward: f64,
    /// m/s.
    pub right: f64,
    /// m/s.
    pub up: f64,
    /// deg/s, clockwise.
    pub yaw: f64,
    pub gimbal: Option<GimbalCommand>,
    pub zoom: Option<ZoomAction>,
    pub stream: Option<Sensor>,
    /// `start_landing` was sent this tick.
    pub land: bool,
}

impl CommandRecord {
    pub(crate) fn idle() -> Self {
        CommandRecord::with_velocity(Velocity::ZERO)
    }

    pub(crate) fn with_velocity(v: Velocity) -> Self {
        CommandRecord {
            forward: v.forward_mps,
            right: v.right_mps,
            up: v.up_mps,
            yaw: v.yaw_rate_dps,
            gimbal: None,
            zoom: None,
            stream: None,
            land: false,
        }
    }
}

/// The vehicle's state as the loop sees it.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct VehicleRecord {
    pub on_ground: bool,
    /// alight holds joystick authority.
    pub authority: bool,
    /// The link to the aircraft is up.
    pub link: bool,
}

/// Something that happened in a tick.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum LoopEvent {
    ModeChanged {
        from: Mode,
        to: Mode,
    },
    /// The operator armed the landing.
    Armed,
    /// Autonomy ended by abort.
    Abort {
        reason: AbortReason,
    },
    /// A stick was deflected past the override threshold (fraction of full range).
    PilotOverride {
        deflection: f64,
    },
    AuthorityObtained,
    AuthorityReleased,
    /// The vehicle reported that authority was taken away.
    AuthorityLost {
        reason: String,
    },
    LinkLost,
    LinkRestored,
    PadSelected {
        id: String,
    },
    StreamRequested {
        sensor: Sensor,
    },
    LandingStarted,
    LandingConfirmed,
    /// An abort during Commit cancelled the flight controller's landing (it hovers).
    LandingCancelled,
    FaultRaised {
        fault: Fault,
    },
    FaultCleared {
        fault: Fault,
    },
}

/// Why autonomy was ended by an abort.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AbortReason {
    /// The operator asked (`POST /api/abort`, the dashboard's Abort).
    Operator,
    /// The last dashboard connection closed and the service is set to hover on client loss.
    ClientLost,
    /// The service is shutting down.
    Shutdown,
    /// A stick was deflected past the override threshold.
    PilotOverride,
    /// The vehicle took joystick authority away (the pilot's remote controller, a mode change
    /// on the autopilot).
    AuthorityLost,
}

/// A condition that makes the loop hold position, or a vehicle call that failed.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Fault {
    /// The newest telemetry sample is older than the staleness limit (or none arrived).
    TelemetryStale,
    /// The newest frame is older than the staleness limit (or none arrived since arming).
    FramesStale,
    /// The vehicle reported the link lost.
    LinkLost,
    /// A vehicle call failed (the loop holds position for the next tick).
    Vehicle { call: VehicleCall, error: String },
    /// The detector failed on a frame.
    Detector { error: String },
}

impl DetectionRecord {
    pub(crate) fn from_detection(d: &PadDetection, tags: &[TagRecord], now: Duration) -> Self {
        DetectionRecord {
            tags: tags.to_vec(),
            center: d.center_px,
            corners: d.corners_px,
            area_fraction: d.area_fraction,
            age_ms: now.saturating_sub(d.captured_at).as_secs_f64() * 1000.0,
        }
    }
}

impl Angles {
    pub(crate) fn from_detection(d: &PadDetection, phi_g: f64, theta_g: f64) -> Self {
        Angles {
            phi: d.phi_deg,
            theta: d.theta_deg,
            psi: d.psi_deg,
            phi_g,
            theta_g,
            phi_u: d.offset.phi_u_deg,
            theta_v: d.offset.theta_v_deg,
        }
    }
}
