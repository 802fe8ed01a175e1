//! The vehicle interface: the hardware boundary of alight.
//!
//! Everything above this trait (detector, policy, loop, service) is production code that does
//! not know whether the aircraft is real (DJI Payload SDK backend) or simulated. The shape
//! follows what the Payload SDK offers: subscribed telemetry topics, joystick authority and
//! body-frame velocity commands at 20 Hz, the gimbal manager (speed / relative angle / reset),
//! the camera manager (stream source, continuous optical zoom), the live view, landing with
//! confirmation, and callbacks for authority and link events.
//!
//! # Layout
//! - [`Vehicle`]: the trait; one owner (the control loop's thread) calls it.
//! - [`VehicleClock`]: whether the loop drives the vehicle's time (a simulated world) or not.
//! - [`Telemetry`], [`FlightStatus`], [`Sticks`]: what the aircraft reports.
//! - [`Frame`], [`PixelFormat`]: decoded camera frames with capture time and sensor.
//! - [`VehicleEvent`], [`VehicleError`]: asynchronous events and typed errors.
//! - [`LandingTarget`]: a detection's direction, for autopilots that land on it themselves.

use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::{GimbalAngles, Sensor};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Duration;

/// The flight controller's status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightStatus {
    /// On the ground, motors stopped.
    Stopped,
    /// On the ground, motors running.
    OnGround,
    InAir,
}

impl FlightStatus {
    pub fn on_ground(self) -> bool {
        !matches!(self, FlightStatus::InAir)
    }
}

/// Remote-controller stick positions, each normalized to [-1, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sticks {
    pub pitch: f64,
    pub roll: f64,
    pub yaw: f64,
    pub throttle: f64,
}

impl Sticks {
    /// Largest deflection on any axis, [0, 1].
    pub fn max_deflection(&self) -> f64 {
        [self.pitch, self.roll, self.yaw, self.throttle]
            .into_iter()
            .map(f64::abs)
            .fold(0.0, f64::max)
    }
}

/// One telemetry sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// When the sample was taken, on the loop's clock.
    pub time: Duration,
    /// Attitude quaternion `[w, x, y, z]`, body to NED.
    pub attitude_wxyz: [f64; 4],
    /// Gimbal pointing relative to the aircraft.
    pub gimbal: GimbalAngles,
    pub flight_status: FlightStatus,
    /// Velocity in the NED frame, m/s.
    pub velocity_ned_mps: [f64; 3],
    pub sticks: Sticks,
    /// The streaming sensor.
    pub sensor: Sensor,
    /// The zoom sensor's current zoom factor (1 for wide and IR when streaming those).
    pub zoom: f64,
    /// Whether alight currently holds joystick authority.
    pub authority: bool,
}

impl Telemetry {
    /// Heading (yaw) in degrees clockwise from north, from the attitude quaternion.
    pub fn heading_deg(&self) -> f64 {
        let [w, x, y, z] = self.attitude_wxyz;
        (2.0 * (w * z + x * y))
            .atan2(1.0 - 2.0 * (y * y + z * z))
            .to_degrees()
    }
}

/// Pixel layout of a decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PixelFormat {
    /// 8-bit gray, one byte per pixel.
    Gray8,
    /// 8-bit BGR, three bytes per pixel.
    Bgr8,
    /// Planar YUV 4:2:0 (I420): the Y plane (`stride` bytes per row) then U and V planes at
    /// half resolution. The Y plane alone is a gray image.
    I420,
}

/// What a frame's `captured_at`, `gimbal` and `zoom` stand for: the backend says, because only
/// it knows what its video source tells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameStamp {
    /// The capture instant, with the gimbal pointing and zoom factor at it.
    Capture,
    /// The arrival of the frame's last bytes at the payload, with the gimbal and zoom of the
    /// newest telemetry at that arrival. The picture was taken a link latency earlier: the PSDK
    /// live view carries no capture time, so its backend can only stamp arrival. The control
    /// loop estimates the capture instant and looks the gimbal up at it.
    Arrival,
}

/// A decoded camera frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// When the frame was captured, or arrived (see `stamp`), on the loop's clock.
    pub captured_at: Duration,
    /// What `captured_at`, `gimbal` and `zoom` stand for.
    pub stamp: FrameStamp,
    pub sensor: Sensor,
    /// Zoom factor at capture (1 for wide and IR), or at arrival (see `stamp`).
    pub zoom: f64,
    /// Gimbal pointing at capture, or at arrival (see `stamp`).
    pub gimbal: GimbalAngles,
    pub width: u32,
    pub height: u32,
    /// Bytes per row of the first plane.
    pub stride: usize,
    pub format: PixelFormat,
    /// Shared so the video view can keep a frame without copying it.
    pub data: Arc<Vec<u8>>,
}

impl Frame {
    /// The gray (luma) plane: `height` rows of `stride` bytes, the first `width` of each used.
    /// `None` for BGR frames, which need a colour conversion first.
    pub fn gray_plane(&self) -> Option<&[u8]> {
        match self.format {
            PixelFormat::Gray8 | PixelFormat::I420 => {
                self.data.get(..self.stride * self.height as usize)
            }
            PixelFormat::Bgr8 => None,
        }
    }
}

/// Asynchronous events from the aircraft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum VehicleEvent {
    /// Joystick authority was taken away (pilot, remote controller, flight controller).
    AuthorityLost { reason: String },
    /// The link to the aircraft dropped.
    LinkLost,
    /// The link came back.
    LinkRestored,
    /// The flight controller asks to confirm landing (close to the ground). Asked again while
    /// the aircraft keeps waiting, so a refused confirmation is retried.
    LandingConfirmationNeeded,
    /// A command the vehicle accepted and carries out on its own thread (gimbal, zoom, stream
    /// switch) failed there. The state it would have changed stays as it was (a failed stream
    /// switch keeps the old sensor streaming); the vehicle retries where that is safe.
    CommandFailed { call: VehicleCall, error: String },
}

/// A call of the [`Vehicle`] trait, by name: which one failed ([`VehicleEvent::CommandFailed`],
/// the loop's vehicle fault).
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VehicleCall {
    Telemetry,
    ObtainAuthority,
    ReleaseAuthority,
    SendVelocity,
    Gimbal,
    Zoom,
    SetStream,
    StartLanding,
    CancelLanding,
    ConfirmLanding,
    LandingTarget,
}

/// The direction to the pad from one frame, for an autopilot that flies its own precision
/// landing on it (MAVLink's LANDING_TARGET). The loop sends one for each detection it takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LandingTarget {
    /// The frame's capture, on the loop's clock (estimated from the arrival for frames stamped
    /// on arrival).
    pub captured_at: Duration,
    /// Unit vector from the camera to the pad, north-east-down, from the calibrated camera and
    /// the gimbal pointing at capture.
    pub ray_ned: [f64; 3],
}

/// Typed errors at the vehicle boundary.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VehicleError {
    #[error("link to the aircraft lost")]
    LinkLost,
    #[error("joystick authority not held")]
    NoAuthority,
    #[error("the aircraft rejected {what}: {reason}")]
    Rejected { what: &'static str, reason: String },
    #[error("{0} is not supported by this vehicle")]
    Unsupported(&'static str),
    #[error("{0} timed out")]
    Timeout(&'static str),
    #[error("vehicle I/O: {0}")]
    Io(String),
}

/// The aircraft, as alight drives it. One owner, the control loop's thread, calls it; every call
/// returns promptly (no call blocks for more than a control tick). Payload calls that take the
/// aircraft longer (a gimbal rotation, a stream switch) are queued and carried out off the
/// caller's thread, the newest command winning; their failures arrive as
/// [`VehicleEvent::CommandFailed`].
pub trait Vehicle: Send {
    /// The newest telemetry sample.
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError>;
    /// The newest decoded frame not returned before, if any. Older frames are dropped, never
    /// queued.
    fn latest_frame(&mut self) -> Option<Frame>;
    /// The next pending event, if any.
    fn poll_event(&mut self) -> Option<VehicleEvent>;

    /// Obtain joystick authority (velocity mode, body frame, yaw rate, stable mode).
    fn obtain_authority(&mut self) -> Result<(), VehicleError>;
    /// Release joystick authority; the aircraft hovers.
    fn release_authority(&mut self) -> Result<(), VehicleError>;
    /// Body-frame velocity command; needs authority. Sent every control tick.
    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError>;

    /// Gimbal command (speed, relative angle, reset to nadir; `Hold` stops a speed rotation).
    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError>;
    /// Switch the live stream's source sensor.
    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError>;
    /// Continuous optical zoom of the zoom sensor.
    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError>;

    /// Ask the flight controller to land.
    fn start_landing(&mut self) -> Result<(), VehicleError>;
    /// Confirm landing when the flight controller asks.
    fn confirm_landing(&mut self) -> Result<(), VehicleError>;
    /// Cancel a landing the flight controller is flying; the aircraft stops descending and
    /// hovers.
    fn cancel_landing(&mut self) -> Result<(), VehicleError>;

    /// The newest detection's direction, while autonomy runs. Vehicles whose flight controller
    /// has no use for it (DJI, the simulator) ignore it.
    fn landing_target(&mut self, _target: &LandingTarget) -> Result<(), VehicleError> {
        Ok(())
    }
}

/// Whose clock a vehicle's time runs on. A simulated world's advances when the loop that flies
/// it says so (lock-step: each tick lets one period pass); a real aircraft keeps its own time,
/// its telemetry and frames stamped by the clock it was connected with, and has nothing to do.
pub trait VehicleClock {
    /// Let `dt` of the vehicle's time pass.
    fn advance(&mut self, dt: Duration);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_from_quaternion() {
        let half = 45f64.to_radians() / 2.0;
        let t = Telemetry {
            time: Duration::ZERO,
            attitude_wxyz: [half.cos(), 0.0, 0.0, half.sin()],
            gimbal: GimbalAngles::DOWN,
            flight_status: FlightStatus::InAir,
            velocity_ned_mps: [0.0; 3],
            sticks: Sticks::default(),
            sensor: Sensor::Zoom,
            zoom: 2.0,
            authority: false,
        };
        assert!((t.heading_deg() - 45.0).abs() < 1e-9);
    }

    #[test]
    fn stick_deflection_is_the_largest_axis() {
        let s = Sticks {
            pitch: 0.05,
            roll: -0.2,
            yaw: 0.0,
            throttle: 0.1,
        };
        assert_eq!(s.max_deflection(), 0.2);
        assert!(FlightStatus::Stopped.on_ground() && !FlightStatus::InAir.on_ground());
    }
}
