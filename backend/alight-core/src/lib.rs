//! alight's pure core: the vocabulary every other crate speaks, and the landing policy.
//!
//! Nothing in this crate reads a clock, touches a file or a socket, or blocks: time is passed
//! in as a [`std::time::Duration`] since an arbitrary epoch, and every input arrives as a value.
//! That keeps the policy testable with struct literals (see `../shared/STYLE.md`).
//!
//! # Layout
//! - [`angle`]: degree helpers (wrapping to (-180, 180]).
//! - [`camera`]: the sensors (wide, zoom, IR), their pinhole models and fields of view (SPEC §2).
//! - [`geometry`]: pixel offsets to angles, the direction to the pad, `psi` from a homography,
//!   the shoelace area `S_p` (SPEC §3-4).
//! - [`pad`]: pad layouts (tags with id, family, scale and offset in pad units) and inversion.
//! - [`observation`]: what the policy sees each tick ([`Observation`], [`PadDetection`]).
//! - [`command`]: what the policy asks for each tick ([`Command`]).
//! - [`detector`]: AprilTag detector settings.
//! - [`estimate`]: the pad estimator: the direction to the pad now, from detections made at
//!   their capture and the aircraft's motion since.
//! - [`mode`]: the state names and their wire names (SPEC §5).
//! - [`policy`]: the search / aim / approach / align / descend / commit state machine.

pub mod angle;
pub mod camera;
pub mod command;
pub mod detector;
pub mod estimate;
pub mod geometry;
pub mod mode;
pub mod observation;
pub mod pad;
pub mod policy;
#[cfg(feature = "schema")]
pub mod schema;

pub use camera::{CameraRig, FocalLength, GimbalRange, Sensor, SensorModel};
pub use command::{Command, GimbalCommand, StreamSwitch, Velocity, ZoomAction};
pub use detector::DetectorSettings;
pub use geometry::{GimbalAngles, OffsetAngles};
pub use mode::Mode;
pub use observation::{Observation, PadDetection};
pub use pad::{Inversion, PadLayout, PadTag, TagFamily};
pub use policy::{CommitPoints, Policy, PolicyParams};
