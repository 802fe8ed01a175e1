//! What the autopilot has said, folded into one state (pure: messages and times in, telemetry,
//! events and reactions out). The reader thread feeds it; the vehicle reads it.
//!
//! Authority follows the autopilot's mode: alight holds it from the heartbeat that shows the
//! mode it asked for (GUIDED / OFFBOARD) until it lets go, the pilot switches to any other mode,
//! or the pilot's sticks leave the dead band (the aircraft then goes to the release mode, as a
//! DJI remote controller takes over from a joystick app).

use crate::config::{MavlinkConfig, RcMap, ZoomKind};
use crate::modes::{Autopilot, FlightMode};
use alight_core::GimbalAngles;
use alight_vehicle::{FlightStatus, Sticks, Telemetry, VehicleEvent};
use mavlink::common::{
    GimbalDeviceFlags, MavAutopilot, MavCmd, MavLandedState, MavMessage, MavModeFlag, MavResult,
};
use mavlink::MavHeader;
use std::time::Duration;

/// What the vehicle must do because of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reaction {
    /// The pilot's sticks took over: switch to the release mode.
    Release,
    /// The autopilot (re)appeared: ask it for the telemetry streams.
    RequestStreams,
}

/// A COMMAND_ACK received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ack {
    pub command: MavCmd,
    pub result: MavResult,
    pub at: Duration,
}

/// alight holds authority: the autopilot is (or is switching to) the mode alight chose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Control {
    /// GUIDED (alight's setpoints) or LAND (the commit).
    pub mode: FlightMode,
    /// GUIDED through the commit: alight's setpoints fly the aircraft to the ground.
    pub touchdown: bool,
    /// A heartbeat has shown `mode` since alight chose it.
    pub confirmed: bool,
    pub since: Duration,
}

/// How long after a mode change alight waits for a heartbeat to show it before it believes the
/// heartbeats that do not (two heartbeats at 1 Hz, one lost).
pub const MODE_CONFIRM_GRACE: Duration = Duration::from_millis(2500);

/// How far back [`LinkState::attitude_at`] can look: longer than a live view's latency.
pub const ATTITUDE_HISTORY: Duration = Duration::from_secs(2);

/// The folded state. `now` is the loop's clock at each message's arrival.
#[derive(Debug, Clone)]
pub struct LinkState {
    target_system: u8,
    target_component: u8,
    camera_component: u8,
    heartbeat_timeout: Duration,
    rc: RcMap,
    zoom: ZoomKind,
    min_zoom: f64,
    max_zoom: f64,
    sensor: alight_core::Sensor,

    /// The autopilot: configured, or from its first heartbeat.
    pub autopilot: Option<Autopilot>,
    last_heartbeat: Option<Duration>,
    link_up: bool,
    pub mode: Option<FlightMode>,
    armed: bool,
    landed: Option<MavLandedState>,
    attitude_wxyz: Option<[f64; 4]>,
    attitude_at: Option<Duration>,
    /// Recent attitudes, oldest first, over [`ATTITUDE_HISTORY`].
    attitudes: std::collections::VecDeque<(Duration, [f64; 4])>,
    velocity_ned: Option<[f64; 3]>,
    /// LOCAL_POSITION_NED has been seen: GLOBAL_POSITION_INT's coarser velocity is not used.
    local_velocity: bool,
    sticks: Sticks,
    pub gimbal: GimbalAngles,
    /// GIMBAL_DEVICE_ATTITUDE_STATUS has been seen (gimbal protocol v2).
    pub gimbal_v2: bool,
    /// The gimbal has reported its attitude (either protocol): until then `gimbal` is a
    /// placeholder, and no command may be computed from it.
    pub gimbal_known: bool,
    zoom_factor: f64,

    /// alight asked for GUIDED and has no answer yet: a heartbeat in GUIDED grants it.
    pub pending_guided: bool,
    /// alight's control of the aircraft, while it holds authority.
    pub control: Option<Control>,
    /// The newest acknowledgement of each command.
    pub acks: Vec<Ack>,
}

impl LinkState {
    pub fn new(config: &MavlinkConfig) -> Self {
        LinkState {
            target_system: config.target_system,
            target_component: config.target_component,
            camera_component: config.camera_component,
            heartbeat_timeout: config.heartbeat_timeout,
            rc: config.rc,
            zoom: config.zoom,
            min_zoom: config.min_zoom,
            max_zoom: config.max_zoom,
            sensor: config.sensor,
            autopilot: config.autopilot,
            last_heartbeat: None,
            link_up: false,
            mode: None,
            armed: false,
            landed: None,
            attitude_wxyz: None,
            attitude_at: None,
            attitudes: std::collections::VecDeque::new(),
            velocity_ned: None,
            local_velocity: false,
            sticks: Sticks::default(),
            gimbal: GimbalAngles::DOWN,
            gimbal_v2: false,
            gimbal_known: false,
            zoom_factor: config.min_zoom,
            pending_guided: false,
            control: None,
            acks: Vec::new(),
        }
    }

    /// The sensor whose stream alight watches.
    pub fn sensor(&self) -> alight_core::Sensor {
        self.sensor
    }

    /// The stream of `sensor` is the one watched now.
    pub fn show(&mut self, sensor: alight_core::Sensor) {
        self.sensor = sensor;
    }

    /// The zoom sensor's factor from the newest CAMERA_SETTINGS (1 before any).
    pub fn zoom_factor(&self) -> f64 {
        self.zoom_factor
    }

    pub fn link_up(&self) -> bool {
        self.link_up
    }

    /// Folds in one message. Events go to the loop; reactions to the vehicle.
    pub fn apply(
        &mut self,
        header: &MavHeader,
        message: &MavMessage,
        now: Duration,
        events: &mut Vec<VehicleEvent>,
        reactions: &mut Vec<Reaction>,
    ) {
        if header.system_id != self.target_system {
            return;
        }
        let from_autopilot = header.component_id == self.target_component;
        match message {
            MavMessage::HEARTBEAT(hb) if from_autopilot => {
                if hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID {
                    return;
                }
                let autopilot = *self.autopilot.get_or_insert(match hb.autopilot {
                    MavAutopilot::MAV_AUTOPILOT_PX4 => Autopilot::Px4,
                    _ => Autopilot::ArduPilot,
                });
                if !self.link_up {
                    self.link_up = true;
                    if self.last_heartbeat.is_some() {
                        events.push(VehicleEvent::LinkRestored);
                    }
                    reactions.push(Reaction::RequestStreams);
                }
                self.last_heartbeat = Some(now);
                self.armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                let mode = autopilot.decode(hb.custom_mode);
                self.mode = Some(mode);
                match &mut self.control {
                    Some(c) if c.mode == mode => c.confirmed = true,
                    Some(c) if c.confirmed || now.saturating_sub(c.since) > MODE_CONFIRM_GRACE => {
                        let reason = if c.confirmed {
                            format!("the pilot switched to {}", autopilot.name(mode))
                        } else {
                            format!(
                                "the autopilot did not switch to {} (it flies {})",
                                autopilot.name(c.mode),
                                autopilot.name(mode)
                            )
                        };
                        self.let_go();
                        events.push(VehicleEvent::AuthorityLost { reason });
                    }
                    Some(_) => {}
                    None if self.pending_guided && mode == FlightMode::Guided => {
                        self.grant(FlightMode::Guided, now);
                        if let Some(c) = &mut self.control {
                            c.confirmed = true;
                        }
                    }
                    None => {}
                }
            }
            MavMessage::ATTITUDE(a) if from_autopilot => {
                let q = quaternion_from_euler(a.roll as f64, a.pitch as f64, a.yaw as f64);
                self.attitude_wxyz = Some(q);
                self.attitude_at = Some(now);
                self.attitudes.push_back((now, q));
                while self
                    .attitudes
                    .front()
                    .is_some_and(|(t, _)| now.saturating_sub(*t) > ATTITUDE_HISTORY)
                {
                    self.attitudes.pop_front();
                }
            }
            MavMessage::LOCAL_POSITION_NED(p) if from_autopilot => {
                self.local_velocity = true;
                self.velocity_ned = Some([p.vx as f64, p.vy as f64, p.vz as f64]);
            }
            MavMessage::GLOBAL_POSITION_INT(p) if from_autopilot && !self.local_velocity => {
                self.velocity_ned = Some([
                    p.vx as f64 / 100.0,
                    p.vy as f64 / 100.0,
                    p.vz as f64 / 100.0,
                ]);
            }
            MavMessage::EXTENDED_SYS_STATE(s) if from_autopilot => {
                self.landed = Some(s.landed_state)
            }
            MavMessage::RC_CHANNELS(rc) if from_autopilot => {
                let raw = [
                    rc.chan1_raw,
                    rc.chan2_raw,
                    rc.chan3_raw,
                    rc.chan4_raw,
                    rc.chan5_raw,
                    rc.chan6_raw,
                    rc.chan7_raw,
                    rc.chan8_raw,
                    rc.chan9_raw,
                    rc.chan10_raw,
                    rc.chan11_raw,
                    rc.chan12_raw,
                    rc.chan13_raw,
                    rc.chan14_raw,
                    rc.chan15_raw,
                    rc.chan16_raw,
                    rc.chan17_raw,
                    rc.chan18_raw,
                ];
                let stick = |channel: u8| -> f64 {
                    let i = channel as usize - 1;
                    // UINT16_MAX: the channel is unused; 0: no signal (the receiver lost the RC).
                    if i >= rc.chancount as usize || raw[i] == u16::MAX || raw[i] == 0 {
                        return 0.0;
                    }
                    ((raw[i] as f64 - self.rc.trim_us as f64) / self.rc.half_range_us as f64)
                        .clamp(-1.0, 1.0)
                };
                self.sticks = Sticks {
                    roll: stick(self.rc.roll),
                    pitch: stick(self.rc.pitch),
                    throttle: stick(self.rc.throttle),
                    yaw: stick(self.rc.yaw),
                };
                if self.holds_authority()
                    && self.sticks.max_deflection() > self.rc.override_deflection
                {
                    self.let_go();
                    events.push(VehicleEvent::AuthorityLost {
                        reason: format!(
                            "the pilot moved the sticks ({:.0} % deflection)",
                            100.0 * self.sticks.max_deflection()
                        ),
                    });
                    reactions.push(Reaction::Release);
                }
            }
            MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(g) => {
                self.gimbal_v2 = true;
                self.gimbal_known = true;
                let [w, x, y, z] = g.q.map(|v| v as f64);
                let (_, pitch, yaw) = euler_from_quaternion([w, x, y, z]);
                let earth = g
                    .flags
                    .contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME)
                    || (!g
                        .flags
                        .contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME)
                        && g.flags
                            .contains(GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_LOCK));
                let relative_yaw = if !earth {
                    yaw
                } else if g.delta_yaw.is_finite() {
                    g.delta_yaw as f64
                } else {
                    yaw - self.heading_rad().unwrap_or(0.0)
                };
                self.gimbal = GimbalAngles::from_dji(pitch.to_degrees(), relative_yaw.to_degrees());
            }
            #[allow(deprecated)]
            MavMessage::MOUNT_ORIENTATION(m) if !self.gimbal_v2 => {
                self.gimbal_known = true;
                self.gimbal = GimbalAngles::from_dji(m.pitch as f64, m.yaw as f64);
            }
            MavMessage::CAMERA_SETTINGS(c)
                if header.component_id == self.camera_component
                    && self.zoom == ZoomKind::Continuous
                    && c.zoomLevel.is_finite() =>
            {
                let level = (c.zoomLevel as f64).clamp(0.0, 100.0) / 100.0;
                self.zoom_factor = self.min_zoom + level * (self.max_zoom - self.min_zoom);
            }
            MavMessage::COMMAND_ACK(ack) => {
                self.acks.retain(|a| a.command != ack.command);
                self.acks.push(Ack {
                    command: ack.command,
                    result: ack.result,
                    at: now,
                });
            }
            _ => {}
        }
    }

    /// The link's watchdog, called between messages: no heartbeat within the timeout is a lost
    /// link, and alight's authority ends with it (the autopilot's own failsafe flies).
    pub fn check(&mut self, now: Duration, events: &mut Vec<VehicleEvent>) {
        if let Some(last) = self.last_heartbeat {
            if self.link_up && now.saturating_sub(last) > self.heartbeat_timeout {
                self.link_up = false;
                self.let_go();
                events.push(VehicleEvent::LinkLost);
            }
        }
    }

    /// alight chose `mode` (GUIDED on an accepted switch, LAND at the commit).
    pub fn grant(&mut self, mode: FlightMode, now: Duration) {
        self.pending_guided = false;
        self.control = Some(Control {
            mode,
            touchdown: false,
            confirmed: self.mode == Some(mode),
            since: now,
        });
    }

    /// alight lets go of the aircraft (or lost it).
    pub fn let_go(&mut self) {
        self.pending_guided = false;
        self.control = None;
    }

    pub fn holds_authority(&self) -> bool {
        self.control.is_some()
    }

    /// The autopilot's own landing flies (alight committed).
    pub fn landing(&self) -> bool {
        self.control.is_some_and(|c| c.mode == FlightMode::Land)
    }

    /// alight flies the commit to the ground in GUIDED ([`Control::touchdown`]).
    pub fn touching_down(&self) -> bool {
        self.control.is_some_and(|c| c.touchdown)
    }

    /// Marks a commit flown in GUIDED to the ground (or its end: an abort, a cancel).
    pub fn set_touchdown(&mut self, touchdown: bool) {
        if let Some(c) = &mut self.control {
            c.touchdown = touchdown;
        }
    }

    /// The autopilot's land detector says landed (EXTENDED_SYS_STATE), the motors still armed.
    pub fn landed_armed(&self) -> bool {
        self.armed && self.landed == Some(MavLandedState::MAV_LANDED_STATE_ON_GROUND)
    }

    /// The newest acknowledgement of `command` received after `since`.
    pub fn ack_since(&self, command: MavCmd, since: Duration) -> Option<MavResult> {
        self.acks
            .iter()
            .find(|a| a.command == command && a.at >= since)
            .map(|a| a.result)
    }

    /// The attitude received nearest to `at` (arrival times), if any within the history.
    pub fn attitude_at(&self, at: Duration) -> Option<[f64; 4]> {
        self.attitudes
            .iter()
            .map(|(t, q)| (t.abs_diff(at), *q))
            .min_by_key(|(gap, _)| *gap)
            .filter(|(gap, _)| *gap <= Duration::from_millis(200))
            .map(|(_, q)| q)
    }

    fn heading_rad(&self) -> Option<f64> {
        Some(euler_from_quaternion(self.attitude_wxyz?).2)
    }

    /// The telemetry sample, once attitude has arrived on a live link.
    pub fn telemetry(&self) -> Option<Telemetry> {
        if !self.link_up {
            return None;
        }
        let attitude_wxyz = self.attitude_wxyz?;
        let flight_status = if !self.armed {
            FlightStatus::Stopped
        } else if self.landed_armed() {
            FlightStatus::OnGround
        } else {
            FlightStatus::InAir
        };
        Some(Telemetry {
            time: self.attitude_at?,
            attitude_wxyz,
            gimbal: self.gimbal,
            flight_status,
            velocity_ned_mps: self.velocity_ned.unwrap_or([0.0; 3]),
            sticks: self.sticks,
            sensor: self.sensor,
            // As on DJI: only the zoom sensor zooms; the others count as 1.
            zoom: if self.sensor == alight_core::Sensor::Zoom {
                self.zoom_factor
            } else {
                1.0
            },
            authority: self.holds_authority(),
        })
    }
}

/// Body-to-NED quaternion `[w, x, y, z]` from roll, pitch, yaw (ZYX), radians.
pub fn quaternion_from_euler(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (roll / 2.0).sin_cos();
    let (sp, cp) = (pitch / 2.0).sin_cos();
    let (sy, cy) = (yaw / 2.0).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// `v` (north-east-down) in the body frame (forward-right-down) of the body-to-NED
/// quaternion `q = [w, x, y, z]`: the conjugate rotation.
pub fn ned_to_body(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // Rows of R(q)^T are the columns of R(q).
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        ],
        [
            2.0 * (x * y - w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + w * x),
        ],
        [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// Roll, pitch, yaw (ZYX), radians, of `[w, x, y, z]`. Near pitch +-90 degrees (a gimbal
/// looking straight down) yaw and roll are one rotation; it is read as yaw with the roll level,
/// which is how a gimbal holds it.
pub fn euler_from_quaternion(q: [f64; 4]) -> (f64, f64, f64) {
    let [w, x, y, z] = q;
    let n = (w * w + x * x + y * y + z * z).sqrt();
    let (w, x, y, z) = if n > 0.0 {
        (w / n, x / n, y / n, z / n)
    } else {
        (1.0, 0.0, 0.0, 0.0)
    };
    let pitch = (2.0 * (w * y - x * z)).clamp(-1.0, 1.0).asin();
    if pitch.abs() > 89.5f64.to_radians() {
        return (0.0, pitch, 2.0 * z.atan2(w));
    }
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    (roll, pitch, yaw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::common::*;

    fn config() -> MavlinkConfig {
        let path = std::path::Path::new("mavlink.toml");
        let raw: crate::config::RawMavlinkConfig = alight_config::parse_toml(
            "[link]\nconnection = \"udpin:0.0.0.0:14550\"\n[camera]\nzoom = \"none\"\n",
            path,
        )
        .unwrap();
        raw.validate(path).unwrap()
    }

    fn from(component: u8) -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: component,
            sequence: 0,
        }
    }

    fn heartbeat(custom_mode: u32) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                | MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn a_stale_heartbeat_does_not_take_back_a_fresh_switch() {
        let mut s = LinkState::new(&config());
        let (mut ev, mut re) = (Vec::new(), Vec::new());
        s.apply(&from(1), &heartbeat(5), ms(0), &mut ev, &mut re);
        assert_eq!(re, [Reaction::RequestStreams]);
        s.grant(FlightMode::Guided, ms(100));
        // A heartbeat sent before the switch still says LOITER: within the grace, no loss.
        s.apply(&from(1), &heartbeat(5), ms(200), &mut ev, &mut re);
        assert!(s.holds_authority() && ev.is_empty());
        s.apply(&from(1), &heartbeat(4), ms(900), &mut ev, &mut re);
        assert!(s.control.unwrap().confirmed);
        // Confirmed: the next LOITER is the pilot's.
        s.apply(&from(1), &heartbeat(5), ms(1900), &mut ev, &mut re);
        assert!(!s.holds_authority());
        assert!(
            matches!(&ev[..], [VehicleEvent::AuthorityLost { reason }] if reason.contains("LOITER"))
        );
        // Never confirmed: lost once the grace has passed.
        ev.clear();
        s.grant(FlightMode::Guided, ms(2000));
        s.apply(
            &from(1),
            &heartbeat(5),
            ms(2000) + MODE_CONFIRM_GRACE + ms(1),
            &mut ev,
            &mut re,
        );
        assert!(
            matches!(&ev[..], [VehicleEvent::AuthorityLost { reason }] if reason.contains("did not switch"))
        );
        // Another component's heartbeat (a camera) is not the autopilot's.
        ev.clear();
        s.grant(FlightMode::Guided, ms(9000));
        s.apply(
            &from(100),
            &heartbeat(5),
            ms(9000) + MODE_CONFIRM_GRACE * 2,
            &mut ev,
            &mut re,
        );
        assert!(s.holds_authority() && ev.is_empty());
    }

    #[test]
    fn sticks_unused_channels_and_the_link_watchdog() {
        let mut s = LinkState::new(&config());
        let (mut ev, mut re) = (Vec::new(), Vec::new());
        s.apply(&from(1), &heartbeat(4), ms(0), &mut ev, &mut re);
        s.grant(FlightMode::Guided, ms(0));
        let mut rc = RC_CHANNELS_DATA {
            chancount: 4,
            chan1_raw: 1600,
            chan2_raw: u16::MAX,
            chan3_raw: 1500,
            chan4_raw: 1500,
            chan5_raw: 2000,
            ..Default::default()
        };
        s.apply(
            &from(1),
            &MavMessage::RC_CHANNELS(rc.clone()),
            ms(10),
            &mut ev,
            &mut re,
        );
        // 0.2 on roll; the unused channel and the one beyond chancount read as centred.
        assert!((s.sticks.roll - 0.2).abs() < 1e-9 && s.sticks.pitch == 0.0);
        assert!(s.holds_authority());
        rc.chan4_raw = 1000;
        re.clear();
        s.apply(
            &from(1),
            &MavMessage::RC_CHANNELS(rc),
            ms(20),
            &mut ev,
            &mut re,
        );
        assert!(!s.holds_authority() && re == [Reaction::Release]);

        ev.clear();
        s.check(ms(3000), &mut ev);
        assert!(ev.is_empty(), "3 s is the timeout, not past it");
        s.check(ms(3001), &mut ev);
        assert_eq!(ev, [VehicleEvent::LinkLost]);
        assert!(s.telemetry().is_none());
        ev.clear();
        re.clear();
        s.apply(&from(1), &heartbeat(5), ms(4000), &mut ev, &mut re);
        assert_eq!(ev, [VehicleEvent::LinkRestored]);
        assert_eq!(re, [Reaction::RequestStreams]);
    }

    #[test]
    fn gimbal_yaw_in_the_earth_frame_is_made_relative() {
        let mut s = LinkState::new(&config());
        let (mut ev, mut re) = (Vec::new(), Vec::new());
        s.apply(&from(1), &heartbeat(4), ms(0), &mut ev, &mut re);
        let attitude = ATTITUDE_DATA {
            yaw: 30f32.to_radians(),
            ..Default::default()
        };
        s.apply(
            &from(1),
            &MavMessage::ATTITUDE(attitude),
            ms(0),
            &mut ev,
            &mut re,
        );
        // Pitch -30, yaw 50 in the earth frame, no delta_yaw: 20 right of the nose.
        let q =
            quaternion_from_euler(0.0, (-30f64).to_radians(), 50f64.to_radians()).map(|v| v as f32);
        let status = GIMBAL_DEVICE_ATTITUDE_STATUS_DATA {
            q,
            flags: GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME,
            delta_yaw: f32::NAN,
            ..Default::default()
        };
        s.apply(
            &from(154),
            &MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(status),
            ms(0),
            &mut ev,
            &mut re,
        );
        assert!(
            (s.gimbal.phi_g_deg - 20.0).abs() < 1e-3 && (s.gimbal.theta_g_deg - 60.0).abs() < 1e-3,
            "{:?}",
            s.gimbal
        );
        // Straight down: yaw still read (with the roll level).
        let q = quaternion_from_euler(0.0, (-90f64).to_radians(), 40f64.to_radians());
        let (_, pitch, yaw) = euler_from_quaternion(q);
        assert!((pitch.to_degrees() + 90.0).abs() < 1e-6 && (yaw.to_degrees() - 40.0).abs() < 1e-6);
        // Heading east: north is to the left.
        let east = quaternion_from_euler(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let [f, r, d] = ned_to_body(east, [1.0, 0.0, 1.0]);
        assert!(f.abs() < 1e-12 && (r + 1.0).abs() < 1e-12 && (d - 1.0).abs() < 1e-12);
        // Pitched 10 degrees nose down: a ray straight down leans forward in the body frame.
        let nose_down = quaternion_from_euler(0.0, (-10f64).to_radians(), 0.0);
        let [f, _, d] = ned_to_body(nose_down, [0.0, 0.0, 1.0]);
        assert!((f.atan2(d).to_degrees() - 10.0).abs() < 1e-9);
        for (r, p, y) in [(0.1, -0.4, 2.5), (-0.3, 0.2, -1.0)] {
            let (r2, p2, y2) = euler_from_quaternion(quaternion_from_euler(r, p, y));
            assert!((r - r2).abs() < 1e-9 && (p - p2).abs() < 1e-9 && (y - y2).abs() < 1e-9);
        }
    }
}
