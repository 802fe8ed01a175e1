//! A whole landing through alight's MAVLink backend: the service (loop thread, detector, API)
//! flies `MavlinkVehicle` against the simulated ArduCopter (`alight_sim::mavlink_fc`) over
//! loopback UDP, the camera's frames rendered by the world, encoded with libx264 and streamed
//! over UDP to the backend's libavformat reader. Nothing is lock-step: the world follows the
//! clock on its own thread, as a flight controller does.

mod common;

use alight_core::Mode;
use alight_service::mavlink_sim::{self, MavlinkWorld};
use alight_service::{launch, server};
use common::{Service, LANDINGS, SCENARIO, TOKEN};
use std::time::Duration;

/// World (and loop) seconds per wall second. Lower than the lock-step tests' 4: here every
/// frame is rendered, encoded, sent and decoded in real time.
const SCALE: f64 = 2.0;
/// Generous wall-clock limit for the landing on a loaded machine (about 45 s at 2x).
const LANDING_LIMIT: Duration = Duration::from_secs(600);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_landing_through_mavlink_on_the_simulated_arducopter() {
    let _one = LANDINGS.lock().await;
    let config = common::config();
    let scenario = alight_sim::Scenario::load(&common::repo().join(SCENARIO)).expect("scenario");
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
    let mut settings = launch::settings(&config, Some("127.0.0.1:0".parse().unwrap()));
    settings.data_dir = data.path().to_path_buf();
    settings.token = Some(TOKEN.into());
    let mut options = launch::start_options(&config, SCALE);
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
    let landed = s
        .wait_for("landed", LANDING_LIMIT, |st| {
            matches!(st.mode, Mode::Landed | Mode::Aborted)
        })
        .await;
    assert_eq!(
        landed.mode,
        Mode::Landed,
        "the landing ended in {}",
        landed.mode
    );
    let touchdown = autopilot
        .sim()
        .touchdown()
        .expect("the world saw the touchdown");
    println!("MAVLink landing: touchdown {touchdown:?}");
    assert!(
        touchdown.on_pad,
        "the aircraft touched down off the pad: {touchdown:?}"
    );
    s.running.stop().await.unwrap();
}
