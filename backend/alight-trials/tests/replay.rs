//! `alight replay` on logs that `alight sim --log` writes: a realistic landing (latency,
//! dropped frames, the estimator, the H.264 live view) replays exactly with its own policy, and
//! a changed policy differs first where the change first matters.

use alight_config::Config;
use alight_core::Mode;
use alight_sim::Scenario;
use alight_trials::{run_scenario, Outcome, Setup};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn a_simulated_flight_replays_exactly_and_a_changed_gain_differs_from_its_mode_on() {
    let cfg = Config::load(&repo().join("config/alight.toml")).expect("shipped config is valid");
    let setup = Setup::from_config(&cfg);
    let path = repo().join("config/scenarios/active-ir-15m-realistic.toml");
    let scenario = Scenario::load(&path).expect("preset");
    let dir = tempfile::tempdir().expect("temp dir");
    let run = run_scenario(&scenario, &setup, scenario.seed, Some(dir.path())).expect("run");
    assert_eq!(run.outcome, Outcome::Landed, "{run:?}");
    let log = dir
        .path()
        .join(format!("{}-seed{}.jsonl", scenario.name, scenario.seed));
    let text = std::fs::read_to_string(&log).expect("the log");
    let (header, ticks) = alight_autopilot::read_log(&text).expect("a replayable log");
    assert_eq!(header.version, alight_autopilot::FLIGHT_LOG_VERSION);
    assert_eq!(
        ticks.len(),
        text.lines().count() - 1,
        "every tick but the header"
    );

    let same = alight_autopilot::replay(&header, header.policy, &ticks).expect("replay");
    assert_eq!((same.differing_ticks, &same.first_difference), (0, &None));
    assert_eq!(same.recorded_modes, same.replayed_modes);
    assert_eq!(
        same.recorded_modes.last().map(|m| m.mode),
        Some(Mode::Landed)
    );

    // Half the yaw gain: nothing changes before Yaw Alignment, and there the yaw rate is the
    // first thing to change, to a slower turn.
    let mut changed = header.policy;
    changed.gains.yaw_alignment_dps_per_deg *= 0.5;
    let other = alight_autopilot::replay(&header, changed, &ticks).expect("replay");
    let yaw_from = same
        .recorded_modes
        .iter()
        .find(|m| m.mode == Mode::YawAlignment)
        .expect("the landing aligned its yaw")
        .time_s;
    let d = other.first_difference.expect("the gain changes a command");
    assert!(other.differing_ticks > 0);
    assert!(d.time_s >= yaw_from, "{d:?}");
    assert_eq!(
        (d.recorded.mode, d.fields.as_slice()),
        (Mode::YawAlignment, &["velocity"][..])
    );
    let (r, p) = (d.recorded.velocity, d.replayed.velocity);
    assert!(p.yaw_rate_dps.abs() < r.yaw_rate_dps.abs(), "{r:?} {p:?}");
    assert_eq!(
        (p.forward_mps, p.right_mps, p.up_mps),
        (r.forward_mps, r.right_mps, r.up_mps)
    );
}

#[test]
fn a_log_without_a_header_or_with_another_version_is_refused() {
    use alight_autopilot::ReplayError;
    let tick = r#"{"pad":"visual","time_s":0.0}"#;
    assert_eq!(
        alight_autopilot::read_log(tick).unwrap_err(),
        ReplayError::NoHeader
    );
    assert_eq!(
        alight_autopilot::read_log(&format!("{{\"version\":7}}\n{tick}")).unwrap_err(),
        ReplayError::Version { found: 7 }
    );
    assert_eq!(
        alight_autopilot::read_log("").unwrap_err(),
        ReplayError::NoTicks
    );
    let e = alight_autopilot::read_log("{\"version\":1}\n").unwrap_err();
    assert!(matches!(e, ReplayError::Line { line: 1, .. }), "{e:?}");
}
