//! Closed-loop scenarios: the policy flies the point-mass world (no images) from SPEC §7's
//! longest start and from nearby starts, and lands on the pad.

use alight_core::{CameraRig, GimbalAngles, Mode, PolicyParams, Sensor};
use alight_sim::pointmass::{self, PointMassOutcome, PointMassStart};
use std::time::Duration;

fn fly(start: PointMassStart) -> PointMassOutcome {
    let outcome = pointmass::run(
        &start,
        PolicyParams::default(),
        &CameraRig::h20t(),
        Duration::from_millis(50),
        Duration::from_secs(1200),
    )
    .expect("valid start");
    for (t, mode) in &outcome.modes {
        eprintln!("t={:.1}s  {mode}", t.as_secs_f64());
    }
    eprintln!("error {:.4} m, landed {}", outcome.error_m, outcome.landed);
    outcome
}

fn tilted(theta_g_deg: f64) -> GimbalAngles {
    GimbalAngles {
        phi_g_deg: 0.0,
        theta_g_deg,
    }
}

/// Modes in the order first entered, to check the landing went through the whole method.
fn first_entries(o: &PointMassOutcome) -> Vec<Mode> {
    let mut seen = Vec::new();
    for &(_, m) in &o.modes {
        if !seen.contains(&m) {
            seen.push(m);
        }
    }
    seen
}

#[test]
fn lands_from_168_m_and_102_m_altitude_with_the_pad_behind() {
    let o = fly(PointMassStart {
        distance_m: 168.0,
        altitude_m: 102.0,
        pad_bearing_deg: 180.0,
        pad_yaw_deg: 40.0,
        pad_side_m: 1.2,
        sensor: Sensor::Zoom,
        zoom: 4.0,
        gimbal: tilted(45.0),
        wind_mps: [0.0, 0.0],
        hidden: Vec::new(),
    });
    assert!(o.landed, "{:?}", o.modes);
    assert!(o.error_m < 0.2, "landing error {} m", o.error_m);
    let order = first_entries(&o);
    let method = [
        Mode::StaticSearch,
        Mode::SearchDown,
        Mode::AimCamera,
        Mode::AimDrone,
        Mode::Approach,
        Mode::YawAlignment,
        Mode::HorizontalAlignment,
        Mode::Descent,
        Mode::Commit,
        Mode::Landed,
    ];
    let positions: Vec<usize> = method
        .iter()
        .map(|m| {
            order
                .iter()
                .position(|x| x == m)
                .expect("every stage visited")
        })
        .collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "{order:?}");
    // From 102 m the pad outgrows the zoom sensor at its lowest factor: one switch to wide.
    assert_eq!(
        o.streams.iter().map(|&(_, s)| s).collect::<Vec<_>>(),
        [Sensor::Wide]
    );
}

#[test]
fn lands_from_almost_straight_above() {
    let o = fly(PointMassStart {
        distance_m: 3.0,
        altitude_m: 30.0,
        pad_bearing_deg: 20.0,
        pad_yaw_deg: -25.0,
        pad_side_m: 1.2,
        sensor: Sensor::Zoom,
        zoom: 2.0,
        gimbal: tilted(10.0),
        wind_mps: [0.0, 0.0],
        hidden: Vec::new(),
    });
    assert!(o.landed, "{:?}", o.modes);
    assert!(o.error_m < 0.2, "landing error {} m", o.error_m);
}

#[test]
fn lands_with_the_pad_to_the_side() {
    let o = fly(PointMassStart {
        distance_m: 40.0,
        altitude_m: 25.0,
        pad_bearing_deg: 90.0,
        pad_yaw_deg: 170.0,
        pad_side_m: 1.5,
        sensor: Sensor::Zoom,
        zoom: 3.0,
        gimbal: tilted(50.0),
        wind_mps: [0.0, 0.0],
        hidden: Vec::new(),
    });
    assert!(o.landed, "{:?}", o.modes);
    assert!(o.error_m < 0.2, "landing error {} m", o.error_m);
}

#[test]
fn lands_in_a_light_steady_drift() {
    let o = fly(PointMassStart {
        distance_m: 30.0,
        altitude_m: 20.0,
        pad_bearing_deg: -30.0,
        pad_yaw_deg: 10.0,
        pad_side_m: 1.2,
        sensor: Sensor::Zoom,
        zoom: 2.0,
        gimbal: tilted(55.0),
        wind_mps: [0.05, -0.03],
        hidden: Vec::new(),
    });
    assert!(o.landed, "{:?}", o.modes);
    assert!(o.error_m < 0.2, "landing error {} m", o.error_m);
}

#[test]
fn lands_on_ir_without_zoom_or_stream_switches() {
    let o = fly(PointMassStart {
        distance_m: 12.0,
        altitude_m: 15.0,
        pad_bearing_deg: 45.0,
        pad_yaw_deg: 90.0,
        pad_side_m: 1.2,
        sensor: Sensor::Ir,
        zoom: 2.0,
        gimbal: tilted(30.0),
        wind_mps: [0.0, 0.0],
        hidden: Vec::new(),
    });
    assert!(o.landed, "{:?}", o.modes);
    assert!(o.error_m < 0.2, "landing error {} m", o.error_m);
    assert!(o.streams.is_empty(), "{:?}", o.streams);
}

/// The mode at time `t` of a run.
fn mode_at(o: &PointMassOutcome, t: f64) -> Mode {
    let t = Duration::from_secs_f64(t);
    o.modes
        .iter()
        .take_while(|&&(at, _)| at <= t)
        .last()
        .map_or(Mode::Idle, |&(_, m)| m)
}

#[test]
fn recovers_from_the_pad_hidden_during_approach_and_during_descent() {
    let secs = Duration::from_secs_f64;
    // A clean run first, to place the first occlusion inside Approach.
    let mut start = PointMassStart {
        distance_m: 20.0,
        altitude_m: 10.0,
        pad_bearing_deg: 60.0,
        pad_yaw_deg: 15.0,
        pad_side_m: 1.2,
        sensor: Sensor::Zoom,
        zoom: 2.0,
        gimbal: tilted(50.0),
        wind_mps: [0.0, 0.0],
        hidden: Vec::new(),
    };
    let clean = fly(start.clone());
    let entered = |m: Mode| {
        clean
            .modes
            .iter()
            .find(|&&(_, x)| x == m)
            .map(|&(t, _)| t.as_secs_f64())
            .expect("visited")
    };
    let approach = entered(Mode::Approach) + 2.0;
    // Hidden 2 s in Approach (Zoom Out 1, then back to Approach) and, in the run with that
    // occlusion, 7 s in Descent (Zoom Out 2 for 5 s, then Ascent, then reacquired).
    start.hidden = vec![(secs(approach), secs(approach + 2.0))];
    let once = fly(start.clone());
    assert_eq!(mode_at(&once, approach + 1.5), Mode::ZoomOut1);
    assert!(
        once.landed && once.error_m < 0.2,
        "{:?} {}",
        once.modes,
        once.error_m
    );
    let descent_once = once
        .modes
        .iter()
        .find(|&&(_, x)| x == Mode::Descent)
        .map(|&(t, _)| t.as_secs_f64())
        .expect("descends")
        + 2.0;
    start
        .hidden
        .push((secs(descent_once), secs(descent_once + 7.0)));
    let twice = fly(start);
    assert_eq!(mode_at(&twice, descent_once + 1.0), Mode::ZoomOut2);
    assert_eq!(mode_at(&twice, descent_once + 6.0), Mode::Ascent);
    let after = |m: Mode, t: f64| {
        twice
            .modes
            .iter()
            .any(|&(at, x)| x == m && at.as_secs_f64() > t)
    };
    assert!(
        after(Mode::HorizontalAlignment, descent_once + 7.0),
        "{:?}",
        twice.modes
    );
    assert!(
        twice.landed && twice.error_m < 0.2,
        "{:?} {}",
        twice.modes,
        twice.error_m
    );
}
