//! The transition guards (SPEC §5 predicates). Each is a small named function reading its
//! named threshold(s) from [`Thresholds`] or [`CommitPoints`] (derived from
//! [`CommitCondition`] and the camera); every comparison is strict, so
//! a NaN input never satisfies a guard (a bad measurement never moves the policy forward).

use crate::camera::{CameraRig, Sensor};
use crate::geometry::{GimbalAngles, OffsetAngles};
use crate::observation::{Observation, PadDetection};
use crate::policy::params::{CommitCondition, Thresholds, Timeouts};
use std::time::Duration;

/// The latest detection of the selected pad if it is "present" (SPEC §5: seen within the last
/// 1.0 s), read on the frames the detector examined: the newest frame it examined was captured
/// within `detection_present` of the detection (no examined frame known: `now` stands for it),
/// and the detection itself is at most `detection_max_age` old.
///
/// # Why on the examined frames, not on the clock
/// A pad is lost when the detector had the chance to see it and did not. Read against the
/// clock, SPEC's 1 s window counts the pipeline's own delay as loss: on the Pi 4 a whole-frame
/// search takes about 0.57 s, and a live-view frame arrives about 0.25 s after its capture, so
/// a detection is 0.8 s old when it is taken and 1.4 s old before the next one lands; the pad
/// then flickers lost while every frame shows it. The maximum age still ends a detection the
/// detector or the stream stopped delivering frames after. A detection stamped after `now`
/// (clock skew between the detector and the loop) counts as fresh.
pub fn present_detection<'a>(
    obs: &'a Observation,
    now: Duration,
    timeouts: &Timeouts,
) -> Option<&'a PadDetection> {
    obs.detection.as_ref().filter(|d| {
        let examined = obs.examined_until.unwrap_or(now);
        examined.saturating_sub(d.captured_at) <= timeouts.detection_present
            && now.saturating_sub(d.captured_at) <= timeouts.detection_max_age
    })
}

/// Pad present: [`present_detection`] as a predicate.
pub fn pad_present(obs: &Observation, now: Duration, timeouts: &Timeouts) -> bool {
    present_detection(obs, now, timeouts).is_some()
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

/// Last seen above the pad: the latest detection, however old, was within `Theta_a` of nadir
/// (where a pad that mirrors the drone's heat disappears under the drone's reflection).
pub fn last_seen_above_pad(obs: &Observation, th: &Thresholds) -> bool {
    obs.detection.as_ref().is_some_and(|d| above_pad(d, th))
}

/// Last seen aligned: the latest detection, however old, was within `Theta_h` of where it is
/// held (nadir, or the [`Standoff`]).
pub fn last_seen_aligned(obs: &Observation, th: &Thresholds, standoff: Option<&Standoff>) -> bool {
    obs.detection
        .as_ref()
        .is_some_and(|d| from_hold_deg(d, standoff) < th.horizontal_deg)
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

/// Horizontally aligned: the pad within `Theta_h` of where it is held (nadir, or the
/// [`Standoff`]) with the gimbal down.
pub fn horizontally_aligned(
    d: &PadDetection,
    g: &GimbalAngles,
    th: &Thresholds,
    standoff: Option<&Standoff>,
) -> bool {
    held_down(d, g, th, standoff, th.horizontal_deg)
}

/// The share of Descent's sink rate to fly with the pad of `d` where it is: all of it within
/// `Theta_h` of where the pad is held, falling linearly to none at the descent cone
/// (`descent_cone_deg`), none beyond (and for a NaN direction). Descent is entered within
/// `Theta_h` ([`horizontally_aligned`]) and corrects all the way; a gust that carries the pad
/// wider slows the sink, and past the cone holds the height while the aircraft flies back,
/// instead of stopping the descent for Horizontal Alignment at every drift (SPEC §5's
/// stop-and-go, which in 9 m/s wind alternated the two states dozens of times).
pub fn sink_share(d: &PadDetection, th: &Thresholds, standoff: Option<&Standoff>) -> f64 {
    let off = from_hold_deg(d, standoff);
    let (full, none) = (th.horizontal_deg, th.descent_cone_deg);
    if !off.is_finite() || off >= none {
        0.0
    } else if off <= full {
        1.0
    } else {
        (none - off) / (none - full)
    }
}

/// The pad within `cone_deg` of where it is held, with the gimbal down.
fn held_down(
    d: &PadDetection,
    g: &GimbalAngles,
    th: &Thresholds,
    standoff: Option<&Standoff>,
    cone_deg: f64,
) -> bool {
    from_hold_deg(d, standoff) < cone_deg && gimbal_down(g, th)
}

/// How far the pad is from where Horizontal Alignment and Descent hold it, degrees: from nadir
/// (`theta`), or, with a [`Standoff`] that applies, from the standoff's point.
fn from_hold_deg(d: &PadDetection, standoff: Option<&Standoff>) -> f64 {
    match standoff.and_then(|s| s.target(d)) {
        Some(t) => {
            let e = off_target(d, t);
            e.phi_u_deg.hypot(e.theta_v_deg)
        }
        None => d.theta_deg,
    }
}

/// `d`'s offset from the camera axis less `target`.
fn off_target(d: &PadDetection, target: OffsetAngles) -> OffsetAngles {
    OffsetAngles {
        phi_u_deg: d.offset.phi_u_deg - target.phi_u_deg,
        theta_v_deg: d.offset.theta_v_deg - target.theta_v_deg,
    }
}

/// The offset Horizontal Alignment and Descent steer to zero: the pad's offset from the camera
/// axis, less the [`Standoff`]'s where one applies.
pub fn held_offset(d: &PadDetection, standoff: Option<&Standoff>) -> OffsetAngles {
    match standoff.and_then(|s| s.target(d)) {
        Some(t) => off_target(d, t),
        None => d.offset,
    }
}

/// Where Horizontal Alignment and Descent hold a pad that mirrors the drone's heat (a
/// departure from SPEC §5, which holds every pad at nadir).
///
/// The mirrored heat is a blob on the pad at the point under the drone, sharpening as the
/// drone descends: held at nadir, the tag vanishes under it about 10 m up (SPEC §4), and the
/// flight controller's blind landing from there drifts with its own unseen velocity error.
/// Held beside nadir by `sides` of its own side, the pad stays clear of the blob; the commit
/// condition then hands over where it would on any pad (`S_max`, about 5 m on the H20T's IR
/// sensor for a 1 m pad), and Commit slides over the pad.
///
/// The pad's side is read from its angular size, `sqrt(S_p A_ir)` on the plane one unit
/// below the level camera (the pad is level and the camera points down, so the pad's image
/// there has its true shape wherever it lies in the frame): no height or marker size enters.
/// The pad is held on the frame axis (right, left, ahead or behind) nearest to where it is
/// seen, and never so far that its far edge passes [`STANDOFF_PAD_WITHIN`] of the way to the
/// frame's edge on that axis (lower than the commit height the standoff shrinks). Held on the
/// nearest axis, a pad the approach left short of the standoff is pushed straight out from
/// nadir, and one that swung round nadir while the aircraft yawed stays on its side: steered
/// to one fixed side instead, the aircraft flew a chord past nadir and lost the pad under its
/// own reflection (the MAVLink table's passive-IR landing 9 m up, 4 m away). Only on the IR
/// sensor: the reflection is the drone's heat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Standoff {
    sides: f64,
    /// `A_ir`: the IR frame's footprint at unit distance
    /// ([`SensorModel::frame_area_at_unit_distance`](crate::SensorModel::frame_area_at_unit_distance)).
    ir_area: f64,
    /// The tangents of the IR frame's half horizontal and half vertical fields of view.
    ir_half_width: f64,
    ir_half_height: f64,
}

/// A pad held beside nadir keeps its far edge within this of the way from the frame's centre to
/// its edge, so that aligned there (within `Theta_h`) it stays inside Descent's frame
/// ([`super::zoom::DESCENT_PAD_WITHIN`]).
pub const STANDOFF_PAD_WITHIN: f64 = 0.8;

impl Standoff {
    /// The standoff of `sides` pad sides on `camera`'s IR sensor; none for 0 (at nadir).
    pub fn derive(camera: &CameraRig, sides: f64) -> Option<Standoff> {
        let (width_deg, height_deg) = camera.ir.fov_deg(1.0);
        let half_tan = |fov_deg: f64| (fov_deg / 2.0).to_radians().tan();
        (sides > 0.0).then(|| Standoff {
            sides,
            ir_area: camera.ir.frame_area_at_unit_distance(1.0),
            ir_half_width: half_tan(width_deg),
            ir_half_height: half_tan(height_deg),
        })
    }

    /// The offset from the camera axis at which `d` is held; none off the IR sensor. On the
    /// frame axis nearest to `d`'s offset (the right one for a pad at nadir or a NaN offset).
    pub fn target(&self, d: &PadDetection) -> Option<OffsetAngles> {
        (d.sensor == Sensor::Ir).then(|| {
            let side = (d.area_fraction.max(0.0) * self.ir_area).sqrt();
            let (u, v) = (d.offset.phi_u_deg, d.offset.theta_v_deg);
            let vertical = v.abs() > u.abs();
            let half = if vertical {
                self.ir_half_height
            } else {
                self.ir_half_width
            };
            let widest = STANDOFF_PAD_WITHIN * half - side / 2.0;
            let deg = (self.sides * side).min(widest).max(0.0).atan().to_degrees();
            let signed = |along: f64| if along < 0.0 { -deg } else { deg };
            if vertical {
                OffsetAngles {
                    phi_u_deg: 0.0,
                    theta_v_deg: signed(v),
                }
            } else {
                OffsetAngles {
                    phi_u_deg: signed(u),
                    theta_v_deg: 0.0,
                }
            }
        })
    }
}

/// The zoom factor the commit condition reads: the zoom sensor's factor at capture; wide and IR
/// count as 1 (SPEC §5).
pub fn policy_zoom(d: &PadDetection) -> f64 {
    match d.sensor {
        Sensor::Zoom => d.zoom,
        Sensor::Wide | Sensor::Ir => 1.0,
    }
}

/// The commit condition's area threshold on every sensor, derived from the camera.
///
/// # A departure from SPEC §5's single `S_max`
/// SPEC §5 (and the flight-tested code) commits when `S_p > S_max` of whatever frame is
/// streaming. `S_p` is a fraction of the frame, so the range at which that fires depends on the
/// sensor's field of view: a pad of area `P` at distance `d` fills `S = P / (d² A)` of a frame
/// whose footprint at unit distance is `A`
/// ([`SensorModel::frame_area_at_unit_distance`](crate::SensorModel::frame_area_at_unit_distance)).
/// On the H20T (`A` = 1.099 wide, 0.259 IR) the flight-tested 0.0325 hands a 1 m pad to the
/// flight controller at about 5.3 m on the wide sensor but at about 10.9 m on IR, and the blind
/// landing from 11 m drifts with the wind (the paper's IR errors, 0.14 and 0.26 m, against
/// 0.16 m on the visual pad from much farther away).
///
/// So `S_max` (`area_above`) is read as a fraction of the WIDE frame, and every other sensor
/// gets the area fraction the same pad fills at the same range: `S_max A_wide / A_sensor(Z)`.
/// The commit range is then the same on every sensor (no per-sensor number is configured), in
/// the same way as the wide <-> zoom switch points ([`super::SwitchPoints`]) are derived. The
/// product `S_p A` is the pad's angular area (its area over its squared distance), which is
/// what the condition really compares; no altitude or marker size enters (SPEC §1). H20T with
/// `S_max` = 0.0325: IR commits above 0.138 of its frame, the zoom sensor at its lowest factor
/// (which `Z_min` = 2 never lets commit) above 0.216.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommitPoints {
    /// `Z_min`: commit only below this zoom factor (wide and IR count as 1).
    pub zoom_below: f64,
    /// Commit on the wide sensor with `S_p` above this (`S_max`, as configured).
    pub wide_area_above: f64,
    /// Commit on the IR sensor with `S_p` above this (`S_max A_wide / A_ir`).
    pub ir_area_above: f64,
    /// Commit on the zoom sensor at its lowest factor with `S_p` above this; at factor `Z` it is
    /// this times `(Z / Zmin)²` (the footprint shrinks with the square of the focal length).
    pub zoom_min_area_above: f64,
    /// The zoom sensor's factor range (a reported factor outside it is clamped, as the camera
    /// model does).
    zoom_range: (f64, f64),
}

impl CommitPoints {
    pub fn derive(camera: &CameraRig, c: &CommitCondition) -> CommitPoints {
        let wide = camera.wide.frame_area_at_unit_distance(1.0);
        let zoom_range = camera.zoom.zoom_range();
        CommitPoints {
            zoom_below: c.zoom_below,
            wide_area_above: c.area_above,
            ir_area_above: c.area_above * wide / camera.ir.frame_area_at_unit_distance(1.0),
            zoom_min_area_above: c.area_above * wide
                / camera.zoom.frame_area_at_unit_distance(zoom_range.0),
            zoom_range,
        }
    }

    /// The `S_p` above which a pad seen on `sensor` at factor `zoom` commits (NaN for a NaN
    /// zoom on the zoom sensor, which never commits).
    pub fn area_above(&self, sensor: Sensor, zoom: f64) -> f64 {
        match sensor {
            Sensor::Wide => self.wide_area_above,
            Sensor::Ir => self.ir_area_above,
            Sensor::Zoom => {
                let (lo, hi) = self.zoom_range;
                let z = zoom.clamp(lo, hi) / lo;
                self.zoom_min_area_above * z * z
            }
        }
    }
}

/// Commit: zoomed out below `Z_min` and the pad larger than `S_max` of the wide frame, carried
/// to the detection's sensor ([`CommitPoints`]).
/// The aircraft flies with the pad: the pad is not known to move, or the aircraft's velocity is
/// within `matched_mps` of the pad's.
pub fn matched(d: &PadDetection, th: &Thresholds) -> bool {
    d.pad_velocity
        .is_none_or(|w| !w.moving || w.relative_speed_mps < th.matched_mps)
}

pub fn commit_condition(d: &PadDetection, c: &CommitPoints) -> bool {
    policy_zoom(d) < c.zoom_below && d.area_fraction > c.area_above(d.sensor, d.zoom)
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
            estimate_sigma_deg: None,
            ground: None,
            pad_velocity: None,
            height_m: None,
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
                horizontally_aligned(
                    &det(0.0, 0.0, 0.0, 1.9, 0.0),
                    &GimbalAngles::DOWN,
                    &th,
                    None,
                ),
                true,
            ),
            (
                "horizontal theta out",
                horizontally_aligned(
                    &det(0.0, 0.0, 0.0, 2.0, 0.0),
                    &GimbalAngles::DOWN,
                    &th,
                    None,
                ),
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
                    None,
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
                    None,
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

    fn h20t_commit() -> CommitPoints {
        CommitPoints::derive(&CameraRig::h20t(), &PolicyParams::default().commit)
    }

    #[test]
    fn commit_counts_wide_and_ir_as_zoom_one() {
        let c = h20t_commit();
        let mut d = det(0.0, 0.0, 0.0, 0.5, 0.0);
        d.area_fraction = 0.5; // far above the zoom sensor's 0.215 at Zmin
        d.zoom = 2.0; // zoom sensor at Z = 2 is not below Z_min = 2
        assert!(!commit_condition(&d, &c));
        d.zoom = 1.9;
        assert!(commit_condition(&d, &c));
        for sensor in [Sensor::Wide, Sensor::Ir] {
            d.sensor = sensor;
            d.zoom = 7.0; // ignored: fixed lenses count as 1
            let above = c.area_above(sensor, 1.0);
            d.area_fraction = above * 1.01;
            assert!(commit_condition(&d, &c), "{sensor}");
            d.area_fraction = above * 0.99;
            assert!(!commit_condition(&d, &c), "{sensor} small");
        }
    }

    #[test]
    fn commit_area_is_s_max_of_the_wide_frame_carried_to_each_sensor() {
        let c = h20t_commit();
        assert_eq!(c.area_above(Sensor::Wide, 1.0), 0.0325);
        // 0.0325 x 1.099 / 0.2589 (frame footprints at unit distance; the 16:9 wide stream is
        // 6.29 x 1080 / 1920 mm high on the sensor).
        let wide_stream_mm = 6.29 * 1080.0 / 1920.0;
        let ir =
            0.0325 * ((6.29 / 4.5) * (wide_stream_mm / 4.5)) / ((7.68 / 13.5) * (6.144 / 13.5));
        assert!((c.area_above(Sensor::Ir, 1.0) - ir).abs() < 1e-12);
        assert!((ir - 0.1380).abs() < 0.0005, "{ir}");
        // Zoom: 0.216 at Z = 2, four times that at Z = 4; reported factors are clamped.
        let z2 = c.area_above(Sensor::Zoom, 2.0);
        assert!((z2 - 0.2158).abs() < 0.0005, "{z2}");
        assert!((c.area_above(Sensor::Zoom, 4.0) - 4.0 * z2).abs() < 1e-12);
        assert_eq!(c.area_above(Sensor::Zoom, 1.0), z2);
        assert!(!commit_condition(
            &PadDetection {
                zoom: f64::NAN,
                area_fraction: 0.9,
                ..det(0.0, 0.0, 0.0, 0.5, 0.0)
            },
            &CommitPoints {
                zoom_below: 30.0,
                ..c
            }
        ));
    }

    /// The height (m, 1 cm steps from 30 m down) at which a 1 m pad centred below the camera
    /// first satisfies `commit` on `sensor` at `zoom`, its `S_p` from the pinhole projection.
    fn commit_height_m(commit: &CommitPoints, sensor: Sensor, zoom: f64) -> f64 {
        let rig = CameraRig::h20t();
        let model = rig.sensor(sensor);
        let (fx, fy, _, _) = model.intrinsics_px(zoom);
        let mut d = det(0.0, 0.0, 0.0, 0.5, 0.0);
        d.sensor = sensor;
        d.zoom = zoom;
        (0..3000)
            .map(|k| 30.0 - f64::from(k) * 0.01)
            .find(|h| {
                d.area_fraction = (fx / h) * (fy / h) / model.frame_area_px();
                commit_condition(&d, commit)
            })
            .unwrap_or(0.0)
    }

    #[test]
    fn commit_height_of_a_pad_is_the_same_on_wide_ir_and_zoom() {
        // Z_min raised so the zoom sensor may commit too.
        let c = CommitPoints {
            zoom_below: 30.0,
            ..h20t_commit()
        };
        let wide = commit_height_m(&c, Sensor::Wide, 1.0);
        // 1 / sqrt(0.0325 x 1.099) = 5.29 m for a 1 m pad.
        assert!((wide - 5.29).abs() < 0.02, "{wide}");
        for (sensor, zoom) in [(Sensor::Ir, 1.0), (Sensor::Zoom, 2.0), (Sensor::Zoom, 6.5)] {
            let h = commit_height_m(&c, sensor, zoom);
            assert!(
                (h - wide).abs() < 0.015,
                "{sensor} Z={zoom}: {h} m, wide {wide} m"
            );
        }
        // SPEC's single S_max of the streaming frame would hand over 10.9 m up on IR.
        let single = CommitPoints {
            ir_area_above: c.wide_area_above,
            ..c
        };
        let ir_single = commit_height_m(&single, Sensor::Ir, 1.0);
        assert!((ir_single - 10.9).abs() < 0.05, "{ir_single}");
    }

    #[test]
    fn presence_window_is_inclusive_and_tolerates_future_stamps() {
        let t = PolicyParams::default().timeouts;
        let mut obs = Observation {
            detection: Some(det(0.0, 0.0, 0.0, 10.0, 0.0)),
            ..Observation::default()
        };
        assert!(pad_present(&obs, Duration::from_secs(11), &t));
        assert!(!pad_present(&obs, Duration::from_millis(11_001), &t));
        assert!(pad_present(&obs, Duration::from_secs(9), &t));
        obs.detection = None;
        assert!(!pad_present(&obs, Duration::from_secs(10), &t));
    }

    #[test]
    fn the_pad_is_lost_on_the_frames_examined_and_at_the_latest_at_the_maximum_age() {
        let t = PolicyParams::default().timeouts;
        assert_eq!(t.detection_present, Duration::from_secs(1));
        assert_eq!(t.detection_max_age, Duration::from_secs(2));
        let at = |examined_ms: u64| Observation {
            detection: Some(det(0.0, 0.0, 0.0, 10.0, 0.0)),
            examined_until: Some(Duration::from_millis(examined_ms)),
            ..Observation::default()
        };
        // The detector is slow: 1.5 s after the capture, nothing newer was examined yet.
        assert!(pad_present(&at(10_000), Duration::from_millis(11_500), &t));
        // Frames captured up to 1 s after it were examined without the pad: still present...
        assert!(pad_present(&at(11_000), Duration::from_millis(11_500), &t));
        // ...one captured later without it: lost.
        assert!(!pad_present(&at(11_001), Duration::from_millis(11_500), &t));
        // No newer frame examined for over 2 s: lost, however slow the pipeline.
        assert!(pad_present(&at(10_000), Duration::from_secs(12), &t));
        assert!(!pad_present(&at(10_000), Duration::from_millis(12_001), &t));
    }
}
