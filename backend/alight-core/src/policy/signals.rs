//! The control-signal table (SPEC §5): per state, the velocity, gimbal and zoom policy, with the
//! gains from [`Gains`]; then the clamps of [`Clamps`], applied to every velocity the table
//! produces.

use crate::command::{GimbalCommand, Velocity};
use crate::estimate::MAX_THETA_DEG;
use crate::geometry::OffsetAngles;
use crate::observation::{GroundVelocity, Observation, PadDetection};
use crate::policy::guards::{held_offset, sink_share, Standoff};
use crate::policy::machine::{captured_after_move, psi_measured, State};
use crate::policy::params::{Clamps, Gains, PolicyParams};
use crate::policy::zoom::{ZoomControl, ZoomPolicy};
use std::time::Duration;

/// One row of the table, before clamping and zoom control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Signals {
    pub velocity: Velocity,
    pub gimbal: GimbalCommand,
    pub zoom: ZoomPolicy,
}

impl Signals {
    fn still(gimbal: GimbalCommand, zoom: ZoomPolicy) -> Signals {
        Signals {
            velocity: Velocity::ZERO,
            gimbal,
            zoom,
        }
    }
}

/// The table row of `state`. `det` is the present detection (every tracked state has one: the
/// table moves a state without it to Zoom Out before this runs; should one be missing anyway the
/// row degrades to zero motion with the gimbal held). `zoom` tells whether the pad will be in
/// the frame when the gimbal turns down.
pub(crate) fn signals(
    state: &State,
    obs: &Observation,
    det: Option<&PadDetection>,
    p: &PolicyParams,
    zoom: &ZoomControl,
    standoff: Option<&Standoff>,
) -> Signals {
    let g = &p.gains;
    let zero = Velocity::ZERO;
    // Toward where the pad is held, at `per_deg` (bounded with the height: [`per_degree`]).
    let hold = |d: &PadDetection, per_deg: f64| {
        toward(held_offset(d, standoff), per_degree(per_deg, g, d))
    };
    let hold_if_lost = |s: Signals| match det {
        Some(_) => s,
        None => Signals::still(GimbalCommand::Hold, s.zoom),
    };
    match *state {
        State::Idle | State::Landed | State::Aborted => {
            Signals::still(GimbalCommand::Hold, ZoomPolicy::None)
        }
        State::StaticSearch { .. } => Signals::still(GimbalCommand::Hold, ZoomPolicy::None),
        State::SearchDown { .. } => Signals {
            velocity: Velocity {
                yaw_rate_dps: g.search_yaw_dps,
                ..zero
            },
            gimbal: search_tilt(obs, p, -1.0),
            zoom: ZoomPolicy::None,
        },
        State::SearchUp { .. } => Signals {
            velocity: Velocity {
                yaw_rate_dps: g.search_yaw_dps,
                ..zero
            },
            gimbal: search_tilt(obs, p, 1.0),
            zoom: ZoomPolicy::None,
        },
        State::AimCamera {
            moved_at,
            last_move,
            ..
        } => {
            let gimbal = match det {
                // The pad estimator's direction of now (latency and the gimbal's own motion
                // already accounted for): track it in speed mode, as Aim Drone does. Not in
                // SPEC, whose relative move (below) waits for a frame captured after the last
                // one: about 1.5 s with the live view's latency and the detector's rate, in
                // which a car driving off at 5 m/s 30 m away turns 13 deg and leaves the frame
                // before the second move.
                Some(d) if d.estimate_sigma_deg.is_some() => track(det, g),
                Some(d) if captured_after_move(moved_at, d) => {
                    finite_gimbal(GimbalCommand::RelativeAngle {
                        pan_deg: g.aim_camera * d.offset.phi_u_deg,
                        tilt_deg: g.aim_camera * d.offset.theta_v_deg,
                    })
                }
                _ => last_move.unwrap_or(GimbalCommand::Hold),
            };
            Signals::still(gimbal, ZoomPolicy::Auto)
        }
        State::AimDrone { .. } => hold_if_lost(Signals {
            velocity: Velocity {
                yaw_rate_dps: det.map_or(0.0, |d| g.aim_drone_yaw_dps_per_deg * d.phi_deg),
                ..zero
            },
            gimbal: track(det, g),
            zoom: ZoomPolicy::Auto,
        }),
        State::Approach { .. } => hold_if_lost(Signals {
            velocity: det.map_or(zero, |d| Velocity {
                forward_mps: approach_forward(d, g),
                right_mps: g.approach_right_mps * d.phi_deg.to_radians().sin(),
                ..zero
            }),
            gimbal: track(det, g),
            zoom: ZoomPolicy::Auto,
        }),
        // Before the gimbal turns down, zoom out (still tracking) until the pad will be inside
        // the frame it turns to; hold the zoom while it turns (the pad moves across the frame).
        State::YawAlignment {
            gimbal_down_at: None,
            ..
        } => match det {
            Some(d) if !zoom.nadir_in_frame(obs, d) => Signals {
                velocity: zero,
                gimbal: track(det, g),
                zoom: ZoomPolicy::Out,
            },
            _ => Signals::still(GimbalCommand::Down, ZoomPolicy::None),
        },
        // Yaw toward the pad's orientation and, unlike SPEC §5's row (no horizontal motion),
        // hold the pad under the aircraft as Horizontal Alignment does: gusts in strong wind
        // otherwise carry it out of a zoomed frame pointing down while the aircraft turns.
        State::YawAlignment { gimbal_down_at, .. } => Signals {
            velocity: det
                .filter(|d| psi_measured(gimbal_down_at, d))
                .map_or(zero, |d| Velocity {
                    yaw_rate_dps: g.yaw_alignment_dps_per_deg * d.psi_deg,
                    ..hold(d, g.horizontal_mps_per_deg)
                }),
            gimbal: GimbalCommand::Down,
            zoom: ZoomPolicy::Auto,
        },
        State::HorizontalAlignment { .. } => Signals {
            velocity: det.map_or(zero, |d| hold(d, g.horizontal_mps_per_deg)),
            gimbal: GimbalCommand::Down,
            zoom: ZoomPolicy::Auto,
        },
        State::Descent { .. } => Signals {
            velocity: det.map_or(zero, |d| Velocity {
                up_mps: -g.descent_mps * sink_share(d, &p.thresholds, standoff),
                ..hold(d, g.descent_horizontal_mps_per_deg)
            }),
            gimbal: GimbalCommand::Down,
            zoom: ZoomPolicy::Auto,
        },
        // The flight controller lands; keep correcting horizontally (most of the landing
        // error was made in the blind descent): toward the pad while it is in view, and after
        // it left the view (too large, or under the aircraft's own reflection) toward the pad
        // estimator's ground position of the pad, carried with the aircraft's motion; before
        // the estimator knows the height, toward its direction while that stays certain.
        State::Commit { .. } => Signals {
            velocity: Velocity {
                up_mps: -g.commit_descent_mps,
                ..match det {
                    Some(d) => toward(d.offset, per_degree(g.descent_horizontal_mps_per_deg, g, d)),
                    None => dead_reckoned(obs, g),
                }
            },
            gimbal: GimbalCommand::Down,
            zoom: ZoomPolicy::None,
        },
        State::ZoomOut1 { .. } | State::ZoomOut2 { .. } => {
            Signals::still(GimbalCommand::Hold, ZoomPolicy::Out)
        }
        State::Ascent { .. } => Signals {
            velocity: Velocity {
                up_mps: g.ascent_mps,
                ..zero
            },
            gimbal: GimbalCommand::Down,
            zoom: ZoomPolicy::None,
        },
    }
}

/// An estimate more uncertain than this, degrees (1 sigma), no longer steers the landing once
/// the pad has left the view.
pub const DEAD_RECKONING_MAX_SIGMA_DEG: f64 = 3.0;

/// A ground position more uncertain than this, m (1 sigma: about the pad's own size), no longer
/// steers the landing once the pad has left the view.
pub const DEAD_RECKONING_MAX_SIGMA_M: f64 = 1.0;

/// Horizontal speed that moves a pad seen `offset` off the camera axis (pointing down) to the
/// axis, at `gain` m/s per degree.
fn toward(offset: OffsetAngles, gain: f64) -> Velocity {
    Velocity {
        forward_mps: gain * offset.theta_v_deg,
        right_mps: gain * offset.phi_u_deg,
        ..Velocity::ZERO
    }
}

/// m/s per degree of offset: SPEC's `per_deg`, once the pad estimator knows the height `h` (a
/// degree of offset near nadir is `h` times 0.017 m there) bounded to between
/// [`Gains::ground_mps_per_m`] and [`Gains::max_ground_mps_per_m`] per metre of ground: raised
/// high up, so that the loop does not weaken with height, and lowered near the ground, where
/// the per-degree gain would ring against the live view's latency. Between the heights where
/// they agree (11 m and 5.7 m with 0.10 m/s per deg) the per-degree gain steers as in SPEC.
fn per_degree(per_deg: f64, g: &Gains, d: &PadDetection) -> f64 {
    known_height(d).map_or(per_deg, |h| {
        let per_deg_of = |per_m: f64| per_m * h.to_radians();
        per_deg
            .max(per_deg_of(g.ground_mps_per_m))
            .min(per_deg_of(g.max_ground_mps_per_m))
    })
}

/// The pad estimator's height above the pad, when it has learnt a usable one.
fn known_height(d: &PadDetection) -> Option<f64> {
    d.height_m.filter(|h| h.is_finite() && *h > 0.0)
}

/// Approach's forward speed: SPEC's `approach_forward_mps * sin(theta)`, raised, once the pad
/// estimator knows the height `h`, to [`Gains::ground_mps_per_m`] per metre of the pad's ground
/// distance `h tan(theta)` (near the pad SPEC's law closes the distance by a factor e every
/// `h / 2.8` seconds: 53 s from 150 m up). The clamps bound both. Either is taken at the pad's
/// forward share, `cos(phi)` (not in SPEC, where Aim Drone leaves `phi` within 3 deg and it
/// stays there): a pad that drove abeam is not flown past, and one behind is flown back to.
fn approach_forward(d: &PadDetection, g: &Gains) -> f64 {
    let theta = d.theta_deg.to_radians();
    let spec = g.approach_forward_mps * theta.sin();
    let speed = match known_height(d) {
        Some(h) if d.theta_deg < MAX_THETA_DEG => spec.max(g.ground_mps_per_m * h * theta.tan()),
        _ => spec,
    };
    speed * d.phi_deg.to_radians().cos()
}

/// Horizontal speed toward the pad after it left the view: by the pad estimator's ground
/// position while that is certain enough ([`DEAD_RECKONING_MAX_SIGMA_M`]), at the same gain
/// whatever the height; before the estimator knows the height, by its direction while that is
/// ([`DEAD_RECKONING_MAX_SIGMA_DEG`]); otherwise none.
fn dead_reckoned(obs: &Observation, g: &Gains) -> Velocity {
    let Some(d) = obs.detection.as_ref() else {
        return Velocity::ZERO;
    };
    match (d.ground, d.estimate_sigma_deg) {
        (Some(at), _) if at.sigma_m <= DEAD_RECKONING_MAX_SIGMA_M => Velocity {
            forward_mps: g.commit_ground_mps_per_m * at.forward_m,
            right_mps: g.commit_ground_mps_per_m * at.right_m,
            ..Velocity::ZERO
        },
        (None, Some(sigma)) if sigma <= DEAD_RECKONING_MAX_SIGMA_DEG => {
            toward(d.offset, g.descent_horizontal_mps_per_deg)
        }
        _ => Velocity::ZERO,
    }
}

/// Search sweep: tilt at the search rate in `direction` (-1 toward nadir, +1 toward the
/// horizon) and hold once the axis reaches the sweep limit on that side.
fn search_tilt(obs: &Observation, p: &PolicyParams, direction: f64) -> GimbalCommand {
    let theta_g = obs.gimbal.theta_g_deg;
    let at_limit = if direction < 0.0 {
        theta_g <= p.search.min_theta_g_deg
    } else {
        theta_g >= p.search.max_theta_g_deg
    };
    if at_limit {
        GimbalCommand::Hold
    } else {
        GimbalCommand::Speed {
            pan_dps: 0.0,
            tilt_dps: direction * p.gains.search_tilt_dps,
        }
    }
}

/// Tracking gimbal (Aim Drone, Approach): speed mode proportional to the pad's offset.
fn track(det: Option<&PadDetection>, g: &Gains) -> GimbalCommand {
    match det {
        Some(d) => finite_gimbal(GimbalCommand::Speed {
            pan_dps: g.track_dps_per_deg * d.offset.phi_u_deg,
            tilt_dps: g.track_dps_per_deg * d.offset.theta_v_deg,
        }),
        None => GimbalCommand::Hold,
    }
}

/// A gimbal command computed from a non-finite measurement becomes Hold.
fn finite_gimbal(cmd: GimbalCommand) -> GimbalCommand {
    let finite = match cmd {
        GimbalCommand::Speed { pan_dps, tilt_dps } => pan_dps.is_finite() && tilt_dps.is_finite(),
        GimbalCommand::RelativeAngle { pan_deg, tilt_deg } => {
            pan_deg.is_finite() && tilt_deg.is_finite()
        }
        GimbalCommand::Hold | GimbalCommand::Down => true,
    };
    if finite {
        cmd
    } else {
        GimbalCommand::Hold
    }
}

/// The pad's own velocity, along the heading of now, for a state that flies with it: every
/// state that tracks the pad (Aim Camera to Commit) and the recoveries from its loss above it
/// (Zoom Out, Ascent: the pad drives on while it is looked for), while the pad estimator is
/// sure the pad moves. The searches go on flying with a pad that was being followed
/// (`following`: the last tick's command followed it) for [`SEARCH_FOLLOW`] after its last
/// detection: a boat's deck lost under the aircraft is looked for where it went, not where it
/// was; after that, and for a pad not followed before the search, they hover. Not in SPEC (a
/// pad lies still there).
pub(crate) fn follow(
    state: &State,
    obs: &Observation,
    det: Option<&PadDetection>,
    following: bool,
    now: Duration,
) -> Velocity {
    let tracked = match state {
        State::Idle | State::Landed | State::Aborted => return Velocity::ZERO,
        State::StaticSearch { .. } | State::SearchDown { .. } | State::SearchUp { .. } => obs
            .detection
            .as_ref()
            .filter(|d| following && now.saturating_sub(d.captured_at) <= SEARCH_FOLLOW),
        _ => det.or(obs.detection.as_ref()),
    };
    let Some(w) = tracked.and_then(|d| d.pad_velocity) else {
        return Velocity::ZERO;
    };
    let share = follow_share(&w);
    if !(share > 0.0 && w.forward_mps.is_finite() && w.right_mps.is_finite()) {
        return Velocity::ZERO;
    }
    Velocity {
        forward_mps: share * w.forward_mps,
        right_mps: share * w.right_mps,
        ..Velocity::ZERO
    }
}

/// How much of the pad's estimated velocity is flown: none while the speed is within
/// [`FOLLOW_FROM_SIGMAS`] of its uncertainty (a pad that lies still is estimated moving at
/// about its uncertainty, and that noise is not flown), all of it from one sigma more, in
/// between in proportion; none below [`crate::estimate::MOVING_MIN_SPEED_MPS`].
fn follow_share(w: &GroundVelocity) -> f64 {
    let speed = w.forward_mps.hypot(w.right_mps);
    if speed.is_nan() || speed < crate::estimate::MOVING_MIN_SPEED_MPS {
        return 0.0;
    }
    if w.sigma_mps <= 0.0 {
        return 1.0;
    }
    (speed / w.sigma_mps - FOLLOW_FROM_SIGMAS).clamp(0.0, 1.0)
}

/// How long after a followed pad's last detection the searches still fly with it
/// ([`follow`]): Zoom Out 1 (5 s), Static Search (2 s) and one sweep down and up (20 s); then
/// the aircraft hovers, so that a pad gone for good is not chased on a stale velocity.
pub const SEARCH_FOLLOW: Duration = Duration::from_secs(30);

/// The pad's velocity is flown from this many sigmas of its estimate ([`follow_share`]).
pub const FOLLOW_FROM_SIGMAS: f64 = 2.0;

/// The most the pad-following part of a command changes per second, m/s² (the rest changes
/// at most at `clamps.accel_mps2`). Faster than the corrections: after a hover (stale frames
/// during a stream switch) the aircraft must catch up with a pad that drove on, or lose it;
/// 3 m/s² tilts it about 17 deg for a second.
pub const FOLLOW_ACCEL_MPS2: f64 = 3.0;

/// `relative` (already clamped) flown on top of the pad's velocity `pad`, the horizontal sum
/// scaled back to at most `clamps.horizontal_mps` over the ground.
pub(crate) fn with_pad(relative: Velocity, pad: Velocity, c: &Clamps) -> Velocity {
    let (f, r) = (
        relative.forward_mps + pad.forward_mps,
        relative.right_mps + pad.right_mps,
    );
    let h = f.hypot(r);
    let scale = if h > c.horizontal_mps {
        c.horizontal_mps / h
    } else {
        1.0
    };
    Velocity {
        forward_mps: f * scale,
        right_mps: r * scale,
        ..relative
    }
}

/// Move `from` toward `to` by at most `accel_mps2 * dt` on each speed axis (the yaw rate is not
/// limited: its clamp is small).
pub(crate) fn slew(from: Velocity, to: Velocity, accel_mps2: f64, dt: Duration) -> Velocity {
    let step = accel_mps2 * dt.as_secs_f64();
    let toward = |a: f64, b: f64| a + (b - a).clamp(-step, step);
    Velocity {
        forward_mps: toward(from.forward_mps, to.forward_mps),
        right_mps: toward(from.right_mps, to.right_mps),
        up_mps: toward(from.up_mps, to.up_mps),
        yaw_rate_dps: to.yaw_rate_dps,
    }
}

/// Clamp every axis into its limits (NaN becomes 0 first).
pub(crate) fn clamp(v: Velocity, c: &Clamps) -> Velocity {
    Velocity {
        forward_mps: c.forward_mps.clamp(v.forward_mps),
        right_mps: c.right_mps.clamp(v.right_mps),
        up_mps: c.up_mps.clamp(v.up_mps),
        yaw_rate_dps: c.yaw_rate_dps.clamp(v.yaw_rate_dps),
    }
}
