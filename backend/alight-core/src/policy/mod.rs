//! The landing policy (SPEC §5): a pure, deterministic state machine.
//!
//! [`Policy::step`] takes one [`Observation`] and the loop's time and returns one [`Command`]; it
//! reads no clock and does no I/O, so every behaviour is testable with struct literals. Each tick:
//! 1. abort requested: Aborted (hover, zoom stopped, authority released), from any state;
//! 2. inputs stale: hover, no transition (only an abort moves the policy);
//! 3. arm requested while Idle, Landed or Aborted: start again at Static Search;
//! 4. otherwise the transition table of `machine` (first match wins, SPEC rules 1-6);
//! 5. the control-signal row of the (new) state from `signals`, zoom and stream from [`zoom`],
//!    velocity clamps, then the acceleration limit (`clamps.accel_mps2`: each speed changes at
//!    most that much per second from the last command; a hover is immediate). `land` is set on
//!    the tick Commit is entered, and only then.
//!
//! Refinements over the letter of SPEC §5, each documented where it lives: Aim Camera moves the
//! gimbal once per frame captured after its previous move; Yaw Alignment reads `psi` only from
//! frames captured with the gimbal down (and commands no yaw before); zoom and stream decisions
//! read only detections from the streaming sensor captured after the last stream request; a zoom
//! left running by a state with zoom policy "auto" or "out" is stopped once by the next. One
//! departure from it: the commit condition's `S_max` is a fraction of the wide frame, carried
//! to the IR and zoom sensors by their fields of view, so a pad commits at the same range on
//! every sensor ([`CommitPoints`]; SPEC's single fraction of whatever frame streams commits a
//! 1 m pad 10.9 m up on the H20T's IR sensor but 5.3 m up on the wide one). And on a pad
//! that mirrors the drone's heat, two losses are read as the drone's own reflection, and the
//! pad is held beside nadir, clear of that reflection ([`Policy::for_pad`], [`Standoff`]). Two
//! more, for a delayed live view and strong wind: a detection is present on the frames the
//! detector examined, not on the clock ([`guards::present_detection`]), so the pipeline's own
//! delay is not read as a loss; and Descent is left for Horizontal Alignment only when the pad's
//! corner nears the frame's edge (`zoom::DESCENT_PAD_WITHIN`) or the gimbal leaves nadir: its
//! sink slows as the pad drifts past `Theta_h` and stops beyond `descent_cone_deg` (8 deg:
//! [`guards::sink_share`]) while it corrects, and it commits only within `Theta_h`, so it
//! descends while correcting instead of stopping at every drift past `Theta_h`. And SPEC's
//! velocity steps are ramped (`clamps.accel_mps2`): a step to 2 m/s tilts the aircraft about
//! 27 deg at once, faster than the gimbal's stabilisation follows, and throws the pad out of a
//! zoomed frame. And auto zoom keeps the pad inside the frame, not only its area inside the band
//! (`zoom_in_within`, `zoom_out_beyond`); Approach hands over to Yaw Alignment only where the
//! pad, once the gimbal points down, fits a frame in which it is still large enough to read,
//! and Yaw Alignment zooms out to that frame before it turns the gimbal down (see [`zoom`]).
//! Static Search and Zoom Out 1 time out once the detector has examined their timeout's worth
//! of frames, not on the clock (a stalled detector still ends them, `detection_max_age` late).
//! And zooming out stops where the pad last seen would still fill `area_low` of the frame,
//! not at the lowest factor, where a distant pad is too small to read. And Commit keeps
//! correcting horizontally during the flight controller's landing (SPEC's Commit sends only the
//! descent): toward the pad while it is in view, then toward the pad estimator's ground position
//! of the pad, in metres, while that stays within [`signals::DEAD_RECKONING_MAX_SIGMA_M`] (or,
//! before the height is learnt, toward its direction while that stays within
//! [`signals::DEAD_RECKONING_MAX_SIGMA_DEG`]). The detection the policy reads
//! is the pad estimator's estimate for now when there is one (`crate::estimate`), not the frame's
//! direction at its capture.
//!
//! A pad that moves (a car roof, a boat deck; SPEC's pads lie still): while the pad estimator
//! is sure of the pad's velocity, every state from Aim Camera to Commit, and Zoom Out and Ascent
//! after losing it, flies with the pad ([`signals::follow`]): the table's velocity becomes the
//! velocity relative to the pad, clamped as before, and the pad's velocity is added, the sum
//! bounded by `clamps.horizontal_mps`; the pad's part changes at [`signals::FOLLOW_ACCEL_MPS2`].
//! Descent commits only while the aircraft moves with the pad (`thresholds.matched_mps`,
//! [`guards::matched`]), and Commit goes on following it (the flight controller's landing
//! holds its position over the ground, not over the pad). Approach's forward speed is taken at
//! the pad's forward share, `cos(phi)`, so a pad that drove abeam is not flown past. And Aim
//! Camera repeats its last relative move while it waits for a frame captured after it (the loop
//! sends a command only when it changes): SPEC's Hold there is a speed of zero that stopped the
//! gimbal short of each move, and a moving pad drove out of the frame while it crept after it.
//! And while the detection is the pad estimator's estimate for now, Aim Camera tracks it in
//! speed mode as Aim Drone does instead of moving once per frame: the estimate is already
//! carried through the live view's latency and the gimbal's motion, and a move that waits for
//! a frame captured after it lost a car at 5 m/s out of the zoom frame before its second move.
//!
//! # Layout
//! - [`params`]: every threshold, gain, clamp, timeout and zoom band, with units and defaults.
//! - `machine`: the states (an enum with per-state data) and the transition table.
//! - [`guards`]: the predicates of the transitions (`aimed`, `above_pad`, ...) and the commit
//!   condition's per-sensor areas ([`CommitPoints`]).
//! - `signals`: the control-signal table and the clamps.
//! - [`zoom`]: the zoom policies, stream switching and its hysteresis derivation.

pub mod guards;
mod machine;
pub mod params;
pub mod signals;
pub mod zoom;

#[cfg(test)]
mod tests;

pub use guards::{CommitPoints, Standoff};
pub use params::PolicyParams;
pub use zoom::{FrameEdges, SwitchPoints, ZoomPolicy};

use crate::camera::CameraRig;
use crate::command::{Command, GimbalCommand, Velocity};
use crate::mode::Mode;
use crate::observation::{Observation, PadDetection};
use crate::pad::PadLayout;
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
    commit: CommitPoints,
    /// The pad mirrors the drone's heat ([`PadLayout::reflects_drone_heat`]).
    reflecting_pad: bool,
    /// Where Horizontal Alignment and Descent hold it then (`reflecting_standoff_sides`).
    standoff: Option<Standoff>,
    /// The last velocity commanded and when: the next one changes from it at most at
    /// `clamps.accel_mps2`. Every inactive tick hovers, so a landing armed again ramps from
    /// zero.
    last_velocity: (Duration, Velocity),
    /// The part of it that follows a moving pad ([`signals::follow`]), slewed on its own at
    /// [`signals::FOLLOW_ACCEL_MPS2`].
    last_follow: Velocity,
    /// Yaw Alignment over a moving pad: when `psi` was last integrated, and its integral,
    /// deg s ([`YAW_INTEGRAL_TIME_S`]).
    yaw_integral: (Duration, f64),
}

/// Yaw Alignment over a pad the estimator reports moving adds `psi`'s integral over this time
/// constant to SPEC's proportional yaw rate: a pad that turns with its vehicle (6 deg/s on a
/// car driving a circle) otherwise stays `rate / gain` (6 deg) behind, never within `Theta_y`.
/// Not in SPEC (a pad lies still there, where the proportional law is kept).
pub const YAW_INTEGRAL_TIME_S: f64 = 4.0;

impl Policy {
    /// A policy in Idle for a pad that does not mirror the drone (SPEC §5 as written). The
    /// camera's sensors fix the stream switch points ([`SwitchPoints`]) and the commit
    /// condition's area on each sensor ([`CommitPoints`]).
    pub fn new(params: PolicyParams, camera: &CameraRig) -> Policy {
        Policy {
            zoom: ZoomControl::new(camera, params.zoom),
            commit: CommitPoints::derive(camera, &params.commit),
            params,
            state: State::Idle,
            reflecting_pad: false,
            standoff: None,
            last_velocity: (Duration::ZERO, Velocity::ZERO),
            last_follow: Velocity::ZERO,
            yaw_integral: (Duration::ZERO, 0.0),
        }
    }

    /// A policy in Idle for landing on `pad`.
    ///
    /// # A pad that mirrors the drone's heat (SPEC §4, a departure from SPEC §5)
    /// A flat mirror shows the drone's warm body (radius `R`, height `h`) as seen from `2h`:
    /// on the pad a disc of radius `R / 2` under the drone, the same share of the pad at every
    /// height, blurred by the pad's roughness in proportion to `h`, so it sharpens as the drone
    /// descends. Where Descent holds the pad (within `Theta_h` of nadir) it covers the tag's
    /// centre, and below some height (set by roughness and temperatures, unknown to alight) the
    /// tag cannot be decoded near nadir: SPEC §4's "occludes the tag when the drone is low and
    /// centred above it (seen at 13 m, 10 m, 7 m)". So on such a pad
    /// ([`PadLayout::reflects_drone_heat`]):
    /// - Descent, pad lost with the last detection within `Theta_h` of nadir -> Commit, lost
    ///   wider (Descent corrects a pad that drifted wider without leaving) -> Ascent, which blurs the
    ///   reflection and aligns again (SPEC: Zoom Out 2, then Ascent, which finds the pad again
    ///   higher up and loses it again on the way down, until the battery runs out). The handover
    ///   height is then where the tag vanished, not `S_max`'s: the flight-tested code's IR commit
    ///   at 10.9 m (see [`CommitPoints`]) was above it by accident of the IR field of view.
    /// - Horizontal Alignment, pad lost with the last detection within `Theta_a` of nadir ->
    ///   Ascent (SPEC: Zoom Out 1, which on IR cannot zoom and only hovers under the
    ///   reflection); Ascent finds the pad again once the reflection blurs, and SPEC's rule 6
    ///   resumes Horizontal Alignment.
    /// - Horizontal Alignment and Descent hold it beside nadir on IR, clear of the reflection
    ///   ([`Standoff`], `reflecting_standoff_sides`), so that it stays readable down to the
    ///   commit condition's height instead of vanishing about 10 m up; "aligned" and the
    ///   descent cone are then read around the standoff's point, and Commit slides over the
    ///   pad. The two rules above remain for a pad lost anyway.
    pub fn for_pad(params: PolicyParams, camera: &CameraRig, pad: &PadLayout) -> Policy {
        let reflecting_pad = pad.reflects_drone_heat();
        Policy {
            reflecting_pad,
            standoff: reflecting_pad
                .then(|| Standoff::derive(camera, params.thresholds.reflecting_standoff_sides))
                .flatten(),
            ..Policy::new(params, camera)
        }
    }

    /// Whether the policy lands on a pad that mirrors the drone's heat (see [`Policy::for_pad`]).
    pub fn for_reflecting_pad(&self) -> bool {
        self.reflecting_pad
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

    /// The commit condition's area threshold on each sensor, derived from the camera.
    pub fn commit_points(&self) -> CommitPoints {
        self.commit
    }

    pub fn params(&self) -> &PolicyParams {
        &self.params
    }

    /// Arming: Static Search, with nothing carried over from an earlier flight (the velocity
    /// ramps from zero from this tick, no stream switch is held off, no yaw integral). So a
    /// flight depends only on the parameters, the camera, the pad and what the policy is given
    /// from its arming tick on, and `alight replay` reproduces a recorded flight from its log
    /// with a fresh policy.
    fn start_flight(&mut self, now: Duration) {
        self.state = State::StaticSearch { since: now };
        self.last_velocity = (now, Velocity::ZERO);
        self.last_follow = Velocity::ZERO;
        self.yaw_integral = (now, 0.0);
        self.zoom.forget_flight();
    }

    /// Hover in `mode`: zero velocity at once, zoom stopped.
    fn hover(&mut self, mode: Mode, now: Duration) -> Command {
        self.zoom.note_stopped();
        self.last_velocity = (now, Velocity::ZERO);
        self.last_follow = Velocity::ZERO;
        Command::hover(mode)
    }

    /// The integral part of Yaw Alignment's yaw rate over a moving pad ([`YAW_INTEGRAL_TIME_S`]),
    /// deg/s; zero elsewhere, where the integral is forgotten. Bounded to the yaw clamp.
    fn yaw_integral_term(&mut self, det: Option<&PadDetection>, now: Duration) -> f64 {
        let measured = match self.state {
            State::YawAlignment { gimbal_down_at, .. } => det.filter(|d| {
                machine::psi_measured(gimbal_down_at, d)
                    && d.psi_deg.is_finite()
                    && d.pad_velocity.is_some_and(|w| w.moving)
            }),
            _ => None,
        };
        let Some(d) = measured else {
            self.yaw_integral = (now, 0.0);
            return 0.0;
        };
        let (then, sum) = self.yaw_integral;
        let dt = now.saturating_sub(then).as_secs_f64().min(0.2);
        let gain = self.params.gains.yaw_alignment_dps_per_deg;
        let limit = self
            .params
            .clamps
            .yaw_rate_dps
            .max
            .max(-self.params.clamps.yaw_rate_dps.min);
        let bound = limit * YAW_INTEGRAL_TIME_S / gain;
        let sum = (sum + d.psi_deg * dt).clamp(-bound, bound);
        self.yaw_integral = (now, sum);
        gain * sum / YAW_INTEGRAL_TIME_S
    }

    /// One control tick: transition, then the new state's command. `now` is the loop's clock
    /// (any epoch; it must not run backwards, and detections are stamped on the same clock).
    pub fn step(&mut self, obs: &Observation, now: Duration) -> Command {
        if obs.abort_requested {
            self.state = State::Aborted;
            return self.hover(Mode::Aborted, now);
        }
        if obs.inputs_stale {
            return self.hover(self.mode(), now);
        }
        let before = self.state;
        let det = guards::present_detection(obs, now, &self.params.timeouts);
        if obs.arm_requested && !before.mode().is_active() {
            self.start_flight(now);
        } else {
            self.state.observe(obs, now, &self.params);
            let rules = machine::Rules {
                params: &self.params,
                commit: &self.commit,
                zoom: &self.zoom,
                reflecting_pad: self.reflecting_pad,
                standoff: self.standoff.as_ref(),
            };
            if let Some(next) = machine::next(&self.state, obs, det, now, &rules) {
                self.state = next;
            }
        }
        let mode = self.mode();
        if !mode.is_active() {
            return self.hover(mode, now);
        }
        let row = signals::signals(
            &self.state,
            obs,
            det,
            &self.params,
            &self.zoom,
            self.standoff.as_ref(),
        );
        if let State::AimCamera {
            moved_at,
            last_move,
            ..
        } = &mut self.state
        {
            match row.gimbal {
                GimbalCommand::RelativeAngle { .. } if *last_move != Some(row.gimbal) => {
                    *moved_at = Some(now);
                    *last_move = Some(row.gimbal);
                }
                // Tracking moves the gimbal on every tick and is not repeated: a relative move
                // after it waits for a frame captured after it.
                GimbalCommand::Speed { .. } => {
                    *moved_at = Some(now);
                    *last_move = None;
                }
                _ => {}
            }
        }
        let mut row = row;
        row.velocity.yaw_rate_dps += self.yaw_integral_term(det, now);
        let (zoom, stream) = self.zoom.decide(row.zoom, obs, det, now);
        let clamps = &self.params.clamps;
        let (then, last) = self.last_velocity;
        let dt = now.saturating_sub(then);
        let follow = signals::slew(
            self.last_follow,
            signals::follow(
                &self.state,
                obs,
                det,
                self.last_follow != Velocity::ZERO,
                now,
            ),
            signals::FOLLOW_ACCEL_MPS2,
            dt,
        );
        let relative = Velocity {
            forward_mps: last.forward_mps - self.last_follow.forward_mps,
            right_mps: last.right_mps - self.last_follow.right_mps,
            ..last
        };
        let velocity = signals::with_pad(
            signals::slew(
                relative,
                signals::clamp(row.velocity, clamps),
                clamps.accel_mps2,
                dt,
            ),
            follow,
            clamps,
        );
        self.last_velocity = (now, velocity);
        self.last_follow = follow;
        Command {
            mode,
            velocity,
            gimbal: row.gimbal,
            zoom,
            stream,
            land: mode == Mode::Commit && before.mode() != Mode::Commit,
            authority: true,
        }
    }
}
