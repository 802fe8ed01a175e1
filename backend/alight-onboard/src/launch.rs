//! `alight serve` as a library call: the configuration and the command line in, a running
//! service until shutdown.

use crate::pilots;
use alight_config::Config;
use alight_service::server::{self, StartOptions};
use alight_service::{Pilot, ServiceError, ServiceSettings};
use std::future::Future;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// Which aircraft to fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleKind {
    /// The simulator, in real time on the loop's thread (the embedded default).
    Sim,
    /// DJI Payload SDK (Matrice 350 + H20T).
    Psdk,
    /// A PX4 or ArduPilot autopilot over MAVLink (`mavlink.toml`).
    Mavlink,
}

impl VehicleKind {
    /// A real aircraft: the loop runs in real time.
    pub fn is_real(self) -> bool {
        !matches!(self, VehicleKind::Sim)
    }
}

/// The simulator scenario `alight serve` flies when none is given: the paper's active-IR start,
/// 15 m out and 15 m up (about a minute to land).
pub const DEFAULT_SCENARIO: &str = "config/scenarios/active-ir-15m.toml";

/// Fly `vehicle` and serve the API until `shutdown`. `scenario` (simulator only) is resolved
/// against the configuration's root when relative.
pub async fn run(
    config: &Config,
    vehicle: VehicleKind,
    scenario: Option<&Path>,
    listen: Option<SocketAddr>,
    time_scale: f64,
    shutdown: impl Future<Output = ()>,
) -> Result<(), ServiceError> {
    match vehicle {
        VehicleKind::Psdk => {
            let cfg = config.clone();
            serve_aircraft(config, listen, shutdown, move |epoch| {
                pilots::psdk_pilot(&cfg, &vehicle_config_path(&cfg, "psdk.toml"), epoch)
            })
            .await
        }
        VehicleKind::Mavlink => {
            let cfg = config.clone();
            serve_aircraft(config, listen, shutdown, move |epoch| {
                pilots::mavlink_pilot(&cfg, &vehicle_config_path(&cfg, "mavlink.toml"), epoch)
            })
            .await
        }
        VehicleKind::Sim => {
            let path = scenario_path(config, scenario);
            let scenario = alight_sim::Scenario::load(&path)
                .map_err(|e| ServiceError::setup("the scenario", e))?;
            // Building the simulator renders the pad texture: keep it off the async workers.
            let cfg = config.clone();
            let pilot = tokio::task::spawn_blocking(move || pilots::sim_pilot(&cfg, &scenario))
                .await
                .map_err(|e| ServiceError::setup("the vehicle's set-up task", e))??;
            // The loop ticks every period / time_scale of wall time: wait as much less.
            let wait = config
                .service
                .control_period()
                .div_f64(2.0 * time_scale.max(1.0));
            let pilot = pilot.with_detection_wait(wait);
            let settings = ServiceSettings::from_config(config, listen);
            let options = StartOptions::from_config(config, time_scale);
            server::serve(pilot, &settings, options, shutdown).await
        }
    }
}

/// A real aircraft: `connect` (seconds: the UART, the first heartbeat) runs off the async
/// workers, with one epoch for the loop's clock and the vehicle's timestamps, so telemetry and
/// frame ages are measured on one clock; the loop runs in real time.
async fn serve_aircraft<P: Pilot>(
    config: &Config,
    listen: Option<SocketAddr>,
    shutdown: impl Future<Output = ()>,
    connect: impl FnOnce(std::time::Instant) -> Result<P, ServiceError> + Send + 'static,
) -> Result<(), ServiceError> {
    let epoch = std::time::Instant::now();
    let pilot = tokio::task::spawn_blocking(move || connect(epoch))
        .await
        .map_err(|e| ServiceError::setup("the vehicle's set-up task", e))??;
    let mut options = StartOptions::from_config(config, 1.0);
    options.loop_options.epoch = Some(epoch);
    let settings = ServiceSettings::from_config(config, listen);
    server::serve(pilot, &settings, options, shutdown).await
}

/// A vehicle backend's settings file beside the service configuration: `psdk.toml` (the DJI
/// Payload SDK) or `mavlink.toml` (on the drone, in `/etc/alight/`; the repository holds
/// `config/psdk.example.toml` and `config/mavlink.example.toml`).
pub fn vehicle_config_path(config: &Config, file: &str) -> PathBuf {
    let service_file = &config.sources.service;
    service_file.parent().unwrap_or(Path::new(".")).join(file)
}

/// The scenario file: `scenario` or [`DEFAULT_SCENARIO`], relative to the configuration's root.
pub fn scenario_path(config: &Config, scenario: Option<&Path>) -> PathBuf {
    let p = scenario.unwrap_or(Path::new(DEFAULT_SCENARIO));
    if p.is_absolute() || p.exists() {
        p.to_path_buf()
    } else {
        config.root.join(p)
    }
}

/// [`run`] on its own tokio runtime, until Ctrl-C or SIGTERM.
pub fn run_blocking(
    config: &Config,
    vehicle: VehicleKind,
    scenario: Option<&Path>,
    listen: Option<SocketAddr>,
    time_scale: f64,
) -> Result<(), ServiceError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .thread_name("alight-http")
        .build()
        .map_err(|source| ServiceError::Thread {
            what: "HTTP runtime",
            source,
        })?;
    runtime.block_on(run(
        config,
        vehicle,
        scenario,
        listen,
        time_scale,
        server::shutdown_signal(),
    ))
}
