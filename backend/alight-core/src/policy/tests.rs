//! Table-driven tests of the policy: (state, observation, time) -> (state, command).

use super::machine::{Resume, State};
use super::*;
use crate::camera::tests::h20t;
use crate::camera::Sensor;
use crate::command::{StreamSwitch, Velocity, ZoomAction};
use crate::geometry::{GimbalAngles, OffsetAngles};
use crate::observation::{GroundOffset, GroundVelocity, PadDetection};

fn s(secs: f64) -> Duration {
    Duration::from_secs_f64(secs)
}

/// A detection captured at `at` with the given angles; zoom sensor at Z = 5, small pad.
#[derive(Clone, Copy)]
struct Det {
    at: f64,
    phi_u: f64,
    theta_v: f64,
    phi: f64,
    theta: f64,
    psi: f64,
    area: f64,
    sensor: Sensor,
    zoom: f64,
    estimate_sigma: Option<f64>,
    ground: Option<GroundOffset>,
    height: Option<f64>,
    pad_velocity: Option<GroundVelocity>,
}

impl Det {
    fn at(at: f64) -> Det {
        Det {
            at,
            phi_u: 10.0,
            theta_v: 10.0,
            phi: 20.0,
            theta: 40.0,
            psi: 20.0,
            area: 0.01,
            sensor: Sensor::Zoom,
            zoom: 5.0,
            estimate_sigma: None,
            ground: None,
            height: None,
            pad_velocity: None,
        }
    }
    /// The pad estimator's velocity of the pad (forward, right; m/s), sure it moves, and the
    /// aircraft's speed relative to it.
    fn moving_at(self, forward_mps: f64, right_mps: f64, relative_speed_mps: f64) -> Det {
        Det {
            pad_velocity: Some(GroundVelocity {
                forward_mps,
                right_mps,
                sigma_mps: 0.05,
                moving: true,
                relative_speed_mps,
            }),
            ..self
        }
    }
    /// The pad estimator's height above the pad, m.
    fn at_height(self, height_m: f64) -> Det {
        Det {
            height: Some(height_m),
            ..self
        }
    }
    /// The pad estimator's estimate, of this uncertainty (degrees).
    fn estimated(self, sigma_deg: f64) -> Det {
        Det {
            estimate_sigma: Some(sigma_deg),
            ..self
        }
    }
    /// The pad estimator's ground position of the pad (forward, right, sigma; m).
    fn on_ground_at(self, forward_m: f64, right_m: f64, sigma_m: f64) -> Det {
        Det {
            ground: Some(GroundOffset {
                forward_m,
                right_m,
                sigma_m,
            }),
            ..self
        }
    }
    fn offset(self, phi_u: f64, theta_v: f64) -> Det {
        Det {
            phi_u,
            theta_v,
            ..self
        }
    }
    fn dir(self, phi: f64, theta: f64) -> Det {
        Det { phi, theta, ..self }
    }
    fn psi(self, psi: f64) -> Det {
        Det { psi, ..self }
    }
    fn area(self, area: f64) -> Det {
        Det { area, ..self }
    }
    fn on(self, sensor: Sensor, zoom: f64) -> Det {
        Det {
            sensor,
            zoom,
            ..self
        }
    }
    fn build(self) -> PadDetection {
        PadDetection {
            captured_at: s(self.at),
            sensor: self.sensor,
            zoom: self.zoom,
            center_px: [960.0, 540.0],
            corners_px: [[0.0; 2]; 4],
            area_fraction: self.area,
            psi_deg: self.psi,
            offset: OffsetAngles {
                phi_u_deg: self.phi_u,
                theta_v_deg: self.theta_v,
            },
            phi_deg: self.phi,
            theta_deg: self.theta,
            estimate_sigma_deg: self.estimate_sigma,
            ground: self.ground,
            height_m: self.height,
            pad_velocity: self.pad_velocity,
        }
    }
}

const TILTED: GimbalAngles = GimbalAngles {
    phi_g_deg: 0.0,
    theta_g_deg: 45.0,
};

/// Observation on the zoom sensor at Z = 5, gimbal tilted, optionally with a detection.
fn obs(det: Option<Det>) -> Observation {
    Observation {
        detection: det.map(Det::build),
        gimbal: TILTED,
        zoom: 5.0,
        sensor: Some(Sensor::Zoom),
        ..Observation::default()
    }
}

fn down(mut o: Observation) -> Observation {
    o.gimbal = GimbalAngles::DOWN;
    o
}

fn policy_in(state: State) -> Policy {
    policy_with(PolicyParams::default(), state)
}

fn policy_with(params: PolicyParams, state: State) -> Policy {
    let mut p = Policy::new(params, &h20t());
    p.state = state;
    p
}

/// One of every state, entered at t = 100 s.
fn every_state() -> Vec<State> {
    let t = s(100.0);
    vec![
        State::Idle,
        State::StaticSearch { since: t },
        State::SearchDown { since: t },
        State::SearchUp { since: t },
        State::AimCamera {
            since: t,
            moved_at: None,
            last_move: None,
        },
        State::AimDrone { since: t },
        State::Approach { since: t },
        State::YawAlignment {
            since: t,
            gimbal_down_at: None,
        },
        State::HorizontalAlignment { since: t },
        State::Descent { since: t },
        State::Commit { since: t },
        State::Landed,
        State::ZoomOut1 {
            since: t,
            resume: Resume::Approach,
        },
        State::ZoomOut2 { since: t },
        State::Ascent { since: t },
        State::Aborted,
    ]
}

#[test]
fn every_transition_in_rule_order() {
    let t0 = 100.0;
    let since = s(t0);
    let aim = State::AimCamera {
        since,
        moved_at: None,
        last_move: None,
    };
    let yaw_down = State::YawAlignment {
        since,
        gimbal_down_at: Some(since),
    };
    let centred = Det::at(t0 + 1.0).offset(0.5, -0.5).dir(1.0, 1.0).psi(0.5);
    let aligned = down(obs(Some(centred)));
    let committable = down(obs(Some(centred.area(0.05).on(Sensor::Wide, 1.0))));
    let mut on_ground_lost = obs(None);
    on_ground_lost.on_ground = true;
    let mut arm = obs(None);
    arm.arm_requested = true;
    let pad = |at: f64| obs(Some(Det::at(at)));
    // The detector has examined frames captured up to `at`.
    let examined = |mut o: Observation, at: f64| {
        o.examined_until = Some(s(at));
        o
    };
    // (name, state, observation, now, expected mode)
    let cases: Vec<(&str, State, Observation, f64, Mode)> = vec![
        ("idle stays idle", State::Idle, pad(t0), t0, Mode::Idle),
        (
            "arm from idle",
            State::Idle,
            arm.clone(),
            t0,
            Mode::StaticSearch,
        ),
        (
            "arm from landed",
            State::Landed,
            arm.clone(),
            t0,
            Mode::StaticSearch,
        ),
        (
            "arm from aborted",
            State::Aborted,
            arm.clone(),
            t0,
            Mode::StaticSearch,
        ),
        (
            "arm while active is ignored",
            State::Approach { since },
            arm.clone(),
            t0,
            Mode::ZoomOut1,
        ),
        (
            "static search waits",
            State::StaticSearch { since },
            obs(None),
            t0 + 1.99,
            Mode::StaticSearch,
        ),
        (
            "static search timeout",
            State::StaticSearch { since },
            examined(obs(None), t0 + 2.0),
            t0 + 2.0,
            Mode::SearchDown,
        ),
        (
            "static search waits for the detector to examine 2 s of frames",
            State::StaticSearch { since },
            examined(obs(None), t0 + 1.99),
            t0 + 3.5,
            Mode::StaticSearch,
        ),
        (
            "static search timeout with no frame examined",
            State::StaticSearch { since },
            obs(None),
            t0 + 4.0,
            Mode::SearchDown,
        ),
        (
            "static search sees pad",
            State::StaticSearch { since },
            pad(t0 + 1.5),
            t0 + 1.9,
            Mode::AimCamera,
        ),
        (
            "static search timeout beats pad",
            State::StaticSearch { since },
            examined(pad(t0 + 2.0), t0 + 2.0),
            t0 + 2.0,
            Mode::SearchDown,
        ),
        (
            "search down waits",
            State::SearchDown { since },
            obs(None),
            t0 + 9.99,
            Mode::SearchDown,
        ),
        (
            "search down timeout",
            State::SearchDown { since },
            obs(None),
            t0 + 10.0,
            Mode::SearchUp,
        ),
        (
            "search down sees pad",
            State::SearchDown { since },
            pad(t0 + 5.0),
            t0 + 5.0,
            Mode::AimCamera,
        ),
        (
            "search down timeout beats pad",
            State::SearchDown { since },
            pad(t0 + 10.0),
            t0 + 10.0,
            Mode::SearchUp,
        ),
        (
            "search up waits",
            State::SearchUp { since },
            obs(None),
            t0 + 9.49,
            Mode::SearchUp,
        ),
        (
            "search up timeout",
            State::SearchUp { since },
            obs(None),
            t0 + 9.5,
            Mode::SearchDown,
        ),
        (
            "search up sees pad",
            State::SearchUp { since },
            pad(t0 + 3.0),
            t0 + 3.5,
            Mode::AimCamera,
        ),
        (
            "stale detection is not present",
            State::SearchUp { since },
            pad(t0 + 1.0),
            t0 + 2.01,
            Mode::SearchUp,
        ),
        (
            "aim camera lost",
            aim,
            pad(t0 - 1.5),
            t0 + 0.5,
            Mode::ZoomOut1,
        ),
        (
            "aim camera aimed before dwell",
            aim,
            aligned.clone(),
            t0 + 1.99,
            Mode::AimCamera,
        ),
        (
            "aim camera aimed after dwell",
            aim,
            aligned.clone(),
            t0 + 2.0,
            Mode::AimDrone,
        ),
        (
            "aim camera not aimed",
            aim,
            pad(t0 + 2.5),
            t0 + 3.0,
            Mode::AimCamera,
        ),
        (
            "aim drone lost",
            State::AimDrone { since },
            obs(None),
            t0,
            Mode::ZoomOut1,
        ),
        (
            "aim drone not aimed",
            State::AimDrone { since },
            pad(t0),
            t0,
            Mode::AimDrone,
        ),
        (
            "aim drone aimed",
            State::AimDrone { since },
            aligned.clone(),
            t0 + 1.0,
            Mode::Approach,
        ),
        (
            "approach lost",
            State::Approach { since },
            obs(None),
            t0,
            Mode::ZoomOut1,
        ),
        (
            "approach far",
            State::Approach { since },
            pad(t0),
            t0,
            Mode::Approach,
        ),
        (
            "approach above pad",
            State::Approach { since },
            obs(Some(centred)),
            t0 + 1.0,
            Mode::YawAlignment,
        ),
        ("yaw lost", yaw_down, obs(None), t0, Mode::ZoomOut1),
        (
            "yaw not aligned",
            yaw_down,
            down(obs(Some(centred.psi(5.0)))),
            t0 + 1.0,
            Mode::YawAlignment,
        ),
        (
            "yaw aligned",
            yaw_down,
            aligned.clone(),
            t0 + 1.0,
            Mode::HorizontalAlignment,
        ),
        (
            "yaw aligned in a frame from before the gimbal was down",
            State::YawAlignment {
                since,
                gimbal_down_at: Some(s(t0 + 1.5)),
            },
            aligned.clone(),
            t0 + 1.6,
            Mode::YawAlignment,
        ),
        (
            "horizontal lost",
            State::HorizontalAlignment { since },
            obs(None),
            t0,
            Mode::ZoomOut1,
        ),
        (
            "horizontal aligned",
            State::HorizontalAlignment { since },
            aligned.clone(),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "horizontal needs the gimbal down",
            State::HorizontalAlignment { since },
            obs(Some(centred)),
            t0 + 1.0,
            Mode::HorizontalAlignment,
        ),
        (
            "descent lost",
            State::Descent { since },
            obs(None),
            t0,
            Mode::ZoomOut2,
        ),
        (
            "descent objective lost",
            State::Descent { since },
            down(pad(t0)),
            t0,
            Mode::HorizontalAlignment,
        ),
        (
            "descent keeps going",
            State::Descent { since },
            aligned.clone(),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "descent commits",
            State::Descent { since },
            committable.clone(),
            t0 + 1.0,
            Mode::Commit,
        ),
        (
            "descent objective lost (the gimbal off nadir) beats commit",
            State::Descent { since },
            obs(Some(Det::at(t0).area(0.05).on(Sensor::Wide, 1.0))),
            t0,
            Mode::HorizontalAlignment,
        ),
        (
            "descent keeps going between Theta_h and the descent cone",
            State::Descent { since },
            down(obs(Some(centred.dir(0.0, 7.9).area(0.01)))),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "descent holds beyond the descent cone",
            State::Descent { since },
            down(obs(Some(centred.dir(0.0, 12.0).area(0.01)))),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "descent keeps going with a large pad inside the frame",
            State::Descent { since },
            down(obs(Some(
                centred
                    .offset(7.0, 0.0)
                    .dir(90.0, 7.0)
                    .area(0.15)
                    .on(Sensor::Ir, 1.0),
            ))),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "descent leaves when the pad's corner nears the frame's edge",
            State::Descent { since },
            down(obs(Some(
                centred
                    .offset(7.5, 0.0)
                    .dir(90.0, 7.5)
                    .area(0.30)
                    .on(Sensor::Ir, 1.0),
            ))),
            t0 + 1.0,
            Mode::HorizontalAlignment,
        ),
        (
            "descent commits only within Theta_h",
            State::Descent { since },
            down(obs(Some(
                centred.dir(0.0, 2.5).area(0.05).on(Sensor::Wide, 1.0),
            ))),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "horizontal alignment enters descent only within Theta_h",
            State::HorizontalAlignment { since },
            down(obs(Some(centred.dir(0.0, 3.0)))),
            t0 + 1.0,
            Mode::HorizontalAlignment,
        ),
        (
            "descent at zoom 2 does not commit",
            State::Descent { since },
            down(obs(Some(centred.area(0.05).on(Sensor::Zoom, 2.0)))),
            t0 + 1.0,
            Mode::Descent,
        ),
        (
            "commit never leaves on loss",
            State::Commit { since },
            obs(None),
            t0 + 30.0,
            Mode::Commit,
        ),
        (
            "commit on ground",
            State::Commit { since },
            on_ground_lost.clone(),
            t0 + 30.0,
            Mode::Landed,
        ),
        (
            "on ground outside commit is not landed",
            State::Descent { since },
            on_ground_lost.clone(),
            t0,
            Mode::ZoomOut2,
        ),
        (
            "zoom out 1 waits",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            obs(None),
            t0 + 4.99,
            Mode::ZoomOut1,
        ),
        (
            "zoom out 1 timeout",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            examined(obs(None), t0 + 5.0),
            t0 + 5.0,
            Mode::StaticSearch,
        ),
        (
            "zoom out 1 waits for the detector to examine 5 s of frames",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            examined(obs(None), t0 + 4.9),
            t0 + 6.5,
            Mode::ZoomOut1,
        ),
        (
            "zoom out 1 timeout with no frame examined",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            obs(None),
            t0 + 7.0,
            Mode::StaticSearch,
        ),
        (
            "zoom out 1 timeout beats pad",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            examined(pad(t0 + 5.0), t0 + 5.0),
            t0 + 5.0,
            Mode::StaticSearch,
        ),
        (
            "zoom out 2 timeout",
            State::ZoomOut2 { since },
            obs(None),
            t0 + 5.0,
            Mode::Ascent,
        ),
        (
            "zoom out 2 timeout beats pad",
            State::ZoomOut2 { since },
            pad(t0 + 5.0),
            t0 + 5.0,
            Mode::Ascent,
        ),
        (
            "zoom out 2 sees pad",
            State::ZoomOut2 { since },
            pad(t0 + 1.0),
            t0 + 1.0,
            Mode::HorizontalAlignment,
        ),
        (
            "ascent waits",
            State::Ascent { since },
            obs(None),
            t0 + 4.99,
            Mode::Ascent,
        ),
        (
            "ascent timeout",
            State::Ascent { since },
            obs(None),
            t0 + 5.0,
            Mode::StaticSearch,
        ),
        (
            "ascent timeout beats pad",
            State::Ascent { since },
            pad(t0 + 5.0),
            t0 + 5.0,
            Mode::StaticSearch,
        ),
        (
            "ascent sees pad",
            State::Ascent { since },
            pad(t0 + 2.0),
            t0 + 2.0,
            Mode::HorizontalAlignment,
        ),
    ];
    for (name, state, o, now, want) in cases {
        let mut p = policy_in(state);
        let cmd = p.step(&o, s(now));
        assert_eq!(p.mode(), want, "{name}");
        assert_eq!(cmd.mode, want, "{name}: command mode");
    }
}

#[test]
fn zoom_out_1_resumes_the_state_the_pad_was_lost_in() {
    let lost_in = [
        (
            State::AimCamera {
                since: s(10.0),
                moved_at: None,
                last_move: None,
            },
            Resume::AimCamera,
            Mode::AimCamera,
        ),
        (
            State::AimDrone { since: s(10.0) },
            Resume::AimDrone,
            Mode::AimDrone,
        ),
        (
            State::Approach { since: s(10.0) },
            Resume::Approach,
            Mode::Approach,
        ),
        (
            State::YawAlignment {
                since: s(10.0),
                gimbal_down_at: None,
            },
            Resume::YawAlignment,
            Mode::YawAlignment,
        ),
        (
            State::HorizontalAlignment { since: s(10.0) },
            Resume::HorizontalAlignment,
            Mode::HorizontalAlignment,
        ),
    ];
    for (state, resume, mode) in lost_in {
        let mut p = policy_in(state);
        p.step(&obs(None), s(11.0));
        assert_eq!(
            p.state,
            State::ZoomOut1 {
                since: s(11.0),
                resume
            },
            "{mode}"
        );
        p.step(&obs(Some(Det::at(12.0))), s(12.0));
        assert_eq!(p.mode(), mode);
        assert_eq!(p.mode_since(), Some(s(12.0)), "{mode}: entered afresh");
    }
}

#[test]
fn aim_camera_dwell_restarts_after_zoom_out() {
    let mut p = policy_in(State::ZoomOut1 {
        since: s(10.0),
        resume: Resume::AimCamera,
    });
    let centred = Det::at(11.0).offset(0.1, 0.1);
    p.step(&obs(Some(centred)), s(11.0));
    assert_eq!(p.mode(), Mode::AimCamera);
    p.step(
        &obs(Some(Det {
            at: 12.9,
            ..centred
        })),
        s(12.9),
    );
    assert_eq!(p.mode(), Mode::AimCamera, "1.9 s after re-entry");
    p.step(
        &obs(Some(Det {
            at: 13.0,
            ..centred
        })),
        s(13.0),
    );
    assert_eq!(p.mode(), Mode::AimDrone);
}

fn vel(forward_mps: f64, right_mps: f64, up_mps: f64, yaw_rate_dps: f64) -> Velocity {
    Velocity {
        forward_mps,
        right_mps,
        up_mps,
        yaw_rate_dps,
    }
}

fn close_velocity(a: &Velocity, b: &Velocity) -> bool {
    (a.forward_mps - b.forward_mps).abs() < 1e-9
        && (a.right_mps - b.right_mps).abs() < 1e-9
        && (a.up_mps - b.up_mps).abs() < 1e-9
        && (a.yaw_rate_dps - b.yaw_rate_dps).abs() < 1e-9
}

#[test]
fn each_state_sends_its_row_of_the_signal_table() {
    let t0 = 100.0;
    let since = s(t0);
    let now = t0 + 0.5;
    let sin = |deg: f64| deg.to_radians().sin();
    // Far from every threshold, so no transition happens this tick.
    let far = Det::at(now)
        .offset(2.0, -1.5)
        .dir(6.0, 30.0)
        .psi(5.0)
        .area(0.01);
    let below = Det::at(now)
        .offset(-1.5, 2.0)
        .dir(90.0, 2.5)
        .psi(5.0)
        .area(0.01);
    let aligned = Det::at(now).offset(-1.0, 0.8).dir(90.0, 1.2).area(0.01);
    // The aligned pad's estimate, carried on from a frame 30 s old, of this uncertainty.
    let left_the_view = |sigma_deg: f64| Det {
        at: t0 - 30.0,
        ..aligned.estimated(sigma_deg)
    };
    let speed = |pan_dps: f64, tilt_dps: f64| GimbalCommand::Speed { pan_dps, tilt_dps };
    // (name, state, observation, velocity, gimbal, zoom)
    let cases: Vec<(
        &str,
        State,
        Observation,
        Velocity,
        GimbalCommand,
        ZoomAction,
    )> = vec![
        (
            "static search",
            State::StaticSearch { since },
            obs(None),
            vel(0.0, 0.0, 0.0, 0.0),
            GimbalCommand::Hold,
            ZoomAction::None,
        ),
        (
            "search down",
            State::SearchDown { since },
            obs(None),
            vel(0.0, 0.0, 0.0, 5.0),
            speed(0.0, -10.0),
            ZoomAction::None,
        ),
        (
            "search up",
            State::SearchUp { since },
            obs(None),
            vel(0.0, 0.0, 0.0, 5.0),
            speed(0.0, 10.0),
            ZoomAction::None,
        ),
        (
            "aim camera",
            State::AimCamera {
                since,
                moved_at: None,
                last_move: None,
            },
            obs(Some(far)),
            vel(0.0, 0.0, 0.0, 0.0),
            GimbalCommand::RelativeAngle {
                pan_deg: 1.2 * 2.0,
                tilt_deg: 1.2 * -1.5,
            },
            ZoomAction::None,
        ),
        (
            "aim drone",
            State::AimDrone { since },
            obs(Some(far)),
            vel(0.0, 0.0, 0.0, 6.0),
            speed(10.0, -7.5),
            ZoomAction::None,
        ),
        (
            "approach",
            State::Approach { since },
            obs(Some(far)),
            // SPEC's row, the forward speed at the pad's forward share cos(phi) (not in SPEC).
            vel(
                2.82 * sin(30.0) * 6f64.to_radians().cos(),
                1.41 * sin(6.0),
                0.0,
                0.0,
            ),
            speed(10.0, -7.5),
            ZoomAction::None,
        ),
        (
            "yaw alignment, holding the pad under the aircraft (SPEC: no horizontal motion)",
            State::YawAlignment {
                since,
                gimbal_down_at: Some(since),
            },
            down(obs(Some(below))),
            vel(0.10 * 2.0, 0.10 * -1.5, 0.0, 5.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "horizontal alignment",
            State::HorizontalAlignment { since },
            down(obs(Some(below))),
            vel(0.10 * 2.0, 0.10 * -1.5, 0.0, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "descent",
            State::Descent { since },
            down(obs(Some(aligned))),
            vel(0.10 * 0.8, -0.10, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit",
            State::Commit { since },
            down(obs(None)),
            vel(0.0, 0.0, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, correcting while the pad is in view",
            State::Commit { since },
            down(obs(Some(aligned))),
            vel(0.10 * 0.8, -0.10, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, steering by a certain estimate after the pad left the view",
            State::Commit { since },
            down(obs(Some(left_the_view(0.5)))),
            vel(0.10 * 0.8, -0.10, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, not steering by an uncertain one",
            State::Commit { since },
            down(obs(Some(left_the_view(3.5)))),
            vel(0.0, 0.0, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, steering by the ground position once the height is learnt",
            State::Commit { since },
            down(obs(Some(left_the_view(8.0).on_ground_at(0.2, -0.1, 0.3)))),
            vel(1.0 * 0.2, 1.0 * -0.1, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, not steering by an uncertain ground position",
            State::Commit { since },
            down(obs(Some(left_the_view(0.5).on_ground_at(0.2, -0.1, 1.5)))),
            vel(0.0, 0.0, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "commit, steering by the pad in view, not its ground position",
            State::Commit { since },
            down(obs(Some(aligned.on_ground_at(2.0, 2.0, 0.1)))),
            vel(0.10 * 0.8, -0.10, -0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
        (
            "zoom out 1",
            State::ZoomOut1 {
                since,
                resume: Resume::Approach,
            },
            obs(None),
            vel(0.0, 0.0, 0.0, 0.0),
            GimbalCommand::Hold,
            ZoomAction::Out,
        ),
        (
            "zoom out 2",
            State::ZoomOut2 { since },
            obs(None),
            vel(0.0, 0.0, 0.0, 0.0),
            GimbalCommand::Hold,
            ZoomAction::Out,
        ),
        (
            "ascent",
            State::Ascent { since },
            obs(None),
            vel(0.0, 0.0, 0.5, 0.0),
            GimbalCommand::Down,
            ZoomAction::None,
        ),
    ];
    for (name, state, o, v, gimbal, zoom) in cases {
        let mut p = policy_in(state);
        let mode = state.mode();
        let cmd = p.step(&o, s(now));
        assert_eq!(cmd.mode, mode, "{name}: no transition expected");
        assert!(
            close_velocity(&cmd.velocity, &v),
            "{name}: {:?} != {v:?}",
            cmd.velocity
        );
        match (cmd.gimbal, gimbal) {
            (
                GimbalCommand::RelativeAngle {
                    pan_deg: a,
                    tilt_deg: b,
                },
                GimbalCommand::RelativeAngle {
                    pan_deg: c,
                    tilt_deg: d,
                },
            )
            | (
                GimbalCommand::Speed {
                    pan_dps: a,
                    tilt_dps: b,
                },
                GimbalCommand::Speed {
                    pan_dps: c,
                    tilt_dps: d,
                },
            ) => assert!(
                (a - c).abs() < 1e-9 && (b - d).abs() < 1e-9,
                "{name}: {:?}",
                cmd.gimbal
            ),
            (got, want) => assert_eq!(got, want, "{name}"),
        }
        assert_eq!(cmd.zoom, zoom, "{name}");
        assert_eq!(cmd.stream, None, "{name}");
        assert!(!cmd.land, "{name}");
        assert!(cmd.authority, "{name}");
    }
}

#[test]
fn idle_landed_and_aborted_hover_without_authority() {
    for state in [State::Idle, State::Landed, State::Aborted] {
        let mut p = policy_in(state);
        let cmd = p.step(&obs(Some(Det::at(1.0))), s(1.0));
        assert_eq!(cmd, Command::hover(state.mode()));
        assert!(!cmd.authority);
    }
}

#[test]
fn search_sweep_stops_at_its_limits() {
    let mut o = obs(None);
    // (state, theta_g, expected gimbal)
    let cases = [
        (
            State::SearchDown { since: s(0.0) },
            0.5,
            GimbalCommand::Speed {
                pan_dps: 0.0,
                tilt_dps: -10.0,
            },
        ),
        (
            State::SearchDown { since: s(0.0) },
            0.0,
            GimbalCommand::Hold,
        ),
        (
            State::SearchDown { since: s(0.0) },
            -3.0,
            GimbalCommand::Hold,
        ),
        (
            State::SearchUp { since: s(0.0) },
            89.5,
            GimbalCommand::Speed {
                pan_dps: 0.0,
                tilt_dps: 10.0,
            },
        ),
        (State::SearchUp { since: s(0.0) }, 90.0, GimbalCommand::Hold),
        (
            State::SearchUp { since: s(0.0) },
            100.0,
            GimbalCommand::Hold,
        ),
    ];
    for (state, theta_g, want) in cases {
        o.gimbal.theta_g_deg = theta_g;
        let cmd = policy_in(state).step(&o, s(1.0));
        assert_eq!(cmd.gimbal, want, "{:?} at {theta_g}", state.mode());
        assert_eq!(cmd.velocity.yaw_rate_dps, 5.0, "the drone keeps yawing");
    }
}

#[test]
fn each_clamp_limits_its_axis() {
    let since = s(10.0);
    let now = 10.5;
    let mut fast = PolicyParams::default();
    fast.gains.descent_mps = 3.0;
    fast.gains.ascent_mps = 3.0;
    let normal = PolicyParams::default();
    let far = |phi: f64, theta: f64| obs(Some(Det::at(now).offset(0.0, 0.0).dir(phi, theta)));
    let offset = |phi_u: f64, theta_v: f64| {
        down(obs(Some(
            Det::at(now).offset(phi_u, theta_v).dir(0.0, 30.0),
        )))
    };
    let aligned = down(obs(Some(Det::at(now).offset(0.0, 0.0).dir(0.0, 1.0))));
    // (name, params, state, observation, axis picker, expected)
    type Axis = fn(&Velocity) -> f64;
    let forward: Axis = |v| v.forward_mps;
    let right: Axis = |v| v.right_mps;
    let up: Axis = |v| v.up_mps;
    let yaw: Axis = |v| v.yaw_rate_dps;
    let cases: Vec<(&str, PolicyParams, State, Observation, Axis, f64)> = vec![
        (
            "forward max (2.82 at theta 90)",
            normal,
            State::Approach { since },
            far(0.0, 90.0),
            forward,
            2.0,
        ),
        (
            "forward min",
            normal,
            State::HorizontalAlignment { since },
            offset(0.0, -30.0),
            forward,
            -2.0,
        ),
        (
            "right max",
            normal,
            State::HorizontalAlignment { since },
            offset(30.0, 0.0),
            right,
            2.0,
        ),
        (
            "right min",
            normal,
            State::HorizontalAlignment { since },
            offset(-30.0, 0.0),
            right,
            -2.0,
        ),
        (
            "up min",
            fast,
            State::Descent { since },
            aligned.clone(),
            up,
            -0.5,
        ),
        ("up max", fast, State::Ascent { since }, obs(None), up, 1.0),
        (
            "yaw max",
            normal,
            State::AimDrone { since },
            far(45.0, 30.0),
            yaw,
            10.0,
        ),
        (
            "yaw min",
            normal,
            State::AimDrone { since },
            far(-170.0, 30.0),
            yaw,
            -10.0,
        ),
        (
            "NaN becomes zero",
            normal,
            State::AimDrone { since },
            far(f64::NAN, 30.0),
            yaw,
            0.0,
        ),
    ];
    for (name, params, state, o, axis, want) in cases {
        let cmd = policy_with(params, state).step(&o, s(now));
        assert_eq!(cmd.mode, state.mode(), "{name}: no transition expected");
        assert_eq!(axis(&cmd.velocity), want, "{name}: {:?}", cmd.velocity);
    }
}

#[test]
fn aim_camera_moves_once_per_frame_captured_after_its_last_move() {
    let mut p = policy_in(State::AimCamera {
        since: s(10.0),
        moved_at: None,
        last_move: None,
    });
    let first = Det::at(10.0).offset(5.0, -4.0);
    let relative = |d: Det| GimbalCommand::RelativeAngle {
        pan_deg: 1.2 * d.phi_u,
        tilt_deg: 1.2 * d.theta_v,
    };
    assert_eq!(p.step(&obs(Some(first)), s(10.10)).gimbal, relative(first));
    // The same frame on the next ticks: the same move, which the loop does not send again
    // (it sends a command when it changes), so the move goes on; a Hold (speed zero) would
    // stop the gimbal short of it.
    assert_eq!(p.step(&obs(Some(first)), s(10.15)).gimbal, relative(first));
    assert_eq!(p.step(&obs(Some(first)), s(10.20)).gimbal, relative(first));
    // A new frame, but captured before the move was issued (detector latency): still that move.
    let late = Det::at(10.05).offset(4.5, -3.5);
    assert_eq!(p.step(&obs(Some(late)), s(10.25)).gimbal, relative(first));
    // A frame captured after the move: the next correction.
    let next = Det::at(10.3).offset(-0.8, 0.6);
    assert_eq!(p.step(&obs(Some(next)), s(10.35)).gimbal, relative(next));
    assert_eq!(p.step(&obs(Some(next)), s(10.40)).gimbal, relative(next));
    // Before its first move it holds.
    let entered = policy_in(State::AimCamera {
        since: s(10.0),
        moved_at: None,
        last_move: None,
    })
    .step(&obs(None), s(10.1))
    .gimbal;
    assert_eq!(entered, GimbalCommand::Hold);
}

#[test]
fn aim_camera_tracks_the_estimated_direction_of_now_in_speed_mode() {
    let mut p = policy_in(State::AimCamera {
        since: s(10.0),
        moved_at: None,
        last_move: None,
    });
    let speed = |d: Det| GimbalCommand::Speed {
        pan_dps: 5.0 * d.phi_u,
        tilt_dps: 5.0 * d.theta_v,
    };
    // The estimate of now tracks on every tick, also from a frame captured before the gimbal
    // last moved: its offset is already read against the gimbal of now.
    let first = Det::at(10.0).offset(5.0, -4.0).estimated(1.0);
    assert_eq!(p.step(&obs(Some(first)), s(10.10)).gimbal, speed(first));
    let carried = first.offset(4.0, -3.0);
    assert_eq!(p.step(&obs(Some(carried)), s(10.15)).gimbal, speed(carried));
    // A frame's own direction after tracking (the estimate dropped): a relative move waits for
    // a frame captured after the last tracking tick, and the gimbal holds until then (a speed
    // is not repeated).
    let own = Det::at(10.05).offset(3.0, -2.0);
    assert_eq!(
        p.step(&obs(Some(own)), s(10.20)).gimbal,
        GimbalCommand::Hold
    );
    let fresh = Det::at(10.25).offset(2.0, -1.0);
    assert_eq!(
        p.step(&obs(Some(fresh)), s(10.30)).gimbal,
        GimbalCommand::RelativeAngle {
            pan_deg: 1.2 * fresh.phi_u,
            tilt_deg: 1.2 * fresh.theta_v,
        }
    );
}

#[test]
fn yaw_alignment_ignores_psi_until_the_gimbal_is_down() {
    let mut p = policy_in(State::YawAlignment {
        since: s(10.0),
        gimbal_down_at: None,
    });
    let d = Det::at(10.1).offset(0.2, 0.2).dir(0.0, 1.0).psi(0.3);
    // Gimbal still tilted: psi 0.3 would count as aligned, but it is not a measurement yet.
    let cmd = p.step(&obs(Some(Det { psi: 8.0, ..d })), s(10.2));
    assert_eq!(
        (cmd.mode, cmd.velocity.yaw_rate_dps),
        (Mode::YawAlignment, 0.0)
    );
    let cmd = p.step(&obs(Some(d)), s(10.3));
    assert_eq!(cmd.mode, Mode::YawAlignment);
    // Gimbal reported down at 10.4; the frame from 10.1 still does not count.
    let cmd = p.step(&down(obs(Some(d))), s(10.4));
    assert_eq!(
        (cmd.mode, cmd.velocity.yaw_rate_dps),
        (Mode::YawAlignment, 0.0)
    );
    let cmd = p.step(
        &down(obs(Some(Det {
            at: 10.45,
            psi: 8.0,
            ..d
        }))),
        s(10.5),
    );
    assert_eq!(
        (cmd.mode, cmd.velocity.yaw_rate_dps),
        (Mode::YawAlignment, 8.0)
    );
    let cmd = p.step(&down(obs(Some(Det { at: 10.55, ..d }))), s(10.6));
    assert_eq!(cmd.mode, Mode::HorizontalAlignment);
}

#[test]
fn yaw_alignment_holds_the_pad_under_the_aircraft_while_it_turns() {
    // SPEC §5 yaws with no horizontal motion; in 9 m/s wind with 4 m/s gusts the aircraft
    // drifted off the pad under a zoomed frame pointing down and lost it. Once the gimbal is
    // down it corrects toward the pad at Horizontal Alignment's gain while it yaws.
    let mut p = policy_in(State::YawAlignment {
        since: s(10.0),
        gimbal_down_at: None,
    });
    let d = Det::at(10.1).offset(-1.5, 2.5).dir(0.0, 2.9).psi(6.0);
    // The gimbal still turning: neither yaw nor horizontal motion from its frames.
    let cmd = p.step(&obs(Some(d)), s(10.2));
    assert_eq!(
        (cmd.mode, cmd.velocity.forward_mps, cmd.velocity.right_mps),
        (Mode::YawAlignment, 0.0, 0.0)
    );
    let cmd = p.step(&down(obs(Some(d))), s(10.3));
    assert_eq!(cmd.velocity, Velocity::ZERO);
    // A frame captured with the gimbal down: yaw and move toward the pad together.
    let cmd = p.step(&down(obs(Some(Det { at: 10.35, ..d }))), s(10.4));
    assert_eq!(cmd.mode, Mode::YawAlignment);
    let g = PolicyParams::default().gains;
    assert!((cmd.velocity.yaw_rate_dps - g.yaw_alignment_dps_per_deg * 6.0).abs() < 1e-9);
    // Toward the pad: forward for a pad ahead (theta_v > 0), left for a pad left (phi_u < 0),
    // at Horizontal Alignment's gain (within the acceleration limit's first step).
    assert!(cmd.velocity.forward_mps > 0.0, "{:?}", cmd.velocity);
    assert!(cmd.velocity.right_mps < 0.0, "{:?}", cmd.velocity);
    let mut last = cmd.velocity;
    for k in 1..=40 {
        let at = 10.4 + 0.05 * f64::from(k);
        last = p
            .step(&down(obs(Some(Det { at: at - 0.01, ..d }))), s(at))
            .velocity;
    }
    assert!(
        (last.forward_mps - g.horizontal_mps_per_deg * 2.5).abs() < 1e-9,
        "{last:?}"
    );
    assert!(
        (last.right_mps + g.horizontal_mps_per_deg * 1.5).abs() < 1e-9,
        "{last:?}"
    );
}

#[test]
fn yaw_alignment_zooms_out_before_the_gimbal_turns_down_until_the_pad_will_be_in_frame() {
    // The zoom sensor's half field (vertical, the narrower) is 1.46 deg at Z = 12 and 6.96 deg
    // at Z = 2.5: a pad 2.8 deg from nadir is off the frame at 12 once the gimbal points down,
    // and 0.40 of the way to the edge at 2.5 (within zoom_in_within = 0.5).
    let mut p = policy_in(State::YawAlignment {
        since: s(10.0),
        gimbal_down_at: None,
    });
    let d = Det::at(10.1).offset(0.3, -0.2).dir(0.0, 2.8).psi(0.3);
    let at_zoom = |z: f64| {
        let mut o = obs(Some(d));
        o.zoom = z;
        o
    };
    let cmd = p.step(&at_zoom(12.0), s(10.2));
    assert_eq!(cmd.mode, Mode::YawAlignment);
    assert_eq!(cmd.zoom, ZoomAction::Out);
    assert!(
        matches!(cmd.gimbal, GimbalCommand::Speed { .. }),
        "the gimbal keeps tracking while the zoom runs out: {:?}",
        cmd.gimbal
    );
    assert_eq!(cmd.velocity, Velocity::ZERO);
    assert_eq!(p.step(&at_zoom(4.0), s(10.25)).zoom, ZoomAction::Out);
    // Wide enough: stop the zoom and turn down, zoom held while the gimbal turns.
    let cmd = p.step(&at_zoom(2.5), s(10.3));
    assert_eq!(
        (cmd.zoom, cmd.gimbal),
        (ZoomAction::Stop, GimbalCommand::Down)
    );
    assert_eq!(p.step(&at_zoom(2.5), s(10.35)).zoom, ZoomAction::None);
    // Already near nadir: straight down, no zoom change.
    let mut near = policy_in(State::YawAlignment {
        since: s(10.0),
        gimbal_down_at: None,
    });
    let cmd = near.step(&obs(Some(d.dir(0.0, 0.5))), s(10.2));
    assert_eq!(
        (cmd.zoom, cmd.gimbal),
        (ZoomAction::None, GimbalCommand::Down)
    );
    // At the lowest factor nothing is left to zoom out: down.
    let cmd = near.step(&at_zoom(2.0), s(10.25));
    assert_eq!(cmd.gimbal, GimbalCommand::Down);
}

#[test]
fn approach_turns_the_gimbal_down_only_where_the_pad_stays_readable() {
    // Zoom sensor at Z = 12 (vertical half field 1.46 deg), the pad 2.1 % of the frame, as at
    // 100 m. Straight down, a pad 2.8 deg from nadir fits (within zoom_in_within = 0.5) only
    // at Z = 3.1, where it would fill 0.14 % of the frame, below area_low / switch_margin =
    // 0.4 %: approach on. At 1.5 deg it fits at Z = 5.8, filling 0.50 %: align.
    let tracked = |theta: f64| {
        let det = Det::at(10.0)
            .offset(0.1, -0.1)
            .dir(0.0, theta)
            .area(0.0211)
            .on(Sensor::Zoom, 12.0);
        let mut o = obs(Some(det));
        o.zoom = 12.0;
        o
    };
    let mut p = policy_in(State::Approach { since: s(0.0) });
    assert_eq!(p.step(&tracked(2.8), s(10.05)).mode, Mode::Approach);
    assert_eq!(p.step(&tracked(1.5), s(10.1)).mode, Mode::YawAlignment);
    // On the wide sensor a pad within Theta_a always fits.
    let mut p = policy_in(State::Approach { since: s(0.0) });
    let mut wide = obs(Some(
        Det::at(10.0)
            .offset(0.1, -0.1)
            .dir(0.0, 2.8)
            .area(0.0005)
            .on(Sensor::Wide, 1.0),
    ));
    (wide.sensor, wide.zoom) = (Some(Sensor::Wide), 1.0);
    assert_eq!(p.step(&wide, s(10.05)).mode, Mode::YawAlignment);
}

#[test]
fn auto_zoom_keeps_an_off_centre_pad_inside_the_frame() {
    // A small pad (S_p below area_low: the band alone would zoom in), off the image centre as
    // it is under a gimbal pointing down (the gimbal is reported tilted here only so that
    // Horizontal Alignment does not move on to Descent). On the
    // zoom sensor at Z = 5 the vertical half field is 3.49 deg: 1.0 deg off is 0.29 of the way
    // to the edge, 2.3 deg is 0.66, 3.0 deg is 0.86 (zoom_in_within 0.5, zoom_out_beyond 0.8).
    let mut p = policy_in(State::HorizontalAlignment { since: s(0.0) });
    let mut step = |t: f64, theta_v: f64, zoom: f64, sensor: Sensor| {
        let shown = if sensor == Sensor::Zoom { zoom } else { 1.0 };
        let det = Det::at(t).offset(0.0, theta_v).area(0.001);
        let mut o = obs(Some(det.on(sensor, shown)));
        o.zoom = zoom;
        o.sensor = Some(sensor);
        let cmd = p.step(&o, s(t));
        assert_eq!(cmd.mode, Mode::HorizontalAlignment, "t={t}");
        (cmd.zoom, cmd.stream)
    };
    assert_eq!(step(1.0, 1.0, 5.0, Sensor::Zoom), (ZoomAction::In, None));
    assert_eq!(step(1.1, -2.3, 5.0, Sensor::Zoom), (ZoomAction::Stop, None));
    assert_eq!(step(1.2, -2.3, 5.0, Sensor::Zoom), (ZoomAction::None, None));
    assert_eq!(step(1.3, 3.0, 5.0, Sensor::Zoom), (ZoomAction::Out, None));
    // At the lowest factor (half field 8.68 deg), 8 deg off: to the wide stream.
    assert_eq!(
        step(1.4, 8.0, 2.0, Sensor::Zoom),
        (ZoomAction::Stop, Some(StreamSwitch { to: Sensor::Wide }))
    );
    // On wide, small enough for the zoom sensor but 5 deg off (0.57 of its half field at its
    // lowest factor): stay on wide; 3 deg off (0.34): switch once it has stayed there for
    // ZOOM_IN_DWELL; a pad that wanders off again in between starts the wait again.
    assert_eq!(step(1.5, 5.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(step(1.6, 3.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(step(4.5, 3.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(step(4.55, 5.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(step(4.6, 3.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(step(7.55, 3.0, 1.0, Sensor::Wide), (ZoomAction::None, None));
    assert_eq!(
        step(7.6, 3.0, 1.0, Sensor::Wide),
        (ZoomAction::None, Some(StreamSwitch { to: Sensor::Zoom }))
    );
}

#[test]
fn frame_reach_is_zero_at_the_centre_and_one_at_the_nearer_edge() {
    let rig = h20t();
    let edges = FrameEdges::new(&rig);
    let centre = OffsetAngles::default();
    assert_eq!(edges.reach(Sensor::Wide, 1.0, centre), 0.0);
    let (fov_u, fov_v) = rig.wide.fov_deg(1.0);
    let on = |phi_u_deg: f64, theta_v_deg: f64| {
        edges.reach(
            Sensor::Wide,
            1.0,
            OffsetAngles {
                phi_u_deg,
                theta_v_deg,
            },
        )
    };
    assert!((on(fov_u / 2.0, 0.0) - 1.0).abs() < 1e-9);
    assert!((on(0.0, -fov_v / 2.0) - 1.0).abs() < 1e-9);
    // The farther of the two axes counts.
    assert!((on(fov_u / 4.0, -fov_v / 2.0) - 1.0).abs() < 1e-9);
    assert!(on(0.0, fov_v) > 1.0);
    assert!(on(f64::NAN, 0.0).is_nan());
    // Zooming in by 2 doubles the reach of a small offset (the tangent is nearly linear).
    let zoomed = |z: f64| {
        edges.reach(
            Sensor::Zoom,
            z,
            OffsetAngles {
                phi_u_deg: 0.0,
                theta_v_deg: 0.5,
            },
        )
    };
    assert!((zoomed(8.0) / zoomed(4.0) - 2.0).abs() < 1e-3);
    // Nadir fit looks along the narrower field.
    assert!(edges.nadir_fits(Sensor::Wide, 1.0, 0.45 * fov_v / 2.0, 0.5));
    assert!(!edges.nadir_fits(Sensor::Wide, 1.0, 0.55 * fov_v / 2.0, 0.5));
}

#[test]
fn land_is_sent_on_the_tick_commit_is_entered_only() {
    let mut p = policy_in(State::Descent { since: s(10.0) });
    let d = Det::at(11.0)
        .offset(0.1, 0.1)
        .dir(0.0, 0.5)
        .area(0.05)
        .on(Sensor::Wide, 1.0);
    let cmd = p.step(&down(obs(Some(d))), s(11.0));
    assert_eq!((cmd.mode, cmd.land), (Mode::Commit, true));
    for k in 1..10 {
        let cmd = p.step(&down(obs(Some(d))), s(11.0 + 0.05 * f64::from(k)));
        assert_eq!((cmd.mode, cmd.land), (Mode::Commit, false));
    }
}

#[test]
fn abort_from_every_state_hovers_and_releases_authority() {
    for state in every_state() {
        for arm_too in [false, true] {
            let mut p = policy_in(state);
            let mut o = obs(Some(Det::at(100.5)));
            o.abort_requested = true;
            o.arm_requested = arm_too;
            let cmd = p.step(&o, s(100.5));
            assert_eq!(p.mode(), Mode::Aborted, "{:?}", state.mode());
            assert_eq!(cmd.velocity, Velocity::ZERO);
            assert_eq!(cmd.gimbal, GimbalCommand::Hold);
            assert_eq!(cmd.zoom, ZoomAction::Stop);
            assert!(!cmd.authority && !cmd.land && cmd.stream.is_none());
        }
    }
    // Aborted is terminal until a new arm, which starts again at Static Search.
    let mut p = policy_in(State::Aborted);
    p.step(&obs(Some(Det::at(1.0))), s(1.0));
    assert_eq!(p.mode(), Mode::Aborted);
    let mut arm = obs(None);
    arm.arm_requested = true;
    p.step(&arm, s(2.0));
    assert_eq!(
        (p.mode(), p.mode_since()),
        (Mode::StaticSearch, Some(s(2.0)))
    );
}

#[test]
fn stale_inputs_hover_without_transition_in_every_state() {
    for state in every_state() {
        let mut p = policy_in(state);
        // Everything that would move the policy: timeouts long past, pad present and centred,
        // arm requested, on the ground.
        let mut o = down(obs(Some(
            Det::at(200.0).offset(0.0, 0.0).dir(0.0, 0.5).area(0.05),
        )));
        o.inputs_stale = true;
        o.arm_requested = true;
        o.on_ground = true;
        let cmd = p.step(&o, s(200.0));
        assert_eq!(p.state, state, "{:?}", state.mode());
        assert_eq!(cmd, Command::hover(state.mode()));
        // Abort still wins over stale inputs.
        o.abort_requested = true;
        p.step(&o, s(200.05));
        assert_eq!(p.mode(), Mode::Aborted);
    }
}

#[test]
fn auto_zoom_keeps_the_pad_in_the_band_preferring_no_change() {
    // Horizontal Alignment with the gimbal tilted never transitions, so the zoom is all we see.
    // The pad is near the centre: only its area decides.
    let mut p = policy_in(State::HorizontalAlignment { since: s(0.0) });
    let step = |p: &mut Policy, t: f64, area: f64, zoom: f64, sensor: Sensor| {
        let det = Det::at(t).offset(0.05, -0.05).area(area).on(sensor, zoom);
        let mut o = obs(Some(det));
        o.zoom = zoom;
        o.sensor = Some(sensor);
        let cmd = p.step(&o, s(t));
        assert_eq!(cmd.mode, Mode::HorizontalAlignment);
        (cmd.zoom, cmd.stream)
    };
    type Zoom = (ZoomAction, Option<StreamSwitch>);
    let none: Zoom = (ZoomAction::None, None);
    // (t, area, zoom, sensor, expected)
    let script: [(f64, f64, f64, Sensor, Zoom); 16] = [
        (1.0, 0.01, 5.0, Sensor::Zoom, none),
        (1.1, 0.001, 5.0, Sensor::Zoom, (ZoomAction::In, None)),
        (1.2, 0.0015, 6.0, Sensor::Zoom, (ZoomAction::In, None)),
        (1.3, 0.0025, 7.0, Sensor::Zoom, (ZoomAction::Stop, None)),
        (1.4, 0.0025, 7.0, Sensor::Zoom, none),
        (1.5, 0.001, 23.0, Sensor::Zoom, none), // at the longest focal length already
        (1.6, 0.03, 6.0, Sensor::Zoom, none),
        (1.7, 0.04, 6.0, Sensor::Zoom, (ZoomAction::Out, None)),
        (1.8, 0.04, 2.5, Sensor::Zoom, (ZoomAction::Out, None)),
        (1.9, 0.031, 2.2, Sensor::Zoom, (ZoomAction::Stop, None)),
        (
            2.0,
            0.04,
            2.0,
            Sensor::Zoom,
            (ZoomAction::None, Some(StreamSwitch { to: Sensor::Wide })),
        ),
        (2.1, 0.006, 1.0, Sensor::Wide, none),
        // Small enough for the zoom sensor: switch once it has stayed so for ZOOM_IN_DWELL.
        (2.2, 0.002, 1.0, Sensor::Wide, none),
        (5.1, 0.002, 1.0, Sensor::Wide, none),
        (
            5.2,
            0.002,
            1.0,
            Sensor::Wide,
            (ZoomAction::None, Some(StreamSwitch { to: Sensor::Zoom })),
        ),
        (5.3, 0.001, 1.0, Sensor::Ir, none),
    ];
    for (t, area, zoom, sensor, want) in script {
        assert_eq!(
            step(&mut p, t, area, zoom, sensor),
            want,
            "t={t} S={area} Z={zoom} {sensor}"
        );
    }
}

#[test]
fn zoom_decisions_ignore_frames_from_another_sensor_or_before_a_switch() {
    let mut p = policy_in(State::HorizontalAlignment { since: s(0.0) });
    let mut o = obs(Some(Det::at(1.0).area(0.04).on(Sensor::Zoom, 2.0)));
    o.zoom = 2.0;
    assert_eq!(
        p.step(&o, s(1.0)).stream,
        Some(StreamSwitch { to: Sensor::Wide })
    );
    // Still the old frame, and the stream has not switched yet: no second request.
    assert_eq!(p.step(&o, s(1.05)).stream, None);
    // Now streaming wide but the latest detection is the zoom frame: nothing to act on.
    o.sensor = Some(Sensor::Wide);
    o.zoom = 1.0;
    let cmd = p.step(&o, s(1.1));
    assert_eq!((cmd.zoom, cmd.stream), (ZoomAction::None, None));
}

#[test]
fn zoom_out_states_zoom_to_the_lowest_factor_then_stop() {
    let mut p = policy_in(State::ZoomOut1 {
        since: s(0.0),
        resume: Resume::AimDrone,
    });
    let mut o = obs(None);
    for (zoom, want) in [
        (9.0, ZoomAction::Out),
        (4.0, ZoomAction::Out),
        (2.0, ZoomAction::Stop),
        (2.0, ZoomAction::None),
    ] {
        o.zoom = zoom;
        assert_eq!(p.step(&o, s(1.0)).zoom, want, "Z={zoom}");
    }
    o.sensor = Some(Sensor::Wide);
    o.zoom = 1.0;
    assert_eq!(
        p.step(&o, s(1.0)).zoom,
        ZoomAction::None,
        "wide has no zoom"
    );
}

#[test]
fn zoom_out_stops_where_the_pad_last_seen_would_fill_area_low() {
    // Lost at Z = 8 filling 0.8 % of the frame: at Z = 4 it would fill 0.2 % (area_low), and
    // at Z = 2 0.05 %, too small to read. Zoom Out 1 stops at 4.
    let mut p = policy_in(State::ZoomOut1 {
        since: s(0.0),
        resume: Resume::AimDrone,
    });
    let mut o = obs(Some(Det::at(0.0).area(0.008).on(Sensor::Zoom, 8.0)));
    for (zoom, want) in [
        (8.0, ZoomAction::Out),
        (5.0, ZoomAction::Out),
        (4.0, ZoomAction::Stop),
        (4.0, ZoomAction::None),
    ] {
        o.zoom = zoom;
        assert_eq!(p.step(&o, s(1.5)).zoom, want, "Z={zoom}");
    }
    // A large pad: all the way to the lowest factor.
    let mut p = policy_in(State::ZoomOut1 {
        since: s(0.0),
        resume: Resume::AimDrone,
    });
    let mut o = obs(Some(Det::at(0.0).area(0.05).on(Sensor::Zoom, 6.0)));
    o.zoom = 2.5;
    assert_eq!(p.step(&o, s(1.5)).zoom, ZoomAction::Out);
    // Last seen on the wide sensor: the zoom sensor's area says nothing.
    let mut o = obs(Some(Det::at(0.0).area(0.0001).on(Sensor::Wide, 1.0)));
    o.zoom = 2.5;
    assert_eq!(p.step(&o, s(1.55)).zoom, ZoomAction::Out);
}

#[test]
fn a_running_zoom_is_stopped_when_commit_is_entered() {
    let mut p = policy_in(State::Descent { since: s(0.0) });
    let aligned = Det::at(1.0).offset(0.1, 0.1).dir(0.0, 0.5);
    let mut o = down(obs(Some(aligned.area(0.0005))));
    assert_eq!(p.step(&o, s(1.0)).zoom, ZoomAction::In);
    // Above the zoom sensor's commit area at its lowest factor (0.215: S_max of the wide frame
    // carried to the zoom frame), below Z_min.
    o.detection = Some(aligned.area(0.3).on(Sensor::Zoom, 1.9).build());
    let cmd = p.step(&o, s(1.05));
    assert_eq!((cmd.mode, cmd.zoom), (Mode::Commit, ZoomAction::Stop));
    assert_eq!(p.step(&o, s(1.1)).zoom, ZoomAction::None);
}

#[test]
fn switch_points_follow_the_h20t_fields_of_view() {
    let p = Policy::new(PolicyParams::default(), &h20t());
    let sp = p.switch_points();
    // (7.41/27.32)(7.41 x 9/16 / 27.32) / ((6.29/9)(6.29 x 9/16 / 9)): the streamed 16:9
    // frames' halves on the sensor over the focal lengths.
    let r = (7.41 / 27.32) * (7.41 * 0.5625 / 27.32) / ((6.29 / 9.0) * (6.29 * 0.5625 / 9.0));
    assert!(
        (sp.frame_area_ratio - r).abs() < 1e-12 && (r - 0.151).abs() < 0.001,
        "{r}"
    );
    assert_eq!(sp.zoom_to_wide_above, 0.0325);
    assert!((sp.wide_to_zoom_below - 0.0325 * r * 0.5).abs() < 1e-15);
    // After zoom -> wide the pad is above the way back, by the factor 1 / switch_margin.
    assert!(sp.zoom_to_wide_above * r > sp.wide_to_zoom_below * 1.99);
}

/// A tiny deterministic generator for noise in the flip-flop test.
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Simulate auto zoom and stream switches with the pad's zoom-at-Zmin area fraction following
/// `k(t)`, with 5 % multiplicative noise; returns the number of stream switches.
fn stream_switches(start: Sensor, k: impl Fn(f64) -> f64) -> usize {
    let rig = h20t();
    let mut p = policy_in(State::HorizontalAlignment { since: s(0.0) });
    let r = p.switch_points().frame_area_ratio;
    let mut rng = Lcg(7);
    let (mut sensor, mut zoom, mut zoom_dir) = (start, 2.0_f64, 0.0_f64);
    let mut switches = 0;
    for tick in 0..4000 {
        let t = f64::from(tick) * 0.05;
        let noise = 1.0 + 0.1 * (rng.unit() - 0.5);
        let area = match sensor {
            Sensor::Zoom => k(t) * (zoom / 2.0).powi(2),
            Sensor::Wide | Sensor::Ir => k(t) * r,
        } * noise;
        let shown_zoom = if sensor == Sensor::Zoom { zoom } else { 1.0 };
        let det = Det::at(t).offset(0.05, -0.05).area(area);
        let mut o = obs(Some(det.on(sensor, shown_zoom)));
        o.sensor = Some(sensor);
        o.zoom = shown_zoom;
        let cmd = p.step(&o, s(t));
        assert_eq!(cmd.mode, Mode::HorizontalAlignment);
        zoom_dir = match cmd.zoom {
            ZoomAction::In => 1.0,
            ZoomAction::Out => -1.0,
            ZoomAction::Stop => 0.0,
            ZoomAction::None => zoom_dir,
        };
        zoom = rig.zoom.clamp_zoom(zoom + zoom_dir * 2.0 * 0.05);
        if let Some(StreamSwitch { to }) = cmd.stream {
            sensor = to;
            switches += 1;
        }
    }
    switches
}

#[test]
fn stream_does_not_flip_flop_near_the_switch_points() {
    let high = PolicyParams::default().zoom.area_high;
    // Around the zoom -> wide point (k = S_hi at Zmin), down to 0.6 S_hi: one switch at most.
    let around_out = stream_switches(Sensor::Zoom, |t| high * (1.0 + 0.4 * (t * 0.3).sin()));
    assert_eq!(around_out, 1);
    // Around the wide -> zoom point (k = S_hi m = 0.5 S_hi), up to 0.9 S_hi: one switch.
    let around_in = stream_switches(Sensor::Wide, |t| high * (0.5 + 0.4 * (t * 0.3).cos()));
    assert_eq!(around_in, 1);
    // Hovering exactly at either point with noise only.
    assert!(stream_switches(Sensor::Zoom, |_| high) <= 1);
    assert!(stream_switches(Sensor::Wide, |_| high * 0.5) <= 1);
}

fn ir_pad(inverted: bool) -> PadLayout {
    PadLayout {
        id: "ir".into(),
        name: "IR".into(),
        tags: vec![crate::pad::PadTag {
            id: 564,
            family: crate::pad::TagFamily::Tag36h11,
            scale: 1.0,
            offset: [0.0, 0.0],
        }],
        invert: crate::pad::Inversion {
            wide: false,
            zoom: false,
            ir: inverted,
        },
        sensor: Sensor::Ir,
        yaw_offset_deg: 0.0,
    }
}

#[test]
fn only_an_uninverted_ir_pad_mirrors_the_drone() {
    let passive = Policy::for_pad(PolicyParams::default(), &h20t(), &ir_pad(false));
    let heated = Policy::for_pad(PolicyParams::default(), &h20t(), &ir_pad(true));
    let visual = PadLayout {
        sensor: Sensor::Zoom,
        ..ir_pad(false)
    };
    assert!(passive.reflecting_pad);
    assert!(!heated.reflecting_pad);
    assert!(!Policy::for_pad(PolicyParams::default(), &h20t(), &visual).reflecting_pad);
    assert!(!Policy::new(PolicyParams::default(), &h20t()).reflecting_pad);
}

#[test]
fn a_reflecting_pad_lost_in_descent_commits_and_lost_above_it_climbs() {
    let t0 = 100.0;
    let since = s(t0);
    // Seen last at t0 - 2 (no longer present), on IR, above the pad or 6 deg from nadir.
    let on_ir = |o: Observation| Observation {
        sensor: Some(Sensor::Ir),
        zoom: 1.0,
        ..o
    };
    let above = on_ir(down(obs(Some(
        Det::at(t0 - 2.0).dir(0.0, 1.0).on(Sensor::Ir, 1.0),
    ))));
    let aside = on_ir(down(obs(Some(
        Det::at(t0 - 2.0).dir(0.0, 6.0).on(Sensor::Ir, 1.0),
    ))));
    let drifted = on_ir(down(obs(Some(
        Det::at(t0 - 2.0).dir(0.0, 3.0).on(Sensor::Ir, 1.0),
    ))));
    let never = on_ir(down(obs(None)));
    let descent = State::Descent { since };
    let horizontal = State::HorizontalAlignment { since };
    // (name, state, observation, reflecting pad, expected mode)
    let cases = [
        (
            "descent lost, reflecting",
            descent,
            &above,
            true,
            Mode::Commit,
        ),
        ("descent lost, SPEC", descent, &above, false, Mode::ZoomOut2),
        (
            "descent lost outside Theta_h, reflecting",
            descent,
            &drifted,
            true,
            Mode::Ascent,
        ),
        (
            "horizontal lost above",
            horizontal,
            &above,
            true,
            Mode::Ascent,
        ),
        (
            "horizontal lost above, SPEC",
            horizontal,
            &above,
            false,
            Mode::ZoomOut1,
        ),
        (
            "horizontal lost aside",
            horizontal,
            &aside,
            true,
            Mode::ZoomOut1,
        ),
        (
            "horizontal never seen",
            horizontal,
            &never,
            true,
            Mode::ZoomOut1,
        ),
    ];
    for (name, state, o, reflecting, want) in cases {
        let mut p = policy_in(state);
        p.reflecting_pad = reflecting;
        let cmd = p.step(o, s(t0));
        assert_eq!(cmd.mode, want, "{name}");
        assert_eq!(
            cmd.land,
            want == Mode::Commit,
            "{name}: land on entering Commit"
        );
    }
    // Ascent finds the pad again (the reflection blurred) and resumes Horizontal Alignment.
    let mut p = policy_in(State::Ascent { since });
    p.reflecting_pad = true;
    let seen = on_ir(down(obs(Some(
        Det::at(t0 + 1.0).dir(0.0, 1.0).on(Sensor::Ir, 1.0),
    ))));
    assert_eq!(p.step(&seen, s(t0 + 1.0)).mode, Mode::HorizontalAlignment);
}

#[test]
fn a_reflecting_pad_is_held_beside_nadir_on_ir_and_commit_slides_over_it() {
    let t0 = 100.0;
    let since = s(t0);
    let camera = h20t();
    let ir_area = camera.ir.frame_area_at_unit_distance(1.0);
    let params = PolicyParams::default();
    let sides = params.thresholds.reflecting_standoff_sides;
    assert!(sides > 0.0);
    // A 1 m pad 8 m below: its side spans 1/8 of the unit plane. Held `sides` of it to the
    // right of nadir.
    let side = 1.0 / 8.0;
    let area = side * side / ir_area;
    let standoff_deg = (sides * side).atan().to_degrees();
    let on_ir_at = |phi_u: f64, theta_v: f64, area: f64| {
        let o = down(obs(Some(
            Det::at(t0)
                .offset(phi_u, theta_v)
                .dir(phi_u.atan2(theta_v).to_degrees(), phi_u.hypot(theta_v))
                .psi(0.0)
                .area(area)
                .on(Sensor::Ir, 1.0),
        )));
        Observation {
            sensor: Some(Sensor::Ir),
            zoom: 1.0,
            ..o
        }
    };
    let on_ir = |phi_u: f64, area: f64| on_ir_at(phi_u, 0.0, area);
    let reflecting = |state: State| {
        let mut p = Policy::for_pad(params, &camera, &ir_pad(false));
        p.state = state;
        p
    };
    let horizontal = State::HorizontalAlignment { since };
    let gain = params.gains.horizontal_mps_per_deg;

    // At nadir: Horizontal Alignment moves the aircraft left, so the pad moves right; SPEC's
    // policy (a heated pad) is aligned already and descends.
    let at_nadir = on_ir(0.0, area);
    let cmd = reflecting(horizontal).step(&at_nadir, s(t0));
    assert_eq!(cmd.mode, Mode::HorizontalAlignment);
    assert!(
        (cmd.velocity.right_mps - -gain * standoff_deg).abs() < 0.05,
        "{cmd:?}"
    );
    let mut heated = Policy::for_pad(params, &camera, &ir_pad(true));
    heated.state = horizontal;
    assert_eq!(heated.step(&at_nadir, s(t0)).mode, Mode::Descent);

    // At the standoff it is aligned, and descends there with no sideways correction.
    let held = on_ir(standoff_deg, area);
    let mut p = reflecting(horizontal);
    assert_eq!(p.step(&held, s(t0)).mode, Mode::Descent);
    let cmd = p.step(&held, s(t0 + 0.05));
    assert_eq!(cmd.mode, Mode::Descent);
    assert!(cmd.velocity.right_mps.abs() < 1e-9, "{cmd:?}");
    assert!(cmd.velocity.up_mps < 0.0, "{cmd:?}");
    // Swung round nadir to the other side (the aircraft yawed over it): held there, on the
    // axis nearest to it, instead of flown back across nadir under the reflection.
    let mut p = reflecting(State::Descent { since });
    let cmd = p.step(&on_ir(-standoff_deg, area), s(t0));
    assert_eq!(cmd.mode, Mode::Descent);
    assert!(cmd.velocity.right_mps.abs() < 1e-9, "{cmd:?}");
    assert!(cmd.velocity.up_mps < 0.0, "{cmd:?}");
    // Short of the standoff ahead (where Approach hands over, within `Theta_a` of nadir): pushed
    // straight out ahead, the aircraft backing away, with no sideways chord past nadir; in Yaw
    // Alignment as well, which holds it as Horizontal Alignment does.
    let short = on_ir_at(0.1, standoff_deg / 2.0, area);
    let yaw = State::YawAlignment {
        since,
        gimbal_down_at: Some(s(t0 - 1.0)),
    };
    for state in [horizontal, yaw] {
        let cmd = reflecting(state).step(&short, s(t0));
        assert!(
            (cmd.velocity.forward_mps - gain * (-standoff_deg / 2.0)).abs() < 0.02,
            "{state:?}: {cmd:?}"
        );
        assert!(
            cmd.velocity.right_mps.abs() <= gain * 0.1 + 1e-9,
            "{state:?}: {cmd:?}"
        );
    }
    // Past the descent cone around the standoff on its own side (20 m up, where that still
    // keeps the pad well inside the frame): it holds its height and flies toward the pad.
    let high_side = 1.0 / 20.0;
    let high_standoff_deg = (sides * high_side).atan().to_degrees();
    let wide_deg = high_standoff_deg + params.thresholds.descent_cone_deg + 0.5;
    let mut p = reflecting(State::Descent { since });
    let cmd = p.step(&on_ir(wide_deg, high_side * high_side / ir_area), s(t0));
    assert_eq!(cmd.mode, Mode::Descent);
    assert_eq!(cmd.velocity.up_mps, 0.0, "{cmd:?}");
    assert!(cmd.velocity.right_mps > 0.0, "{cmd:?}");
    // 3 m up the standoff shrinks: the pad's far edge stays within 0.8 of the way to the
    // frame's edge.
    let standoff = Standoff::derive(&camera, sides).unwrap();
    let low_side = 1.0 / 3.0;
    let low = on_ir(0.0, low_side * low_side / ir_area);
    let target = standoff.target(low.detection.as_ref().unwrap()).unwrap();
    let half_width = (camera.ir.fov_deg(1.0).0 / 2.0).to_radians().tan();
    let far_edge = target.phi_u_deg.to_radians().tan() + low_side / 2.0;
    assert!(target.phi_u_deg < (sides * low_side).atan().to_degrees());
    assert!((far_edge / half_width - guards::STANDOFF_PAD_WITHIN).abs() < 1e-9);

    // Large enough to commit (S_max of the wide frame, carried to IR) and held: Commit,
    // which steers toward the pad itself.
    let commit_area = p.commit_points().ir_area_above * 1.05;
    let commit_side = (commit_area * ir_area).sqrt();
    let commit_deg = (sides * commit_side).atan().to_degrees();
    let mut p = reflecting(State::Descent { since });
    let cmd = p.step(&on_ir(commit_deg, commit_area), s(t0));
    assert_eq!((cmd.mode, cmd.land), (Mode::Commit, true));
    let cmd = p.step(&on_ir(commit_deg, commit_area), s(t0 + 1.0));
    assert!(cmd.velocity.right_mps > 0.5, "{cmd:?}");

    // Lost at the standoff in Descent (it left the frame, or the reflection reached it): the
    // handover, as when lost at nadir without a standoff.
    let lost_at_standoff = {
        let mut o = held.clone();
        o.detection.as_mut().unwrap().captured_at = s(t0 - 2.0);
        o
    };
    let cmd = reflecting(State::Descent { since }).step(&lost_at_standoff, s(t0));
    assert_eq!(cmd.mode, Mode::Commit);

    // Not on the wide sensor, where the pad shows no reflection; none with 0 sides.
    let wide = Observation {
        sensor: Some(Sensor::Wide),
        detection: at_nadir.detection.clone().map(|d| PadDetection {
            sensor: Sensor::Wide,
            ..d
        }),
        ..at_nadir.clone()
    };
    assert_eq!(
        reflecting(horizontal).step(&wide, s(t0)).mode,
        Mode::Descent
    );
    let mut none = params;
    none.thresholds.reflecting_standoff_sides = 0.0;
    let mut p = Policy::for_pad(none, &camera, &ir_pad(false));
    p.state = horizontal;
    assert_eq!(p.step(&at_nadir, s(t0)).mode, Mode::Descent);
}

#[test]
fn speeds_ramp_at_the_acceleration_limit_and_stops_are_immediate() {
    let far = obs(Some(Det::at(10.0).offset(0.0, 0.0).dir(0.0, 45.0)));
    let mut p = policy_in(State::Approach { since: s(10.0) });
    p.last_velocity = (s(10.0), Velocity::ZERO);
    // SPEC's Approach asks 2 m/s forward at 45 deg; 1 m/s² lets 0.05 m/s through per 50 ms.
    let mut forward = Vec::new();
    for k in 1..=4 {
        let cmd = p.step(&far, s(10.0 + 0.05 * f64::from(k)));
        assert_eq!(cmd.mode, Mode::Approach);
        forward.push(cmd.velocity.forward_mps);
    }
    for (k, v) in forward.iter().enumerate() {
        assert!((v - 0.05 * (k + 1) as f64).abs() < 1e-9, "{forward:?}");
    }
    // An abort stops at once.
    let abort = Observation {
        abort_requested: true,
        ..far.clone()
    };
    assert_eq!(p.step(&abort, s(10.25)).velocity, Velocity::ZERO);
    // Armed again, the ramp starts from zero.
    let arm = Observation {
        arm_requested: true,
        ..far.clone()
    };
    p.step(&arm, s(20.0));
    p.state = State::Approach { since: s(20.0) };
    let again = obs(Some(Det::at(20.0).offset(0.0, 0.0).dir(0.0, 45.0)));
    let cmd = p.step(&again, s(20.05));
    assert!((cmd.velocity.forward_mps - 0.05).abs() < 1e-9, "{cmd:?}");
}

#[test]
fn a_landing_armed_again_decides_as_a_fresh_policy_would() {
    // A flight depends only on what the policy is given from its arming tick on: `alight
    // replay` starts a fresh policy there. Fly on the wide stream until the policy asks for the
    // zoom stream, abort, tick on unarmed, arm again while the newest detection is from before
    // that request: every command equals a fresh policy's over the same observations (a policy
    // that remembered its request would ignore that frame, and time its own request later).
    let wide = |captured: f64| Observation {
        detection: Some(
            Det::at(captured)
                .offset(0.0, 0.0)
                .dir(0.0, 45.0)
                .area(0.0005)
                .on(Sensor::Wide, 1.0)
                .build(),
        ),
        gimbal: TILTED,
        zoom: 1.0,
        sensor: Some(Sensor::Wide),
        ..Observation::default()
    };
    let armed = |o: Observation| Observation {
        arm_requested: true,
        ..o
    };
    let mut flown = policy_in(State::Idle);
    flown.step(&armed(wide(0.0)), s(0.0));
    let mut requested = None;
    for k in 1..=200 {
        let t = 0.05 * f64::from(k);
        if flown.step(&wide(t), s(t)).stream.is_some() {
            requested = Some(t);
            break;
        }
    }
    let tr = requested.expect("the wide stream's pad fits the zoom stream: a switch is asked");
    let abort = Observation {
        abort_requested: true,
        ..wide(tr + 0.05)
    };
    flown.step(&abort, s(tr + 0.05));
    for k in 2..=6 {
        let t = tr + 0.05 * f64::from(k);
        flown.step(&wide(t), s(t));
    }
    let mut fresh = policy_in(State::Idle);
    let mut switched = 0;
    for k in 0..=120 {
        let t = tr + 0.35 + 0.05 * f64::from(k);
        // The first half second sees a frame captured just before the request.
        let o = if t < tr + 0.85 {
            wide(tr - 0.2)
        } else {
            wide(t)
        };
        let o = if k == 0 { armed(o) } else { o };
        let (a, b) = (flown.step(&o, s(t)), fresh.step(&o, s(t)));
        assert_eq!(a, b, "tick {k} at {t:.2} s");
        switched += usize::from(a.stream.is_some());
    }
    assert!(switched > 0, "the stretch asks for the zoom stream again");
}

/// The velocity `state` settles to (past the acceleration limit) with `d` in view every tick,
/// the gimbal down when `gimbal_down`; and the mode it is in then.
fn settled(state: State, d: Det, gimbal_down: bool) -> (Mode, Velocity) {
    let mut p = policy_in(state);
    let mut last = (Mode::Idle, Velocity::ZERO);
    for k in 1..=80 {
        let at = 10.0 + 0.05 * f64::from(k);
        let o = obs(Some(Det { at: at - 0.01, ..d }));
        let cmd = p.step(&if gimbal_down { down(o) } else { o }, s(at));
        last = (cmd.mode, cmd.velocity);
    }
    last
}

#[test]
fn alignment_and_descent_steer_by_metres_once_the_height_is_known() {
    // SPEC's 0.10 m/s per degree is 0.10 m/s per 1.05 m of ground 60 m up (a time constant of
    // 10 s, which gusts outrun) and 2.9 per second 2 m up (which the live view's latency makes
    // ring). Once the pad estimator knows the height, the gain per metre is kept between
    // ground_mps_per_m and max_ground_mps_per_m; between them SPEC's gain stays. Commit, while
    // the pad is in view, steers at Descent's gain with the same bounds.
    let g = PolicyParams::default().gains;
    let per_m = |h: f64| g.ground_mps_per_m * h.to_radians();
    let max_per_m = |h: f64| g.max_ground_mps_per_m * h.to_radians();
    assert!(per_m(60.0) > 5.0 * g.horizontal_mps_per_deg);
    assert!(per_m(8.0) < g.horizontal_mps_per_deg && max_per_m(8.0) > g.horizontal_mps_per_deg);
    assert!(max_per_m(2.0) < 0.5 * g.horizontal_mps_per_deg);
    // 3 deg ahead on the wide sensor: not aligned (Theta_h 2 deg), inside the descent cone.
    let d = Det::at(10.0)
        .on(Sensor::Wide, 1.0)
        .offset(0.0, 3.0)
        .dir(0.0, 3.0)
        .psi(0.0)
        .area(0.01);
    let ha = State::HorizontalAlignment { since: s(10.0) };
    let descent = State::Descent { since: s(10.0) };
    let commit = State::Commit { since: s(10.0) };
    for (state, mode, spec_gain) in [
        (ha, Mode::HorizontalAlignment, g.horizontal_mps_per_deg),
        (descent, Mode::Descent, g.descent_horizontal_mps_per_deg),
        (commit, Mode::Commit, g.descent_horizontal_mps_per_deg),
    ] {
        for (height, gain) in [
            (None, spec_gain),
            (Some(2.0), max_per_m(2.0)),
            (Some(8.0), spec_gain),
            (Some(60.0), per_m(60.0)),
        ] {
            let d = height.map_or(d, |h| d.at_height(h));
            let (m, v) = settled(state, d, true);
            assert_eq!(m, mode, "{height:?}");
            assert!(
                (v.forward_mps - gain * 3.0).abs() < 1e-9,
                "{mode:?} at {height:?}: {v:?}"
            );
            assert!(v.right_mps.abs() < 1e-9, "{v:?}");
        }
    }
}

#[test]
fn approach_closes_at_a_metric_rate_once_the_height_is_known() {
    // SPEC's forward speed 2.82 sin(theta) closes the last metres by a factor e every h / 2.8
    // seconds (5 s from 15 m up, 53 s from 150 m up); once the height is known the speed is at
    // least ground_mps_per_m per metre of the pad's ground distance h tan(theta), clamped.
    let p = PolicyParams::default();
    let g = p.gains;
    let d = Det::at(10.0).offset(0.0, 0.0).dir(0.0, 5.0);
    let approach = State::Approach { since: s(10.0) };
    let spec = g.approach_forward_mps * 5f64.to_radians().sin();
    let (m, v) = settled(approach, d, false);
    assert_eq!(m, Mode::Approach);
    assert!((v.forward_mps - spec).abs() < 1e-9, "{v:?}");
    let metric = g.ground_mps_per_m * 15.0 * 5f64.to_radians().tan();
    assert!(metric > spec);
    let (_, v) = settled(approach, d.at_height(15.0), false);
    assert!((v.forward_mps - metric).abs() < 1e-9, "{v:?}");
    let (_, v) = settled(approach, d.at_height(150.0), false);
    assert_eq!(v.forward_mps, p.clamps.forward_mps.max, "{v:?}");
}

#[test]
fn auto_zoom_reads_the_pad_at_the_factor_of_now_not_at_its_frame_s() {
    // Zooming out from Z = 4.7 to the lowest factor (2) while frames arrive a second late: the
    // newest frame, captured at Z = 4.7, shows the pad filling 0.033 of it, above area_high.
    // At Z = 2 the pad fills (2 / 4.7)^2 of that, 0.006: inside the band, so no switch to the
    // wide stream (where it would fill 0.001, too small to read). A frame captured at Z = 2
    // showing as much does switch.
    let step = |captured_zoom: f64| {
        let mut p = policy_in(State::HorizontalAlignment { since: s(0.0) });
        let det = Det::at(1.0)
            .offset(0.05, -0.05)
            .area(0.033)
            .on(Sensor::Zoom, captured_zoom);
        let mut o = obs(Some(det));
        o.zoom = 2.0;
        o.sensor = Some(Sensor::Zoom);
        let cmd = p.step(&o, s(1.05));
        assert_eq!(cmd.mode, Mode::HorizontalAlignment);
        (cmd.zoom, cmd.stream)
    };
    assert_eq!(step(4.7), (ZoomAction::None, None));
    assert_eq!(
        step(2.0),
        (ZoomAction::None, Some(StreamSwitch { to: Sensor::Wide }))
    );
}

#[test]
fn descent_slows_its_sink_as_the_pad_drifts_and_holds_beyond_the_cone() {
    // Full sink within Theta_h (2 deg), falling linearly to none at the descent cone (8 deg),
    // none beyond; correcting toward the pad all the while, and still in Descent: a gust no
    // longer stops the descent for Horizontal Alignment (SPEC's stop-and-go).
    let p = PolicyParams::default();
    let th = p.thresholds;
    let g = p.gains;
    let at = |deg: f64| {
        let d = Det::at(10.0)
            .on(Sensor::Wide, 1.0)
            .offset(0.0, deg)
            .dir(0.0, deg)
            .psi(0.0)
            .area(0.01);
        settled(State::Descent { since: s(10.0) }, d, true)
    };
    let half = (th.horizontal_deg + th.descent_cone_deg) / 2.0;
    for (deg, share) in [
        (0.5, 1.0),
        (th.horizontal_deg, 1.0),
        (half, 0.5),
        (th.descent_cone_deg, 0.0),
        (15.0, 0.0),
    ] {
        let (mode, v) = at(deg);
        assert_eq!(mode, Mode::Descent, "{deg} deg");
        assert!(
            (v.up_mps + g.descent_mps * share).abs() < 1e-9,
            "{deg} deg: {v:?}"
        );
        assert!(
            (v.forward_mps - g.descent_horizontal_mps_per_deg * deg).abs() < 1e-9,
            "{deg} deg: {v:?}"
        );
    }
}

#[test]
fn the_wait_to_switch_to_zoom_starts_again_after_any_other_zoom_policy() {
    // On wide with the pad fitting the zoom frame, the switch waits ZOOM_IN_DWELL of
    // consecutive auto-zoom ticks. A tick under another policy (Zoom Out 1 after a loss, say)
    // breaks the wait: back under auto zoom it waits the whole dwell again.
    let params = PolicyParams::default();
    let mut zc = zoom::ZoomControl::new(&h20t(), params.zoom);
    let fitting = Det::at(1.0)
        .offset(0.0, 3.0)
        .area(0.002)
        .on(Sensor::Wide, 1.0)
        .build();
    let mut o = obs(None);
    o.sensor = Some(Sensor::Wide);
    o.zoom = 1.0;
    let mut decide = |policy, t: f64| {
        let d = PadDetection {
            captured_at: s(t - 0.01),
            ..fitting.clone()
        };
        zc.decide(policy, &o, Some(&d), s(t)).1
    };
    assert_eq!(decide(zoom::ZoomPolicy::Auto, 1.0), None);
    assert_eq!(decide(zoom::ZoomPolicy::Out, 2.0), None);
    assert_eq!(decide(zoom::ZoomPolicy::Auto, 4.5), None);
    assert_eq!(decide(zoom::ZoomPolicy::Auto, 7.4), None);
    assert_eq!(
        decide(zoom::ZoomPolicy::Auto, 7.5),
        Some(StreamSwitch { to: Sensor::Zoom })
    );
}

#[test]
fn a_moving_pad_is_followed_and_the_clamps_bound_the_velocity_relative_to_it() {
    // Descent over a pad the estimator is sure drives forward at 4 m/s and right at 1 m/s,
    // the pad 1 deg ahead of nadir: the correction is SPEC's, on top of the pad's velocity.
    let d = Det::at(11.0)
        .offset(0.0, 1.0)
        .dir(0.0, 1.0)
        .on(Sensor::Wide, 1.0)
        .moving_at(4.0, 1.0, 1.5);
    // Fresh detections every tick, as the estimator's estimate for now.
    let at = |d: Det, t: f64| Det { at: t, ..d };
    let mut p = policy_in(State::Descent { since: s(10.0) });
    let mut cmd = p.step(&down(obs(Some(d))), s(11.0));
    // The pad's part ramps at FOLLOW_ACCEL_MPS2, the correction at clamps.accel_mps2: 5 s on
    // both have arrived.
    for k in 1..=100 {
        let t = 11.0 + 0.05 * f64::from(k);
        cmd = p.step(&down(obs(Some(at(d, t)))), s(t));
    }
    assert_eq!(cmd.mode, Mode::Descent);
    let g = PolicyParams::default().gains;
    let v = cmd.velocity;
    assert!(
        (v.forward_mps - (4.0 + g.descent_horizontal_mps_per_deg)).abs() < 1e-9,
        "{v:?}"
    );
    assert!((v.right_mps - 1.0).abs() < 1e-9, "{v:?}");
    // A pad far off to the side: the correction is clamped to 2 m/s relative to the pad, and
    // the sum to clamps.horizontal_mps over the ground.
    let far = Det { phi_u: 40.0, ..d }.moving_at(10.0, 0.0, 1.5);
    let mut p = policy_in(State::HorizontalAlignment { since: s(10.0) });
    for k in 0..=200 {
        let t = 11.0 + 0.05 * f64::from(k);
        cmd = p.step(&down(obs(Some(at(far, t)))), s(t));
    }
    let v = cmd.velocity;
    let c = PolicyParams::default().clamps;
    assert!(
        (v.forward_mps.hypot(v.right_mps) - c.horizontal_mps).abs() < 1e-6,
        "{v:?}"
    );
    // Scaled back along the sum: the correction to the right keeps about its 2 m/s.
    assert!(v.right_mps > 1.9 && v.right_mps <= 2.0, "{v:?}");
}

#[test]
fn a_pad_whose_speed_is_within_its_uncertainty_is_not_followed() {
    let base = Det::at(11.0)
        .offset(0.0, 0.0)
        .dir(0.0, 0.5)
        .on(Sensor::Wide, 1.0);
    let with = |speed: f64, sigma: f64| {
        let mut d = base.moving_at(speed, 0.0, 0.0);
        if let Some(w) = d.pad_velocity.as_mut() {
            w.sigma_mps = sigma;
        }
        let mut p = policy_in(State::Descent { since: s(10.0) });
        let mut cmd = p.step(&down(obs(Some(d))), s(11.0));
        for k in 1..=60 {
            cmd = p.step(&down(obs(Some(d))), s(11.0 + 0.05 * f64::from(k)));
        }
        cmd.velocity.forward_mps
    };
    // Two sigmas or less: noise, not flown; three or more: all of it; between, in proportion.
    assert_eq!(with(0.8, 0.4), 0.0);
    assert!((with(1.2, 0.4) - 1.2).abs() < 1e-9);
    assert!((with(1.0, 0.4) - 0.5).abs() < 1e-9);
    // Below the least speed that counts as moving, never.
    assert_eq!(with(0.25, 0.01), 0.0);
}

#[test]
fn descent_commits_over_a_moving_pad_only_while_matched_with_it() {
    let d = Det::at(11.0)
        .offset(0.1, 0.1)
        .dir(0.0, 0.5)
        .area(0.05)
        .on(Sensor::Wide, 1.0);
    let th = PolicyParams::default().thresholds;
    // Sliding across the pad faster than `matched_mps`: keep descending in velocity mode.
    let sliding = d.moving_at(3.0, 0.0, th.matched_mps * 2.0);
    let mut p = policy_in(State::Descent { since: s(10.0) });
    let cmd = p.step(&down(obs(Some(sliding))), s(11.0));
    assert_eq!((cmd.mode, cmd.land), (Mode::Descent, false));
    // Matched: commit, and the flight controller's landing goes on following the pad.
    let matched = d.moving_at(3.0, 0.0, th.matched_mps * 0.5);
    let cmd = p.step(&down(obs(Some(matched))), s(11.05));
    assert_eq!((cmd.mode, cmd.land), (Mode::Commit, true));
    let mut v = cmd.velocity;
    for k in 2..=40 {
        v = p
            .step(&down(obs(Some(matched))), s(11.0 + 0.05 * f64::from(k)))
            .velocity;
    }
    assert!(v.forward_mps > 2.9, "{v:?}");
}

#[test]
fn a_search_after_losing_a_followed_pad_flies_with_it_for_a_while_then_hovers() {
    // Horizontal Alignment over a pad driving forward at 2 m/s, followed for 2 s.
    let d = Det::at(10.0)
        .offset(0.0, 0.0)
        .dir(0.0, 0.5)
        .on(Sensor::Wide, 1.0)
        .moving_at(2.0, 0.0, 0.0);
    let at = |t: f64| Det { at: t, ..d };
    let mut p = policy_in(State::HorizontalAlignment { since: s(9.0) });
    let mut v = Velocity::ZERO;
    for k in 0..=40 {
        let t = 10.0 + 0.05 * f64::from(k);
        v = p.step(&down(obs(Some(at(t)))), s(t)).velocity;
    }
    assert!((v.forward_mps - 2.0).abs() < 1e-9, "{v:?}");
    // Lost for good at 12 s; the recoveries gave up and the searches began. They fly with the
    // pad's last velocity (the estimator's, along the heading of now) ...
    let last = down(obs(Some(at(12.0))));
    p.state = State::StaticSearch { since: s(18.0) };
    let t_end = 12.0 + signals::SEARCH_FOLLOW.as_secs_f64();
    let mut t = 18.0;
    while t < t_end - 0.01 {
        v = p.step(&last, s(t)).velocity;
        assert!(
            (v.forward_mps - 2.0).abs() < 1e-9,
            "{t}: {v:?} {:?}",
            p.mode()
        );
        t += 0.05;
    }
    assert!(p.mode().is_active());
    // ... until SEARCH_FOLLOW after that detection, then slow down to a hover and stay there.
    for _ in 0..40 {
        t += 0.05;
        v = p.step(&last, s(t)).velocity;
    }
    assert_eq!((v.forward_mps, v.right_mps), (0.0, 0.0), "{v:?}");
    // A search that was not following the pad hovers, whatever the estimator says of it.
    let mut p = policy_in(State::StaticSearch { since: s(13.5) });
    for k in 0..40 {
        let t = 13.5 + 0.05 * f64::from(k);
        let v = p.step(&last, s(t)).velocity;
        assert_eq!((v.forward_mps, v.right_mps), (0.0, 0.0), "{t}: {v:?}");
    }
}

#[test]
fn a_moving_pad_lost_through_a_fixed_lens_climbs_at_once() {
    let t0 = 100.0;
    let since = s(t0);
    // Seen last at t0 - 2 (no longer present), above the pad, the gimbal down.
    let lost = |sensor: Sensor, streaming: Sensor, moving: bool| {
        let mut d = Det::at(t0 - 2.0).dir(0.0, 1.0).on(sensor, 1.0);
        if moving {
            d = d.moving_at(1.0, 0.5, 0.1);
        }
        Observation {
            sensor: Some(streaming),
            zoom: 1.0,
            ..down(obs(Some(d)))
        }
    };
    let descent = State::Descent { since };
    let horizontal = State::HorizontalAlignment { since };
    // (name, state, observation, expected mode)
    let cases = [
        // IR and wide have nothing to zoom out: the moving pad is climbed after.
        (
            "IR, moving, descent",
            descent,
            lost(Sensor::Ir, Sensor::Ir, true),
            Mode::Ascent,
        ),
        (
            "IR, moving, horizontal",
            horizontal,
            lost(Sensor::Ir, Sensor::Ir, true),
            Mode::Ascent,
        ),
        (
            "wide, moving, horizontal",
            horizontal,
            lost(Sensor::Wide, Sensor::Wide, true),
            Mode::Ascent,
        ),
        // A still pad: SPEC's recoveries.
        (
            "IR, still, descent",
            descent,
            lost(Sensor::Ir, Sensor::Ir, false),
            Mode::ZoomOut2,
        ),
        (
            "IR, still, horizontal",
            horizontal,
            lost(Sensor::Ir, Sensor::Ir, false),
            Mode::ZoomOut1,
        ),
        // Last seen through the zoom lens, now streaming wide: lost in the switch, SPEC.
        (
            "switched to wide, moving, horizontal",
            horizontal,
            lost(Sensor::Zoom, Sensor::Wide, true),
            Mode::ZoomOut1,
        ),
    ];
    for (name, state, o, want) in cases {
        let mut p = policy_in(state);
        assert_eq!(p.step(&o, s(t0)).mode, want, "{name}");
    }
}
