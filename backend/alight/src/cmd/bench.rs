//! `alight bench [--json]`: alight's speed figures, see the `alight-bench` crate.
//! Text by default, one JSON object with a field per figure with `--json`. Exit code 2 for a
//! bad option or configuration, 1 when a measurement could not be made.

use alight_bench::{run as bench, BenchError, BenchOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// The approach scenario.
    #[arg(long, default_value = "config/scenarios/visual-168m.toml")]
    pub scenario: PathBuf,
    /// The real photograph (tag36h11).
    #[arg(
        long,
        default_value = "tests/data/apriltag-photos/34085369442_304b6bafd9_c.jpg"
    )]
    pub photo: PathBuf,
    /// Approach frames kept for the detector figures (fewer: faster).
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Timed repetitions per frame and detector (the minimum is kept).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Simulated seconds of the landing at most.
    #[arg(long, default_value_t = 600.0)]
    pub max_sim_s: f64,
    /// The running service under load: concurrent keep-alive `GET /api/status` clients.
    #[arg(long, default_value_t = 16)]
    pub service_clients: usize,
    /// The running service under load: seconds of each window (no load, then load).
    #[arg(long, default_value_t = 10.0)]
    pub service_seconds: f64,
}

pub fn run(args: Args) -> ExitCode {
    let opts = BenchOptions {
        config: args.config,
        scenario: args.scenario,
        photo: args.photo,
        frames: args.frames,
        repeats: args.repeats,
        max_sim_s: args.max_sim_s,
        service_clients: args.service_clients,
        service_seconds: args.service_seconds,
    };
    match bench(&opts) {
        Ok(report) if args.json => match serde_json::to_string(&report) {
            Ok(s) => {
                println!("{s}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Ok(r) => {
            print!("{r}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                BenchError::Option { .. } | BenchError::Config(_) | BenchError::Scenario(_) => {
                    ExitCode::from(2)
                }
                _ => ExitCode::FAILURE,
            }
        }
    }
}
