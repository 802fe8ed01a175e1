//! `alight serve`: the landing loop at 20 Hz on its own thread and the operator API.

use alight_onboard::launch::{self, VehicleKind};
use alight_service::ServiceError;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Vehicle {
    /// The simulator, in real time.
    Sim,
    /// DJI Payload SDK (needs a build with the `psdk` feature).
    Psdk,
    /// A PX4 or ArduPilot autopilot over MAVLink (`mavlink.toml` beside the configuration).
    Mavlink,
}

#[derive(clap::Args)]
pub struct Args {
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// Which aircraft to fly.
    #[arg(long, value_enum, default_value_t = Vehicle::Sim)]
    pub vehicle: Vehicle,
    /// Simulator scenario (default: config/scenarios/active-ir-15m.toml).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Listen address, overriding the configuration's `api.listen`.
    #[arg(long)]
    pub listen: Option<SocketAddr>,
    /// Serve HTTPS with this PEM certificate chain, overriding `api.tls_cert` (needs
    /// --tls-key; `alight gen-cert` makes a pair).
    #[arg(long, requires = "tls_key", value_name = "FILE")]
    pub tls_cert: Option<PathBuf>,
    /// The PEM private key of --tls-cert, overriding `api.tls_key`.
    #[arg(long, requires = "tls_cert", value_name = "FILE")]
    pub tls_key: Option<PathBuf>,
    /// Simulator only: loop-clock seconds per wall-clock second (1 = real time), (0, 20].
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
}

pub fn run(args: Args) -> ExitCode {
    let vehicle = match args.vehicle {
        Vehicle::Sim => VehicleKind::Sim,
        Vehicle::Psdk => VehicleKind::Psdk,
        Vehicle::Mavlink => VehicleKind::Mavlink,
    };
    if !(args.time_scale > 0.0 && args.time_scale <= 20.0)
        || (vehicle.is_real() && args.time_scale != 1.0)
    {
        eprintln!("alight serve: --time-scale must be in (0, 20], and 1 with a real aircraft");
        return ExitCode::from(2);
    }
    let mut config = match alight_config::Config::load_with_env(&args.config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("alight serve: {e}");
            return ExitCode::from(2);
        }
    };
    if let (Some(cert), Some(key)) = (args.tls_cert, args.tls_key) {
        config.service.api.tls = Some(alight_config::TlsFiles { cert, key });
    }
    for model in [&config.camera.wide, &config.camera.zoom, &config.camera.ir] {
        if !model.is_calibrated() {
            tracing::warn!(
                sensor = model.sensor.as_str(),
                "camera sensor not calibrated: directions use the data sheet's model (see \
                 deploy/FLYING.md, \"Calibrating the camera\")"
            );
        }
    }
    let scenario = args.scenario.as_deref();
    match launch::run_blocking(&config, vehicle, scenario, args.listen, args.time_scale) {
        Ok(()) => ExitCode::SUCCESS,
        Err(
            e @ (ServiceError::InsecureListen { .. }
            | ServiceError::PlainHttp { .. }
            | ServiceError::Tls { .. }
            | ServiceError::VehicleNotInBuild(_)),
        ) => {
            eprintln!("alight serve: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("alight serve: {e}");
            ExitCode::FAILURE
        }
    }
}
