//! The concrete vehicles wired to alight's service. `alight-service` flies any `Vehicle`
//! (`alight-vehicle`'s trait); this crate is where the simulator, the DJI Payload SDK
//! and a MAVLink autopilot are chosen, configured and connected, so that the service, its API
//! and its recorder build without any vehicle backend.
//!
//! # Layout
//! - [`pilots`]: the landing loop over each vehicle ([`pilots::sim_pilot`],
//!   [`pilots::psdk_pilot`], [`pilots::mavlink_pilot`]).
//! - [`launch`]: `alight serve` as a library call ([`launch::run`], [`launch::VehicleKind`]).
//! - [`mavlink_sim`]: a scenario flown through the MAVLink path (the simulated ArduCopter on
//!   loopback UDP, alight's MAVLink backend, the loop on the scaled wall clock).

pub mod launch;
pub mod mavlink_sim;
pub mod pilots;

pub use launch::VehicleKind;
pub use pilots::{mavlink_pilot, psdk_pilot, sim_pilot};
