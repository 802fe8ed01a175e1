//! Flight modes of the two autopilots, as HEARTBEAT's `custom_mode` carries them and as
//! MAV_CMD_DO_SET_MODE asks for them (pure).
//!
//! - ArduCopter: `custom_mode` is the mode number (ArduCopter's `Mode::Number`): STABILIZE 0,
//!   GUIDED 4, LOITER 5, LAND 9, POSHOLD 16, BRAKE 17. DO_SET_MODE: param1 =
//!   MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = the number.
//! - PX4: `custom_mode` packs the main mode in bits 16..24 and the sub mode in bits 24..32
//!   (`px4_custom_mode.h`): POSCTL main 3, AUTO main 4 (LOITER sub 3, LAND sub 6), OFFBOARD
//!   main 6. DO_SET_MODE: param2 = main, param3 = sub.

use crate::config::ReleaseMode;
use serde::{Deserialize, Serialize};

/// Which autopilot flies the aircraft.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Autopilot {
    #[serde(rename = "ardupilot")]
    ArduPilot,
    Px4,
}

/// The modes alight asks for or recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightMode {
    /// alight's velocity setpoints fly the aircraft: ArduPilot GUIDED, PX4 OFFBOARD.
    Guided,
    /// The autopilot's own landing: ArduPilot LAND, PX4 AUTO.LAND.
    Land,
    Loiter,
    Position,
    Brake,
    /// Any other mode (the pilot's), by its raw `custom_mode`.
    Other(u32),
}

const COPTER_GUIDED: u32 = 4;
const COPTER_LOITER: u32 = 5;
const COPTER_LAND: u32 = 9;
const COPTER_POSHOLD: u32 = 16;
const COPTER_BRAKE: u32 = 17;

const PX4_MAIN_POSCTL: u32 = 3;
const PX4_MAIN_AUTO: u32 = 4;
const PX4_MAIN_OFFBOARD: u32 = 6;
const PX4_AUTO_LOITER: u32 = 3;
const PX4_AUTO_LAND: u32 = 6;

fn px4(main: u32, sub: u32) -> u32 {
    (main << 16) | (sub << 24)
}

impl Autopilot {
    /// The mode a heartbeat's `custom_mode` stands for.
    pub fn decode(self, custom_mode: u32) -> FlightMode {
        match self {
            Autopilot::ArduPilot => match custom_mode {
                COPTER_GUIDED => FlightMode::Guided,
                COPTER_LAND => FlightMode::Land,
                COPTER_LOITER => FlightMode::Loiter,
                COPTER_POSHOLD => FlightMode::Position,
                COPTER_BRAKE => FlightMode::Brake,
                other => FlightMode::Other(other),
            },
            Autopilot::Px4 => {
                let main = (custom_mode >> 16) & 0xff;
                let sub = (custom_mode >> 24) & 0xff;
                match (main, sub) {
                    (PX4_MAIN_OFFBOARD, _) => FlightMode::Guided,
                    (PX4_MAIN_AUTO, PX4_AUTO_LAND) => FlightMode::Land,
                    (PX4_MAIN_AUTO, PX4_AUTO_LOITER) => FlightMode::Loiter,
                    (PX4_MAIN_POSCTL, _) => FlightMode::Position,
                    _ => FlightMode::Other(custom_mode),
                }
            }
        }
    }

    /// `custom_mode` of `mode` (the inverse of [`Autopilot::decode`]); `None` for
    /// [`FlightMode::Other`] and for modes the autopilot lacks.
    pub fn encode(self, mode: FlightMode) -> Option<u32> {
        match self {
            Autopilot::ArduPilot => match mode {
                FlightMode::Guided => Some(COPTER_GUIDED),
                FlightMode::Land => Some(COPTER_LAND),
                FlightMode::Loiter => Some(COPTER_LOITER),
                FlightMode::Position => Some(COPTER_POSHOLD),
                FlightMode::Brake => Some(COPTER_BRAKE),
                FlightMode::Other(_) => None,
            },
            Autopilot::Px4 => match mode {
                FlightMode::Guided => Some(px4(PX4_MAIN_OFFBOARD, 0)),
                FlightMode::Land => Some(px4(PX4_MAIN_AUTO, PX4_AUTO_LAND)),
                FlightMode::Loiter => Some(px4(PX4_MAIN_AUTO, PX4_AUTO_LOITER)),
                FlightMode::Position => Some(px4(PX4_MAIN_POSCTL, 0)),
                FlightMode::Brake | FlightMode::Other(_) => None,
            },
        }
    }

    /// MAV_CMD_DO_SET_MODE's param2 and param3 for `mode`.
    pub fn set_mode_params(self, mode: FlightMode) -> Option<(f32, f32)> {
        let custom = self.encode(mode)?;
        Some(match self {
            Autopilot::ArduPilot => (custom as f32, 0.0),
            Autopilot::Px4 => (
                ((custom >> 16) & 0xff) as f32,
                ((custom >> 24) & 0xff) as f32,
            ),
        })
    }

    /// The mode alight lets go into.
    pub fn release(self, release: ReleaseMode) -> FlightMode {
        match (self, release) {
            (_, ReleaseMode::Loiter) | (Autopilot::Px4, ReleaseMode::Brake) => FlightMode::Loiter,
            (_, ReleaseMode::Position) => FlightMode::Position,
            (Autopilot::ArduPilot, ReleaseMode::Brake) => FlightMode::Brake,
        }
    }

    pub fn name(self, mode: FlightMode) -> String {
        let known = match (self, mode) {
            (Autopilot::ArduPilot, FlightMode::Guided) => "GUIDED",
            (Autopilot::Px4, FlightMode::Guided) => "OFFBOARD",
            (Autopilot::ArduPilot, FlightMode::Land) => "LAND",
            (Autopilot::Px4, FlightMode::Land) => "AUTO.LAND",
            (Autopilot::ArduPilot, FlightMode::Loiter) => "LOITER",
            (Autopilot::Px4, FlightMode::Loiter) => "AUTO.LOITER",
            (Autopilot::ArduPilot, FlightMode::Position) => "POSHOLD",
            (Autopilot::Px4, FlightMode::Position) => "POSCTL",
            (_, FlightMode::Brake) => "BRAKE",
            (_, FlightMode::Other(n)) => return format!("mode {n:#x}"),
        };
        known.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_round_trip_through_custom_mode() {
        for ap in [Autopilot::ArduPilot, Autopilot::Px4] {
            for mode in [
                FlightMode::Guided,
                FlightMode::Land,
                FlightMode::Loiter,
                FlightMode::Position,
            ] {
                let custom = ap.encode(mode).unwrap();
                assert_eq!(ap.decode(custom), mode, "{ap:?} {mode:?}");
            }
        }
        // PX4's OFFBOARD is 393216 (6 << 16), AUTO.LAND 100925440 ((6 << 24) | (4 << 16)),
        // the numbers QGroundControl and MAVSDK show.
        assert_eq!(Autopilot::Px4.encode(FlightMode::Guided), Some(393_216));
        assert_eq!(Autopilot::Px4.encode(FlightMode::Land), Some(100_925_440));
        assert_eq!(
            Autopilot::Px4.set_mode_params(FlightMode::Land),
            Some((4.0, 6.0))
        );
        assert_eq!(
            Autopilot::ArduPilot.set_mode_params(FlightMode::Guided),
            Some((4.0, 0.0))
        );
        assert_eq!(Autopilot::ArduPilot.decode(0), FlightMode::Other(0));
        assert_eq!(Autopilot::Px4.encode(FlightMode::Brake), None);
    }
}
