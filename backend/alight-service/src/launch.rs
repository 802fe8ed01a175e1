//! `alight serve` as a library call: the configuration and the command line in, a running
//! service until shutdown.

use crate::error::ServiceError;
use crate::server::{self, StartOptions};
use crate::settings::{LoopOptions, ServiceSettings};
use alight_config::Config;
use std::future::Future;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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

/// The service settings from the validated configuration; `listen` overrides `api.listen`.
pub fn settings(config: &Config, listen: Option<SocketAddr>) -> ServiceSettings {
    let api = &config.service.api;
    ServiceSettings {
        listen: listen.unwrap_or(api.listen),
        // A token from ALIGHT_TOKEN goes in as such (`start_options`), so that `serve` says
        // where it came from.
        token: api.token.clone().filter(|_| !api.token_from_environment),
        viewer_token: api.viewer_token.clone(),
        tls: api.tls.clone(),
        allow_plain_http: api.allow_plain_http,
        reads_need_token: api.read_only_needs_auth,
        data_dir: config.service.data_dir.clone(),
        recorder: config.service.recorder,
        hover_on_client_loss: api.hover_on_client_loss,
    }
}

/// Start-up options from the configuration: the control period, the dashboard at `<root>/web`
/// when it exists, the OpenCV video encoder.
pub fn start_options(config: &Config, time_scale: f64) -> StartOptions {
    let web = config.root.join("web");
    StartOptions {
        loop_options: LoopOptions {
            period: config.service.control_period(),
            time_scale,
            epoch: None,
        },
        static_dir: web.join("index.html").is_file().then_some(web),
        video_encoder: Some(Arc::new(crate::jpeg::encode)),
        // `Config::load_with_env` has read and checked ALIGHT_TOKEN.
        env_token: config
            .service
            .api
            .token
            .clone()
            .filter(|_| config.service.api.token_from_environment),
        notify: crate::notify::Notifier::from_env().map(Arc::new),
        transport: crate::transport::TransportOptions::default(),
    }
}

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
                crate::flight::psdk_pilot(&cfg, &psdk_config_path(&cfg), epoch)
            })
            .await
        }
        VehicleKind::Mavlink => {
            let cfg = config.clone();
            serve_aircraft(config, listen, shutdown, move |epoch| {
                crate::flight::mavlink_pilot(&cfg, &mavlink_config_path(&cfg), epoch)
            })
            .await
        }
        VehicleKind::Sim => {
            let path = scenario_path(config, scenario);
            let scenario = alight_sim::Scenario::load(&path)
                .map_err(|e| ServiceError::setup("the scenario", e))?;
            // Building the simulator renders the pad texture: keep it off the async workers.
            let cfg = config.clone();
            let pilot =
                tokio::task::spawn_blocking(move || crate::flight::sim_pilot(&cfg, &scenario))
                    .await
                    .map_err(|e| ServiceError::setup("the vehicle's set-up task", e))??;
            // The loop ticks every period / time_scale of wall time: wait as much less.
            let wait = config
                .service
                .control_period()
                .div_f64(2.0 * time_scale.max(1.0));
            let pilot = pilot.with_detection_wait(wait);
            let settings = settings(config, listen);
            server::serve(
                pilot,
                &settings,
                start_options(config, time_scale),
                shutdown,
            )
            .await
        }
    }
}

/// A real aircraft: `connect` (seconds: the UART, the first heartbeat) runs off the async
/// workers, with one epoch for the loop's clock and the vehicle's timestamps, so telemetry and
/// frame ages are measured on one clock; the loop runs in real time.
async fn serve_aircraft<P: crate::pilot::Pilot>(
    config: &Config,
    listen: Option<SocketAddr>,
    shutdown: impl Future<Output = ()>,
    connect: impl FnOnce(std::time::Instant) -> Result<P, ServiceError> + Send + 'static,
) -> Result<(), ServiceError> {
    let epoch = std::time::Instant::now();
    let pilot = tokio::task::spawn_blocking(move || connect(epoch))
        .await
        .map_err(|e| ServiceError::setup("the vehicle's set-up task", e))??;
    let mut options = start_options(config, 1.0);
    options.loop_options.epoch = Some(epoch);
    server::serve(pilot, &settings(config, listen), options, shutdown).await
}

/// The Payload SDK's settings: `psdk.toml` beside the service configuration (on the drone,
/// `/etc/alight/psdk.toml`; the repository holds `config/psdk.example.toml`).
pub fn psdk_config_path(config: &Config) -> PathBuf {
    let service_file = &config.sources.service;
    service_file
        .parent()
        .unwrap_or(Path::new("."))
        .join("psdk.toml")
}

/// The MAVLink settings: `mavlink.toml` beside the service configuration (on the drone,
/// `/etc/alight/mavlink.toml`; the repository holds `config/mavlink.example.toml`).
pub fn mavlink_config_path(config: &Config) -> PathBuf {
    let service_file = &config.sources.service;
    service_file
        .parent()
        .unwrap_or(Path::new("."))
        .join("mavlink.toml")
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
        shutdown_signal(),
    ))
}

/// Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        () = terminate => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::settings::{resolve_token, TokenSource};

    fn shipped(token_from_env: Option<&str>) -> Config {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/alight.toml");
        Config::load_with_token(&path, token_from_env.map(str::to_string)).expect("shipped config")
    }

    fn source(config: &Config) -> (String, TokenSource) {
        let s = settings(config, None);
        let o = start_options(config, 1.0);
        let t = resolve_token(s.listen, s.token.as_deref(), o.env_token.as_deref())
            .expect("token resolves");
        (t.token, t.source)
    }

    #[test]
    fn serve_says_where_its_token_came_from() {
        let from_env = "an-operator-token-from-the-environment";
        assert_eq!(
            source(&shipped(Some(from_env))),
            (from_env.to_string(), TokenSource::Environment)
        );
        let mut config = shipped(None);
        config.service.api.token = Some("an-operator-token-from-the-file".into());
        assert_eq!(
            source(&config),
            (
                "an-operator-token-from-the-file".into(),
                TokenSource::Config
            )
        );
        config.service.api.token = None;
        assert_eq!(source(&config).1, TokenSource::Generated);
    }
}
