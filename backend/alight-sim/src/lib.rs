//! alight's simulator: a mock drone behind [`alight_vehicle::Vehicle`] that renders real camera
//! frames, so whole landings run headless through the real detector and policy.
//!
//! Lock-step: the runner calls [`Sim::advance`] with a time step, then uses the `Vehicle` trait
//! exactly as it would on the aircraft. Frames are rendered on demand: `latest_frame` renders
//! only when the streaming sensor's frame clock says a frame is due, so frames nobody consumes
//! cost nothing. Nothing above the trait sees ground truth; [`Sim::truth`] and
//! [`Sim::touchdown`] are for scoring and logs.
//!
//! Choices the trait leaves open, documented here:
//! - telemetry dropout: `telemetry()` returns `Err(LinkLost)` (and commands fail the same way)
//!   for the scripted interval, with `LinkLost` / `LinkRestored` events at its ends; no frames
//!   arrive during it; the last velocity command expires and the aircraft hovers.
//! - pilot override: a stick deflection over 10 % takes authority away at once
//!   (`AuthorityLost`), cancels a flight-controller landing, and the pilot's sticks fly the
//!   aircraft (`pitch` positive = forward, `roll` = right, `throttle` = up, `yaw` = clockwise).
//! - the camera sits at the drone's centre; the touchdown error is measured from that point.
//!
//! # Layout
//! - [`scenario`]: scenario TOML (raw, validated), errors with file, key and reason.
//! - [`hardware`]: alight's camera rig (the nominal model), gimbal, flight-controller facts
//!   ([`Hardware::h20t`]).
//! - [`optics`]: the world's true camera per sensor (`[truth.*]`), apart from the rig.
//! - [`world`]: terrain height field, pad pose, wind with gusts, seeded value noise.
//! - [`drone`]: velocity loop with lag, limits and wind leak; ground contact; FC landing.
//! - [`payload`]: gimbal modes and limits; camera zoom, stream switch, frame clock.
//! - [`faults`]: the scripted faults by time.
//! - [`pose`]: camera pose, projections, the true direction to a point.
//! - [`render`]: OpenCV frame rendering (ground, sky, pad, heat reflection, blur, noise).
//! - [`target`]: views of a chessboard calibration target through the world's camera.
//! - [`cpu`]: `[cpu]`: the detector's time on the onboard computer (applied by the runner).
//! - [`liveview`]: `[liveview]`: frames rendered from the world at capture, delivered at
//!   arrival through H.264 and stamped as the PSDK backend stamps them.
//! - [`effects`]: what the camera does to a frame after it is drawn (`[effects]`: motion blur,
//!   defocus, exposure, shadow, glare, IR fixed pattern and noise).
//! - [`mavlink_fc`]: the simulator behind a MAVLink endpoint on loopback UDP, as an ArduCopter
//!   flight controller (for alight's MAVLink backend, through real sockets).
//! - [`pointmass`]: `alight demo`'s world without images (point-mass drone, ideal gimbal, zoom
//!   and direction sensor) that flies the policy: its logic and gains, nothing of the camera.
//! - [`Sim`] (this file): the whole aircraft, the `Vehicle` implementation, truth, touchdown.

pub mod aircraft;
pub mod clip;
pub mod cpu;
pub mod drone;
pub mod effects;
pub mod error;
pub mod faults;
pub mod hardware;
pub mod liveview;
pub mod mavlink_fc;
pub mod motion;
pub mod optics;
pub mod payload;
pub mod pointmass;
pub mod pose;
pub mod render;
pub mod scenario;
pub mod target;
pub mod world;

pub use error::{ConfigError, SimError};
pub use hardware::Hardware;
pub use render::PadTextureFn;
pub use scenario::{Conditions, PadIr, Scenario};

use aircraft::{GimbalReporter, LandingDrift, Stabiliser, Tilt};
use alight_core::angle::wrap_deg;
use alight_core::{
    GimbalAngles, GimbalCommand, OffsetAngles, PadLayout, Sensor, Velocity, ZoomAction,
};
use alight_vehicle::{
    FlightStatus, Frame, FrameStamp, PixelFormat, Sticks, Telemetry, Vehicle, VehicleClock,
    VehicleError, VehicleEvent,
};
use drone::Drone;
use faults::FaultSchedule;
use liveview::{Capture, Decoded, H264Link, LiveView};
use nalgebra::Vector3;
use opencv::core::Mat;
use opencv::prelude::*;
use optics::TrueCamera;
use payload::{Camera, Gimbal};
use pose::CameraPose;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use render::{HeatReflection, PadView, Renderer, Scene};
use serde::Serialize;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;
use world::{PadPose, Terrain, Wind};

/// The simulated aircraft's own rule: a stick deflection over this fraction of the range takes
/// joystick authority back from the payload, whatever alight is set to (DJI's flight
/// controller does; SPEC §6 gives the figure). The world's, not alight's
/// `pilot_override_fraction`.
const AIRCRAFT_STICK_OVERRIDE: f64 = 0.1;

/// Ground truth at the current time, for scoring and logs (never for the landing loop).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Truth {
    pub time_s: f64,
    /// Drone (and camera) position, NED m from the take-off point.
    pub position_ned_m: [f64; 3],
    pub velocity_ned_mps: [f64; 3],
    pub heading_deg: f64,
    /// Height above the ground directly below, m.
    pub altitude_above_ground_m: f64,
    /// Height above the pad's surface, m.
    pub height_above_pad_m: f64,
    pub pad_north_m: f64,
    pub pad_east_m: f64,
    pub pad_height_m: f64,
    pub pad_yaw_deg: f64,
    /// The pad's ground velocity, m/s north and east (zero unless `[pad.motion]`).
    pub pad_velocity_ne_mps: [f64; 2],
    /// Horizontal distance from the point under the camera to the pad centre, m.
    pub pad_distance_m: f64,
    /// True direction from the camera to the pad centre (SPEC §3): pan from the heading.
    pub phi_deg: f64,
    /// True direction: angle from straight down.
    pub theta_deg: f64,
    /// The pad centre's offset from the optical axis; `None` when behind the camera.
    pub offset: Option<OffsetAngles>,
    /// Where the pad centre is in the streaming sensor's frame through the TRUE camera
    /// (distortion included), px; `None` when behind the camera.
    pub pad_center_px: Option<[f64; 2]>,
    /// Pad heading minus drone heading, wrapped.
    pub psi_deg: f64,
    pub gimbal: GimbalAngles,
    /// What the gimbal reports (bias, offset, deadband, noise: `[gimbal]`).
    pub gimbal_reported: GimbalAngles,
    /// The airframe's roll and pitch, deg.
    pub roll_deg: f64,
    pub pitch_deg: f64,
    /// The camera's tilt the gimbal has not yet cancelled (roll, pitch), deg.
    pub camera_tilt_deg: [f64; 2],
    pub sensor: Sensor,
    /// Zoom of the streaming sensor (1 for wide and IR).
    pub zoom: f64,
    /// Whether the pad is in the scene (not covered by a fault).
    pub pad_visible: bool,
    pub on_ground: bool,
    pub motors_stopped: bool,
    pub authority: bool,
}

/// A frame arriving now, before rendering: its stamp and annotations, and the world it shows.
struct Arrival {
    stamp: Duration,
    /// What `stamp`, `gimbal` and `zoom` stand for.
    kind: FrameStamp,
    sensor: Sensor,
    zoom: f64,
    gimbal: GimbalAngles,
    capture: Capture,
}

/// The first ground contact after flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Touchdown {
    /// Horizontal distance from the pad centre to the point under the camera, m (SPEC §7).
    pub error_m: f64,
    /// Whether the landing-skid footprint touches the pad.
    pub on_pad: bool,
    /// Simulated time of contact.
    #[serde(rename = "time_s", serialize_with = "secs")]
    pub time: Duration,
    /// Vertical speed at contact, m/s downward.
    pub vertical_speed_mps: f64,
    pub horizontal_speed_mps: f64,
    /// How fast the skids and the surface under them closed, m/s: the vertical speed plus the
    /// rate the surface rose there (a heaving deck). The vertical speed on still ground.
    pub closing_speed_mps: f64,
    /// Horizontal speed relative to the pad at contact, m/s (the horizontal speed on a pad that
    /// lies still).
    pub relative_speed_mps: f64,
    /// The pad's own speed at contact, m/s.
    pub pad_speed_mps: f64,
    /// The surface closed faster than [`HARD_TOUCHDOWN_CLOSING_MPS`].
    pub hard: bool,
}

/// A touchdown that closes on its surface faster than this is hard, m/s: about one and a half
/// times the flight controller's own landing speed (0.7 m/s on the M350), what a deck rising
/// at its fastest adds to it in a moderate sea.
pub const HARD_TOUCHDOWN_CLOSING_MPS: f64 = 1.1;

/// The pad at the first contact, and how fast the surface under the skids rose then.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ContactPad {
    pose: PadPose,
    velocity_ne: [f64; 2],
    surface_rise_mps: f64,
}

fn secs<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

/// The simulated aircraft.
pub struct Sim {
    scenario: Scenario,
    hw: Hardware,
    /// The world's camera (the scenario's `[truth.*]` over `hw.rig`): frames, pad corners and
    /// truth use it; alight only ever sees `hw.rig` through its own configuration.
    true_camera: TrueCamera,
    layout: PadLayout,
    now: Duration,
    drone: Drone,
    gimbal: Gimbal,
    /// How the gimbal reports its angles (telemetry and frames carry the report).
    reporter: GimbalReporter,
    /// How well the gimbal cancels the airframe's tilt, and what it leaves.
    stabiliser: Stabiliser,
    camera_tilt: Tilt,
    /// The airframe's roll and pitch (telemetry's attitude).
    attitude: Tilt,
    camera: Camera,
    wind: Wind,
    terrain: Terrain,
    faults: FaultSchedule,
    /// The link the `telemetry_dropout` fault cuts lies outside: a MAVLink flight controller
    /// in front of the aircraft silences its own link, and its commands to the aircraft go on.
    link_outside: bool,
    /// The pad now: where it started, the scripted moves, and its own motion.
    pad: PadPose,
    /// The pad without its own motion: the start and the scripted moves.
    pad_base: PadPose,
    /// Its trajectory (`[pad.motion]`), and its ground velocity now, m/s north and east.
    pad_motion: Option<motion::PadMotion>,
    pad_velocity_ne: [f64; 2],
    /// The pad at the start of the last step.
    pad_before_step: PadPose,
    contact_pad: Option<ContactPad>,
    renderer: Renderer,
    effects: effects::Effects,
    /// The camera's angular rate (rad/s) and velocity (m/s) in its own axes over the last step.
    camera_motion: (Vector3<f64>, Vector3<f64>),
    /// When the zoom factor last changed and the stream last switched sensors.
    last_zoom_change: Option<Duration>,
    last_switch: Option<Duration>,
    frame: Mat,
    rng: ChaCha8Rng,
    authority: bool,
    last_velocity: Option<(Velocity, Duration)>,
    events: VecDeque<VehicleEvent>,
    link_down: bool,
    frames_rendered: u64,
    /// What the last frame delivered was rendered from (the world at its capture).
    delivered: Option<Capture>,
    render_error: Option<SimError>,
    /// The live-view model; `None` when it passes frames through as rendered now.
    liveview: Option<LiveView>,
    h264: Option<H264Link>,
    /// The gimbal of the newest telemetry read (what the PSDK backend stamps frames with).
    newest_gimbal: Option<GimbalAngles>,
}

impl Sim {
    /// A simulation of `scenario` on `hardware` with the pad `layout` (the pad the scenario
    /// names), its texture drawn by `alight_vision::render_pad`.
    pub fn new(
        scenario: &Scenario,
        hardware: Hardware,
        layout: PadLayout,
    ) -> Result<Sim, SimError> {
        let pad = layout.clone();
        let texture: PadTextureFn =
            Box::new(move |side| alight_vision::render_pad(&pad, side).map_err(|e| e.to_string()));
        Sim::with_pad_texture(scenario, hardware, layout, texture)
    }

    /// A simulation of `scenario` on `hardware` with the pad `layout` (the pad the scenario
    /// names), its texture produced by `pad_texture`.
    pub fn with_pad_texture(
        scenario: &Scenario,
        hardware: Hardware,
        layout: PadLayout,
        pad_texture: PadTextureFn,
    ) -> Result<Sim, SimError> {
        hardware.validate()?;
        let true_camera = scenario.truth.resolve(&hardware.rig)?;
        if layout.id != scenario.pad.id {
            return Err(ConfigError::new(
                alight_config::ErrorKind::MissingReference,
                "<scenario>",
                "pad.id",
                format!(
                    "scenario names pad `{}` but layout `{}` was given",
                    scenario.pad.id, layout.id
                ),
            )
            .into());
        }
        let s = &scenario.start;
        let (sb, cb) = s.bearing_deg.to_radians().sin_cos();
        let pad = PadPose {
            north_m: s.distance_m * cb,
            east_m: s.distance_m * sb,
            height_m: scenario.pad.height_m,
            yaw_deg: wrap_deg(scenario.pad.yaw_deg),
            side_m: scenario.pad.side_m,
            slope_ne: [0.0, 0.0],
        };
        let terrain = Terrain::new(scenario.terrain, scenario.seed);
        let start_up = scenario.pad.height_m + s.altitude_m;
        let ground = terrain.height(0.0, 0.0, &pad);
        if start_up - ground < 0.5 {
            return Err(ConfigError::new(
                alight_config::ErrorKind::OutOfRange,
                "<scenario>",
                "start.altitude_m",
                format!(
                    "the drone would start {:.1} m above the ground below it (at least 0.5 m)",
                    start_up - ground
                ),
            )
            .into());
        }
        let drone = Drone::new(
            scenario.drone,
            hardware.flight,
            LandingDrift::new(scenario.landing, scenario.seed),
            Vector3::new(0.0, 0.0, -start_up),
            s.heading_deg,
        );
        let gimbal = Gimbal::new(hardware.gimbal, s.gimbal_pitch_deg, s.gimbal_yaw_deg);
        let mut reporter = GimbalReporter::new(scenario.gimbal, scenario.seed);
        reporter.sample(Duration::ZERO, gimbal.dji_deg());
        let camera = Camera::new(
            hardware.camera,
            &hardware.rig.zoom,
            scenario.sensor,
            scenario.zoom,
        );
        let spec = scenario.liveview;
        let h264 = match spec.h264 {
            Some(h) => Some(H264Link::new(h)?),
            None => None,
        };
        let liveview = (!spec.is_pass_through()).then(|| LiveView::new(spec, scenario.seed));
        let mut sim = Sim {
            wind: Wind::new(scenario.wind, scenario.seed),
            faults: FaultSchedule::new(scenario.faults.clone()),
            link_outside: false,
            renderer: Renderer::new(pad_texture, scenario.seed)?.with_decoys(
                scenario
                    .decoys
                    .iter()
                    .map(|d| PadPose {
                        north_m: pad.north_m + d.north_m,
                        east_m: pad.east_m + d.east_m,
                        yaw_deg: wrap_deg(d.yaw_deg),
                        side_m: d.side_m,
                        ..pad
                    })
                    .collect(),
            ),
            effects: effects::Effects::new(scenario.seed)?,
            camera_motion: (Vector3::zeros(), Vector3::zeros()),
            last_zoom_change: None,
            last_switch: None,
            rng: ChaCha8Rng::seed_from_u64(scenario.seed ^ 0x6672_616d_6573),
            scenario: scenario.clone(),
            hw: hardware,
            true_camera,
            layout,
            now: Duration::ZERO,
            drone,
            gimbal,
            reporter,
            stabiliser: Stabiliser::new(scenario.gimbal.stabilisation_lag),
            camera_tilt: Tilt::default(),
            attitude: Tilt::default(),
            camera,
            terrain,
            pad,
            pad_base: pad,
            pad_motion: scenario.pad.motion.map(motion::PadMotion::new),
            pad_velocity_ne: [0.0, 0.0],
            pad_before_step: pad,
            contact_pad: None,
            frame: Mat::default(),
            authority: false,
            last_velocity: None,
            events: VecDeque::new(),
            link_down: false,
            frames_rendered: 0,
            delivered: None,
            render_error: None,
            liveview,
            h264,
            newest_gimbal: None,
        };
        sim.record_capture();
        Ok(sim)
    }

    /// The pilot carries the aircraft back to the scenario's start for another landing (a soak
    /// of back-to-back landings): airframe, gimbal and camera as at the start, the motors
    /// running, authority with the pilot. The clock, the wind, the pad's motion and the fault
    /// schedule go on; the landing drift draws anew (`landings` mixes into its seed).
    pub fn relaunch(&mut self, landings: u64) {
        let scenario = &self.scenario;
        let s = &scenario.start;
        let start_up = scenario.pad.height_m + s.altitude_m;
        let seed = scenario.seed ^ landings.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        self.drone = Drone::new(
            scenario.drone,
            self.hw.flight,
            LandingDrift::new(scenario.landing, seed),
            Vector3::new(0.0, 0.0, -start_up),
            s.heading_deg,
        );
        self.gimbal = Gimbal::new(self.hw.gimbal, s.gimbal_pitch_deg, s.gimbal_yaw_deg);
        self.reporter.sample(self.now, self.gimbal.dji_deg());
        self.camera = Camera::new(
            self.hw.camera,
            &self.hw.rig.zoom,
            scenario.sensor,
            scenario.zoom,
        );
        self.camera_tilt = Tilt::default();
        self.attitude = Tilt::default();
        self.camera_motion = (Vector3::zeros(), Vector3::zeros());
        self.authority = false;
        self.last_velocity = None;
        self.contact_pad = None;
        self.record_capture();
    }

    /// Simulated time since the start.
    /// The flight controller's status (on the ground, motors running, in the air).
    pub fn flight_status(&self) -> FlightStatus {
        self.drone.status
    }

    pub fn now(&self) -> Duration {
        self.now
    }

    /// Whether the flight controller flies velocity commands through a position controller
    /// (ArduCopter's GUIDED, LOITER and LAND alike), so that gusts drift the aircraft only by
    /// the share its landing's position hold lets through ([`aircraft::LandingTruth`]), or, as
    /// DJI's joystick velocity mode does (the default), through its velocity loop alone.
    pub fn set_position_controlled(&mut self, on: bool) {
        self.drone.position_controlled = on;
    }

    /// The link the `telemetry_dropout` fault cuts is outside the aircraft (a MAVLink flight
    /// controller's link to the companion computer): the fault's `LinkLost` and `LinkRestored`
    /// events still come, for the flight controller to silence its link by, but the aircraft
    /// keeps flying, pointing and streaming what it is told.
    pub fn set_link_outside(&mut self, outside: bool) {
        self.link_outside = outside;
    }

    /// A MAVLink autopilot's disarm (ArduCopter's LAND ends with one once its land detector
    /// has fired): the motors stop, on the ground only. True when they stopped.
    pub fn disarm(&mut self) -> bool {
        self.drone.disarm()
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    pub fn hardware(&self) -> &Hardware {
        &self.hw
    }

    /// The world's true camera (for scoring and tests, like [`Sim::truth`]; never for the
    /// landing loop, which reads its own configuration).
    pub fn true_camera(&self) -> &TrueCamera {
        &self.true_camera
    }

    /// The streaming sensor's true intrinsics now.
    fn true_intrinsics(&self) -> optics::Intrinsics {
        self.true_camera
            .sensor(self.camera.sensor())
            .at(self.camera.stream_zoom())
    }

    /// The pad layout being landed on.
    pub fn layout(&self) -> &PadLayout {
        &self.layout
    }

    /// How many frames have been rendered (the simulator's main cost).
    pub fn frames_rendered(&self) -> u64 {
        self.frames_rendered
    }

    /// The pad's true corners in the last frame [`Vehicle::latest_frame`] delivered, as the
    /// world was at that frame's capture (the live view's latency included), or `None` when
    /// the pad was not in it. Ground truth for a detector that ran on that frame;
    /// [`Sim::pad_corners_px`] is the world now, a latency later.
    pub fn delivered_corners_px(&self) -> Option<[[f64; 2]; 4]> {
        let c = self.delivered.as_ref().filter(|c| c.pad.visible)?;
        render::pad_corners_px(
            &c.pose,
            &c.camera,
            &c.pad.pose,
            self.scenario.render.max_range_m,
        )
    }

    /// The last rendering failure, if any (then `latest_frame` returned `None`). Taken.
    pub fn take_render_error(&mut self) -> Option<SimError> {
        self.render_error.take()
    }

    /// Where the gimbal stands in its travel: DJI pitch and yaw relative to the nose, degrees,
    /// the yaw unwrapped (a gimbal of +-320 deg at +320 is not at -40 for its stops).
    pub fn gimbal_travel_deg(&self) -> (f64, f64) {
        self.gimbal.dji_deg()
    }

    /// Ground height at `(north, east)`, m up from the take-off ground.
    pub fn ground_height(&self, north_m: f64, east_m: f64) -> f64 {
        self.terrain.height(north_m, east_m, &self.pad)
    }

    fn pilot_velocity(sticks: &Sticks) -> Velocity {
        Velocity {
            forward_mps: sticks.pitch * 10.0,
            right_mps: sticks.roll * 10.0,
            up_mps: sticks.throttle * 4.0,
            yaw_rate_dps: sticks.yaw * 90.0,
        }
    }

    /// Advance the world by `dt`: faults, wind, the airframe, the gimbal, the camera.
    pub fn advance(&mut self, dt: Duration) {
        let (t0, t1) = (self.now, self.now + dt);
        self.move_pad(t0, t1, dt);
        let down = self.faults.link_down(t0);
        if down != self.link_down {
            self.link_down = down;
            self.events.push_back(if down {
                VehicleEvent::LinkLost
            } else {
                VehicleEvent::LinkRestored
            });
        }
        let sticks = self.faults.sticks(t0);
        let pilot = sticks.max_deflection() > AIRCRAFT_STICK_OVERRIDE;
        if pilot {
            if self.authority {
                self.authority = false;
                self.last_velocity = None;
                self.events.push_back(VehicleEvent::AuthorityLost {
                    reason: "pilot stick override".into(),
                });
            }
            self.drone.cancel_landing();
        }
        let command = if pilot {
            Self::pilot_velocity(&sticks)
        } else {
            match self.last_velocity {
                Some((v, at))
                    if self.authority
                        && t0.saturating_sub(at) <= self.hw.flight.command_timeout =>
                {
                    v
                }
                _ => Velocity::ZERO,
            }
        };
        let before = (
            self.camera_pose(),
            self.camera.lens_zoom(),
            self.camera.sensor(),
        );
        self.wind.advance(dt);
        let p = self.drone.position_ned;
        let ground = self.terrain.height(p.x, p.y, &self.pad);
        // The attitude follows the thrust: the velocity loop's acceleration (smooth, a first-
        // order lag) and the drag of the air-relative velocity. The ground velocity's gust
        // steps are the simulator's kinematic shortcut for the wind's push, not accelerations
        // the airframe tilts for.
        let loop_before = self.drone.loop_velocity_ned();
        let air = self.wind.velocity_ne();
        let had_contact = self.drone.first_contact.is_some();
        self.drone.advance(t0, dt, command, air, ground);
        if !had_contact {
            if let Some(c) = self.drone.first_contact {
                self.contact_pad = Some(ContactPad {
                    pose: self.pad,
                    velocity_ne: self.pad_velocity_ne,
                    surface_rise_mps: self.surface_rise_mps(c.north_m, c.east_m, dt),
                });
            }
        }
        let (lv, v) = (self.drone.loop_velocity_ned(), self.drone.velocity_ned);
        let dts = dt.as_secs_f64();
        self.attitude = if self.drone.status.on_ground() || dts <= 0.0 {
            Tilt::default()
        } else {
            Tilt::of(
                [(lv.x - loop_before.x) / dts, (lv.y - loop_before.y) / dts],
                [v.x - air[0], v.y - air[1]],
                self.drone.heading_deg,
            )
        };
        self.camera_tilt = self.stabiliser.advance(dt, self.attitude);
        self.gimbal.advance(dt, self.faults.gimbal_stuck(t0));
        self.reporter.sample(t1, self.gimbal.dji_deg());
        self.camera.advance(t0, dt);
        self.note_camera_motion(before, dt, t1);
        if self.drone.confirmation_requested {
            self.drone.confirmation_requested = false;
            self.events
                .push_back(VehicleEvent::LandingConfirmationNeeded);
        }
        self.now = t1;
        self.record_capture();
    }

    /// Move the pad over `[t0, t1]`: the scripted moves, then its own motion. An aircraft
    /// standing on it rides along.
    fn move_pad(&mut self, t0: Duration, t1: Duration, dt: Duration) {
        for (dn, de, dyaw) in self.faults.pad_moves(t0, t1) {
            self.pad_base.north_m += dn;
            self.pad_base.east_m += de;
            self.pad_base.yaw_deg = wrap_deg(self.pad_base.yaw_deg + dyaw);
        }
        let before = self.pad;
        self.pad_before_step = before;
        self.pad = self.pad_base;
        if let Some(m) = self.pad_motion.as_mut() {
            m.advance(dt);
            let o = m.offset();
            self.pad.north_m += o.north_m;
            self.pad.east_m += o.east_m;
            self.pad.height_m += o.up_m;
            self.pad.yaw_deg = wrap_deg(self.pad.yaw_deg + o.yaw_deg);
            self.pad.slope_ne = o.slope_ne;
            self.pad_velocity_ne = o.velocity_ne;
        }
        if self.drone.status.on_ground() && self.pad_motion.is_some() {
            let p = self.drone.position_ned;
            let on_deck = (p.x - before.north_m).hypot(p.y - before.east_m) <= before.side_m + 2.0;
            if on_deck {
                self.drone.position_ned.x += self.pad.north_m - before.north_m;
                self.drone.position_ned.y += self.pad.east_m - before.east_m;
                let q = self.drone.position_ned;
                self.drone.position_ned.z = -self.terrain.height(q.x, q.y, &self.pad);
            }
        }
    }

    /// How fast the pad's surface rose over the last step (`dt`) under `(north, east)`, m/s,
    /// the point followed along with the pad (its heave and tilt, not its travel).
    fn surface_rise_mps(&self, north_m: f64, east_m: f64, dt: Duration) -> f64 {
        let dts = dt.as_secs_f64();
        if dts <= 0.0 {
            return 0.0;
        }
        let (b, p) = (&self.pad_before_step, &self.pad);
        let (n0, e0) = (
            north_m - (p.north_m - b.north_m),
            east_m - (p.east_m - b.east_m),
        );
        (p.surface_height(north_m, east_m) - b.surface_height(n0, e0)) / dts
    }

    /// Keep what a frame captured now would show, for the live view to render when (and if)
    /// the frame is fetched after its latency.
    fn record_capture(&mut self) {
        if self.liveview.is_some() {
            let capture = self.capture();
            if let Some(lv) = self.liveview.as_mut() {
                lv.record(self.now, capture);
            }
        }
    }

    /// The camera's rates over the step that started at `before`, and when its zoom or stream
    /// last changed (for the frame effects).
    fn note_camera_motion(
        &mut self,
        before: (CameraPose, f64, Sensor),
        dt: Duration,
        t1: Duration,
    ) {
        let after = self.camera_pose();
        let dts = dt.as_secs_f64();
        if dts > 0.0 {
            // Rotation from the old camera axes to the new, as an angle-axis in camera axes.
            let rel = before.0.rotation.transpose() * after.rotation;
            let omega = nalgebra::Rotation3::from_matrix_unchecked(rel).scaled_axis() / dts;
            let v = after.rotation.transpose() * self.drone.velocity_ned;
            self.camera_motion = (omega, v);
        }
        if self.camera.lens_zoom() != before.1 {
            self.last_zoom_change = Some(t1);
        }
        if self.camera.sensor() != before.2 {
            self.last_switch = Some(t1);
        }
    }

    fn camera_pose(&self) -> CameraPose {
        CameraPose::new(
            self.drone.position_ned,
            self.drone.heading_deg,
            self.gimbal.angles(),
        )
        .tilted(&self.camera_tilt.rotation())
    }

    fn pad_centre_ned(&self) -> Vector3<f64> {
        Vector3::new(self.pad.north_m, self.pad.east_m, -self.pad.height_m)
    }

    /// Ground truth now.
    pub fn truth(&self) -> Truth {
        let p = self.drone.position_ned;
        let pose = self.camera_pose();
        let centre = self.pad_centre_ned();
        let (phi, theta) = pose.direction_to(&centre);
        let ground = self.terrain.height(p.x, p.y, &self.pad);
        Truth {
            time_s: self.now.as_secs_f64(),
            position_ned_m: [p.x, p.y, p.z],
            velocity_ned_mps: [
                self.drone.velocity_ned.x,
                self.drone.velocity_ned.y,
                self.drone.velocity_ned.z,
            ],
            heading_deg: self.drone.heading_deg,
            altitude_above_ground_m: -p.z - ground,
            height_above_pad_m: -p.z - self.pad.height_m,
            pad_north_m: self.pad.north_m,
            pad_east_m: self.pad.east_m,
            pad_height_m: self.pad.height_m,
            pad_yaw_deg: self.pad.yaw_deg,
            pad_velocity_ne_mps: self.pad_velocity_ne,
            pad_distance_m: (p.x - self.pad.north_m).hypot(p.y - self.pad.east_m),
            phi_deg: phi,
            theta_deg: theta,
            offset: pose.offset_of(&centre),
            pad_center_px: pose
                .pixel_of(&self.true_intrinsics(), &centre)
                .map(|(u, v)| [u, v]),
            psi_deg: wrap_deg(self.pad.yaw_deg - self.drone.heading_deg),
            gimbal: self.gimbal.angles(),
            gimbal_reported: self.reporter.report(),
            roll_deg: self.attitude.roll_deg,
            pitch_deg: self.attitude.pitch_deg,
            camera_tilt_deg: [self.camera_tilt.roll_deg, self.camera_tilt.pitch_deg],
            sensor: self.camera.sensor(),
            zoom: self.camera.stream_zoom(),
            pad_visible: !self.faults.pad_hidden(self.now),
            on_ground: self.drone.status.on_ground(),
            motors_stopped: self.drone.motors_stopped(),
            authority: self.authority,
        }
    }

    /// Where the pad's corners are in the frame the streaming sensor would render now (ground
    /// truth for the detector's corners; pixel centres at integers), or `None` when the pad is
    /// hidden, behind the camera or out of rendering range. Corners in the pad's drawing
    /// order, which need not be the detector's.
    pub fn pad_corners_px(&self) -> Option<[[f64; 2]; 4]> {
        if self.faults.pad_hidden(self.now) {
            return None;
        }
        render::pad_corners_px(
            &self.camera_pose(),
            &self.true_intrinsics(),
            &self.pad,
            self.scenario.render.max_range_m,
        )
    }

    /// The first ground contact, scored against the pad where it was at that time.
    pub fn touchdown(&self) -> Option<Touchdown> {
        let c = self.drone.first_contact?;
        let at = self.contact_pad.unwrap_or(ContactPad {
            pose: self.pad,
            velocity_ne: self.pad_velocity_ne,
            surface_rise_mps: 0.0,
        });
        let pad = &at.pose;
        let error_m = (c.north_m - pad.north_m).hypot(c.east_m - pad.east_m);
        let d = &self.scenario.drone;
        let closing_speed_mps = c.vertical_speed_mps + at.surface_rise_mps;
        Some(Touchdown {
            error_m,
            on_pad: footprint_touches_pad(
                [c.north_m, c.east_m],
                c.heading_deg,
                d.skid_length_m,
                d.skid_width_m,
                pad,
            ),
            time: c.time,
            vertical_speed_mps: c.vertical_speed_mps,
            horizontal_speed_mps: c.horizontal_speed_mps,
            closing_speed_mps,
            relative_speed_mps: (c.velocity_ne[0] - at.velocity_ne[0])
                .hypot(c.velocity_ne[1] - at.velocity_ne[1]),
            pad_speed_mps: at.velocity_ne[0].hypot(at.velocity_ne[1]),
            hard: closing_speed_mps > HARD_TOUCHDOWN_CLOSING_MPS,
        })
    }

    /// The renderer's inputs now.
    fn capture(&self) -> Capture {
        let pose = self.camera_pose();
        let p = self.drone.position_ned;
        let max_range = self.scenario.render.max_range_m;
        // The look point: the optical axis meets the ground at the height below the drone.
        let below = self.terrain.height(p.x, p.y, &self.pad);
        let axis = pose.rotation.column(2).into_owned();
        let height = (-p.z - below).max(0.05);
        let range = if axis.z > height / max_range {
            height / axis.z
        } else {
            max_range
        };
        let look = p + axis * range;
        let ground_height_m = self.terrain.height(look.x, look.y, &self.pad);
        let heat = (self.scenario.pad.ir == PadIr::Passive).then(|| HeatReflection {
            under_drone_ne: [p.x, p.y],
            height_m: -p.z - self.pad.height_m,
            heat_radius_m: self.scenario.drone.heat_radius_m,
            spread_deg: self.scenario.drone.reflection_spread_deg,
        });
        Capture {
            pose,
            camera: self.true_intrinsics(),
            gimbal: self.reporter.report(),
            sensor: self.camera.sensor(),
            zoom: self.camera.stream_zoom(),
            ground_height_m,
            pad: PadView {
                pose: self.pad,
                ir: self.scenario.pad.ir,
                visible: !self.faults.pad_hidden(self.now),
            },
            heat,
            switching: self.camera.switching(),
            effects: effects::FrameState {
                now: self.now,
                pose,
                angular_rate_rps: self.camera_motion.0,
                velocity_mps: self.camera_motion.1,
                range_m: range,
                since_zoom_change: self.last_zoom_change.map(|t| self.now.saturating_sub(t)),
                since_switch: self.last_switch.map(|t| self.now.saturating_sub(t)),
                pad_centre: [self.pad.north_m, self.pad.east_m, self.pad.height_m],
            },
        }
    }

    /// Render `capture` into gray bytes (width, height from the sensor's model).
    fn render_capture(&mut self, capture: &Capture) -> Result<(Vec<u8>, u32, u32), SimError> {
        let camera = capture.camera;
        let scene = Scene {
            pose: capture.pose,
            camera,
            ground_height_m: capture.ground_height_m,
            pad: capture.pad,
            heat: capture.heat,
            max_range_m: self.scenario.render.max_range_m,
            blur_sigma_px: self.scenario.render.blur_sigma_px,
            noise_sigma: self.scenario.render.noise_sigma,
        };
        self.renderer.render(&scene, &mut self.frame)?;
        self.effects.apply(
            &self.scenario.effects,
            &capture.effects,
            &camera,
            &mut self.frame,
        )?;
        self.frames_rendered += 1;
        let data = if self.frame.is_continuous() {
            self.frame.data_bytes()?.to_vec()
        } else {
            self.frame.try_clone()?.data_bytes()?.to_vec()
        };
        Ok((data, camera.width_px, camera.height_px))
    }

    /// Render the frame the streaming sensor sees now (whether or not one is due).
    pub fn render_now(&mut self) -> Result<Frame, SimError> {
        let capture = self.capture();
        let (data, width, height) = self.render_capture(&capture)?;
        Ok(Frame {
            captured_at: self.now,
            stamp: FrameStamp::Capture,
            sensor: capture.sensor,
            zoom: capture.zoom,
            gimbal: capture.gimbal,
            width,
            height,
            stride: width as usize,
            format: PixelFormat::Gray8,
            data: Arc::new(data),
        })
    }

    /// The frame arriving now through the live-view model, before it is rendered, or `None`
    /// when nothing was captured that long ago, the capture was during a switch or of another
    /// sensor than the one streaming now (the new stream's first frames were captured after
    /// the switch), or, stamped on arrival, no telemetry was read yet (as the PSDK backend
    /// drops it). Without a live view: the world now, stamped now.
    fn arrival(&mut self) -> Option<Arrival> {
        let Some(lv) = self.liveview.as_mut() else {
            let capture = self.capture();
            return Some(Arrival {
                stamp: self.now,
                kind: FrameStamp::Capture,
                sensor: capture.sensor,
                zoom: capture.zoom,
                gimbal: capture.gimbal,
                capture,
            });
        };
        let stamping = lv.spec().stamping;
        let (captured_at, capture) = lv.capture_for(self.now)?;
        let sensor_now = self.camera.sensor();
        if capture.switching || capture.sensor != sensor_now {
            return None;
        }
        let (stamp, gimbal, zoom) = match stamping {
            FrameStamp::Capture => (captured_at, capture.gimbal, capture.zoom),
            FrameStamp::Arrival => {
                let g = self.newest_gimbal?;
                let zoom = match sensor_now {
                    Sensor::Zoom => self.camera.lens_zoom(),
                    Sensor::Wide | Sensor::Ir => 1.0,
                };
                (self.now, g, zoom)
            }
        };
        Some(Arrival {
            stamp,
            kind: stamping,
            sensor: sensor_now,
            zoom,
            gimbal,
            capture,
        })
    }

    /// The frame arriving now, rendered, through H.264 when the live view has it.
    fn deliver(&mut self) -> Result<Option<Frame>, SimError> {
        let Some(arrival) = self.arrival() else {
            return Ok(None);
        };
        let (gray, width, height) = self.render_capture(&arrival.capture)?;
        self.delivered = Some(arrival.capture);
        let frame_rate_hz = self.hw.camera.frame_rate(arrival.capture.sensor);
        let decoded = match self.h264.as_mut() {
            Some(link) => match link.round_trip(&gray, width, height, frame_rate_hz)? {
                Some(decoded) => decoded,
                None => return Ok(None),
            },
            None => Decoded {
                format: PixelFormat::Gray8,
                data: gray,
                width,
                height,
            },
        };
        let Decoded {
            format,
            data,
            width,
            height,
        } = decoded;
        Ok(Some(Frame {
            captured_at: arrival.stamp,
            stamp: arrival.kind,
            sensor: arrival.sensor,
            zoom: arrival.zoom,
            gimbal: arrival.gimbal,
            width,
            height,
            stride: width as usize,
            format,
            data: Arc::new(data),
        }))
    }

    /// Whether a frame arrives now, and its stamp, without rendering or decoding it: what
    /// [`Vehicle::latest_frame`] would deliver (it takes the frame, draws the same drops and
    /// jitter), for a runner that only needs to know the stream is alive while its detector
    /// is busy. Rendering is the simulator's main cost; a frame nobody reads costs nothing.
    pub fn take_frame_stamp(&mut self) -> Option<Duration> {
        if !self.frame_arrives() {
            return None;
        }
        self.arrival().map(|a| a.stamp)
    }

    /// The frame clock, the link and the scripted drops: whether a frame arrives now (taken).
    fn frame_arrives(&mut self) -> bool {
        if self.faults.link_down(self.now) || !self.camera.take_frame_due(self.now) {
            return false;
        }
        let drop = self.faults.frame_drop_probability(self.now);
        !(drop > 0.0 && self.rng.random::<f64>() < drop)
    }

    fn check_link(&self) -> Result<(), VehicleError> {
        if !self.link_outside && self.faults.link_down(self.now) {
            Err(VehicleError::LinkLost)
        } else {
            Ok(())
        }
    }
}

/// Whether the skid footprint (a `length` x `width` rectangle centred at `centre_ne`, its
/// length along `heading_deg`) overlaps the pad square (separating-axis test).
pub fn footprint_touches_pad(
    centre_ne: [f64; 2],
    heading_deg: f64,
    length_m: f64,
    width_m: f64,
    pad: &PadPose,
) -> bool {
    let rect = |c: [f64; 2], heading: f64, along: f64, across: f64| {
        let (s, co) = heading.to_radians().sin_cos();
        let f = [co * along / 2.0, s * along / 2.0];
        let r = [-s * across / 2.0, co * across / 2.0];
        [
            [c[0] + f[0] + r[0], c[1] + f[1] + r[1]],
            [c[0] + f[0] - r[0], c[1] + f[1] - r[1]],
            [c[0] - f[0] - r[0], c[1] - f[1] - r[1]],
            [c[0] - f[0] + r[0], c[1] - f[1] + r[1]],
        ]
    };
    let a = rect(centre_ne, heading_deg, length_m, width_m);
    let b = pad.corners();
    let axes = |q: &[[f64; 2]; 4]| {
        [
            [q[1][0] - q[0][0], q[1][1] - q[0][1]],
            [q[3][0] - q[0][0], q[3][1] - q[0][1]],
        ]
    };
    for axis in axes(&a).into_iter().chain(axes(&b)) {
        let proj = |q: &[[f64; 2]; 4]| {
            q.iter()
                .map(|p| p[0] * axis[0] + p[1] * axis[1])
                .fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x), hi.max(x)))
        };
        let (a0, a1) = proj(&a);
        let (b0, b1) = proj(&b);
        if a1 < b0 || b1 < a0 {
            return false;
        }
    }
    true
}

/// The world's time passes when the loop flying it says so (lock-step).
impl VehicleClock for Sim {
    fn advance(&mut self, dt: Duration) {
        Sim::advance(self, dt);
    }
}

impl Vehicle for Sim {
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        self.check_link()?;
        self.newest_gimbal = Some(self.reporter.report());
        let v = self.drone.reported_velocity_ned();
        Ok(Telemetry {
            time: self.now,
            attitude_wxyz: self.attitude.quaternion(self.drone.heading_deg),
            gimbal: self.reporter.report(),
            flight_status: self.drone.status,
            velocity_ned_mps: [v.x, v.y, v.z],
            sticks: self.faults.sticks(self.now),
            sensor: self.camera.sensor(),
            zoom: self.camera.stream_zoom(),
            authority: self.authority,
        })
    }

    fn latest_frame(&mut self) -> Option<Frame> {
        if !self.frame_arrives() {
            return None;
        }
        match self.deliver() {
            Ok(f) => f,
            Err(e) => {
                self.render_error = Some(e);
                None
            }
        }
    }

    fn poll_event(&mut self) -> Option<VehicleEvent> {
        self.events.pop_front()
    }

    fn obtain_authority(&mut self) -> Result<(), VehicleError> {
        self.check_link()?;
        if self.faults.sticks(self.now).max_deflection() > AIRCRAFT_STICK_OVERRIDE {
            return Err(VehicleError::Rejected {
                what: "joystick authority",
                reason: "the pilot is flying (sticks deflected)".into(),
            });
        }
        self.authority = true;
        Ok(())
    }

    fn release_authority(&mut self) -> Result<(), VehicleError> {
        self.check_link()?;
        self.authority = false;
        self.last_velocity = None;
        Ok(())
    }

    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError> {
        self.check_link()?;
        if !self.authority {
            return Err(VehicleError::NoAuthority);
        }
        let finite = [
            velocity.forward_mps,
            velocity.right_mps,
            velocity.up_mps,
            velocity.yaw_rate_dps,
        ]
        .iter()
        .all(|x| x.is_finite());
        if !finite {
            return Err(VehicleError::Rejected {
                what: "velocity command",
                reason: format!("non-finite value in {velocity:?}"),
            });
        }
        self.last_velocity = Some((velocity, self.now));
        Ok(())
    }

    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError> {
        self.check_link()?;
        let finite = match command {
            GimbalCommand::Speed { pan_dps, tilt_dps } => {
                pan_dps.is_finite() && tilt_dps.is_finite()
            }
            GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
                pan_deg.is_finite() && tilt_deg.is_finite()
            }
            GimbalCommand::Hold | GimbalCommand::Down => true,
        };
        if !finite {
            return Err(VehicleError::Rejected {
                what: "gimbal command",
                reason: format!("non-finite value in {command:?}"),
            });
        }
        match command {
            GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
                let (pan_deg, tilt_deg) = self.reporter.deadbanded(pan_deg, tilt_deg);
                self.gimbal
                    .command(GimbalCommand::RelativeAngle { pan_deg, tilt_deg });
            }
            // The gimbal centres on its own readings, not on the truth.
            GimbalCommand::Down => {
                let (pitch_deg, yaw_deg) = self.reporter.down_target_deg(self.now);
                self.gimbal.down_at(pitch_deg, yaw_deg);
            }
            other => self.gimbal.command(other),
        }
        Ok(())
    }

    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError> {
        self.check_link()?;
        self.camera.set_stream(self.now, sensor);
        Ok(())
    }

    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError> {
        self.check_link()?;
        self.camera.zoom(action);
        Ok(())
    }

    fn start_landing(&mut self) -> Result<(), VehicleError> {
        self.check_link()?;
        if !self.authority {
            return Err(VehicleError::NoAuthority);
        }
        if self.drone.status != FlightStatus::InAir {
            return Err(VehicleError::Rejected {
                what: "start landing",
                reason: "already on the ground".into(),
            });
        }
        self.drone.start_landing();
        Ok(())
    }

    fn confirm_landing(&mut self) -> Result<(), VehicleError> {
        self.check_link()?;
        if self.drone.confirm_landing() {
            Ok(())
        } else {
            Err(VehicleError::Rejected {
                what: "confirm landing",
                reason: "no landing in progress".into(),
            })
        }
    }

    /// The flight controller leaves its landing and hovers where it is (as DJI's
    /// `DjiFlightController_CancelLanding`); on the ground there is nothing to cancel.
    fn cancel_landing(&mut self) -> Result<(), VehicleError> {
        self.check_link()?;
        if self.drone.status != FlightStatus::InAir {
            return Err(VehicleError::Rejected {
                what: "cancel landing",
                reason: "already on the ground".into(),
            });
        }
        self.drone.cancel_landing();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn sim(extra: &str) -> Sim {
        let text = format!(
            "name = \"t\"\nseed = 4\ntime_limit_s = 60\n{extra}\n[start]\ndistance_m = 10\naltitude_m = 10\nbearing_deg = 0\nheading_deg = 0\n[pad]\nid = \"visual\"\nside_m = 1.0\n[camera]\nsensor = \"zoom\"\n"
        );
        let s = Scenario::parse(&text, Path::new("t.toml")).unwrap();
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pads");
        let layout =
            alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap()["visual"].clone();
        let texture: PadTextureFn = Box::new(|side| {
            Mat::new_rows_cols_with_default(
                side as i32,
                side as i32,
                opencv::core::CV_8UC1,
                opencv::core::Scalar::all(255.0),
            )
            .map_err(|e| e.to_string())
        });
        Sim::with_pad_texture(&s, Hardware::h20t(), layout, texture).unwrap()
    }

    #[test]
    fn camera_rates_zoom_and_switch_times_feed_the_frame_effects() {
        let mut sim = sim("");
        sim.obtain_authority().unwrap();
        sim.gimbal(GimbalCommand::Speed {
            pan_dps: 30.0,
            tilt_dps: 0.0,
        })
        .unwrap();
        for _ in 0..40 {
            sim.advance(Duration::from_millis(25));
        }
        // The gimbal pans at 30 deg/s (with it down, about the optical axis).
        let (omega, _) = sim.camera_motion;
        assert!((omega.norm().to_degrees() - 30.0).abs() < 0.5, "{omega:?}");
        assert_eq!((sim.last_zoom_change, sim.last_switch), (None, None));
        sim.zoom(ZoomAction::In).unwrap();
        sim.advance(Duration::from_millis(100));
        assert_eq!(sim.last_zoom_change, Some(sim.now()));
        sim.set_stream(Sensor::Wide).unwrap();
        for _ in 0..40 {
            sim.advance(Duration::from_millis(50));
        }
        assert!(sim.last_switch.is_some());
    }
}
