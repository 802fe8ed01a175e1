//! `alight plot FLIGHT.jsonl -o FIG.png`: draw a flight log (control signals over time,
//! background by mode, lines at events).

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// A flight log written by `alight serve` (JSON lines, one control tick each).
    pub flight: PathBuf,
    /// The PNG to write.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Figure width, pixels.
    #[arg(long, default_value_t = 1600)]
    pub width: u32,
    /// Figure height, pixels.
    #[arg(long, default_value_t = 900)]
    pub height: u32,
    /// A TrueType font for the text (default: DejaVu Sans from fonts-dejavu-core).
    #[arg(long)]
    pub font: Option<PathBuf>,
}

pub fn run(args: Args) -> ExitCode {
    if !(100..=10_000).contains(&args.width) || !(100..=10_000).contains(&args.height) {
        eprintln!("alight plot: --width and --height must be within 100..=10000 pixels");
        return ExitCode::from(2);
    }
    let size = (args.width, args.height);
    match alight_service::plot::plot_flight(&args.flight, &args.output, size, args.font.as_deref())
    {
        Ok(s) => {
            println!(
                "{}: {} ticks over {:.1} s, {} events{}",
                args.output.display(),
                s.ticks,
                s.duration_s,
                s.events,
                if s.text {
                    ""
                } else {
                    " (no font found: drawn without text)"
                }
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("alight plot: {e}");
            ExitCode::FAILURE
        }
    }
}
