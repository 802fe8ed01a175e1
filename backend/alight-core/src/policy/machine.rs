//! The states and the transition table (SPEC §5 rules 1-6), in one exhaustive `match`.
//!
//! Every state that times out or dwells carries its entry time, so timers reset by construction.
//! Within a state the rules are checked in SPEC's order and the first that holds wins:
//! 1 Commit and on the ground, 2 timeouts, 3 pad lost, 4 objective lost, 5 objective reached,
//! 6 pad present. Arm and abort requests are operator transitions handled before the table
//! (see [`super::Policy::step`]).

use crate::camera::Sensor;
use crate::command::GimbalCommand;
use crate::mode::Mode;
use crate::observation::{Observation, PadDetection};
use crate::policy::guards::{
    above_pad, aimed, commit_condition, drone_aimed, gimbal_down, horizontally_aligned,
    last_seen_above_pad, last_seen_aligned, matched, yaw_aligned, CommitPoints, Standoff,
};
use crate::policy::params::PolicyParams;
use crate::policy::zoom::ZoomControl;
use std::time::Duration;

/// The policy's state, with the data each state needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum State {
    Idle,
    StaticSearch {
        since: Duration,
    },
    SearchDown {
        since: Duration,
    },
    SearchUp {
        since: Duration,
    },
    AimCamera {
        since: Duration,
        /// When the gimbal was last moved (a relative move issued, or a tracking tick): only a
        /// frame's own detection captured after it may issue the next relative move (a frame
        /// from before the move would double the correction).
        moved_at: Option<Duration>,
        /// That move, repeated while waiting for such a detection: the loop sends a command
        /// only when it changes, and a Hold sent now would stop the gimbal short of the move
        /// (a relative move takes the gimbal a while; Hold is a speed of zero).
        last_move: Option<GimbalCommand>,
    },
    AimDrone {
        since: Duration,
    },
    Approach {
        since: Duration,
    },
    YawAlignment {
        since: Duration,
        /// When the gimbal was first seen down in this state: `psi` is only meaningful in a
        /// frame captured with the gimbal down and centred (SPEC §3).
        gimbal_down_at: Option<Duration>,
    },
    HorizontalAlignment {
        since: Duration,
    },
    Descent {
        since: Duration,
    },
    Commit {
        since: Duration,
    },
    Landed,
    ZoomOut1 {
        since: Duration,
        /// The state the pad was lost in, resumed when it is seen again.
        resume: Resume,
    },
    ZoomOut2 {
        since: Duration,
    },
    Ascent {
        since: Duration,
    },
    Aborted,
}

/// The tracked states Zoom Out 1 can return to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Resume {
    AimCamera,
    AimDrone,
    Approach,
    YawAlignment,
    HorizontalAlignment,
}

impl Resume {
    /// Enter the remembered state afresh at `now`.
    fn enter(self, now: Duration) -> State {
        match self {
            Resume::AimCamera => State::AimCamera {
                since: now,
                moved_at: None,
                last_move: None,
            },
            Resume::AimDrone => State::AimDrone { since: now },
            Resume::Approach => State::Approach { since: now },
            Resume::YawAlignment => State::YawAlignment {
                since: now,
                gimbal_down_at: None,
            },
            Resume::HorizontalAlignment => State::HorizontalAlignment { since: now },
        }
    }
}

impl State {
    pub(crate) fn mode(&self) -> Mode {
        match self {
            State::Idle => Mode::Idle,
            State::StaticSearch { .. } => Mode::StaticSearch,
            State::SearchDown { .. } => Mode::SearchDown,
            State::SearchUp { .. } => Mode::SearchUp,
            State::AimCamera { .. } => Mode::AimCamera,
            State::AimDrone { .. } => Mode::AimDrone,
            State::Approach { .. } => Mode::Approach,
            State::YawAlignment { .. } => Mode::YawAlignment,
            State::HorizontalAlignment { .. } => Mode::HorizontalAlignment,
            State::Descent { .. } => Mode::Descent,
            State::Commit { .. } => Mode::Commit,
            State::Landed => Mode::Landed,
            State::ZoomOut1 { .. } => Mode::ZoomOut1,
            State::ZoomOut2 { .. } => Mode::ZoomOut2,
            State::Ascent { .. } => Mode::Ascent,
            State::Aborted => Mode::Aborted,
        }
    }

    /// When the current state was entered (none for Idle, Landed, Aborted).
    pub(crate) fn since(&self) -> Option<Duration> {
        match *self {
            State::Idle | State::Landed | State::Aborted => None,
            State::StaticSearch { since }
            | State::SearchDown { since }
            | State::SearchUp { since }
            | State::AimCamera { since, .. }
            | State::AimDrone { since }
            | State::Approach { since }
            | State::YawAlignment { since, .. }
            | State::HorizontalAlignment { since }
            | State::Descent { since }
            | State::Commit { since }
            | State::ZoomOut1 { since, .. }
            | State::ZoomOut2 { since }
            | State::Ascent { since } => Some(since),
        }
    }

    /// Record facts a state remembers from its inputs before the table runs: Yaw Alignment
    /// notes when the gimbal first reports down.
    pub(crate) fn observe(&mut self, obs: &Observation, now: Duration, params: &PolicyParams) {
        if let State::YawAlignment { gimbal_down_at, .. } = self {
            if gimbal_down_at.is_none() && gimbal_down(&obs.gimbal, &params.thresholds) {
                *gimbal_down_at = Some(now);
            }
        }
    }
}

/// A moving pad was lost through a lens that cannot widen the view (wide, IR): Zoom Out would
/// only wait, hovering where the pad was, while the pad drives on. The pad was last seen
/// through the streaming sensor (one last seen on another was lost in the stream's switch,
/// not by the view), and the estimator was sure it moved. A still pad keeps SPEC's recoveries.
pub(crate) fn moving_out_of_fixed_lens(obs: &Observation) -> bool {
    matches!(obs.sensor, Some(Sensor::Wide | Sensor::Ir))
        && obs.detection.as_ref().is_some_and(|d| {
            Some(d.sensor) == obs.sensor && d.pad_velocity.is_some_and(|w| w.moving)
        })
}

/// Whether `d` was captured with the gimbal down, given when it was first seen down.
pub(crate) fn psi_measured(gimbal_down_at: Option<Duration>, d: &PadDetection) -> bool {
    gimbal_down_at.is_some_and(|t| d.captured_at >= t)
}

/// Whether `d` was captured after the last Aim Camera gimbal move (or no move was made yet):
/// only such a frame may issue the next move, once.
pub(crate) fn captured_after_move(moved_at: Option<Duration>, d: &PadDetection) -> bool {
    match moved_at {
        Some(t) => d.captured_at > t,
        None => true,
    }
}

/// What the table reads besides the state and this tick's inputs: the parameters and what the
/// policy derived from them and the camera.
pub(crate) struct Rules<'a> {
    pub params: &'a PolicyParams,
    /// `params.commit` carried to each sensor ([`CommitPoints`]).
    pub commit: &'a CommitPoints,
    /// Whether the gimbal may turn down over the pad ([`ZoomControl::may_turn_down`]).
    pub zoom: &'a ZoomControl,
    /// The pad mirrors the drone's heat (see [`super::Policy::for_pad`] for the two rules that
    /// changes).
    pub reflecting_pad: bool,
    /// Where Horizontal Alignment and Descent hold a reflecting pad; none: at nadir.
    pub standoff: Option<&'a Standoff>,
}

/// The state after this tick's table, or `None` to stay. `det` is the present detection.
pub(crate) fn next(
    state: &State,
    obs: &Observation,
    det: Option<&PadDetection>,
    now: Duration,
    rules: &Rules,
) -> Option<State> {
    let Rules {
        params: p,
        commit,
        zoom,
        reflecting_pad,
        standoff,
    } = *rules;
    let t = &p.timeouts;
    let th = &p.thresholds;
    let timed_out = |since: Duration, limit: Duration| now.saturating_sub(since) >= limit;
    // A state that waits to see the pad gives up once the detector has examined `limit` of
    // frames captured since it began, not `limit` of the clock: the stream's latency and the
    // detector's own time (about 0.8 s on the Pi) would otherwise eat a 2 s Static Search. A
    // detector that stops examining frames still times the state out, `detection_max_age`
    // late.
    let looked_for = |since: Duration, limit: Duration| {
        obs.examined_until
            .is_some_and(|e| e.saturating_sub(since) >= limit)
            || timed_out(since, limit + t.detection_max_age)
    };
    let lost = |resume: Resume| {
        det.is_none()
            .then_some(State::ZoomOut1 { since: now, resume })
    };
    let aim_camera = State::AimCamera {
        since: now,
        moved_at: None,
        last_move: None,
    };
    let horizontal = State::HorizontalAlignment { since: now };
    match *state {
        // Left only by the operator's arm or abort, handled before the table.
        State::Idle | State::Landed | State::Aborted => None,
        State::StaticSearch { since } => {
            if looked_for(since, t.static_search) {
                Some(State::SearchDown { since: now })
            } else {
                det.map(|_| aim_camera)
            }
        }
        State::SearchDown { since } => {
            if timed_out(since, t.search_down) {
                Some(State::SearchUp { since: now })
            } else {
                det.map(|_| aim_camera)
            }
        }
        State::SearchUp { since } => {
            if timed_out(since, t.search_up) {
                Some(State::SearchDown { since: now })
            } else {
                det.map(|_| aim_camera)
            }
        }
        State::AimCamera { since, .. } => lost(Resume::AimCamera).or_else(|| {
            let dwelt = timed_out(since, t.aim_camera_min_dwell);
            det.filter(|d| dwelt && aimed(d, th))
                .map(|_| State::AimDrone { since: now })
        }),
        State::AimDrone { .. } => lost(Resume::AimDrone).or_else(|| {
            det.filter(|d| drone_aimed(d, th))
                .map(|_| State::Approach { since: now })
        }),
        // Above the pad, and the pad will stay in a readable frame once the gimbal turns down.
        State::Approach { .. } => lost(Resume::Approach).or_else(|| {
            det.filter(|d| above_pad(d, th) && zoom.may_turn_down(obs, d))
                .map(|_| State::YawAlignment {
                    since: now,
                    gimbal_down_at: None,
                })
        }),
        State::YawAlignment { gimbal_down_at, .. } => lost(Resume::YawAlignment).or_else(|| {
            det.filter(|d| psi_measured(gimbal_down_at, d) && yaw_aligned(d, th))
                .map(|_| horizontal)
        }),
        // Climb rather than zoom out: a reflecting pad lost above it is under the drone's own
        // reflection, which climbing blurs; a moving pad lost through a lens that cannot widen
        // is climbed after, which widens the view as zooming out would and flies with the pad
        // (not in SPEC, whose pad is still).
        State::HorizontalAlignment { .. }
            if det.is_none()
                && (reflecting_pad && last_seen_above_pad(obs, th)
                    || moving_out_of_fixed_lens(obs)) =>
        {
            Some(State::Ascent { since: now })
        }
        State::HorizontalAlignment { .. } => lost(Resume::HorizontalAlignment).or_else(|| {
            det.filter(|d| {
                horizontally_aligned(d, &obs.gimbal, th, standoff) && zoom.pad_in_frame(d)
            })
            .map(|_| State::Descent { since: now })
        }),
        State::Descent { .. } => match det {
            // Aligned over a reflecting pad, it is lost under the drone's own reflection, which
            // only sharpens lower: hand over here (Zoom Out 2 and Ascent would lose it again at
            // this height, for ever). Only when it was last seen within Theta_h: the descent
            // cone lets the pad drift wider, and a handover there lands that far off; climb
            // instead, which blurs the reflection, and align again.
            None if reflecting_pad && last_seen_aligned(obs, th, standoff) => {
                Some(State::Commit { since: now })
            }
            None if reflecting_pad || moving_out_of_fixed_lens(obs) => {
                Some(State::Ascent { since: now })
            }
            None => Some(State::ZoomOut2 { since: now }),
            Some(d)
                if horizontally_aligned(d, &obs.gimbal, th, standoff)
                    && commit_condition(d, commit)
                    && matched(d, th) =>
            {
                Some(State::Commit { since: now })
            }
            // Off the cone it holds its height and corrects ([`guards::sink_share`]); it leaves
            // only where the detector may soon lose the pad, or the gimbal left nadir.
            Some(d) if !gimbal_down(&obs.gimbal, th) || !zoom.pad_in_frame(d) => Some(horizontal),
            Some(_) => None,
        },
        // Commit never leaves on loss: the flight controller is landing.
        State::Commit { .. } => obs.on_ground.then_some(State::Landed),
        State::ZoomOut1 { since, resume } => {
            if looked_for(since, t.zoom_out_1) {
                Some(State::StaticSearch { since: now })
            } else {
                det.map(|_| resume.enter(now))
            }
        }
        State::ZoomOut2 { since } => {
            if timed_out(since, t.zoom_out_2) {
                Some(State::Ascent { since: now })
            } else {
                det.map(|_| horizontal)
            }
        }
        State::Ascent { since } => {
            if timed_out(since, t.ascent) {
                Some(State::StaticSearch { since: now })
            } else {
                det.map(|_| horizontal)
            }
        }
    }
}
