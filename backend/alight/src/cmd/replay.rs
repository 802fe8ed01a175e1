//! `alight replay LOG.jsonl [--policy FILE]`: feed a recorded flight's observations through the
//! policy again and report, tick by tick, where its commands and modes differ from the
//! recorded ones (see `alight_autopilot::replay`).

use alight_autopilot::{FlightHeader, ReplayReport};
use alight_config::Config;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// A flight log written by `alight serve` (its data directory's `flights/`) or by
    /// `alight sim --log DIR`.
    pub flight: PathBuf,
    /// A policy file to replay with instead of the recorded policy (checked against the camera
    /// and gimbal of `--config`).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// The service configuration whose gimbal limits check `--policy` (read only with it).
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// Print one JSON object (`ticks`, `differing_ticks`, `first_difference`, null when none,
    /// and both mode sequences) instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Also draw the recorded and the replayed commands into this PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// A TrueType font for the plot's text (default: DejaVu Sans from fonts-dejavu-core).
    #[arg(long)]
    pub font: Option<PathBuf>,
}

pub fn run(args: Args) -> ExitCode {
    match replay(&args) {
        Ok(report) => {
            let text = if args.json {
                match serde_json::to_string_pretty(&report) {
                    Ok(s) => s,
                    Err(e) => {
                        eprintln!("alight replay: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            } else {
                report.to_string()
            };
            // A closed pipe (`| head`) is not a failure of the replay.
            let _ = writeln!(std::io::stdout(), "{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("alight replay: {e}");
            ExitCode::FAILURE
        }
    }
}

fn replay(args: &Args) -> Result<ReplayReport, String> {
    let (header, ticks) = read(&args.flight)?;
    let params = match &args.policy {
        None => header.policy,
        Some(file) => {
            let config = Config::load(&args.config).map_err(|e| e.to_string())?;
            alight_config::load_policy(file, &config.gimbal, &header.camera)
                .map_err(|e| e.to_string())?
        }
    };
    let report = alight_autopilot::replay(&header, params, &ticks)
        .map_err(|e| format!("{}: {e}", args.flight.display()))?;
    if let Some(png) = &args.plot {
        let samples = |replayed: bool| {
            report
                .commands
                .iter()
                .map(|(t, recorded, again)| {
                    let c = if replayed { again } else { recorded };
                    alight_service::plot::Sample::of_command(*t, c)
                })
                .collect::<Vec<_>>()
        };
        alight_service::plot::draw_comparison(
            [
                ("recorded", &samples(false)[..]),
                ("replayed", &samples(true)[..]),
            ],
            png,
            (1600, 1400),
            args.font.as_deref(),
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(report)
}

/// The log's header and ticks, a torn last line left out (with a warning).
fn read(path: &Path) -> Result<(FlightHeader, Vec<alight_autopilot::ReplayTick>), String> {
    let text = alight_service::recorder::read_complete_lines(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    alight_autopilot::read_log(&text).map_err(|e| format!("{}: {e}", path.display()))
}
