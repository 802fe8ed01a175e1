//! `alight check-config`: load and validate the configuration.

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    println!(
        "configuration {} (validation arrives with alight-config)",
        args.config.display()
    );
    ExitCode::SUCCESS
}
