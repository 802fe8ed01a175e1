//! Whole landings through the simulator: rendered frames, the real detector, the production
//! control loop and policy. Each test flies at least one full landing, so they are the slowest
//! tests of the workspace; the wall time of each is printed (`--nocapture`).

use alight_config::Config;
use alight_core::angle::wrap_deg;
use alight_core::estimate::EstimateUpdate;
use alight_core::Mode;
use alight_sim::scenario::Fault as SimFault;
use alight_sim::scenario::{Decoy, TerrainSpec};
use alight_sim::Scenario;
use alight_trials::{run_scenario, run_with, Outcome, RunResult, Setup};
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn setup() -> Setup {
    let cfg = Config::load(&repo().join("config/alight.toml")).expect("shipped config is valid");
    Setup::from_config(&cfg)
}

fn preset(name: &str) -> Scenario {
    Scenario::load(&repo().join("config/scenarios").join(name)).expect("preset is valid")
}

fn fly(s: &Scenario) -> RunResult {
    let r = run_scenario(s, &setup(), s.seed, None).expect("the run is carried out");
    println!(
        "{}: {:?} on_pad={} error={:?} sim {:.1} s, wall {:.1} s (real-time factor {:.2})",
        s.name,
        r.outcome,
        r.on_pad,
        r.error_m,
        r.sim_s,
        r.wall_s,
        r.sim_s / r.wall_s
    );
    r
}

fn assert_landed_on_pad(r: &RunResult) {
    assert_eq!(r.outcome, Outcome::Landed, "modes: {:?}", r.modes);
    assert!(r.on_pad, "touched down {:?} m from the centre", r.error_m);
    assert_eq!(r.modes.last().map(|m| m.1), Some(Mode::Landed));
    assert!(r.modes.iter().any(|m| m.1 == Mode::Commit));
}

#[test]
fn visual_168m_preset_lands_on_the_pad() {
    assert_landed_on_pad(&fly(&preset("visual-168m.toml")));
}

#[test]
fn active_ir_preset_lands_on_the_pad() {
    assert_landed_on_pad(&fly(&preset("active-ir-15m.toml")));
}

#[test]
fn passive_ir_preset_lands_on_the_pad() {
    assert_landed_on_pad(&fly(&preset("passive-ir-14m.toml")));
}

#[test]
fn antagonistic_preset_loses_the_pad_searches_again_and_still_lands() {
    let r = fly(&preset("antagonistic.toml"));
    assert_landed_on_pad(&r);
    let modes: Vec<Mode> = r.modes.iter().map(|m| m.1).collect();
    let lost = modes.iter().position(|m| *m == Mode::ZoomOut1);
    let lost = lost.unwrap_or_else(|| panic!("zoom_out_1 when the pad is covered: {modes:?}"));
    assert!(
        modes[lost..].contains(&Mode::StaticSearch),
        "a restarted search after the pad was lost: {modes:?}"
    );
}

/// SPEC §7's second loss, in Descent: the pad is covered for 8 s from the first tick of
/// Descent, seen for 0.6 s, then covered for 20 s more. The covering times are found by
/// flying the preset without its later faults first: runs are deterministic, so the second
/// flight is the same one up to the covering.
#[test]
fn pad_lost_in_descent_zooms_out_ascends_searches_again_and_still_lands() {
    let mut s = preset("antagonistic.toml");
    s.faults
        .retain(|f| !matches!(f, SimFault::PadHidden { from, .. } if from.as_secs_f64() > 60.0));
    let mut descent_at = None;
    run_with(&s, &setup(), s.seed, None, |record, _| {
        if record.mode == Mode::Descent {
            descent_at = Some(record.time_s);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    })
    .expect("the run is carried out");
    let t = descent_at.expect("the preset reaches Descent");
    let secs = Duration::from_secs_f64;
    s.faults.push(SimFault::PadHidden {
        from: secs(t + 0.01),
        to: secs(t + 8.0),
    });
    s.faults.push(SimFault::PadHidden {
        from: secs(t + 8.6),
        to: secs(t + 29.0),
    });
    s.name = "antagonistic-descent-loss".into();
    let r = fly(&s);
    assert_landed_on_pad(&r);
    let modes: Vec<Mode> = r.modes.iter().map(|m| m.1).collect();
    let at = |m: Mode| modes.iter().position(|x| *x == m);
    let ascent = at(Mode::Ascent).expect("an ascent after the pad was lost in descent");
    assert!(at(Mode::ZoomOut1).is_some(), "zoom_out_1: {modes:?}");
    assert!(at(Mode::ZoomOut2).is_some_and(|z| z < ascent), "{modes:?}");
    assert!(
        modes[ascent..].contains(&Mode::StaticSearch),
        "a restarted search after the ascent: {modes:?}"
    );
}

#[test]
fn a_decoy_alone_in_view_while_the_pad_is_hidden_is_never_followed() {
    // A copy of the pad 1.6 m west of it (as close as two copies lie apart), beyond the pad
    // from the start (which sees the pad first, the larger). In Descent below 12 m, where the
    // decoy lies wholly inside the IR frame (8 deg left of nadir, its far edge 10 deg; the
    // frame's half width 20 deg, so a metre of drift keeps it in), the pad is hidden for
    // 1.5 s, leaving the decoy the only copy in view: a jump no motion explains, which the pad
    // estimator rejects. Followed, it would be 8 deg and more off the pad's direction. (At
    // 2.2 m a gust that carried the aircraft a metre east took the decoy out of the frame.)
    let mut s = preset("active-ir-15m.toml");
    s.decoys.push(Decoy {
        north_m: 0.0,
        east_m: -1.6,
        yaw_deg: s.pad.yaw_deg,
        side_m: s.pad.side_m,
    });
    let mut descent_at = None;
    run_with(&s, &setup(), s.seed, None, |record, truth| {
        if record.mode == Mode::Descent && truth.height_above_pad_m < 12.0 {
            descent_at = Some(record.time_s);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    })
    .expect("the run is carried out");
    let t = descent_at.expect("the preset descends below 12 m");
    let secs = Duration::from_secs_f64;
    s.faults.push(SimFault::PadHidden {
        from: secs(t + 0.5),
        to: secs(t + 2.0),
    });
    s.name = "active-ir-15m-decoy".into();
    let mut worst: f64 = 0.0;
    let mut rejected = 0;
    let r = run_with(&s, &setup(), s.seed, None, |record, truth| {
        if let Some(EstimateUpdate::Rejected { .. }) = record.estimate_update {
            rejected += 1;
        }
        if let Some(a) = &record.angles {
            if truth.height_above_pad_m > 3.0 {
                worst = worst.max((a.theta - truth.theta_deg).abs());
            }
        }
        ControlFlow::Continue(())
    })
    .expect("the run is carried out");
    println!(
        "{}: {:?}, worst theta error {worst:.2} deg, {rejected} detections rejected",
        s.name, r.error_m
    );
    assert_landed_on_pad(&r);
    assert!(
        worst < 2.0,
        "followed something else than the pad: {worst} deg"
    );
    // The decoy was in view and seen: the check above is not passed by a decoy out of sight.
    assert!(rejected >= 1, "{rejected} detections rejected");
}

#[test]
fn a_car_driving_off_at_5_mps_is_kept_in_view_and_landed_on() {
    // 20 m behind it and 25 m up, on the zoom sensor: the pad's direction turns at about
    // 9 deg/s, and the first frame arrives 0.85 s after its capture.
    let mut s = preset("moving-car-realistic.toml");
    let motion = s.pad.motion.expect("the preset's pad moves");
    s.pad.motion = Some(motion.with_speed(5.0));
    let r = fly(&s);
    assert_landed_on_pad(&r);
    assert!(!r.hard, "closing at {:?} m/s", r.closing_speed_mps);
}

#[test]
fn a_heaving_boat_deck_is_landed_on_without_a_hard_touchdown() {
    let r = fly(&preset("moving-boat-realistic.toml"));
    assert_landed_on_pad(&r);
    assert!(!r.hard, "closing at {:?} m/s", r.closing_speed_mps);
}

#[test]
fn pad_10m_above_takeoff_on_rough_terrain_lands() {
    let s = preset("rough-terrain.toml");
    assert!(s.pad.height_m == 10.0 && matches!(s.terrain, TerrainSpec::Rough { .. }));
    assert_landed_on_pad(&fly(&s));
}

#[test]
fn computed_direction_matches_the_true_direction_within_0_2_deg_at_capture_0_3_now() {
    let s = preset("active-ir-15m.toml");
    // A pad known to lie still (`estimator.pad_speed_sigma_mps = 0`): before the height is
    // learnt, the estimate carries the direction through the aircraft's turn only, which the
    // comparison at the capture below assumes. A pad that may move has its direction's rate
    // extrapolated from the first detections on (a first rate from two detections 0.3 s
    // apart, noisy by a few tenths of a degree per second).
    let mut setup = setup();
    setup.policy.estimator.pad_speed_sigma_mps = 0.0;
    setup.policy.estimator.pad_accel_sigma_mps2 = 0.0;
    // The truth at every tick, by time. Once the pad estimator has learnt the height from the
    // aircraft's motion, the loop's angles are the pad's direction now, and are compared with
    // the truth now. Before, it can carry a detection only through the aircraft's turn: its
    // angles are compared with the truth at the frame's capture (frames are captured at tick
    // times), turned through the aircraft's true turn since.
    let mut truth_at: HashMap<u64, (f64, f64, f64)> = HashMap::new();
    let mut compared = 0;
    let mut now_compared = 0;
    let mut worst: f64 = 0.0;
    let rig = setup.hardware.rig.clone();
    let r = run_with(&s, &setup, s.seed, None, |record, truth| {
        let key = (truth.time_s * 1000.0).round() as u64;
        truth_at.insert(key, (truth.phi_deg, truth.theta_deg, truth.heading_deg));
        let (Some(a), Some(d)) = (&record.angles, &record.detection) else {
            return ControlFlow::Continue(());
        };
        // Only while the whole pad is in the frame: once the pad overfills the frame (the
        // last metres of Commit) its centre is extrapolated from a partly visible tag.
        let inside = record.sensor.is_some_and(|sensor| {
            let m = rig.sensor(sensor);
            let (w, h) = (f64::from(m.width_px), f64::from(m.height_px));
            d.corners
                .iter()
                .all(|c| (0.0..=w).contains(&c[0]) && (0.0..=h).contains(&c[1]))
        });
        if !inside {
            return ControlFlow::Continue(());
        }
        let learnt = record.estimate.is_some_and(|e| e.height_m.is_some());
        let captured = if learnt {
            key
        } else {
            ((record.time_s - d.age_ms / 1000.0) * 1000.0).round() as u64
        };
        let Some(&(phi_then, theta, heading_then)) = truth_at.get(&captured) else {
            return ControlFlow::Continue(());
        };
        let phi = wrap_deg(phi_then - wrap_deg(truth.heading_deg - heading_then));
        now_compared += usize::from(learnt);
        // The direction now is read through the estimate's prediction (its learnt height and
        // the telemetry's odometry since the frame): a little less exact than at the capture.
        let limit = if learnt { 0.3 } else { 0.2 };
        let d_theta = (a.theta - theta).abs();
        assert!(
            d_theta < limit,
            "t={}: theta {} vs true {theta}",
            record.time_s,
            a.theta
        );
        worst = worst.max(d_theta);
        // Pan is undefined at nadir and amplified near it: compare away from it.
        if theta > 10.0 {
            let d_phi = wrap_deg(a.phi - phi).abs();
            assert!(
                d_phi < limit,
                "t={}: phi {} vs true {phi}",
                record.time_s,
                a.phi
            );
            worst = worst.max(d_phi);
        }
        compared += 1;
        ControlFlow::Continue(())
    })
    .expect("the run is carried out");
    println!(
        "compared {compared} detections ({now_compared} with the truth now), worst error \
         {worst:.3} deg"
    );
    assert!(
        compared > 50 && now_compared > compared / 2,
        "only {compared} detections compared ({now_compared} now): {:?}",
        r.modes
    );
}

#[test]
fn same_seed_gives_the_same_result_twice() {
    let s = preset("active-ir-15m.toml");
    let (a, b) = (fly(&s), fly(&s));
    assert_eq!(a.outcome, b.outcome);
    assert_eq!(a.error_m, b.error_m);
    assert_eq!(a.sim_s, b.sim_s);
    assert_eq!(a.modes, b.modes);
}
