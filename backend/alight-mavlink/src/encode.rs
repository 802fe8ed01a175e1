//! Every message alight sends, built from alight's commands (pure). Units and signs at the
//! boundary:
//! - velocity: alight's forward / right / up (m/s) and clockwise yaw rate (deg/s) become
//!   MAV_FRAME_BODY_OFFSET_NED's x (forward), y (right), z (down) and yaw rate (rad/s,
//!   clockwise seen from above is positive in NED): both autopilots rotate these by the
//!   heading only, the same level body frame as DJI's joystick mode;
//! - gimbal: alight's tilt (toward the horizon) is MAVLink's pitch up, its pan (clockwise) is
//!   yaw right in the vehicle frame; angles in radians for GIMBAL_MANAGER_SET_PITCHYAW,
//!   degrees for MAV_CMD_DO_MOUNT_CONTROL.

use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::GimbalAngles;
use mavlink::common::*;
use std::time::Duration;

/// Who alight talks to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Targets {
    pub system: u8,
    pub autopilot: u8,
    pub gimbal: u8,
    pub gimbal_device: u8,
    pub camera: u8,
}

/// Use velocity and yaw rate; ignore position, acceleration and yaw.
pub const VELOCITY_TYPE_MASK: PositionTargetTypemask = PositionTargetTypemask::from_bits_truncate(
    PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE.bits()
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE.bits(),
);

/// alight's own heartbeat: an onboard controller, no autopilot.
pub fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// The velocity setpoint; `since_boot` is alight's clock.
pub fn velocity(t: Targets, v: Velocity, since_boot: Duration) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: since_boot.as_millis() as u32,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        vx: v.forward_mps as f32,
        vy: v.right_mps as f32,
        vz: -v.up_mps as f32,
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: 0.0,
        yaw_rate: v.yaw_rate_dps.to_radians() as f32,
        type_mask: VELOCITY_TYPE_MASK,
        target_system: t.system,
        target_component: t.autopilot,
        coordinate_frame: MavFrame::MAV_FRAME_BODY_OFFSET_NED,
    })
}

/// A COMMAND_LONG.
pub fn command(system: u8, component: u8, command: MavCmd, params: [f32; 7]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
        command,
        target_system: system,
        target_component: component,
        confirmation: 0,
    })
}

/// MAV_CMD_DO_SET_MODE with a custom mode (param2, param3 from [`crate::modes`]).
pub fn set_mode(t: Targets, (main, sub): (f32, f32)) -> MavMessage {
    let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
    command(
        t.system,
        t.autopilot,
        MavCmd::MAV_CMD_DO_SET_MODE,
        [custom, main, sub, 0.0, 0.0, 0.0, 0.0],
    )
}

/// MAV_CMD_NAV_LAND here (latitude, longitude NaN: where the aircraft is).
pub fn land(t: Targets) -> MavMessage {
    command(
        t.system,
        t.autopilot,
        MavCmd::MAV_CMD_NAV_LAND,
        [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
    )
}

/// MAV_CMD_SET_MESSAGE_INTERVAL: `id` every `interval`.
pub fn message_interval(t: Targets, id: u32, interval: Duration) -> MavMessage {
    command(
        t.system,
        t.autopilot,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [
            id as f32,
            interval.as_micros() as f32,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
    )
}

/// Gimbal protocol v2: angles (NaN: not set) and rates (NaN: not set), radians.
pub fn pitchyaw(t: Targets, pitch: f32, yaw: f32, pitch_rate: f32, yaw_rate: f32) -> MavMessage {
    MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(GIMBAL_MANAGER_SET_PITCHYAW_DATA {
        flags: GimbalManagerFlags::GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME,
        pitch,
        yaw,
        pitch_rate,
        yaw_rate,
        target_system: t.system,
        target_component: t.gimbal,
        gimbal_device_id: t.gimbal_device,
    })
}

/// The v2 message for `command`, given where the gimbal points now.
pub fn gimbal_v2(t: Targets, command: GimbalCommand, now: GimbalAngles) -> MavMessage {
    let nan = f32::NAN;
    match command {
        GimbalCommand::Hold => pitchyaw(t, nan, nan, 0.0, 0.0),
        GimbalCommand::Speed { pan_dps, tilt_dps } => pitchyaw(
            t,
            nan,
            nan,
            tilt_dps.to_radians() as f32,
            pan_dps.to_radians() as f32,
        ),
        GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
            let (pitch, yaw) = mount_angles(now, pan_deg, tilt_deg);
            pitchyaw(
                t,
                pitch.to_radians() as f32,
                yaw.to_radians() as f32,
                nan,
                nan,
            )
        }
        GimbalCommand::Down => pitchyaw(t, (-90f32).to_radians(), 0.0, nan, nan),
    }
}

/// MAVLink pitch (0 horizon, -90 down) and vehicle-frame yaw, degrees, after turning `now` by
/// `pan_deg` and `tilt_deg`.
fn mount_angles(now: GimbalAngles, pan_deg: f64, tilt_deg: f64) -> (f64, f64) {
    let pitch = (now.dji_pitch_deg() + tilt_deg).clamp(-120.0, 45.0);
    let yaw = alight_core::angle::wrap_deg(now.phi_g_deg + pan_deg);
    (pitch, yaw)
}

/// MAV_CMD_DO_MOUNT_CONTROL for `command`: angles only, so a speed becomes the angle `lead`
/// ahead; `Hold` keeps the angles the gimbal reports.
pub fn gimbal_mount(
    t: Targets,
    command: GimbalCommand,
    now: GimbalAngles,
    lead: Duration,
) -> MavMessage {
    let (pitch, yaw) = match command {
        GimbalCommand::Hold => mount_angles(now, 0.0, 0.0),
        GimbalCommand::Speed { pan_dps, tilt_dps } => {
            let s = lead.as_secs_f64();
            mount_angles(now, pan_dps * s, tilt_dps * s)
        }
        GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => mount_angles(now, pan_deg, tilt_deg),
        GimbalCommand::Down => (-90.0, 0.0),
    };
    command_mount(t, pitch as f32, yaw as f32)
}

fn command_mount(t: Targets, pitch_deg: f32, yaw_deg: f32) -> MavMessage {
    let targeting = MavMountMode::MAV_MOUNT_MODE_MAVLINK_TARGETING as u32 as f32;
    command(
        t.system,
        t.gimbal,
        MavCmd::MAV_CMD_DO_MOUNT_CONTROL,
        [pitch_deg, 0.0, yaw_deg, 0.0, 0.0, 0.0, targeting],
    )
}

/// LANDING_TARGET for a ray in the body frame (forward, right, down; any length), or `None`
/// when the pad is not below the aircraft's body plane. Angles as ArduPilot's companion
/// precision landing reads them: its line of sight is `(-tan(angle_y), tan(angle_x), 1)`.
pub fn landing_target(ray_frd: [f64; 3], captured_at: Duration) -> Option<MavMessage> {
    let [x, y, z] = ray_frd;
    if z.is_nan() || z <= 1e-6 {
        return None;
    }
    Some(MavMessage::LANDING_TARGET(LANDING_TARGET_DATA {
        time_usec: captured_at.as_micros() as u64,
        angle_x: y.atan2(z) as f32,
        angle_y: (-x).atan2(z) as f32,
        distance: 0.0,
        size_x: 0.0,
        size_y: 0.0,
        target_num: 0,
        frame: MavFrame::MAV_FRAME_BODY_FRD,
        x: 0.0,
        y: 0.0,
        z: 0.0,
        q: [1.0, 0.0, 0.0, 0.0],
        mavtype: LandingTargetType::LANDING_TARGET_TYPE_VISION_FIDUCIAL,
        position_valid: 0,
    }))
}

/// MAV_CMD_SET_CAMERA_ZOOM, continuous: in (1), out (-1), stop (0). `None` sends nothing.
pub fn zoom(t: Targets, action: ZoomAction) -> Option<MavMessage> {
    let step = match action {
        ZoomAction::None => return None,
        ZoomAction::In => 1.0,
        ZoomAction::Out => -1.0,
        ZoomAction::Stop => 0.0,
    };
    let continuous = CameraZoomType::ZOOM_TYPE_CONTINUOUS as u32 as f32;
    Some(command(
        t.system,
        t.camera,
        MavCmd::MAV_CMD_SET_CAMERA_ZOOM,
        [continuous, step, 0.0, 0.0, 0.0, 0.0, 0.0],
    ))
}

/// MAV_CMD_VIDEO_START_STREAMING (`start`) or MAV_CMD_VIDEO_STOP_STREAMING for the camera's
/// stream `stream_id`.
pub fn video_streaming(t: Targets, stream_id: u8, start: bool) -> MavMessage {
    let cmd = if start {
        MavCmd::MAV_CMD_VIDEO_START_STREAMING
    } else {
        MavCmd::MAV_CMD_VIDEO_STOP_STREAMING
    };
    command(
        t.system,
        t.camera,
        cmd,
        [f32::from(stream_id), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Targets = Targets {
        system: 1,
        autopilot: 1,
        gimbal: 1,
        gimbal_device: 0,
        camera: 100,
    };

    #[test]
    fn velocity_is_forward_right_down_and_clockwise_yaw() {
        let v = Velocity {
            forward_mps: 2.0,
            right_mps: -1.0,
            up_mps: 0.5,
            yaw_rate_dps: 90.0,
        };
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) =
            velocity(T, v, Duration::from_millis(1500))
        else {
            panic!()
        };
        assert_eq!((m.vx, m.vy, m.vz), (2.0, -1.0, -0.5));
        assert!((m.yaw_rate - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(m.type_mask.bits(), 0b0000_0101_1100_0111);
        assert_eq!(m.coordinate_frame, MavFrame::MAV_FRAME_BODY_OFFSET_NED);
        assert_eq!(m.time_boot_ms, 1500);
    }

    #[test]
    fn gimbal_commands_in_both_protocols() {
        let now = GimbalAngles::from_dji(-30.0, 10.0);
        let MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(m) = gimbal_v2(
            T,
            GimbalCommand::RelativeAngle {
                pan_deg: 5.0,
                tilt_deg: -20.0,
            },
            now,
        ) else {
            panic!()
        };
        assert!(
            (m.pitch.to_degrees() + 50.0).abs() < 1e-4 && (m.yaw.to_degrees() - 15.0).abs() < 1e-4
        );
        assert!(m.pitch_rate.is_nan() && m.yaw_rate.is_nan());
        let MavMessage::COMMAND_LONG(c) = gimbal_mount(
            T,
            GimbalCommand::Speed {
                pan_dps: 10.0,
                tilt_dps: -20.0,
            },
            now,
            Duration::from_millis(100),
        ) else {
            panic!()
        };
        assert_eq!(c.command, MavCmd::MAV_CMD_DO_MOUNT_CONTROL);
        assert!(
            (c.param1 + 32.0).abs() < 1e-4 && (c.param3 - 11.0).abs() < 1e-4 && c.param7 == 2.0
        );
        assert!(zoom(T, ZoomAction::None).is_none());
    }
}
