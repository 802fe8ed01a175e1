//! The simulator behind a MAVLink endpoint on loopback UDP, behaving as an ArduCopter flight
//! controller would, so that alight's MAVLink backend flies it through real sockets.
//!
//! This is the world's side and reads MAVLink on its own, from the message definitions (the
//! `mavlink` crate's common dialect) and ArduPilot's documented behaviour, never through
//! alight's backend: a convention both got wrong the same way could not show here otherwise.
//!
//! ArduCopter's rules, as simulated:
//! - modes by number (GUIDED 4, LOITER 5, LAND 9, POSHOLD 16, BRAKE 17) through
//!   MAV_CMD_DO_SET_MODE, each answered with COMMAND_ACK; a heartbeat at 1 Hz shows the mode
//!   and the armed flag;
//! - velocity targets (SET_POSITION_TARGET_LOCAL_NED, body or local NED frames) fly only in
//!   GUIDED and are held until GUID_TIMEOUT (3 s) without a new one, then the aircraft stops;
//!   ArduCopter's position controller flies them (and LOITER, and LAND): the velocity target
//!   moves a position target, and the drift from it is flown back, so a gust drifts the
//!   aircraft only as much as a position hold lets it (the world's landing hold:
//!   [`crate::Sim::set_position_controlled`]), not as much as a bare velocity loop;
//! - MAV_CMD_NAV_LAND (or LAND mode) lands without asking; a mode change cancels it;
//! - the land detector: on the ground for [`LAND_DETECTOR_TRIGGER`] is landed
//!   (EXTENDED_SYS_STATE ON_GROUND), in any mode; landed in GUIDED, velocity targets no longer
//!   fly (the motors idle on the ground); landed in LAND, the aircraft disarms;
//! - a gimbal rate (GIMBAL_MANAGER_SET_PITCHYAW with rates) holds until
//!   [`GIMBAL_RATE_TIMEOUT`] without a new command, then the gimbal stops, as ArduPilot's mount
//!   times out a MAVLink rate target (a lost link must not leave the camera turning);
//! - a pilot's stick (the scenario's `pilot_sticks` fault) takes the aircraft: the mode becomes
//!   LOITER, as a pilot switching mode to fly would leave it;
//! - a link dropout (`telemetry_dropout`) silences the link both ways;
//! - telemetry at the rates MAV_CMD_SET_MESSAGE_INTERVAL asks for;
//! - the camera's video, when asked for: each frame the world delivers (late, as its
//!   `[liveview]` says), encoded with libx264 as raw H.264 over UDP in datagrams of at most
//!   [`VIDEO_DATAGRAM`] bytes, as a camera's stream to `udp://` reaches a companion computer;
//! - a camera with a stream per sensor ([`CameraStream`]; the H20T's wide, zoom and IR, one
//!   shown at a time as on DJI): MAV_CMD_VIDEO_START_STREAMING switches the camera to that
//!   stream's sensor (after the camera's own switch delay) and a fresh encoder sends it to
//!   that stream's address; MAV_CMD_VIDEO_STOP_STREAMING stops the stream shown; a frame of
//!   another sensor than the started stream's is not sent.
//!
//! The world's clock follows the `clock` given to [`SimAutopilot::start`] (the loop's, so
//! arrival stamps and the world agree), stepped in [`STEP`]s.

use crate::liveview::{H264Encoder, H264Spec};
use crate::Sim;
use alight_core::angle::wrap_deg;
use alight_core::{GimbalCommand, Sensor, Velocity, ZoomAction};
use alight_vehicle::{FlightStatus, Vehicle, VehicleEvent};
use mavlink::common::*;
use mavlink::peek_reader::PeekReader;
use mavlink::{MavHeader, MavlinkVersion, MessageData};
use std::collections::HashMap;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// The world's step.
pub const STEP: Duration = Duration::from_millis(10);
/// ArduCopter's GUID_TIMEOUT: a velocity target is held this long.
pub const GUIDED_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a gimbal rate target lasts without a new command: ArduPilot's mount times MAVLink
/// targets out (AP_Mount's MAVLink target timeout, 3 s, ArduPilot PRs 30872 and 31817; PX4 stops
/// a gimbal whose rate stream ends likewise, PX4 PR 23825).
pub const GIMBAL_RATE_TIMEOUT: Duration = Duration::from_secs(3);
/// ArduCopter's LAND_DETECTOR_TRIGGER_SEC: on the ground this long, the land detector fires.
pub const LAND_DETECTOR_TRIGGER: Duration = Duration::from_secs(1);

const SYSTEM: u8 = 1;
const AUTOPILOT: u8 = 1;
const CAMERA: u8 = 100;

const GUIDED: u32 = 4;
const LOITER: u32 = 5;
const LAND: u32 = 9;
const POSHOLD: u32 = 16;
const BRAKE: u32 = 17;

/// The largest video datagram (an Ethernet MTU's worth).
pub const VIDEO_DATAGRAM: usize = 1400;

/// One of the camera's video streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraStream {
    /// Its id in the camera protocol (MAV_CMD_VIDEO_START_STREAMING's first parameter).
    pub stream_id: u8,
    /// The sensor it shows.
    pub sensor: Sensor,
    /// Where its H.264 goes.
    pub to: SocketAddr,
}

/// The clock the world follows.
pub type Clock = Arc<dyn Fn() -> Duration + Send + Sync>;

/// The simulated flight controller, running on its own thread.
pub struct SimAutopilot {
    sim: Arc<Mutex<Sim>>,
    port: u16,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SimAutopilot {
    /// Binds 127.0.0.1 on a free port and starts the world; the aircraft starts in LOITER.
    /// `video`: the camera's streams, the starting sensor's streaming from the start (none: no
    /// frames are rendered).
    pub fn start(sim: Sim, clock: Clock, video: Vec<CameraStream>) -> io::Result<SimAutopilot> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        socket.set_read_timeout(Some(Duration::from_millis(2)))?;
        let port = socket.local_addr()?.port();
        let mut sim = sim;
        let shown = sim.truth().sensor;
        sim.set_position_controlled(true);
        sim.set_link_outside(true);
        let sim = Arc::new(Mutex::new(sim));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (sim, stop) = (sim.clone(), stop.clone());
            std::thread::Builder::new()
                .name("sim-autopilot".into())
                .spawn(move || {
                    let mut fc = FlightController::new(socket, video, shown);
                    while !stop.load(Ordering::SeqCst) {
                        fc.run_once(&sim, &clock);
                    }
                })?
        };
        Ok(SimAutopilot {
            sim,
            port,
            stop,
            thread: Some(thread),
        })
    }

    /// The UDP port alight connects to (`udpout:127.0.0.1:PORT`).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The world, for truth and scoring (never for alight).
    pub fn sim(&self) -> MutexGuard<'_, Sim> {
        self.sim.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for SimAutopilot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct FlightController {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    sequence: u8,
    mode: u32,
    /// The newest velocity target and when it came (world time).
    target: Option<(Velocity, Duration)>,
    /// Message id -> interval; absent: not streamed.
    intervals: HashMap<u32, Duration>,
    last_sent: HashMap<u32, Duration>,
    link_down: bool,
    /// When the gimbal's rate target came (world time), while it turns at one.
    gimbal_rate_since: Option<Duration>,
    /// When the skids last touched down (world time), while they stay down.
    contact_since: Option<Duration>,
    /// The land detector has fired (ArduCopter's `land_complete`).
    landed: bool,
    /// The camera's streams, and the one streaming with its encoder.
    streams: Vec<CameraStream>,
    streaming: Option<(CameraStream, H264Encoder)>,
    /// The receive buffer (a UDP datagram's largest size).
    datagram: Vec<u8>,
}

/// The camera's encoder for a stream that starts.
fn encoder() -> H264Encoder {
    H264Encoder::new(H264Spec {
        bitrate_bps: 4_000_000,
        refresh_frames: 30,
    })
}

fn lock(sim: &Mutex<Sim>) -> MutexGuard<'_, Sim> {
    sim.lock().unwrap_or_else(|e| e.into_inner())
}

impl FlightController {
    fn new(socket: UdpSocket, streams: Vec<CameraStream>, shown: Sensor) -> FlightController {
        let mut intervals = HashMap::new();
        // What ArduCopter streams before anyone asks (its SRx defaults, roughly).
        intervals.insert(HEARTBEAT_DATA::ID, Duration::from_secs(1));
        intervals.insert(ATTITUDE_DATA::ID, Duration::from_millis(250));
        intervals.insert(GLOBAL_POSITION_INT_DATA::ID, Duration::from_millis(250));
        intervals.insert(CAMERA_SETTINGS_DATA::ID, Duration::from_millis(200));
        FlightController {
            socket,
            peer: None,
            sequence: 0,
            mode: LOITER,
            target: None,
            intervals,
            last_sent: HashMap::new(),
            link_down: false,
            gimbal_rate_since: None,
            contact_since: None,
            landed: false,
            datagram: vec![0; 65_536],
            streaming: streams
                .iter()
                .find(|c| c.sensor == shown)
                .map(|c| (*c, encoder())),
            streams,
        }
    }

    fn run_once(&mut self, sim: &Mutex<Sim>, clock: &Clock) {
        self.receive(sim);
        let target = clock();
        let mut guard = lock(sim);
        let s = &mut *guard;
        while s.now() + STEP <= target {
            if self.mode == GUIDED {
                let v = match self.target {
                    // Landed: the motors idle on the ground; only a takeoff would lift off.
                    _ if self.landed => Velocity::ZERO,
                    Some((v, at)) if s.now().saturating_sub(at) <= GUIDED_TIMEOUT => v,
                    _ => Velocity::ZERO,
                };
                let _ = s.send_velocity(v);
            }
            if self
                .gimbal_rate_since
                .is_some_and(|at| s.now().saturating_sub(at) > GIMBAL_RATE_TIMEOUT)
            {
                self.gimbal_rate_since = None;
                let _ = s.gimbal(GimbalCommand::Hold);
            }
            s.advance(STEP);
            self.detect_landing(s);
            while let Some(event) = s.poll_event() {
                match event {
                    VehicleEvent::AuthorityLost { .. } => {
                        self.mode = LOITER;
                        self.target = None;
                    }
                    VehicleEvent::LinkLost => self.link_down = true,
                    VehicleEvent::LinkRestored => self.link_down = false,
                    VehicleEvent::LandingConfirmationNeeded => {
                        let _ = s.confirm_landing();
                    }
                    VehicleEvent::CommandFailed { .. } => {}
                }
            }
        }
        if !self.link_down {
            self.stream(s);
        }
        if !self.streams.is_empty() && !self.link_down {
            if let Some(frame) = s.latest_frame() {
                let rate = s.hardware().camera.frame_rate(frame.sensor);
                self.send_frame(&frame, rate);
            }
        }
    }

    /// The land detector, after each step: on the ground for [`LAND_DETECTOR_TRIGGER`] is
    /// landed; LAND then disarms.
    fn detect_landing(&mut self, s: &mut Sim) {
        match s.flight_status() {
            FlightStatus::InAir => {
                self.contact_since = None;
                self.landed = false;
            }
            FlightStatus::OnGround => {
                let since = *self.contact_since.get_or_insert(s.now());
                self.landed = self.landed || s.now().saturating_sub(since) >= LAND_DETECTOR_TRIGGER;
                if self.landed && self.mode == LAND {
                    s.disarm();
                }
            }
            FlightStatus::Stopped => self.landed = true,
        }
    }

    fn send_frame(&mut self, frame: &alight_vehicle::Frame, rate_hz: f64) {
        let Some((stream, encoder)) = self.streaming.as_mut() else {
            return;
        };
        if frame.sensor != stream.sensor {
            // Taken before the camera's switch to the started stream's sensor.
            return;
        }
        let to = stream.to;
        let Some(plane) = frame.gray_plane() else {
            return;
        };
        let (w, h) = (frame.width as usize, frame.height as usize);
        let gray: std::borrow::Cow<[u8]> = if frame.stride == w {
            plane[..w * h].into()
        } else {
            (0..h)
                .flat_map(|r| {
                    plane[r * frame.stride..r * frame.stride + w]
                        .iter()
                        .copied()
                })
                .collect::<Vec<u8>>()
                .into()
        };
        match encoder.encode(&gray, frame.width, frame.height, rate_hz) {
            Ok(bytes) => {
                for chunk in bytes.chunks(VIDEO_DATAGRAM) {
                    let _ = self.socket.send_to(chunk, to);
                }
            }
            Err(e) => tracing::warn!(error = %e, "simulated camera: H.264 encoding failed"),
        }
    }

    fn send(&mut self, component: u8, message: &MavMessage) {
        let Some(to) = self.peer else { return };
        let header = MavHeader {
            system_id: SYSTEM,
            component_id: component,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let mut frame = Vec::new();
        if mavlink::write_versioned_msg(&mut frame, MavlinkVersion::V2, header, message).is_ok() {
            let _ = self.socket.send_to(&frame, to);
        }
    }

    fn receive(&mut self, sim: &Mutex<Sim>) {
        // One buffer for the thread's life: this runs every couple of milliseconds.
        let mut buf = std::mem::take(&mut self.datagram);
        // Everything waiting, then back to the world.
        for _ in 0..64 {
            let Ok((n, from)) = self.socket.recv_from(&mut buf) else {
                break;
            };
            if self.link_down {
                continue;
            }
            self.peer = Some(from);
            let mut reader = PeekReader::new(&buf[..n]);
            while let Ok((_, message)) = mavlink::read_v2_msg::<MavMessage, _>(&mut reader) {
                self.handle(&message, sim);
            }
        }
        self.datagram = buf;
    }

    fn handle(&mut self, message: &MavMessage, sim: &Mutex<Sim>) {
        match message {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(t) if self.mode == GUIDED => {
                let s = lock(sim);
                let heading = s.truth().heading_deg.to_radians();
                let ignore_velocity = t
                    .type_mask
                    .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_VX_IGNORE);
                if ignore_velocity {
                    return;
                }
                let yaw_rate = if t
                    .type_mask
                    .contains(PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
                {
                    0.0
                } else {
                    (t.yaw_rate as f64).to_degrees()
                };
                let (vx, vy, vz) = (t.vx as f64, t.vy as f64, t.vz as f64);
                // Body frames: x forward, y right, z down (rotated by the heading only).
                // Local NED: north, east, down.
                let (forward, right) = match t.coordinate_frame {
                    MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_OFFSET_NED => (vx, vy),
                    MavFrame::MAV_FRAME_LOCAL_NED | MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => (
                        vx * heading.cos() + vy * heading.sin(),
                        -vx * heading.sin() + vy * heading.cos(),
                    ),
                    _ => return,
                };
                let v = Velocity {
                    forward_mps: forward,
                    right_mps: right,
                    up_mps: -vz,
                    yaw_rate_dps: yaw_rate,
                };
                self.target = Some((v, s.now()));
            }
            MavMessage::GIMBAL_MANAGER_SET_PITCHYAW(g) => {
                let command = if g.pitch.is_finite() && g.yaw.is_finite() {
                    self.point(
                        sim,
                        (g.pitch as f64).to_degrees(),
                        (g.yaw as f64).to_degrees(),
                    )
                } else {
                    let rate = |r: f32| {
                        if r.is_finite() {
                            (r as f64).to_degrees()
                        } else {
                            0.0
                        }
                    };
                    if rate(g.pitch_rate) == 0.0 && rate(g.yaw_rate) == 0.0 {
                        GimbalCommand::Hold
                    } else {
                        GimbalCommand::Speed {
                            pan_dps: rate(g.yaw_rate),
                            tilt_dps: rate(g.pitch_rate),
                        }
                    }
                };
                let mut s = lock(sim);
                self.gimbal_rate_since =
                    matches!(command, GimbalCommand::Speed { .. }).then(|| s.now());
                let _ = s.gimbal(command);
            }
            MavMessage::COMMAND_LONG(c) => {
                let result = self.command(c, sim);
                // The camera answers its own commands.
                let from = if c.target_component == CAMERA {
                    CAMERA
                } else {
                    AUTOPILOT
                };
                self.send(
                    from,
                    &MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                        command: c.command,
                        result,
                        progress: 0,
                        result_param2: 0,
                        target_system: 0,
                        target_component: 0,
                    }),
                );
                if c.command == MavCmd::MAV_CMD_DO_SET_MODE {
                    let s = lock(sim);
                    let hb = self.heartbeat(&s);
                    drop(s);
                    self.send(AUTOPILOT, &hb);
                }
            }
            _ => {}
        }
    }

    /// An absolute pointing (MAVLink pitch: 0 horizon, -90 down; yaw right of the nose) as the
    /// simulated gimbal's commands. A yaw names a direction, not a turn: the gimbal goes to the
    /// turn of it inside its travel nearest where it stands (a gimbal of +-320 deg at +320,
    /// told -23, turns back 343 deg: +337 is beyond its stop).
    fn point(&self, sim: &Mutex<Sim>, pitch_deg: f64, yaw_deg: f64) -> GimbalCommand {
        if (pitch_deg + 90.0).abs() < 0.01 && yaw_deg.abs() < 0.01 {
            return GimbalCommand::Down;
        }
        let s = lock(sim);
        let now = s.truth().gimbal_reported;
        let limits = s.hardware().gimbal;
        let (_, travel_deg) = s.gimbal_travel_deg();
        let pan_deg = turn_within(
            wrap_deg(yaw_deg - now.phi_g_deg),
            travel_deg,
            limits.yaw_min_deg,
            limits.yaw_max_deg,
        );
        GimbalCommand::RelativeAngle {
            pan_deg,
            tilt_deg: (pitch_deg + 90.0) - now.theta_g_deg,
        }
    }

    fn command(&mut self, c: &COMMAND_LONG_DATA, sim: &Mutex<Sim>) -> MavResult {
        let mut s = lock(sim);
        match c.command {
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let mode = c.param2 as u32;
                match mode {
                    GUIDED => match s.obtain_authority() {
                        Ok(()) => {
                            self.target = None;
                            self.mode = GUIDED;
                            MavResult::MAV_RESULT_ACCEPTED
                        }
                        Err(_) => MavResult::MAV_RESULT_DENIED,
                    },
                    LOITER | POSHOLD | BRAKE => {
                        if self.mode == LAND {
                            let _ = s.cancel_landing();
                        }
                        let _ = s.release_authority();
                        self.mode = mode;
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    LAND => self.land(&mut s),
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                }
            }
            MavCmd::MAV_CMD_NAV_LAND => self.land(&mut s),
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
                let id = c.param1 as u32;
                match c.param2 {
                    p if p < 0.0 => {
                        self.intervals.remove(&id);
                    }
                    p if p > 0.0 => {
                        self.intervals.insert(id, Duration::from_micros(p as u64));
                    }
                    _ => {}
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_SET_CAMERA_ZOOM
                if c.param1 as u32 == CameraZoomType::ZOOM_TYPE_CONTINUOUS as u32 =>
            {
                let action = match c.param2 {
                    p if p > 0.0 => ZoomAction::In,
                    p if p < 0.0 => ZoomAction::Out,
                    _ => ZoomAction::Stop,
                };
                match s.zoom(action) {
                    Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                    Err(_) => MavResult::MAV_RESULT_FAILED,
                }
            }
            MavCmd::MAV_CMD_VIDEO_START_STREAMING => {
                let id = c.param1 as u8;
                match self.streams.iter().find(|stream| stream.stream_id == id) {
                    Some(stream) => {
                        let _ = s.set_stream(stream.sensor);
                        self.streaming = Some((*stream, encoder()));
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    None => MavResult::MAV_RESULT_DENIED,
                }
            }
            MavCmd::MAV_CMD_VIDEO_STOP_STREAMING => {
                // 0 stops every stream.
                let id = c.param1 as u8;
                if self
                    .streaming
                    .as_ref()
                    .is_some_and(|(shown, _)| id == 0 || shown.stream_id == id)
                {
                    self.streaming = None;
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_DO_MOUNT_CONTROL => {
                drop(s);
                self.gimbal_rate_since = None;
                let command = self.point(sim, c.param1 as f64, c.param3 as f64);
                match lock(sim).gimbal(command) {
                    Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                    Err(_) => MavResult::MAV_RESULT_FAILED,
                }
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        }
    }

    /// LAND: the flight controller's own landing, no confirmation asked. On the ground it is
    /// accepted as well, and ends in a disarm once the land detector has fired.
    fn land(&mut self, s: &mut Sim) -> MavResult {
        if s.flight_status() != FlightStatus::InAir {
            self.mode = LAND;
            self.target = None;
            return MavResult::MAV_RESULT_ACCEPTED;
        }
        if self.mode != GUIDED {
            let _ = s.obtain_authority();
        }
        match s.start_landing() {
            Ok(()) => {
                self.mode = LAND;
                self.target = None;
                MavResult::MAV_RESULT_ACCEPTED
            }
            Err(_) => MavResult::MAV_RESULT_FAILED,
        }
    }

    fn heartbeat(&self, s: &Sim) -> MavMessage {
        let mut base_mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if s.flight_status() != FlightStatus::Stopped {
            base_mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    /// Every stream that is due.
    fn stream(&mut self, s: &mut Sim) {
        let now = s.now();
        let due: Vec<u32> = self
            .intervals
            .iter()
            .filter(|(id, every)| {
                self.last_sent
                    .get(id)
                    .is_none_or(|at| now.saturating_sub(*at) >= **every)
            })
            .map(|(id, _)| *id)
            .collect();
        if due.is_empty() {
            return;
        }
        // One reading of the aircraft for every message due now.
        let Ok(telemetry) = s.telemetry() else { return };
        let truth = s.truth();
        for id in due {
            self.last_sent.insert(id, now);
            let Some((component, message)) = self.message(id, s, &telemetry, &truth) else {
                continue;
            };
            self.send(component, &message);
        }
    }

    fn message(
        &self,
        id: u32,
        s: &Sim,
        telemetry: &alight_vehicle::Telemetry,
        truth: &crate::Truth,
    ) -> Option<(u8, MavMessage)> {
        let time_boot_ms = s.now().as_millis() as u32;
        let [w, x, y, z] = telemetry.attitude_wxyz;
        Some(match id {
            HEARTBEAT_DATA::ID => (AUTOPILOT, self.heartbeat(s)),
            ATTITUDE_DATA::ID => {
                let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
                let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
                let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
                (
                    AUTOPILOT,
                    MavMessage::ATTITUDE(ATTITUDE_DATA {
                        time_boot_ms,
                        roll: roll as f32,
                        pitch: pitch as f32,
                        yaw: yaw as f32,
                        rollspeed: 0.0,
                        pitchspeed: 0.0,
                        yawspeed: 0.0,
                    }),
                )
            }
            LOCAL_POSITION_NED_DATA::ID => {
                let [vn, ve, vd] = telemetry.velocity_ned_mps;
                let [n, e, d] = truth.position_ned_m;
                (
                    AUTOPILOT,
                    MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                        time_boot_ms,
                        x: n as f32,
                        y: e as f32,
                        z: d as f32,
                        vx: vn as f32,
                        vy: ve as f32,
                        vz: vd as f32,
                    }),
                )
            }
            GLOBAL_POSITION_INT_DATA::ID => {
                let [vn, ve, vd] = telemetry.velocity_ned_mps;
                let cm =
                    |v: f64| (v * 100.0).round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
                (
                    AUTOPILOT,
                    MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                        time_boot_ms,
                        lat: 0,
                        lon: 0,
                        alt: 0,
                        relative_alt: (truth.altitude_above_ground_m * 1000.0) as i32,
                        vx: cm(vn),
                        vy: cm(ve),
                        vz: cm(vd),
                        hdg: (truth.heading_deg.rem_euclid(360.0) * 100.0) as u16,
                    }),
                )
            }
            EXTENDED_SYS_STATE_DATA::ID => (
                AUTOPILOT,
                MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                    vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                    // What the land detector says, not the skids: touching down is not yet
                    // landed.
                    landed_state: if self.landed {
                        MavLandedState::MAV_LANDED_STATE_ON_GROUND
                    } else if self.mode == LAND {
                        MavLandedState::MAV_LANDED_STATE_LANDING
                    } else {
                        MavLandedState::MAV_LANDED_STATE_IN_AIR
                    },
                }),
            ),
            RC_CHANNELS_DATA::ID => {
                let pwm = |stick: f64| (1500.0 + 500.0 * stick.clamp(-1.0, 1.0)).round() as u16;
                let st = telemetry.sticks;
                (
                    AUTOPILOT,
                    MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
                        time_boot_ms,
                        // ArduPilot's default RCMAP: roll, pitch (forward is low), throttle, yaw.
                        chan1_raw: pwm(st.roll),
                        chan2_raw: pwm(-st.pitch),
                        chan3_raw: pwm(st.throttle),
                        chan4_raw: pwm(st.yaw),
                        chan5_raw: 1500,
                        chan6_raw: 1500,
                        chan7_raw: 1500,
                        chan8_raw: 1500,
                        chancount: 8,
                        rssi: 255,
                        ..Default::default()
                    }),
                )
            }
            GIMBAL_DEVICE_ATTITUDE_STATUS_DATA::ID => {
                let g = telemetry.gimbal;
                // Pitch from the horizon (down negative), yaw right of the nose; no roll.
                let (pitch, yaw) = (
                    (g.theta_g_deg - 90.0).to_radians(),
                    g.phi_g_deg.to_radians(),
                );
                let (sp, cp) = (pitch / 2.0).sin_cos();
                let (sy, cy) = (yaw / 2.0).sin_cos();
                (
                    154,
                    MavMessage::GIMBAL_DEVICE_ATTITUDE_STATUS(GIMBAL_DEVICE_ATTITUDE_STATUS_DATA {
                        time_boot_ms,
                        q: [
                            (cy * cp) as f32,
                            (-sy * sp) as f32,
                            (cy * sp) as f32,
                            (sy * cp) as f32,
                        ],
                        flags: GimbalDeviceFlags::GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME,
                        delta_yaw: yaw as f32,
                        delta_yaw_velocity: f32::NAN,
                        angular_velocity_x: f32::NAN,
                        angular_velocity_y: f32::NAN,
                        angular_velocity_z: f32::NAN,
                        ..Default::default()
                    }),
                )
            }
            CAMERA_SETTINGS_DATA::ID => {
                let (lo, hi) = s.hardware().rig.zoom.zoom_range();
                let level = if telemetry.sensor == alight_core::Sensor::Zoom && hi > lo {
                    (100.0 * (telemetry.zoom - lo) / (hi - lo)) as f32
                } else {
                    f32::NAN
                };
                (
                    CAMERA,
                    MavMessage::CAMERA_SETTINGS(CAMERA_SETTINGS_DATA {
                        time_boot_ms,
                        mode_id: CameraMode::CAMERA_MODE_VIDEO,
                        zoomLevel: level,
                        focusLevel: f32::NAN,
                        camera_device_id: 0,
                    }),
                )
            }
            _ => return None,
        })
    }
}

/// The turn to a direction `short_deg` away (the short way, wrapped) that ends inside the
/// travel `[min_deg, max_deg]` from `travel_deg` (where the gimbal stands in it, unwrapped), the
/// smallest of those; the short way when none does (the gimbal then stops at its limit).
fn turn_within(short_deg: f64, travel_deg: f64, min_deg: f64, max_deg: f64) -> f64 {
    [short_deg, short_deg - 360.0, short_deg + 360.0]
        .into_iter()
        .filter(|turn| (min_deg..=max_deg).contains(&(travel_deg + turn)))
        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap_or(short_deg)
}

#[cfg(test)]
mod tests {
    use super::turn_within;

    #[test]
    fn a_yaw_is_reached_inside_the_gimbals_travel() {
        // The short way where it fits.
        assert_eq!(turn_within(30.0, 10.0, -320.0, 320.0), 30.0);
        assert_eq!(turn_within(20.0, 170.0, -320.0, 320.0), 20.0);
        // At +320 (reported as -40), told -23 (17 the short way): +337 is past the stop, so
        // back 343.
        assert_eq!(turn_within(17.0, 320.0, -320.0, 320.0), -343.0);
        // At -315, told 30 (-15 the short way): -330 is past the stop, so on 345.
        assert_eq!(turn_within(-15.0, -315.0, -320.0, 320.0), 345.0);
        // Nowhere inside: the short way, to the stop.
        assert_eq!(turn_within(170.0, 0.0, -90.0, 90.0), 170.0);
    }
}
