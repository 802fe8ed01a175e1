//! The `alight` binary: glue only. Parses arguments, sets up logging and calls library code.
//! Each subcommand lives in its own module under `cmd/`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;
mod logging;
mod memory;

#[derive(Parser)]
#[command(
    name = "alight",
    version,
    about = "Onboard precision landing on fiducial pads"
)]
struct Cli {
    /// Log filter (`error`, `warn`, `info`, `debug`, `trace`, or directives such as
    /// `info,dji_psdk=debug`); overrides RUST_LOG. Default: RUST_LOG, else `info`.
    #[arg(long, global = true, value_name = "FILTER")]
    log_level: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Measure alight's speed: detector vs bare C, tracking, loop latency, simulator speed.
    Bench(cmd::bench::Args),
    /// Measure a camera from chessboard images (OpenCV's calibrateCamera) and optionally write
    /// the result into a camera file.
    Calibrate(cmd::calibrate::Args),
    /// Detect AprilTags in image files and print them (table or JSON lines).
    Detect(cmd::detect::Args),
    /// Validate the configuration and print a summary.
    CheckConfig(cmd::check_config::Args),
    /// Fly the landing policy in the point-mass world and print each mode change.
    Demo(cmd::demo::Args),
    /// Write a self-signed TLS certificate and key for the API (`DIR/cert.pem`, `DIR/key.pem`).
    GenCert(cmd::gen_cert::Args),
    /// Draw a flight log: control signals over time, background by mode, lines at events.
    Plot(cmd::plot::Args),
    /// Bench check of the DJI aircraft link, propellers off: authority, joystick, gimbal, zoom
    /// and every stream, timed (needs a build with the `psdk` feature).
    PsdkProbe(cmd::psdk_probe::Args),
    /// Feed a recorded flight through the policy again (the recorded one or `--policy FILE`)
    /// and report where its commands and modes differ from the recorded ones.
    Replay(cmd::replay::Args),
    /// Run the landing loop and the operator API (HTTP/WebSocket) with the simulator or a drone.
    Serve(cmd::serve::Args),
    /// Fly simulated landings headless (lock-step) and print their results, or the paper's table.
    Sim(cmd::sim::Args),
    /// Fly back-to-back simulated landings in the running service under client load, faster
    /// than real time: memory, loop tick per landing, panics.
    Soak(cmd::soak::Args),
}

fn main() -> ExitCode {
    let heap = memory::configure();
    let cli = Cli::parse();
    if let Err(e) = logging::init(cli.log_level.as_deref()) {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    tracing::debug!(?heap, "heap set up");
    match cli.command {
        Command::Bench(args) => cmd::bench::run(args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Detect(args) => cmd::detect::run(args),
        Command::CheckConfig(args) => cmd::check_config::run(args),
        Command::Demo(args) => cmd::demo::run(args),
        Command::GenCert(args) => cmd::gen_cert::run(args),
        Command::Plot(args) => cmd::plot::run(args),
        Command::PsdkProbe(args) => cmd::psdk_probe::run(args),
        Command::Replay(args) => cmd::replay::run(args),
        Command::Serve(args) => cmd::serve::run(args),
        Command::Sim(args) => cmd::sim::run(args),
        Command::Soak(args) => cmd::soak::run(args),
    }
}
