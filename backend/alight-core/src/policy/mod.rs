//! The landing policy (SPEC §5).
//!
//! # Layout
//! - [`params`]: every threshold, gain, clamp, timeout and zoom band, with units and defaults.

pub mod params;

pub use params::PolicyParams;
