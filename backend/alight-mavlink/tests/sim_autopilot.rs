//! alight's MAVLink backend against the simulated ArduCopter (`alight_sim::mavlink_fc`) through
//! loopback UDP: the world reads MAVLink on its own terms, so a sign or frame alight's backend
//! got wrong shows as the aircraft doing something else than alight asked.

use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::PadLayout;
use alight_core::Sensor;
use alight_mavlink::config::RawMavlinkConfig;
use alight_mavlink::{Clock, FlightMode, MavlinkConfig, MavlinkVehicle};
use alight_sim::mavlink_fc::{CameraStream, SimAutopilot, GIMBAL_RATE_TIMEOUT};
use alight_sim::{Hardware, Scenario, Sim};
use alight_vehicle::{FlightStatus, Vehicle, VehicleError};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// World seconds per wall second: both ends run on this clock.
const SCALE: f64 = 4.0;
/// Wall time any condition gets, generous for a loaded 2-core machine.
const DEADLINE: Duration = Duration::from_secs(60);

fn pads() -> BTreeMap<String, PadLayout> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pads");
    alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap()
}

fn world() -> Sim {
    let text = r#"name = "mavlink"
conditions = "ideal"
seed = 3
time_limit_s = 600
[start]
distance_m = 20
altitude_m = 25
bearing_deg = 0
heading_deg = 30
gimbal_pitch_deg = -45
[pad]
id = "visual"
side_m = 1.0
[camera]
sensor = "zoom"
"#;
    let s = Scenario::parse(text, Path::new("mavlink.toml")).unwrap();
    Sim::new(&s, Hardware::h20t(), pads()[&s.pad.id].clone()).unwrap()
}

/// `extra`: more tables of mavlink.toml.
fn config(port: u16, extra: &str) -> MavlinkConfig {
    let text = format!(
        "[link]\nconnection = \"udpout:127.0.0.1:{port}\"\nheartbeat_timeout_s = 3\n\
         connect_timeout_s = 30\n[camera]\nzoom = \"continuous\"\nmin_zoom = 2.0\nmax_zoom = 23.0\n\
         {extra}"
    );
    let path = Path::new("mavlink.toml");
    let raw: RawMavlinkConfig = alight_config::parse_toml(&text, path).unwrap();
    raw.validate(path).unwrap()
}

/// Calls `f` every 50 ms of wall time (a control tick at 1x) until it returns `Some`.
fn until<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let until = Instant::now() + DEADLINE;
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < until, "never: {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn ok<T>(r: Result<T, VehicleError>) -> Option<T> {
    r.ok()
}

/// The world's flight controller and alight's backend connected to it.
fn connected(extra: &str) -> (SimAutopilot, MavlinkVehicle) {
    let epoch = Instant::now();
    let clock: Clock = Arc::new(move || epoch.elapsed().mul_f64(SCALE));
    let fc = SimAutopilot::start(world(), clock.clone(), Vec::new()).unwrap();
    let vehicle = MavlinkVehicle::connect(config(fc.port(), extra), clock).expect("connects");
    (fc, vehicle)
}

/// The world's aircraft's ground velocity, north and east, m/s.
fn ground_velocity(fc: &SimAutopilot) -> [f64; 2] {
    let [vn, ve, _] = fc.sim().truth().velocity_ned_mps;
    [vn, ve]
}

#[test]
fn the_simulated_arducopter_flies_what_alight_sends() {
    let (fc, mut vehicle) = connected("");

    // Telemetry: heading and gimbal as the world has them.
    let t = until("telemetry", || ok(vehicle.telemetry()));
    assert!(
        (t.heading_deg() - 30.0).abs() < 2.0,
        "heading {}",
        t.heading_deg()
    );
    until("the gimbal's attitude", || {
        let g = vehicle.telemetry().ok()?.gimbal;
        ((g.dji_pitch_deg() + 45.0).abs() < 2.0).then_some(())
    });
    assert_eq!(t.flight_status, FlightStatus::InAir);

    // GUIDED, then forward 2 m/s and up 1 m/s: the world's aircraft moves along its heading
    // and climbs.
    until("GUIDED", || ok(vehicle.obtain_authority()));
    let command = Velocity {
        forward_mps: 2.0,
        right_mps: 0.0,
        up_mps: 1.0,
        yaw_rate_dps: 0.0,
    };
    until("the aircraft flying the setpoint", || {
        vehicle.send_velocity(command).ok()?;
        let truth = fc.sim().truth();
        let [vn, ve, vd] = truth.velocity_ned_mps;
        let h = truth.heading_deg.to_radians();
        let forward = vn * h.cos() + ve * h.sin();
        ((forward - 2.0).abs() < 0.2 && (vd + 1.0).abs() < 0.2).then_some(())
    });
    // alight's velocity telemetry says the same.
    let v = vehicle.telemetry().unwrap().velocity_ned_mps;
    assert!((v[2] + 1.0).abs() < 0.3, "{v:?}");

    // No setpoint: ArduCopter holds the last one for GUID_TIMEOUT (3 s), then stops.
    vehicle.send_velocity(command).unwrap();
    let last = fc.sim().now();
    until("1.5 s after the last setpoint", || {
        (fc.sim().now() >= last + Duration::from_millis(1500)).then_some(())
    });
    let held = fc.sim().truth().velocity_ned_mps;
    assert!((held[2] + 1.0).abs() < 0.3, "the target is held: {held:?}");
    until("the stop after the timeout", || {
        let s = fc.sim();
        let [vn, ve, vd] = s.truth().velocity_ned_mps;
        (s.now() > last + Duration::from_secs(3) && (vn * vn + ve * ve + vd * vd).sqrt() < 0.2)
            .then_some(())
    });

    // The gimbal: a tilt toward the horizon raises the MAVLink pitch; down is down.
    vehicle
        .gimbal(GimbalCommand::RelativeAngle {
            pan_deg: 20.0,
            tilt_deg: 15.0,
        })
        .unwrap();
    until("the gimbal turned", || {
        let g = fc.sim().truth().gimbal;
        ((g.theta_g_deg - 60.0).abs() < 2.0 && (g.phi_g_deg - 20.0).abs() < 2.0).then_some(())
    });
    vehicle.gimbal(GimbalCommand::Down).unwrap();
    until("the gimbal down", || {
        (fc.sim().truth().gimbal.theta_g_deg.abs() < 2.0).then_some(())
    });

    // A rate turns the gimbal until GIMBAL_RATE_TIMEOUT without a new command, then it stops
    // (as ArduPilot's mount times a MAVLink rate out): 10 deg/s for 3 s.
    vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: 10.0,
            tilt_dps: 0.0,
        })
        .unwrap();
    let sent = fc.sim().now();
    let settled = sent + GIMBAL_RATE_TIMEOUT + Duration::from_millis(500);
    until("past the rate's timeout", || {
        (fc.sim().now() >= settled).then_some(())
    });
    let pan = fc.sim().truth().gimbal.phi_g_deg;
    assert!((pan - 30.0).abs() < 3.0, "pan {pan}");
    until("a second later", || {
        (fc.sim().now() >= settled + Duration::from_secs(1)).then_some(())
    });
    let later = fc.sim().truth().gimbal.phi_g_deg;
    assert!((later - pan).abs() < 0.1, "still turning: {pan} -> {later}");

    // Zoom in: CAMERA_SETTINGS brings the new factor back.
    let z0 = vehicle.telemetry().unwrap().zoom;
    vehicle.zoom(ZoomAction::In).unwrap();
    until("the zoom factor up", || {
        (vehicle.telemetry().ok()?.zoom > z0 + 1.0).then_some(())
    });
    vehicle.zoom(ZoomAction::Stop).unwrap();

    // Let go: LOITER in the heartbeat.
    vehicle.release_authority().unwrap();
    until("LOITER", || {
        (vehicle.flight_mode() == Some(FlightMode::Loiter)).then_some(())
    });
    assert!(matches!(
        vehicle.send_velocity(command),
        Err(VehicleError::NoAuthority)
    ));

    // The commit (precland = "alight"): no LAND; alight's setpoints fly on in GUIDED, a
    // sideways correction included, down to the ground.
    until("GUIDED again", || ok(vehicle.obtain_authority()));
    vehicle.start_landing().unwrap();
    let down_and_right = Velocity {
        forward_mps: 0.0,
        right_mps: 1.0,
        up_mps: -3.0,
        yaw_rate_dps: 0.0,
    };
    until("the correction flown during the commit", || {
        vehicle.send_velocity(down_and_right).ok()?;
        let [vn, ve] = ground_velocity(&fc);
        let h = fc.sim().truth().heading_deg.to_radians();
        let right = -vn * h.sin() + ve * h.cos();
        ((right - 1.0).abs() < 0.2).then_some(())
    });
    assert_eq!(vehicle.flight_mode(), Some(FlightMode::Guided));
    until("the skids down", || {
        vehicle.send_velocity(down_and_right).ok()?;
        (fc.sim().flight_status() != FlightStatus::InAir).then_some(())
    });
    let touched = fc.sim().now();
    // alight reads "on the ground" from the land detector, which takes its second.
    let landed = until("the land detector", || {
        vehicle.send_velocity(down_and_right).ok()?;
        let t = vehicle.telemetry().ok()?;
        (t.flight_status == FlightStatus::OnGround).then_some(fc.sim().now())
    });
    assert!(
        landed >= touched + Duration::from_millis(900),
        "landed {landed:?}, touched {touched:?}"
    );
    assert!(fc.sim().touchdown().is_some());
    // Landed in GUIDED, a setpoint no longer lifts it (ArduCopter takes off only on a takeoff
    // command).
    let climb = Velocity {
        up_mps: 1.0,
        ..Velocity::ZERO
    };
    let from = fc.sim().now();
    until("half a second of climb setpoints", || {
        vehicle.send_velocity(climb).ok()?;
        (fc.sim().now() >= from + Duration::from_millis(500)).then_some(())
    });
    assert_eq!(fc.sim().flight_status(), FlightStatus::OnGround);
    // Letting go of a landed aircraft: LAND, which disarms it.
    vehicle.release_authority().unwrap();
    until("LAND", || {
        (vehicle.flight_mode() == Some(FlightMode::Land)).then_some(())
    });
    until("disarmed", || {
        (vehicle.telemetry().ok()?.flight_status == FlightStatus::Stopped).then_some(())
    });
    assert_eq!(fc.sim().flight_status(), FlightStatus::Stopped);
}

#[test]
fn precland_land_commits_with_the_autopilots_land() {
    let (fc, mut vehicle) = connected("[precland]\nmode = \"land\"\n");
    until("telemetry", || ok(vehicle.telemetry()));
    // The commit: LAND to the ground, no confirmation asked; alight keeps authority through it.
    until("GUIDED", || ok(vehicle.obtain_authority()));
    vehicle.start_landing().unwrap();
    until("LAND", || {
        (vehicle.flight_mode() == Some(FlightMode::Land)).then_some(())
    });
    assert!(vehicle.telemetry().unwrap().authority);
    until("on the ground", || {
        (fc.sim().flight_status() != FlightStatus::InAir).then_some(())
    });
    until("alight reads it", || {
        (vehicle.telemetry().ok()?.flight_status != FlightStatus::InAir).then_some(())
    });
    assert!(fc.sim().touchdown().is_some());
    until("disarmed", || {
        (vehicle.telemetry().ok()?.flight_status == FlightStatus::Stopped).then_some(())
    });
}

/// A free loopback UDP port (bound, read, let go).
fn free_port() -> u16 {
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.local_addr().unwrap().port()
}

/// A camera with a stream per sensor (the zoom's id 1, the wide's id 2): `set_stream` stops the
/// one shown and starts the other over MAVLink, the world's camera switches, and the frames that
/// come are the new sensor's, at zoom 1; and back. A sensor with no stream is refused.
#[test]
fn a_camera_with_a_stream_per_sensor_switches_streams() {
    let (zoom_port, wide_port) = (free_port(), free_port());
    let epoch = Instant::now();
    let clock: Clock = Arc::new(move || epoch.elapsed().mul_f64(SCALE));
    let to = |port: u16| ([127, 0, 0, 1], port).into();
    let streams = vec![
        CameraStream {
            stream_id: 1,
            sensor: Sensor::Zoom,
            to: to(zoom_port),
        },
        CameraStream {
            stream_id: 2,
            sensor: Sensor::Wide,
            to: to(wide_port),
        },
    ];
    let fc = SimAutopilot::start(world(), clock.clone(), streams).unwrap();
    let extra = format!(
        "[video]\nurl = \"udp://127.0.0.1:{zoom_port}\"\nstream_id = 1\n\
         [video.wide]\nurl = \"udp://127.0.0.1:{wide_port}\"\nstream_id = 2\n"
    );
    let mut vehicle = MavlinkVehicle::connect(config(fc.port(), &extra), clock).expect("connects");
    let frame_of = |vehicle: &mut MavlinkVehicle, sensor: Sensor| {
        until(
            &format!("a frame of the {} sensor", sensor.as_str()),
            || vehicle.latest_frame().filter(|f| f.sensor == sensor),
        )
    };
    let zoom = frame_of(&mut vehicle, Sensor::Zoom);
    assert!(zoom.zoom >= 2.0, "the zoom sensor's factor {}", zoom.zoom);

    vehicle.set_stream(Sensor::Wide).unwrap();
    let t = vehicle.telemetry().unwrap();
    assert_eq!((t.sensor, t.zoom), (Sensor::Wide, 1.0));
    let wide = frame_of(&mut vehicle, Sensor::Wide);
    assert_eq!(wide.zoom, 1.0);
    assert_eq!(fc.sim().truth().sensor, Sensor::Wide, "the world's camera");

    vehicle.set_stream(Sensor::Zoom).unwrap();
    frame_of(&mut vehicle, Sensor::Zoom);
    assert_eq!(fc.sim().truth().sensor, Sensor::Zoom, "the world's camera");

    assert!(matches!(
        vehicle.set_stream(Sensor::Ir),
        Err(VehicleError::Unsupported(_))
    ));
    assert_eq!(vehicle.telemetry().unwrap().sensor, Sensor::Zoom);
}
