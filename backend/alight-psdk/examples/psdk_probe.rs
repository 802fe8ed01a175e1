//! Starts the Payload SDK with a `psdk.toml`, prints one telemetry sample and shuts down: a
//! bench check of the link before a flight (`alight serve --vehicle psdk` does the same start).
//!
//! `PSDK_LIB_DIR=... cargo run --release --features psdk --example psdk_probe -- /etc/alight/psdk.toml`

use alight_vehicle::Vehicle;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn main() -> ExitCode {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "/etc/alight/psdk.toml".into());
    let config = match alight_psdk::config::load(std::path::Path::new(&path)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("alight psdk probe: {e}");
            return ExitCode::from(2);
        }
    };
    let start = Instant::now();
    let clock: alight_psdk::Clock = Arc::new(move || start.elapsed());
    let mut vehicle = match alight_psdk::connect(config, clock) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("alight psdk probe: {e}");
            return ExitCode::from(1);
        }
    };
    std::thread::sleep(Duration::from_secs(1));
    let result = vehicle.telemetry();
    let frame = vehicle.latest_frame();
    if let Err(e) = vehicle.shutdown() {
        eprintln!("alight psdk probe: shutdown: {e}");
    }
    match result {
        Ok(t) => {
            println!(
                "link ok: heading {:.1} deg, {:?}, gimbal theta_g {:.1} deg, sensor {}, zoom {:.1}, frame {}",
                t.heading_deg(),
                t.flight_status,
                t.gimbal.theta_g_deg,
                t.sensor,
                t.zoom,
                frame.map_or("none yet".to_string(), |f| format!("{}x{}", f.width, f.height)),
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("alight psdk probe: SDK started but no telemetry: {e}");
            ExitCode::from(1)
        }
    }
}
