//! Whole landings through alight's MAVLink backend: the service (loop thread, detector, API)
//! flies `MavlinkVehicle` against the simulated ArduCopter (`alight_sim::mavlink_fc`) over
//! loopback UDP, the camera's frames rendered by the world, encoded with libx264 and streamed
//! over UDP to the backend's libavformat reader. Nothing is lock-step: the world follows the
//! clock on its own thread, as a flight controller does. Besides the landing: the link lost
//! during the approach, the pilot taking the aircraft, and an operator's abort.

mod common;

use alight_core::Mode;
use alight_onboard::mavlink_sim::{self, MavlinkWorld};
use alight_service::{server, ServiceSettings, StartOptions};
use alight_sim::mavlink_fc::SimAutopilot;
use alight_sim::scenario::{Fault, Scenario};
use alight_vehicle::FlightStatus;
use common::{command_is_zero, has_event, Service, LANDINGS, SCENARIO, TOKEN};
use std::time::Duration;

/// World (and loop) seconds per wall second. Lower than the lock-step tests' 4: here every
/// frame is rendered, encoded, sent and decoded in real time.
const SCALE: f64 = 2.0;
/// Generous wall-clock limit for the landing on a loaded machine (about 31 s at 2x beside two
/// busy loops).
const LANDING_LIMIT: Duration = Duration::from_secs(600);
/// For a change that takes the loop a few ticks (an abort, the pilot's override), wall clock.
const SHORT: Duration = Duration::from_secs(60);

/// A world for `scenario` behind the simulated ArduCopter, alight's service flying it.
struct Flight {
    s: Service,
    autopilot: SimAutopilot,
}

async fn fly(faults: Vec<Fault>) -> Flight {
    let config = common::config();
    let mut scenario = Scenario::load(&common::repo().join(SCENARIO)).expect("scenario");
    scenario.faults.extend(faults);
    let cfg = config.clone();
    let world = tokio::task::spawn_blocking(move || mavlink_sim::world(&cfg, &scenario, SCALE))
        .await
        .unwrap()
        .expect("the world and alight's backend connected to it");
    let MavlinkWorld {
        autopilot,
        pilot,
        epoch,
        ..
    } = world;

    let data = tempfile::tempdir().expect("temp dir");
    let mut settings = ServiceSettings::from_config(&config, Some("127.0.0.1:0".parse().unwrap()));
    settings.data_dir = data.path().to_path_buf();
    settings.token = Some(TOKEN.into());
    let mut options = StartOptions::from_config(&config, SCALE);
    options.loop_options.epoch = Some(epoch);
    options.env_token = None;
    options.notify = None;
    let running = server::start(pilot, &settings, options)
        .await
        .expect("service starts");
    let s = Service {
        base: running.url(),
        running,
        http: reqwest::Client::new(),
        data,
    };
    let r = s.post("/api/arm").await;
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap_or_default());
    Flight { s, autopilot }
}

fn seconds(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

/// The world's horizontal speed, m/s.
fn world_speed(autopilot: &SimAutopilot) -> f64 {
    let v = autopilot.sim().truth().velocity_ned_mps;
    v[0].hypot(v[1])
}

/// Waits (wall clock) until the world's aircraft hovers: below 0.2 m/s horizontally.
async fn wait_for_hover(autopilot: &SimAutopilot, what: &str) {
    let deadline = tokio::time::Instant::now() + SHORT;
    loop {
        let speed = world_speed(autopilot);
        if speed < 0.2 {
            return;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the aircraft still flies at {speed:.2} m/s {what}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The landing ended in `st` (Aborted): authority released, the world's aircraft hovers, no
/// motion commanded from the abort on. Returns the flight log and the abort's line.
async fn ended_in_a_hover(
    f: Flight,
    st: &alight_service::runner::Status,
    what: &str,
) -> (Vec<serde_json::Value>, usize) {
    assert!(!st.record.vehicle.authority);
    wait_for_hover(&f.autopilot, what).await;
    f.s.running.stop().await.unwrap();
    let lines = common::flight_lines(f.s.data.path());
    let i = lines
        .iter()
        .position(|l| l["mode"] == "aborted")
        .expect("the abort recorded");
    assert!(
        lines[i..].iter().all(command_is_zero),
        "motion commanded {what}"
    );
    (lines, i)
}

async fn landed_on_the_pad(f: &Flight) {
    let landed =
        f.s.wait_for("landed", LANDING_LIMIT, |st| {
            matches!(st.record.mode, Mode::Landed | Mode::Aborted)
        })
        .await;
    assert_eq!(
        landed.record.mode,
        Mode::Landed,
        "the landing ended in {}",
        landed.record.mode
    );
    let touchdown = f
        .autopilot
        .sim()
        .touchdown()
        .expect("the world saw the touchdown");
    println!("MAVLink landing: touchdown {touchdown:?}");
    assert!(
        touchdown.on_pad,
        "the aircraft touched down off the pad: {touchdown:?}"
    );
    // Landed in GUIDED (precland = "alight"), alight let go with LAND: the motors stop.
    let deadline = tokio::time::Instant::now() + SHORT;
    while f.autopilot.sim().flight_status() != FlightStatus::Stopped {
        assert!(
            tokio::time::Instant::now() < deadline,
            "the aircraft was never disarmed: {:?}",
            f.autopilot.sim().flight_status()
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_landing_through_mavlink_on_the_simulated_arducopter() {
    let _one = LANDINGS.lock().await;
    let f = fly(Vec::new()).await;
    landed_on_the_pad(&f).await;
    f.s.running.stop().await.unwrap();
}

/// The link silent both ways for 8 s of the approach (the aircraft's heartbeat times out after
/// 3 s): alight commands no motion from the loss to the link's return, and then lands.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_link_lost_during_the_approach_holds_and_the_landing_goes_on() {
    let _one = LANDINGS.lock().await;
    let f = fly(vec![Fault::TelemetryDropout {
        from: seconds(9.0),
        to: seconds(17.0),
    }])
    .await;
    landed_on_the_pad(&f).await;
    f.s.running.stop().await.unwrap();
    let lines = common::flight_lines(f.s.data.path());
    let lost = lines
        .iter()
        .position(|l| has_event(l, "link_lost", None))
        .expect("the loss recorded");
    let restored = lines[lost..]
        .iter()
        .position(|l| has_event(l, "link_restored", None))
        .map(|i| lost + i)
        .expect("the return recorded");
    let still = &lines[lost..restored];
    assert!(
        still.iter().all(command_is_zero),
        "motion commanded while the link was down: {:?}",
        still
            .iter()
            .find(|l| !command_is_zero(l))
            .map(|l| &l["command"])
    );
    let t = |i: usize| lines[i]["time_s"].as_f64().unwrap();
    assert!(
        t(restored) - t(lost) > 3.0,
        "the link was down {:.1} s of the 8",
        t(restored) - t(lost)
    );
}

/// The pilot's sticks during the approach: the simulated ArduCopter leaves GUIDED for LOITER,
/// alight sees authority gone, aborts, and sends no more motion; the aircraft hovers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_pilot_taking_the_aircraft_during_the_approach_ends_the_landing() {
    let _one = LANDINGS.lock().await;
    let f = fly(vec![Fault::StickOverride {
        from: seconds(10.0),
        to: seconds(11.0),
        sticks: alight_vehicle::Sticks {
            pitch: 0.5,
            ..Default::default()
        },
    }])
    .await;
    let st =
        f.s.wait_for("aborted", LANDING_LIMIT, |st| {
            matches!(st.record.mode, Mode::Aborted | Mode::Landed)
        })
        .await;
    assert_eq!(
        st.record.mode,
        Mode::Aborted,
        "the pilot's sticks did not end it"
    );
    ended_in_a_hover(f, &st, "after the pilot took the aircraft").await;
}

/// An operator's abort during the approach: Aborted at once, authority released, the aircraft
/// hovers.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_abort_during_the_approach_hovers() {
    let _one = LANDINGS.lock().await;
    let f = fly(Vec::new()).await;
    f.s.wait_for("approach", LANDING_LIMIT, |st| {
        st.record.mode == Mode::Approach
    })
    .await;
    let r = f.s.post("/api/abort").await;
    assert_eq!(r.status(), 202);
    let st =
        f.s.wait_for("aborted", SHORT, |st| st.record.mode == Mode::Aborted)
            .await;
    assert!(!st.record.armed);
    let (lines, i) = ended_in_a_hover(f, &st, "after the abort").await;
    assert_eq!(lines[i - 1]["mode"], "approach");
}
