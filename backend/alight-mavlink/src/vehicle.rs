//! [`MavlinkVehicle`]: the [`Vehicle`] trait on a MAVLink autopilot.
//!
//! Threads: a reader (every message into [`LinkState`], the heartbeat watchdog, reactions that
//! cannot wait for the loop) and a heartbeat sender at 1 Hz. The loop's thread sends its
//! commands itself: a send is one datagram or one short write, and a mode change waits at most
//! `command_ack_wait` for its COMMAND_ACK, within a control tick.
//!
//! alight sends velocity setpoints only when the loop does, once a tick: when alight stops (a
//! crash, a stalled loop), the setpoints stop and the autopilot's own timeout takes over
//! (ArduPilot GUIDED stops after 3 s without one, PX4 leaves OFFBOARD after COM_OF_LOSS_T).

use crate::config::{GimbalProtocol, MavlinkConfig, Precland, ZoomKind};
use crate::encode::{self, Targets};
use crate::link::{self, Receiver, RecvError, Sender};
use crate::modes::{Autopilot, FlightMode};
use crate::state::{ned_to_body, LinkState, Reaction};
use crate::video::VideoStream;
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::Sensor;
use alight_vehicle::{
    Frame, LandingTarget, Telemetry, Vehicle, VehicleCall, VehicleError, VehicleEvent,
};
use mavlink::common::{MavCmd, MavMessage, MavResult};
use mavlink::MessageData;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// The loop's clock.
pub type Clock = Arc<dyn Fn() -> Duration + Send + Sync>;

/// The telemetry streams alight asks for, and how often.
pub const STREAMS: [(u32, Duration); 6] = [
    (
        mavlink::common::ATTITUDE_DATA::ID,
        Duration::from_millis(20),
    ),
    (
        mavlink::common::LOCAL_POSITION_NED_DATA::ID,
        Duration::from_millis(50),
    ),
    (
        mavlink::common::GLOBAL_POSITION_INT_DATA::ID,
        Duration::from_millis(200),
    ),
    (
        mavlink::common::EXTENDED_SYS_STATE_DATA::ID,
        Duration::from_millis(500),
    ),
    (
        mavlink::common::RC_CHANNELS_DATA::ID,
        Duration::from_millis(100),
    ),
    (
        mavlink::common::GIMBAL_DEVICE_ATTITUDE_STATUS_DATA::ID,
        Duration::from_millis(50),
    ),
];

/// Why [`MavlinkVehicle::connect`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error("cannot open {endpoint}: {error}")]
    Open {
        endpoint: String,
        error: std::io::Error,
    },
    #[error(
        "no heartbeat from system {system} component {component} on {endpoint} within {waited:?} \
         (is the autopilot sending to this address, with these ids?)"
    )]
    NoHeartbeat {
        endpoint: String,
        system: u8,
        component: u8,
        waited: Duration,
    },
    #[error("cannot start the {0} thread: {1}")]
    Thread(&'static str, std::io::Error),
    #[error("video: {0}")]
    Video(#[from] alight_psdk::video::VideoError),
}

struct Shared {
    state: Mutex<Inner>,
    changed: Condvar,
    stop: AtomicBool,
}

struct Inner {
    link: LinkState,
    events: VecDeque<VehicleEvent>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Waits up to `within` (woken by each message the reader folds in) for `ready` to give
    /// a value; `None` at the deadline.
    fn wait_for<T>(
        &self,
        within: Duration,
        mut ready: impl FnMut(&Inner) -> Option<T>,
    ) -> Option<T> {
        let deadline = std::time::Instant::now() + within;
        let mut inner = self.lock();
        loop {
            if let Some(v) = ready(&inner) {
                return Some(v);
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return None;
            }
            inner = self
                .changed
                .wait_timeout(inner, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }
}

/// A MAVLink autopilot with a gimbal camera.
pub struct MavlinkVehicle {
    config: MavlinkConfig,
    sender: Arc<Sender>,
    shared: Arc<Shared>,
    clock: Clock,
    targets: Targets,
    video: Option<VideoStream>,
    threads: Vec<JoinHandle<()>>,
    /// The gimbal's rate command while it turns at one: the command, when it was last sent,
    /// and how often it is due again.
    gimbal_rate: Option<(GimbalCommand, Duration, Duration)>,
}

/// A gimbal rate is sent again this often while it lasts: autopilots time a rate target out
/// (ArduPilot's mount after 3 s without a command, PX4 too), so that a lost link does not leave
/// the camera turning, and the loop sends a command only when it changes.
pub const GIMBAL_RATE_REFRESH: Duration = Duration::from_secs(1);

fn targets(config: &MavlinkConfig) -> Targets {
    Targets {
        system: config.target_system,
        autopilot: config.target_component,
        gimbal: config.gimbal_component,
        gimbal_device: config.gimbal_device_id,
        camera: config.camera_component,
    }
}

impl MavlinkVehicle {
    /// Opens the link, starts the reader and the heartbeat, and waits for the autopilot's first
    /// heartbeat (up to `connect_timeout`: call it off async workers).
    pub fn connect(config: MavlinkConfig, clock: Clock) -> Result<Self, ConnectError> {
        let endpoint = config.endpoint.clone();
        let (sender, receiver) = link::open(&endpoint, config.system_id, config.component_id)
            .map_err(|error| ConnectError::Open {
                endpoint: endpoint.to_string(),
                error,
            })?;
        let sender = Arc::new(sender);
        let shared = Arc::new(Shared {
            state: Mutex::new(Inner {
                link: LinkState::new(&config),
                events: VecDeque::new(),
            }),
            changed: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let targets = targets(&config);
        let mut threads = Vec::new();
        {
            let (shared, sender, clock, config) = (
                shared.clone(),
                sender.clone(),
                clock.clone(),
                config.clone(),
            );
            threads.push(
                std::thread::Builder::new()
                    .name("mavlink-rx".into())
                    .spawn(move || read_loop(receiver, &sender, &shared, &clock, &config))
                    .map_err(|e| ConnectError::Thread("mavlink-rx", e))?,
            );
        }
        {
            let (shared, sender) = (shared.clone(), sender.clone());
            threads.push(
                std::thread::Builder::new()
                    .name("mavlink-heartbeat".into())
                    .spawn(move || heartbeat_loop(&sender, &shared))
                    .map_err(|e| ConnectError::Thread("mavlink-heartbeat", e))?,
            );
        }
        let video = match &config.video {
            Some(v) => Some(VideoStream::start(&v.streams[0], v.silence, clock.clone())?),
            None => {
                tracing::warn!(
                    "mavlink.toml has no [video]: no frames, so alight cannot see the pad"
                );
                None
            }
        };
        let vehicle = MavlinkVehicle {
            config,
            sender,
            shared,
            clock,
            targets,
            video,
            threads,
            gimbal_rate: None,
        };
        // The first heartbeat, or the deadline.
        let Some(autopilot) = vehicle
            .shared
            .wait_for(vehicle.config.connect_timeout, |i| {
                i.link.link_up().then_some(i.link.autopilot)
            })
        else {
            return Err(ConnectError::NoHeartbeat {
                endpoint: endpoint.to_string(),
                system: vehicle.config.target_system,
                component: vehicle.config.target_component,
                waited: vehicle.config.connect_timeout,
            });
        };
        tracing::info!(endpoint = %endpoint, autopilot = ?autopilot, "MAVLink autopilot connected");
        Ok(vehicle)
    }

    /// The flight mode of the newest heartbeat.
    pub fn flight_mode(&self) -> Option<FlightMode> {
        self.shared.lock().link.mode
    }

    fn autopilot(&self) -> Autopilot {
        // Known from the first heartbeat on (connect waits for it).
        self.shared
            .lock()
            .link
            .autopilot
            .unwrap_or(Autopilot::ArduPilot)
    }

    fn send(&self, message: &MavMessage) -> Result<(), VehicleError> {
        match self.sender.send(message) {
            Ok(true) => Ok(()),
            Ok(false) => Err(VehicleError::LinkLost),
            Err(e) => Err(VehicleError::Io(e.to_string())),
        }
    }

    fn require_link(&self) -> Result<(), VehicleError> {
        if self.shared.lock().link.link_up() {
            Ok(())
        } else {
            Err(VehicleError::LinkLost)
        }
    }

    /// Sends DO_SET_MODE for `mode` and waits up to `command_ack_wait` for the answer.
    /// `Ok(true)`: accepted; `Ok(false)`: no answer yet.
    fn switch_mode(&self, mode: FlightMode) -> Result<bool, VehicleError> {
        let autopilot = self.autopilot();
        let params = autopilot
            .set_mode_params(mode)
            .ok_or(VehicleError::Unsupported(
                "that flight mode on this autopilot",
            ))?;
        let asked = (self.clock)();
        self.send(&encode::set_mode(self.targets, params))?;
        self.shared
            .wait_for(self.config.command_ack_wait, |i| {
                match i.link.ack_since(MavCmd::MAV_CMD_DO_SET_MODE, asked)? {
                    MavResult::MAV_RESULT_ACCEPTED => Some(Ok(true)),
                    MavResult::MAV_RESULT_IN_PROGRESS => None,
                    other => Some(Err(VehicleError::Rejected {
                        what: "the mode change",
                        reason: format!("{} answered {other:?}", autopilot.name(mode)),
                    })),
                }
            })
            .unwrap_or(Ok(false))
    }

    /// Switches to GUIDED / OFFBOARD and holds authority once the autopilot accepts (or a
    /// heartbeat shows the mode). PX4 refuses OFFBOARD without a setpoint stream: a zero
    /// setpoint goes first (ArduPilot ignores it outside GUIDED).
    fn take_guided(&mut self, what: &'static str) -> Result<(), VehicleError> {
        self.send(&encode::velocity(
            self.targets,
            Velocity::ZERO,
            self.since_boot(),
        ))?;
        {
            let mut inner = self.shared.lock();
            inner.link.let_go();
            inner.link.pending_guided = true;
        }
        match self.switch_mode(FlightMode::Guided) {
            Ok(true) => {
                let now = (self.clock)();
                self.shared.lock().link.grant(FlightMode::Guided, now);
                Ok(())
            }
            // A heartbeat may show the switch; until then the loop asks again next tick.
            Ok(false) if self.shared.lock().link.holds_authority() => Ok(()),
            Ok(false) => Err(VehicleError::Timeout(what)),
            Err(e) => {
                self.shared.lock().link.let_go();
                Err(e)
            }
        }
    }

    fn since_boot(&self) -> Duration {
        (self.clock)()
    }

    /// Sends the gimbal's rate command again when it is due ([`MavlinkVehicle::gimbal`] says
    /// how often).
    fn refresh_gimbal_rate(&mut self) {
        let Some((command, sent, every)) = self.gimbal_rate else {
            return;
        };
        if (self.clock)().saturating_sub(sent) >= every {
            let _ = self.gimbal(command);
        }
    }
}

impl Drop for MavlinkVehicle {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.changed.notify_all();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

fn read_loop(
    mut receiver: Receiver,
    sender: &Sender,
    shared: &Shared,
    clock: &Clock,
    config: &MavlinkConfig,
) {
    let targets = targets(config);
    let mut events = Vec::new();
    let mut reactions = Vec::new();
    while !shared.stop.load(Ordering::SeqCst) {
        let received = receiver.recv();
        let now = clock();
        let mut inner = shared.lock();
        match received {
            Ok((header, message)) => {
                inner
                    .link
                    .apply(&header, &message, now, &mut events, &mut reactions);
                if let MavMessage::COMMAND_ACK(ack) = &message {
                    report_ack(ack, &mut events);
                }
            }
            Err(RecvError::Timeout) => {}
            Err(RecvError::Broken(e)) => {
                drop(inner);
                tracing::warn!(endpoint = %config.endpoint, error = %e, "MAVLink link broken; opening it again");
                sender.mark_down();
                receiver = loop {
                    if shared.stop.load(Ordering::SeqCst) {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(500));
                    let now = clock();
                    let mut inner = shared.lock();
                    inner.link.check(now, &mut events);
                    inner.events.extend(events.drain(..));
                    drop(inner);
                    match sender.reopen(&config.endpoint) {
                        Ok(r) => break r,
                        Err(e) => tracing::debug!(error = %e, "MAVLink link still down"),
                    }
                };
                continue;
            }
        }
        inner.link.check(now, &mut events);
        let release = inner.link.autopilot.map(|a| a.release(config.release_mode));
        for event in events.drain(..) {
            match &event {
                VehicleEvent::LinkLost => {
                    tracing::warn!("MAVLink: no heartbeat from the autopilot")
                }
                VehicleEvent::LinkRestored => {
                    tracing::info!("MAVLink: the autopilot's heartbeat is back")
                }
                VehicleEvent::AuthorityLost { reason } => {
                    tracing::warn!(reason, "MAVLink: authority lost")
                }
                _ => {}
            }
            inner.events.push_back(event);
        }
        drop(inner);
        shared.changed.notify_all();
        for reaction in reactions.drain(..) {
            let result = match reaction {
                Reaction::Release => release
                    .and_then(|mode| inner_autopilot(shared).and_then(|a| a.set_mode_params(mode)))
                    .map(|p| sender.send(&encode::set_mode(targets, p)).map(|_| ())),
                Reaction::RequestStreams => Some(STREAMS.iter().try_for_each(|&(id, every)| {
                    sender
                        .send(&encode::message_interval(targets, id, every))
                        .map(|_| ())
                })),
            };
            if let Some(Err(e)) = result {
                tracing::warn!(?reaction, error = %e, "MAVLink send failed");
            }
        }
    }
}

fn inner_autopilot(shared: &Shared) -> Option<Autopilot> {
    shared.lock().link.autopilot
}

/// A refused command the loop sent becomes a `CommandFailed` event; mode changes are answered
/// to their caller, and a refused stream request only logged (the autopilot may lack it).
fn report_ack(ack: &mavlink::common::COMMAND_ACK_DATA, events: &mut Vec<VehicleEvent>) {
    if matches!(
        ack.result,
        MavResult::MAV_RESULT_ACCEPTED | MavResult::MAV_RESULT_IN_PROGRESS
    ) {
        return;
    }
    let call = match ack.command {
        MavCmd::MAV_CMD_DO_SET_MODE => return,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => {
            tracing::info!(result = ?ack.result, "MAVLink: a telemetry stream request was refused");
            return;
        }
        MavCmd::MAV_CMD_NAV_LAND => VehicleCall::StartLanding,
        MavCmd::MAV_CMD_DO_MOUNT_CONTROL => VehicleCall::Gimbal,
        MavCmd::MAV_CMD_SET_CAMERA_ZOOM => VehicleCall::Zoom,
        MavCmd::MAV_CMD_VIDEO_START_STREAMING => VehicleCall::SetStream,
        _ => return,
    };
    events.push(VehicleEvent::CommandFailed {
        call,
        error: format!("{:?} answered {:?}", ack.command, ack.result),
    });
}

fn heartbeat_loop(sender: &Sender, shared: &Shared) {
    let beat = encode::heartbeat();
    let mut inner = shared.lock();
    while !shared.stop.load(Ordering::SeqCst) {
        drop(inner);
        if let Err(e) = sender.send(&beat) {
            tracing::debug!(error = %e, "MAVLink heartbeat not sent");
        }
        inner = shared.lock();
        // Wakes early on stop (Drop notifies).
        inner = shared
            .changed
            .wait_timeout_while(inner, Duration::from_secs(1), |_| {
                !shared.stop.load(Ordering::SeqCst)
            })
            .unwrap_or_else(|e| e.into_inner())
            .0;
    }
}

/// The autopilot keeps its own time: telemetry is stamped by the clock given to `connect`.
impl alight_vehicle::VehicleClock for MavlinkVehicle {
    fn advance(&mut self, _dt: Duration) {}
}

impl Vehicle for MavlinkVehicle {
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        let inner = self.shared.lock();
        if !inner.link.link_up() {
            return Err(VehicleError::LinkLost);
        }
        inner
            .link
            .telemetry()
            .ok_or(VehicleError::Timeout("ATTITUDE telemetry"))
    }

    fn latest_frame(&mut self) -> Option<Frame> {
        let video = self.video.as_ref()?;
        let (gimbal, zoom) = {
            let inner = self.shared.lock();
            (inner.link.gimbal, inner.link.zoom_factor())
        };
        video.latest(gimbal, zoom)
    }

    fn poll_event(&mut self) -> Option<VehicleEvent> {
        self.shared.lock().events.pop_front()
    }

    fn obtain_authority(&mut self) -> Result<(), VehicleError> {
        self.require_link()?;
        if self.shared.lock().link.holds_authority() {
            return Ok(());
        }
        self.take_guided("the switch to GUIDED / OFFBOARD")
    }

    fn release_authority(&mut self) -> Result<(), VehicleError> {
        let (landing, landed_in_guided) = {
            let mut inner = self.shared.lock();
            let landing = inner.link.landing();
            let landed_in_guided = inner.link.touching_down() && inner.link.landed_armed();
            inner.link.let_go();
            (landing, landed_in_guided)
        };
        if landing {
            // The autopilot's landing goes on: it ends on the ground.
            return Ok(());
        }
        self.require_link()?;
        if landed_in_guided {
            // Down in GUIDED: LAND disarms a landed aircraft at once (ArduCopter; PX4 disarms
            // a landed one on its own), where LOITER would idle its motors on the ground.
            return self.switch_mode(FlightMode::Land).map(|_| ());
        }
        let _ = self.send(&encode::velocity(
            self.targets,
            Velocity::ZERO,
            self.since_boot(),
        ));
        let mode = self.autopilot().release(self.config.release_mode);
        self.switch_mode(mode).map(|_| ())
    }

    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError> {
        let (holds, landing, up) = {
            let inner = self.shared.lock();
            (
                inner.link.holds_authority(),
                inner.link.landing(),
                inner.link.link_up(),
            )
        };
        if !up {
            return Err(VehicleError::LinkLost);
        }
        if !holds {
            return Err(VehicleError::NoAuthority);
        }
        // Once per control tick, as the setpoints are.
        self.refresh_gimbal_rate();
        if landing {
            // LAND flies the descent; a setpoint would be ignored, or worse taken for GUIDED.
            return Ok(());
        }
        self.send(&encode::velocity(self.targets, velocity, self.since_boot()))
    }

    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError> {
        // Whatever follows, the rate before this command ends here.
        self.gimbal_rate = None;
        let (now, v2, known) = {
            let inner = self.shared.lock();
            (
                inner.link.gimbal,
                inner.link.gimbal_v2,
                inner.link.gimbal_known,
            )
        };
        // Angles are absolute on the wire: a relative move, or the mount's angle for a hold or
        // a speed, is computed from where the gimbal points, which must have been reported.
        // (Before that, `Hold` holds by sending nothing; a first version sent the placeholder's
        // nadir as the mount's hold and turned the camera away from the pad at start-up.)
        if !known {
            match command {
                GimbalCommand::Hold => return Ok(()),
                GimbalCommand::Down => {}
                GimbalCommand::Speed { .. }
                    if v2 || self.config.gimbal_protocol == GimbalProtocol::V2 => {}
                _ => return Err(VehicleError::Timeout(
                    "the gimbal's attitude (GIMBAL_DEVICE_ATTITUDE_STATUS or MOUNT_ORIENTATION)",
                )),
            }
        }
        // A rate is sent again while it lasts: every GIMBAL_RATE_REFRESH as a rate (protocol
        // v2), every control tick as the mount's angle a lead ahead (the mount takes angles
        // only, so a rate sent once would move it by the lead and stop).
        let (message, every) = match (self.config.gimbal_protocol, v2) {
            (GimbalProtocol::V2, _) | (GimbalProtocol::Auto, true) => (
                encode::gimbal_v2(self.targets, command, now),
                GIMBAL_RATE_REFRESH,
            ),
            (GimbalProtocol::Mount, _) | (GimbalProtocol::Auto, false) => (
                encode::gimbal_mount(self.targets, command, now, self.config.mount_rate_lead),
                Duration::ZERO,
            ),
        };
        let turning = matches!(command, GimbalCommand::Speed { pan_dps, tilt_dps }
            if pan_dps != 0.0 || tilt_dps != 0.0);
        self.gimbal_rate = turning.then(|| (command, (self.clock)(), every));
        self.send(&message)
    }

    /// A camera that streams each sensor separately (`[video.wide]` and the like): the stream
    /// shown stops (MAV_CMD_VIDEO_STOP_STREAMING), the other starts
    /// (MAV_CMD_VIDEO_START_STREAMING) and its URL is opened; the old stream's reader and
    /// decoder end off the caller's thread. A camera with one stream shows one sensor.
    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError> {
        let shown = self.shared.lock().link.sensor();
        if sensor == shown {
            return Ok(());
        }
        let unsupported = VehicleError::Unsupported(
            "switching to a sensor mavlink.toml gives no stream of ([video.wide], [video.zoom], [video.ir])",
        );
        let Some(video) = &self.config.video else {
            return Err(unsupported);
        };
        let (Some(from), Some(to)) = (video.stream(shown), video.stream(sensor)) else {
            return Err(unsupported);
        };
        self.require_link()?;
        self.send(&encode::video_streaming(
            self.targets,
            from.stream_id,
            false,
        ))?;
        self.send(&encode::video_streaming(self.targets, to.stream_id, true))?;
        let stream = VideoStream::start(to, video.silence, self.clock.clone())
            .map_err(|e| VehicleError::Io(format!("the {} stream: {e}", sensor.as_str())))?;
        if let Some(old) = self.video.replace(stream) {
            let _ = std::thread::Builder::new()
                .name("mavlink-video-end".into())
                .spawn(move || drop(old));
        }
        self.shared.lock().link.show(sensor);
        tracing::info!(sensor = sensor.as_str(), url = %to.url, "camera stream switched");
        Ok(())
    }

    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError> {
        if self.config.zoom == ZoomKind::None {
            return Ok(());
        }
        match encode::zoom(self.targets, action) {
            Some(m) => self.send(&m),
            None => Ok(()),
        }
    }

    fn start_landing(&mut self) -> Result<(), VehicleError> {
        self.require_link()?;
        if !self.shared.lock().link.holds_authority() {
            return Err(VehicleError::NoAuthority);
        }
        if self.config.precland == Precland::Alight {
            // The commit flies on in GUIDED: the loop's setpoints take the aircraft down, the
            // land detector says when it is there, and the release then disarms it.
            self.shared.lock().link.set_touchdown(true);
            return Ok(());
        }
        self.send(&encode::land(self.targets))?;
        let now = (self.clock)();
        self.shared.lock().link.grant(FlightMode::Land, now);
        Ok(())
    }

    fn confirm_landing(&mut self) -> Result<(), VehicleError> {
        // MAVLink autopilots land without asking (no LandingConfirmationNeeded).
        Ok(())
    }

    fn landing_target(&mut self, target: &LandingTarget) -> Result<(), VehicleError> {
        if self.config.precland != Precland::Autopilot {
            return Ok(());
        }
        let attitude = {
            let inner = self.shared.lock();
            if !inner.link.link_up() {
                return Err(VehicleError::LinkLost);
            }
            inner.link.attitude_at(target.captured_at)
        };
        // No attitude near the capture (a telemetry gap): the angles would be guesses.
        let Some(q) = attitude else { return Ok(()) };
        match encode::landing_target(ned_to_body(q, target.ray_ned), target.captured_at) {
            Some(m) => self.send(&m),
            None => Ok(()),
        }
    }

    fn cancel_landing(&mut self) -> Result<(), VehicleError> {
        self.require_link()?;
        {
            let mut inner = self.shared.lock();
            if inner.link.touching_down() {
                // Still in GUIDED: the loop's next setpoint (a hover on abort) stops the descent.
                inner.link.set_touchdown(false);
                return Ok(());
            }
        }
        self.take_guided("the switch back to GUIDED / OFFBOARD")
    }
}
