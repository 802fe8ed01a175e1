//! `config/policy.toml` -> [`PolicyParams`]: every threshold, gain, clamp, timeout, search
//! sweep, zoom band and the commit condition of SPEC §5, and the pad estimator's noise model. Timeouts are written in seconds,
//! angles in degrees; the validated form uses `Duration`.

use crate::check::Checker;
use crate::error::ConfigError;
use crate::gimbal::GimbalLimits;
use alight_core::estimate::EstimatorParams;
use alight_core::policy::params::{
    Clamps, CommitCondition, Gains, Limits, SearchSweep, Thresholds, Timeouts, ZoomBand,
};
use alight_core::PolicyParams;
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPolicy {
    pub timeouts: RawTimeouts,
    pub thresholds: RawThresholds,
    pub gains: RawGains,
    pub clamps: RawClamps,
    pub search: RawSearchSweep,
    pub zoom: RawZoomBand,
    pub commit: RawCommitCondition,
    pub estimator: RawEstimator,
}

/// Timeouts in seconds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTimeouts {
    pub static_search_s: f64,
    pub search_down_s: f64,
    pub search_up_s: f64,
    pub zoom_out_1_s: f64,
    pub zoom_out_2_s: f64,
    pub ascent_s: f64,
    pub aim_camera_min_dwell_s: f64,
    pub detection_present_s: f64,
    pub detection_max_age_s: f64,
}

/// Mirrors [`Thresholds`] field for field; see there for meaning.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawThresholds {
    pub aim_camera_deg: f64,
    pub aim_drone_deg: f64,
    pub above_pad_deg: f64,
    pub yaw_deg: f64,
    pub horizontal_deg: f64,
    pub descent_cone_deg: f64,
    pub reflecting_standoff_sides: f64,
    pub matched_mps: f64,
    pub gimbal_down_deg: f64,
}

/// Mirrors [`Gains`] field for field.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGains {
    pub aim_camera: f64,
    pub track_dps_per_deg: f64,
    pub aim_drone_yaw_dps_per_deg: f64,
    pub approach_forward_mps: f64,
    pub approach_right_mps: f64,
    pub yaw_alignment_dps_per_deg: f64,
    pub horizontal_mps_per_deg: f64,
    pub descent_horizontal_mps_per_deg: f64,
    pub commit_ground_mps_per_m: f64,
    pub ground_mps_per_m: f64,
    pub max_ground_mps_per_m: f64,
    pub descent_mps: f64,
    pub commit_descent_mps: f64,
    pub ascent_mps: f64,
    pub search_yaw_dps: f64,
    pub search_tilt_dps: f64,
}

/// Mirrors [`SearchSweep`].
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSearchSweep {
    pub min_theta_g_deg: f64,
    pub max_theta_g_deg: f64,
}

/// Mirrors [`ZoomBand`].
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawZoomBand {
    pub area_low: f64,
    pub area_high: f64,
    pub switch_margin: f64,
    pub zoom_in_within: f64,
    pub zoom_out_beyond: f64,
}

/// Mirrors [`CommitCondition`].
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCommitCondition {
    pub zoom_below: f64,
    pub area_above: f64,
}

/// Mirrors [`EstimatorParams`], the reset time in seconds.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEstimator {
    pub center_sigma_px: f64,
    pub direction_floor_deg: f64,
    pub drift_deg_per_sqrt_s: f64,
    pub velocity_sigma_mps: f64,
    pub inverse_height_sigma_per_m: f64,
    pub gate_sigma: f64,
    pub reset_after_s: f64,
    pub pad_speed_sigma_mps: f64,
    pub pad_accel_sigma_mps2: f64,
}

/// A `{ min = .., max = .. }` table.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLimits {
    pub min: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawClamps {
    pub forward_mps: RawLimits,
    pub right_mps: RawLimits,
    pub up_mps: RawLimits,
    pub yaw_rate_dps: RawLimits,
    pub accel_mps2: f64,
    pub horizontal_mps: f64,
}

/// Longest timeout accepted, seconds: anything longer is a unit mistake (ms written as s).
const MAX_TIMEOUT_S: f64 = 600.0;

impl RawPolicy {
    /// Checks every range; `gimbal` bounds the search sweep.
    pub fn validate(self, file: &Path, gimbal: &GimbalLimits) -> Result<PolicyParams, ConfigError> {
        let c = Checker::new(file);
        let t = &self.timeouts;
        let timeout = |key: &str, s: f64| -> Result<Duration, ConfigError> {
            c.in_range_open_closed(key, s, 0.0, MAX_TIMEOUT_S)?;
            Ok(Duration::from_secs_f64(s))
        };
        let timeouts = Timeouts {
            static_search: timeout("timeouts.static_search_s", t.static_search_s)?,
            search_down: timeout("timeouts.search_down_s", t.search_down_s)?,
            search_up: timeout("timeouts.search_up_s", t.search_up_s)?,
            zoom_out_1: timeout("timeouts.zoom_out_1_s", t.zoom_out_1_s)?,
            zoom_out_2: timeout("timeouts.zoom_out_2_s", t.zoom_out_2_s)?,
            ascent: timeout("timeouts.ascent_s", t.ascent_s)?,
            aim_camera_min_dwell: {
                let key = "timeouts.aim_camera_min_dwell_s";
                c.in_range_closed(key, t.aim_camera_min_dwell_s, 0.0, MAX_TIMEOUT_S)?;
                Duration::from_secs_f64(t.aim_camera_min_dwell_s)
            },
            detection_present: timeout("timeouts.detection_present_s", t.detection_present_s)?,
            detection_max_age: {
                let key = "timeouts.detection_max_age_s";
                c.in_range_closed(
                    key,
                    t.detection_max_age_s,
                    t.detection_present_s,
                    MAX_TIMEOUT_S,
                )?;
                Duration::from_secs_f64(t.detection_max_age_s)
            },
        };

        let t = self.thresholds;
        let th = Thresholds {
            aim_camera_deg: t.aim_camera_deg,
            aim_drone_deg: t.aim_drone_deg,
            above_pad_deg: t.above_pad_deg,
            yaw_deg: t.yaw_deg,
            horizontal_deg: t.horizontal_deg,
            descent_cone_deg: t.descent_cone_deg,
            gimbal_down_deg: t.gimbal_down_deg,
            reflecting_standoff_sides: t.reflecting_standoff_sides,
            matched_mps: t.matched_mps,
        };
        for (key, v) in [
            ("thresholds.aim_camera_deg", th.aim_camera_deg),
            ("thresholds.aim_drone_deg", th.aim_drone_deg),
            ("thresholds.above_pad_deg", th.above_pad_deg),
            ("thresholds.yaw_deg", th.yaw_deg),
            ("thresholds.horizontal_deg", th.horizontal_deg),
            ("thresholds.gimbal_down_deg", th.gimbal_down_deg),
        ] {
            c.in_range_open_open(key, v, 0.0, 90.0)?;
        }
        c.in_range_open_open(
            "thresholds.descent_cone_deg",
            th.descent_cone_deg,
            th.horizontal_deg,
            90.0,
        )?;
        c.in_range_closed(
            "thresholds.reflecting_standoff_sides",
            th.reflecting_standoff_sides,
            0.0,
            2.0,
        )?;
        c.in_range_open_closed("thresholds.matched_mps", th.matched_mps, 0.0, 5.0)?;

        let r = self.gains;
        let g = Gains {
            aim_camera: r.aim_camera,
            track_dps_per_deg: r.track_dps_per_deg,
            aim_drone_yaw_dps_per_deg: r.aim_drone_yaw_dps_per_deg,
            approach_forward_mps: r.approach_forward_mps,
            approach_right_mps: r.approach_right_mps,
            yaw_alignment_dps_per_deg: r.yaw_alignment_dps_per_deg,
            horizontal_mps_per_deg: r.horizontal_mps_per_deg,
            descent_horizontal_mps_per_deg: r.descent_horizontal_mps_per_deg,
            commit_ground_mps_per_m: r.commit_ground_mps_per_m,
            ground_mps_per_m: r.ground_mps_per_m,
            max_ground_mps_per_m: r.max_ground_mps_per_m,
            descent_mps: r.descent_mps,
            commit_descent_mps: r.commit_descent_mps,
            ascent_mps: r.ascent_mps,
            search_yaw_dps: r.search_yaw_dps,
            search_tilt_dps: r.search_tilt_dps,
        };
        for (key, v) in [
            ("gains.aim_camera", g.aim_camera),
            ("gains.track_dps_per_deg", g.track_dps_per_deg),
            (
                "gains.aim_drone_yaw_dps_per_deg",
                g.aim_drone_yaw_dps_per_deg,
            ),
            ("gains.approach_forward_mps", g.approach_forward_mps),
            ("gains.approach_right_mps", g.approach_right_mps),
            (
                "gains.yaw_alignment_dps_per_deg",
                g.yaw_alignment_dps_per_deg,
            ),
            ("gains.horizontal_mps_per_deg", g.horizontal_mps_per_deg),
            (
                "gains.descent_horizontal_mps_per_deg",
                g.descent_horizontal_mps_per_deg,
            ),
            ("gains.commit_ground_mps_per_m", g.commit_ground_mps_per_m),
            ("gains.ground_mps_per_m", g.ground_mps_per_m),
            ("gains.descent_mps", g.descent_mps),
            ("gains.commit_descent_mps", g.commit_descent_mps),
            ("gains.ascent_mps", g.ascent_mps),
            ("gains.search_yaw_dps", g.search_yaw_dps),
            ("gains.search_tilt_dps", g.search_tilt_dps),
        ] {
            c.positive(key, v)?;
        }
        // A gain of 2 or more on a relative aim overshoots and oscillates.
        c.in_range_open_open("gains.aim_camera", g.aim_camera, 0.0, 2.0)?;
        c.at_most(
            "gains.commit_ground_mps_per_m",
            g.commit_ground_mps_per_m,
            2.0,
        )?;
        c.at_most("gains.ground_mps_per_m", g.ground_mps_per_m, 2.0)?;
        c.in_range_closed(
            "gains.max_ground_mps_per_m",
            g.max_ground_mps_per_m,
            g.ground_mps_per_m,
            2.0,
        )?;
        c.at_most(
            "gains.search_tilt_dps",
            g.search_tilt_dps,
            gimbal.max_rate_dps,
        )?;

        let limits = |key: &str, l: RawLimits| -> Result<Limits, ConfigError> {
            c.finite(&format!("{key}.min"), l.min)?;
            c.finite(&format!("{key}.max"), l.max)?;
            c.ordered(key, "min", l.min, "max", l.max)?;
            // Zero must be reachable: every path ends in hover.
            if l.min > 0.0 || l.max < 0.0 {
                return Err(c.out_of_range(
                    key,
                    format!("must contain 0 (hover), got [{}, {}]", l.min, l.max),
                ));
            }
            Ok(Limits::new(l.min, l.max))
        };
        let clamps = Clamps {
            forward_mps: limits("clamps.forward_mps", self.clamps.forward_mps)?,
            right_mps: limits("clamps.right_mps", self.clamps.right_mps)?,
            up_mps: limits("clamps.up_mps", self.clamps.up_mps)?,
            yaw_rate_dps: limits("clamps.yaw_rate_dps", self.clamps.yaw_rate_dps)?,
            accel_mps2: {
                c.in_range_open_closed("clamps.accel_mps2", self.clamps.accel_mps2, 0.0, 20.0)?;
                self.clamps.accel_mps2
            },
            horizontal_mps: {
                c.in_range_open_closed(
                    "clamps.horizontal_mps",
                    self.clamps.horizontal_mps,
                    0.0,
                    30.0,
                )?;
                self.clamps.horizontal_mps
            },
        };

        let s = SearchSweep {
            min_theta_g_deg: self.search.min_theta_g_deg,
            max_theta_g_deg: self.search.max_theta_g_deg,
        };
        let (lo, hi) = gimbal.theta_g_range_deg();
        c.in_range_closed("search.min_theta_g_deg", s.min_theta_g_deg, lo, hi)?;
        c.in_range_closed("search.max_theta_g_deg", s.max_theta_g_deg, lo, hi)?;
        c.ordered(
            "search",
            "min_theta_g_deg",
            s.min_theta_g_deg,
            "max_theta_g_deg",
            s.max_theta_g_deg,
        )?;

        let z = ZoomBand {
            area_low: self.zoom.area_low,
            area_high: self.zoom.area_high,
            switch_margin: self.zoom.switch_margin,
            zoom_in_within: self.zoom.zoom_in_within,
            zoom_out_beyond: self.zoom.zoom_out_beyond,
        };
        c.in_range_open_open("zoom.area_low", z.area_low, 0.0, 1.0)?;
        c.in_range_open_open("zoom.area_high", z.area_high, 0.0, 1.0)?;
        c.ordered("zoom", "area_low", z.area_low, "area_high", z.area_high)?;
        c.in_range_open_open("zoom.switch_margin", z.switch_margin, 0.0, 1.0)?;
        c.in_range_open_closed("zoom.zoom_in_within", z.zoom_in_within, 0.0, 1.0)?;
        c.in_range_open_closed("zoom.zoom_out_beyond", z.zoom_out_beyond, 0.0, 1.0)?;
        c.ordered(
            "zoom",
            "zoom_in_within",
            z.zoom_in_within,
            "zoom_out_beyond",
            z.zoom_out_beyond,
        )?;

        let k = CommitCondition {
            zoom_below: self.commit.zoom_below,
            area_above: self.commit.area_above,
        };
        // Wide and IR count as Z = 1: a limit of 1 or less could never be met.
        c.greater_than("commit.zoom_below", k.zoom_below, 1.0)?;
        c.in_range_open_open("commit.area_above", k.area_above, 0.0, 1.0)?;

        let e = self.estimator;
        for (key, v) in [
            ("estimator.center_sigma_px", e.center_sigma_px),
            ("estimator.direction_floor_deg", e.direction_floor_deg),
            ("estimator.drift_deg_per_sqrt_s", e.drift_deg_per_sqrt_s),
            ("estimator.velocity_sigma_mps", e.velocity_sigma_mps),
            (
                "estimator.inverse_height_sigma_per_m",
                e.inverse_height_sigma_per_m,
            ),
        ] {
            c.positive(key, v)?;
        }
        // Below 3 sigmas the gate rejects good detections every few seconds.
        c.in_range_closed("estimator.gate_sigma", e.gate_sigma, 3.0, 100.0)?;
        c.in_range_closed(
            "estimator.pad_speed_sigma_mps",
            e.pad_speed_sigma_mps,
            0.0,
            30.0,
        )?;
        c.in_range_closed(
            "estimator.pad_accel_sigma_mps2",
            e.pad_accel_sigma_mps2,
            0.0,
            10.0,
        )?;
        let estimator = EstimatorParams {
            center_sigma_px: e.center_sigma_px,
            direction_floor_deg: e.direction_floor_deg,
            drift_deg_per_sqrt_s: e.drift_deg_per_sqrt_s,
            velocity_sigma_mps: e.velocity_sigma_mps,
            inverse_height_sigma_per_m: e.inverse_height_sigma_per_m,
            gate_sigma: e.gate_sigma,
            reset_after: timeout("estimator.reset_after_s", e.reset_after_s)?,
            pad_speed_sigma_mps: e.pad_speed_sigma_mps,
            pad_accel_sigma_mps2: e.pad_accel_sigma_mps2,
        };

        Ok(PolicyParams {
            timeouts,
            thresholds: th,
            gains: g,
            clamps,
            search: s,
            zoom: z,
            commit: k,
            estimator,
        })
    }
}
