//! A closed-loop demo world without images: the [`Policy`] flies a point-mass drone over flat
//! ground toward a square pad.
//!
//! Pure and deterministic like the policy: time advances by a fixed `dt`, nothing reads a clock.
//! The world is deliberately ideal, so what it exercises is the policy's logic and loop gains:
//! - drone: body-frame velocity mode (DJI joystick) with a first-order lag on each axis, yaw
//!   rate likewise; after the policy's `land` the flight controller descends vertically at
//!   [`PointMassWorld::landing_descent_mps`], braking its horizontal motion (holding position);
//! - gimbal: executes Speed, RelativeAngle and Down at its rate limits, within the H20T's pitch
//!   (-120..+30 deg DJI) and yaw (+-320 deg) limits; Hold sends nothing, so an angle move in
//!   progress completes (as a DJI angle command does);
//! - zoom: continuous at a fixed rate within the sensor's range; stream switches take
//!   [`PointMassWorld::stream_switch_delay`] without frames;
//! - direction sensor: at [`PointMassWorld::detection_rate_hz`] it projects the pad's corners
//!   through the streaming sensor's pinhole model ([`alight_core::geometry`]) and reports a
//!   [`PadDetection`] with exact `phi_u`, `theta_v`, `phi`, `theta`, `S_p` and the image-plane
//!   angle of the pad's x axis as `psi` (meaningful with the gimbal down, as on the real
//!   system), but only while the whole pad is in the frame and at least
//!   [`PointMassWorld::min_pad_px`] across; it arrives [`PointMassWorld::detection_latency`]
//!   after capture.
//!
//! Frames: world north-east-down with the pad centre at the origin on the ground; the drone's
//! level frame is x forward, y right, z down (as [`alight_core::geometry::ray_level_frame`]).

use alight_core::angle::wrap_deg;
use alight_core::camera::{CameraRig, GimbalRange, Sensor};
use alight_core::command::{Command, GimbalCommand, ZoomAction};
use alight_core::geometry::{direction_deg, pixel_area_fraction, pixel_of_offset, GimbalAngles};
use alight_core::geometry::{shoelace_area, OffsetAngles};
use alight_core::mode::Mode;
use alight_core::observation::{Observation, PadDetection};
use alight_core::policy::{Policy, PolicyParams};
use nalgebra::Vector3;
use std::fmt;
use std::time::Duration;

/// Where a run starts.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMassStart {
    /// Horizontal distance from the drone to the pad centre, metres (>= 0).
    pub distance_m: f64,
    /// Height of the drone above the pad, metres (> 0).
    pub altitude_m: f64,
    /// Bearing of the pad from the drone's heading, degrees clockwise (180 = behind).
    pub pad_bearing_deg: f64,
    /// The pad's heading minus the drone's heading at the start, degrees clockwise.
    pub pad_yaw_deg: f64,
    /// Side of the square pad, metres (> 0).
    pub pad_side_m: f64,
    /// The streaming sensor at the start.
    pub sensor: Sensor,
    /// The zoom sensor's factor at the start (clamped to its range).
    pub zoom: f64,
    /// Gimbal pointing at the start.
    pub gimbal: GimbalAngles,
    /// Steady drift of the drone over ground, north and east, m/s, while the policy flies (in
    /// velocity mode the drift is the policy's to correct; the flight controller's own landing
    /// holds position).
    pub wind_mps: [f64; 2],
    /// Time windows `[from, to)` in which the pad is hidden (obscured, or moved aside and back).
    pub hidden: Vec<(Duration, Duration)>,
}

/// The world's dynamics. Defaults are plausible for an M350 with an H20T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMassWorld {
    /// Time constant of the velocity response (s).
    pub velocity_lag_s: f64,
    /// Time constant of the yaw-rate response (s).
    pub yaw_lag_s: f64,
    /// Gimbal rate limit in speed mode, deg/s.
    pub gimbal_speed_dps: f64,
    /// Gimbal rate when executing angle commands (RelativeAngle, Down), deg/s.
    pub gimbal_angle_dps: f64,
    /// DJI pitch limits, degrees (-90 = straight down).
    pub pitch_limits_deg: (f64, f64),
    /// Gimbal yaw limit relative to the aircraft, degrees either way.
    pub yaw_limit_deg: f64,
    /// Continuous zoom rate, zoom-factor units per second.
    pub zoom_rate_per_s: f64,
    /// Frames with a detection attempt per second.
    pub detection_rate_hz: f64,
    /// Time from capture to the detection reaching the policy.
    pub detection_latency: Duration,
    /// Smallest detectable pad: the square root of its area in pixels.
    pub min_pad_px: f64,
    /// Time without frames while the stream source switches.
    pub stream_switch_delay: Duration,
    /// The flight controller's descent rate while landing, m/s.
    pub landing_descent_mps: f64,
}

impl Default for PointMassWorld {
    fn default() -> Self {
        PointMassWorld {
            velocity_lag_s: 0.5,
            yaw_lag_s: 0.2,
            gimbal_speed_dps: 90.0,
            gimbal_angle_dps: 120.0,
            pitch_limits_deg: (
                GimbalRange::H20T.pitch_min_deg,
                GimbalRange::H20T.pitch_max_deg,
            ),
            yaw_limit_deg: GimbalRange::H20T.yaw_max_deg,
            zoom_rate_per_s: 2.0,
            detection_rate_hz: 7.0,
            detection_latency: Duration::from_millis(100),
            min_pad_px: 20.0,
            stream_switch_delay: Duration::from_millis(500),
            landing_descent_mps: 0.5,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq)]
pub struct PointMassOutcome {
    /// Every mode change, with the time it happened (the first entry is the start).
    pub modes: Vec<(Duration, Mode)>,
    /// Every stream switch the world executed, with the time it completed.
    pub streams: Vec<(Duration, Sensor)>,
    /// Horizontal distance from the pad centre to the point under the camera at touchdown (or
    /// at the end of the run when it did not touch down), metres.
    pub error_m: f64,
    /// The policy reached Landed.
    pub landed: bool,
    /// Time of touchdown, or of the end of the run.
    pub elapsed: Duration,
}

impl PointMassOutcome {
    /// Whether the run ever entered `mode`.
    pub fn visited(&self, mode: Mode) -> bool {
        self.modes.iter().any(|&(_, m)| m == mode)
    }
}

/// A start or world the simulation cannot run.
#[derive(Debug, Clone, PartialEq)]
pub enum PointMassError {
    /// A field is out of range or not finite.
    Invalid { field: &'static str, reason: String },
}

impl fmt::Display for PointMassError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PointMassError::Invalid { field, reason } => write!(f, "{field}: {reason}"),
        }
    }
}

impl std::error::Error for PointMassError {}

/// Fly `params` from `start` in the default world for at most `limit`, one policy tick per `dt`.
pub fn run(
    start: &PointMassStart,
    params: PolicyParams,
    camera: &CameraRig,
    dt: Duration,
    limit: Duration,
) -> Result<PointMassOutcome, PointMassError> {
    run_in(&PointMassWorld::default(), start, params, camera, dt, limit)
}

/// [`run`] in a given world.
pub fn run_in(
    world: &PointMassWorld,
    start: &PointMassStart,
    params: PolicyParams,
    camera: &CameraRig,
    dt: Duration,
    limit: Duration,
) -> Result<PointMassOutcome, PointMassError> {
    validate(world, start, dt)?;
    let mut sim = Sim::new(world, start, camera);
    let mut policy = Policy::new(params, camera);
    let mut modes: Vec<(Duration, Mode)> = Vec::new();
    let mut t = Duration::ZERO;
    let mut touchdown_error = None;
    while t <= limit {
        let obs = sim.observe(t);
        let cmd = policy.step(&obs, t);
        if modes.last().map(|&(_, m)| m) != Some(cmd.mode) {
            modes.push((t, cmd.mode));
        }
        if cmd.mode == Mode::Landed {
            break;
        }
        sim.apply(&cmd, t);
        sim.advance(dt.as_secs_f64());
        t += dt;
        sim.sense(t);
        if sim.on_ground() && touchdown_error.is_none() {
            touchdown_error = Some(sim.horizontal_error_m());
        }
    }
    let landed = policy.mode() == Mode::Landed;
    let error_m = touchdown_error.unwrap_or_else(|| sim.horizontal_error_m());
    Ok(PointMassOutcome {
        modes,
        streams: sim.streams,
        error_m,
        landed,
        elapsed: t.min(limit),
    })
}

fn validate(
    world: &PointMassWorld,
    start: &PointMassStart,
    dt: Duration,
) -> Result<(), PointMassError> {
    let invalid = |field: &'static str, reason: &str| {
        Err(PointMassError::Invalid {
            field,
            reason: reason.to_owned(),
        })
    };
    let finite = [
        ("distance_m", start.distance_m),
        ("altitude_m", start.altitude_m),
        ("pad_bearing_deg", start.pad_bearing_deg),
        ("pad_yaw_deg", start.pad_yaw_deg),
        ("pad_side_m", start.pad_side_m),
        ("zoom", start.zoom),
        ("gimbal.phi_g_deg", start.gimbal.phi_g_deg),
        ("gimbal.theta_g_deg", start.gimbal.theta_g_deg),
        ("wind_mps[0]", start.wind_mps[0]),
        ("wind_mps[1]", start.wind_mps[1]),
    ];
    if let Some((field, _)) = finite.iter().find(|(_, x)| !x.is_finite()) {
        return invalid(field, "must be finite");
    }
    if start.distance_m < 0.0 {
        return invalid("distance_m", "must be >= 0");
    }
    if start.altitude_m <= 0.0 {
        return invalid("altitude_m", "must be > 0 (the drone starts in the air)");
    }
    if start.pad_side_m <= 0.0 {
        return invalid("pad_side_m", "must be > 0");
    }
    if dt.is_zero() {
        return invalid("dt", "must be > 0");
    }
    let positive = [
        ("world.velocity_lag_s", world.velocity_lag_s),
        ("world.yaw_lag_s", world.yaw_lag_s),
        ("world.gimbal_speed_dps", world.gimbal_speed_dps),
        ("world.gimbal_angle_dps", world.gimbal_angle_dps),
        ("world.zoom_rate_per_s", world.zoom_rate_per_s),
        ("world.detection_rate_hz", world.detection_rate_hz),
        ("world.landing_descent_mps", world.landing_descent_mps),
    ];
    if let Some((field, _)) = positive.iter().find(|(_, x)| !(x.is_finite() && *x > 0.0)) {
        return invalid(field, "must be finite and > 0");
    }
    Ok(())
}

/// The world's state.
struct Sim<'a> {
    world: PointMassWorld,
    camera: &'a CameraRig,
    /// Drone position over ground, north and east of the pad, metres.
    position: [f64; 2],
    altitude_m: f64,
    /// Velocity over ground: north, east, up, m/s (without wind).
    velocity: [f64; 3],
    heading_deg: f64,
    yaw_rate_dps: f64,
    /// Targets of the velocity response (world frame) and yaw rate.
    target_velocity: [f64; 3],
    target_yaw_rate_dps: f64,
    wind: [f64; 2],
    landing: bool,
    pad_heading_deg: f64,
    pad_side_m: f64,
    hidden: Vec<(Duration, Duration)>,
    /// Gimbal yaw relative to the aircraft (unwrapped) and axis angle from nadir.
    gimbal_yaw_deg: f64,
    gimbal_theta_deg: f64,
    gimbal_mode: GimbalMotion,
    /// The last gimbal command taken: as the control loop does, a command is acted on when it
    /// changes (a relative move repeated while it runs is the same move).
    last_gimbal: Option<GimbalCommand>,
    sensor: Sensor,
    /// The zoom sensor's factor (kept while another sensor streams).
    zoom: f64,
    zoom_direction: f64,
    /// A switch under way: the sensor and when it completes.
    switching: Option<(Sensor, Duration)>,
    streams: Vec<(Duration, Sensor)>,
    next_frame: Duration,
    frame_period: Duration,
    /// Detections captured but not yet delivered, and the latest delivered.
    in_flight: Vec<(Duration, PadDetection)>,
    delivered: Option<PadDetection>,
    first_tick: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum GimbalMotion {
    Still,
    Speed {
        pan_dps: f64,
        tilt_dps: f64,
    },
    /// Toward absolute angles (yaw relative to the aircraft, theta from nadir).
    Toward {
        yaw_deg: f64,
        theta_deg: f64,
    },
}

impl<'a> Sim<'a> {
    fn new(world: &PointMassWorld, start: &PointMassStart, camera: &'a CameraRig) -> Sim<'a> {
        let bearing = start.pad_bearing_deg.to_radians();
        // Drone heading north; the pad at `bearing` from it, so the drone sits opposite.
        let position = [
            -start.distance_m * bearing.cos(),
            -start.distance_m * bearing.sin(),
        ];
        let (pitch_min, pitch_max) = world.pitch_limits_deg;
        Sim {
            world: *world,
            camera,
            position,
            altitude_m: start.altitude_m,
            velocity: [0.0; 3],
            heading_deg: 0.0,
            yaw_rate_dps: 0.0,
            target_velocity: [0.0; 3],
            target_yaw_rate_dps: 0.0,
            wind: start.wind_mps,
            landing: false,
            pad_heading_deg: start.pad_yaw_deg,
            pad_side_m: start.pad_side_m,
            hidden: start.hidden.clone(),
            gimbal_yaw_deg: start
                .gimbal
                .phi_g_deg
                .clamp(-world.yaw_limit_deg, world.yaw_limit_deg),
            gimbal_theta_deg: start
                .gimbal
                .theta_g_deg
                .clamp(90.0 + pitch_min, 90.0 + pitch_max),
            gimbal_mode: GimbalMotion::Still,
            last_gimbal: None,
            sensor: start.sensor,
            zoom: camera.zoom.clamp_zoom(start.zoom),
            zoom_direction: 0.0,
            switching: None,
            streams: Vec::new(),
            next_frame: Duration::ZERO,
            frame_period: Duration::from_secs_f64(1.0 / world.detection_rate_hz),
            in_flight: Vec::new(),
            delivered: None,
            first_tick: true,
        }
    }

    fn gimbal(&self) -> GimbalAngles {
        GimbalAngles {
            phi_g_deg: wrap_deg(self.gimbal_yaw_deg),
            theta_g_deg: self.gimbal_theta_deg,
        }
    }

    fn streaming_zoom(&self) -> f64 {
        match self.sensor {
            Sensor::Zoom => self.zoom,
            Sensor::Wide | Sensor::Ir => 1.0,
        }
    }

    fn on_ground(&self) -> bool {
        self.altitude_m <= 0.0
    }

    fn horizontal_error_m(&self) -> f64 {
        self.position[0].hypot(self.position[1])
    }

    fn observe(&mut self, now: Duration) -> Observation {
        let arm = std::mem::take(&mut self.first_tick);
        Observation {
            detection: self.delivered.clone(),
            examined_until: None,
            gimbal: self.gimbal(),
            zoom: self.streaming_zoom(),
            sensor: Some(self.sensor),
            on_ground: self.on_ground() && now > Duration::ZERO,
            arm_requested: arm,
            abort_requested: false,
            inputs_stale: false,
        }
    }

    fn apply(&mut self, cmd: &Command, now: Duration) {
        if cmd.land {
            self.landing = true;
        }
        let v = cmd.velocity;
        if self.landing {
            self.target_velocity = [0.0, 0.0, -self.world.landing_descent_mps];
            self.target_yaw_rate_dps = 0.0;
        } else {
            let (s, c) = self.heading_deg.to_radians().sin_cos();
            self.target_velocity = [
                v.forward_mps * c - v.right_mps * s,
                v.forward_mps * s + v.right_mps * c,
                v.up_mps,
            ];
            self.target_yaw_rate_dps = v.yaw_rate_dps;
        }
        let changed = self.last_gimbal != Some(cmd.gimbal);
        self.last_gimbal = Some(cmd.gimbal);
        match cmd.gimbal {
            _ if !changed => {}
            GimbalCommand::Hold => {
                if matches!(self.gimbal_mode, GimbalMotion::Speed { .. }) {
                    self.gimbal_mode = GimbalMotion::Still;
                }
            }
            GimbalCommand::Speed { pan_dps, tilt_dps } => {
                self.gimbal_mode = GimbalMotion::Speed { pan_dps, tilt_dps };
            }
            GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
                self.gimbal_mode = GimbalMotion::Toward {
                    yaw_deg: self.gimbal_yaw_deg + pan_deg,
                    theta_deg: self.gimbal_theta_deg + tilt_deg,
                };
            }
            GimbalCommand::Down => {
                self.gimbal_mode = GimbalMotion::Toward {
                    yaw_deg: 0.0,
                    theta_deg: 0.0,
                };
            }
        }
        self.zoom_direction = match cmd.zoom {
            ZoomAction::In => 1.0,
            ZoomAction::Out => -1.0,
            ZoomAction::Stop => 0.0,
            ZoomAction::None => self.zoom_direction,
        };
        if let Some(switch) = cmd.stream {
            if switch.to != self.sensor {
                self.switching = Some((switch.to, now + self.world.stream_switch_delay));
            }
        }
    }

    fn advance(&mut self, dt: f64) {
        let w = self.world;
        let follow = |x: f64, target: f64, lag: f64| x + (target - x) * (1.0 - (-dt / lag).exp());
        for axis in 0..3 {
            self.velocity[axis] = follow(
                self.velocity[axis],
                self.target_velocity[axis],
                w.velocity_lag_s,
            );
        }
        self.yaw_rate_dps = follow(self.yaw_rate_dps, self.target_yaw_rate_dps, w.yaw_lag_s);
        if !self.on_ground() {
            // While landing the flight controller holds position over ground: no drift.
            let drift = if self.landing { [0.0; 2] } else { self.wind };
            self.position[0] += (self.velocity[0] + drift[0]) * dt;
            self.position[1] += (self.velocity[1] + drift[1]) * dt;
            self.heading_deg = wrap_deg(self.heading_deg + self.yaw_rate_dps * dt);
        }
        self.altitude_m = (self.altitude_m + self.velocity[2] * dt).max(0.0);
        let (pitch_min, pitch_max) = w.pitch_limits_deg;
        let theta_limits = (90.0 + pitch_min, 90.0 + pitch_max);
        let (yaw, theta) = match self.gimbal_mode {
            GimbalMotion::Still => (self.gimbal_yaw_deg, self.gimbal_theta_deg),
            GimbalMotion::Speed { pan_dps, tilt_dps } => {
                let lim = w.gimbal_speed_dps;
                (
                    self.gimbal_yaw_deg + pan_dps.clamp(-lim, lim) * dt,
                    self.gimbal_theta_deg + tilt_dps.clamp(-lim, lim) * dt,
                )
            }
            GimbalMotion::Toward { yaw_deg, theta_deg } => {
                let step = w.gimbal_angle_dps * dt;
                let toward = |x: f64, target: f64| x + (target - x).clamp(-step, step);
                (
                    toward(self.gimbal_yaw_deg, yaw_deg),
                    toward(self.gimbal_theta_deg, theta_deg),
                )
            }
        };
        self.gimbal_yaw_deg = yaw.clamp(-w.yaw_limit_deg, w.yaw_limit_deg);
        self.gimbal_theta_deg = theta.clamp(theta_limits.0, theta_limits.1);
        let (zmin, zmax) = self.camera.zoom.zoom_range();
        self.zoom = (self.zoom + self.zoom_direction * w.zoom_rate_per_s * dt).clamp(zmin, zmax);
    }

    /// Complete a stream switch, capture a frame when one is due, deliver detections whose
    /// latency has passed.
    fn sense(&mut self, now: Duration) {
        if let Some((to, done)) = self.switching {
            if now >= done {
                self.sensor = to;
                self.switching = None;
                self.streams.push((now, to));
                self.next_frame = now;
            }
        }
        if self.switching.is_none() && now >= self.next_frame {
            self.next_frame = now + self.frame_period;
            if let Some(d) = self.detect(now) {
                self.in_flight.push((now + self.world.detection_latency, d));
            }
        }
        while let Some(pos) = self.in_flight.iter().position(|(at, _)| *at <= now) {
            let (_, d) = self.in_flight.remove(pos);
            self.delivered = Some(d);
        }
    }

    /// The pad as the streaming sensor would see it now, if it is detectable.
    fn detect(&self, now: Duration) -> Option<PadDetection> {
        let hidden = self
            .hidden
            .iter()
            .any(|&(from, to)| (from..to).contains(&now));
        if self.on_ground() || hidden {
            return None;
        }
        let model = self.camera.sensor(self.sensor);
        let zoom = self.streaming_zoom();
        let gimbal = self.gimbal();
        let (ps, pc) = self.pad_heading_deg.to_radians().sin_cos();
        let forward = [pc, ps];
        let right = [-ps, pc];
        let half = self.pad_side_m / 2.0;
        // Corners as drawn (x right, y down): top-left, top-right, bottom-right, bottom-left.
        let corners_pad = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let mut corners = [[0.0; 2]; 4];
        for (out, c) in corners.iter_mut().zip(corners_pad) {
            let north = half * (c[0] * right[0] - c[1] * forward[0]);
            let east = half * (c[0] * right[1] - c[1] * forward[1]);
            let offset = self.offset_of_ground_point([north, east], gimbal)?;
            let (u, v) = pixel_of_offset(model, zoom, offset);
            let inside = (0.0..=f64::from(model.width_px)).contains(&u)
                && (0.0..=f64::from(model.height_px)).contains(&v);
            if !inside {
                return None;
            }
            *out = [u, v];
        }
        if shoelace_area(&corners).sqrt() < self.world.min_pad_px {
            return None;
        }
        let offset = self.offset_of_ground_point([0.0, 0.0], gimbal)?;
        let (u, v) = pixel_of_offset(model, zoom, offset);
        let (phi_deg, theta_deg) = direction_deg(gimbal, offset);
        let [tl, tr, ..] = corners;
        let (fx, fy, ..) = model.intrinsics_px(zoom);
        Some(PadDetection {
            captured_at: now,
            sensor: self.sensor,
            zoom,
            center_px: [u, v],
            corners_px: corners,
            area_fraction: pixel_area_fraction(&corners, model.width_px, model.height_px),
            // In normalized image coordinates: the H20T model's pixels are not square (fx != fy),
            // and an angle measured in raw pixels would be off by several degrees.
            psi_deg: wrap_deg(
                ((tr[1] - tl[1]) / fy)
                    .atan2((tr[0] - tl[0]) / fx)
                    .to_degrees(),
            ),
            offset,
            phi_deg,
            theta_deg,
            estimate_sigma_deg: None,
            ground: None,
            pad_velocity: None,
            height_m: None,
        })
    }

    /// Offset angles of a ground point (north, east of the pad centre) from the camera axis, or
    /// none when it is behind the camera.
    fn offset_of_ground_point(&self, p: [f64; 2], gimbal: GimbalAngles) -> Option<OffsetAngles> {
        let (dn, de) = (p[0] - self.position[0], p[1] - self.position[1]);
        let (s, c) = self.heading_deg.to_radians().sin_cos();
        let ray = Vector3::new(dn * c + de * s, -dn * s + de * c, self.altitude_m);
        offset_of_ray(gimbal, &ray)
    }
}

/// Inverse of [`alight_core::geometry::ray_level_frame`]: the offset angles at which a level-frame ray
/// appears in a camera with pointing `gimbal`, or none when it points behind the camera.
pub fn offset_of_ray(gimbal: GimbalAngles, ray: &Vector3<f64>) -> Option<OffsetAngles> {
    let (sp, cp) = gimbal.phi_g_deg.to_radians().sin_cos();
    let (st, ct) = gimbal.theta_g_deg.to_radians().sin_cos();
    let axis = Vector3::new(st * cp, st * sp, ct);
    let right = Vector3::new(-sp, cp, 0.0);
    let up = Vector3::new(ct * cp, ct * sp, -st);
    let a = ray.dot(&axis);
    if a <= 1e-9 * ray.norm() {
        return None;
    }
    Some(OffsetAngles {
        phi_u_deg: (ray.dot(&right) / a).atan().to_degrees(),
        theta_v_deg: (ray.dot(&up) / a).atan().to_degrees(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use alight_core::geometry::ray_level_frame;

    #[test]
    fn offset_of_ray_inverts_ray_level_frame() {
        for (phi_g, theta_g) in [(0.0, 0.0), (30.0, 60.0), (-170.0, 85.0), (90.0, -20.0)] {
            let g = GimbalAngles {
                phi_g_deg: phi_g,
                theta_g_deg: theta_g,
            };
            for (pu, tv) in [(0.0, 0.0), (10.0, -5.0), (-30.0, 20.0)] {
                let o = OffsetAngles {
                    phi_u_deg: pu,
                    theta_v_deg: tv,
                };
                let back = offset_of_ray(g, &(ray_level_frame(g, o) * 7.0)).expect("in front");
                assert!((back.phi_u_deg - pu).abs() < 1e-9, "{g:?} {o:?} {back:?}");
                assert!((back.theta_v_deg - tv).abs() < 1e-9, "{g:?} {o:?} {back:?}");
            }
        }
        let behind = Vector3::new(0.0, 0.0, -1.0);
        assert_eq!(offset_of_ray(GimbalAngles::DOWN, &behind), None);
    }

    fn start() -> PointMassStart {
        PointMassStart {
            distance_m: 0.0,
            altitude_m: 10.0,
            pad_bearing_deg: 0.0,
            pad_yaw_deg: 30.0,
            pad_side_m: 1.2,
            sensor: Sensor::Wide,
            zoom: 2.0,
            gimbal: GimbalAngles::DOWN,
            wind_mps: [0.0, 0.0],
            hidden: Vec::new(),
        }
    }

    #[test]
    fn sensor_reports_exact_angles_area_and_psi() {
        let rig = CameraRig::h20t();
        let mut st = start();
        st.distance_m = 1.0;
        st.pad_bearing_deg = 90.0; // 1 m to the right
        let sim = Sim::new(&PointMassWorld::default(), &st, &rig);
        let d = sim
            .detect(Duration::from_secs(3))
            .expect("pad below the drone is visible");
        assert!((d.phi_deg - 90.0).abs() < 1e-9, "{d:?}");
        assert!(
            (d.theta_deg - (0.1f64).atan().to_degrees()).abs() < 1e-9,
            "{d:?}"
        );
        assert!((d.psi_deg - 30.0).abs() < 1e-9, "psi {}", d.psi_deg);
        // A 1.2 m square 10 m below: (1.2 fx / 10)(1.2 fy / 10) px.
        let (fx, fy, ..) = rig.wide.intrinsics_px(1.0);
        let expected = (0.12 * fx) * (0.12 * fy) / rig.wide.frame_area_px();
        assert!(
            (d.area_fraction - expected).abs() < 1e-3 * expected,
            "{d:?}"
        );
        assert_eq!(d.captured_at, Duration::from_secs(3));
    }

    #[test]
    fn sensor_misses_pads_outside_the_frame_or_too_small() {
        let rig = CameraRig::h20t();
        let mut st = start();
        st.distance_m = 20.0; // 63 deg from nadir: outside the wide lens looking down
        assert!(Sim::new(&PointMassWorld::default(), &st, &rig)
            .detect(Duration::ZERO)
            .is_none());
        let mut st = start();
        st.altitude_m = 90.0; // 1.2 m at 90 m on the wide lens: about 18 px
        assert!(Sim::new(&PointMassWorld::default(), &st, &rig)
            .detect(Duration::ZERO)
            .is_none());
        st.sensor = Sensor::Zoom; // the zoom sensor at Z = 2 sees it at about 47 px
        assert!(Sim::new(&PointMassWorld::default(), &st, &rig)
            .detect(Duration::ZERO)
            .is_some());
    }

    #[test]
    fn bad_starts_are_typed_errors() {
        let rig = CameraRig::h20t();
        let params = PolicyParams::default();
        let dt = Duration::from_millis(50);
        let limit = Duration::from_secs(1);
        type Spoil = fn(&mut PointMassStart);
        let cases: [(&str, Spoil); 4] = [
            ("altitude_m", |s| s.altitude_m = 0.0),
            ("pad_side_m", |s| s.pad_side_m = -1.0),
            ("distance_m", |s| s.distance_m = f64::NAN),
            ("wind_mps[1]", |s| s.wind_mps[1] = f64::INFINITY),
        ];
        for (field, spoil) in cases {
            let mut st = start();
            spoil(&mut st);
            match run(&st, params, &rig, dt, limit) {
                Err(PointMassError::Invalid { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        let err = run(&start(), params, &rig, Duration::ZERO, limit);
        assert!(matches!(
            err,
            Err(PointMassError::Invalid { field: "dt", .. })
        ));
    }
}
