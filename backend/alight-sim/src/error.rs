//! Typed errors of the simulator.

pub use alight_config::ConfigError;

/// Errors building or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    /// A scenario that cannot be simulated (file, key, reason; from alight-config's reader).
    Scenario(#[from] ConfigError),
    /// The pad texture could not be produced (the vision crate's renderer failed).
    #[error("pad texture: {0}")]
    PadTexture(String),
    /// A hardware description that cannot be simulated (bad limits, zero frame rate ...).
    #[error("hardware: `{key}`: {reason}")]
    Hardware { key: &'static str, reason: String },
    /// The live view's H.264 encoder or decoder failed.
    #[error("live view H.264: {0}")]
    Video(#[from] alight_psdk::video::VideoError),
    /// A recorded clip could not be written.
    #[error("{file}: {reason}")]
    Clip { file: String, reason: String },
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
}
