//! The [`Pilot`] for the real landing loop: `alight-autopilot`'s [`ControlLoop`] flying a
//! [`Vehicle`], with detection on a real-time [`DetectionWorker`] thread.
//!
//! The vehicle is any [`Vehicle`] (`alight-onboard` wires the simulator, the DJI Payload SDK and
//! MAVLink to it). Each tick: advance a simulated vehicle's clock to `now` (a real aircraft keeps
//! its own, [`VehicleClock`]), take the newest frame, hand it to the detector's single-slot
//! mailbox and to the video slot, take the newest detector result, and run one
//! [`ControlLoop::tick`] with the operator's requests.
//!
//! Frame-to-command latency ([`TickOutput::frame_to_command`]): from the instant the vehicle
//! handed a frame over (its submission to the detector, right after `latest_frame` returned it)
//! to the instant the velocity command of the tick that took that frame's detection returned
//! from a successful `send_velocity`, wall clock. It is measured on ticks that take a new
//! detection of the selected pad while armed; it spans the wait for the detector, the
//! detection, the wait for the next tick and the tick up to the send.

use crate::error::ServiceError;
use crate::pilot::{ArmRefused, OperatorActions, PadSummary, Pilot, TickOutput, VideoFrame};
use alight_autopilot::{
    ControlLoop, Detected, DetectionWorker, FlightHeader, LoopConfig, OperatorInput, TickRecord,
};
use alight_config::Config;
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::{DetectorSettings, PadLayout, Sensor};
use alight_vehicle::{Frame, Telemetry, Vehicle, VehicleClock, VehicleError, VehicleEvent};
use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Frames whose submission time is kept to measure detection time.
const SUBMITTED_KEPT: usize = 16;

/// The landing loop over a vehicle.
pub struct LoopPilot<V: Vehicle + VehicleClock> {
    control: ControlLoop,
    vehicle: V,
    worker: DetectionWorker,
    pads: BTreeMap<String, PadLayout>,
    last_now: Duration,
    last: Option<TickRecord>,
    submitted: VecDeque<(Duration, Instant)>,
    /// The newest detector result for the selected pad, for the video view.
    detections: Option<Arc<alight_vision::FrameDetections>>,
    /// How long a tick waits for the detection of the frame it just submitted (wall time).
    detection_wait: Duration,
}

impl<V: Vehicle + VehicleClock + 'static> LoopPilot<V> {
    /// The vehicle flown (the simulator's world, for a harness that acts in it between
    /// landings).
    pub fn vehicle_mut(&mut self) -> &mut V {
        &mut self.vehicle
    }

    /// Fly `vehicle` with `config`, following `pads[selected]` first.
    pub fn new(
        vehicle: V,
        config: LoopConfig,
        pads: BTreeMap<String, PadLayout>,
        detector: DetectorSettings,
    ) -> Result<Self, ServiceError> {
        let worker = DetectionWorker::spawn(config.pad.clone(), detector, config.camera.clone())
            .map_err(|e| ServiceError::setup("the detection worker", e))?;
        Ok(LoopPilot {
            control: ControlLoop::new(config),
            vehicle,
            worker,
            pads,
            last_now: Duration::ZERO,
            last: None,
            submitted: VecDeque::new(),
            detections: None,
            detection_wait: Duration::ZERO,
        })
    }

    /// Let each tick wait up to `wait` (wall time) for the detection of the frame it just
    /// handed to the detector, so the command computed from a frame is sent in the tick that
    /// fetched it rather than a period later. Zero (the default of [`LoopPilot::new`]) never
    /// waits; keep it well under the control period so ticks stay on time.
    pub fn with_detection_wait(mut self, wait: Duration) -> Self {
        self.detection_wait = wait;
        self
    }

    /// Fly `vehicle` with the validated configuration's policy, camera, safety limits, pads and
    /// detector, following `pad` first.
    pub fn from_config(vehicle: V, config: &Config, pad: PadLayout) -> Result<Self, ServiceError> {
        let loop_config = LoopConfig {
            policy: config.policy,
            camera: config.camera.clone(),
            pad,
            staleness_limit: config.service.staleness_limit,
            pilot_override_fraction: config.service.pilot_override_fraction,
            liveview_latency: config.service.liveview_latency,
        };
        // Half the control period: a detection that takes longer is used by the next tick,
        // and the tick still ends on time.
        let wait = config.service.control_period() / 2;
        Ok(
            Self::new(vehicle, loop_config, config.pads.clone(), config.detector)?
                .with_detection_wait(wait),
        )
    }

    /// The vehicle (for scoring a simulated run).
    pub fn vehicle(&self) -> &V {
        &self.vehicle
    }

    fn output(&mut self, record: TickRecord, frame: Option<alight_vehicle::Frame>) -> TickOutput {
        let detections = self.detections.clone();
        let video = frame.map(|frame| {
            Arc::new(VideoFrame {
                frame,
                mode: record.mode,
                detections,
            })
        });
        self.last = Some(record.clone());
        TickOutput {
            record,
            frame: video,
            detection_time: None,
            frame_to_command: None,
        }
    }
}

impl<V: Vehicle + VehicleClock + 'static> Pilot for LoopPilot<V> {
    fn pads(&self) -> Vec<PadSummary> {
        let selected = &self.control.pad().id;
        self.pads
            .values()
            .map(|p| PadSummary {
                id: p.id.clone(),
                name: p.name.clone(),
                sensor: p.sensor,
                tags: p
                    .tags
                    .iter()
                    .map(|t| format!("{}:{}", t.family, t.id))
                    .collect(),
                selected: &p.id == selected,
            })
            .collect()
    }

    fn flight_header(&self) -> FlightHeader {
        FlightHeader::new(self.control.config(), self.pads.values().cloned())
    }

    fn can_arm(&self) -> Result<(), ArmRefused> {
        let mode = self.control.mode();
        if mode.is_active() {
            return Err(ArmRefused::Active(mode));
        }
        let Some(last) = &self.last else {
            return Err(ArmRefused::NotTicked);
        };
        if !last.vehicle.link {
            return Err(ArmRefused::LinkDown);
        }
        if last.sensor.is_none() {
            return Err(ArmRefused::NoTelemetry);
        }
        if last.vehicle.on_ground {
            return Err(ArmRefused::OnGround);
        }
        Ok(())
    }

    fn tick(&mut self, now: Duration, operator: OperatorActions) -> TickOutput {
        let dt = now.saturating_sub(self.last_now);
        self.last_now = now.max(self.last_now);
        if !dt.is_zero() {
            self.vehicle.advance(dt);
        }
        let frame = self.vehicle.latest_frame();
        let frame_at = frame.as_ref().map(|f| f.captured_at);
        if let Some(f) = &frame {
            self.submitted.push_back((f.captured_at, Instant::now()));
            while self.submitted.len() > SUBMITTED_KEPT {
                self.submitted.pop_front();
            }
            self.worker
                .submit(f.clone(), self.control.expected_pad_px(f));
        }
        let detected = match &frame {
            Some(f) if !self.detection_wait.is_zero() => self
                .worker
                .wait_for(f.captured_at, Instant::now() + self.detection_wait),
            _ => self.worker.latest(),
        };
        // Detector time as the detector measured it; else submission to result.
        let detection_time = detected.as_ref().and_then(|d| match &d.result {
            Ok(found) => Some(found.elapsed),
            Err(_) => self
                .submitted
                .iter()
                .find(|(t, _)| *t == d.meta.captured_at)
                .map(|(_, at)| at.elapsed()),
        });
        if let Some(d) = &detected {
            if d.pad_id == self.control.pad().id {
                self.detections = d.result.as_ref().ok().cloned().map(Arc::new);
            }
        }
        let select_pad = operator
            .select_pad
            .as_ref()
            .and_then(|id| self.pads.get(id))
            .cloned();
        if let Some(p) = &select_pad {
            self.worker.set_pad(p.clone());
            self.detections = None;
        }
        let input = OperatorInput {
            arm: operator.arm,
            abort: operator.abort,
            select_pad,
        };
        let mut stamped = SendStamp {
            vehicle: &mut self.vehicle,
            velocity_sent_at: None,
        };
        let record = self
            .control
            .tick(&mut stamped, now, detected.as_ref(), frame_at, input);
        let took = self.control.took_new_detection() && record.armed;
        let frame_to_command = frame_to_command(detected.as_ref(), took, stamped.velocity_sent_at);
        let mut out = self.output(record, frame);
        out.detection_time = detection_time;
        out.frame_to_command = frame_to_command;
        out
    }

    fn shutdown(&mut self, now: Duration) -> TickOutput {
        let abort = self
            .control
            .mode()
            .is_active()
            .then_some(crate::pilot::AbortReason::Shutdown);
        self.tick(
            now,
            OperatorActions {
                abort,
                ..OperatorActions::default()
            },
        )
    }
}

/// Frame handed over to command sent, for a tick that `took` a new detection (`detected`) and
/// sent a velocity command at `sent_at`; `None` otherwise, or when the result carries no arrival.
fn frame_to_command(
    detected: Option<&Detected>,
    took: bool,
    sent_at: Option<Instant>,
) -> Option<Duration> {
    if !took {
        return None;
    }
    let arrived = detected?.arrived_at?;
    Some(sent_at?.saturating_duration_since(arrived))
}

/// The vehicle as one tick sees it: every call passed through, and the instant a velocity
/// command was accepted kept (the end of the frame-to-command latency). Lives for one tick.
struct SendStamp<'a, V> {
    vehicle: &'a mut V,
    velocity_sent_at: Option<Instant>,
}

impl<V: Vehicle> Vehicle for SendStamp<'_, V> {
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        self.vehicle.telemetry()
    }
    fn latest_frame(&mut self) -> Option<Frame> {
        self.vehicle.latest_frame()
    }
    fn poll_event(&mut self) -> Option<VehicleEvent> {
        self.vehicle.poll_event()
    }
    fn obtain_authority(&mut self) -> Result<(), VehicleError> {
        self.vehicle.obtain_authority()
    }
    fn release_authority(&mut self) -> Result<(), VehicleError> {
        self.vehicle.release_authority()
    }
    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError> {
        let sent = self.vehicle.send_velocity(velocity);
        if sent.is_ok() {
            self.velocity_sent_at = Some(Instant::now());
        }
        sent
    }
    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError> {
        self.vehicle.gimbal(command)
    }
    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError> {
        self.vehicle.set_stream(sensor)
    }
    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError> {
        self.vehicle.zoom(action)
    }
    fn start_landing(&mut self) -> Result<(), VehicleError> {
        self.vehicle.start_landing()
    }
    fn confirm_landing(&mut self) -> Result<(), VehicleError> {
        self.vehicle.confirm_landing()
    }
    fn cancel_landing(&mut self) -> Result<(), VehicleError> {
        self.vehicle.cancel_landing()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detected(arrived_at: Option<Instant>) -> Detected {
        Detected {
            meta: alight_autopilot::FrameMeta {
                captured_at: Duration::ZERO,
                stamp: alight_vehicle::FrameStamp::Capture,
                sensor: Sensor::Ir,
                zoom: 1.0,
                gimbal: alight_core::GimbalAngles::DOWN,
                width: 640,
                height: 512,
            },
            pad_id: "active-ir".into(),
            result: Err(alight_autopilot::DetectionError::Detector(
                std::sync::Arc::new(alight_vision::VisionError::DetectorCreate),
            )),
            arrived_at,
        }
    }

    #[test]
    fn frame_to_command_runs_from_arrival_to_the_send_of_the_tick_that_took_it() {
        let arrived = Instant::now();
        let sent = arrived + Duration::from_millis(37);
        let d = detected(Some(arrived));
        assert_eq!(
            frame_to_command(Some(&d), true, Some(sent)),
            Some(Duration::from_millis(37))
        );
        assert_eq!(frame_to_command(Some(&d), false, Some(sent)), None);
        assert_eq!(frame_to_command(Some(&d), true, None), None, "nothing sent");
        assert_eq!(frame_to_command(None, true, Some(sent)), None);
        let lock_step = detected(None);
        assert_eq!(frame_to_command(Some(&lock_step), true, Some(sent)), None);
    }
}
