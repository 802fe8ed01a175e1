//! Unit and convention conversions at the PSDK boundary, pure functions.
//!
//! alight's conventions (SPEC §3, alight-core): body frame forward/right/up in m/s, yaw rate in
//! deg/s clockwise; gimbal pan positive clockwise, tilt positive toward the horizon, pointing as
//! `phi_g` / `theta_g` with `theta_g = 90 + pitch_DJI`. DJI's: joystick x/y/z in the body FRU
//! frame with yaw rate in deg/s (clockwise seen from above, as DJI yaw grows clockwise in NED);
//! gimbal pitch -90 straight down, 0 level, yaw clockwise; RC sticks in [-10000, 10000];
//! velocity topic in NEU.

use crate::config::ZoomSpeed;
use crate::sys::*;
use alight_core::angle::wrap_deg;
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::{GimbalAngles, Sensor};
use alight_vehicle::{FlightStatus, Sticks};

/// Velocity mode, vertical velocity, yaw rate, body frame (FRU), stable mode on.
pub const JOYSTICK_MODE: T_DjiFlightControllerJoystickMode = T_DjiFlightControllerJoystickMode {
    horizontalControlMode: DJI_FLIGHT_CONTROLLER_HORIZONTAL_VELOCITY_CONTROL_MODE,
    verticalControlMode: DJI_FLIGHT_CONTROLLER_VERTICAL_VELOCITY_CONTROL_MODE,
    yawControlMode: DJI_FLIGHT_CONTROLLER_YAW_ANGLE_RATE_CONTROL_MODE,
    horizontalCoordinate: DJI_FLIGHT_CONTROLLER_HORIZONTAL_BODY_COORDINATE,
    stableControlMode: DJI_FLIGHT_CONTROLLER_STABLE_CONTROL_MODE_ENABLE,
};

/// The joystick command for a body-frame velocity; `None` if any component is not finite
/// (the caller then sends zero: hover).
pub fn joystick_command(v: Velocity) -> Option<T_DjiFlightControllerJoystickCommand> {
    let parts = [v.forward_mps, v.right_mps, v.up_mps, v.yaw_rate_dps];
    parts
        .iter()
        .all(|x| x.is_finite())
        .then_some(T_DjiFlightControllerJoystickCommand {
            x: v.forward_mps as f32,
            y: v.right_mps as f32,
            z: v.up_mps as f32,
            yaw: v.yaw_rate_dps as f32,
        })
}

/// What a gimbal command becomes in the gimbal manager.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GimbalCall {
    Rotate(T_DjiGimbalManagerRotation),
    Reset(E_DjiGimbalResetMode),
}

/// The gimbal-manager call for a command. `speed_s` is how long a speed command lasts,
/// `relative_s` the execution time of a relative move. `None` for a non-finite command.
pub fn gimbal_call(command: GimbalCommand, speed_s: f64, relative_s: f64) -> Option<GimbalCall> {
    let speed = |pan_dps: f64, tilt_dps: f64| {
        (pan_dps.is_finite() && tilt_dps.is_finite()).then_some(GimbalCall::Rotate(
            T_DjiGimbalManagerRotation {
                rotationMode: DJI_GIMBAL_ROTATION_MODE_SPEED,
                // Tilt toward the horizon raises DJI pitch (-90 down -> 0 level).
                pitch: tilt_dps as f32,
                roll: 0.0,
                // Pan clockwise is DJI yaw positive.
                yaw: pan_dps as f32,
                time: speed_s,
            },
        ))
    };
    match command {
        // Zero speed stops a running speed rotation and keeps the angles.
        GimbalCommand::Hold => speed(0.0, 0.0),
        GimbalCommand::Speed { pan_dps, tilt_dps } => speed(pan_dps, tilt_dps),
        GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => (pan_deg.is_finite()
            && tilt_deg.is_finite())
        .then_some(GimbalCall::Rotate(T_DjiGimbalManagerRotation {
            rotationMode: DJI_GIMBAL_ROTATION_MODE_RELATIVE_ANGLE,
            pitch: tilt_deg as f32,
            roll: 0.0,
            yaw: pan_deg as f32,
            time: relative_s,
        })),
        // Yaw centred on the aircraft heading, pitch to -90: nadir.
        GimbalCommand::Down => Some(GimbalCall::Reset(
            DJI_GIMBAL_RESET_MODE_PITCH_DOWNWARD_UPWARD_AND_YAW,
        )),
    }
}

/// Stick readings normalized to [-1, 1] (the RC topic's range is [-10000, 10000]).
pub fn sticks(rc: T_DjiFcSubscriptionRC) -> Sticks {
    let n = |raw: i16| (f64::from(raw) / 10_000.0).clamp(-1.0, 1.0);
    Sticks {
        pitch: n(rc.pitch),
        roll: n(rc.roll),
        yaw: n(rc.yaw),
        throttle: n(rc.throttle),
    }
}

/// Gimbal pointing relative to the aircraft from the gimbal-angles topic (pitch, roll, yaw in
/// degrees, yaw in the gimbal's NED frame) and the aircraft heading (deg clockwise from north).
pub fn gimbal_angles(angles: T_DjiFcSubscriptionGimbalAngles, heading_deg: f64) -> GimbalAngles {
    let T_DjiVector3f {
        x: pitch, z: yaw, ..
    } = angles;
    GimbalAngles::from_dji(f64::from(pitch), wrap_deg(f64::from(yaw) - heading_deg))
}

/// Flight status from the topic's byte; an unknown value counts as in the air (never report
/// on-ground without the flight controller saying so).
pub fn flight_status(raw: u8) -> FlightStatus {
    match raw {
        DJI_FC_SUBSCRIPTION_FLIGHT_STATUS_STOPED => FlightStatus::Stopped,
        DJI_FC_SUBSCRIPTION_FLIGHT_STATUS_ON_GROUND => FlightStatus::OnGround,
        _ => FlightStatus::InAir,
    }
}

/// NED velocity from the topic's NEU vector.
pub fn velocity_ned(v: T_DjiFcSubscriptionVelocity) -> [f64; 3] {
    let T_DjiVector3f { x, y, z } = v.data;
    [f64::from(x), f64::from(y), -f64::from(z)]
}

/// `[w, x, y, z]` from the quaternion topic.
pub fn attitude_wxyz(q: T_DjiFcSubscriptionQuaternion) -> [f64; 4] {
    let T_DjiFcSubscriptionQuaternion { q0, q1, q2, q3 } = q;
    [f64::from(q0), f64::from(q1), f64::from(q2), f64::from(q3)]
}

/// Camera-manager stream source of a sensor.
pub fn stream_source(sensor: Sensor) -> E_DjiCameraManagerStreamSource {
    match sensor {
        Sensor::Wide => DJI_CAMERA_MANAGER_SOURCE_WIDE_CAM,
        Sensor::Zoom => DJI_CAMERA_MANAGER_SOURCE_ZOOM_CAM,
        Sensor::Ir => DJI_CAMERA_MANAGER_SOURCE_IR_CAM,
    }
}

/// Live-view source of a sensor (H20T numbering).
pub fn liveview_source(sensor: Sensor) -> E_DjiLiveViewCameraSource {
    match sensor {
        Sensor::Wide => DJI_LIVEVIEW_CAMERA_SOURCE_H20T_WIDE,
        Sensor::Zoom => DJI_LIVEVIEW_CAMERA_SOURCE_H20T_ZOOM,
        Sensor::Ir => DJI_LIVEVIEW_CAMERA_SOURCE_H20T_IR,
    }
}

pub fn zoom_speed(speed: ZoomSpeed) -> E_DjiCameraZoomSpeed {
    match speed {
        ZoomSpeed::Slowest => DJI_CAMERA_ZOOM_SPEED_SLOWEST,
        ZoomSpeed::Slow => DJI_CAMERA_ZOOM_SPEED_SLOW,
        ZoomSpeed::ModeratelySlow => DJI_CAMERA_ZOOM_SPEED_MODERATELY_SLOW,
        ZoomSpeed::Normal => DJI_CAMERA_ZOOM_SPEED_NORMAL,
        ZoomSpeed::ModeratelyFast => DJI_CAMERA_ZOOM_SPEED_MODERATELY_FAST,
        ZoomSpeed::Fast => DJI_CAMERA_ZOOM_SPEED_FAST,
        ZoomSpeed::Fastest => DJI_CAMERA_ZOOM_SPEED_FASTEST,
    }
}

/// What a zoom action becomes in the camera manager.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZoomCall {
    Start(E_DjiCameraZoomDirection),
    Stop,
}

pub fn zoom_call(action: ZoomAction) -> Option<ZoomCall> {
    match action {
        ZoomAction::None => None,
        ZoomAction::In => Some(ZoomCall::Start(DJI_CAMERA_ZOOM_DIRECTION_IN)),
        ZoomAction::Out => Some(ZoomCall::Start(DJI_CAMERA_ZOOM_DIRECTION_OUT)),
        ZoomAction::Stop => Some(ZoomCall::Stop),
    }
}

/// Whether an authority event means alight no longer holds joystick authority, and why.
pub fn authority_lost_reason(
    info: T_DjiFlightControllerJoystickCtrlAuthorityEventInfo,
) -> Option<String> {
    if info.curJoystickCtrlAuthority == DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_OSDK {
        return None;
    }
    let holder = match info.curJoystickCtrlAuthority {
        DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_RC => "the remote controller",
        DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_MSDK => "a mobile SDK app",
        DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_INTERNAL => "an internal module",
        _ => "another controller",
    };
    let why = match info.joystickCtrlAuthoritySwitchEvent {
        DJI_FLIGHT_CONTROLLER_MSDK_GET_JOYSTICK_CTRL_AUTH_EVENT => "a mobile SDK app took control",
        DJI_FLIGHT_CONTROLLER_INTERNAL_GET_JOYSTICK_CTRL_AUTH_EVENT => {
            "an internal module took control"
        }
        DJI_FLIGHT_CONTROLLER_RC_LOST_GET_JOYSTICK_CTRL_AUTH_EVENT => {
            "remote controller signal lost"
        }
        DJI_FLIGHT_CONTROLLER_RC_NOT_P_MODE_RESET_JOYSTICK_CTRL_AUTH_EVENT => {
            "flight mode switch not in P"
        }
        DJI_FLIGHT_CONTROLLER_RC_SWITCH_MODE_GET_JOYSTICK_CTRL_AUTH_EVENT => {
            "pilot switched flight mode"
        }
        DJI_FLIGHT_CONTROLLER_RC_PAUSE_GET_JOYSTICK_CTRL_AUTH_EVENT => "pilot pressed pause",
        DJI_FLIGHT_CONTROLLER_RC_REQUEST_GO_HOME_GET_JOYSTICK_CTRL_AUTH_EVENT => {
            "pilot requested return to home"
        }
        DJI_FLIGHT_CONTROLLER_LOW_BATTERY_GO_HOME_RESET_JOYSTICK_CTRL_AUTH_EVENT => {
            "low battery return to home"
        }
        DJI_FLIGHT_CONTROLLER_LOW_BATTERY_LANDING_RESET_JOYSTICK_CTRL_AUTH_EVENT => {
            "low battery landing"
        }
        DJI_FLIGHT_CONTROLLER_OSDK_LOST_GET_JOYSTICK_CTRL_AUTH_EVENT => "payload link lost",
        DJI_FLIGHT_CONTROLLER_NERA_FLIGHT_BOUNDARY_RESET_JOYSTICK_CTRL_AUTH_EVENT => {
            "near a flight boundary"
        }
        _ => "unknown reason",
    };
    Some(format!("{why}; authority now with {holder}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_maps_to_body_fru_with_clockwise_yaw_rate() {
        let c = joystick_command(Velocity {
            forward_mps: 2.0,
            right_mps: -1.0,
            up_mps: -0.5,
            yaw_rate_dps: 10.0,
        })
        .expect("finite");
        let (x, y, z, yaw) = (c.x, c.y, c.z, c.yaw);
        assert_eq!((x, y, z, yaw), (2.0, -1.0, -0.5, 10.0));
        assert!(joystick_command(Velocity {
            up_mps: f64::NAN,
            ..Velocity::ZERO
        })
        .is_none());
        assert_eq!(JOYSTICK_MODE.horizontalCoordinate, 1, "body frame");
        assert_eq!(JOYSTICK_MODE.horizontalControlMode, 1, "velocity");
        assert_eq!(JOYSTICK_MODE.yawControlMode, 1, "yaw rate");
        assert_eq!(JOYSTICK_MODE.stableControlMode, 1, "stable mode on");
    }

    #[test]
    fn gimbal_tilt_toward_horizon_is_dji_pitch_up_and_pan_is_yaw() {
        let Some(GimbalCall::Rotate(r)) = gimbal_call(
            GimbalCommand::Speed {
                pan_dps: 5.0,
                tilt_dps: -10.0,
            },
            0.5,
            0.5,
        ) else {
            panic!("speed command rotates");
        };
        assert_eq!(r.rotationMode, DJI_GIMBAL_ROTATION_MODE_SPEED);
        assert_eq!((r.pitch, r.yaw, r.roll, r.time), (-10.0, 5.0, 0.0, 0.5));
        let Some(GimbalCall::Rotate(r)) = gimbal_call(
            GimbalCommand::RelativeAngle {
                pan_deg: -3.0,
                tilt_deg: 2.5,
            },
            0.5,
            0.8,
        ) else {
            panic!("relative angle rotates");
        };
        assert_eq!(r.rotationMode, DJI_GIMBAL_ROTATION_MODE_RELATIVE_ANGLE);
        assert_eq!((r.pitch, r.yaw, r.time), (2.5, -3.0, 0.8));
        assert_eq!(
            gimbal_call(GimbalCommand::Down, 0.5, 0.5),
            Some(GimbalCall::Reset(
                DJI_GIMBAL_RESET_MODE_PITCH_DOWNWARD_UPWARD_AND_YAW
            ))
        );
        let Some(GimbalCall::Rotate(hold)) = gimbal_call(GimbalCommand::Hold, 0.5, 0.5) else {
            panic!("hold is a zero-speed rotation");
        };
        assert_eq!((hold.pitch, hold.yaw), (0.0, 0.0));
        assert!(gimbal_call(
            GimbalCommand::Speed {
                pan_dps: f64::INFINITY,
                tilt_dps: 0.0
            },
            0.5,
            0.5
        )
        .is_none());
    }

    #[test]
    fn dji_pitch_minus_90_is_straight_down() {
        let down = gimbal_angles(
            T_DjiVector3f {
                x: -90.0,
                y: 0.0,
                z: 30.0,
            },
            30.0,
        );
        assert!(down.theta_g_deg.abs() < 1e-9);
        assert!(
            down.phi_g_deg.abs() < 1e-9,
            "yaw is relative to the heading"
        );
        let level_right = gimbal_angles(
            T_DjiVector3f {
                x: 0.0,
                y: 0.0,
                z: -170.0,
            },
            150.0,
        );
        assert!((level_right.theta_g_deg - 90.0).abs() < 1e-9);
        assert!(
            (level_right.phi_g_deg - 40.0).abs() < 1e-4,
            "{level_right:?}"
        );
        assert!((down.dji_pitch_deg() + 90.0).abs() < 1e-9);
    }

    #[test]
    fn sticks_are_normalized_from_the_raw_range() {
        let s = sticks(T_DjiFcSubscriptionRC {
            roll: 10_000,
            pitch: -5_000,
            yaw: 1_000,
            throttle: -32_768,
            mode: 0,
            gear: 0,
        });
        assert_eq!((s.roll, s.pitch, s.yaw, s.throttle), (1.0, -0.5, 0.1, -1.0));
        assert_eq!(s.max_deflection(), 1.0);
    }

    #[test]
    fn telemetry_topics_convert_to_alight_frames() {
        assert_eq!(flight_status(0), FlightStatus::Stopped);
        assert_eq!(flight_status(1), FlightStatus::OnGround);
        assert_eq!(flight_status(2), FlightStatus::InAir);
        assert_eq!(
            flight_status(99),
            FlightStatus::InAir,
            "unknown is never on-ground"
        );
        let v = velocity_ned(T_DjiFcSubscriptionVelocity {
            data: T_DjiVector3f {
                x: 1.0,
                y: 2.0,
                z: 0.5,
            },
            health_and_reserve: 1,
        });
        assert_eq!(v, [1.0, 2.0, -0.5], "NEU up becomes NED down");
        let q = attitude_wxyz(T_DjiFcSubscriptionQuaternion {
            q0: 1.0,
            q1: 0.0,
            q2: 0.0,
            q3: 0.0,
        });
        assert_eq!(q, [1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn authority_events_report_loss_only_when_it_left_the_payload() {
        let ours = T_DjiFlightControllerJoystickCtrlAuthorityEventInfo {
            curJoystickCtrlAuthority: DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_OSDK,
            joystickCtrlAuthoritySwitchEvent:
                DJI_FLIGHT_CONTROLLER_OSDK_GET_JOYSTICK_CTRL_AUTH_EVENT,
        };
        assert_eq!(authority_lost_reason(ours), None);
        let pilot = T_DjiFlightControllerJoystickCtrlAuthorityEventInfo {
            curJoystickCtrlAuthority: DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_RC,
            joystickCtrlAuthoritySwitchEvent:
                DJI_FLIGHT_CONTROLLER_RC_SWITCH_MODE_GET_JOYSTICK_CTRL_AUTH_EVENT,
        };
        let r = authority_lost_reason(pilot).expect("lost");
        assert!(
            r.contains("switched flight mode") && r.contains("remote controller"),
            "{r}"
        );
    }

    #[test]
    fn sensors_map_to_h20t_sources_and_zoom_to_directions() {
        assert_eq!(stream_source(Sensor::Wide), 1);
        assert_eq!(stream_source(Sensor::Zoom), 2);
        assert_eq!(stream_source(Sensor::Ir), 3);
        assert_eq!(liveview_source(Sensor::Ir), 3);
        assert_eq!(zoom_call(ZoomAction::None), None);
        assert_eq!(zoom_call(ZoomAction::In), Some(ZoomCall::Start(1)));
        assert_eq!(zoom_call(ZoomAction::Out), Some(ZoomCall::Start(0)));
        assert_eq!(zoom_call(ZoomAction::Stop), Some(ZoomCall::Stop));
        assert_eq!(zoom_speed(ZoomSpeed::Normal), 75);
    }
}
