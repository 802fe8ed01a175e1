//! The loop against a recording vehicle (the hardware boundary) and the real policy.

use crate::control::{ControlLoop, LoopConfig, OperatorInput};
use crate::detection::{Detected, FrameMeta};
use crate::pacing::DetectionPacer;
use crate::record::{AbortReason, Fault, LoopEvent, TickRecord};
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::{
    CameraRig, GimbalAngles, Inversion, Mode, PadLayout, PadTag, PolicyParams, Sensor, TagFamily,
};
use alight_vehicle::{
    FlightStatus, Frame, FrameStamp, LandingTarget, PixelFormat, Sticks, Telemetry, Vehicle,
    VehicleCall, VehicleError, VehicleEvent,
};
use alight_vision::{FrameDetections, PadObservation, TagDetection};
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

#[derive(Debug, Clone, PartialEq)]
enum Call {
    Obtain,
    Release,
    Velocity(Velocity),
    Gimbal(GimbalCommand),
    Stream(Sensor),
    Zoom(ZoomAction),
    StartLanding,
    ConfirmLanding,
    CancelLanding,
}

/// Records every call; scripted telemetry, events and failures.
struct RecordingVehicle {
    telemetry: Telemetry,
    telemetry_error: Option<VehicleError>,
    events: VecDeque<VehicleEvent>,
    /// Calls named here fail with `Io`.
    failing: Vec<&'static str>,
    calls: Vec<Call>,
    /// `landing_target` calls, apart from `calls` (they come with every detection taken).
    targets: Vec<LandingTarget>,
}

impl RecordingVehicle {
    fn new() -> Self {
        RecordingVehicle {
            telemetry: Telemetry {
                time: Duration::ZERO,
                attitude_wxyz: [1.0, 0.0, 0.0, 0.0],
                gimbal: GimbalAngles::DOWN,
                flight_status: FlightStatus::InAir,
                velocity_ned_mps: [0.0; 3],
                sticks: Sticks::default(),
                sensor: Sensor::Wide,
                zoom: 1.0,
                authority: false,
            },
            telemetry_error: None,
            events: VecDeque::new(),
            failing: Vec::new(),
            calls: Vec::new(),
            targets: Vec::new(),
        }
    }

    fn call(&mut self, name: &'static str, call: Call) -> Result<(), VehicleError> {
        self.calls.push(call);
        if self.failing.contains(&name) {
            return Err(VehicleError::Io(format!("{name} failed")));
        }
        Ok(())
    }

    fn count(&self, f: impl Fn(&Call) -> bool) -> usize {
        self.calls.iter().filter(|c| f(c)).count()
    }
}

impl Vehicle for RecordingVehicle {
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        match &self.telemetry_error {
            Some(e) => Err(e.clone()),
            None => Ok(self.telemetry.clone()),
        }
    }
    fn latest_frame(&mut self) -> Option<Frame> {
        None
    }
    fn poll_event(&mut self) -> Option<VehicleEvent> {
        self.events.pop_front()
    }
    fn obtain_authority(&mut self) -> Result<(), VehicleError> {
        self.call("obtain_authority", Call::Obtain)?;
        self.telemetry.authority = true;
        Ok(())
    }
    fn release_authority(&mut self) -> Result<(), VehicleError> {
        self.call("release_authority", Call::Release)?;
        self.telemetry.authority = false;
        Ok(())
    }
    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError> {
        self.call("send_velocity", Call::Velocity(velocity))
    }
    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError> {
        self.call("gimbal", Call::Gimbal(command))
    }
    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError> {
        self.call("set_stream", Call::Stream(sensor))
    }
    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError> {
        self.call("zoom", Call::Zoom(action))
    }
    fn start_landing(&mut self) -> Result<(), VehicleError> {
        self.call("start_landing", Call::StartLanding)
    }
    fn confirm_landing(&mut self) -> Result<(), VehicleError> {
        self.call("confirm_landing", Call::ConfirmLanding)
    }
    fn cancel_landing(&mut self) -> Result<(), VehicleError> {
        self.call("cancel_landing", Call::CancelLanding)
    }
    fn landing_target(&mut self, target: &LandingTarget) -> Result<(), VehicleError> {
        self.targets.push(*target);
        Ok(())
    }
}

/// The exit sequence ends the calls: zero velocity, release, then only the payload's tidying.
fn assert_handed_back(v: &RecordingVehicle) {
    let release = v
        .calls
        .iter()
        .rposition(|c| *c == Call::Release)
        .unwrap_or_else(|| panic!("authority never released: {:?}", v.calls));
    assert!(
        release > 0 && v.calls[release - 1] == Call::Velocity(Velocity::ZERO),
        "release not right after the zero-velocity command: {:?}",
        v.calls
    );
    assert_eq!(
        &v.calls[release + 1..],
        &[
            Call::Zoom(ZoomAction::Stop),
            Call::Gimbal(GimbalCommand::Down)
        ],
        "after the release: {:?}",
        v.calls
    );
}

fn pad(id: &str) -> PadLayout {
    PadLayout {
        id: id.into(),
        name: id.into(),
        tags: vec![PadTag {
            id: 564,
            family: TagFamily::Tag36h11,
            scale: 1.0,
            offset: [0.0, 0.0],
        }],
        invert: Inversion::default(),
        sensor: Sensor::Wide,
        yaw_offset_deg: 0.0,
    }
}

fn control_loop() -> ControlLoop {
    ControlLoop::new(LoopConfig::new(
        PolicyParams::default(),
        CameraRig::h20t(),
        pad("visual"),
    ))
}

fn ms(t: u64) -> Duration {
    Duration::from_millis(t)
}

/// The pad centred in the wide frame, straight below, yaw aligned, big enough to commit.
fn centred_detection(at: Duration, pad_id: &str) -> Detected {
    let (w, h) = (1920.0_f64, 1080.0_f64);
    let half = (0.05 * w * h).sqrt() / 2.0;
    let (cx, cy) = (w / 2.0, h / 2.0);
    let corners = [
        [cx - half, cy - half],
        [cx + half, cy - half],
        [cx + half, cy + half],
        [cx - half, cy + half],
    ];
    Detected {
        meta: FrameMeta {
            captured_at: at,
            stamp: FrameStamp::Capture,
            sensor: Sensor::Wide,
            zoom: 1.0,
            gimbal: GimbalAngles::DOWN,
            width: 1920,
            height: 1080,
        },
        pad_id: pad_id.into(),
        result: Ok(FrameDetections {
            captured_at: at,
            sensor: Sensor::Wide,
            width: 1920,
            height: 1080,
            pad: Some(PadObservation {
                tags: vec![TagDetection {
                    family: TagFamily::Tag36h11,
                    id: 564,
                    hamming: 0,
                    margin: 100.0,
                    center_px: [cx, cy],
                    corners_px: corners,
                    homography: [[half, 0.0, cx], [0.0, half, cy], [0.0, 0.0, 1.0]],
                }],
                center_px: [cx, cy],
                corners_px: corners,
                area_fraction: 0.05,
                psi_deg: 0.0,
            }),
            foreign: Vec::new(),
            elapsed: Duration::ZERO,
        }),
        arrived_at: None,
    }
}

/// One tick with fresh telemetry and a fresh frame.
fn tick(
    lp: &mut ControlLoop,
    v: &mut RecordingVehicle,
    now: Duration,
    detection: Option<&Detected>,
    operator: OperatorInput,
) -> TickRecord {
    v.telemetry.time = now;
    lp.tick(v, now, detection, Some(now), operator)
}

fn arm() -> OperatorInput {
    OperatorInput {
        arm: true,
        ..OperatorInput::default()
    }
}

fn abort() -> OperatorInput {
    OperatorInput {
        abort: Some(AbortReason::Operator),
        ..OperatorInput::default()
    }
}

#[test]
fn authority_is_obtained_on_arm_and_released_on_abort() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let r = tick(&mut lp, &mut v, ms(0), None, OperatorInput::default());
    assert_eq!(r.mode, Mode::Idle);
    assert!(
        v.calls.is_empty(),
        "an idle loop sends nothing: {:?}",
        v.calls
    );

    let r = tick(&mut lp, &mut v, ms(50), None, arm());
    assert_eq!(r.mode, Mode::StaticSearch);
    assert!(r.armed && r.vehicle.authority);
    assert_eq!(v.calls.first(), Some(&Call::Obtain));
    assert!(r.events.contains(&LoopEvent::Armed));
    assert_eq!(v.count(|c| matches!(c, Call::Velocity(_))), 1);

    tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    let r = tick(&mut lp, &mut v, ms(150), None, abort());
    assert_eq!(r.mode, Mode::Aborted);
    assert!(!r.vehicle.authority);
    assert_handed_back(&v);
    assert_eq!(v.count(|c| *c == Call::Obtain), 1);
    assert!(r.events.contains(&LoopEvent::Abort {
        reason: AbortReason::Operator
    }));
    assert_eq!(r.abort_reason, Some(AbortReason::Operator));
    // The reason stays on the record while the landing stays aborted, and goes with a new one.
    let r = tick(&mut lp, &mut v, ms(200), None, OperatorInput::default());
    assert_eq!(
        (r.mode, r.abort_reason),
        (Mode::Aborted, Some(AbortReason::Operator))
    );
    let r = tick(&mut lp, &mut v, ms(250), None, arm());
    assert_eq!((r.mode, r.abort_reason), (Mode::StaticSearch, None));
}

#[test]
fn each_detection_taken_while_armed_goes_to_the_vehicle_as_a_landing_target() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, OperatorInput::default());
    tick(
        &mut lp,
        &mut v,
        ms(50),
        Some(&centred_detection(ms(40), "visual")),
        OperatorInput::default(),
    );
    assert!(v.targets.is_empty(), "idle: no landing target");

    tick(&mut lp, &mut v, ms(100), None, arm());
    tick(
        &mut lp,
        &mut v,
        ms(150),
        Some(&centred_detection(ms(140), "visual")),
        OperatorInput::default(),
    );
    tick(&mut lp, &mut v, ms(200), None, OperatorInput::default());
    assert_eq!(v.targets.len(), 1, "{:?}", v.targets);
    let t = v.targets[0];
    assert_eq!(t.captured_at, ms(140));
    // Centred in a camera pointing straight down: the ray points down.
    assert!((t.ray_ned[2] - 1.0).abs() < 1e-9, "{t:?}");
    // Another pad's detection is not a target.
    tick(
        &mut lp,
        &mut v,
        ms(250),
        Some(&centred_detection(ms(240), "other")),
        OperatorInput::default(),
    );
    assert_eq!(v.targets.len(), 1);
}

#[test]
fn abort_sends_zero_velocity_releases_then_stops_zoom_and_resets_gimbal() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    let before = v.calls.len();
    let r = tick(&mut lp, &mut v, ms(50), None, abort());
    let exit = &v.calls[before..];
    // Authority goes back right after the zero-velocity command; the payload is tidied after.
    assert_eq!(
        exit,
        &[
            Call::Velocity(Velocity::ZERO),
            Call::Release,
            Call::Zoom(ZoomAction::Stop),
            Call::Gimbal(GimbalCommand::Down),
        ]
    );
    assert_eq!(
        (r.command.forward, r.command.up, r.command.yaw),
        (0.0, 0.0, 0.0)
    );
    // Aborted stays quiet: nothing more is sent.
    let n = v.calls.len();
    let r = tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    assert_eq!(r.mode, Mode::Aborted);
    assert_eq!(v.calls.len(), n);
}

#[test]
fn stale_telemetry_hovers_with_a_fault_until_it_returns() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    // Telemetry frozen at t = 0 while frames keep coming; search would yaw at 5 deg/s.
    let mut stale_seen = false;
    for t in (50..=1000).step_by(50) {
        let now = ms(t);
        let r = lp.tick(&mut v, now, None, Some(now), OperatorInput::default());
        if t > 500 {
            assert!(r.faults.contains(&Fault::TelemetryStale), "t={t}: {r:?}");
            assert_eq!(
                (
                    r.command.forward,
                    r.command.right,
                    r.command.up,
                    r.command.yaw
                ),
                (0.0, 0.0, 0.0, 0.0)
            );
            assert!(
                r.armed,
                "stale inputs hold position, they do not end the landing"
            );
            if !stale_seen {
                assert!(r.events.contains(&LoopEvent::FaultRaised {
                    fault: Fault::TelemetryStale
                }));
            }
            stale_seen = true;
        } else {
            assert!(r.faults.is_empty(), "t={t}: {:?}", r.faults);
        }
    }
    let r = tick(&mut lp, &mut v, ms(1050), None, OperatorInput::default());
    assert!(r.faults.is_empty(), "{:?}", r.faults);
    assert!(r.events.contains(&LoopEvent::FaultCleared {
        fault: Fault::TelemetryStale
    }));
}

#[test]
fn stale_frames_hover_with_a_fault() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    v.telemetry.time = ms(600);
    let r = lp.tick(&mut v, ms(600), None, Some(ms(0)), OperatorInput::default());
    assert!(r.faults.contains(&Fault::FramesStale), "{:?}", r.faults);
    assert_eq!(v.calls.last(), Some(&Call::Velocity(Velocity::ZERO)));
    assert_eq!(r.command.yaw, 0.0);
}

#[test]
fn pilot_override_aborts_with_reason_pilot() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    v.telemetry.sticks.roll = 0.08;
    let r = tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    assert!(r.armed, "8 % is under the 10 % threshold");
    v.telemetry.sticks.roll = -0.15;
    let r = tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    assert_eq!(r.mode, Mode::Aborted);
    assert!(r.events.contains(&LoopEvent::Abort {
        reason: AbortReason::PilotOverride
    }));
    assert_eq!(r.abort_reason, Some(AbortReason::PilotOverride));
    assert!(r
        .events
        .iter()
        .any(|e| matches!(e, LoopEvent::PilotOverride { deflection } if *deflection == 0.15)));
    assert_handed_back(&v);
}

#[test]
fn authority_lost_event_aborts_without_releasing_again() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    v.events.push_back(VehicleEvent::AuthorityLost {
        reason: "remote controller".into(),
    });
    let before = v.calls.len();
    let r = tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    assert_eq!(r.mode, Mode::Aborted);
    assert!(r.events.contains(&LoopEvent::Abort {
        reason: AbortReason::AuthorityLost
    }));
    assert_eq!(r.abort_reason, Some(AbortReason::AuthorityLost));
    let exit = &v.calls[before..];
    assert!(!exit.contains(&Call::Release) && !exit.iter().any(|c| matches!(c, Call::Velocity(_))));
    assert!(exit.contains(&Call::Gimbal(GimbalCommand::Down)));
}

#[test]
fn link_lost_hovers_until_restored() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    v.events.push_back(VehicleEvent::LinkLost);
    let r = tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    assert!(r.faults.contains(&Fault::LinkLost) && !r.vehicle.link);
    assert_eq!(r.command.yaw, 0.0);
    v.events.push_back(VehicleEvent::LinkRestored);
    let r = tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    assert!(r.faults.is_empty() && r.vehicle.link, "{r:?}");
}

/// Gimbal and zoom commands go out when they change; across a lost link (which over UDP is
/// told seconds late, the commands sent meanwhile lost) they go out again, changed or not.
#[test]
fn after_a_lost_link_the_gimbal_and_zoom_commands_are_sent_again() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let gimbal = |v: &RecordingVehicle| v.count(|c| matches!(c, Call::Gimbal(_)));
    let zoom = |v: &RecordingVehicle| v.count(|c| matches!(c, Call::Zoom(_)));
    tick(&mut lp, &mut v, ms(0), None, arm());
    tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    let (g, z) = (gimbal(&v), zoom(&v));
    assert!(g > 0, "a gimbal command while searching: {:?}", v.calls);
    tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    assert_eq!((gimbal(&v), zoom(&v)), (g, z), "unchanged: not sent again");
    v.events.push_back(VehicleEvent::LinkLost);
    tick(&mut lp, &mut v, ms(150), None, OperatorInput::default());
    v.events.push_back(VehicleEvent::LinkRestored);
    let before = v.calls.len();
    let r = tick(&mut lp, &mut v, ms(200), None, OperatorInput::default());
    assert!(r.vehicle.link);
    let after = &v.calls[before..];
    assert!(
        after.iter().any(|c| matches!(c, Call::Gimbal(_)))
            && after.iter().any(|c| matches!(c, Call::Zoom(_))),
        "not sent again after the link came back: {after:?}"
    );
}

#[test]
fn vehicle_errors_become_faults_and_the_next_tick_hovers() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    v.failing.push("obtain_authority");
    let r = tick(&mut lp, &mut v, ms(0), None, arm());
    assert!(!r.vehicle.authority);
    assert!(r.faults.iter().any(
        |f| matches!(f, Fault::Vehicle { call, .. } if *call == VehicleCall::ObtainAuthority)
    ));
    assert!(!v.calls.iter().any(|c| matches!(c, Call::Velocity(_))));
    // Retried on the next tick, which holds position after the failure.
    v.failing.clear();
    v.failing.push("gimbal");
    let r = tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    assert!(r.vehicle.authority);
    assert_eq!(v.calls.last(), Some(&Call::Gimbal(GimbalCommand::Hold)));
    assert_eq!(r.command.yaw, 0.0);
    // The telemetry call failing is a fault, not a panic; the loop keeps the last sample.
    v.telemetry_error = Some(VehicleError::Timeout("telemetry"));
    let r = lp.tick(
        &mut v,
        ms(100),
        None,
        Some(ms(100)),
        OperatorInput::default(),
    );
    assert!(r
        .faults
        .iter()
        .any(|f| matches!(f, Fault::Vehicle { call, .. } if *call == VehicleCall::Telemetry)));
}

/// Centred detections take the policy through every state to Commit in about 45 ticks.
fn fly_to_commit(lp: &mut ControlLoop, v: &mut RecordingVehicle) -> Duration {
    tick(lp, v, ms(0), None, arm());
    for i in 1..400 {
        let now = ms(50 * i);
        let d = centred_detection(now, "visual");
        let r = tick(lp, v, now, Some(&d), OperatorInput::default());
        if r.mode == Mode::Commit {
            return now;
        }
    }
    panic!("no commit; modes: {:?}", lp.mode());
}

#[test]
fn start_landing_is_sent_once_and_confirmed_when_asked() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let t = fly_to_commit(&mut lp, &mut v);
    assert_eq!(v.count(|c| *c == Call::StartLanding), 1);
    let mut now = t;
    for i in 1..20 {
        now = t + ms(50 * i);
        if i == 10 {
            v.events.push_back(VehicleEvent::LandingConfirmationNeeded);
        }
        let d = centred_detection(now, "visual");
        tick(&mut lp, &mut v, now, Some(&d), OperatorInput::default());
    }
    assert_eq!(v.count(|c| *c == Call::StartLanding), 1);
    assert_eq!(v.count(|c| *c == Call::ConfirmLanding), 1);
    v.telemetry.flight_status = FlightStatus::Stopped;
    let r = tick(
        &mut lp,
        &mut v,
        now + ms(50),
        None,
        OperatorInput::default(),
    );
    assert_eq!(r.mode, Mode::Landed);
    assert!(!r.vehicle.authority && r.vehicle.on_ground);
    assert_handed_back(&v);
}

#[test]
fn abort_during_commit_cancels_the_landing_then_hands_back() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let t = fly_to_commit(&mut lp, &mut v);
    assert_eq!(v.count(|c| *c == Call::StartLanding), 1);
    let before = v.calls.len();
    let r = tick(&mut lp, &mut v, t + ms(50), None, abort());
    assert_eq!(r.mode, Mode::Aborted);
    assert!(r.events.contains(&LoopEvent::LandingCancelled));
    assert_eq!(
        &v.calls[before..],
        &[
            Call::CancelLanding,
            Call::Velocity(Velocity::ZERO),
            Call::Release,
            Call::Zoom(ZoomAction::Stop),
            Call::Gimbal(GimbalCommand::Down),
        ]
    );
    // Once aborted nothing more is cancelled or sent.
    let n = v.calls.len();
    tick(&mut lp, &mut v, t + ms(100), None, OperatorInput::default());
    assert_eq!(v.calls.len(), n);
}

#[test]
fn landed_is_not_cancelled() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let t = fly_to_commit(&mut lp, &mut v);
    v.telemetry.flight_status = FlightStatus::Stopped;
    let r = tick(&mut lp, &mut v, t + ms(50), None, OperatorInput::default());
    assert_eq!(r.mode, Mode::Landed);
    assert_eq!(v.count(|c| *c == Call::CancelLanding), 0);
    assert_handed_back(&v);
}

#[test]
fn a_payload_command_failed_on_the_vehicle_is_a_fault() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    v.events.push_back(VehicleEvent::CommandFailed {
        call: VehicleCall::SetStream,
        error: "to ir: PSDK error 0x00000000000000EC".into(),
    });
    let r = tick(&mut lp, &mut v, ms(50), None, OperatorInput::default());
    assert!(r.faults.contains(&Fault::Vehicle {
        call: VehicleCall::SetStream,
        error: "to ir: PSDK error 0x00000000000000EC".into(),
    }));
    assert!(r.armed, "a failed payload command does not end the landing");
}

#[test]
fn detection_angles_and_record_use_spec_names() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    let d = centred_detection(ms(40), "visual");
    let r = tick(&mut lp, &mut v, ms(50), Some(&d), OperatorInput::default());
    let a = r.angles.expect("a present detection has angles");
    assert!(a.theta.abs() < 1e-9 && a.phi_u.abs() < 1e-9 && a.theta_v.abs() < 1e-9);
    let det = r.detection.as_ref().expect("detection");
    assert!((det.age_ms - 10.0).abs() < 1e-6 && det.area_fraction == 0.05);
    let json = serde_json::to_value(&r).expect("serializable");
    for key in [
        "time_s",
        "mode",
        "armed",
        "pad",
        "sensor",
        "zoom",
        "angles",
        "detection",
        "command",
        "vehicle",
        "events",
        "faults",
    ] {
        assert!(json.get(key).is_some(), "{key} missing in {json}");
    }
    for key in [
        "phi", "theta", "psi", "phi_g", "theta_g", "phi_u", "theta_v",
    ] {
        assert!(json["angles"].get(key).is_some(), "angles.{key}");
    }
    assert_eq!(json["mode"], "aim_camera");
    assert_eq!(json["detection"]["tags"][0]["family"], "tag36h11");
    // Kept while no newer frame was examined (the detector is slow, not blind)...
    let r = tick(&mut lp, &mut v, ms(1100), None, OperatorInput::default());
    assert!(r.detection.is_some(), "{r:?}");
    // ...gone once a frame captured over the 1 s presence window later did not show it.
    let empty = without_pad(centred_detection(ms(1041), "visual"));
    let r = tick(
        &mut lp,
        &mut v,
        ms(1150),
        Some(&empty),
        OperatorInput::default(),
    );
    assert!(r.angles.is_none() && r.detection.is_none(), "{r:?}");
}

#[test]
fn a_detection_nothing_newer_was_examined_after_is_gone_at_the_maximum_age() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    let d = centred_detection(ms(40), "visual");
    tick(&mut lp, &mut v, ms(50), Some(&d), OperatorInput::default());
    let r = tick(&mut lp, &mut v, ms(2040), None, OperatorInput::default());
    assert!(r.detection.is_some(), "{r:?}");
    let r = tick(&mut lp, &mut v, ms(2050), None, OperatorInput::default());
    assert!(r.detection.is_none(), "{r:?}");
}

/// The same frame examined, without the pad in it.
fn without_pad(mut d: Detected) -> Detected {
    if let Ok(found) = &mut d.result {
        found.pad = None;
    }
    d
}

#[test]
fn detections_for_another_pad_are_ignored_and_selection_restarts_search() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    let foreign = centred_detection(ms(50), "active-ir");
    let r = tick(
        &mut lp,
        &mut v,
        ms(50),
        Some(&foreign),
        OperatorInput::default(),
    );
    assert!(r.detection.is_none() && r.mode == Mode::StaticSearch);
    let d = centred_detection(ms(100), "visual");
    let r = tick(&mut lp, &mut v, ms(100), Some(&d), OperatorInput::default());
    assert_eq!(r.mode, Mode::AimCamera);
    let r = tick(
        &mut lp,
        &mut v,
        ms(150),
        None,
        OperatorInput {
            select_pad: Some(pad("active-ir")),
            ..OperatorInput::default()
        },
    );
    assert_eq!((r.mode, r.pad.as_str()), (Mode::StaticSearch, "active-ir"));
    assert!(r.detection.is_none() && r.armed);
    assert_eq!(v.count(|c| *c == Call::Obtain), 1);
}

#[test]
fn a_pad_selected_before_arming_is_the_pad_the_policy_lands_on() {
    // A passive IR pad mirrors the drone's heat; the policy's rules for it (SPEC §4) must be
    // the ones flown when it is chosen in Idle, not those of the pad the loop started with.
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    assert!(!lp.policy().for_reflecting_pad());
    let passive = PadLayout {
        sensor: Sensor::Ir,
        ..pad("passive-ir")
    };
    assert!(passive.reflects_drone_heat());
    let r = tick(
        &mut lp,
        &mut v,
        ms(0),
        None,
        OperatorInput {
            select_pad: Some(passive),
            ..OperatorInput::default()
        },
    );
    assert_eq!((r.mode, r.pad.as_str()), (Mode::Idle, "passive-ir"));
    assert!(lp.policy().for_reflecting_pad());
    let r = tick(&mut lp, &mut v, ms(50), None, arm());
    assert_eq!(r.mode, Mode::StaticSearch);
    assert!(lp.policy().for_reflecting_pad());
}

#[test]
fn selecting_another_pad_during_commit_cancels_the_landing_and_searches_again() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let t = fly_to_commit(&mut lp, &mut v);
    let before = v.calls.len();
    let r = tick(
        &mut lp,
        &mut v,
        t + ms(50),
        None,
        OperatorInput {
            select_pad: Some(pad("active-ir")),
            ..OperatorInput::default()
        },
    );
    assert_eq!(
        v.calls[before],
        Call::CancelLanding,
        "{:?}",
        &v.calls[before..]
    );
    assert!(r.events.contains(&LoopEvent::LandingCancelled));
    assert_eq!((r.mode, r.pad.as_str()), (Mode::StaticSearch, "active-ir"));
    // The flight controller's later request for a confirmation is not answered: that landing
    // was cancelled.
    v.events.push_back(VehicleEvent::LandingConfirmationNeeded);
    tick(&mut lp, &mut v, t + ms(100), None, OperatorInput::default());
    assert_eq!(v.count(|c| *c == Call::ConfirmLanding), 0);
}

#[test]
fn a_stream_switch_still_pending_is_withdrawn_on_abort() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    // On the zoom lens at its widest with the pad large in the frame: the policy asks for the
    // wide stream (the vehicle never switches here).
    v.telemetry.sensor = Sensor::Zoom;
    v.telemetry.zoom = 2.0;
    tick(&mut lp, &mut v, ms(0), None, arm());
    let mut now = ms(0);
    for i in 1..400 {
        now = ms(50 * i);
        let mut d = centred_detection(now, "visual");
        d.meta.sensor = Sensor::Zoom;
        d.meta.zoom = 2.0;
        if let Ok(f) = &mut d.result {
            f.sensor = Sensor::Zoom;
        }
        tick(&mut lp, &mut v, now, Some(&d), OperatorInput::default());
        if v.calls.iter().any(|c| matches!(c, Call::Stream(_))) {
            break;
        }
    }
    let asked = v.calls.iter().find_map(|c| match c {
        Call::Stream(s) => Some(*s),
        _ => None,
    });
    assert!(
        asked.is_some_and(|s| s != Sensor::Zoom),
        "no switch asked: {asked:?}"
    );
    tick(&mut lp, &mut v, now + ms(50), None, abort());
    assert_eq!(
        v.calls.last(),
        Some(&Call::Stream(Sensor::Zoom)),
        "the sensor that streams is asked for again, ending the pending switch"
    );
}

#[test]
fn zoom_and_gimbal_are_sent_only_when_they_change() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    tick(&mut lp, &mut v, ms(0), None, arm());
    for i in 1..10 {
        tick(&mut lp, &mut v, ms(50 * i), None, OperatorInput::default());
    }
    assert_eq!(v.count(|c| matches!(c, Call::Gimbal(_))), 1);
    assert!(v.count(|c| matches!(c, Call::Zoom(_))) <= 1);
    assert_eq!(v.count(|c| matches!(c, Call::Velocity(_))), 10);
}

fn frame(at: Duration) -> Frame {
    Frame {
        captured_at: at,
        stamp: FrameStamp::Capture,
        sensor: Sensor::Wide,
        zoom: 1.0,
        gimbal: GimbalAngles::DOWN,
        width: 4,
        height: 4,
        stride: 4,
        format: PixelFormat::Gray8,
        data: Arc::new(vec![0; 16]),
    }
}

#[test]
fn pacer_runs_on_the_newest_frame_and_delivers_after_the_latency() {
    // 5 Hz, 150 ms latency, frames at 30 Hz, ticks at 20 Hz.
    let mut pacer = DetectionPacer::new(5.0, ms(150));
    let mut runs = Vec::new();
    let mut delivered = Vec::new();
    for i in 0..40u64 {
        let now = ms(50 * i);
        let f = frame(now);
        let out = pacer.step(now, Some(f), |f| {
            runs.push((now, f.captured_at));
            centred_detection(f.captured_at, "visual")
        });
        if let Some(d) = out {
            delivered.push((now, d.meta.captured_at));
        }
    }
    // A run every 200 ms (rate-limited), on the frame of that instant.
    let starts: Vec<u64> = runs.iter().map(|(t, _)| t.as_millis() as u64).collect();
    assert_eq!(starts, (0..10).map(|k| 200 * k).collect::<Vec<_>>());
    assert!(runs.iter().all(|(t, f)| t == f));
    // Each delivered 150 ms after its frame, at the first tick at or after that.
    for (at, captured) in &delivered {
        assert_eq!(*at, *captured + ms(150));
    }
    assert_eq!(delivered.len(), 10);
}

#[test]
fn pacer_with_latency_over_the_period_waits_for_the_result() {
    let mut pacer = DetectionPacer::new(20.0, ms(300));
    let mut starts = Vec::new();
    for i in 0..20u64 {
        let now = ms(50 * i);
        pacer.step(now, Some(frame(now)), |f| {
            starts.push(now);
            centred_detection(f.captured_at, "visual")
        });
    }
    assert_eq!(starts, vec![ms(0), ms(300), ms(600), ms(900)]);
}

#[test]
fn pacer_keeps_the_detector_busy_for_its_cost_and_delivers_after_it() {
    // No rate cap to speak of (100 Hz): the detector's own cost, 170 ms, paces it; its result
    // arrives latency (30 ms) plus cost after the frame was taken, at the first tick after.
    let mut pacer = DetectionPacer::new(100.0, ms(30));
    let (mut starts, mut delivered) = (Vec::new(), Vec::new());
    for i in 0..20u64 {
        let now = ms(50 * i);
        let out = pacer.step_costed(now, Some(frame(now)), |f| {
            starts.push(now);
            (centred_detection(f.captured_at, "visual"), ms(170))
        });
        if let Some(d) = out {
            delivered.push((now, d.meta.captured_at));
        }
    }
    assert_eq!(starts, vec![ms(0), ms(200), ms(400), ms(600), ms(800)]);
    assert!(
        delivered.iter().all(|(at, c)| *at == *c + ms(200)),
        "{delivered:?}"
    );
    assert_eq!(delivered.len(), 4);
}

/// A gray frame showing `pad`'s single tag, `cell_px` pixels per cell, on a white background.
fn tag_frame(pad: &PadLayout, cell_px: usize, at: Duration) -> Frame {
    let tag = &pad.tags[0];
    let cells = alight_vision::tag_bitmap(tag.family, tag.id).expect("tag in the family");
    let side = cells.len() * cell_px;
    let (w, h) = (side * 2, side * 2);
    let mut data = vec![255u8; w * h];
    let (x0, y0) = (side / 2, side / 2);
    for (r, row) in cells.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            for dy in 0..cell_px {
                let y = y0 + r * cell_px + dy;
                let x = x0 + c * cell_px;
                data[y * w + x..y * w + x + cell_px].fill(*v);
            }
        }
    }
    Frame {
        stamp: FrameStamp::Capture,
        captured_at: at,
        sensor: Sensor::Wide,
        zoom: 1.0,
        gimbal: GimbalAngles::DOWN,
        width: w as u32,
        height: h as u32,
        stride: w,
        format: PixelFormat::Gray8,
        data: Arc::new(data),
    }
}

/// Wait for a result from the worker (bounded: a hung worker fails, a slow machine does not).
fn wait_result(worker: &crate::DetectionWorker) -> Detected {
    for _ in 0..3000 {
        if let Some(d) = worker.latest() {
            return d;
        }
        std::thread::sleep(ms(10));
    }
    panic!("the detection worker produced nothing in 30 s");
}

/// A detection worker for `pad` with one detector thread.
fn one_thread_worker(pad: &PadLayout) -> crate::DetectionWorker {
    let settings = alight_core::DetectorSettings {
        threads: 1,
        ..alight_core::DetectorSettings::default()
    };
    crate::DetectionWorker::spawn(pad.clone(), settings, CameraRig::h20t()).expect("detector")
}

#[test]
fn detection_worker_detects_the_selected_pad_and_follows_a_new_selection() {
    let visual = pad("visual");
    let worker = one_thread_worker(&visual);
    worker.submit(tag_frame(&visual, 12, ms(100)), None);
    let d = wait_result(&worker);
    assert_eq!((d.pad_id.as_str(), d.meta.captured_at), ("visual", ms(100)));
    let seen = d.result.expect("detection ran").pad.expect("pad seen");
    assert_eq!(seen.tags[0].id, 564);
    assert!(worker.latest().is_none(), "a result is returned once");

    // Another pad with another tag id: the same image no longer shows the selected pad.
    let mut other = pad("other");
    other.tags[0].id = 7;
    worker.set_pad(other);
    worker.submit(tag_frame(&visual, 12, ms(200)), None);
    let d = wait_result(&worker);
    assert_eq!(d.pad_id, "other");
    let found = d.result.expect("detection ran");
    assert!(found.pad.is_none());
    assert_eq!(
        found.foreign.len(),
        1,
        "tag 564 is reported as foreign, not followed"
    );
}

#[test]
fn detection_worker_stamps_each_result_with_its_frames_submission() {
    let visual = pad("visual");
    let worker = one_thread_worker(&visual);
    let before = std::time::Instant::now();
    worker.submit(tag_frame(&visual, 12, ms(100)), None);
    let after = std::time::Instant::now();
    let d = wait_result(&worker);
    let arrived = d.arrived_at.expect("the worker stamps arrival");
    assert!(before <= arrived && arrived <= after, "stamped at submit");
    assert!(d.result.expect("detection ran").pad.is_some());

    // A failed detector (a pad it cannot build) still carries its frame's arrival.
    let mut bad = pad("bad");
    bad.tags[0].id = 100_000;
    worker.set_pad(bad);
    let before = std::time::Instant::now();
    worker.submit(tag_frame(&visual, 12, ms(200)), None);
    let d = wait_result(&worker);
    assert!(d.result.is_err());
    assert!(d.arrived_at.is_some_and(|a| a >= before));
}

#[test]
fn a_tick_reports_whether_it_took_a_new_detection_of_the_selected_pad() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let mut took = |t: u64, d: Option<&Detected>| {
        tick(&mut lp, &mut v, ms(t), d, OperatorInput::default());
        lp.took_new_detection()
    };
    assert!(!took(0, None), "no result");
    assert!(took(50, Some(&centred_detection(ms(40), "visual"))), "new");
    assert!(!took(100, None), "the next tick has none");
    let older = centred_detection(ms(20), "visual");
    assert!(!took(150, Some(&older)), "older than the current one");
    let other = centred_detection(ms(140), "other");
    assert!(!took(200, Some(&other)), "another pad's");
    let mut missed = centred_detection(ms(190), "visual");
    if let Ok(found) = &mut missed.result {
        found.pad = None;
    }
    assert!(!took(250, Some(&missed)), "a frame without the pad");
    let failed = Detected {
        result: Err(crate::DetectionError::Detector(Arc::new(
            alight_vision::VisionError::DetectorCreate,
        ))),
        ..centred_detection(ms(240), "visual")
    };
    assert!(!took(300, Some(&failed)), "a failed run");
    assert!(
        took(350, Some(&centred_detection(ms(340), "visual"))),
        "newer"
    );
}

#[test]
fn detection_worker_refuses_a_pad_it_cannot_build() {
    let mut bad = pad("bad");
    bad.tags[0].id = 100_000;
    let err = crate::DetectionWorker::spawn(
        bad,
        alight_core::DetectorSettings::default(),
        CameraRig::h20t(),
    );
    assert!(matches!(err, Err(crate::WorkerError::Detector { .. })));
}

#[test]
fn wait_for_returns_the_submitted_frames_result_or_gives_up_at_the_deadline() {
    let visual = pad("visual");
    let worker = one_thread_worker(&visual);
    // A generous deadline (a loaded machine): the result of this very frame comes back.
    worker.submit(tag_frame(&visual, 12, ms(100)), None);
    let far = std::time::Instant::now() + Duration::from_secs(30);
    let d = worker.wait_for(ms(100), far).expect("the frame's result");
    assert_eq!(d.meta.captured_at, ms(100));
    assert!(d.result.expect("detection ran").pad.is_some());
    assert!(worker.latest().is_none(), "taken once");

    // Nothing submitted for a newer frame: the wait ends at the deadline with nothing.
    let t0 = std::time::Instant::now();
    let deadline = t0 + ms(30);
    assert!(worker.wait_for(ms(200), deadline).is_none());
    assert!(
        std::time::Instant::now() >= deadline,
        "waited to the deadline"
    );

    // A result older than asked for is not taken early, but is returned at the deadline
    // (the newest there is, as `latest` would give it).
    worker.submit(tag_frame(&visual, 12, ms(300)), None);
    let d = wait_result(&worker);
    assert_eq!(d.meta.captured_at, ms(300));
    worker.submit(tag_frame(&visual, 12, ms(400)), None);
    // Let it finish, then ask for a later frame with a short deadline.
    std::thread::sleep(ms(50));
    let got = (0..1500)
        .find_map(|_| worker.wait_for(ms(500), std::time::Instant::now() + ms(20)))
        .expect("the detection worker produced nothing in 30 s");
    assert_eq!(got.meta.captured_at, ms(400));
}

/// Heading `deg` clockwise from north, level.
fn heading(deg: f64) -> [f64; 4] {
    let h = deg.to_radians() / 2.0;
    [h.cos(), 0.0, 0.0, h.sin()]
}

#[test]
fn a_frame_stamped_on_arrival_is_placed_at_its_capture_with_the_gimbal_then() {
    let panning = |t: u64| GimbalAngles {
        phi_g_deg: t as f64 / 20.0,
        theta_g_deg: 45.0,
    };
    // Arm, pan the gimbal for 600 ms, then take the pad centred in a frame that arrived at
    // 600 ms carrying the gimbal of the newest telemetry (30 deg), stamped `stamp`.
    let seen = |stamp: FrameStamp| {
        let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
        tick(&mut lp, &mut v, ms(0), None, arm());
        for t in (50..600).step_by(50) {
            v.telemetry.gimbal = panning(t);
            tick(&mut lp, &mut v, ms(t), None, OperatorInput::default());
        }
        v.telemetry.gimbal = panning(600);
        let mut d = centred_detection(ms(600), "visual");
        d.meta.stamp = stamp;
        d.meta.gimbal = panning(600);
        tick(&mut lp, &mut v, ms(600), Some(&d), OperatorInput::default())
    };

    // Stamped as the PSDK backend does: on arrival.
    let r = seen(FrameStamp::Arrival);
    // Captured 250 ms earlier (the configured latency), when the gimbal pointed at 17.5 deg.
    let det = r.detection.as_ref().expect("a present detection");
    assert!((det.age_ms - 250.0).abs() < 1e-6, "{det:?}");
    let a = r.angles.expect("angles");
    assert!((a.phi - 17.5).abs() < 1e-6, "{a:?}");
    // Read from the camera axis of now (30 deg): the pad is left of the image centre.
    assert!(a.phi_g == 30.0 && a.phi_u < -8.0, "{a:?}");

    // A frame stamped at capture keeps its own time and gimbal.
    let r = seen(FrameStamp::Capture);
    let a = r.angles.expect("angles");
    assert!((a.phi - 30.0).abs() < 1e-6 && a.phi_u.abs() < 1e-9, "{a:?}");
    assert!(r.detection.unwrap().age_ms.abs() < 1e-6);
}

#[test]
fn a_detection_is_carried_through_the_aircrafts_turn_since_its_capture() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let tilted = GimbalAngles {
        phi_g_deg: 0.0,
        theta_g_deg: 45.0,
    };
    v.telemetry.gimbal = tilted;
    tick(&mut lp, &mut v, ms(0), None, arm());
    let mut d = centred_detection(ms(100), "visual");
    d.meta.gimbal = tilted;
    tick(&mut lp, &mut v, ms(100), None, OperatorInput::default());
    let r = tick(&mut lp, &mut v, ms(150), Some(&d), OperatorInput::default());
    let a = r.angles.expect("angles");
    assert!(a.phi.abs() < 1e-9 && a.phi_u.abs() < 1e-9 && a.psi.abs() < 1e-9);
    // The aircraft turns 10 deg clockwise, the gimbal with it; no newer frame.
    for (t, h) in [(200, 4.0), (250, 10.0)] {
        v.telemetry.attitude_wxyz = heading(h);
        let r = tick(&mut lp, &mut v, ms(t), None, OperatorInput::default());
        let a = r.angles.expect("angles");
        assert!(
            (a.phi + h).abs() < 1e-6 && (a.psi + h).abs() < 1e-6,
            "{a:?}"
        );
        assert!((a.theta - 45.0).abs() < 1e-6, "{a:?}");
        // The pad is now left of the image centre.
        assert!(a.phi_u < -0.5 * h, "{a:?}");
    }
}

/// A detection of a pad seen along the level-frame `ray` with the gimbal at `gimbal`, in a
/// frame of the wide sensor at its model's resolution (what the pad estimator takes).
fn detection_along(at: Duration, gimbal: GimbalAngles, ray: nalgebra::Vector3<f64>) -> Detected {
    let rig = CameraRig::h20t();
    let model = rig.sensor(Sensor::Wide);
    let offset = alight_core::geometry::offset_of_ray(gimbal, &ray).expect("in front");
    let (u, v) = alight_core::geometry::pixel_of_offset(model, 1.0, offset);
    let mut d = centred_detection(at, "visual");
    let (w, h) = (model.width_px, model.height_px);
    let [cx, cy] = [f64::from(w) / 2.0, f64::from(h) / 2.0];
    let shift = |p: [f64; 2]| [p[0] - cx + u, p[1] - cy + v];
    d.meta.gimbal = gimbal;
    d.meta.width = w;
    d.meta.height = h;
    if let Ok(found) = &mut d.result {
        found.width = w;
        found.height = h;
        let pad = found.pad.as_mut().expect("a pad");
        pad.center_px = [u, v];
        pad.corners_px = pad.corners_px.map(shift);
        for t in &mut pad.tags {
            t.center_px = [u, v];
            t.corners_px = t.corners_px.map(shift);
        }
    }
    d
}

#[test]
fn a_detection_is_carried_through_the_aircrafts_translation_once_the_motion_told_the_height() {
    // The aircraft flies north at 1 m/s toward a pad 10 m below it and 10 m ahead; the gimbal
    // looks 45 deg down the heading. Detections for 3 s, then none for 1 s. At a steady
    // velocity the motion tells the height only of a pad known to lie still (a moving one's
    // own velocity would turn the direction alike: `alight_core::estimate`).
    let mut params = PolicyParams::default();
    params.estimator.pad_speed_sigma_mps = 0.0;
    params.estimator.pad_accel_sigma_mps2 = 0.0;
    let mut lp = ControlLoop::new(LoopConfig::new(params, CameraRig::h20t(), pad("visual")));
    let mut v = RecordingVehicle::new();
    let gimbal = GimbalAngles {
        phi_g_deg: 0.0,
        theta_g_deg: 45.0,
    };
    v.telemetry.gimbal = gimbal;
    v.telemetry.velocity_ned_mps = [1.0, 0.0, 0.0];
    let ahead = |t: u64| 10.0 - t as f64 / 1000.0;
    let ray = |t: u64| nalgebra::Vector3::new(ahead(t), 0.0, 10.0).normalize();
    let theta = |t: u64| ahead(t).atan2(10.0).to_degrees();
    tick(&mut lp, &mut v, ms(0), None, arm());
    for t in (50..=3000).step_by(50) {
        let d = (t % 100 == 0).then(|| detection_along(ms(t), gimbal, ray(t)));
        tick(&mut lp, &mut v, ms(t), d.as_ref(), OperatorInput::default());
    }
    let r = tick(&mut lp, &mut v, ms(4000), None, OperatorInput::default());
    let a = r.angles.expect("the pad is still present");
    // Carried through rotations only, theta would stay the last frame's: 4 deg off.
    assert!((theta(3000) - theta(4000)) > 3.5);
    assert!(
        (a.theta - theta(4000)).abs() < 0.3,
        "{a:?} vs {}",
        theta(4000)
    );
    let e = r.estimate.expect("an estimate");
    let h = e.height_m.expect("the height is learnt from the motion");
    assert!((h - 10.0).abs() < 1.0, "{h}");
}

#[test]
fn down_is_sent_again_while_the_gimbal_does_not_read_down_but_not_more_than_once_a_second() {
    let (mut lp, mut v) = (control_loop(), RecordingVehicle::new());
    let t = fly_to_commit(&mut lp, &mut v);
    let downs = |v: &RecordingVehicle| v.count(|c| *c == Call::Gimbal(GimbalCommand::Down));
    let before = downs(&v);
    // Reading down: Down is not repeated.
    for i in 1..=30 {
        let now = t + ms(50 * i);
        let d = centred_detection(now, "visual");
        tick(&mut lp, &mut v, now, Some(&d), OperatorInput::default());
    }
    assert_eq!(downs(&v), before);
    // The yaw reading drifts 1.5 deg off centre (past gimbal_down_deg): Down again, once a
    // second at most, for as long as it reads so.
    v.telemetry.gimbal = GimbalAngles {
        phi_g_deg: 1.5,
        ..GimbalAngles::DOWN
    };
    let t = t + ms(1500);
    for i in 1..=50 {
        let now = t + ms(50 * i);
        tick(&mut lp, &mut v, now, None, OperatorInput::default());
    }
    let resent = downs(&v) - before;
    assert!((2..=3).contains(&resent), "{resent}");
}

#[test]
fn the_pads_side_on_the_level_plane_is_its_side_over_the_height_wherever_the_camera_points() {
    use alight_core::geometry::{offset_of_ray, pixel_of_offset};
    let rig = CameraRig::h20t();
    let model = rig.sensor(Sensor::Wide);
    // A 1 m pad 10 m below, straight down and 6 m ahead (seen with the gimbal pitched 30 deg
    // up from nadir, off the frame's centre), turned 20 deg: its corners' rays meet the plane
    // one unit below in a square of side 0.1 either way.
    for (ahead_m, gimbal) in [
        (0.0, GimbalAngles::DOWN),
        (
            6.0,
            GimbalAngles {
                phi_g_deg: 3.0,
                theta_g_deg: 30.0,
            },
        ),
    ] {
        let (s, c) = 20.0_f64.to_radians().sin_cos();
        let corners = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]].map(|[x, y]| {
            let ray = nalgebra::Vector3::new(ahead_m + c * x - s * y, s * x + c * y, 10.0);
            let offset = offset_of_ray(gimbal, &ray).expect("in front of the camera");
            let (u, v) = pixel_of_offset(model, 1.0, offset);
            [u, v]
        });
        let pad = PadObservation {
            tags: vec![TagDetection {
                family: TagFamily::Tag36h11,
                id: 564,
                hamming: 0,
                margin: 100.0,
                center_px: [960.0, 540.0],
                corners_px: corners,
                homography: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            }],
            center_px: [960.0, 540.0],
            corners_px: corners,
            area_fraction: 0.01,
            psi_deg: 0.0,
        };
        let meta = FrameMeta {
            captured_at: Duration::ZERO,
            stamp: FrameStamp::Capture,
            sensor: Sensor::Wide,
            zoom: 1.0,
            gimbal,
            width: 1920,
            height: 1080,
        };
        let side = crate::detection::pad_side(&rig, &meta, &pad, 1.0).expect("below the horizon");
        assert!((side.side - 0.1).abs() < 1e-9, "{ahead_m}: {side:?}");
        // About 100 px a side: 1.4 % for a pixel's error on each corner.
        assert!(
            side.sigma > 0.01 * side.side && side.sigma < 0.03 * side.side,
            "{side:?}"
        );
        // The same frame downscaled to half its size measures the same side.
        let half = PadObservation {
            corners_px: corners.map(|[u, v]| [u / 2.0, v / 2.0]),
            ..pad.clone()
        };
        let half_meta = FrameMeta {
            width: 960,
            height: 540,
            ..meta
        };
        let again = crate::detection::pad_side(&rig, &half_meta, &half, 1.0).unwrap();
        assert!((again.side - 0.1).abs() < 1e-9, "{again:?}");
    }
}
