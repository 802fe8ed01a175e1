//! The aircraft's own imperfections, which alight does not share: how the gimbal reports its
//! angles and how well it holds the camera level, how the airframe tilts, and how the flight
//! controller's own landing drifts.
//!
//! - Gimbal reports (`[gimbal]`): the reported angle is the true one plus a bias (pitch; and a
//!   heading offset between the gimbal's yaw reference and the aircraft's, growing with a
//!   drift), seen through a deadband (the report moves only when the angle has moved more than
//!   the deadband since the last report) plus white noise per sample. Relative-angle commands
//!   smaller than the command deadband do not move the gimbal.
//! - Stabilisation: the gimbal cancels the airframe's roll and pitch with a first-order lag, so
//!   while the aircraft changes its attitude the camera tilts by the part not yet cancelled.
//! - Attitude: the airframe tilts its thrust to accelerate and to hold against the air's drag,
//!   `tan(tilt) = (a + c_d |v_air| v_air) / g`; the telemetry attitude carries the tilt.
//! - Landing drift (`[landing]`): during the flight controller's landing it holds position with
//!   a velocity error (an Ornstein-Uhlenbeck process), lets a share of each gust through, and
//!   below the ground-effect height its own downwash stirs it further.
//!
//! Defaults per [`Conditions`]: `ideal` is the world before these were modelled (exact reports,
//! perfect stabilisation, a landing that drifts only with 2 % of the gusts); `realistic` takes
//! the values in `config/scenarios/README.md`, where each one's source is given.

use crate::scenario::Conditions;
use crate::world::standard_normal;
use alight_config::Checker;
use alight_config::ConfigError;
use alight_core::GimbalAngles;
use nalgebra::Matrix3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

/// Gravity, m/s².
const G_MPS2: f64 = 9.81;

/// The flight controller's largest tilt, deg (a Matrice 350 limits its attitude to about 30 deg
/// in its normal mode).
pub const MAX_TILT_DEG: f64 = 30.0;

/// Drag coefficient over mass of a Matrice 350 class airframe, 1/m: its 23 m/s top speed at
/// about 35 deg of tilt gives `g tan(35 deg) / 23²` = 0.013.
const DRAG_PER_M: f64 = 0.013;

/// Raw `[gimbal]`: how the true gimbal reports and holds. Every key optional (the conditions'
/// default).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGimbalTruth {
    pub pitch_bias_deg: Option<f64>,
    pub heading_offset_deg: Option<f64>,
    pub heading_drift_deg_per_min: Option<f64>,
    pub noise_deg: Option<f64>,
    pub report_deadband_deg: Option<f64>,
    pub command_deadband_deg: Option<f64>,
    pub stabilisation_lag_s: Option<f64>,
}

/// The true gimbal's reporting errors and stabilisation, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GimbalTruth {
    /// Reported pitch minus true pitch, deg.
    pub pitch_bias_deg: f64,
    /// Reported yaw (relative to the aircraft) minus the true one at the start, deg: what is
    /// left of the gimbal's and the aircraft's heading references disagreeing after the
    /// backend's start-up measurement.
    pub heading_offset_deg: f64,
    /// Growth of the heading offset, deg per minute (the gimbal's yaw reference drifting).
    pub heading_drift_deg_per_min: f64,
    /// Standard deviation of the white noise on each reported angle, deg.
    pub noise_deg: f64,
    /// The report follows the angle only when it has moved more than this, deg.
    pub report_deadband_deg: f64,
    /// Relative-angle commands smaller than this on an axis do not move that axis, deg.
    pub command_deadband_deg: f64,
    /// Time constant with which the gimbal cancels the airframe's roll and pitch (zero:
    /// perfect stabilisation).
    pub stabilisation_lag: Duration,
}

impl GimbalTruth {
    pub fn of(conditions: Conditions) -> GimbalTruth {
        match conditions {
            Conditions::Ideal => GimbalTruth {
                pitch_bias_deg: 0.0,
                heading_offset_deg: 0.0,
                heading_drift_deg_per_min: 0.0,
                noise_deg: 0.0,
                report_deadband_deg: 0.0,
                command_deadband_deg: 0.0,
                stabilisation_lag: Duration::ZERO,
            },
            Conditions::Realistic => GimbalTruth {
                pitch_bias_deg: 0.3,
                heading_offset_deg: 0.8,
                heading_drift_deg_per_min: 0.3,
                noise_deg: 0.02,
                report_deadband_deg: 0.1,
                command_deadband_deg: 0.1,
                stabilisation_lag: Duration::from_millis(40),
            },
        }
    }
}

/// Raw `[landing]`: how the flight controller's own landing drifts. Every key optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLandingTruth {
    pub gust_share: Option<f64>,
    pub drift_speed_mps: Option<f64>,
    pub drift_correlation_s: Option<f64>,
    pub ground_effect_height_m: Option<f64>,
    pub ground_effect_speed_mps: Option<f64>,
}

/// The flight controller's landing drift, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingTruth {
    /// Share of each gust (the part the velocity loop has not adapted to) that still drifts
    /// the aircraft while it holds position, [0, 1].
    pub gust_share: f64,
    /// Stationary standard deviation of the position hold's velocity error per axis, m/s.
    pub drift_speed_mps: f64,
    /// Correlation time of that error.
    pub drift_correlation: Duration,
    /// Below this height above the ground the downwash adds to the error, m.
    pub ground_effect_height_m: f64,
    /// Added standard deviation per axis at touchdown (growing linearly from zero at the
    /// ground-effect height), m/s.
    pub ground_effect_speed_mps: f64,
}

impl LandingTruth {
    pub fn of(conditions: Conditions) -> LandingTruth {
        match conditions {
            Conditions::Ideal => LandingTruth {
                gust_share: 0.02,
                drift_speed_mps: 0.0,
                drift_correlation: Duration::from_secs(2),
                ground_effect_height_m: 0.0,
                ground_effect_speed_mps: 0.0,
            },
            Conditions::Realistic => LandingTruth {
                gust_share: 0.05,
                drift_speed_mps: 0.03,
                drift_correlation: Duration::from_secs(2),
                ground_effect_height_m: 1.0,
                ground_effect_speed_mps: 0.08,
            },
        }
    }
}

impl RawGimbalTruth {
    pub fn validate(
        &self,
        file: &Path,
        conditions: Conditions,
    ) -> Result<GimbalTruth, ConfigError> {
        let d = GimbalTruth::of(conditions);
        let f = |key: &str, v: Option<f64>, default: f64, lo, hi, unit| {
            Checker::new(file).range(&format!("gimbal.{key}"), v.unwrap_or(default), lo, hi, unit)
        };
        Ok(GimbalTruth {
            pitch_bias_deg: f(
                "pitch_bias_deg",
                self.pitch_bias_deg,
                d.pitch_bias_deg,
                -10.0,
                10.0,
                "deg",
            )?,
            heading_offset_deg: f(
                "heading_offset_deg",
                self.heading_offset_deg,
                d.heading_offset_deg,
                -30.0,
                30.0,
                "deg",
            )?,
            heading_drift_deg_per_min: f(
                "heading_drift_deg_per_min",
                self.heading_drift_deg_per_min,
                d.heading_drift_deg_per_min,
                -10.0,
                10.0,
                "deg/min",
            )?,
            noise_deg: f("noise_deg", self.noise_deg, d.noise_deg, 0.0, 2.0, "deg")?,
            report_deadband_deg: f(
                "report_deadband_deg",
                self.report_deadband_deg,
                d.report_deadband_deg,
                0.0,
                2.0,
                "deg",
            )?,
            command_deadband_deg: f(
                "command_deadband_deg",
                self.command_deadband_deg,
                d.command_deadband_deg,
                0.0,
                2.0,
                "deg",
            )?,
            stabilisation_lag: Duration::from_secs_f64(f(
                "stabilisation_lag_s",
                self.stabilisation_lag_s,
                d.stabilisation_lag.as_secs_f64(),
                0.0,
                1.0,
                "s",
            )?),
        })
    }
}

impl RawLandingTruth {
    pub fn validate(
        &self,
        file: &Path,
        conditions: Conditions,
    ) -> Result<LandingTruth, ConfigError> {
        let d = LandingTruth::of(conditions);
        let f = |key: &str, v: Option<f64>, default: f64, lo, hi, unit| {
            Checker::new(file).range(
                &format!("landing.{key}"),
                v.unwrap_or(default),
                lo,
                hi,
                unit,
            )
        };
        let correlation = f(
            "drift_correlation_s",
            self.drift_correlation_s,
            d.drift_correlation.as_secs_f64(),
            0.05,
            60.0,
            "s",
        )?;
        Ok(LandingTruth {
            gust_share: f("gust_share", self.gust_share, d.gust_share, 0.0, 1.0, "")?,
            drift_speed_mps: f(
                "drift_speed_mps",
                self.drift_speed_mps,
                d.drift_speed_mps,
                0.0,
                2.0,
                "m/s",
            )?,
            drift_correlation: Duration::from_secs_f64(correlation),
            ground_effect_height_m: f(
                "ground_effect_height_m",
                self.ground_effect_height_m,
                d.ground_effect_height_m,
                0.0,
                10.0,
                "m",
            )?,
            ground_effect_speed_mps: f(
                "ground_effect_speed_mps",
                self.ground_effect_speed_mps,
                d.ground_effect_speed_mps,
                0.0,
                2.0,
                "m/s",
            )?,
        })
    }
}

/// The gimbal's angle reports: bias, heading offset and drift, deadband, noise.
#[derive(Debug, Clone)]
pub struct GimbalReporter {
    truth: GimbalTruth,
    rng: ChaCha8Rng,
    /// The report before noise, DJI pitch and relative yaw, deg.
    held: Option<(f64, f64)>,
    report: GimbalAngles,
}

impl GimbalReporter {
    pub fn new(truth: GimbalTruth, seed: u64) -> Self {
        GimbalReporter {
            truth,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x0067_696d_6261_6c00),
            held: None,
            report: GimbalAngles::DOWN,
        }
    }

    /// The gimbal's own angle readings minus the true angles at `now` (DJI pitch, relative
    /// yaw), deg: the bias and the heading offset with its drift, before deadband and noise.
    pub fn reading_offset_deg(&self, now: Duration) -> (f64, f64) {
        let t = &self.truth;
        let minutes = now.as_secs_f64() / 60.0;
        (
            t.pitch_bias_deg,
            t.heading_offset_deg + t.heading_drift_deg_per_min * minutes,
        )
    }

    /// Where the gimbal truly goes when told to centre and point down: it servos on its own
    /// readings, so it ends where those read (-90, 0), off the truth by the reading offset.
    pub fn down_target_deg(&self, now: Duration) -> (f64, f64) {
        let (p, y) = self.reading_offset_deg(now);
        (-90.0 - p, -y)
    }

    /// Take one report sample of the true DJI angles (pitch, relative yaw) at `now`.
    pub fn sample(&mut self, now: Duration, true_dji_deg: (f64, f64)) -> GimbalAngles {
        let t = &self.truth;
        let (dp, dy) = self.reading_offset_deg(now);
        let biased = (true_dji_deg.0 + dp, true_dji_deg.1 + dy);
        let db = t.report_deadband_deg;
        let held = match self.held {
            None => biased,
            Some((p, y)) => (
                if (biased.0 - p).abs() > db {
                    biased.0
                } else {
                    p
                },
                if (biased.1 - y).abs() > db {
                    biased.1
                } else {
                    y
                },
            ),
        };
        self.held = Some(held);
        let (np, ny) = if t.noise_deg > 0.0 {
            (
                t.noise_deg * standard_normal(&mut self.rng),
                t.noise_deg * standard_normal(&mut self.rng),
            )
        } else {
            (0.0, 0.0)
        };
        self.report = GimbalAngles::from_dji(held.0 + np, held.1 + ny);
        self.report
    }

    /// The newest report.
    pub fn report(&self) -> GimbalAngles {
        self.report
    }

    /// A relative-angle step as the gimbal executes it: axes below the deadband stay.
    pub fn deadbanded(&self, pan_deg: f64, tilt_deg: f64) -> (f64, f64) {
        let db = self.truth.command_deadband_deg;
        let cut = |x: f64| if x.abs() < db { 0.0 } else { x };
        (cut(pan_deg), cut(tilt_deg))
    }
}

/// The airframe's roll and pitch, deg (roll positive right wing down, pitch positive nose up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tilt {
    pub roll_deg: f64,
    pub pitch_deg: f64,
}

impl Tilt {
    /// The tilt that produces horizontal acceleration `accel_ne` against the drag of the
    /// air-relative velocity `air_ne`, for an aircraft heading `heading_deg`.
    pub fn of(accel_ne: [f64; 2], air_ne: [f64; 2], heading_deg: f64) -> Tilt {
        let speed = air_ne[0].hypot(air_ne[1]);
        // The thrust's horizontal part: accelerate, and push the air's drag back.
        let fx = accel_ne[0] + DRAG_PER_M * speed * air_ne[0];
        let fy = accel_ne[1] + DRAG_PER_M * speed * air_ne[1];
        let (s, c) = heading_deg.to_radians().sin_cos();
        let forward = fx * c + fy * s;
        let right = -fx * s + fy * c;
        let limit = |x: f64| x.clamp(-MAX_TILT_DEG, MAX_TILT_DEG);
        Tilt {
            roll_deg: limit((right / G_MPS2).atan().to_degrees()),
            pitch_deg: limit(-(forward / G_MPS2).atan().to_degrees()),
        }
    }

    /// Attitude quaternion `[w, x, y, z]`, body to NED (ZYX: heading, pitch, roll).
    pub fn quaternion(&self, heading_deg: f64) -> [f64; 4] {
        let (sy, cy) = (heading_deg.to_radians() / 2.0).sin_cos();
        let (sp, cp) = (self.pitch_deg.to_radians() / 2.0).sin_cos();
        let (sr, cr) = (self.roll_deg.to_radians() / 2.0).sin_cos();
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    }

    /// Rotation of the level frame (forward, right, down) by this roll and pitch.
    pub fn rotation(&self) -> Matrix3<f64> {
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let roll = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
        let pitch = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
        pitch * roll
    }
}

/// The gimbal's stabilisation: the camera tilts by the airframe's tilt minus the part the
/// gimbal has already cancelled (a first-order follower of the tilt).
#[derive(Debug, Clone, Copy)]
pub struct Stabiliser {
    lag: Duration,
    cancelled: Tilt,
}

impl Stabiliser {
    pub fn new(lag: Duration) -> Self {
        Stabiliser {
            lag,
            cancelled: Tilt::default(),
        }
    }

    /// Advance by `dt` with the airframe's tilt `tilt`; returns the camera's residual tilt.
    pub fn advance(&mut self, dt: Duration, tilt: Tilt) -> Tilt {
        let lag = self.lag.as_secs_f64();
        if lag <= 0.0 {
            self.cancelled = tilt;
            return Tilt::default();
        }
        let a = 1.0 - (-dt.as_secs_f64() / lag).exp();
        self.cancelled.roll_deg += (tilt.roll_deg - self.cancelled.roll_deg) * a;
        self.cancelled.pitch_deg += (tilt.pitch_deg - self.cancelled.pitch_deg) * a;
        Tilt {
            roll_deg: tilt.roll_deg - self.cancelled.roll_deg,
            pitch_deg: tilt.pitch_deg - self.cancelled.pitch_deg,
        }
    }
}

/// The flight controller's position-hold error during its landing.
#[derive(Debug, Clone)]
pub struct LandingDrift {
    truth: LandingTruth,
    rng: ChaCha8Rng,
    hold_ne: [f64; 2],
    downwash_ne: [f64; 2],
}

impl LandingDrift {
    pub fn new(truth: LandingTruth, seed: u64) -> Self {
        LandingDrift {
            truth,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x006c_616e_6469_6e67),
            hold_ne: [0.0; 2],
            downwash_ne: [0.0; 2],
        }
    }

    pub fn gust_share(&self) -> f64 {
        self.truth.gust_share
    }

    /// The position hold's own wander now, NE m/s (without the downwash): the error of the
    /// flight controller's position estimate, which its telemetry does not show.
    pub fn hold_ne(&self) -> [f64; 2] {
        self.hold_ne
    }

    /// Advance the error processes by `dt` at `height_m` above the ground; returns the drift
    /// velocity, NE m/s.
    pub fn advance(&mut self, dt: Duration, height_m: f64) -> [f64; 2] {
        let t = self.truth;
        let dts = dt.as_secs_f64();
        let a = (-dts / t.drift_correlation.as_secs_f64()).exp();
        let step = |x: &mut [f64; 2], sigma: f64, rng: &mut ChaCha8Rng| {
            let s = sigma * (1.0 - a * a).sqrt();
            for v in x.iter_mut() {
                *v = a * *v + s * standard_normal(rng);
            }
        };
        if t.drift_speed_mps > 0.0 {
            step(&mut self.hold_ne, t.drift_speed_mps, &mut self.rng);
        }
        let ge = if t.ground_effect_height_m > 0.0 {
            (1.0 - height_m / t.ground_effect_height_m).clamp(0.0, 1.0)
        } else {
            0.0
        };
        if t.ground_effect_speed_mps > 0.0 {
            step(
                &mut self.downwash_ne,
                t.ground_effect_speed_mps,
                &mut self.rng,
            );
        }
        [
            self.hold_ne[0] + ge * self.downwash_ne[0],
            self.hold_ne[1] + ge * self.downwash_ne[1],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_reports_are_exact_and_realistic_ones_are_biased_and_held() {
        let mut ideal = GimbalReporter::new(GimbalTruth::of(Conditions::Ideal), 1);
        let a = ideal.sample(Duration::ZERO, (-60.0, 12.0));
        assert_eq!(a, GimbalAngles::from_dji(-60.0, 12.0));

        let truth = GimbalTruth {
            noise_deg: 0.0,
            ..GimbalTruth::of(Conditions::Realistic)
        };
        let mut r = GimbalReporter::new(truth, 1);
        let first = r.sample(Duration::ZERO, (-60.0, 12.0));
        let want = GimbalAngles::from_dji(-60.0 + 0.3, 12.0 + 0.8);
        assert!((first.theta_g_deg - want.theta_g_deg).abs() < 1e-9);
        assert!((first.phi_g_deg - want.phi_g_deg).abs() < 1e-9);
        // A move inside the deadband does not show; a larger one does.
        let same = r.sample(Duration::ZERO, (-60.05, 12.05));
        assert_eq!(same, first);
        let moved = r.sample(Duration::ZERO, (-60.5, 12.0));
        assert!((moved.dji_pitch_deg() - (-60.5 + 0.3)).abs() < 1e-9);
        // The heading offset drifts: 0.3 deg a minute.
        let later = r.sample(Duration::from_secs(120), (-60.5, 12.0));
        let yaw = |g: GimbalAngles| g.phi_g_deg;
        assert!(
            (yaw(later) - yaw(moved) - 0.6).abs() < 1e-9,
            "{later:?} {moved:?}"
        );
    }

    #[test]
    fn report_noise_has_the_configured_spread_and_is_seeded() {
        let truth = GimbalTruth {
            noise_deg: 0.5,
            report_deadband_deg: 0.0,
            ..GimbalTruth::of(Conditions::Ideal)
        };
        let run = |seed| {
            let mut r = GimbalReporter::new(truth, seed);
            (0..4000)
                .map(|_| r.sample(Duration::ZERO, (-45.0, 0.0)).dji_pitch_deg() + 45.0)
                .collect::<Vec<f64>>()
        };
        let x = run(7);
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        assert!(mean.abs() < 0.03 && (sd - 0.5).abs() < 0.03, "{mean} {sd}");
        assert_eq!(x, run(7));
        assert_ne!(x, run(8));
    }

    #[test]
    fn command_deadband_drops_small_steps() {
        let r = GimbalReporter::new(GimbalTruth::of(Conditions::Realistic), 0);
        assert_eq!(r.deadbanded(0.05, 2.0), (0.0, 2.0));
        let ideal = GimbalReporter::new(GimbalTruth::of(Conditions::Ideal), 0);
        assert_eq!(ideal.deadbanded(0.05, 0.01), (0.05, 0.01));
    }

    #[test]
    fn tilt_follows_acceleration_and_drag() {
        // 1 m/s² forward, heading east: nose down by atan(1 / 9.81) = 5.82 deg.
        let t = Tilt::of([0.0, 1.0], [0.0, 0.0], 90.0);
        assert!(
            (t.pitch_deg + 5.82).abs() < 0.01 && t.roll_deg.abs() < 1e-9,
            "{t:?}"
        );
        // Hovering in a 10 m/s wind from the north (air moving south past the drone: the
        // drone moves north relative to the air): it leans into the wind, nose down.
        let t = Tilt::of([0.0, 0.0], [10.0, 0.0], 0.0);
        let want = -(DRAG_PER_M * 100.0 / G_MPS2).atan().to_degrees();
        assert!((t.pitch_deg - want).abs() < 1e-9, "{t:?}");
        // The quaternion keeps the heading.
        let q = Tilt {
            roll_deg: 3.0,
            pitch_deg: -4.0,
        }
        .quaternion(123.0);
        let [w, x, y, z] = q;
        let heading = (2.0 * (w * z + x * y))
            .atan2(1.0 - 2.0 * (y * y + z * z))
            .to_degrees();
        assert!((heading - 123.0).abs() < 1e-9, "{heading}");
    }

    #[test]
    fn stabilisation_lag_lets_a_step_of_tilt_through_briefly() {
        let mut perfect = Stabiliser::new(Duration::ZERO);
        let step = Tilt {
            roll_deg: 0.0,
            pitch_deg: -10.0,
        };
        assert_eq!(
            perfect.advance(Duration::from_millis(10), step),
            Tilt::default()
        );
        let mut s = Stabiliser::new(Duration::from_millis(40));
        let first = s.advance(Duration::from_millis(10), step);
        // After 10 ms of a 40 ms lag: 10 exp(-1/4) = 7.79 deg still through.
        assert!(
            (first.pitch_deg + 10.0 * (-0.25f64).exp()).abs() < 1e-9,
            "{first:?}"
        );
        let mut last = first;
        for _ in 0..50 {
            last = s.advance(Duration::from_millis(10), step);
        }
        assert!(last.pitch_deg.abs() < 1e-4, "{last:?}");
    }

    #[test]
    fn landing_drift_spreads_as_its_parameters_say() {
        let truth = LandingTruth {
            ground_effect_speed_mps: 0.0,
            ..LandingTruth::of(Conditions::Realistic)
        };
        // Position spread after 6 s of an OU velocity (sigma 0.03 m/s, 2 s): the variance of its
        // integral is 2 s² tau (T - tau (1 - e^(-T/tau))) = 0.0075 m², sd 0.087 m.
        let dt = Duration::from_millis(50);
        let ends: Vec<f64> = (0..400)
            .map(|seed| {
                let mut d = LandingDrift::new(truth, seed);
                // Start from the stationary state: warm up first.
                for _ in 0..400 {
                    d.advance(dt, 10.0);
                }
                let mut x = 0.0;
                for _ in 0..120 {
                    x += d.advance(dt, 10.0)[0] * dt.as_secs_f64();
                }
                x
            })
            .collect();
        let sd = (ends.iter().map(|v| v * v).sum::<f64>() / ends.len() as f64).sqrt();
        let tau = 2.0f64;
        let want = (2.0 * 0.03f64.powi(2) * tau * (6.0 - tau * (1.0 - (-3.0f64).exp()))).sqrt();
        assert!((sd - want).abs() < 0.2 * want, "{sd} {want}");
        // Ideal: no drift at all.
        let mut ideal = LandingDrift::new(LandingTruth::of(Conditions::Ideal), 3);
        assert_eq!(ideal.advance(dt, 0.1), [0.0, 0.0]);
    }

    #[test]
    fn out_of_range_keys_are_named() {
        let raw = RawGimbalTruth {
            noise_deg: Some(-1.0),
            ..RawGimbalTruth::default()
        };
        let e = raw
            .validate(Path::new("s.toml"), Conditions::Ideal)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.toml") && e.contains("gimbal.noise_deg"),
            "{e}"
        );
        let raw = RawLandingTruth {
            gust_share: Some(1.5),
            ..RawLandingTruth::default()
        };
        let e = raw
            .validate(Path::new("s.toml"), Conditions::Realistic)
            .unwrap_err()
            .to_string();
        assert!(e.contains("landing.gust_share"), "{e}");
    }
}
