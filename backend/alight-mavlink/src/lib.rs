//! The MAVLink backend: alight flying a PX4 or ArduPilot multicopter with a gimbal camera, from
//! a companion computer on one of the flight controller's telemetry links.
//!
//! [`MavlinkVehicle`] implements [`alight_vehicle::Vehicle`]:
//! - heartbeats both ways (alight's at 1 Hz as MAV_TYPE_ONBOARD_CONTROLLER); the link is lost
//!   when the autopilot's stop for `heartbeat_timeout_s`;
//! - telemetry from ATTITUDE, LOCAL_POSITION_NED (GLOBAL_POSITION_INT until it comes),
//!   HEARTBEAT (mode, armed), EXTENDED_SYS_STATE (landed state), RC_CHANNELS (the pilot's sticks)
//!   and GIMBAL_DEVICE_ATTITUDE_STATUS (or MOUNT_ORIENTATION), streams it asks for with
//!   MAV_CMD_SET_MESSAGE_INTERVAL;
//! - authority as a flight mode: GUIDED (ArduPilot) or OFFBOARD (PX4); the pilot's mode change
//!   or stick deflection beyond `rc.override_deflection` takes it away, and the aircraft goes to
//!   the release mode (LOITER by default);
//! - velocity as SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_BODY_OFFSET_NED with a yaw rate,
//!   sent once per control tick, so the autopilot's setpoint timeout covers a dead alight;
//! - the gimbal through gimbal protocol v2 (GIMBAL_MANAGER_SET_PITCHYAW) or
//!   MAV_CMD_DO_MOUNT_CONTROL; zoom through MAV_CMD_SET_CAMERA_ZOOM with CAMERA_SETTINGS's level;
//! - the commit as MAV_CMD_NAV_LAND, cancelled by switching back to GUIDED / OFFBOARD.
//!
//! # Layout
//! - [`config`]: `mavlink.toml` (raw, then validated [`MavlinkConfig`]).
//! - [`link`]: the UDP, TCP and serial transports and MAVLink 2 framing.
//! - [`modes`]: the autopilots' mode numbers (pure).
//! - [`encode`]: every message alight sends (pure).
//! - [`state`]: every message alight reads, folded into telemetry, events and authority (pure).
//! - [`vehicle`]: [`MavlinkVehicle`], its reader and heartbeat threads.
//! - [`video`]: the camera's H.264 stream from a URL (RTSP, UDP), decoded, stamped on arrival.

pub mod config;
pub mod encode;
pub mod link;
pub mod modes;
pub mod state;
pub mod vehicle;
pub mod video;

pub use config::MavlinkConfig;
pub use modes::{Autopilot, FlightMode};
pub use vehicle::{Clock, ConnectError, MavlinkVehicle};

/// Re-exported so tests and peers (the simulated autopilot) speak the same dialect.
pub use mavlink;
