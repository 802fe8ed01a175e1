//! A whole landing through alight's MAVLink backend: the service (loop thread, detector, API)
//! flies `MavlinkVehicle` against the simulated ArduCopter (`alight_sim::mavlink_fc`) over
//! loopback UDP, the camera's frames rendered by the world, encoded with libx264 and streamed
//! over UDP to the backend's libavformat reader. Nothing is lock-step: the world follows the
//! clock on its own thread, as a flight controller does.

mod common;

use alight_core::Mode;
use alight_mavlink::config::RawMavlinkConfig;
use alight_mavlink::MavlinkVehicle;
use alight_service::flight::LoopPilot;
use alight_service::{launch, server};
use alight_sim::mavlink_fc::SimAutopilot;
use alight_sim::{Hardware, Sim};
use common::{Service, LANDINGS, SCENARIO, TOKEN};
use std::net::UdpSocket;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    let pad = config.pads[&scenario.pad.id].clone();
    let hardware = Hardware::from_camera_file(&alight_config::camera::CameraFile {
        rig: config.camera.clone(),
        timing: config.camera_timing,
        gimbal: config.gimbal,
    });
    let sim = Sim::new(&scenario, hardware, pad.clone()).expect("world");

    let epoch = Instant::now();
    let clock: alight_mavlink::Clock = Arc::new(move || epoch.elapsed().mul_f64(SCALE));
    let video_port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let fc = SimAutopilot::start(
        sim,
        clock.clone(),
        Some(([127, 0, 0, 1], video_port).into()),
    )
    .expect("the simulated flight controller starts");

    // The IR sensor streams (the active-IR pad's); a fixed lens.
    let text = format!(
        "[link]\nconnection = \"udpout:127.0.0.1:{}\"\nconnect_timeout_s = 60\n\
         [camera]\nsensor = \"ir\"\nzoom = \"none\"\n[video]\nurl = \"udp://127.0.0.1:{video_port}\"\n",
        fc.port()
    );
    let path = Path::new("mavlink.toml");
    let raw: RawMavlinkConfig = alight_config::parse_toml(&text, path).unwrap();
    let settings_file = raw.validate(path).unwrap();
    let vehicle =
        tokio::task::spawn_blocking(move || MavlinkVehicle::connect(settings_file, clock))
            .await
            .unwrap()
            .expect("connects to the simulated flight controller");
    let pilot = LoopPilot::from_config(vehicle, &config, pad).expect("pilot");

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
    let touchdown = fc.sim().touchdown().expect("the world saw the touchdown");
    println!("MAVLink landing: touchdown {touchdown:?}");
    assert!(
        touchdown.on_pad,
        "the aircraft touched down off the pad: {touchdown:?}"
    );
    s.running.stop().await.unwrap();
}
