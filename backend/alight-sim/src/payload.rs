//! The gimbal and the camera: angle limits and rates, speed and relative-angle modes with lag,
//! continuous zoom, stream switching with a delay, and the frame clock.

use crate::hardware::{CameraTiming, GimbalSpec};
use alight_core::{GimbalAngles, GimbalCommand, Sensor, SensorModel, ZoomAction};
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq)]
enum GimbalMode {
    Hold,
    /// Speed mode: commanded rates, deg/s (pan clockwise, tilt toward the horizon).
    Speed {
        pan_dps: f64,
        tilt_dps: f64,
    },
    /// Angle mode (relative angle, reset): target pitch (DJI) and yaw relative to the aircraft.
    Angle {
        pitch_deg: f64,
        yaw_deg: f64,
    },
}

/// The gimbal, in DJI's angles: pitch -90 = down, yaw relative to the aircraft (follow mode:
/// it turns with the aircraft).
#[derive(Debug, Clone)]
pub struct Gimbal {
    spec: GimbalSpec,
    pitch_deg: f64,
    yaw_deg: f64,
    /// Current rotation rates, deg/s (the lagged response in speed mode).
    pitch_rate_dps: f64,
    yaw_rate_dps: f64,
    mode: GimbalMode,
}

impl Gimbal {
    pub fn new(spec: GimbalSpec, pitch_deg: f64, yaw_deg: f64) -> Self {
        Gimbal {
            spec,
            pitch_deg: pitch_deg.clamp(spec.pitch_min_deg, spec.pitch_max_deg),
            yaw_deg: yaw_deg.clamp(spec.yaw_min_deg, spec.yaw_max_deg),
            pitch_rate_dps: 0.0,
            yaw_rate_dps: 0.0,
            mode: GimbalMode::Hold,
        }
    }

    /// `phi_g`, `theta_g` of SPEC §3.
    pub fn angles(&self) -> GimbalAngles {
        GimbalAngles::from_dji(self.pitch_deg, self.yaw_deg)
    }

    /// DJI pitch and relative yaw, degrees.
    pub fn dji_deg(&self) -> (f64, f64) {
        (self.pitch_deg, self.yaw_deg)
    }

    pub fn command(&mut self, command: GimbalCommand) {
        let s = &self.spec;
        self.mode = match command {
            GimbalCommand::Hold => GimbalMode::Hold,
            GimbalCommand::Speed { pan_dps, tilt_dps } => GimbalMode::Speed {
                pan_dps: pan_dps.clamp(-s.max_rate_dps, s.max_rate_dps),
                tilt_dps: tilt_dps.clamp(-s.max_rate_dps, s.max_rate_dps),
            },
            GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
                self.angle_mode(self.pitch_deg + tilt_deg, self.yaw_deg + pan_deg)
            }
            GimbalCommand::Down => self.angle_mode(-90.0, 0.0),
        };
        if self.mode == GimbalMode::Hold {
            self.pitch_rate_dps = 0.0;
            self.yaw_rate_dps = 0.0;
        }
    }

    /// Centre and point down as the gimbal's own readings place it: the true target is
    /// `(pitch_deg, yaw_deg)` (DJI pitch, relative yaw), what its readings call (-90, 0).
    pub fn down_at(&mut self, pitch_deg: f64, yaw_deg: f64) {
        self.mode = self.angle_mode(pitch_deg, yaw_deg);
    }

    /// Angle mode toward `(pitch_deg, yaw_deg)` (DJI pitch, relative yaw), inside the limits.
    fn angle_mode(&self, pitch_deg: f64, yaw_deg: f64) -> GimbalMode {
        let s = &self.spec;
        GimbalMode::Angle {
            pitch_deg: pitch_deg.clamp(s.pitch_min_deg, s.pitch_max_deg),
            yaw_deg: yaw_deg.clamp(s.yaw_min_deg, s.yaw_max_deg),
        }
    }

    /// Advance by `dt`; a stuck gimbal does not move.
    pub fn advance(&mut self, dt: Duration, stuck: bool) {
        let dts = dt.as_secs_f64();
        if stuck || dts <= 0.0 {
            self.pitch_rate_dps = 0.0;
            self.yaw_rate_dps = 0.0;
            return;
        }
        let s = self.spec;
        match self.mode {
            GimbalMode::Hold => {}
            GimbalMode::Speed { pan_dps, tilt_dps } => {
                let a = 1.0 - (-dts / s.speed_time_constant.as_secs_f64().max(1e-6)).exp();
                self.pitch_rate_dps += (tilt_dps - self.pitch_rate_dps) * a;
                self.yaw_rate_dps += (pan_dps - self.yaw_rate_dps) * a;
                self.pitch_deg += self.pitch_rate_dps * dts;
                self.yaw_deg += self.yaw_rate_dps * dts;
            }
            GimbalMode::Angle { pitch_deg, yaw_deg } => {
                let a = 1.0 - (-dts / s.angle_time_constant.as_secs_f64().max(1e-6)).exp();
                let max_step = s.max_rate_dps * dts;
                let dp = ((pitch_deg - self.pitch_deg) * a).clamp(-max_step, max_step);
                let dy = ((yaw_deg - self.yaw_deg) * a).clamp(-max_step, max_step);
                self.pitch_deg += dp;
                self.yaw_deg += dy;
                self.pitch_rate_dps = dp / dts;
                self.yaw_rate_dps = dy / dts;
            }
        }
        // The mechanical limits stop the rotation.
        let pitch = self.pitch_deg.clamp(s.pitch_min_deg, s.pitch_max_deg);
        if pitch != self.pitch_deg {
            self.pitch_rate_dps = 0.0;
        }
        let yaw = self.yaw_deg.clamp(s.yaw_min_deg, s.yaw_max_deg);
        if yaw != self.yaw_deg {
            self.yaw_rate_dps = 0.0;
        }
        self.pitch_deg = pitch;
        self.yaw_deg = yaw;
    }
}

/// The camera: which sensor streams, the zoom lens, the frame clock.
#[derive(Debug, Clone)]
pub struct Camera {
    timing: CameraTiming,
    zoom_range: (f64, f64),
    streaming: Sensor,
    /// A switch in progress: the new sensor and when its first frame is due.
    switching: Option<(Sensor, Duration)>,
    zoom: f64,
    /// -1 zooming out, 0 still, +1 zooming in.
    zoom_motion: f64,
    next_frame_at: Duration,
}

impl Camera {
    pub fn new(timing: CameraTiming, zoom_sensor: &SensorModel, sensor: Sensor, zoom: f64) -> Self {
        let zoom_range = zoom_sensor.zoom_range();
        Camera {
            timing,
            zoom_range,
            streaming: sensor,
            switching: None,
            zoom: zoom.clamp(zoom_range.0, zoom_range.1),
            zoom_motion: 0.0,
            next_frame_at: Duration::ZERO,
        }
    }

    /// The streaming sensor (the old one until a switch completes).
    pub fn sensor(&self) -> Sensor {
        self.streaming
    }

    /// Whether a stream switch is in progress (no frames).
    pub fn switching(&self) -> bool {
        self.switching.is_some()
    }

    /// The zoom lens's factor.
    pub fn lens_zoom(&self) -> f64 {
        self.zoom
    }

    /// The zoom of the streaming sensor: the lens factor on the zoom sensor, 1 otherwise.
    pub fn stream_zoom(&self) -> f64 {
        match self.streaming {
            Sensor::Zoom => self.zoom,
            Sensor::Wide | Sensor::Ir => 1.0,
        }
    }

    pub fn set_stream(&mut self, now: Duration, sensor: Sensor) {
        let target = self.switching.map_or(self.streaming, |(s, _)| s);
        if target == sensor {
            return;
        }
        if sensor == self.streaming {
            // Switching back before the switch completed: the old stream simply continues.
            self.switching = None;
            return;
        }
        self.switching = Some((sensor, now + self.timing.stream_switch_delay));
    }

    pub fn zoom(&mut self, action: ZoomAction) {
        match action {
            ZoomAction::None => {}
            ZoomAction::In => self.zoom_motion = 1.0,
            ZoomAction::Out => self.zoom_motion = -1.0,
            ZoomAction::Stop => self.zoom_motion = 0.0,
        }
    }

    /// Advance the zoom and any switch to `now + dt`.
    pub fn advance(&mut self, now: Duration, dt: Duration) {
        let end = now + dt;
        if self.zoom_motion != 0.0 {
            let z = self.zoom + self.zoom_motion * self.timing.zoom_speed_per_s * dt.as_secs_f64();
            let (lo, hi) = self.zoom_range;
            self.zoom = z.clamp(lo, hi);
            if z <= lo || z >= hi {
                // The lens stops at its end.
                self.zoom_motion = 0.0;
            }
        }
        if let Some((sensor, ready_at)) = self.switching {
            if end >= ready_at {
                self.streaming = sensor;
                self.switching = None;
                self.next_frame_at = ready_at;
            }
        }
    }

    /// Whether a new frame is due at `now`; consumes it. No frames during a switch.
    pub fn take_frame_due(&mut self, now: Duration) -> bool {
        if self.switching.is_some() || now < self.next_frame_at {
            return false;
        }
        let period = Duration::from_secs_f64(1.0 / self.timing.frame_rate(self.streaming));
        while self.next_frame_at <= now {
            self.next_frame_at += period;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::Hardware;

    fn gimbal(pitch: f64, yaw: f64) -> Gimbal {
        Gimbal::new(Hardware::h20t().gimbal, pitch, yaw)
    }

    fn run(g: &mut Gimbal, seconds: f64, stuck: bool) {
        for _ in 0..(seconds * 100.0).round() as usize {
            g.advance(Duration::from_millis(10), stuck);
        }
    }

    #[test]
    fn speed_mode_rotates_with_lag_and_stops_at_limits() {
        let mut g = gimbal(-90.0, 0.0);
        g.command(GimbalCommand::Speed {
            pan_dps: 0.0,
            tilt_dps: 10.0,
        });
        run(&mut g, 0.08, false);
        // Lagged: less than the 0.8 deg an instant response would give.
        let (p, _) = g.dji_deg();
        assert!(p > -90.0 && p < -89.6, "{p}");
        run(&mut g, 20.0, false);
        assert_eq!(g.dji_deg().0, 30.0, "stops at the +30 deg pitch limit");
        g.command(GimbalCommand::Speed {
            pan_dps: -1000.0,
            tilt_dps: 0.0,
        });
        run(&mut g, 10.0, false);
        assert_eq!(g.dji_deg().1, -320.0, "stops at the -320 deg yaw limit");
    }

    #[test]
    fn relative_angle_mode_converges_and_clamps_the_target() {
        let mut g = gimbal(-45.0, 10.0);
        g.command(GimbalCommand::RelativeAngle {
            pan_deg: 5.0,
            tilt_deg: -10.0,
        });
        run(&mut g, 0.15, false);
        let (p, y) = g.dji_deg();
        assert!(p < -45.0 && p > -55.0 && y > 10.0 && y < 15.0, "{p} {y}");
        run(&mut g, 3.0, false);
        let (p, y) = g.dji_deg();
        assert!(
            (p + 55.0).abs() < 1e-3 && (y - 15.0).abs() < 1e-3,
            "{p} {y}"
        );
        g.command(GimbalCommand::RelativeAngle {
            pan_deg: 0.0,
            tilt_deg: -100.0,
        });
        run(&mut g, 5.0, false);
        assert!(
            (g.dji_deg().0 + 120.0).abs() < 1e-3,
            "target clamped to -120"
        );
        // theta_g = 90 + pitch.
        assert!((g.angles().theta_g_deg + 30.0).abs() < 1e-3);
    }

    #[test]
    fn down_resets_to_nadir_and_hold_stops() {
        let mut g = gimbal(-20.0, 100.0);
        g.command(GimbalCommand::Down);
        run(&mut g, 0.2, false);
        g.command(GimbalCommand::Hold);
        let held = g.dji_deg();
        run(&mut g, 1.0, false);
        assert_eq!(g.dji_deg(), held);
        g.command(GimbalCommand::Down);
        run(&mut g, 5.0, false);
        let a = g.angles();
        assert!(
            a.theta_g_deg.abs() < 1e-3 && a.phi_g_deg.abs() < 1e-3,
            "{a:?}"
        );
    }

    #[test]
    fn stuck_gimbal_ignores_commands() {
        let mut g = gimbal(-60.0, 0.0);
        g.command(GimbalCommand::Down);
        run(&mut g, 2.0, true);
        assert_eq!(g.dji_deg(), (-60.0, 0.0));
        run(&mut g, 3.0, false);
        assert!((g.dji_deg().0 + 90.0).abs() < 1e-3, "moves once unstuck");
    }

    fn camera(sensor: Sensor, zoom: f64) -> Camera {
        let hw = Hardware::h20t();
        Camera::new(hw.camera, &hw.rig.zoom, sensor, zoom)
    }

    #[test]
    fn zoom_moves_at_its_speed_within_range() {
        let mut c = camera(Sensor::Zoom, 2.0);
        c.zoom(ZoomAction::In);
        c.advance(Duration::ZERO, Duration::from_secs(1));
        assert!((c.lens_zoom() - 6.0).abs() < 1e-9);
        c.advance(Duration::from_secs(1), Duration::from_secs(10));
        assert_eq!(c.lens_zoom(), 23.0);
        c.zoom(ZoomAction::Out);
        c.advance(Duration::from_secs(11), Duration::from_millis(500));
        assert!((c.lens_zoom() - 21.0).abs() < 1e-9);
        c.zoom(ZoomAction::Stop);
        c.advance(Duration::from_secs(12), Duration::from_secs(1));
        assert!((c.lens_zoom() - 21.0).abs() < 1e-9);
        c.zoom(ZoomAction::Out);
        c.advance(Duration::from_secs(13), Duration::from_secs(60));
        assert_eq!(c.lens_zoom(), 2.0);
        assert_eq!(camera(Sensor::Wide, 7.0).stream_zoom(), 1.0);
    }

    #[test]
    fn stream_switch_has_a_delay_without_frames() {
        let mut c = camera(Sensor::Zoom, 2.0);
        let step = Duration::from_millis(10);
        let mut t = Duration::ZERO;
        let mut frames = 0;
        c.set_stream(t, Sensor::Wide);
        let mut first_wide = None;
        while t < Duration::from_secs(1) {
            c.advance(t, step);
            t += step;
            if c.take_frame_due(t) {
                frames += 1;
                assert_eq!(c.sensor(), Sensor::Wide);
                first_wide.get_or_insert(t);
            }
        }
        assert_eq!(first_wide, Some(Duration::from_millis(500)));
        // 30 Hz over the remaining 0.5 s.
        assert!((15..=16).contains(&frames), "{frames}");
    }
}
