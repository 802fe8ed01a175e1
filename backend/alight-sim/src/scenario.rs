//! Scenarios: what a simulated landing starts from and what goes wrong during it.
//!
//! Two stages (STYLE "Configuration in two stages"): [`RawScenario`] is the TOML as written,
//! parsed with `deny_unknown_fields`; [`Scenario`] is the validated form with units in the
//! types (`Duration`) and every range checked. Errors name the file, the dotted key and the
//! reason. The format is documented in `config/scenarios/README.md`.

use crate::aircraft::{GimbalTruth, LandingTruth, RawGimbalTruth, RawLandingTruth};
use alight_config::{Checker, ConfigError};
use alight_core::{GimbalRange, Sensor};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Duration;

/// Raw `[start]`: where the drone is relative to the pad.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStart {
    /// Horizontal distance from the drone to the pad centre, m, >= 0.
    pub distance_m: f64,
    /// Altitude of the drone above the pad, m, > 0.
    pub altitude_m: f64,
    /// Bearing from the drone to the pad, degrees clockwise from north.
    pub bearing_deg: f64,
    /// Drone heading, degrees clockwise from north.
    pub heading_deg: f64,
    /// Initial gimbal pitch in DJI's convention (-90 = down, 0 = forward). Default -90.
    #[serde(default = "default_pitch")]
    pub gimbal_pitch_deg: f64,
    /// Initial gimbal yaw relative to the aircraft, degrees clockwise. Default 0.
    #[serde(default)]
    pub gimbal_yaw_deg: f64,
}

fn default_pitch() -> f64 {
    -90.0
}

/// Raw `[pad]`: which pad and how it lies.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPad {
    /// Pad id from `config/pads` (`visual`, `active-ir`, `passive-ir`, ...).
    pub id: String,
    /// Physical side of the square pad, m, (0, 100].
    pub side_m: f64,
    /// Pad heading: the direction the top of the pad's drawing points, degrees clockwise from
    /// north. Default 0.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Height of the pad above the take-off ground (the terrain under the drone's start), m.
    #[serde(default)]
    pub height_m: f64,
    /// How the pad looks in IR: `none` (printed, ambient), `heated` (active IR: tag metal hot,
    /// bright), `passive` (polished aluminium reflecting the cold sky: dark, and mirrors the
    /// drone's own heat). Default `none`.
    #[serde(default)]
    pub ir: PadIr,
    /// The pad's own motion (`crate::motion`). Default: it lies still.
    #[serde(default)]
    pub motion: Option<crate::motion::RawPadMotion>,
}

/// Raw `[[decoys]]`: a copy of the pad's tags lying in the scene (a pad for another aircraft,
/// a decoy), level at the pad's height. alight must keep the pad it follows.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDecoy {
    /// Where its centre lies from the pad's, m north and east, each in [-1000, 1000].
    pub north_m: f64,
    pub east_m: f64,
    /// Its heading, degrees clockwise from north. Default: the pad's.
    #[serde(default)]
    pub yaw_deg: Option<f64>,
    /// Its side, m, (0, 100]. Default: the pad's.
    #[serde(default)]
    pub side_m: Option<f64>,
}

/// The most decoys a scenario may lay.
pub const MAX_DECOYS: usize = 8;

/// A validated decoy: a copy of the pad, placed relative to the pad at the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decoy {
    pub north_m: f64,
    pub east_m: f64,
    pub yaw_deg: f64,
    pub side_m: f64,
}

/// The pad's infrared appearance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PadIr {
    /// At ambient temperature with the ground: invisible in IR.
    #[default]
    None,
    /// Heated steel tag: the tag's black cells are hot (bright).
    Heated,
    /// Polished aluminium: dark (reflects the cold sky), low contrast, reflects the drone's heat.
    Passive,
}

/// Raw `[camera]`: the stream at the start.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    /// Streaming sensor at the start.
    pub sensor: Sensor,
    /// Zoom factor of the zoom sensor at the start (within its range). Default 2.
    #[serde(default = "default_zoom")]
    pub zoom: f64,
}

fn default_zoom() -> f64 {
    2.0
}

/// Raw `[wind]`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawWind {
    /// Mean wind speed, m/s, [0, 15].
    #[serde(default)]
    pub mean_mps: f64,
    /// Direction the wind blows FROM, degrees clockwise from north (meteorological).
    #[serde(default)]
    pub direction_deg: f64,
    /// Largest gust on top of the mean, m/s, [0, 5].
    #[serde(default)]
    pub gust_max_mps: f64,
}

/// Raw `[terrain]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum RawTerrain {
    Flat,
    /// Seeded value noise.
    Rough {
        /// Peak-to-mean height of the noise, m, [0, 200].
        amplitude_m: f64,
        /// Horizontal scale of the hills, m, [5, 5000].
        wavelength_m: f64,
    },
}

/// Raw `[drone]`: the airframe's footprint and response. All optional.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawDrone {
    /// Landing-skid footprint across the heading, m. Default 0.60 (Matrice 350 class).
    pub skid_width_m: f64,
    /// Landing-skid footprint along the heading, m. Default 0.45.
    pub skid_length_m: f64,
    /// First-order lag of the velocity loop, s, (0, 5]. Default 0.4.
    pub velocity_time_constant_s: f64,
    /// Fraction of the wind the velocity loop rejects in steady state, [0, 1]. Default 0.98.
    pub wind_rejection: f64,
    /// Radius of the drone's warm body as mirrored by a passive pad, m. Default 0.35.
    pub heat_radius_m: f64,
    /// Angular spread of the passive pad's imperfect mirror, degrees, (0, 30]. Default 1.5.
    pub reflection_spread_deg: f64,
}

impl Default for RawDrone {
    fn default() -> Self {
        RawDrone {
            skid_width_m: 0.60,
            skid_length_m: 0.45,
            velocity_time_constant_s: 0.4,
            wind_rejection: 0.98,
            heat_radius_m: 0.35,
            reflection_spread_deg: 1.5,
        }
    }
}

/// Raw `[render]`: image degradations. All optional.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RawRender {
    /// Gaussian blur sigma, px, [0, 10]. Default 0 (none).
    pub blur_sigma_px: f64,
    /// Additive Gaussian noise sigma, gray levels, [0, 50]. Default 0 (none).
    pub noise_sigma: f64,
    /// Ground farther than this from the camera is not drawn (haze), m, [50, 20000].
    /// Default 2000.
    pub max_range_m: Option<f64>,
}

/// Raw `[[faults]]` entry.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum RawFault {
    /// The pad is covered (not rendered) from `from_s` to `to_s`.
    PadHidden { from_s: f64, to_s: f64 },
    /// At `at_s` the pad is thrown aside by (`north_m`, `east_m`), optionally turned.
    PadMoved {
        at_s: f64,
        north_m: f64,
        east_m: f64,
        #[serde(default)]
        yaw_deg: f64,
    },
    /// Frames due between `from_s` and `to_s` are dropped with `probability` (default 1).
    FrameDrop {
        from_s: f64,
        to_s: f64,
        #[serde(default = "one")]
        probability: f64,
    },
    /// The gimbal ignores commands and stays where it is.
    GimbalStuck { from_s: f64, to_s: f64 },
    /// The link drops: telemetry and commands fail with `LinkLost`, no frames.
    TelemetryDropout { from_s: f64, to_s: f64 },
    /// The pilot deflects the sticks (each in [-1, 1]) from `from_s` to `to_s`.
    StickOverride {
        from_s: f64,
        to_s: f64,
        #[serde(default)]
        pitch: f64,
        #[serde(default)]
        roll: f64,
        #[serde(default)]
        yaw: f64,
        #[serde(default)]
        throttle: f64,
    },
}

fn one() -> f64 {
    1.0
}

/// Which world the simulator models wherever a scenario leaves a realism key unset.
///
/// `ideal` is the world the simulator had before it modelled the aircraft's disagreements with
/// alight (alight's own camera model, no latency, clean frames, exact reports), kept so results
/// stay comparable; `realistic` is an independent model of the aircraft with its own truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Conditions {
    #[default]
    Ideal,
    Realistic,
}

impl Conditions {
    pub fn as_str(self) -> &'static str {
        match self {
            Conditions::Ideal => "ideal",
            Conditions::Realistic => "realistic",
        }
    }
}

impl std::fmt::Display for Conditions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Conditions {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ideal" => Ok(Conditions::Ideal),
            "realistic" => Ok(Conditions::Realistic),
            other => Err(format!("`{other}`: expected `ideal` or `realistic`")),
        }
    }
}

/// A scenario file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Short name printed in results.
    pub name: String,
    /// The world's defaults for every realism key the file leaves unset. Default `ideal`.
    #[serde(default)]
    pub conditions: Conditions,
    /// Seed of every random process (wind gusts, terrain, frame drops, noise).
    #[serde(default)]
    pub seed: u64,
    /// Simulated time after which the run is a timeout, s, (0, 7200].
    pub time_limit_s: f64,
    pub start: RawStart,
    pub pad: RawPad,
    pub camera: RawCamera,
    #[serde(default)]
    pub wind: RawWind,
    #[serde(default = "flat")]
    pub terrain: RawTerrain,
    #[serde(default)]
    pub drone: RawDrone,
    #[serde(default)]
    pub render: RawRender,
    /// The live view as the aircraft delivers it (latency, H.264, stamping).
    #[serde(default)]
    pub liveview: crate::liveview::RawLiveView,
    /// How long detection takes on the onboard computer.
    #[serde(default)]
    pub cpu: crate::cpu::RawCpu,
    /// The world's true camera per sensor (`[truth.wide]`, `[truth.zoom]`, `[truth.ir]`).
    #[serde(default)]
    pub truth: crate::optics::RawTruth,
    /// What the camera does to a frame after it is drawn (`[effects]`).
    #[serde(default)]
    pub effects: crate::effects::RawEffects,
    #[serde(default)]
    pub faults: Vec<RawFault>,
    /// Copies of the pad lying in the scene.
    #[serde(default)]
    pub decoys: Vec<RawDecoy>,
    /// How the true gimbal reports and holds (`aircraft`).
    #[serde(default)]
    pub gimbal: RawGimbalTruth,
    /// How the flight controller's own landing drifts (`aircraft`).
    #[serde(default)]
    pub landing: RawLandingTruth,
}

fn flat() -> RawTerrain {
    RawTerrain::Flat
}

/// Validated start.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    pub distance_m: f64,
    pub altitude_m: f64,
    pub bearing_deg: f64,
    pub heading_deg: f64,
    pub gimbal_pitch_deg: f64,
    pub gimbal_yaw_deg: f64,
}

/// Validated pad placement.
#[derive(Debug, Clone, PartialEq)]
pub struct PadPlacement {
    pub id: String,
    pub side_m: f64,
    pub yaw_deg: f64,
    pub height_m: f64,
    pub ir: PadIr,
    /// Its trajectory; `None`: it lies still.
    pub motion: Option<crate::motion::MotionSpec>,
}

/// Validated terrain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TerrainSpec {
    Flat,
    Rough { amplitude_m: f64, wavelength_m: f64 },
}

/// Validated wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindSpec {
    pub mean_mps: f64,
    pub direction_deg: f64,
    pub gust_max_mps: f64,
}

/// Validated airframe parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneSpec {
    pub skid_width_m: f64,
    pub skid_length_m: f64,
    pub velocity_time_constant: Duration,
    pub wind_rejection: f64,
    pub heat_radius_m: f64,
    pub reflection_spread_deg: f64,
}

/// Validated image degradations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSpec {
    pub blur_sigma_px: f64,
    pub noise_sigma: f64,
    pub max_range_m: f64,
}

/// A validated fault with its times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    PadHidden {
        from: Duration,
        to: Duration,
    },
    PadMoved {
        at: Duration,
        north_m: f64,
        east_m: f64,
        yaw_deg: f64,
    },
    FrameDrop {
        from: Duration,
        to: Duration,
        probability: f64,
    },
    GimbalStuck {
        from: Duration,
        to: Duration,
    },
    TelemetryDropout {
        from: Duration,
        to: Duration,
    },
    StickOverride {
        from: Duration,
        to: Duration,
        sticks: alight_vehicle::Sticks,
    },
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// The conditions the realism keys were resolved against.
    pub conditions: Conditions,
    pub seed: u64,
    pub time_limit: Duration,
    pub start: Start,
    pub pad: PadPlacement,
    pub sensor: Sensor,
    pub zoom: f64,
    pub wind: WindSpec,
    pub terrain: TerrainSpec,
    pub drone: DroneSpec,
    pub render: RenderSpec,
    /// The live view: capture-to-arrival latency, H.264, stamping.
    pub liveview: crate::liveview::LiveViewSpec,
    /// Detection time on the onboard computer (the runner applies it).
    pub cpu: crate::cpu::CpuSpec,
    /// The world's true camera, resolved against the hardware's nominal rig by the simulator.
    pub truth: crate::optics::TruthSpec,
    pub effects: crate::effects::EffectsSpec,
    pub faults: Vec<Fault>,
    /// Copies of the pad in the scene, apart from it and from each other.
    pub decoys: Vec<Decoy>,
    pub gimbal: GimbalTruth,
    pub landing: LandingTruth,
}

impl Scenario {
    /// Read and validate a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
        Scenario::load_in(path, None)
    }

    /// Read and validate a scenario file under `conditions` (`None`: the file's own
    /// `conditions`, default `ideal`). Keys the file sets win over the conditions' defaults.
    pub fn load_in(path: &Path, conditions: Option<Conditions>) -> Result<Scenario, ConfigError> {
        let raw: RawScenario = alight_config::load_toml(path)?;
        raw.validate_in(path, conditions)
    }

    /// Parse and validate scenario text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Scenario, ConfigError> {
        Scenario::parse_in(text, file, None)
    }

    /// [`Scenario::parse`] under `conditions` (see [`Scenario::load_in`]).
    pub fn parse_in(
        text: &str,
        file: &Path,
        conditions: Option<Conditions>,
    ) -> Result<Scenario, ConfigError> {
        let raw: RawScenario = alight_config::parse_toml(text, file)?;
        raw.validate_in(file, conditions)
    }

    /// A copy with another seed (for repeated runs).
    pub fn with_seed(&self, seed: u64) -> Scenario {
        Scenario {
            seed,
            ..self.clone()
        }
    }
}

/// The decoys in range, at most [`MAX_DECOYS`], none overlapping the pad or another decoy
/// (their centres at least the sum of their half diagonals apart).
fn validate_decoys(
    c: &Checker,
    raw: &[RawDecoy],
    pad: &PadPlacement,
) -> Result<Vec<Decoy>, ConfigError> {
    if raw.len() > MAX_DECOYS {
        return Err(c.out_of_range(
            "decoys",
            format!("{} decoys, at most {MAX_DECOYS}", raw.len()),
        ));
    }
    let half_diagonal = |side_m: f64| side_m * std::f64::consts::FRAC_1_SQRT_2;
    let mut decoys: Vec<Decoy> = Vec::with_capacity(raw.len());
    for (i, d) in raw.iter().enumerate() {
        let at = format!("decoys[{i}]");
        let decoy = Decoy {
            north_m: c.range(&format!("{at}.north_m"), d.north_m, -1000.0, 1000.0, "m")?,
            east_m: c.range(&format!("{at}.east_m"), d.east_m, -1000.0, 1000.0, "m")?,
            yaw_deg: match d.yaw_deg {
                Some(y) => c.range(&format!("{at}.yaw_deg"), y, -360.0, 360.0, "deg")?,
                None => pad.yaw_deg,
            },
            side_m: match d.side_m {
                Some(side) => c.above(&format!("{at}.side_m"), side, 0.0, 100.0, "m")?,
                None => pad.side_m,
            },
        };
        let clear = |north_m: f64, east_m: f64, side_m: f64| {
            (decoy.north_m - north_m).hypot(decoy.east_m - east_m)
                >= half_diagonal(decoy.side_m) + half_diagonal(side_m)
        };
        if !clear(0.0, 0.0, pad.side_m) {
            return Err(c.out_of_range(
                format!("{at}.north_m"),
                "the decoy overlaps the pad: its centre must be at least the sum of their half diagonals from the pad's",
            ));
        }
        if let Some(k) = decoys
            .iter()
            .position(|o| !clear(o.north_m, o.east_m, o.side_m))
        {
            return Err(c.out_of_range(
                format!("{at}.north_m"),
                format!("the decoy overlaps decoys[{k}]"),
            ));
        }
        decoys.push(decoy);
    }
    Ok(decoys)
}

/// `value` seconds in `[0, 86400]`.
fn seconds(c: &Checker, key: &str, value: f64) -> Result<Duration, ConfigError> {
    c.range(key, value, 0.0, 86_400.0, "s")
        .map(Duration::from_secs_f64)
}

/// `[from_s, to_s]` at `at`: both [`seconds`], `to_s` after `from_s`.
fn interval(
    c: &Checker,
    at: &str,
    from_s: f64,
    to_s: f64,
) -> Result<(Duration, Duration), ConfigError> {
    let from = seconds(c, &format!("{at}.from_s"), from_s)?;
    let to = seconds(c, &format!("{at}.to_s"), to_s)?;
    if to <= from {
        return Err(c.out_of_range(
            format!("{at}.to_s"),
            format!("{to_s} s is not after from_s {from_s} s"),
        ));
    }
    Ok((from, to))
}

impl RawStart {
    /// The start pose, the gimbal within the H20T's range.
    fn validate(&self, c: &Checker) -> Result<Start, ConfigError> {
        Ok(Start {
            distance_m: c.range("start.distance_m", self.distance_m, 0.0, 5000.0, "m")?,
            altitude_m: c.above("start.altitude_m", self.altitude_m, 0.0, 500.0, "m")?,
            bearing_deg: c.range("start.bearing_deg", self.bearing_deg, -360.0, 360.0, "deg")?,
            heading_deg: c.range("start.heading_deg", self.heading_deg, -360.0, 360.0, "deg")?,
            gimbal_pitch_deg: c.range(
                "start.gimbal_pitch_deg",
                self.gimbal_pitch_deg,
                GimbalRange::H20T.pitch_min_deg,
                GimbalRange::H20T.pitch_max_deg,
                "deg",
            )?,
            gimbal_yaw_deg: c.range(
                "start.gimbal_yaw_deg",
                self.gimbal_yaw_deg,
                GimbalRange::H20T.yaw_min_deg,
                GimbalRange::H20T.yaw_max_deg,
                "deg",
            )?,
        })
    }
}

impl RawPad {
    /// Where the pad is and how it moves.
    fn validate(&self, c: &Checker) -> Result<PadPlacement, ConfigError> {
        if self.id.trim().is_empty() {
            return Err(c.out_of_range("pad.id", "must name a pad from config/pads"));
        }
        Ok(PadPlacement {
            id: self.id.clone(),
            side_m: c.above("pad.side_m", self.side_m, 0.0, 100.0, "m")?,
            yaw_deg: c.range("pad.yaw_deg", self.yaw_deg, -360.0, 360.0, "deg")?,
            height_m: c.range("pad.height_m", self.height_m, -200.0, 200.0, "m")?,
            ir: self.ir,
            motion: self.motion.as_ref().map(|m| m.validate(c)).transpose()?,
        })
    }
}

impl RawWind {
    fn validate(&self, c: &Checker) -> Result<WindSpec, ConfigError> {
        Ok(WindSpec {
            mean_mps: c.range("wind.mean_mps", self.mean_mps, 0.0, 15.0, "m/s")?,
            direction_deg: c.range(
                "wind.direction_deg",
                self.direction_deg,
                -360.0,
                360.0,
                "deg",
            )?,
            gust_max_mps: c.range("wind.gust_max_mps", self.gust_max_mps, 0.0, 5.0, "m/s")?,
        })
    }
}

impl RawTerrain {
    fn validate(&self, c: &Checker) -> Result<TerrainSpec, ConfigError> {
        Ok(match *self {
            RawTerrain::Flat => TerrainSpec::Flat,
            RawTerrain::Rough {
                amplitude_m,
                wavelength_m,
            } => TerrainSpec::Rough {
                amplitude_m: c.range("terrain.amplitude_m", amplitude_m, 0.0, 200.0, "m")?,
                wavelength_m: c.range("terrain.wavelength_m", wavelength_m, 5.0, 5000.0, "m")?,
            },
        })
    }
}

impl RawDrone {
    fn validate(&self, c: &Checker) -> Result<DroneSpec, ConfigError> {
        Ok(DroneSpec {
            skid_width_m: c.above("drone.skid_width_m", self.skid_width_m, 0.0, 5.0, "m")?,
            skid_length_m: c.above("drone.skid_length_m", self.skid_length_m, 0.0, 5.0, "m")?,
            velocity_time_constant: Duration::from_secs_f64(c.above(
                "drone.velocity_time_constant_s",
                self.velocity_time_constant_s,
                0.0,
                5.0,
                "s",
            )?),
            wind_rejection: c.range("drone.wind_rejection", self.wind_rejection, 0.0, 1.0, "")?,
            heat_radius_m: c.range("drone.heat_radius_m", self.heat_radius_m, 0.0, 3.0, "m")?,
            reflection_spread_deg: c.above(
                "drone.reflection_spread_deg",
                self.reflection_spread_deg,
                0.0,
                30.0,
                "deg",
            )?,
        })
    }
}

impl RawRender {
    fn validate(&self, c: &Checker) -> Result<RenderSpec, ConfigError> {
        Ok(RenderSpec {
            blur_sigma_px: c.range("render.blur_sigma_px", self.blur_sigma_px, 0.0, 10.0, "px")?,
            noise_sigma: c.range(
                "render.noise_sigma",
                self.noise_sigma,
                0.0,
                50.0,
                "gray levels",
            )?,
            max_range_m: c.range(
                "render.max_range_m",
                self.max_range_m.unwrap_or(2000.0),
                50.0,
                20_000.0,
                "m",
            )?,
        })
    }
}

impl RawFault {
    /// The fault at `at` (`faults[i]`).
    fn validate(&self, c: &Checker, at: &str) -> Result<Fault, ConfigError> {
        Ok(match *self {
            RawFault::PadHidden { from_s, to_s } => {
                let (from, to) = interval(c, at, from_s, to_s)?;
                Fault::PadHidden { from, to }
            }
            RawFault::PadMoved {
                at_s,
                north_m,
                east_m,
                yaw_deg,
            } => Fault::PadMoved {
                at: seconds(c, &format!("{at}.at_s"), at_s)?,
                north_m: c.range(&format!("{at}.north_m"), north_m, -1000.0, 1000.0, "m")?,
                east_m: c.range(&format!("{at}.east_m"), east_m, -1000.0, 1000.0, "m")?,
                yaw_deg: c.range(&format!("{at}.yaw_deg"), yaw_deg, -360.0, 360.0, "deg")?,
            },
            RawFault::FrameDrop {
                from_s,
                to_s,
                probability,
            } => {
                let (from, to) = interval(c, at, from_s, to_s)?;
                Fault::FrameDrop {
                    from,
                    to,
                    probability: c.range(
                        &format!("{at}.probability"),
                        probability,
                        0.0,
                        1.0,
                        "",
                    )?,
                }
            }
            RawFault::GimbalStuck { from_s, to_s } => {
                let (from, to) = interval(c, at, from_s, to_s)?;
                Fault::GimbalStuck { from, to }
            }
            RawFault::TelemetryDropout { from_s, to_s } => {
                let (from, to) = interval(c, at, from_s, to_s)?;
                Fault::TelemetryDropout { from, to }
            }
            RawFault::StickOverride {
                from_s,
                to_s,
                pitch,
                roll,
                yaw,
                throttle,
            } => {
                let (from, to) = interval(c, at, from_s, to_s)?;
                let stick = |k: &str, v: f64| c.range(&format!("{at}.{k}"), v, -1.0, 1.0, "");
                Fault::StickOverride {
                    from,
                    to,
                    sticks: alight_vehicle::Sticks {
                        pitch: stick("pitch", pitch)?,
                        roll: stick("roll", roll)?,
                        yaw: stick("yaw", yaw)?,
                        throttle: stick("throttle", throttle)?,
                    },
                }
            }
        })
    }
}

impl RawScenario {
    /// Check ranges and build the validated scenario.
    pub fn validate(self, file: &Path) -> Result<Scenario, ConfigError> {
        self.validate_in(file, None)
    }

    /// [`RawScenario::validate`] with the realism defaults of `conditions` (`None`: the file's).
    pub fn validate_in(
        self,
        file: &Path,
        conditions: Option<Conditions>,
    ) -> Result<Scenario, ConfigError> {
        let conditions = conditions.unwrap_or(self.conditions);
        let c = Checker::new(file);
        if self.name.trim().is_empty() {
            return Err(c.out_of_range("name", "must not be empty"));
        }
        let time_limit = Duration::from_secs_f64(c.above(
            "time_limit_s",
            self.time_limit_s,
            0.0,
            7200.0,
            "s",
        )?);
        let start = self.start.validate(&c)?;
        let pad = self.pad.validate(&c)?;
        let zoom = c.range("camera.zoom", self.camera.zoom, 1.0, 200.0, "")?;
        let wind = self.wind.validate(&c)?;
        let terrain = self.terrain.validate(&c)?;
        let drone = self.drone.validate(&c)?;
        let render = self.render.validate(&c)?;
        let liveview = self.liveview.validate(file, conditions)?;
        let cpu = self.cpu.validate(file, conditions)?;
        let truth = self.truth.validate_in(file, conditions)?;
        let effects = self.effects.validate_in(file, conditions)?;
        let faults = (self.faults.iter().enumerate())
            .map(|(i, f)| f.validate(&c, &format!("faults[{i}]")))
            .collect::<Result<Vec<_>, _>>()?;
        let decoys = validate_decoys(&c, &self.decoys, &pad)?;
        Ok(Scenario {
            name: self.name,
            conditions,
            seed: self.seed,
            time_limit,
            start,
            pad,
            sensor: self.camera.sensor,
            zoom,
            wind,
            terrain,
            drone,
            render,
            liveview,
            cpu,
            truth,
            effects,
            faults,
            decoys,
            gimbal: self.gimbal.validate(file, conditions)?,
            landing: self.landing.validate(file, conditions)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_config::ErrorKind;
    use std::path::PathBuf;

    const MINIMAL: &str = r#"
name = "t"
time_limit_s = 60
[start]
distance_m = 10
altitude_m = 10
bearing_deg = 0
heading_deg = 0
[pad]
id = "visual"
side_m = 1.0
[camera]
sensor = "zoom"
"#;

    fn parse(text: &str) -> Result<Scenario, ConfigError> {
        Scenario::parse(text, Path::new("t.toml"))
    }

    #[test]
    fn minimal_scenario_gets_documented_defaults() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.terrain, TerrainSpec::Flat);
        assert_eq!(s.zoom, 2.0);
        assert_eq!(s.start.gimbal_pitch_deg, -90.0);
        assert_eq!(s.drone.skid_width_m, 0.60);
        assert_eq!(s.render.max_range_m, 2000.0);
        assert!(s.faults.is_empty());
        assert_eq!(s.time_limit, Duration::from_secs(60));
    }

    #[test]
    fn unknown_key_is_rejected_with_its_path() {
        let text = MINIMAL.replace("side_m = 1.0", "side_m = 1.0\ncolour = \"red\"");
        let e = parse(&text).unwrap_err();
        assert_eq!(e.file, PathBuf::from("t.toml"));
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert!(e.reason.contains("unknown field `colour`"), "{e}");
        assert_eq!(e.key, "pad.colour", "{e:?}");
    }

    #[test]
    fn out_of_range_value_names_key_and_reason() {
        let e = parse(&MINIMAL.replace("altitude_m = 10", "altitude_m = -3")).unwrap_err();
        assert_eq!(e.key, "start.altitude_m");
        assert_eq!(e.kind, ErrorKind::OutOfRange);
        assert!(e.reason.contains("-3"), "{e}");
        let e = parse(&format!("{MINIMAL}[wind]\ngust_max_mps = 7\n")).unwrap_err();
        assert_eq!(e.key, "wind.gust_max_mps");
    }

    #[test]
    fn wrong_type_and_missing_key_are_reported() {
        let e = parse(&MINIMAL.replace("distance_m = 10", "distance_m = \"far\"")).unwrap_err();
        assert_eq!(e.key, "start.distance_m", "{e:?}");
        let e = parse(&MINIMAL.replace("time_limit_s = 60", "")).unwrap_err();
        assert_eq!(
            (e.kind, e.key.as_str()),
            (ErrorKind::MissingKey, "time_limit_s"),
            "{e}"
        );
        let e = parse(&MINIMAL.replace("\"zoom\"", "\"thermal\"")).unwrap_err();
        assert_eq!(e.key, "camera.sensor", "{e:?}");
    }

    #[test]
    fn faults_parse_and_intervals_must_be_ordered() {
        let text = format!(
            "{MINIMAL}
[[faults]]
kind = \"pad_hidden\"
from_s = 40
to_s = 44
[[faults]]
kind = \"pad_moved\"
at_s = 40
north_m = 3
east_m = -2
[[faults]]
kind = \"stick_override\"
from_s = 5
to_s = 6
roll = 0.5
"
        );
        let s = parse(&text).unwrap();
        assert_eq!(s.faults.len(), 3);
        assert_eq!(
            s.faults[0],
            Fault::PadHidden {
                from: Duration::from_secs(40),
                to: Duration::from_secs(44)
            }
        );
        let bad = text.replace("to_s = 44", "to_s = 30");
        let e = parse(&bad).unwrap_err();
        assert_eq!(e.key, "faults[0].to_s");
        let bad = text.replace("roll = 0.5", "roll = 1.5");
        assert_eq!(parse(&bad).unwrap_err().key, "faults[2].roll");
        let bad = text.replace("north_m = 3", "north_m = 3\nspeed = 2");
        let e = parse(&bad).unwrap_err();
        assert!(e.reason.contains("unknown field `speed`"), "{e}");
    }

    #[test]
    fn rough_terrain_needs_its_parameters() {
        let text = format!("{MINIMAL}[terrain]\nkind = \"rough\"\namplitude_m = 8\n");
        let e = parse(&text).unwrap_err();
        assert!(e.reason.contains("wavelength_m"), "{e}");
        let ok =
            format!("{MINIMAL}[terrain]\nkind = \"rough\"\namplitude_m = 8\nwavelength_m = 60\n");
        assert_eq!(
            parse(&ok).unwrap().terrain,
            TerrainSpec::Rough {
                amplitude_m: 8.0,
                wavelength_m: 60.0
            }
        );
    }
}
