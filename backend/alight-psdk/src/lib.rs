//! The DJI Payload SDK backend: alight flying a real aircraft (Matrice 350 + Zenmuse H20T with a
//! Raspberry Pi 4 on the E-port) through PSDK v3.
//!
//! [`PsdkVehicle`] implements [`alight_vehicle::Vehicle`]: telemetry from the flight
//! controller's subscription topics, joystick authority and body-frame velocity commands
//! (velocity, vertical velocity, yaw rate, body FRU, stable mode), the gimbal and camera
//! managers, landing with confirmation, and the H.264 live view decoded with libavcodec.
//!
//! # Building
//! - Default build: no SDK is linked. [`connect`] fails with [`PsdkError::NotBuilt`], a sentence
//!   saying how to build with the SDK. The unit tests link the recording fake
//!   (`fake/fake_psdk.c`) and run the real `vehicle` code against it.
//! - `--features psdk` with `PSDK_LIB_DIR=<PSDK>/psdk_lib/lib/aarch64-linux-gnu-gcc` (or
//!   `x86_64-linux-gnu-gcc`): links DJI's `libpayloadsdk.a`. Without `PSDK_LIB_DIR` it still
//!   compiles, warns, and [`connect`] fails with [`PsdkError::NotLinked`].
//! - `--features fake-psdk`: links the fake instead (dry runs, tests of the crates above);
//!   never for flight.
//! - Feature `video` (default): the libavcodec decoder (Debian `libavcodec-dev`).
//!
//! # Layout
//! - [`sys`]: hand-written `extern "C"` declarations and `#[repr(C)]` types from the PSDK v3
//!   headers, with size asserts.
//! - [`osal`]: the SDK's OS layer (tasks, mutexes, semaphores, time, memory) on std and pthreads,
//!   and where a destroyed SDK task may end (its cancellation points).
//! - [`hal`]: the UART (`serialport`) and the E-port USB network device.
//! - [`usb_bulk`]: the E-port USB bulk device on FunctionFS endpoint files (the other USB
//!   link, `link.connection = "uart_and_usb_bulk"`).
//! - [`socket`]: the SDK's UDP and TCP sockets (live view over the network link), every call
//!   bounded by a timeout.
//! - [`config`]: `psdk.toml` (raw, then validated [`PsdkConfig`]); credentials from the file or
//!   the environment.
//! - [`convert`]: unit and sign conventions at the boundary (pure, tested).
//! - [`video`]: H.264 decoding on its own thread into a single-slot mailbox.
//! - `payload`: the payload worker, which makes every gimbal, zoom and live-view call off the
//!   control loop's thread (DJI's library blocks in them), newest command winning.
//! - `sdk_log`: the SDK's own log lines, routed into alight's `tracing` log.
//! - `vehicle`: [`PsdkVehicle`], compiled when an SDK is linked.
//! - [`probe`]: the bench check behind `alight psdk-probe` (every step timed, a table).

pub mod config;
pub mod convert;
pub mod hal;
pub mod osal;
#[cfg(any(psdk_real, psdk_fake, test))]
pub mod payload;
pub mod probe;
#[cfg(feature = "video")]
pub mod recording;
#[cfg(any(psdk_real, psdk_fake, test))]
mod sdk_log;
pub mod socket;
pub mod sys;
pub mod usb_bulk;
#[cfg(feature = "video")]
pub mod video;

#[cfg(any(psdk_real, psdk_fake, test))]
pub mod vehicle;

#[cfg(any(psdk_fake, all(test, not(psdk_real))))]
pub mod fake;

pub use config::PsdkConfig;

use std::sync::Arc;
use std::time::Duration;

/// The loop's clock: time since an arbitrary epoch, the same clock the loop stamps ticks with.
/// Telemetry and frame times are on it.
pub type Clock = Arc<dyn Fn() -> Duration + Send + Sync>;

/// Why the PSDK vehicle could not start.
#[derive(Debug, thiserror::Error)]
pub enum PsdkError {
    #[error(
        "this alight was built without the DJI Payload SDK; rebuild with \
         `PSDK_LIB_DIR=<your PSDK>/psdk_lib/lib/aarch64-linux-gnu-gcc cargo build --release \
         --features psdk` (x86_64-linux-gnu-gcc on a PC), see deploy/FLYING.md"
    )]
    NotBuilt,
    #[error(
        "this alight was built with --features psdk but without PSDK_LIB_DIR, so the DJI \
         Payload SDK is not linked; set PSDK_LIB_DIR to the folder holding libpayloadsdk.a \
         (<your PSDK>/psdk_lib/lib/aarch64-linux-gnu-gcc on the Raspberry Pi) and rebuild"
    )]
    NotLinked,
    #[error("a PSDK vehicle is already running in this process (the SDK is a singleton)")]
    AlreadyRunning,
    #[error("the developer credentials do not fit the SDK's fields")]
    Credentials,
    #[error(
        "no aircraft link: the Payload SDK could not start on {device} at {baud_rate} baud \
         (PSDK error 0x{code:016X}); check that the aircraft is powered, the E-port cable and \
         UART wiring are in, the baud rate matches, and the app credentials are right"
    )]
    NoAircraftLink {
        device: String,
        baud_rate: u32,
        code: u64,
    },
    #[error("{call} failed with PSDK error 0x{code:016X}")]
    Sdk { call: &'static str, code: u64 },
    #[error("could not start a thread of the PSDK backend: {0}")]
    Thread(String),
    #[cfg(feature = "video")]
    #[error("live view decoder: {0}")]
    Video(#[from] video::VideoError),
}

#[cfg(any(psdk_real, psdk_fake, test))]
pub use vehicle::PsdkVehicle;

/// Starts the SDK and returns the vehicle (see [`PsdkVehicle::connect`]).
#[cfg(any(psdk_real, psdk_fake, test))]
pub fn connect(config: PsdkConfig, clock: Clock) -> Result<PsdkVehicle, PsdkError> {
    PsdkVehicle::connect(config, clock)
}

/// Without a linked SDK there is no vehicle; the type exists so callers compile unchanged.
#[cfg(not(any(psdk_real, psdk_fake, test)))]
pub enum PsdkVehicle {}

/// Without a linked SDK: fails with a sentence saying how to build with it.
#[cfg(not(any(psdk_real, psdk_fake, test)))]
pub fn connect(_config: PsdkConfig, _clock: Clock) -> Result<PsdkVehicle, PsdkError> {
    if cfg!(psdk_unlinked) {
        Err(PsdkError::NotLinked)
    } else {
        Err(PsdkError::NotBuilt)
    }
}

#[cfg(not(any(psdk_real, psdk_fake, test)))]
mod disabled {
    use super::PsdkVehicle;
    use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
    use alight_core::Sensor;
    use alight_vehicle::{Frame, Telemetry, Vehicle, VehicleError, VehicleEvent};

    impl PsdkVehicle {
        pub fn shutdown(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
        pub fn wait_payload_settled(&self, _limit: std::time::Duration) -> bool {
            match *self {}
        }
    }

    impl alight_vehicle::VehicleClock for PsdkVehicle {
        fn advance(&mut self, _: std::time::Duration) {
            match *self {}
        }
    }

    impl Vehicle for PsdkVehicle {
        fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
            match *self {}
        }
        fn latest_frame(&mut self) -> Option<Frame> {
            match *self {}
        }
        fn poll_event(&mut self) -> Option<VehicleEvent> {
            match *self {}
        }
        fn obtain_authority(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
        fn release_authority(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
        fn send_velocity(&mut self, _: Velocity) -> Result<(), VehicleError> {
            match *self {}
        }
        fn gimbal(&mut self, _: GimbalCommand) -> Result<(), VehicleError> {
            match *self {}
        }
        fn set_stream(&mut self, _: Sensor) -> Result<(), VehicleError> {
            match *self {}
        }
        fn zoom(&mut self, _: ZoomAction) -> Result<(), VehicleError> {
            match *self {}
        }
        fn start_landing(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
        fn confirm_landing(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
        fn cancel_landing(&mut self) -> Result<(), VehicleError> {
            match *self {}
        }
    }
}

// The crate's own unit tests link the fake SDK (unless a feature already linked one).
#[cfg(all(test, not(psdk_real), not(psdk_fake)))]
#[link(name = "alight_fake_psdk", kind = "static")]
extern "C" {}

#[cfg(all(test, not(psdk_real)))]
mod recorded_calls;

#[cfg(test)]
mod layout_check;
