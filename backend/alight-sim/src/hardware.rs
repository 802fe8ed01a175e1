//! The simulated aircraft's hardware facts: camera rig, gimbal, flight controller limits.
//!
//! These come from `config/cameras/h20t.toml` through the config crate; the simulator takes
//! them as a value so it does not depend on how they are stored. [`Hardware::h20t`] gives the
//! SPEC §2 reference values for tests and for runs without a camera file.
//!
//! `rig` is alight's belief about the camera (what the runner hands the policy, detector and
//! tracker). The world's true camera is not here: [`crate::optics`] resolves the scenario's
//! `[truth.*]` tables against this rig, and only the simulator reads the result.

use crate::error::SimError;
use alight_core::{CameraRig, GimbalRange, Sensor};
use std::time::Duration;

/// Gimbal limits and response (DJI convention for pitch: -90 = straight down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GimbalSpec {
    /// Lowest and highest pitch, degrees (H20T: [`GimbalRange::H20T`]).
    pub pitch_min_deg: f64,
    pub pitch_max_deg: f64,
    /// Most anticlockwise and most clockwise yaw relative to the aircraft, degrees.
    pub yaw_min_deg: f64,
    pub yaw_max_deg: f64,
    /// Largest rotation rate on each axis, deg/s.
    pub max_rate_dps: f64,
    /// Time constant of the angle loop (relative-angle mode and reset), s.
    pub angle_time_constant: Duration,
    /// Time constant with which the rotation follows a speed command, s.
    pub speed_time_constant: Duration,
}

/// Zoom lens and stream facts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraTiming {
    /// Continuous zoom speed, zoom factor per second.
    pub zoom_speed_per_s: f64,
    /// Time without frames after a stream-source switch.
    pub stream_switch_delay: Duration,
    /// Frame rate of each sensor's stream, Hz.
    pub frame_rate_hz: [f64; 3],
}

impl CameraTiming {
    pub fn frame_rate(&self, sensor: Sensor) -> f64 {
        self.frame_rate_hz[sensor as usize]
    }
}

/// Flight-controller limits and landing behaviour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSpec {
    /// Largest horizontal speed accepted in joystick mode, m/s.
    pub max_horizontal_mps: f64,
    /// Largest climb rate, m/s.
    pub max_up_mps: f64,
    /// Largest descent rate, m/s.
    pub max_down_mps: f64,
    /// Largest yaw rate, deg/s.
    pub max_yaw_rate_dps: f64,
    /// A velocity command older than this is dropped and the aircraft hovers.
    pub command_timeout: Duration,
    /// Descent rate of the flight controller's own landing, m/s.
    pub landing_speed_mps: f64,
    /// Height above ground where the landing stops and asks for confirmation, m.
    pub landing_confirm_height_m: f64,
    /// Delay from touchdown to motors stopped.
    pub motor_stop_delay: Duration,
}

/// Everything hardware-shaped the simulator needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Hardware {
    /// alight's configured camera model (nominal), not the world's true camera.
    pub rig: CameraRig,
    pub gimbal: GimbalSpec,
    pub camera: CameraTiming,
    pub flight: FlightSpec,
}

impl Hardware {
    /// From a validated camera file (`config/cameras/*.toml`): rig, frame rate, zoom rate,
    /// stream-switch delay and gimbal limits come from the file; the response times of the
    /// gimbal and the flight controller's limits keep the [`Hardware::h20t`] values.
    pub fn from_camera_file(file: &alight_config::camera::CameraFile) -> Hardware {
        let base = Hardware::h20t();
        let g = &file.gimbal;
        let t = &file.timing;
        Hardware {
            rig: file.rig.clone(),
            gimbal: GimbalSpec {
                pitch_min_deg: g.pitch_min_deg,
                pitch_max_deg: g.pitch_max_deg,
                yaw_min_deg: g.yaw_min_deg,
                yaw_max_deg: g.yaw_max_deg,
                max_rate_dps: g.max_rate_dps,
                ..base.gimbal
            },
            camera: CameraTiming {
                zoom_speed_per_s: t.zoom_rate_per_s,
                stream_switch_delay: t.stream_switch_delay,
                frame_rate_hz: [t.frame_rate_hz; 3],
            },
            flight: base.flight,
        }
    }

    /// DJI Matrice 350 + Zenmuse H20T reference values (SPEC §2; rates and delays are typical
    /// figures, not published ones; `config/cameras/h20t.toml` is the authority, see
    /// [`Hardware::from_camera_file`]).
    pub fn h20t() -> Hardware {
        let rig = CameraRig::h20t();
        let range = GimbalRange::H20T;
        Hardware {
            rig,
            gimbal: GimbalSpec {
                pitch_min_deg: range.pitch_min_deg,
                pitch_max_deg: range.pitch_max_deg,
                yaw_min_deg: range.yaw_min_deg,
                yaw_max_deg: range.yaw_max_deg,
                max_rate_dps: 120.0,
                angle_time_constant: Duration::from_millis(150),
                speed_time_constant: Duration::from_millis(80),
            },
            camera: CameraTiming {
                zoom_speed_per_s: 4.0,
                stream_switch_delay: Duration::from_millis(500),
                frame_rate_hz: [30.0, 30.0, 30.0],
            },
            flight: FlightSpec {
                max_horizontal_mps: 15.0,
                max_up_mps: 6.0,
                max_down_mps: 5.0,
                max_yaw_rate_dps: 100.0,
                command_timeout: Duration::from_millis(500),
                landing_speed_mps: 0.7,
                landing_confirm_height_m: 0.5,
                motor_stop_delay: Duration::from_secs(1),
            },
        }
    }

    /// Check what the physics divides by or clamps with.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |key, reason: String| Err(SimError::Hardware { key, reason });
        let g = &self.gimbal;
        if !(g.pitch_min_deg <= -90.0 && g.pitch_max_deg >= 0.0 && g.pitch_max_deg <= 90.0) {
            return bad(
                "gimbal.pitch",
                format!(
                    "[{}, {}] must include [-90, 0] and stay below 90",
                    g.pitch_min_deg, g.pitch_max_deg
                ),
            );
        }
        if !(g.yaw_min_deg <= 0.0 && g.yaw_max_deg >= 0.0 && g.max_rate_dps > 0.0) {
            return bad(
                "gimbal.max_rate_dps",
                "yaw limit and rate must be positive".into(),
            );
        }
        for (i, hz) in self.camera.frame_rate_hz.iter().enumerate() {
            if !(hz.is_finite() && *hz > 0.0 && *hz <= 240.0) {
                return bad(
                    "camera.frame_rate_hz",
                    format!("sensor {i}: {hz} Hz outside (0, 240]"),
                );
            }
        }
        if self.camera.zoom_speed_per_s.is_nan() || self.camera.zoom_speed_per_s <= 0.0 {
            return bad("camera.zoom_speed_per_s", "must be positive".into());
        }
        let f = &self.flight;
        if !(f.max_horizontal_mps > 0.0
            && f.max_up_mps > 0.0
            && f.max_down_mps > 0.0
            && f.max_yaw_rate_dps > 0.0
            && f.landing_speed_mps > 0.0)
        {
            return bad(
                "flight",
                "speed limits and landing speed must be positive".into(),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn the_shipped_camera_file_gives_the_spec_rig() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/cameras/h20t.toml");
        let raw: alight_config::camera::RawCamera = alight_config::load_toml(&path).unwrap();
        let file = raw.validate(&path).unwrap();
        let hw = Hardware::from_camera_file(&file);
        hw.validate().unwrap();
        let reference = Hardware::h20t();
        for s in Sensor::ALL {
            let (a, b) = (hw.rig.sensor(s), reference.rig.sensor(s));
            assert_eq!(
                (a.width_px, a.height_px, a.focal),
                (b.width_px, b.height_px, b.focal)
            );
        }
        assert_eq!(hw.gimbal.pitch_min_deg, -120.0);
        assert_eq!(hw.gimbal.yaw_max_deg, 320.0);
        assert!(hw.camera.frame_rate(Sensor::Ir) > 0.0);
    }

    #[test]
    fn bad_hardware_is_refused_with_its_key() {
        let mut hw = Hardware::h20t();
        hw.camera.frame_rate_hz[2] = 0.0;
        assert!(matches!(
            hw.validate(),
            Err(SimError::Hardware {
                key: "camera.frame_rate_hz",
                ..
            })
        ));
        let mut hw = Hardware::h20t();
        hw.gimbal.pitch_min_deg = -45.0;
        assert!(hw.validate().is_err());
    }
}
