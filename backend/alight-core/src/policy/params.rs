//! Every threshold, gain, clamp, timeout and zoom band of the policy (SPEC §5), with its unit.
//! Defaults are SPEC's; `config/policy.toml` states each one again with a sentence of meaning,
//! and `alight-config` checks their ranges.

use crate::estimate::EstimatorParams;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// A closed interval `[min, max]` that a command is clamped to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub min: f64,
    pub max: f64,
}

impl Limits {
    pub const fn new(min: f64, max: f64) -> Self {
        Limits { min, max }
    }

    /// Clamp `x` into `[min, max]` (NaN becomes 0, then clamped).
    pub fn clamp(&self, x: f64) -> f64 {
        let x = if x.is_nan() { 0.0 } else { x };
        x.clamp(self.min, self.max)
    }
}

/// State timeouts (SPEC §5 rule 2) and dwell times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timeouts {
    /// Static Search -> Search Down.
    pub static_search: Duration,
    /// Search Down -> Search Up.
    pub search_down: Duration,
    /// Search Up -> Search Down.
    pub search_up: Duration,
    /// Zoom Out 1 -> Static Search.
    pub zoom_out_1: Duration,
    /// Zoom Out 2 -> Ascent.
    pub zoom_out_2: Duration,
    /// Ascent -> Static Search.
    pub ascent: Duration,
    /// Minimum time in Aim Camera before Aim Drone.
    pub aim_camera_min_dwell: Duration,
    /// A detection is "present" when the pad was seen within this window of the newest frame
    /// the detector examined (see [`super::guards::present_detection`]).
    pub detection_present: Duration,
    /// ...and at most this old: a stream or detector that stopped delivering loses the pad.
    /// At least `detection_present`.
    pub detection_max_age: Duration,
}

/// Angle thresholds of the guards, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// `Theta_c`: camera aimed when `|phi_u|` and `|theta_v|` are below it.
    pub aim_camera_deg: f64,
    /// `Theta_d`: drone aimed when `|phi|` is below it (and the camera is aimed in pan).
    pub aim_drone_deg: f64,
    /// `Theta_a`: above the pad when `theta` is below it.
    pub above_pad_deg: f64,
    /// `Theta_y`: yaw aligned when `|psi|` is below it.
    pub yaw_deg: f64,
    /// `Theta_h`: horizontally aligned when the pad is within it of nadir (gimbal down).
    pub horizontal_deg: f64,
    /// Descent sinks at its full rate while the pad is within `Theta_h` of where it is held,
    /// slower farther out, and not at all beyond this cone, correcting all the while; it is
    /// entered within `Theta_h`, commits only within it, and is left only when the pad's corner
    /// nears the frame's edge or the gimbal leaves nadir. More than `Theta_h` (8).
    pub descent_cone_deg: f64,
    /// The gimbal counts as "down" when its axis is within this of nadir and its yaw within this
    /// of centre.
    pub gimbal_down_deg: f64,
    /// A pad that mirrors the drone's heat: Horizontal Alignment and Descent hold it this many
    /// of its own sides from nadir on IR, on the frame axis nearest to it, clear of the
    /// drone's mirrored heat ([`super::guards::Standoff`]); 0 holds it at nadir (SPEC §5). Pad
    /// sides (0.8).
    pub reflecting_standoff_sides: f64,
    /// A moving pad: Descent commits only while the aircraft's velocity is within this of the
    /// pad's, m/s.
    pub matched_mps: f64,
}

/// Gains of the control-signal table (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Aim Camera: relative gimbal move per degree of offset (1.2).
    pub aim_camera: f64,
    /// Tracking gimbal rate per degree of offset, deg/s per deg (5).
    pub track_dps_per_deg: f64,
    /// Aim Drone: yaw rate per degree of `phi`, deg/s per deg (1).
    pub aim_drone_yaw_dps_per_deg: f64,
    /// Approach forward speed at `sin(theta) = 1`, m/s (2.82 = 2 / sin 45 deg).
    pub approach_forward_mps: f64,
    /// Approach right speed at `sin(phi) = 1`, m/s (1.41).
    pub approach_right_mps: f64,
    /// Yaw Alignment: yaw rate per degree of `psi`, deg/s per deg (1).
    pub yaw_alignment_dps_per_deg: f64,
    /// Horizontal Alignment: speed per degree of offset, m/s per deg (0.10).
    pub horizontal_mps_per_deg: f64,
    /// Descent and Commit: horizontal speed per degree of offset, m/s per deg (SPEC: 0.05; 0.10
    /// since the pad estimator, see `config/policy.toml`).
    pub descent_horizontal_mps_per_deg: f64,
    /// Commit, after the pad left the view: horizontal speed per metre of the pad estimator's
    /// ground position, m/s per m (1.0; not in SPEC).
    pub commit_ground_mps_per_m: f64,
    /// Approach, Yaw Alignment, Horizontal Alignment and Descent, once the pad estimator knows
    /// the height: the least horizontal speed per metre of the pad's ground distance from where
    /// it is held, m/s per m (0.5; not in SPEC). SPEC's per-degree gains weaken with height (a
    /// degree is `h` times 0.017 m), so that 60 m up gusts carry the aircraft off the pad and
    /// the approach crawls; below the height where the two agree (11 m with 0.10 m/s per deg)
    /// the per-degree gains steer as in SPEC.
    pub ground_mps_per_m: f64,
    /// The same states and Commit, once the pad estimator knows the height: the most horizontal
    /// speed per metre of the pad's ground distance, m/s per m (1.0; not in SPEC). Low down a
    /// degree is a few centimetres, and SPEC's per-degree gain becomes a metric gain the live
    /// view's latency and the flight controller's velocity lag make ring (2.9 per second 2 m
    /// up with 0.10 m/s per deg: a limit cycle over a moving pad that never let it commit).
    pub max_ground_mps_per_m: f64,
    /// Descent: sink rate, m/s (0.5).
    pub descent_mps: f64,
    /// Commit: sink rate, m/s (0.5).
    pub commit_descent_mps: f64,
    /// Ascent: climb rate, m/s (0.5).
    pub ascent_mps: f64,
    /// Search: yaw rate, deg/s clockwise (5).
    pub search_yaw_dps: f64,
    /// Search: gimbal tilt rate, deg/s (10).
    pub search_tilt_dps: f64,
}

/// Clamps applied to every command (SPEC §5: these work, unlike the flight-tested code's). The
/// horizontal ones are the flight-tested code's effective +-2 m/s, not SPEC's forward [-0.5, 2]
/// and right [-1, 1]: with the gimbal down every horizontal direction is alike, and gusts pushed
/// the aircraft off the pad faster than 0.5 m/s (see `config/policy.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clamps {
    pub forward_mps: Limits,
    pub right_mps: Limits,
    pub up_mps: Limits,
    pub yaw_rate_dps: Limits,
    /// The most a commanded speed (forward, right, up) changes per second while alight flies,
    /// m/s². Stops (hover on abort, stale inputs, leaving autonomy) are immediate.
    pub accel_mps2: f64,
    /// The most horizontal speed over the ground, m/s: the other horizontal clamps bound the
    /// velocity relative to a moving pad, this one the sum with the pad's velocity.
    pub horizontal_mps: f64,
}

/// Search sweep range of the gimbal axis, `theta_g` degrees from nadir (DJI pitch [-90, 0]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SearchSweep {
    pub min_theta_g_deg: f64,
    pub max_theta_g_deg: f64,
}

/// Zoom band and stream switching (SPEC §5 zoom policies).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZoomBand {
    /// `S_lo`: zoom in when the pad's area fraction is below this.
    pub area_low: f64,
    /// `S_hi`: zoom out when the pad's area fraction is above this.
    pub area_high: f64,
    /// Margin of the wide <-> zoom switch points, (0, 1): after a switch the pad's predicted area
    /// fraction sits this far inside the band's far edge (0.5 = half way), so the stream does not
    /// flip back.
    pub switch_margin: f64,
    /// Zoom in (or switch wide -> zoom) only while the pad sits within this fraction of the
    /// way from the image centre to the frame's edge at the narrower field; zooming in moves
    /// the pad toward the edge in proportion to the zoom factor.
    pub zoom_in_within: f64,
    /// Zoom out (or, at the lowest factor, switch zoom -> wide) when the pad sits farther than
    /// this fraction toward the edge, whatever its area: a pad leaving the frame is lost. More
    /// than `zoom_in_within`, which sets the hysteresis.
    pub zoom_out_beyond: f64,
}

/// Commit condition (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommitCondition {
    /// `Z_min`: commit only below this zoom factor (wide and IR count as 1).
    pub zoom_below: f64,
    /// `S_max`: commit when the pad's area fraction exceeds this fraction of the WIDE frame;
    /// on the IR and zoom sensors the same pad size at the same range, derived from the fields
    /// of view ([`super::CommitPoints`], a departure from SPEC §5's one fraction of any frame).
    pub area_above: f64,
}

/// All policy parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PolicyParams {
    pub timeouts: Timeouts,
    pub thresholds: Thresholds,
    pub gains: Gains,
    pub clamps: Clamps,
    pub search: SearchSweep,
    pub zoom: ZoomBand,
    pub commit: CommitCondition,
    /// The pad estimator's noise model and gate. The policy does not read it: the loop runs
    /// the estimator and hands the policy its estimate.
    pub estimator: EstimatorParams,
}

impl Default for PolicyParams {
    fn default() -> Self {
        let s = Duration::from_secs_f64;
        PolicyParams {
            timeouts: Timeouts {
                static_search: s(2.0),
                search_down: s(10.0),
                search_up: s(9.5),
                zoom_out_1: s(5.0),
                zoom_out_2: s(5.0),
                ascent: s(5.0),
                aim_camera_min_dwell: s(2.0),
                detection_present: s(1.0),
                detection_max_age: s(2.0),
            },
            thresholds: Thresholds {
                aim_camera_deg: 3.0,
                aim_drone_deg: 3.0,
                above_pad_deg: 3.0,
                yaw_deg: 1.0,
                horizontal_deg: 2.0,
                descent_cone_deg: 8.0,
                gimbal_down_deg: 1.0,
                reflecting_standoff_sides: 0.8,
                matched_mps: 0.3,
            },
            gains: Gains {
                aim_camera: 1.2,
                track_dps_per_deg: 5.0,
                aim_drone_yaw_dps_per_deg: 1.0,
                approach_forward_mps: 2.82,
                approach_right_mps: 1.41,
                yaw_alignment_dps_per_deg: 1.0,
                horizontal_mps_per_deg: 0.10,
                descent_horizontal_mps_per_deg: 0.10,
                commit_ground_mps_per_m: 1.0,
                ground_mps_per_m: 0.5,
                max_ground_mps_per_m: 1.0,
                descent_mps: 0.5,
                commit_descent_mps: 0.5,
                ascent_mps: 0.5,
                search_yaw_dps: 5.0,
                search_tilt_dps: 10.0,
            },
            clamps: Clamps {
                forward_mps: Limits::new(-2.0, 2.0),
                right_mps: Limits::new(-2.0, 2.0),
                up_mps: Limits::new(-0.5, 1.0),
                yaw_rate_dps: Limits::new(-10.0, 10.0),
                accel_mps2: 1.0,
                horizontal_mps: 10.0,
            },
            search: SearchSweep {
                min_theta_g_deg: 0.0,
                max_theta_g_deg: 90.0,
            },
            zoom: ZoomBand {
                area_low: 0.002,
                area_high: 0.0325,
                switch_margin: 0.5,
                zoom_in_within: 0.5,
                zoom_out_beyond: 0.8,
            },
            commit: CommitCondition {
                zoom_below: 2.0,
                area_above: 0.0325,
            },
            estimator: EstimatorParams::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_clamp_both_ways_and_nan_to_zero() {
        let l = Limits::new(-0.5, 1.0);
        assert_eq!(l.clamp(5.0), 1.0);
        assert_eq!(l.clamp(-5.0), -0.5);
        assert_eq!(l.clamp(0.3), 0.3);
        assert_eq!(l.clamp(f64::NAN), 0.0);
    }
}
