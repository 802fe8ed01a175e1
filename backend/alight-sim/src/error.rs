//! Typed errors of the simulator.

use std::path::PathBuf;

/// A scenario file that cannot be used: where (file, key) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: `{key}`: {reason}", file = file.display())]
pub struct ScenarioError {
    /// The scenario file (or `<string>` when parsed from text).
    pub file: PathBuf,
    /// Dotted key path, e.g. `start.altitude_m` or `faults[2].to_s`; empty for the whole file.
    pub key: String,
    pub reason: String,
}

/// Errors building or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The pad texture could not be produced (the vision crate's renderer failed).
    #[error("pad texture: {0}")]
    PadTexture(String),
    /// A hardware description that cannot be simulated (bad limits, zero frame rate ...).
    #[error("hardware: `{key}`: {reason}")]
    Hardware { key: &'static str, reason: String },
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
}
