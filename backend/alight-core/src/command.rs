//! What the policy asks for each control tick.

use crate::camera::Sensor;
use crate::mode::Mode;
use serde::{Deserialize, Serialize};

/// Body-frame velocity command (DJI joystick mode): forward, right, up in m/s and yaw rate in
/// deg/s, clockwise positive.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Velocity {
    pub forward_mps: f64,
    pub right_mps: f64,
    pub up_mps: f64,
    pub yaw_rate_dps: f64,
}

impl Velocity {
    pub const ZERO: Velocity = Velocity {
        forward_mps: 0.0,
        right_mps: 0.0,
        up_mps: 0.0,
        yaw_rate_dps: 0.0,
    };
}

/// Gimbal command. Pan positive clockwise, tilt positive toward the horizon.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum GimbalCommand {
    /// Keep the current angles.
    Hold,
    /// Rotate at a rate (speed mode), deg/s.
    Speed { pan_dps: f64, tilt_dps: f64 },
    /// Rotate by an angle from the current pointing (relative angle mode), degrees.
    RelativeAngle { pan_deg: f64, tilt_deg: f64 },
    /// Point straight down with the yaw centred (DJI "reset" to nadir).
    Down,
}

/// Optical zoom action for the zoom sensor.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoomAction {
    /// Leave the zoom as it is; send nothing.
    None,
    /// Zoom in continuously.
    In,
    /// Zoom out continuously.
    Out,
    /// Stop a continuous zoom.
    Stop,
}

/// A request to switch the streaming sensor.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamSwitch {
    pub to: Sensor,
}

/// The policy's output for one tick.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// The mode after this tick's transition.
    pub mode: Mode,
    /// Clamped velocity.
    pub velocity: Velocity,
    pub gimbal: GimbalCommand,
    pub zoom: ZoomAction,
    pub stream: Option<StreamSwitch>,
    /// Ask the flight controller to land (sent on entering Commit).
    pub land: bool,
    /// Whether the policy wants joystick authority held (active modes).
    pub authority: bool,
}

impl Command {
    /// Zero velocity, gimbal and zoom held: what every safe path ends in.
    pub fn hover(mode: Mode) -> Command {
        Command {
            mode,
            velocity: Velocity::ZERO,
            gimbal: GimbalCommand::Hold,
            zoom: ZoomAction::Stop,
            stream: None,
            land: false,
            authority: mode.is_active(),
        }
    }
}
