//! The pad estimator: where the pad is now, from detections that were made at their frames'
//! capture, a fraction of a second to a second ago.
//!
//! # What it estimates
//! The pad is a fixed point below the aircraft. Its direction is kept in the aircraft's level
//! frame aligned with north (`x` north, `y` east, `z` down, so neither the gimbal's nor the
//! heading's motion moves it) as the point `(u, v)` where the ray to the pad meets the plane one
//! unit below the camera: `u = tan(theta) cos(bearing)`, `v = tan(theta) sin(bearing)`. The
//! third state is `rho`, the inverse of the aircraft's height above the pad. A height is never
//! measured and never needed: `rho` is what relates the aircraft's own motion to the change of
//! the direction, and the filter learns it from that change. While it knows nothing
//! (`rho = 0`, far away), the direction is carried through rotations only, as before the
//! estimator.
//!
//! # Motion
//! Between two instants, `dt` apart, the aircraft moves by `d` (north, east, down), integrated
//! from the telemetry's velocity, and the pad by its own velocity `w` (a car roof, a boat deck;
//! level). Two more states carry that velocity as the direction's own rate, `(a, b) = rho w`
//! (1/s: what the pad's motion alone would do to `(u, v)` each second, zero far away). With
//! `g = 1 - rho d_down`:
//! `u' = (u + a dt - rho d_north) / g`, `v' = (v + b dt - rho d_east) / g`, `rho' = rho / g`,
//! `a' = a / g`, `b' = b / g`.
//! An extended Kalman filter carries the state and its covariance through this, with process
//! noise for the velocity's error (it moves the direction by `rho` times the displacement's
//! error), for a slow drift of the direction (attitude and timing errors) and for the pad's
//! acceleration (`pad_accel_sigma_mps2`). The pad's velocity starts at zero with an
//! uncertainty of `pad_speed_sigma_mps`; zero for both keeps the pad still, as before the
//! velocity states.
//!
//! The pad's velocity relative to the ground is `w = (a, b) / rho`: the direction's rate, less
//! what the aircraft's own motion explains, scaled by the height. It is known once the height
//! roughly is, and the pad is *moving* when its speed is at least [`MOVING_MIN_SPEED_MPS`] and three
//! sigmas. While the aircraft flies at a steady velocity its motion and the pad's look alike
//! (both turn the direction at a steady rate); its accelerations and its descent tell them
//! apart.
//!
//! # Observations
//! A detection gives the ray at its capture, placed with the gimbal and heading read there. The
//! filter, which stands at the last capture it took, is moved to the new capture and updated
//! with it. A detection whose innovation lies outside the gate (a jump no motion explains: a
//! decoy, a misread tag) is rejected and leaves the estimate as it was; when every detection
//! has been rejected for `reset_after`, the estimate was the one that was wrong, and it starts
//! again from the newest detection. Captures older than the filter's are not taken.
//!
//! # The pad's size
//! A sixth state is the pad's side as seen on the same plane, `s = side rho` (the pad's corners'
//! rays meet the plane in a square of that side wherever the pad lies: the pad is level). Its
//! motion is `rho`'s, `s' = s / g`, so the way the measured side grows as the aircraft
//! descends tells the height even with the pad straight below, where the direction does not
//! change at all; the pad's true size is never needed. Without it a height learnt on the
//! approach was carried down by the odometry alone, its error a fixed number of metres: 1.9 m
//! low from 14.5 m, it reached zero 1.9 m above the pad, where the prediction blew up and the
//! landing steered by it (the MAVLink table's visual landing from 15 m, 0.30 m off). The side
//! is started again from the next measurement when the sensor or its zoom changes (the
//! camera's scale error differs between them) and when a measurement lies outside the gate
//! (the detector placed the pad through another of its tags).
//!
//! Rays within `MAX_THETA_DEG` of the horizon are not estimated (the plane is too far along
//! them): the estimate is dropped, and the loop carries such detections through rotations only.

use crate::camera::Sensor;
use nalgebra::{
    Matrix1, Matrix2, Matrix2x6, Matrix6, RowVector6, SMatrix, Vector2, Vector3, Vector6,
};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Rays further than this from nadir are not estimated, degrees.
pub const MAX_THETA_DEG: f64 = 85.0;

/// The estimator's noise model and gate. Checked by `alight-config`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorParams {
    /// Error of a detected pad centre, pixels of the detected frame (1 sigma).
    pub center_sigma_px: f64,
    /// Least error of a detection's direction, degrees (1 sigma): the gimbal's and attitude's
    /// reporting and the capture time's uncertainty, whatever the pixel scale.
    pub direction_floor_deg: f64,
    /// Drift of the direction the motion model does not explain, degrees per square root of a
    /// second.
    pub drift_deg_per_sqrt_s: f64,
    /// Error of the telemetry's velocity, m/s (1 sigma, each axis).
    pub velocity_sigma_mps: f64,
    /// Uncertainty of the inverse height before any motion was seen, 1/m (1 sigma).
    pub inverse_height_sigma_per_m: f64,
    /// A detection further than this many sigmas (Mahalanobis) from the prediction is rejected.
    pub gate_sigma: f64,
    /// Every detection rejected for this long: start again from the newest.
    pub reset_after: Duration,
    /// The pad's speed before anything is known of it, m/s (1 sigma, each axis); 0: the pad
    /// lies still.
    pub pad_speed_sigma_mps: f64,
    /// How fast the pad's velocity changes, m/s² (1 sigma, each axis; a car braking, a boat's
    /// surge).
    pub pad_accel_sigma_mps2: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        EstimatorParams {
            center_sigma_px: 1.0,
            direction_floor_deg: 0.05,
            drift_deg_per_sqrt_s: 0.3,
            velocity_sigma_mps: 0.1,
            inverse_height_sigma_per_m: 0.1,
            gate_sigma: 5.0,
            reset_after: Duration::from_secs(2),
            pad_speed_sigma_mps: 3.0,
            pad_accel_sigma_mps2: 0.1,
        }
    }
}

/// One detection as the estimator takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayObservation {
    /// The frame's capture.
    pub captured_at: Duration,
    /// Unit ray to the pad at capture, level frame aligned with north (x north, y east, z down).
    pub ray_ned: Vector3<f64>,
    /// The aircraft's integrated displacement at capture, m, north-east-down (any fixed origin:
    /// only differences are used).
    pub odometry_ned_m: Vector3<f64>,
    /// The direction's error, degrees (1 sigma), before the floor.
    pub sigma_deg: f64,
    /// The pad's size at capture, when its corners were placed.
    pub side: Option<SideObservation>,
}

/// The pad's side on the plane one unit below the camera at a capture (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideObservation {
    /// The square root of the area the pad's corners' rays enclose on the plane.
    pub side: f64,
    /// Its error (1 sigma).
    pub sigma: f64,
    /// The sensor and zoom factor that measured it: a measurement by another is not compared
    /// with this one's.
    pub sensor: Sensor,
    pub zoom: f64,
}

impl SideObservation {
    /// Whether `other` was measured through the same lens (sensor and zoom factor).
    fn same_lens(&self, other: &SideObservation) -> bool {
        self.sensor == other.sensor && (self.zoom - other.zoom).abs() <= 1e-3 * self.zoom.abs()
    }
}

/// What the estimator did with a detection.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum EstimateUpdate {
    /// The estimate started (again) from this detection.
    Started,
    /// The detection was taken.
    Accepted,
    /// The detection was rejected: it lies this many sigmas from the prediction.
    Rejected { sigmas: f64 },
    /// Captured before the estimate's newest detection, or along a ray too near the horizon:
    /// not taken, not judged.
    Skipped,
}

impl EstimateUpdate {
    /// Whether the detection is now part of the estimate.
    pub fn taken(self) -> bool {
        matches!(self, EstimateUpdate::Started | EstimateUpdate::Accepted)
    }
}

/// The estimated direction to the pad at some instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadEstimate {
    /// Unit ray to the pad, level frame aligned with north (x north, y east, z down).
    pub ray_ned: Vector3<f64>,
    /// The direction's uncertainty, degrees (1 sigma, the larger axis).
    pub sigma_deg: f64,
    /// The height above the pad the motion implies, m; none while the motion has not told it
    /// apart from far away (its inverse within two sigmas of zero).
    pub height_m: Option<f64>,
    /// Where the pad is on the ground relative to the point below the aircraft; known with the
    /// height.
    pub ground: Option<GroundPosition>,
    /// The pad's velocity relative to the ground; known once the height roughly is (its
    /// inverse beyond one sigma of zero).
    pub pad_velocity: Option<PadVelocity>,
}

/// A pad slower than this never counts as moving, m/s.
pub const MOVING_MIN_SPEED_MPS: f64 = 0.3;

/// The pad's own velocity over the ground, m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadVelocity {
    pub north_mps: f64,
    pub east_mps: f64,
    /// Its uncertainty, m/s (1 sigma, the larger axis).
    pub sigma_mps: f64,
}

impl PadVelocity {
    pub fn speed_mps(&self) -> f64 {
        self.north_mps.hypot(self.east_mps)
    }

    /// Whether the pad is moving: at least [`MOVING_MIN_SPEED_MPS`] and three sigmas.
    pub fn moving(&self) -> bool {
        let speed = self.speed_mps();
        speed >= MOVING_MIN_SPEED_MPS && speed >= 3.0 * self.sigma_mps
    }
}

/// The pad's horizontal position relative to the point below the aircraft, m. The filter's
/// motion model moves it by exactly the aircraft's displacement (`u / rho - d_north`), so it
/// stays right however wrong the learnt height becomes near the ground; only its scale at the
/// last detection carries the height's error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPosition {
    pub north_m: f64,
    pub east_m: f64,
    /// Its uncertainty, m (1 sigma, the larger axis).
    pub sigma_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    /// The last capture taken.
    time: Duration,
    /// The aircraft's odometry there.
    odometry: Vector3<f64>,
    /// `(u, v, rho, a, b, s)`.
    x: Vector6<f64>,
    p: Matrix6<f64>,
    /// The side measurement `s` was last updated with; none while `s` is not started (`s` and
    /// its covariance are then zero).
    side: Option<SideObservation>,
}

/// The filter (see the module doc). Pure: time and motion are passed in.
#[derive(Debug, Clone, PartialEq)]
pub struct PadEstimator {
    params: EstimatorParams,
    state: Option<State>,
    /// Since when every detection has been rejected.
    rejecting_since: Option<Duration>,
}

/// `g = 1 - rho d_down` is kept at least this (the aircraft cannot pass below the pad).
const MIN_GAIN_DENOMINATOR: f64 = 0.1;

/// Relative drift of the pad's measured side the motion does not explain, per second (a
/// variance rate: 1 % in a second, 3 % in ten).
const SIDE_DRIFT_PER_S: f64 = 1e-4;

impl PadEstimator {
    pub fn new(params: EstimatorParams) -> PadEstimator {
        PadEstimator {
            params,
            state: None,
            rejecting_since: None,
        }
    }

    /// Forget the pad (another pad selected).
    pub fn reset(&mut self) {
        self.state = None;
        self.rejecting_since = None;
    }

    /// Whether there is an estimate.
    pub fn is_started(&self) -> bool {
        self.state.is_some()
    }

    /// Take a detection.
    pub fn update(&mut self, obs: &RayObservation) -> EstimateUpdate {
        let Some(z) = plane_point(&obs.ray_ned) else {
            self.reset();
            return EstimateUpdate::Skipped;
        };
        let sigma = self.measurement_sigma(obs.sigma_deg, &z);
        let r = Matrix2::identity() * sigma * sigma;
        let Some(state) = self.state else {
            self.start(obs, z, r);
            return EstimateUpdate::Started;
        };
        if obs.captured_at < state.time {
            return EstimateUpdate::Skipped;
        }
        let predicted =
            self.predicted(&state, obs.captured_at, obs.odometry_ned_m - state.odometry);
        let h = Matrix2x6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        let innovation = z - Vector2::new(predicted.x.x, predicted.x.y);
        let s = h * predicted.p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            self.start(obs, z, r);
            return EstimateUpdate::Started;
        };
        let sigmas = (innovation.transpose() * s_inv * innovation)[(0, 0)]
            .max(0.0)
            .sqrt();
        if sigmas > self.params.gate_sigma {
            let since = *self.rejecting_since.get_or_insert(obs.captured_at);
            if obs.captured_at.saturating_sub(since) >= self.params.reset_after {
                self.start(obs, z, r);
                return EstimateUpdate::Started;
            }
            return EstimateUpdate::Rejected { sigmas };
        }
        self.rejecting_since = None;
        let k = predicted.p * h.transpose() * s_inv;
        let mut state = State {
            time: obs.captured_at,
            odometry: obs.odometry_ned_m,
            x: predicted.x + k * innovation,
            p: joseph(&predicted.p, &k, &h, &r),
            side: predicted.side,
        };
        if let Some(side) = obs.side {
            self.take_side(&mut state, side);
        }
        if state.x[2] < 0.0 {
            // Beyond the horizon is no height: the nearest physical value.
            state.x[2] = 0.0;
        }
        self.state = Some(state);
        EstimateUpdate::Accepted
    }

    /// Update `state` with the pad's measured side, or start `s` from it: when it is not
    /// started, was measured through another lens, or lies outside the gate.
    fn take_side(&self, state: &mut State, side: SideObservation) {
        let r = side.sigma * side.sigma;
        let restart = |state: &mut State| {
            for i in 0..6 {
                state.p[(5, i)] = 0.0;
                state.p[(i, 5)] = 0.0;
            }
            state.x[5] = side.side;
            state.p[(5, 5)] = r;
            state.side = Some(side);
        };
        if !(side.side.is_finite() && side.side > 0.0 && r.is_finite() && r > 0.0) {
            return;
        }
        if !state.side.is_some_and(|s| s.same_lens(&side)) {
            restart(state);
            return;
        }
        let innovation = side.side - state.x[5];
        let s = state.p[(5, 5)] + r;
        // NaN is outside.
        let within = innovation.abs() <= self.params.gate_sigma * s.sqrt();
        if !within {
            restart(state);
            return;
        }
        let h = RowVector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let k = state.p * h.transpose() / s;
        state.x += k * innovation;
        state.p = joseph(&state.p, &k, &h, &Matrix1::new(r));
        state.side = Some(side);
    }

    /// The estimate at `time`, the aircraft's odometry there being `odometry_ned_m`; none before
    /// the first detection.
    pub fn estimate(&self, time: Duration, odometry_ned_m: Vector3<f64>) -> Option<PadEstimate> {
        let state = self.state?;
        let at = self.predicted(
            &state,
            time.max(state.time),
            odometry_ned_m - state.odometry,
        );
        let (u, v, rho) = (at.x[0], at.x[1], at.x[2]);
        let ray_ned = Vector3::new(u, v, 1.0).normalize();
        // Back from the plane to angles: d(tan theta) = d theta / cos^2 theta.
        let cos2 = ray_ned.z * ray_ned.z;
        let plane_sigma = at.p.fixed_view::<2, 2>(0, 0).symmetric_eigenvalues().max();
        let sigma_deg = (plane_sigma.max(0.0).sqrt() * cos2).to_degrees();
        let rho_sigma = at.p[(2, 2)].max(0.0).sqrt();
        let known = rho > 2.0 * rho_sigma && rho > 0.0;
        let ground = self.ground(&state, time, odometry_ned_m - state.odometry);
        Some(PadEstimate {
            ray_ned,
            sigma_deg,
            height_m: known.then(|| 1.0 / rho),
            ground,
            pad_velocity: Self::pad_velocity(&state),
        })
    }

    /// The pad's velocity `(a, b) / rho` at `state`, once the height is roughly known there
    /// (`rho` beyond one sigma): its own uncertainty says how far to trust it. Near the ground
    /// `rho`'s sigma grows with the descent faster than `rho` itself, while `(a, b) / rho`, which
    /// the direction's rate over the aircraft's own velocity fixes, stays well known.
    fn pad_velocity(state: &State) -> Option<PadVelocity> {
        let x = &state.x;
        let (rho, a, b) = (x[2], x[3], x[4]);
        if !(rho > 0.0 && rho > state.p[(2, 2)].max(0.0).sqrt()) {
            return None;
        }
        // (a / rho, b / rho) and its Jacobian in (u, v, rho, a, b, s).
        let j = Matrix2x6::new(
            0.0,
            0.0,
            -a / (rho * rho),
            1.0 / rho,
            0.0,
            0.0,
            0.0,
            0.0,
            -b / (rho * rho),
            0.0,
            1.0 / rho,
            0.0,
        );
        let var = (j * state.p * j.transpose()).symmetric_eigenvalues().max();
        Some(PadVelocity {
            north_mps: a / rho,
            east_mps: b / rho,
            sigma_mps: var.max(0.0).sqrt(),
        })
    }

    /// The pad's ground position at `time`, the aircraft having moved by `d` since `state`'s
    /// capture: the position there, moved on by the pad's velocity, less the displacement.
    /// Read from the state at the capture, where the height was learnt, not from the
    /// prediction, whose height the displacement's error can carry past the pad. Its
    /// uncertainty grows with the velocity's error.
    fn ground(&self, state: &State, time: Duration, d: Vector3<f64>) -> Option<GroundPosition> {
        let x = &state.x;
        let (u, v, rho, a, b) = (x[0], x[1], x[2], x[3], x[4]);
        if !(rho > 0.0 && rho > 2.0 * state.p[(2, 2)].max(0.0).sqrt()) {
            return None;
        }
        let dt = time.saturating_sub(state.time).as_secs_f64();
        // ((u + a dt) / rho, (v + b dt) / rho) and its Jacobian in (u, v, rho, a, b, s).
        let (un, vn) = (u + a * dt, v + b * dt);
        let j = Matrix2x6::new(
            1.0 / rho,
            0.0,
            -un / (rho * rho),
            dt / rho,
            0.0,
            0.0,
            0.0,
            1.0 / rho,
            -vn / (rho * rho),
            0.0,
            dt / rho,
            0.0,
        );
        let moved = (self.params.velocity_sigma_mps.powi(2)
            + (self.params.pad_accel_sigma_mps2 * dt).powi(2))
            * dt;
        let at_capture = (j * state.p * j.transpose()).symmetric_eigenvalues().max();
        Some(GroundPosition {
            north_m: un / rho - d.x,
            east_m: vn / rho - d.y,
            sigma_m: (at_capture.max(0.0) + moved).sqrt(),
        })
    }

    fn start(&mut self, obs: &RayObservation, z: Vector2<f64>, r: Matrix2<f64>) {
        let rho_sigma = self.params.inverse_height_sigma_per_m;
        let mut p = Matrix6::zeros();
        p.fixed_view_mut::<2, 2>(0, 0).copy_from(&r);
        p[(2, 2)] = rho_sigma * rho_sigma;
        // `(a, b) = rho w`: the pad's speed at the height's prior uncertainty.
        let rate_sigma = self.params.pad_speed_sigma_mps * rho_sigma;
        p[(3, 3)] = rate_sigma * rate_sigma;
        p[(4, 4)] = rate_sigma * rate_sigma;
        let mut state = State {
            time: obs.captured_at,
            odometry: obs.odometry_ned_m,
            x: Vector6::new(z.x, z.y, 0.0, 0.0, 0.0, 0.0),
            p,
            side: None,
        };
        if let Some(side) = obs.side {
            self.take_side(&mut state, side);
        }
        self.state = Some(state);
        self.rejecting_since = None;
    }

    /// The direction's error on the unit plane for a detection of `sigma_deg` at `z`.
    fn measurement_sigma(&self, sigma_deg: f64, z: &Vector2<f64>) -> f64 {
        let deg = sigma_deg.max(self.params.direction_floor_deg);
        // d(tan theta) = d theta (1 + tan^2 theta): the radial axis, the larger one.
        deg.to_radians() * (1.0 + z.norm_squared())
    }

    /// `state` moved to `time` through the aircraft's displacement `d` since its capture.
    fn predicted(&self, state: &State, time: Duration, d: Vector3<f64>) -> State {
        let s = &state.x;
        let (u, v, rho, a, b, side) = (s[0], s[1], s[2], s[3], s[4], s[5]);
        let dt = time.saturating_sub(state.time).as_secs_f64();
        let g = (1.0 - rho * d.z).max(MIN_GAIN_DENOMINATOR);
        let x = Vector6::new(
            (u + a * dt - rho * d.x) / g,
            (v + b * dt - rho * d.y) / g,
            rho / g,
            a / g,
            b / g,
            side / g,
        );
        #[rustfmt::skip]
        let f = Matrix6::new(
            1.0 / g, 0.0, (-d.x + x[0] * d.z) / g, dt / g, 0.0, 0.0,
            0.0, 1.0 / g, (-d.y + x[1] * d.z) / g, 0.0, dt / g, 0.0,
            0.0, 0.0, 1.0 / (g * g), 0.0, 0.0, 0.0,
            0.0, 0.0, x[3] * d.z / g, 1.0 / g, 0.0, 0.0,
            0.0, 0.0, x[4] * d.z / g, 0.0, 1.0 / g, 0.0,
            0.0, 0.0, x[5] * d.z / g, 0.0, 0.0, 1.0 / g,
        );
        let drift =
            self.params.drift_deg_per_sqrt_s.to_radians() * (1.0 + x[0] * x[0] + x[1] * x[1]);
        let moved = self.params.velocity_sigma_mps * x[2];
        let q_plane = (drift * drift + moved * moved) * dt;
        let q_rho = (self.params.velocity_sigma_mps * x[2] * x[2]).powi(2) * dt;
        // The pad's acceleration, as a rate of `(a, b)` at the height (at least the prior's
        // uncertainty of it, so that far away, `rho` near zero, the rate can still be learnt).
        let rho_for_accel = x[2].max(0.0)
            + self
                .params
                .inverse_height_sigma_per_m
                .min(state.p[(2, 2)].max(0.0).sqrt());
        let q_rate = (self.params.pad_accel_sigma_mps2 * rho_for_accel).powi(2) * dt;
        // The side moves as `rho` does with the velocity's error, and drifts with what the
        // model leaves out (the lens's distortion across the frame, a deck's tilt): relatively.
        let q_side = if state.side.is_some() {
            ((self.params.velocity_sigma_mps * x[2]).powi(2) + SIDE_DRIFT_PER_S)
                * (x[5] * x[5])
                * dt
        } else {
            0.0
        };
        let q = Matrix6::from_diagonal(&Vector6::new(
            q_plane, q_plane, q_rho, q_rate, q_rate, q_side,
        ));
        State {
            time,
            odometry: state.odometry + d,
            x,
            p: f * state.p * f.transpose() + q,
            side: state.side,
        }
    }
}

/// The covariance `p` after a measurement `h` of noise `r` taken with gain `k`, in Joseph form
/// (stays symmetric and positive whatever the gain's rounding).
fn joseph<const M: usize>(
    p: &Matrix6<f64>,
    k: &SMatrix<f64, 6, M>,
    h: &SMatrix<f64, M, 6>,
    r: &SMatrix<f64, M, M>,
) -> Matrix6<f64> {
    let a = Matrix6::identity() - k * h;
    let p = a * p * a.transpose() + k * r * k.transpose();
    (p + p.transpose()) * 0.5
}

/// Where a ray meets the plane one unit below: `(x / z, y / z)`; none for rays within
/// `90 - MAX_THETA_DEG` of the horizon or above it. Any level frame: a turn about the vertical
/// turns the point with it.
pub fn plane_point(ray: &Vector3<f64>) -> Option<Vector2<f64>> {
    let n = ray.norm();
    if !(n.is_finite() && n > 0.0) || ray.z / n < MAX_THETA_DEG.to_radians().cos() {
        return None;
    }
    Some(Vector2::new(ray.x / ray.z, ray.y / ray.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ray from an aircraft at `aircraft` (NED, m) to a pad at `pad`.
    fn ray(aircraft: Vector3<f64>, pad: Vector3<f64>) -> Vector3<f64> {
        (pad - aircraft).normalize()
    }

    fn obs(ms: u64, aircraft: Vector3<f64>, pad: Vector3<f64>) -> RayObservation {
        RayObservation {
            captured_at: Duration::from_millis(ms),
            ray_ned: ray(aircraft, pad),
            odometry_ned_m: aircraft,
            sigma_deg: 0.05,
            side: None,
        }
    }

    /// A pad known to lie still: flying at a steady velocity, the aircraft's motion is told
    /// apart from the pad's only because the pad cannot move.
    fn still() -> EstimatorParams {
        EstimatorParams {
            pad_speed_sigma_mps: 0.0,
            pad_accel_sigma_mps2: 0.0,
            ..EstimatorParams::default()
        }
    }

    /// Aircraft and pad positions (NED, m) at `t` s, both level paths.
    type Path = fn(f64) -> Vector3<f64>;

    /// Detections at 10 Hz for `seconds` of an aircraft on `aircraft` and a pad on `pad`.
    fn fly(est: &mut PadEstimator, seconds: f64, aircraft: Path, pad: Path) {
        for i in 0..=(seconds * 10.0).round() as u32 {
            let t = f64::from(i) * 0.1;
            let o = obs(u64::from(i) * 100, aircraft(t), pad(t));
            assert!(est.update(&o).taken(), "{t}");
        }
    }

    /// Hovering for a second, then east at 1 m/s² up to 4 m/s, descending at 0.5 m/s for 10 s
    /// (an approach's own manoeuvres).
    fn manoeuvring(t: f64) -> Vector3<f64> {
        let east = if t < 1.0 {
            0.0
        } else {
            0.5 * (t - 1.0).min(4.0).powi(2) + 4.0 * (t - 5.0).max(0.0)
        };
        Vector3::new(0.0, east, 0.5 * t.min(10.0))
    }

    #[test]
    fn learns_a_moving_pads_velocity_while_the_aircraft_manoeuvres_and_predicts_where_it_goes() {
        // A car 15 m below drives east at 3 m/s; the aircraft, hovering at first, speeds up
        // after it at 1 m/s² and descends at 0.5 m/s (the approach's own manoeuvres).
        let pad: Path = |t| Vector3::new(10.0, -4.0 + 3.0 * t, 15.0);
        let aircraft: Path = manoeuvring;
        let mut est = PadEstimator::new(EstimatorParams::default());
        fly(&mut est, 8.0, aircraft, pad);
        let e = est.estimate(Duration::from_secs(8), aircraft(8.0)).unwrap();
        let w = e.pad_velocity.expect("known with the height");
        assert!(
            w.north_mps.abs() < 0.3 && (w.east_mps - 3.0).abs() < 0.3,
            "{w:?}"
        );
        assert!(w.moving(), "{w:?}");
        let h = e.height_m.expect("the height is learnt");
        assert!((h - 11.0).abs() < 1.0, "{h}");
        // A second on, without a detection: the pad is where its velocity took it.
        let later = aircraft(9.0);
        let e = est.estimate(Duration::from_secs(9), later).unwrap();
        let truth = ray(later, pad(9.0));
        assert!(angle_deg(&e.ray_ned, &truth) < 0.5, "{e:?}");
        let g = e.ground.unwrap();
        let rel = pad(9.0) - later;
        // 10 m off to the north its scale carries the height's error (about 10 % after eight
        // seconds), and says so.
        let miss = (g.north_m - rel.x).hypot(g.east_m - rel.y);
        assert!(miss < 1.0 && miss < 2.0 * g.sigma_m, "{g:?} {rel:?}");
    }

    #[test]
    fn a_still_pad_is_not_reported_moving() {
        // The same manoeuvres over a pad that lies still.
        let pad: Path = |_| Vector3::new(10.0, 20.0, 15.0);
        let aircraft: Path = manoeuvring;
        let mut est = PadEstimator::new(EstimatorParams::default());
        fly(&mut est, 8.0, aircraft, pad);
        let e = est.estimate(Duration::from_secs(8), aircraft(8.0)).unwrap();
        let w = e.pad_velocity.expect("known with the height");
        assert!(w.speed_mps() < 0.3 && !w.moving(), "{w:?}");
    }

    fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.normalize()
            .dot(&b.normalize())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn learns_the_height_from_motion_and_carries_the_direction_through_translation() {
        // A pad 20 m below; the aircraft flies north at 1 m/s while descending at 0.5 m/s.
        let pad = Vector3::new(5.0, -3.0, 20.0);
        let mut est = PadEstimator::new(still());
        let at = |t: f64| Vector3::new(t, 0.0, 0.5 * t);
        for i in 0..=60u32 {
            let t = f64::from(i) * 0.1;
            let taken = est.update(&obs(u64::from(i) * 100, at(t), pad));
            assert!(taken.taken(), "{i}: {taken:?}");
        }
        // One second after the last detection the aircraft is elsewhere; the estimate says
        // where the pad is from there, which a rotation-only carry would miss by degrees.
        let later = at(7.0);
        let e = est.estimate(Duration::from_secs(7), later).unwrap();
        let truth = ray(later, pad);
        let stale = ray(at(6.0), pad);
        assert!(angle_deg(&stale, &truth) > 2.0);
        assert!(angle_deg(&e.ray_ned, &truth) < 0.1, "{e:?}");
        let h = e.height_m.expect("the height is learnt");
        assert!((h - (20.0 - 3.5)).abs() < 0.5, "{h}");
        // On the ground, the pad is where it is: 5 m north of the start, 3 m west.
        let g = e.ground.expect("known with the height");
        assert!((g.north_m - (5.0 - 7.0)).abs() < 0.1, "{g:?}");
        assert!((g.east_m - -3.0).abs() < 0.1, "{g:?}");
        assert!(g.sigma_m > 0.0 && g.sigma_m < 0.5, "{g:?}");
        // Its uncertainty is the detections' at the last capture, and grows with the drift and
        // the velocity's error over the second since.
        let at_capture = est.estimate(Duration::from_secs(6), at(6.0)).unwrap();
        assert!(at_capture.sigma_deg < 0.1, "{at_capture:?}");
        assert!(
            e.sigma_deg > at_capture.sigma_deg && e.sigma_deg < 1.0,
            "{e:?}"
        );
    }

    #[test]
    fn the_ground_position_follows_the_aircraft_down_past_a_wrong_height() {
        // Learn the height flying east 10 m above the pad, then descend blind to the ground
        // and slide 0.4 m north: the pad's ground position moves by exactly that, even after
        // the descent passed the height the filter had learnt (an odometry that reads 10 %
        // long is what a low learnt height looks like).
        let pad = Vector3::new(1.0, 4.0, 10.0);
        let mut est = PadEstimator::new(still());
        let at = |t: f64| Vector3::new(0.0, 0.5 * t, 0.0);
        for i in 0..=40u32 {
            let t = f64::from(i) * 0.1;
            assert!(est.update(&obs(u64::from(i) * 100, at(t), pad)).taken());
        }
        let last = at(4.0);
        let before = est
            .estimate(Duration::from_secs(4), last)
            .and_then(|e| e.ground)
            .expect("the height is learnt");
        assert!((before.north_m - 1.0).abs() < 0.05, "{before:?}");
        assert!((before.east_m - 2.0).abs() < 0.05, "{before:?}");
        let down = last + Vector3::new(0.4, 0.0, 11.0);
        let e = est.estimate(Duration::from_secs(20), down).unwrap();
        let g = e.ground.unwrap();
        assert!((g.north_m - 0.6).abs() < 0.05, "{g:?}");
        assert!((g.east_m - 2.0).abs() < 0.05, "{g:?}");
        assert!(g.sigma_m > before.sigma_m, "{g:?} {before:?}");
    }

    /// A detection of a 1 m pad at `pad` from `aircraft`, with its side measured through
    /// `zoom` of the wide sensor (1 % error), the side seen `scale` times its true size (a
    /// lens whose focal length differs from the model's).
    fn sized(
        ms: u64,
        aircraft: Vector3<f64>,
        pad: Vector3<f64>,
        zoom: f64,
        scale: f64,
    ) -> RayObservation {
        let height = pad.z - aircraft.z;
        let side = scale / height;
        RayObservation {
            side: Some(SideObservation {
                side,
                sigma: 0.01 * side,
                sensor: Sensor::Wide,
                zoom,
            }),
            ..obs(ms, aircraft, pad)
        }
    }

    #[test]
    fn learns_the_height_from_the_pads_growth_straight_above_it() {
        // Straight above the pad, descending at 0.5 m/s from 15 m: the direction never changes,
        // so only the pad's growth tells the height. It is learnt within a few seconds and
        // followed down to 1 m above the pad, where the direction stays certain.
        let pad = Vector3::new(0.0, 0.0, 15.0);
        let at = |t: f64| Vector3::new(0.0, 0.0, 0.5 * t);
        let mut est = PadEstimator::new(EstimatorParams::default());
        let mut blind = PadEstimator::new(EstimatorParams::default());
        for i in 0..=196u32 {
            let t = f64::from(i) / 7.0;
            let ms = u64::from(i) * 1000 / 7;
            assert!(est.update(&sized(ms, at(t), pad, 1.0, 1.0)).taken(), "{t}");
            assert!(blind.update(&obs(ms, at(t), pad)).taken(), "{t}");
            if t >= 6.0 {
                let e = est.estimate(Duration::from_millis(ms), at(t)).unwrap();
                let truth = 15.0 - 0.5 * t;
                let h = e.height_m.expect("known from the growth");
                assert!((h - truth).abs() < 0.1 * truth, "{t}: {h} at {truth}");
                assert!(e.sigma_deg < 1.0, "{t}: {e:?}");
            }
        }
        // 1.15 m above the pad, 0.3 s after the last capture (a live view's delay): the
        // direction is right, as uncertain as the velocity's error over that time makes it
        // (0.03 m at 1 m, under 2 deg), not more.
        let e = est
            .estimate(Duration::from_millis(27_700), at(27.7))
            .unwrap();
        assert!(
            e.sigma_deg < 2.5 && angle_deg(&e.ray_ned, &Vector3::z()) < 1.0,
            "{e:?}"
        );
        // Without the pad's size nothing tells the height there.
        let e = blind
            .estimate(Duration::from_millis(28_000), at(28.0))
            .unwrap();
        assert_eq!(e.height_m, None);
    }

    #[test]
    fn a_side_through_another_lens_or_outside_the_gate_starts_the_side_again() {
        // Learn the height descending over the pad, then the zoom changes (the side seen twice
        // as large) and later the detector places the pad through a tag that reads it 30 %
        // small: neither moves the height.
        let pad = Vector3::new(0.0, 0.0, 15.0);
        let at = |t: f64| Vector3::new(0.0, 0.0, 0.5 * t);
        let mut est = PadEstimator::new(EstimatorParams::default());
        // Detections `from..to` at 7 Hz; the last one's capture, ms.
        let fly = |est: &mut PadEstimator, from: u32, to: u32, zoom: f64, scale: f64| {
            let mut ms = 0;
            for i in from..to {
                let t = f64::from(i) / 7.0;
                ms = u64::from(i) * 1000 / 7;
                assert!(
                    est.update(&sized(ms, at(t), pad, zoom, scale)).taken(),
                    "{t}"
                );
            }
            ms
        };
        let height = |est: &PadEstimator, ms: u64| {
            let t = ms as f64 / 1000.0;
            est.estimate(Duration::from_millis(ms), at(t))
                .and_then(|e| e.height_m)
                .expect("known")
        };
        let truth = |ms: u64| 15.0 - 0.5 * ms as f64 / 1000.0;
        let ms = fly(&mut est, 0, 70, 1.0, 1.0);
        let before = height(&est, ms);
        assert!((before - truth(ms)).abs() < 0.5, "{before}");
        let ms = fly(&mut est, 70, 71, 2.0, 2.0);
        let after = height(&est, ms);
        assert!((after - truth(ms)).abs() < 0.5, "{before} -> {after}");
        let ms = fly(&mut est, 71, 72, 2.0, 2.0 * 0.7);
        let after = height(&est, ms);
        assert!((after - truth(ms)).abs() < 0.5, "{after}");
        // And it goes on learning through the new lens.
        let ms = fly(&mut est, 72, 140, 2.0, 1.4);
        let h = height(&est, ms);
        assert!(
            (h - truth(ms)).abs() < 0.05 * truth(ms),
            "{h} at {}",
            truth(ms)
        );
    }

    #[test]
    fn without_motion_it_knows_no_height_and_keeps_the_direction() {
        let pad = Vector3::new(2.0, 1.0, 30.0);
        let mut est = PadEstimator::new(EstimatorParams::default());
        for i in 0..20 {
            assert!(est.update(&obs(i * 100, Vector3::zeros(), pad)).taken());
        }
        let e = est
            .estimate(Duration::from_secs(3), Vector3::zeros())
            .unwrap();
        assert_eq!(e.height_m, None);
        assert_eq!(e.ground, None);
        assert!(angle_deg(&e.ray_ned, &ray(Vector3::zeros(), pad)) < 0.05);
    }

    #[test]
    fn rejects_a_jump_no_motion_explains_and_starts_again_when_it_persists() {
        let pad = Vector3::new(0.0, 0.0, 10.0);
        let decoy = Vector3::new(3.0, 0.0, 10.0);
        let mut est = PadEstimator::new(EstimatorParams::default());
        for i in 0..10 {
            est.update(&obs(i * 100, Vector3::zeros(), pad));
        }
        let jump = est.update(&obs(1000, Vector3::zeros(), decoy));
        assert!(
            matches!(jump, EstimateUpdate::Rejected { sigmas } if sigmas > 5.0),
            "{jump:?}"
        );
        // The estimate still points at the pad...
        let e = est
            .estimate(Duration::from_millis(1000), Vector3::zeros())
            .unwrap();
        assert!(angle_deg(&e.ray_ned, &ray(Vector3::zeros(), pad)) < 0.1);
        // ...and the pad itself is taken again between the rejections.
        assert!(est.update(&obs(1100, Vector3::zeros(), pad)).taken());
        // Only the decoy for `reset_after`: the estimate starts again from it.
        let mut last = EstimateUpdate::Skipped;
        for i in 12..=40 {
            last = est.update(&obs(i * 100, Vector3::zeros(), decoy));
            if last.taken() {
                assert_eq!(last, EstimateUpdate::Started);
                assert!(i * 100 >= 1200 + 2000, "{i}");
                break;
            }
        }
        assert_eq!(last, EstimateUpdate::Started);
    }

    #[test]
    fn skips_old_captures_and_rays_near_the_horizon() {
        let pad = Vector3::new(0.0, 0.0, 10.0);
        let mut est = PadEstimator::new(EstimatorParams::default());
        assert_eq!(
            est.update(&obs(500, Vector3::zeros(), pad)),
            EstimateUpdate::Started
        );
        assert_eq!(
            est.update(&obs(400, Vector3::zeros(), pad)),
            EstimateUpdate::Skipped
        );
        let horizon = RayObservation {
            ray_ned: Vector3::new(1.0, 0.0, 0.01),
            ..obs(600, Vector3::zeros(), pad)
        };
        assert_eq!(est.update(&horizon), EstimateUpdate::Skipped);
        assert!(!est.is_started());
    }
}
