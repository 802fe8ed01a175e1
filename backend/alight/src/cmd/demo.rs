//! `alight demo`: fly the landing policy in the point-mass world (no images, no hardware) and
//! print each mode change and the landing error.

use alight_core::{CameraRig, GimbalAngles, PolicyParams, Sensor};
use alight_sim::pointmass::{self, PointMassStart};
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args)]
pub struct Args {
    /// Horizontal distance from the drone to the pad, metres.
    #[arg(long, default_value_t = 168.0)]
    pub distance: f64,
    /// Height above the pad, metres.
    #[arg(long, default_value_t = 102.0)]
    pub altitude: f64,
    /// Bearing of the pad from the drone's heading, degrees clockwise (180 = behind).
    #[arg(long, default_value_t = 180.0, allow_hyphen_values = true)]
    pub bearing: f64,
    /// Pad heading minus drone heading, degrees clockwise.
    #[arg(long, default_value_t = 40.0, allow_hyphen_values = true)]
    pub pad_yaw: f64,
    /// Side of the square pad, metres.
    #[arg(long, default_value_t = 1.2)]
    pub pad_side: f64,
    /// Streaming sensor at the start: wide, zoom or ir.
    #[arg(long, default_value = "zoom", value_parser = parse_sensor)]
    pub sensor: Sensor,
    /// Zoom factor of the zoom sensor at the start.
    #[arg(long, default_value_t = 4.0)]
    pub zoom: f64,
    /// Gimbal axis angle from straight down at the start, degrees (DJI pitch = this - 90).
    #[arg(long, default_value_t = 45.0)]
    pub gimbal_tilt: f64,
    /// Steady drift over ground while the policy flies, north and east, m/s.
    #[arg(long, num_args = 2, value_names = ["NORTH", "EAST"], default_values_t = [0.0, 0.0],
          allow_hyphen_values = true)]
    pub wind: Vec<f64>,
    /// Hide the pad from FROM to TO seconds (repeatable), e.g. `--hide 60 62`.
    #[arg(long, num_args = 2, value_names = ["FROM", "TO"], value_parser = parse_seconds)]
    pub hide: Vec<f64>,
    /// Control tick, milliseconds (SPEC §6: 50 ms = 20 Hz).
    #[arg(long, default_value_t = 50)]
    pub dt_ms: u64,
    /// Give up after this many simulated seconds.
    #[arg(long, default_value_t = 1200)]
    pub limit_s: u64,
}

fn parse_sensor(s: &str) -> Result<Sensor, String> {
    Sensor::ALL
        .into_iter()
        .find(|x| x.as_str() == s)
        .ok_or_else(|| format!("unknown sensor {s:?}: expected wide, zoom or ir"))
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("{s:?} is not a time in seconds >= 0")),
    }
}

pub fn run(args: Args) -> ExitCode {
    let start = PointMassStart {
        distance_m: args.distance,
        altitude_m: args.altitude,
        pad_bearing_deg: args.bearing,
        pad_yaw_deg: args.pad_yaw,
        pad_side_m: args.pad_side,
        sensor: args.sensor,
        zoom: args.zoom,
        gimbal: GimbalAngles {
            phi_g_deg: 0.0,
            theta_g_deg: args.gimbal_tilt,
        },
        wind_mps: [
            args.wind.first().copied().unwrap_or(0.0),
            args.wind.get(1).copied().unwrap_or(0.0),
        ],
        hidden: args
            .hide
            .chunks_exact(2)
            .map(|w| (Duration::from_secs_f64(w[0]), Duration::from_secs_f64(w[1])))
            .collect(),
    };
    let outcome = match pointmass::run(
        &start,
        PolicyParams::default(),
        &CameraRig::h20t(),
        Duration::from_millis(args.dt_ms),
        Duration::from_secs(args.limit_s),
    ) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("alight demo: {e}");
            return ExitCode::FAILURE;
        }
    };
    for (t, mode) in &outcome.modes {
        println!("t={:.1}s  {mode}", t.as_secs_f64());
    }
    for (t, sensor) in &outcome.streams {
        println!("stream switched to {sensor} at t={:.1}s", t.as_secs_f64());
    }
    if outcome.landed {
        println!(
            "landed at t={:.1}s, error {:.3} m from the pad centre",
            outcome.elapsed.as_secs_f64(),
            outcome.error_m
        );
        ExitCode::SUCCESS
    } else {
        println!(
            "not landed after {:.1}s; {:.3} m from the pad centre",
            outcome.elapsed.as_secs_f64(),
            outcome.error_m
        );
        ExitCode::FAILURE
    }
}
