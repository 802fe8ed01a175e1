//! The control loop's tick: telemetry and events in, safety monitors, the policy, commands out.
//!
//! The loop is paced from outside: the simulator runner calls [`ControlLoop::tick`] once per
//! simulated control period, the service once per wall-clock period. Time is passed in; the
//! loop never reads a clock and never blocks beyond the vehicle's own (prompt) calls.
//!
//! Safety, in the order it is applied each tick:
//! - a pilot stick deflection over the threshold while armed aborts at once (reason
//!   `pilot_override`);
//! - the vehicle's `AuthorityLost` event aborts (reason `authority_lost`);
//! - telemetry or frames older than the staleness limit while armed, a lost link, or a vehicle
//!   call that failed on the previous tick make the observation `inputs_stale`: the loop sends
//!   zero velocity and holds the gimbal whatever the policy asks, until the inputs return;
//! - leaving autonomy (abort, landed, idle) cancels a flight-controller landing still in the
//!   air (abort during Commit), sends zero velocity and releases authority at once, leaving the
//!   aircraft hovering, and only then stops the zoom and resets the gimbal to nadir;
//! - a payload command the vehicle failed to carry out (`CommandFailed`) is a [`Fault`].
//!
//! Vehicle errors never panic: each becomes a [`Fault`] in the tick's record.

use crate::detection::{
    frame_pixel_deg, model_px_per_frame_px, pad_side, to_pad_detection, Detected, FrameMeta,
};
use crate::history::{Pose, PoseHistory};
use crate::record::{
    AbortReason, Angles, CommandRecord, DetectionRecord, EstimateRecord, Fault, LoopEvent,
    PolicyStep, TagRecord, TickRecord, VehicleRecord,
};
use alight_core::angle::wrap_deg;
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::estimate::{EstimateUpdate, PadEstimate, PadEstimator, RayObservation};
use alight_core::geometry::{
    direction_of_ray, offset_of_ray, pixel_of_offset, ray_level_frame, turn_ray,
};
use alight_core::observation::{GroundOffset, GroundVelocity};
use alight_core::policy::guards::{gimbal_down, present_detection};
use alight_core::policy::Policy;
use alight_core::{CameraRig, GimbalAngles, Mode, Observation, PadDetection, PadLayout};
use alight_core::{PolicyParams, Sensor};
use alight_vehicle::{
    Frame, FrameStamp, LandingTarget, Telemetry, Vehicle, VehicleCall, VehicleError, VehicleEvent,
};
use std::time::Duration;

/// Everything the loop needs, validated by the caller (`alight-config`).
#[derive(Debug, Clone)]
pub struct LoopConfig {
    pub policy: PolicyParams,
    pub camera: CameraRig,
    /// The pad to land on; only its tags are followed.
    pub pad: PadLayout,
    /// Telemetry or frames older than this while armed: hold position and raise a fault
    /// (500 ms by default).
    pub staleness_limit: Duration,
    /// A stick deflection above this fraction of full range, [0, 1], takes autonomy away at
    /// once (SPEC §6: 0.10).
    pub pilot_override_fraction: f64,
    /// The capture-to-arrival delay assumed for frames stamped on arrival
    /// ([`FrameStamp::Arrival`]): their capture is estimated as the arrival minus this.
    pub liveview_latency: Duration,
}

impl LoopConfig {
    /// The defaults: staleness 500 ms, and pilot override 0.10 (SPEC §6: over 10 % of the
    /// stick's range).
    pub fn new(policy: PolicyParams, camera: CameraRig, pad: PadLayout) -> Self {
        LoopConfig {
            policy,
            camera,
            pad,
            staleness_limit: Duration::from_millis(500),
            pilot_override_fraction: 0.10,
            liveview_latency: Duration::from_millis(250),
        }
    }
}

/// The operator's requests for one tick.
#[derive(Debug, Clone, Default)]
pub struct OperatorInput {
    /// Start the landing (from Idle, Aborted or Landed).
    pub arm: bool,
    /// End autonomy for this reason: hover, authority released.
    pub abort: Option<AbortReason>,
    /// Follow this pad from now on; during a landing, restart from Static Search.
    pub select_pad: Option<PadLayout>,
}

/// The current detection of the selected pad, as seen at its capture.
#[derive(Debug, Clone)]
struct Current {
    detection: PadDetection,
    tags: Vec<TagRecord>,
    /// The gimbal pointing the detection's angles were computed with.
    gimbal: GimbalAngles,
    /// The heading at capture, from the telemetry history (none before any telemetry).
    heading_deg: Option<f64>,
    /// The pad estimator took this detection: the policy reads the estimate, not the frame's
    /// direction carried through rotations.
    estimated: bool,
}

/// An estimate more uncertain than this, degrees (1 sigma), does not tell the detector where
/// to expect the pad: it would pick among copies of the pad on a guess.
pub const EXPECTATION_MAX_SIGMA_DEG: f64 = 3.0;

/// `Down` is sent again after this while the gimbal does not read down.
const DOWN_RESEND_AFTER: Duration = Duration::from_secs(1);

/// Telemetry kept behind the newest sample, beyond the oldest capture a present detection can
/// have (`detection_max_age` plus the live view's latency).
const HISTORY_MARGIN: Duration = Duration::from_secs(1);

/// One control loop: owns the policy, the camera rig, the selected pad, the safety monitors and
/// the last detection. One owner calls [`ControlLoop::tick`].
pub struct ControlLoop {
    cfg: LoopConfig,
    policy: Policy,
    mode: Mode,
    current: Option<Current>,
    /// The capture time of the newest frame examined for the selected pad, found or not.
    examined_until: Option<Duration>,
    telemetry: Option<Telemetry>,
    /// Gimbal, heading and zoom over the last seconds, to place frames at their capture.
    history: PoseHistory,
    /// The pad's direction from the detections taken and the aircraft's motion since.
    estimator: PadEstimator,
    /// What the estimator did with this tick's detection.
    estimate_update: Option<EstimateUpdate>,
    newest_frame_at: Option<Duration>,
    armed_at: Option<Duration>,
    authority: bool,
    link: bool,
    conditions: Vec<Fault>,
    /// A vehicle call failed on the previous tick: hold position this tick.
    hold_next: bool,
    sent_gimbal: Option<GimbalCommand>,
    /// When (telemetry clock) `sent_gimbal` was sent.
    gimbal_sent_at: Option<Duration>,
    /// The zoom action last sent; `None` when unknown (the link was lost since).
    sent_zoom: Option<ZoomAction>,
    requested_stream: Option<Sensor>,
    landing_started: bool,
    confirmation_pending: bool,
    /// The last tick took a new detection of the selected pad.
    took_detection: bool,
    /// The detection taken this tick, for [`Vehicle::landing_target`].
    landing_target: Option<LandingTarget>,
    /// Why the last landing was aborted.
    abort_reason: Option<AbortReason>,
}

/// The faults and events a tick collects as it goes.
struct TickLog {
    events: Vec<LoopEvent>,
    faults: Vec<Fault>,
}

impl TickLog {
    /// Record a failed vehicle call.
    fn call(&mut self, call: VehicleCall, result: Result<(), VehicleError>) -> bool {
        match result {
            Ok(()) => true,
            Err(e) => {
                self.faults.push(Fault::Vehicle {
                    call,
                    error: e.to_string(),
                });
                false
            }
        }
    }
}

impl ControlLoop {
    pub fn new(cfg: LoopConfig) -> Self {
        let policy = Policy::for_pad(cfg.policy, &cfg.camera, &cfg.pad);
        let history = PoseHistory::new(
            cfg.policy.timeouts.detection_max_age + cfg.liveview_latency + HISTORY_MARGIN,
        );
        let estimator = PadEstimator::new(cfg.policy.estimator);
        ControlLoop {
            cfg,
            policy,
            estimator,
            estimate_update: None,
            mode: Mode::Idle,
            current: None,
            examined_until: None,
            telemetry: None,
            history,
            newest_frame_at: None,
            armed_at: None,
            authority: false,
            link: true,
            conditions: Vec::new(),
            hold_next: false,
            sent_gimbal: None,
            gimbal_sent_at: None,
            sent_zoom: Some(ZoomAction::Stop),
            requested_stream: None,
            landing_started: false,
            confirmation_pending: false,
            took_detection: false,
            landing_target: None,
            abort_reason: None,
        }
    }

    /// The mode after the last tick.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The selected pad.
    pub fn pad(&self) -> &PadLayout {
        &self.cfg.pad
    }

    pub fn config(&self) -> &LoopConfig {
        &self.cfg
    }

    /// The policy the loop steps (for the selected pad).
    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// Whether the last tick took a new detection of the selected pad: its command is the first
    /// computed from that frame (the service measures frame-to-command latency on such ticks).
    /// False when the tick had no result, or one for another pad, a failed run, a frame without
    /// the pad, or a frame older than the current detection.
    pub fn took_new_detection(&self) -> bool {
        self.took_detection
    }

    /// One control tick at `now` (the loop's clock, the same one frames and telemetry use).
    ///
    /// `detection` is a detector result that arrived since the last tick (results for another
    /// pad than the selected one are ignored); `newest_frame_at` the capture time of the newest
    /// frame the runner received from the vehicle, for the frame staleness monitor.
    pub fn tick(
        &mut self,
        vehicle: &mut dyn Vehicle,
        now: Duration,
        detection: Option<&Detected>,
        newest_frame_at: Option<Duration>,
        operator: OperatorInput,
    ) -> TickRecord {
        let mut log = TickLog {
            events: Vec::new(),
            faults: Vec::new(),
        };
        let mut arm = operator.arm;
        let mut abort_reason = operator.abort;

        let restarted = operator.select_pad.is_some();
        if let Some(pad) = operator.select_pad {
            // An active landing restarts from Static Search, armed again this tick.
            arm |= self.select_pad(vehicle, pad, &mut log);
        }

        self.read_vehicle(vehicle, &mut log, &mut abort_reason);
        self.estimate_update = None;
        self.took_detection = self.take_detection(detection, &mut log);
        if let Some(target) = self.landing_target.take() {
            if self.mode.is_active() {
                log.call(VehicleCall::LandingTarget, vehicle.landing_target(&target));
            }
        }
        if let Some(t) = newest_frame_at {
            self.newest_frame_at = Some(self.newest_frame_at.map_or(t, |old| old.max(t)));
        }

        self.monitor(now, &mut log, &mut abort_reason);
        let hold = !self.conditions.is_empty() || self.hold_next;

        // Read once a tick: the policy's detection and the tick's record both show it.
        let estimate = self.estimate_now();
        let observation = self.observation(arm, abort_reason.is_some(), hold, estimate);
        let command = self.policy.step(&observation, now);
        if let Some(reason) = abort_reason {
            log.events.push(LoopEvent::Abort { reason });
            self.abort_reason = Some(reason);
        }

        let previous = self.mode;
        if command.mode != previous {
            log.events.push(LoopEvent::ModeChanged {
                from: previous,
                to: command.mode,
            });
            if !previous.is_active() && command.mode.is_active() {
                if operator.arm {
                    log.events.push(LoopEvent::Armed);
                }
                self.armed_at = Some(now);
                self.landing_started = false;
                self.confirmation_pending = false;
            }
        }
        self.mode = command.mode;

        let before = log.faults.len();
        let mut sent = CommandRecord::idle();
        if command.authority {
            self.fly(vehicle, &command, hold, &mut sent, &mut log);
        } else if self.authority || previous.is_active() {
            self.exit_autonomy(vehicle, &mut sent, &mut log);
        }
        self.hold_next = log.faults.len() > before;

        let step = PolicyStep {
            now,
            restarted,
            observation,
            command,
        };
        self.record(step, estimate, sent, log)
    }

    /// Read telemetry and drain the vehicle's events.
    fn read_vehicle(
        &mut self,
        vehicle: &mut dyn Vehicle,
        log: &mut TickLog,
        abort_reason: &mut Option<AbortReason>,
    ) {
        match vehicle.telemetry() {
            Ok(t) => {
                self.history.push(Pose::of(&t));
                self.telemetry = Some(t);
            }
            Err(e) => {
                if e == VehicleError::LinkLost && self.link {
                    self.lose_link(log);
                }
                log.faults.push(Fault::Vehicle {
                    call: VehicleCall::Telemetry,
                    error: e.to_string(),
                });
            }
        }
        while let Some(event) = vehicle.poll_event() {
            match event {
                VehicleEvent::AuthorityLost { reason } => {
                    self.authority = false;
                    log.events.push(LoopEvent::AuthorityLost { reason });
                    if self.mode.is_active() {
                        *abort_reason = Some(AbortReason::AuthorityLost);
                    }
                }
                VehicleEvent::LinkLost => self.lose_link(log),
                VehicleEvent::LinkRestored => {
                    if !self.link {
                        log.events.push(LoopEvent::LinkRestored);
                    }
                    self.link = true;
                    self.forget_sent();
                }
                VehicleEvent::LandingConfirmationNeeded => self.confirmation_pending = true,
                VehicleEvent::CommandFailed { call, error } => {
                    log.faults.push(Fault::Vehicle { call, error });
                }
            }
        }
    }

    /// Keep a new detection of the selected pad (never replace a newer one with an older one),
    /// placed at its frame's capture ([`ControlLoop::place`]). Returns whether it was kept.
    /// Every frame examined for the selected pad, with or without it, advances
    /// `examined_until`.
    fn take_detection(&mut self, detection: Option<&Detected>, log: &mut TickLog) -> bool {
        let Some(d) = detection else { return false };
        if d.pad_id != self.cfg.pad.id {
            return false;
        }
        let found = match &d.result {
            Ok(found) => found,
            Err(e) => {
                log.faults.push(Fault::Detector {
                    error: e.to_string(),
                });
                return false;
            }
        };
        let (meta, pose) = self.place(&d.meta);
        self.examined_until = Some(
            self.examined_until
                .map_or(meta.captured_at, |t| t.max(meta.captured_at)),
        );
        let Some((detection, tags)) = to_pad_detection(&self.cfg.camera, &meta, found) else {
            return false;
        };
        let newer = self
            .current
            .as_ref()
            .is_none_or(|c| c.detection.captured_at <= detection.captured_at);
        if !newer {
            return false;
        }
        let estimated = match pose {
            Some(p) => {
                let ray = ray_level_frame(meta.gimbal, detection.offset);
                let ray_ned = turn_ray(&ray, -p.heading_deg);
                self.landing_target = Some(LandingTarget {
                    captured_at: meta.captured_at,
                    ray_ned: [ray_ned.x, ray_ned.y, ray_ned.z],
                });
                let center_sigma_px = self.cfg.policy.estimator.center_sigma_px;
                let update = self.estimator.update(&RayObservation {
                    captured_at: meta.captured_at,
                    ray_ned,
                    odometry_ned_m: p.odometry_ned_m.into(),
                    sigma_deg: center_sigma_px * frame_pixel_deg(&self.cfg.camera, &meta),
                    side: found
                        .pad
                        .as_ref()
                        .and_then(|pad| pad_side(&self.cfg.camera, &meta, pad, center_sigma_px)),
                });
                self.estimate_update = Some(update);
                if let EstimateUpdate::Rejected { .. } = update {
                    // A jump no motion explains: as if the frame had not shown the pad.
                    self.landing_target = None;
                    return false;
                }
                update.taken()
            }
            None => false,
        };
        self.current = Some(Current {
            detection,
            tags,
            gimbal: meta.gimbal,
            heading_deg: pose.map(|p| p.heading_deg),
            estimated,
        });
        true
    }

    /// Where the pad estimator expects the pad in `frame`, pixels of the frame: for the
    /// detector to take the copy of the pad there, and so never to hand over a decoy while the
    /// pad is in view. Read at the frame's capture (placed as [`ControlLoop::place`] places it).
    /// `None` while the current detection is not part of an estimate, the estimate is more
    /// uncertain than [`EXPECTATION_MAX_SIGMA_DEG`], or the pad would be outside the frame.
    pub fn expected_pad_px(&self, frame: &Frame) -> Option<[f64; 2]> {
        self.current.as_ref().filter(|c| c.estimated)?;
        let (meta, pose) = self.place(&FrameMeta::of(frame));
        let pose = pose?;
        let e = self
            .estimator
            .estimate(meta.captured_at, pose.odometry_ned_m.into())?;
        if e.sigma_deg > EXPECTATION_MAX_SIGMA_DEG {
            return None;
        }
        let offset = offset_of_ray(meta.gimbal, &turn_ray(&e.ray_ned, pose.heading_deg))?;
        let model = self.cfg.camera.sensor(meta.sensor);
        let (u, v) = pixel_of_offset(model, model.clamp_zoom(meta.zoom), offset);
        let [sx, sy] = model_px_per_frame_px(&self.cfg.camera, &meta);
        let px = [u / sx, v / sy];
        let inside = (0.0..f64::from(meta.width)).contains(&px[0])
            && (0.0..f64::from(meta.height)).contains(&px[1]);
        inside.then_some(px)
    }

    /// The estimate now (at the newest telemetry sample), while the current detection is part
    /// of it.
    fn estimate_now(&self) -> Option<PadEstimate> {
        let now = self.history.newest()?;
        self.current.as_ref().filter(|c| c.estimated)?;
        self.estimator.estimate(now.time, now.odometry_ned_m.into())
    }

    /// A frame's metadata at its capture, and the telemetry's pointing there. A frame stamped
    /// on arrival was captured `liveview_latency` earlier: its gimbal and zoom are read from the
    /// telemetry history at that instant (kept as stamped while there is no history). A frame
    /// stamped at capture keeps its own gimbal and zoom.
    fn place(&self, meta: &FrameMeta) -> (FrameMeta, Option<Pose>) {
        let captured_at = match meta.stamp {
            FrameStamp::Capture => meta.captured_at,
            FrameStamp::Arrival => meta.captured_at.saturating_sub(self.cfg.liveview_latency),
        };
        let pose = self.history.at(captured_at);
        let mut placed = FrameMeta {
            captured_at,
            stamp: FrameStamp::Capture,
            ..*meta
        };
        if let (FrameStamp::Arrival, Some(p)) = (meta.stamp, pose) {
            placed.gimbal = p.gimbal;
            if p.sensor == meta.sensor && meta.sensor == Sensor::Zoom {
                placed.zoom = p.zoom;
            }
        }
        (placed, pose)
    }

    /// The current detection carried from its capture to now, so the policy's offsets are from
    /// the camera axis of now. Its direction is the pad estimator's, read in the heading and
    /// camera axis of now, when the estimator took it; otherwise the frame's, carried through
    /// the aircraft's turn and the gimbal's move since ([`PadDetection::carried`]). As seen at
    /// capture while there is no telemetry. `estimate`: [`ControlLoop::estimate_now`].
    fn carried(&self, estimate: Option<PadEstimate>) -> Option<PadDetection> {
        let c = self.current.as_ref()?;
        let now = self.history.newest();
        if let (Some(e), Some(now), Some(then)) = (estimate, now, c.heading_deg) {
            let ray = turn_ray(&e.ray_ned, now.heading_deg);
            let (phi_deg, theta_deg) = direction_of_ray(&ray);
            let carried =
                c.detection
                    .carried(c.gimbal, wrap_deg(now.heading_deg - then), now.gimbal);
            // North-east to the heading's frame of now, as the ray.
            let along_heading =
                |north: f64, east: f64| turn_ray(&[north, east, 0.0].into(), now.heading_deg);
            let ground = e.ground.map(|g| {
                let along = along_heading(g.north_m, g.east_m);
                GroundOffset {
                    forward_m: along.x,
                    right_m: along.y,
                    sigma_m: g.sigma_m,
                }
            });
            let own = self
                .telemetry
                .as_ref()
                .map_or([0.0; 3], |t| t.velocity_ned_mps);
            let pad_velocity = e.pad_velocity.map(|w| {
                let along = along_heading(w.north_mps, w.east_mps);
                GroundVelocity {
                    forward_mps: along.x,
                    right_mps: along.y,
                    sigma_mps: w.sigma_mps,
                    moving: w.moving(),
                    relative_speed_mps: (own[0] - w.north_mps).hypot(own[1] - w.east_mps),
                }
            });
            return Some(PadDetection {
                offset: offset_of_ray(now.gimbal, &ray).unwrap_or(carried.offset),
                phi_deg,
                theta_deg,
                estimate_sigma_deg: Some(e.sigma_deg),
                ground,
                height_m: e.height_m,
                pad_velocity,
                ..carried
            });
        }
        Some(match (c.heading_deg, now) {
            (Some(then), Some(now)) => {
                c.detection
                    .carried(c.gimbal, wrap_deg(now.heading_deg - then), now.gimbal)
            }
            _ => c.detection.clone(),
        })
    }

    fn observation(
        &self,
        arm: bool,
        abort: bool,
        hold: bool,
        estimate: Option<PadEstimate>,
    ) -> Observation {
        let t = self.telemetry.as_ref();
        Observation {
            detection: self.carried(estimate),
            examined_until: self.examined_until,
            gimbal: t.map(|t| t.gimbal).unwrap_or_default(),
            zoom: t.map_or(1.0, |t| self.cfg.camera.sensor(t.sensor).clamp_zoom(t.zoom)),
            sensor: t.map(|t| t.sensor),
            on_ground: t.is_some_and(|t| t.flight_status.on_ground()),
            arm_requested: arm,
            abort_requested: abort,
            inputs_stale: hold,
        }
    }

    /// Send an active mode's command. While `hold`, velocity is zero and the gimbal holds.
    fn fly(
        &mut self,
        vehicle: &mut dyn Vehicle,
        command: &alight_core::Command,
        hold: bool,
        sent: &mut CommandRecord,
        log: &mut TickLog,
    ) {
        if !self.authority {
            if log.call(VehicleCall::ObtainAuthority, vehicle.obtain_authority()) {
                self.authority = true;
                log.events.push(LoopEvent::AuthorityObtained);
            } else {
                return;
            }
        }
        let velocity = if hold {
            Velocity::ZERO
        } else {
            command.velocity
        };
        match vehicle.send_velocity(velocity) {
            Ok(()) => *sent = CommandRecord::with_velocity(velocity),
            Err(e) => {
                if e == VehicleError::NoAuthority {
                    self.authority = false;
                }
                log.call(VehicleCall::SendVelocity, Err(e));
            }
        }
        let gimbal = if hold {
            GimbalCommand::Hold
        } else {
            command.gimbal
        };
        self.send_gimbal(vehicle, gimbal, sent, log);
        let zoom = if hold { ZoomAction::None } else { command.zoom };
        self.send_zoom(vehicle, zoom, sent, log);

        if let Some(switch) = command.stream.filter(|_| !hold) {
            let streaming = self.telemetry.as_ref().map(|t| t.sensor);
            if streaming == Some(switch.to) {
                // Back to the sensor that streams while a switch away from it is still pending
                // (or being retried by the vehicle): cancel that switch.
                if self.requested_stream.take().is_some() {
                    log.call(VehicleCall::SetStream, vehicle.set_stream(switch.to));
                }
            } else if self.requested_stream != Some(switch.to)
                && log.call(VehicleCall::SetStream, vehicle.set_stream(switch.to))
            {
                self.requested_stream = Some(switch.to);
                sent.stream = Some(switch.to);
                log.events
                    .push(LoopEvent::StreamRequested { sensor: switch.to });
            }
        }
        if command.land
            && !self.landing_started
            && log.call(VehicleCall::StartLanding, vehicle.start_landing())
        {
            self.landing_started = true;
            sent.land = true;
            log.events.push(LoopEvent::LandingStarted);
        }
        if self.confirmation_pending && self.landing_started {
            self.confirmation_pending = false;
            if log.call(VehicleCall::ConfirmLanding, vehicle.confirm_landing()) {
                log.events.push(LoopEvent::LandingConfirmed);
            }
        }
    }

    /// The link is down (a failed call or the vehicle's event said so): logged once, and what
    /// was sent is forgotten ([`ControlLoop::forget_sent`]).
    fn lose_link(&mut self, log: &mut TickLog) {
        if self.link {
            log.events.push(LoopEvent::LinkLost);
        }
        self.link = false;
        self.forget_sent();
    }

    /// The link was lost, or is back: what was sent since it went quiet may never have arrived
    /// (over UDP a send succeeds until the heartbeat's timeout tells the loss), so the gimbal
    /// and zoom commands are sent again, changed or not. A gimbal speed the aircraft
    /// never saw stopped would otherwise turn on through the loss and after it.
    fn forget_sent(&mut self) {
        self.sent_gimbal = None;
        self.sent_zoom = None;
    }

    /// Gimbal commands are sent when they change (a relative move is sent once per new value,
    /// so a detection is not acted on twice). `Down` is sent again, at most every
    /// [`DOWN_RESEND_AFTER`], while the telemetry says the gimbal is not down: its yaw reading
    /// drifts against the aircraft's during a long descent, and the policy's "gimbal down"
    /// guard reads that reading.
    fn send_gimbal(
        &mut self,
        vehicle: &mut dyn Vehicle,
        gimbal: GimbalCommand,
        sent: &mut CommandRecord,
        log: &mut TickLog,
    ) {
        let clock = self.telemetry.as_ref().map(|t| t.time);
        let not_down = self
            .telemetry
            .as_ref()
            .is_some_and(|t| !gimbal_down(&t.gimbal, &self.cfg.policy.thresholds));
        let again = gimbal == GimbalCommand::Down
            && not_down
            && match (clock, self.gimbal_sent_at) {
                (Some(now), Some(at)) => now.saturating_sub(at) >= DOWN_RESEND_AFTER,
                _ => false,
            };
        if (self.sent_gimbal != Some(gimbal) || again)
            && log.call(VehicleCall::Gimbal, vehicle.gimbal(gimbal))
        {
            self.sent_gimbal = Some(gimbal);
            self.gimbal_sent_at = clock;
            sent.gimbal = Some(gimbal);
        }
    }

    /// Zoom actions are sent when they change. `None` means "the zoom factor does not change":
    /// a continuous zoom still running is stopped.
    fn send_zoom(
        &mut self,
        vehicle: &mut dyn Vehicle,
        zoom: ZoomAction,
        sent: &mut CommandRecord,
        log: &mut TickLog,
    ) {
        let action = match zoom {
            ZoomAction::None => ZoomAction::Stop,
            other => other,
        };
        if self.sent_zoom != Some(action) && log.call(VehicleCall::Zoom, vehicle.zoom(action)) {
            self.sent_zoom = Some(action);
            sent.zoom = Some(action);
        }
    }

    /// Abort, landed or idle: a flight-controller landing still in the air cancelled (the
    /// aircraft hovers), zero velocity, authority released, then zoom stopped and gimbal to
    /// nadir. Authority goes back right after the zero-velocity command: the payload calls after
    /// it wait for the camera's and gimbal's replies, and the pilot must not wait for them.
    fn exit_autonomy(
        &mut self,
        vehicle: &mut dyn Vehicle,
        sent: &mut CommandRecord,
        log: &mut TickLog,
    ) {
        let in_air = self
            .telemetry
            .as_ref()
            .is_some_and(|t| !t.flight_status.on_ground());
        if self.landing_started && in_air {
            // Abort during Commit: the flight controller would otherwise land anyway.
            self.cancel_landing(vehicle, log);
        }
        self.landing_started = false;
        self.confirmation_pending = false;
        if self.authority
            && log.call(
                VehicleCall::SendVelocity,
                vehicle.send_velocity(Velocity::ZERO),
            )
        {
            *sent = CommandRecord::idle();
        }
        if self.authority && log.call(VehicleCall::ReleaseAuthority, vehicle.release_authority()) {
            log.events.push(LoopEvent::AuthorityReleased);
        }
        // Released or not, alight no longer flies: never retry into a pilot's hands.
        self.authority = false;
        if log.call(VehicleCall::Zoom, vehicle.zoom(ZoomAction::Stop)) {
            self.sent_zoom = Some(ZoomAction::Stop);
            sent.zoom = Some(ZoomAction::Stop);
        }
        if log.call(VehicleCall::Gimbal, vehicle.gimbal(GimbalCommand::Down)) {
            self.sent_gimbal = Some(GimbalCommand::Down);
            self.gimbal_sent_at = self.telemetry.as_ref().map(|t| t.time);
            sent.gimbal = Some(GimbalCommand::Down);
        }
        // A switch still pending would change the pilot's view after the hand-back: the
        // sensor that streams is requested instead, which ends it.
        if self.requested_stream.take().is_some() {
            if let Some(streaming) = self.telemetry.as_ref().map(|t| t.sensor) {
                log.call(VehicleCall::SetStream, vehicle.set_stream(streaming));
            }
        }
    }

    /// Cancels the flight controller's landing; alight no longer waits to confirm it.
    fn cancel_landing(&mut self, vehicle: &mut dyn Vehicle, log: &mut TickLog) {
        if log.call(VehicleCall::CancelLanding, vehicle.cancel_landing()) {
            log.events.push(LoopEvent::LandingCancelled);
        }
        self.landing_started = false;
        self.confirmation_pending = false;
    }

    /// Follow `pad` from now on: a fresh policy (whether it mirrors the drone's heat is the
    /// pad's), the old pad's detections and estimate forgotten, a landing the flight
    /// controller had started on the old pad cancelled. True when a landing was active.
    fn select_pad(&mut self, vehicle: &mut dyn Vehicle, pad: PadLayout, log: &mut TickLog) -> bool {
        log.events
            .push(LoopEvent::PadSelected { id: pad.id.clone() });
        self.cfg.pad = pad;
        self.current = None;
        self.examined_until = None;
        self.estimator.reset();
        if self.landing_started {
            // The flight controller is landing on the old pad: stop it before the search for
            // the new one starts.
            self.cancel_landing(vehicle, log);
        }
        self.policy = Policy::for_pad(self.cfg.policy, &self.cfg.camera, &self.cfg.pad);
        self.mode.is_active()
    }

    /// The safety monitors: while armed, stale telemetry or frames hold the aircraft and a
    /// stick past the override threshold aborts; a lost link holds in any mode. Raises and
    /// clears the conditions as events.
    fn monitor(
        &mut self,
        now: Duration,
        log: &mut TickLog,
        abort_reason: &mut Option<AbortReason>,
    ) {
        let mut conditions = Vec::new();
        if self.mode.is_active() {
            let limit = self.cfg.staleness_limit;
            let telemetry_fresh = self
                .telemetry
                .as_ref()
                .is_some_and(|t| now.saturating_sub(t.time) <= limit);
            if !telemetry_fresh {
                conditions.push(Fault::TelemetryStale);
            }
            let frame_reference = match (self.newest_frame_at, self.armed_at) {
                (Some(f), Some(a)) => Some(f.max(a)),
                (f, a) => f.or(a),
            };
            if frame_reference.is_none_or(|t| now.saturating_sub(t) > limit) {
                conditions.push(Fault::FramesStale);
            }
            if let Some(t) = &self.telemetry {
                let deflection = t.sticks.max_deflection();
                if deflection > self.cfg.pilot_override_fraction {
                    log.events.push(LoopEvent::PilotOverride { deflection });
                    *abort_reason = Some(AbortReason::PilotOverride);
                }
            }
        }
        if !self.link {
            conditions.push(Fault::LinkLost);
        }
        for c in &conditions {
            if !self.conditions.contains(c) {
                log.events.push(LoopEvent::FaultRaised { fault: c.clone() });
            }
        }
        for c in &self.conditions {
            if !conditions.contains(c) {
                log.events
                    .push(LoopEvent::FaultCleared { fault: c.clone() });
            }
        }
        self.conditions = conditions;
    }

    fn record(
        &self,
        step: PolicyStep,
        estimate: Option<PadEstimate>,
        command: CommandRecord,
        log: TickLog,
    ) -> TickRecord {
        let (now, observation) = (step.now, &step.observation);
        let present = present_detection(observation, now, &self.cfg.policy.timeouts);
        let tags = self.current.as_ref().map_or(&[][..], |c| &c.tags[..]);
        let t = self.telemetry.as_ref();
        let mut faults = self.conditions.clone();
        faults.extend(log.faults);
        let g = observation.gimbal;
        TickRecord {
            time_s: now.as_secs_f64(),
            mode: self.mode,
            armed: self.mode.is_active(),
            pad: self.cfg.pad.id.clone(),
            sensor: t.map(|t| t.sensor),
            zoom: observation.zoom,
            angles: present.map(|d| Angles::from_detection(d, g.phi_g_deg, g.theta_g_deg)),
            detection: present.map(|d| DetectionRecord::from_detection(d, tags, now)),
            estimate: estimate.map(|e| EstimateRecord {
                sigma_deg: e.sigma_deg,
                height_m: e.height_m,
                ground: observation.detection.as_ref().and_then(|d| d.ground),
                pad_velocity: observation.detection.as_ref().and_then(|d| d.pad_velocity),
            }),
            estimate_update: self.estimate_update,
            command,
            vehicle: VehicleRecord {
                on_ground: t.is_some_and(|t| t.flight_status.on_ground()),
                authority: self.authority,
                link: self.link,
            },
            events: log.events,
            abort_reason: self.abort_reason.filter(|_| self.mode == Mode::Aborted),
            faults,
            policy: step,
        }
    }
}
