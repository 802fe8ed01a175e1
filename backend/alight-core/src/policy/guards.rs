//! The transition guards (SPEC §5 predicates). Each is a small named function reading its
//! named threshold(s) from [`Thresholds`] or [`CommitCondition`]; every comparison is strict, so
//! a NaN input never satisfies a guard (a bad measurement never moves the policy forward).

use crate::camera::Sensor;
use crate::geometry::GimbalAngles;
use crate::observation::{Observation, PadDetection};
use crate::policy::params::{CommitCondition, Thresholds};
use std::time::Duration;

/// The latest detection of the selected pad if it is "present": captured within `window` of
/// `now` (SPEC §5: seen within the last 1.0 s). A detection stamped after `now` (clock skew
/// between the detector and the loop) counts as fresh.
pub fn present_detection(
    obs: &Observation,
    now: Duration,
    window: Duration,
) -> Option<&PadDetection> {
    obs.detection
        .as_ref()
        .filter(|d| now.saturating_sub(d.captured_at) <= window)
}

/// Pad present: [`present_detection`] as a predicate.
pub fn pad_present(obs: &Observation, now: Duration, window: Duration) -> bool {
    present_detection(obs, now, window).is_some()
}

/// Aimed: the pad is within `Theta_c` of the image centre on both axes.
pub fn aimed(d: &PadDetection, th: &Thresholds) -> bool {
    d.offset.phi_u_deg.abs() < th.aim_camera_deg && d.offset.theta_v_deg.abs() < th.aim_camera_deg
}

/// Drone aimed: the camera is aimed in pan (`Theta_c`) and the pad's bearing is within
/// `Theta_d` of the drone's heading.
pub fn drone_aimed(d: &PadDetection, th: &Thresholds) -> bool {
    d.offset.phi_u_deg.abs() < th.aim_camera_deg && d.phi_deg.abs() < th.aim_drone_deg
}

/// Above the pad: the pad is within `Theta_a` of nadir. Pan is not compared: it is meaningless
/// near nadir (the flight-tested code compared a signed pan, a defect).
pub fn above_pad(d: &PadDetection, th: &Thresholds) -> bool {
    d.theta_deg < th.above_pad_deg
}

/// Yaw aligned: the pad's heading is within `Theta_y` of the drone's.
pub fn yaw_aligned(d: &PadDetection, th: &Thresholds) -> bool {
    d.psi_deg.abs() < th.yaw_deg
}

/// Gimbal down: the camera axis within `gimbal_down_deg` of nadir and its yaw within the same
/// of centre (`theta_g` may be negative: the H20T pitches past nadir).
pub fn gimbal_down(g: &GimbalAngles, th: &Thresholds) -> bool {
    g.theta_g_deg.abs() < th.gimbal_down_deg && g.phi_g_deg.abs() < th.gimbal_down_deg
}

/// Horizontally aligned: the pad within `Theta_h` of nadir with the gimbal down.
pub fn horizontally_aligned(d: &PadDetection, g: &GimbalAngles, th: &Thresholds) -> bool {
    d.theta_deg < th.horizontal_deg && gimbal_down(g, th)
}

/// The zoom factor the commit condition reads: the zoom sensor's factor at capture; wide and IR
/// count as 1 (SPEC §5).
pub fn policy_zoom(d: &PadDetection) -> f64 {
    match d.sensor {
        Sensor::Zoom => d.zoom,
        Sensor::Wide | Sensor::Ir => 1.0,
    }
}

/// Commit: zoomed out below `Z_min` and the pad larger than `S_max` of the frame.
pub fn commit_condition(d: &PadDetection, c: &CommitCondition) -> bool {
    policy_zoom(d) < c.zoom_below && d.area_fraction > c.area_above
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::OffsetAngles;
    use crate::policy::PolicyParams;

    fn det(phi_u: f64, theta_v: f64, phi: f64, theta: f64, psi: f64) -> PadDetection {
        PadDetection {
            captured_at: Duration::from_secs(10),
            sensor: Sensor::Zoom,
            zoom: 4.0,
            center_px: [960.0, 540.0],
            corners_px: [[0.0; 2]; 4],
            area_fraction: 0.01,
            psi_deg: psi,
            offset: OffsetAngles {
                phi_u_deg: phi_u,
                theta_v_deg: theta_v,
            },
            phi_deg: phi,
            theta_deg: theta,
        }
    }

    #[test]
    fn each_guard_flips_at_its_own_threshold() {
        let th = PolicyParams::default().thresholds;
        // (description, guard result, expected)
        let cases: [(&str, bool, bool); 16] = [
            (
                "aimed inside",
                aimed(&det(2.9, -2.9, 0.0, 50.0, 0.0), &th),
                true,
            ),
            (
                "aimed pan out",
                aimed(&det(3.0, 0.0, 0.0, 50.0, 0.0), &th),
                false,
            ),
            (
                "aimed tilt out",
                aimed(&det(0.0, -3.1, 0.0, 50.0, 0.0), &th),
                false,
            ),
            (
                "drone aimed",
                drone_aimed(&det(2.0, 9.0, -2.9, 50.0, 0.0), &th),
                true,
            ),
            (
                "drone aimed phi out",
                drone_aimed(&det(0.0, 0.0, 3.0, 50.0, 0.0), &th),
                false,
            ),
            (
                "drone aimed pan out",
                drone_aimed(&det(-3.2, 0.0, 0.0, 50.0, 0.0), &th),
                false,
            ),
            (
                "above",
                above_pad(&det(0.0, 0.0, 170.0, 2.9, 0.0), &th),
                true,
            ),
            (
                "not above",
                above_pad(&det(0.0, 0.0, 0.0, 3.0, 0.0), &th),
                false,
            ),
            (
                "yaw aligned",
                yaw_aligned(&det(0.0, 0.0, 0.0, 1.0, -0.9), &th),
                true,
            ),
            (
                "yaw not aligned",
                yaw_aligned(&det(0.0, 0.0, 0.0, 1.0, 1.0), &th),
                false,
            ),
            (
                "horizontal",
                horizontally_aligned(&det(0.0, 0.0, 0.0, 1.9, 0.0), &GimbalAngles::DOWN, &th),
                true,
            ),
            (
                "horizontal theta out",
                horizontally_aligned(&det(0.0, 0.0, 0.0, 2.0, 0.0), &GimbalAngles::DOWN, &th),
                false,
            ),
            (
                "horizontal gimbal tilted",
                horizontally_aligned(
                    &det(0.0, 0.0, 0.0, 0.5, 0.0),
                    &GimbalAngles {
                        phi_g_deg: 0.0,
                        theta_g_deg: 1.5,
                    },
                    &th,
                ),
                false,
            ),
            (
                "horizontal gimbal panned",
                horizontally_aligned(
                    &det(0.0, 0.0, 0.0, 0.5, 0.0),
                    &GimbalAngles {
                        phi_g_deg: -1.5,
                        theta_g_deg: 0.0,
                    },
                    &th,
                ),
                false,
            ),
            (
                "NaN never aims",
                aimed(&det(f64::NAN, 0.0, 0.0, 50.0, 0.0), &th),
                false,
            ),
            (
                "NaN never above",
                above_pad(&det(0.0, 0.0, 0.0, f64::NAN, 0.0), &th),
                false,
            ),
        ];
        for (name, got, want) in cases {
            assert_eq!(got, want, "{name}");
        }
    }

    #[test]
    fn commit_counts_wide_and_ir_as_zoom_one() {
        let c = PolicyParams::default().commit;
        let mut d = det(0.0, 0.0, 0.0, 0.5, 0.0);
        d.area_fraction = 0.04;
        d.zoom = 2.0; // zoom sensor at Z = 2 is not below Z_min = 2
        assert!(!commit_condition(&d, &c));
        d.zoom = 1.9;
        assert!(commit_condition(&d, &c));
        for sensor in [Sensor::Wide, Sensor::Ir] {
            d.sensor = sensor;
            d.zoom = 7.0; // ignored: fixed lenses count as 1
            assert!(commit_condition(&d, &c), "{sensor}");
            d.area_fraction = 0.03;
            assert!(!commit_condition(&d, &c), "{sensor} small");
            d.area_fraction = 0.04;
        }
    }

    #[test]
    fn presence_window_is_inclusive_and_tolerates_future_stamps() {
        let w = Duration::from_secs(1);
        let mut obs = Observation {
            detection: Some(det(0.0, 0.0, 0.0, 10.0, 0.0)),
            ..Observation::default()
        };
        assert!(pad_present(&obs, Duration::from_secs(11), w));
        assert!(!pad_present(&obs, Duration::from_millis(11_001), w));
        assert!(pad_present(&obs, Duration::from_secs(9), w));
        obs.detection = None;
        assert!(!pad_present(&obs, Duration::from_secs(10), w));
    }
}
