//! The landing policy (SPEC §5): a pure, deterministic state machine.
//!
//! [`Policy::step`] takes one [`Observation`] and the loop's time and returns one [`Command`]; it
//! reads no clock and does no I/O, so every behaviour is testable with struct literals. Each tick:
//! 1. abort requested: Aborted (hover, zoom stopped, authority released), from any state;
//! 2. inputs stale: hover, no transition (only an abort moves the policy);
//! 3. arm requested while Idle, Landed or Aborted: start again at Static Search;
//! 4. otherwise the transition table of `machine` (first match wins, SPEC rules 1-6);
//! 5. the control-signal row of the (new) state from `signals`, zoom and stream from [`zoom`],
//!    velocity clamps. `land` is set on the tick Commit is entered, and only then.
//!
//! Refinements over the letter of SPEC §5, each documented where it lives: Aim Camera moves the
//! gimbal once per frame captured after its previous move; Yaw Alignment reads `psi` only from
//! frames captured with the gimbal down (and commands no yaw before); zoom and stream decisions
//! read only detections from the streaming sensor captured after the last stream request; a zoom
//! left running by a state with zoom policy "auto" or "out" is stopped once by the next.
//!
//! # Layout
//! - [`params`]: every threshold, gain, clamp, timeout and zoom band, with units and defaults.
//! - `machine`: the states (an enum with per-state data) and the transition table.
//! - [`guards`]: the predicates of the transitions (`aimed`, `above_pad`, ...).
//! - `signals`: the control-signal table and the clamps.
//! - [`zoom`]: the zoom policies, stream switching and its hysteresis derivation.

pub mod guards;
mod machine;
pub mod params;
mod signals;
pub mod zoom;

#[cfg(test)]
mod tests;

pub use params::PolicyParams;
pub use zoom::{SwitchPoints, ZoomPolicy};

use crate::camera::CameraRig;
use crate::command::{Command, GimbalCommand};
use crate::mode::Mode;
use crate::observation::Observation;
use machine::State;
use std::time::Duration;
use zoom::ZoomControl;

/// The landing policy. Create it once per flight with validated parameters; call
/// [`Policy::step`] every control tick (SPEC §6: 20 Hz).
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    params: PolicyParams,
    state: State,
    zoom: ZoomControl,
}

impl Policy {
    /// A policy in Idle. The camera's sensors fix the stream switch points ([`SwitchPoints`]).
    pub fn new(params: PolicyParams, camera: &CameraRig) -> Policy {
        Policy {
            zoom: ZoomControl::new(camera, params.zoom),
            params,
            state: State::Idle,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.state.mode()
    }

    /// When the current mode was entered (none in Idle, Landed and Aborted).
    pub fn mode_since(&self) -> Option<Duration> {
        self.state.since()
    }

    /// The wide <-> zoom switch points derived from the camera.
    pub fn switch_points(&self) -> SwitchPoints {
        self.zoom.points()
    }

    pub fn params(&self) -> &PolicyParams {
        &self.params
    }

    /// One control tick: transition, then the new state's command. `now` is the loop's clock
    /// (any epoch; it must not run backwards, and detections are stamped on the same clock).
    pub fn step(&mut self, obs: &Observation, now: Duration) -> Command {
        if obs.abort_requested {
            self.state = State::Aborted;
            self.zoom.note_stopped();
            return Command::hover(Mode::Aborted);
        }
        if obs.inputs_stale {
            self.zoom.note_stopped();
            return Command::hover(self.mode());
        }
        let before = self.state;
        let det = guards::present_detection(obs, now, self.params.timeouts.detection_present);
        if obs.arm_requested && !before.mode().is_active() {
            self.state = State::StaticSearch { since: now };
        } else {
            self.state.observe(obs, now, &self.params);
            if let Some(next) = machine::next(&self.state, obs, det, now, &self.params) {
                self.state = next;
            }
        }
        let mode = self.mode();
        if !mode.is_active() {
            self.zoom.note_stopped();
            return Command::hover(mode);
        }
        let row = signals::signals(&self.state, obs, det, &self.params);
        if let (State::AimCamera { moved_at, .. }, GimbalCommand::RelativeAngle { .. }) =
            (&mut self.state, row.gimbal)
        {
            *moved_at = Some(now);
        }
        let (zoom, stream) = self.zoom.decide(row.zoom, obs, det, now);
        Command {
            mode,
            velocity: signals::clamp(row.velocity, &self.params.clamps),
            gimbal: row.gimbal,
            zoom,
            stream,
            land: mode == Mode::Commit && before.mode() != Mode::Commit,
            authority: true,
        }
    }
}
