//! The pad's own motion (`[pad.motion]`): a car roof or a boat deck.
//!
//! The world keeps the pad's trajectory; alight never reads it (it sees the pad only in the
//! frames). Four kinds, each starting where `[start]` puts the pad:
//! - `constant`: `speed_mps` along `course_deg` (clockwise from north);
//! - `turn`: the same with the course turning at `turn_rate_dps` (clockwise positive), the pad
//!   turning with it (it rides on the vehicle);
//! - `stop_and_go`: `period_s` cycles of driving at `speed_mps` for the first half and standing
//!   for the second, speeding up and braking at `accel_mps2`;
//! - `boat`: `speed_mps` along `course_deg` with a surge (fore and aft) of `surge_m`, a heave of
//!   `heave_m`, a roll of `roll_deg` and a pitch of `pitch_deg`, all sinusoids of one wave
//!   period `period_s` (roll a quarter period after the heave, pitch an eighth: a quartering
//!   sea, the deck's points do not rise together).
//!
//! The motion is integrated in the world's own steps ([`PadMotion::advance`]); the pose it
//! gives (centre, drawing yaw, surface height and slope) is what the renderer draws, the ground
//! the aircraft touches and the pad the touchdown is scored against.

use alight_config::Checker;
use alight_config::ConfigError;
use serde::Deserialize;
use std::f64::consts::TAU;
use std::time::Duration;

/// Raw `[pad.motion]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPadMotion {
    pub kind: MotionKind,
    /// m/s, [0, 15]. Default 0.
    #[serde(default)]
    pub speed_mps: f64,
    /// Where the pad heads, degrees clockwise from north. Default 0.
    #[serde(default)]
    pub course_deg: f64,
    /// `turn`: deg/s, [-30, 30], required.
    #[serde(default)]
    pub turn_rate_dps: Option<f64>,
    /// `stop_and_go` and `boat`: s, [2, 600], required.
    #[serde(default)]
    pub period_s: Option<f64>,
    /// `stop_and_go`: m/s², (0, 10]. Default 1.5.
    #[serde(default)]
    pub accel_mps2: Option<f64>,
    /// `boat`: amplitudes (half the peak-to-peak). Heave m [0, 5], surge m [0, 5], roll and
    /// pitch deg [0, 20]. Defaults 0.
    #[serde(default)]
    pub heave_m: Option<f64>,
    #[serde(default)]
    pub surge_m: Option<f64>,
    #[serde(default)]
    pub roll_deg: Option<f64>,
    #[serde(default)]
    pub pitch_deg: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionKind {
    Constant,
    Turn,
    StopAndGo,
    Boat,
}

/// The boat's wave motion, amplitudes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waves {
    pub period: Duration,
    pub heave_m: f64,
    pub surge_m: f64,
    pub roll_deg: f64,
    pub pitch_deg: f64,
}

/// A validated trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotionSpec {
    Constant {
        speed_mps: f64,
        course_deg: f64,
    },
    Turn {
        speed_mps: f64,
        course_deg: f64,
        turn_rate_dps: f64,
    },
    StopAndGo {
        speed_mps: f64,
        course_deg: f64,
        period: Duration,
        accel_mps2: f64,
    },
    Boat {
        speed_mps: f64,
        course_deg: f64,
        waves: Waves,
    },
}

impl MotionSpec {
    /// The pad's cruising speed, m/s (what a sweep over pad speeds varies).
    pub fn speed_mps(&self) -> f64 {
        match *self {
            MotionSpec::Constant { speed_mps, .. }
            | MotionSpec::Turn { speed_mps, .. }
            | MotionSpec::StopAndGo { speed_mps, .. }
            | MotionSpec::Boat { speed_mps, .. } => speed_mps,
        }
    }

    /// Where the pad heads at the start, degrees clockwise from north.
    pub fn course_deg(&self) -> f64 {
        match *self {
            MotionSpec::Constant { course_deg, .. }
            | MotionSpec::Turn { course_deg, .. }
            | MotionSpec::StopAndGo { course_deg, .. }
            | MotionSpec::Boat { course_deg, .. } => course_deg,
        }
    }

    /// The same trajectory at another cruising speed.
    pub fn with_speed(self, speed: f64) -> MotionSpec {
        match self {
            MotionSpec::Constant { course_deg, .. } => MotionSpec::Constant {
                speed_mps: speed,
                course_deg,
            },
            MotionSpec::Turn {
                course_deg,
                turn_rate_dps,
                ..
            } => MotionSpec::Turn {
                speed_mps: speed,
                course_deg,
                turn_rate_dps,
            },
            MotionSpec::StopAndGo {
                course_deg,
                period,
                accel_mps2,
                ..
            } => MotionSpec::StopAndGo {
                speed_mps: speed,
                course_deg,
                period,
                accel_mps2,
            },
            MotionSpec::Boat {
                course_deg, waves, ..
            } => MotionSpec::Boat {
                speed_mps: speed,
                course_deg,
                waves,
            },
        }
    }
}

impl RawPadMotion {
    pub(crate) fn validate(&self, c: &Checker) -> Result<MotionSpec, ConfigError> {
        let k = |key: &str| format!("pad.motion.{key}");
        let speed_mps = c.range(&k("speed_mps"), self.speed_mps, 0.0, 15.0, "m/s")?;
        let course_deg = c.range(&k("course_deg"), self.course_deg, -360.0, 360.0, "deg")?;
        let kind = self.kind;
        // A key that the kind does not read is a mistake in the file, not a no-op.
        let only = |key: &str, set: bool, kinds: &[MotionKind], name: &str| {
            if set && !kinds.contains(&kind) {
                Err(c.out_of_range(k(key), format!("applies to kind = {name} only")))
            } else {
                Ok(())
            }
        };
        use MotionKind::*;
        only(
            "turn_rate_dps",
            self.turn_rate_dps.is_some(),
            &[Turn],
            "\"turn\"",
        )?;
        only(
            "period_s",
            self.period_s.is_some(),
            &[StopAndGo, Boat],
            "\"stop_and_go\" or \"boat\"",
        )?;
        only(
            "accel_mps2",
            self.accel_mps2.is_some(),
            &[StopAndGo],
            "\"stop_and_go\"",
        )?;
        for (key, v) in [
            ("heave_m", self.heave_m),
            ("surge_m", self.surge_m),
            ("roll_deg", self.roll_deg),
            ("pitch_deg", self.pitch_deg),
        ] {
            only(key, v.is_some(), &[Boat], "\"boat\"")?;
        }
        let period = |c: &Checker| -> Result<Duration, ConfigError> {
            let s = self
                .period_s
                .ok_or_else(|| c.out_of_range(k("period_s"), "required for this kind"))?;
            c.range(&k("period_s"), s, 2.0, 600.0, "s")
                .map(Duration::from_secs_f64)
        };
        Ok(match kind {
            Constant => MotionSpec::Constant {
                speed_mps,
                course_deg,
            },
            Turn => MotionSpec::Turn {
                speed_mps,
                course_deg,
                turn_rate_dps: c.range(
                    &k("turn_rate_dps"),
                    self.turn_rate_dps.ok_or_else(|| {
                        c.out_of_range(k("turn_rate_dps"), "required for kind = \"turn\"")
                    })?,
                    -30.0,
                    30.0,
                    "deg/s",
                )?,
            },
            StopAndGo => MotionSpec::StopAndGo {
                speed_mps,
                course_deg,
                period: period(c)?,
                accel_mps2: c.above(
                    &k("accel_mps2"),
                    self.accel_mps2.unwrap_or(1.5),
                    0.0,
                    10.0,
                    "m/s²",
                )?,
            },
            Boat => MotionSpec::Boat {
                speed_mps,
                course_deg,
                waves: Waves {
                    period: period(c)?,
                    heave_m: c.range(&k("heave_m"), self.heave_m.unwrap_or(0.0), 0.0, 5.0, "m")?,
                    surge_m: c.range(&k("surge_m"), self.surge_m.unwrap_or(0.0), 0.0, 5.0, "m")?,
                    roll_deg: c.range(
                        &k("roll_deg"),
                        self.roll_deg.unwrap_or(0.0),
                        0.0,
                        20.0,
                        "deg",
                    )?,
                    pitch_deg: c.range(
                        &k("pitch_deg"),
                        self.pitch_deg.unwrap_or(0.0),
                        0.0,
                        20.0,
                        "deg",
                    )?,
                },
            },
        })
    }
}

/// Where the moving pad is relative to where it started, and how it moves now.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PadOffset {
    /// Displacement from the start, m north and east.
    pub north_m: f64,
    pub east_m: f64,
    /// Surface height above the pad's `height_m`, m.
    pub up_m: f64,
    /// How far the drawing has turned since the start, degrees clockwise.
    pub yaw_deg: f64,
    /// Slope of the deck: metres up per metre north and per metre east.
    pub slope_ne: [f64; 2],
    /// Ground velocity, m/s north and east.
    pub velocity_ne: [f64; 2],
}

/// The pad's trajectory, integrated in the world's steps.
#[derive(Debug, Clone, PartialEq)]
pub struct PadMotion {
    spec: MotionSpec,
    elapsed_s: f64,
    /// Travelled along the course (before the boat's surge), m, and the course now.
    north_m: f64,
    east_m: f64,
    course_deg: f64,
    /// Speed along the course now (stop and go ramps it), m/s.
    speed_mps: f64,
}

impl PadMotion {
    pub fn new(spec: MotionSpec) -> PadMotion {
        PadMotion {
            spec,
            elapsed_s: 0.0,
            north_m: 0.0,
            east_m: 0.0,
            course_deg: spec.course_deg(),
            speed_mps: spec.speed_mps(),
        }
    }

    pub fn spec(&self) -> &MotionSpec {
        &self.spec
    }

    /// Move on by `dt` (midpoint rule: a turn's arc and a ramp's distance come out right at
    /// the world's 10-50 ms steps).
    pub fn advance(&mut self, dt: Duration) {
        let dts = dt.as_secs_f64();
        if dts <= 0.0 {
            return;
        }
        let turn = match self.spec {
            MotionSpec::Turn { turn_rate_dps, .. } => turn_rate_dps,
            _ => 0.0,
        };
        let speed_before = self.speed_mps;
        if let MotionSpec::StopAndGo {
            speed_mps,
            period,
            accel_mps2,
            ..
        } = self.spec
        {
            let phase = (self.elapsed_s / period.as_secs_f64()).fract();
            let target = if phase < 0.5 { speed_mps } else { 0.0 };
            let step = accel_mps2 * dts;
            self.speed_mps += (target - self.speed_mps).clamp(-step, step);
        }
        let speed = 0.5 * (speed_before + self.speed_mps);
        let course = (self.course_deg + 0.5 * turn * dts).to_radians();
        self.north_m += speed * course.cos() * dts;
        self.east_m += speed * course.sin() * dts;
        self.course_deg += turn * dts;
        self.elapsed_s += dts;
    }

    /// The pad's offset from its start now.
    pub fn offset(&self) -> PadOffset {
        let (s, c) = self.course_deg.to_radians().sin_cos();
        let mut along_velocity = self.speed_mps;
        let mut o = PadOffset {
            north_m: self.north_m,
            east_m: self.east_m,
            yaw_deg: self.course_deg - self.spec.course_deg(),
            ..PadOffset::default()
        };
        if let MotionSpec::Boat { waves: w, .. } = self.spec {
            let omega = TAU / w.period.as_secs_f64();
            let t = self.elapsed_s;
            let surge = w.surge_m * (omega * t).sin();
            o.north_m += surge * c;
            o.east_m += surge * s;
            along_velocity += w.surge_m * omega * (omega * t).cos();
            o.up_m = w.heave_m * (omega * t).sin();
            let roll = (w.roll_deg * (omega * t - TAU / 4.0).sin()).to_radians();
            let pitch = (w.pitch_deg * (omega * t - TAU / 8.0).sin()).to_radians();
            // Bow up (pitch > 0) raises the deck ahead; starboard down (roll > 0) lowers it to
            // the right of the course.
            let (tp, tr) = (pitch.tan(), roll.tan());
            o.slope_ne = [tp * c + tr * s, tp * s - tr * c];
        }
        o.velocity_ne = [along_velocity * c, along_velocity * s];
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn run(spec: MotionSpec, seconds: f64) -> PadMotion {
        let mut m = PadMotion::new(spec);
        let dt = Duration::from_millis(10);
        for _ in 0..(seconds * 100.0).round() as u32 {
            m.advance(dt);
        }
        m
    }

    #[test]
    fn constant_velocity_goes_along_the_course() {
        let spec = MotionSpec::Constant {
            speed_mps: 3.0,
            course_deg: 90.0,
        };
        let m = run(spec, 10.0);
        let o = m.offset();
        assert!(
            o.north_m.abs() < 1e-9 && (o.east_m - 30.0).abs() < 1e-9,
            "{o:?}"
        );
        assert!((o.velocity_ne[1] - 3.0).abs() < 1e-12 && o.up_m == 0.0);
    }

    #[test]
    fn a_turn_closes_its_circle_and_turns_the_pad() {
        // 10 deg/s: a full circle in 36 s, radius v / omega.
        let spec = MotionSpec::Turn {
            speed_mps: 2.0,
            course_deg: 0.0,
            turn_rate_dps: 10.0,
        };
        let half = run(spec, 18.0).offset();
        let r = 2.0 / 10f64.to_radians();
        assert!(
            half.north_m.abs() < 1e-3 && (half.east_m - 2.0 * r).abs() < 1e-3,
            "{half:?}"
        );
        assert!((half.yaw_deg - 180.0).abs() < 1e-6);
        assert!((half.velocity_ne[0] + 2.0).abs() < 1e-6, "{half:?}");
        let full = run(spec, 36.0).offset();
        assert!(full.north_m.hypot(full.east_m) < 1e-3, "{full:?}");
    }

    #[test]
    fn stop_and_go_drives_half_the_period_and_stands_the_rest() {
        let spec = MotionSpec::StopAndGo {
            speed_mps: 3.0,
            course_deg: 0.0,
            period: Duration::from_secs(20),
            accel_mps2: 1.5,
        };
        // Starts at speed, drives 10 s, brakes for 2 s (3 m) and stands until 20 s.
        let m = run(spec, 19.0);
        let o = m.offset();
        assert!((o.north_m - 33.0).abs() < 0.05, "{o:?}");
        assert_eq!(o.velocity_ne, [0.0, 0.0]);
        let m = run(spec, 21.0).offset();
        assert!(m.velocity_ne[0] > 1.0 && m.velocity_ne[0] < 3.0, "{m:?}");
    }

    #[test]
    fn a_boat_heaves_rolls_and_pitches_with_the_wave_period() {
        let spec = MotionSpec::Boat {
            speed_mps: 1.0,
            course_deg: 0.0,
            waves: Waves {
                period: Duration::from_secs(8),
                heave_m: 0.5,
                surge_m: 0.0,
                roll_deg: 5.0,
                pitch_deg: 2.0,
            },
        };
        let crest = run(spec, 2.0).offset();
        assert!((crest.up_m - 0.5).abs() < 1e-9, "{crest:?}");
        // A quarter period after the heave's crest the roll peaks: starboard (east) down.
        let rolled = run(spec, 4.0).offset();
        assert!(rolled.up_m.abs() < 1e-9);
        assert!(
            (rolled.slope_ne[1] + 5f64.to_radians().tan()).abs() < 1e-9,
            "{rolled:?}"
        );
        let again = run(spec, 10.0).offset();
        assert!((again.up_m - 0.5).abs() < 1e-9 && (again.north_m - 10.0).abs() < 1e-9);
    }

    fn parse(text: &str) -> Result<MotionSpec, ConfigError> {
        let raw: RawPadMotion = toml::from_str(text).unwrap();
        raw.validate(&Checker::new(Path::new("s.toml")))
    }

    #[test]
    fn keys_are_checked_per_kind() {
        let e = parse("kind = \"constant\"\nspeed_mps = 3\nperiod_s = 8").unwrap_err();
        assert!(e.to_string().contains("pad.motion.period_s"), "{e}");
        assert!(e.to_string().contains("applies to kind"), "{e}");
        let e = parse("kind = \"turn\"\nspeed_mps = 3").unwrap_err();
        assert!(e.to_string().contains("pad.motion.turn_rate_dps"), "{e}");
        let e = parse("kind = \"boat\"\nheave_m = 9\nperiod_s = 8").unwrap_err();
        assert!(e.to_string().contains("pad.motion.heave_m"), "{e}");
        let e = parse("kind = \"constant\"\nspeed_mps = -1").unwrap_err();
        assert!(e.to_string().contains("pad.motion.speed_mps"), "{e}");
        assert!(parse("kind = \"boat\"\nheave_m = 0.5\nperiod_s = 8").is_ok());
    }
}
