//! What the policy sees each control tick.

use crate::angle::wrap_deg;
use crate::camera::Sensor;
use crate::geometry::{
    direction_of_ray, offset_of_ray, ray_level_frame, turn_ray, GimbalAngles, OffsetAngles,
};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// The selected pad as seen in one frame, with every angle the policy needs already computed
/// (with the gimbal angles and zoom at the frame's capture time).
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PadDetection {
    /// When the frame was captured, on the loop's clock.
    #[cfg_attr(feature = "schema", schema(value_type = crate::schema::Duration))]
    pub captured_at: Duration,
    pub sensor: Sensor,
    /// Zoom factor at capture (1 for wide and IR).
    pub zoom: f64,
    /// Pad centre in pixels (OpenCV convention: pixel centres at integers).
    pub center_px: [f64; 2],
    /// Pad corners in pixels, in the layout's order (top-left, top-right, bottom-right,
    /// bottom-left as drawn).
    pub corners_px: [[f64; 2]; 4],
    /// `S_p`: the whole pad's area as a fraction of the frame's area.
    pub area_fraction: f64,
    /// `psi`: pad heading minus drone heading, degrees, clockwise positive (meaningful with the
    /// gimbal down and centred).
    pub psi_deg: f64,
    /// Offset of the pad centre from the optical axis.
    pub offset: OffsetAngles,
    /// Direction to the pad: pan, degrees clockwise from the heading.
    pub phi_deg: f64,
    /// Direction to the pad: degrees from straight down.
    pub theta_deg: f64,
    /// When `offset`, `phi` and `theta` are the pad estimator's estimate for now: its
    /// uncertainty, degrees (1 sigma). `None`: the frame's own direction (carried through
    /// rotations only).
    #[serde(default)]
    pub estimate_sigma_deg: Option<f64>,
    /// The pad estimator's ground position of the pad, once it has learnt the height.
    #[serde(default)]
    pub ground: Option<GroundOffset>,
    /// The pad estimator's height above the pad, m, once it has learnt it from the aircraft's
    /// motion (never measured).
    #[serde(default)]
    pub height_m: Option<f64>,
    /// The pad estimator's velocity of the pad over the ground, once it has learnt the height.
    #[serde(default)]
    pub pad_velocity: Option<GroundVelocity>,
}

/// The pad's own velocity over the ground, m/s, along the heading of now (see
/// `estimate::PadVelocity`).
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundVelocity {
    pub forward_mps: f64,
    pub right_mps: f64,
    /// Its uncertainty, m/s (1 sigma).
    pub sigma_mps: f64,
    /// The estimator is sure the pad moves (`estimate::PadVelocity::moving`).
    pub moving: bool,
    /// How fast the aircraft moves relative to the pad, m/s: the telemetry's velocity less the
    /// pad's.
    pub relative_speed_mps: f64,
}

/// Where the pad is on the ground relative to the point below the aircraft, m, along the
/// heading of now: what the pad estimator makes of the aircraft's motion since it last saw the
/// pad (see `estimate::GroundPosition`).
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GroundOffset {
    pub forward_m: f64,
    pub right_m: f64,
    /// Its uncertainty, m (1 sigma).
    pub sigma_m: f64,
}

impl PadDetection {
    /// The detection as the aircraft would see it now: seen with the gimbal at `gimbal_then`,
    /// carried through the aircraft's turn since (`heading_change_deg`, clockwise) and re-read
    /// with the gimbal at `gimbal_now`. `offset`, `phi` and `theta` then describe the pad's
    /// direction relative to the camera and heading of now, and `psi` the pad's heading relative
    /// to the heading of now; pixels, area and capture time stay those of the frame.
    ///
    /// Only rotations are carried: the aircraft's own translation since capture moves the
    /// direction by an amount that needs the range, which alight does not know. When the pad
    /// would be behind the camera now, the offset stays the one at capture.
    pub fn carried(
        &self,
        gimbal_then: GimbalAngles,
        heading_change_deg: f64,
        gimbal_now: GimbalAngles,
    ) -> PadDetection {
        let ray = turn_ray(
            &ray_level_frame(gimbal_then, self.offset),
            heading_change_deg,
        );
        let (phi_deg, theta_deg) = direction_of_ray(&ray);
        PadDetection {
            offset: offset_of_ray(gimbal_now, &ray).unwrap_or(self.offset),
            phi_deg,
            theta_deg,
            psi_deg: wrap_deg(self.psi_deg - heading_change_deg),
            ..self.clone()
        }
    }
}

/// Everything the policy reads in one tick. Built by the loop from the vehicle's telemetry, the
/// detector's output and the operator's requests.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Observation {
    /// The latest detection of the selected pad (however old), or none.
    pub detection: Option<PadDetection>,
    /// The capture time of the newest frame the detector has examined for the selected pad,
    /// whether it found the pad or not. The pad is lost when frames captured this long after
    /// the detection did not show it; none: every frame up to now counts as examined.
    #[cfg_attr(feature = "schema", schema(value_type = Option<crate::schema::Duration>))]
    pub examined_until: Option<Duration>,
    /// Current gimbal angles.
    pub gimbal: GimbalAngles,
    /// Current zoom factor of the streaming sensor (1 for wide and IR).
    pub zoom: f64,
    /// The streaming sensor.
    pub sensor: Option<Sensor>,
    /// The flight controller reports the aircraft on the ground.
    pub on_ground: bool,
    /// The operator asked to start a landing.
    pub arm_requested: bool,
    /// The operator (or a safety monitor) asked to abort.
    pub abort_requested: bool,
    /// Telemetry or frames are stale or a fault is active: hold position, command no motion.
    pub inputs_stale: bool,
}
