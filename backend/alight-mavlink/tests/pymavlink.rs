//! Wire conformance against pymavlink, MAVLink's reference implementation: alight's
//! [`MavlinkVehicle`] on one end of a loopback UDP link, `tests/mavlink/pymavlink_peer.py` on
//! the other. Every message alight sends is decoded by pymavlink and its fields compared with
//! what alight meant; every message alight reads is encoded by pymavlink (MAVLink 2, trailing
//! zero bytes of the payload dropped) and the telemetry alight makes of it compared with the
//! values sent.
//!
//! pymavlink comes from `tests/mavlink/venv.sh` (`make test` runs it); `ALIGHT_PYMAVLINK_PYTHON`
//! names another interpreter that has it.

use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::GimbalAngles;
use alight_mavlink::config::RawMavlinkConfig;
use alight_mavlink::{Clock, FlightMode, MavlinkConfig, MavlinkVehicle};
use alight_vehicle::{FlightStatus, LandingTarget, Vehicle, VehicleError, VehicleEvent};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Generous: a loaded 2-core machine runs Python slowly.
const DEADLINE: Duration = Duration::from_secs(20);

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("ALIGHT_PYMAVLINK_PYTHON") {
        return PathBuf::from(p);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|t| if t.is_absolute() { t } else { root.join(t) })
        .unwrap_or_else(|| root.join("target"));
    let p = target.join("pymavlink/venv/bin/python");
    assert!(
        p.exists(),
        "{} not found: run tests/mavlink/venv.sh (make test does), or set ALIGHT_PYMAVLINK_PYTHON",
        p.display()
    );
    p
}

struct Peer {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<Value>,
    port: u16,
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Peer {
    fn start() -> Peer {
        let script =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/mavlink/pymavlink_peer.py");
        let mut child = Command::new(python())
            .arg(script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start the pymavlink peer");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                let value: Value = serde_json::from_str(&line).expect("the peer prints JSON");
                if tx.send(value).is_err() {
                    break;
                }
            }
        });
        let ready = lines.recv_timeout(DEADLINE).expect("the peer starts");
        assert_eq!(ready["type"], "READY");
        let port = ready["fields"]["port"].as_u64().unwrap() as u16;
        Peer {
            child,
            stdin,
            lines,
            port,
        }
    }

    fn request(&mut self, request: Value) {
        writeln!(self.stdin, "{request}").unwrap();
        self.stdin.flush().unwrap();
    }

    fn send(&mut self, kind: &str, component: u8, fields: Value) {
        self.request(
            json!({"op": "send", "type": kind, "src_component": component, "fields": fields}),
        );
    }

    fn heartbeat(&mut self, autopilot: u8, custom_mode: u32) {
        // MAV_TYPE_QUADROTOR, base mode CUSTOM_MODE_ENABLED | SAFETY_ARMED, MAV_STATE_ACTIVE.
        self.request(json!({"op": "heartbeat", "fields": {
            "type": 2, "autopilot": autopilot, "base_mode": 1 | 128, "custom_mode": custom_mode,
            "system_status": 4, "mavlink_version": 3}}));
    }

    /// The next message alight sent that `pick` accepts (others are skipped), within the
    /// deadline.
    fn expect(&mut self, what: &str, pick: impl Fn(&Value) -> bool) -> Value {
        let until = Instant::now() + DEADLINE;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(m) => {
                    assert_ne!(
                        m["type"], "BAD_DATA",
                        "pymavlink could not decode what alight sent: {m}"
                    );
                    if pick(&m) {
                        return m;
                    }
                }
                Err(_) => panic!("pymavlink never received {what}"),
            }
        }
    }

    fn expect_command(&mut self, command: u32) -> Value {
        self.expect(&format!("COMMAND_LONG {command}"), |m| {
            m["type"] == "COMMAND_LONG" && m["fields"]["command"] == command
        })
    }
}

fn config(port: u16, extra: &str) -> MavlinkConfig {
    let text = format!(
        "[link]\nconnection = \"udpout:127.0.0.1:{port}\"\nheartbeat_timeout_s = 1.5\n\
         connect_timeout_s = 20\n{extra}\n[camera]\nzoom = \"continuous\"\nmax_zoom = 30.0\n"
    );
    let path = Path::new("mavlink.toml");
    let raw: RawMavlinkConfig = alight_config::parse_toml(&text, path).unwrap();
    raw.validate(path).unwrap()
}

fn clock() -> Clock {
    let epoch = Instant::now();
    Arc::new(move || epoch.elapsed())
}

/// Retries `f` until it is `Ok` (as the loop retries each tick) or the deadline passes.
fn until_ok<T>(what: &str, mut f: impl FnMut() -> Result<T, VehicleError>) -> T {
    let until = Instant::now() + DEADLINE;
    loop {
        match f() {
            Ok(v) => return v,
            Err(e) if Instant::now() < until => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(20));
            }
            Err(e) => panic!("{what}: {e}"),
        }
    }
}

fn wait_event(
    vehicle: &mut MavlinkVehicle,
    what: &str,
    pick: impl Fn(&VehicleEvent) -> bool,
) -> VehicleEvent {
    let until = Instant::now() + DEADLINE;
    loop {
        while let Some(e) = vehicle.poll_event() {
            if pick(&e) {
                return e;
            }
        }
        assert!(Instant::now() < until, "no {what} event");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn f32_of(v: &Value) -> f32 {
    match v {
        Value::String(s) if s == "nan" => f32::NAN,
        v => v.as_f64().unwrap_or_else(|| panic!("{v} is not a number")) as f32,
    }
}

fn fields_equal(m: &Value, expected: &[(&str, f32)]) {
    for (name, want) in expected {
        let got = f32_of(&m["fields"][name]);
        assert!(
            got == *want || (got.is_nan() && want.is_nan()),
            "{}.{name}: pymavlink decoded {got}, alight meant {want}\n{m}",
            m["type"]
        );
    }
}

const ARDUPILOT: u8 = 3;
const PX4: u8 = 12;
const GUIDED: u32 = 4;
const LOITER: u32 = 5;
const LAND: u32 = 9;

/// The messages alight reads, from pymavlink's bytes: the telemetry they become.
fn send_telemetry(peer: &mut Peer) {
    peer.send(
        "ATTITUDE",
        1,
        json!({"time_boot_ms": 1000, "roll": 0.1, "pitch": -0.2, "yaw": 1.0,
        "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0}),
    );
    peer.send(
        "LOCAL_POSITION_NED",
        1,
        json!({"time_boot_ms": 1000, "x": 10.0, "y": -4.0, "z": -30.0,
        "vx": 1.5, "vy": -0.5, "vz": 0.25}),
    );
    // MAV_LANDED_STATE_IN_AIR; vtol_state 0 (a zero byte at the end: truncated on the wire).
    peer.send(
        "EXTENDED_SYS_STATE",
        1,
        json!({"vtol_state": 0, "landed_state": 2}),
    );
    let mut rc = json!({"time_boot_ms": 1000, "chancount": 8, "rssi": 200});
    for i in 1..=18 {
        rc[format!("chan{i}_raw")] = json!(if i <= 8 { 1500 } else { 0 });
    }
    peer.send("RC_CHANNELS", 1, rc);
    // Pitch -45 degrees, yaw 20 degrees right of the nose (vehicle frame), no roll.
    let (p, y) = ((-45f64).to_radians() / 2.0, 20f64.to_radians() / 2.0);
    let q = [
        y.cos() * p.cos(),
        -y.sin() * p.sin(),
        y.cos() * p.sin(),
        y.sin() * p.cos(),
    ];
    peer.send("GIMBAL_DEVICE_ATTITUDE_STATUS", 154, json!({"target_system": 0, "target_component": 0,
        "time_boot_ms": 1000, "flags": 32, "q": q, "angular_velocity_x": 0.0, "angular_velocity_y": 0.0,
        "angular_velocity_z": 0.0, "failure_flags": 0, "delta_yaw": 20f64.to_radians(),
        "delta_yaw_velocity": 0.0, "gimbal_device_id": 0}));
    peer.send(
        "CAMERA_SETTINGS",
        100,
        json!({"time_boot_ms": 1000, "mode_id": 1, "zoomLevel": 50.0,
        "focusLevel": 0.0, "camera_device_id": 0}),
    );
}

#[test]
fn every_message_alight_sends_and_reads_agrees_with_pymavlink() {
    let mut peer = Peer::start();
    peer.heartbeat(ARDUPILOT, LOITER);
    // The commit as the autopilot's LAND, so that NAV_LAND is on the wire below.
    let mut vehicle =
        MavlinkVehicle::connect(config(peer.port, "[precland]\nmode = \"land\"\n"), clock())
            .expect("connects");

    // alight's heartbeat and its stream requests.
    let hb = peer.expect("HEARTBEAT", |m| m["type"] == "HEARTBEAT");
    assert_eq!(
        (hb["src_system"].as_u64(), hb["src_component"].as_u64()),
        (Some(1), Some(191))
    );
    assert_eq!(
        (
            hb["fields"]["type"].as_u64(),
            hb["fields"]["autopilot"].as_u64()
        ),
        (Some(18), Some(8))
    );
    let interval = peer.expect_command(511);
    fields_equal(&interval, &[("param1", 30.0), ("param2", 20_000.0)]);
    assert_eq!(interval["fields"]["target_system"], 1);

    send_telemetry(&mut peer);
    let t = until_ok("telemetry from pymavlink's messages", || {
        let t = vehicle.telemetry()?;
        if t.zoom > 1.0
            && t.velocity_ned_mps[0] != 0.0
            && t.flight_status == FlightStatus::InAir
            && t.gimbal != GimbalAngles::DOWN
        {
            Ok(t)
        } else {
            Err(VehicleError::Timeout("all of it"))
        }
    });
    assert!((t.heading_deg() - 1f64.to_degrees()).abs() < 1e-3, "{t:?}");
    assert_eq!(t.velocity_ned_mps, [1.5, -0.5, 0.25]);
    assert!(
        (t.gimbal.dji_pitch_deg() + 45.0).abs() < 1e-3 && (t.gimbal.phi_g_deg - 20.0).abs() < 1e-3,
        "{:?}",
        t.gimbal
    );
    assert!((t.zoom - 15.5).abs() < 1e-6, "zoom {}", t.zoom);
    assert_eq!(t.sticks.max_deflection(), 0.0);
    assert!(!t.authority);

    // Authority: a zero setpoint, then GUIDED.
    until_ok("GUIDED", || vehicle.obtain_authority());
    let zero = peer.expect("zero setpoint", |m| {
        m["type"] == "SET_POSITION_TARGET_LOCAL_NED"
    });
    fields_equal(
        &zero,
        &[("vx", 0.0), ("vy", 0.0), ("vz", 0.0), ("yaw_rate", 0.0)],
    );
    let mode = peer.expect_command(176);
    fields_equal(&mode, &[("param1", 1.0), ("param2", GUIDED as f32)]);
    assert!(vehicle.telemetry().unwrap().authority);

    let v = Velocity {
        forward_mps: 2.0,
        right_mps: -1.25,
        up_mps: 0.5,
        yaw_rate_dps: 30.0,
    };
    vehicle.send_velocity(v).unwrap();
    let sp = peer.expect("velocity setpoint", |m| {
        m["type"] == "SET_POSITION_TARGET_LOCAL_NED" && m["fields"]["vx"].as_f64() == Some(2.0)
    });
    fields_equal(
        &sp,
        &[
            ("vx", 2.0),
            ("vy", -1.25),
            ("vz", -0.5),
            ("yaw_rate", 30f64.to_radians() as f32),
            ("x", 0.0),
            ("afx", 0.0),
        ],
    );
    assert_eq!(
        sp["fields"]["coordinate_frame"], 9,
        "MAV_FRAME_BODY_OFFSET_NED"
    );
    assert_eq!(sp["fields"]["type_mask"], 1479);
    assert_eq!(
        (
            sp["fields"]["target_system"].as_u64(),
            sp["fields"]["target_component"].as_u64()
        ),
        (Some(1), Some(1))
    );

    // Gimbal protocol v2 (the aircraft reported GIMBAL_DEVICE_ATTITUDE_STATUS).
    vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: -10.0,
            tilt_dps: 5.0,
        })
        .unwrap();
    let g = peer.expect("GIMBAL_MANAGER_SET_PITCHYAW", |m| {
        m["type"] == "GIMBAL_MANAGER_SET_PITCHYAW"
    });
    fields_equal(
        &g,
        &[
            ("pitch", f32::NAN),
            ("yaw", f32::NAN),
            ("pitch_rate", 5f64.to_radians() as f32),
            ("yaw_rate", (-10f64).to_radians() as f32),
        ],
    );
    assert_eq!(
        g["fields"]["flags"], 32,
        "GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME"
    );
    vehicle
        .gimbal(GimbalCommand::RelativeAngle {
            pan_deg: 5.0,
            tilt_deg: -10.0,
        })
        .unwrap();
    let g = peer.expect("GIMBAL_MANAGER_SET_PITCHYAW", |m| {
        m["type"] == "GIMBAL_MANAGER_SET_PITCHYAW"
    });
    fields_equal(
        &g,
        &[
            ("pitch", (-55f64).to_radians() as f32),
            ("yaw", 25f64.to_radians() as f32),
            ("pitch_rate", f32::NAN),
        ],
    );

    // Zoom; a refused zoom comes back as a CommandFailed event.
    vehicle.zoom(ZoomAction::In).unwrap();
    let z = peer.expect_command(531);
    fields_equal(&z, &[("param1", 1.0), ("param2", 1.0)]);
    assert_eq!(z["fields"]["target_component"], 100);
    peer.request(json!({"op": "deny", "command": 531}));
    std::thread::sleep(Duration::from_millis(50));
    until_ok("a refused zoom", || {
        vehicle.zoom(ZoomAction::Out)?;
        match wait_event_for(
            &mut vehicle,
            Duration::from_millis(500),
            |e| matches!(e, VehicleEvent::CommandFailed { call, .. } if *call == alight_vehicle::VehicleCall::Zoom),
        ) {
            true => Ok(()),
            false => Err(VehicleError::Timeout("CommandFailed")),
        }
    });

    // The pilot's stick takes authority away; the aircraft goes to LOITER.
    let mut rc = json!({"time_boot_ms": 2000, "chancount": 8, "rssi": 200});
    for i in 1..=18 {
        rc[format!("chan{i}_raw")] = json!(if i == 2 {
            1900
        } else if i <= 8 {
            1500
        } else {
            0
        });
    }
    peer.send("RC_CHANNELS", 1, rc.clone());
    let lost = wait_event(&mut vehicle, "AuthorityLost (sticks)", |e| {
        matches!(e, VehicleEvent::AuthorityLost { .. })
    });
    assert!(format!("{lost:?}").contains("sticks"), "{lost:?}");
    let release = peer.expect("the release to LOITER", |m| {
        m["type"] == "COMMAND_LONG"
            && m["fields"]["command"] == 176
            && m["fields"]["param2"].as_f64() == Some(LOITER as f64)
    });
    assert_eq!(release["fields"]["target_system"], 1);
    assert!(matches!(
        vehicle.send_velocity(Velocity::ZERO),
        Err(VehicleError::NoAuthority)
    ));
    for i in 1..=8 {
        rc[format!("chan{i}_raw")] = json!(1500);
    }
    peer.send("RC_CHANNELS", 1, rc);

    // A mode change by the pilot takes it away too.
    until_ok("GUIDED again", || vehicle.obtain_authority());
    until_ok("GUIDED in the heartbeat", || match vehicle.flight_mode() {
        Some(FlightMode::Guided) => Ok(()),
        _ => Err(VehicleError::Timeout("heartbeat")),
    });
    peer.heartbeat(ARDUPILOT, LOITER);
    let lost = wait_event(&mut vehicle, "AuthorityLost (mode)", |e| {
        matches!(e, VehicleEvent::AuthorityLost { .. })
    });
    assert!(
        format!("{lost:?}").contains("switched to LOITER"),
        "{lost:?}"
    );

    // The commit: NAV_LAND; LAND in the heartbeat is alight's own choice, not the pilot's.
    until_ok("GUIDED for the commit", || vehicle.obtain_authority());
    vehicle.start_landing().unwrap();
    let land = peer.expect_command(21);
    fields_equal(&land, &[("param5", f32::NAN), ("param6", f32::NAN)]);
    peer.heartbeat(ARDUPILOT, LAND);
    std::thread::sleep(Duration::from_millis(600));
    assert!(!std::iter::from_fn(|| vehicle.poll_event())
        .any(|e| matches!(e, VehicleEvent::AuthorityLost { .. })));
    assert!(vehicle.telemetry().unwrap().authority);
    vehicle.send_velocity(Velocity::ZERO).unwrap();
    until_ok("the landing cancelled", || vehicle.cancel_landing());
    let back = peer.expect("GUIDED after the cancel", |m| {
        m["type"] == "COMMAND_LONG"
            && m["fields"]["command"] == 176
            && m["fields"]["param2"].as_f64() == Some(GUIDED as f64)
    });
    assert_eq!(back["fields"]["param1"], 1.0);

    // Link loss: no heartbeat for longer than the timeout; alight stops commanding.
    peer.request(json!({"op": "heartbeat", "fields": null}));
    wait_event(&mut vehicle, "LinkLost", |e| *e == VehicleEvent::LinkLost);
    assert_eq!(vehicle.telemetry().unwrap_err(), VehicleError::LinkLost);
    assert_eq!(
        vehicle.send_velocity(Velocity::ZERO).unwrap_err(),
        VehicleError::LinkLost
    );
    peer.heartbeat(ARDUPILOT, LOITER);
    wait_event(&mut vehicle, "LinkRestored", |e| {
        *e == VehicleEvent::LinkRestored
    });
    peer.expect_command(511);
}

fn wait_event_for(
    vehicle: &mut MavlinkVehicle,
    within: Duration,
    pick: impl Fn(&VehicleEvent) -> bool,
) -> bool {
    let until = Instant::now() + within;
    while Instant::now() < until {
        while let Some(e) = vehicle.poll_event() {
            if pick(&e) {
                return true;
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// An ArduPilot peer in GUIDED, its telemetry (the gimbal's attitude with it) read, and
/// alight's backend holding authority.
fn in_guided() -> (Peer, MavlinkVehicle) {
    let mut peer = Peer::start();
    peer.heartbeat(ARDUPILOT, GUIDED);
    let mut vehicle = MavlinkVehicle::connect(config(peer.port, ""), clock()).expect("connects");
    send_telemetry(&mut peer);
    until_ok(
        "the telemetry and the gimbal's attitude",
        || match vehicle.telemetry() {
            Ok(t) if t.gimbal != GimbalAngles::DOWN => Ok(()),
            _ => Err(VehicleError::Timeout("telemetry")),
        },
    );
    until_ok("GUIDED", || vehicle.obtain_authority());
    peer.expect_command(176);
    (peer, vehicle)
}

#[test]
fn a_commit_in_guided_flies_setpoints_to_the_ground_then_lands_to_disarm() {
    let (mut peer, mut vehicle) = in_guided();

    // The commit (precland = "alight"): no NAV_LAND and no mode change; the setpoints go on.
    vehicle.start_landing().unwrap();
    let sink = Velocity {
        forward_mps: 0.1,
        right_mps: -0.2,
        up_mps: -0.5,
        yaw_rate_dps: 0.0,
    };
    vehicle.send_velocity(sink).unwrap();
    let sp = peer.expect("the commit's setpoint", |m| {
        assert!(
            !(m["type"] == "COMMAND_LONG"
                && [21, 176].contains(&m["fields"]["command"].as_u64().unwrap_or(0))),
            "the commit changed the mode: {m}"
        );
        m["type"] == "SET_POSITION_TARGET_LOCAL_NED" && m["fields"]["vz"].as_f64() == Some(0.5)
    });
    fields_equal(&sp, &[("vx", 0.1), ("vy", -0.2), ("vz", 0.5)]);

    // The land detector: ON_GROUND, still armed. alight reads it, then lets go with LAND,
    // which disarms a landed ArduCopter.
    peer.send(
        "EXTENDED_SYS_STATE",
        1,
        json!({"vtol_state": 0, "landed_state": 1}),
    );
    until_ok("on the ground", || {
        match vehicle.telemetry()?.flight_status {
            FlightStatus::OnGround => Ok(()),
            _ => Err(VehicleError::Timeout("ON_GROUND")),
        }
    });
    vehicle.release_authority().unwrap();
    let land = peer.expect("LAND on release", |m| {
        m["type"] == "COMMAND_LONG" && m["fields"]["command"] == 176
    });
    fields_equal(&land, &[("param1", 1.0), ("param2", LAND as f32)]);
    assert!(!vehicle.telemetry().unwrap().authority);
}

/// Autopilots time a gimbal rate out (a lost link must not leave the camera turning), and the
/// loop sends a command only when it changes: the backend sends a rate again, once a second,
/// as long as it lasts, and no more once another command replaced it.
#[test]
fn a_gimbal_rate_is_sent_again_while_it_lasts() {
    let (mut peer, mut vehicle) = in_guided();
    let rate = |m: &Value| {
        m["type"] == "GIMBAL_MANAGER_SET_PITCHYAW"
            && m["fields"]["pitch_rate"].as_f64().is_some_and(|r| r < -0.1)
    };
    vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: 0.0,
            tilt_dps: -10.0,
        })
        .unwrap();
    let first = peer.expect("the rate", rate);
    let first_at = Instant::now();
    // Control ticks: the rate goes out again about a second later.
    let stop = std::sync::atomic::AtomicBool::new(false);
    let again = std::thread::scope(|scope| {
        scope.spawn(|| {
            while !stop.load(std::sync::atomic::Ordering::SeqCst) {
                vehicle.send_velocity(Velocity::ZERO).unwrap();
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        let again = peer.expect("the rate again", rate);
        stop.store(true, std::sync::atomic::Ordering::SeqCst);
        again
    });
    assert!(
        first_at.elapsed() >= Duration::from_millis(900),
        "sent again after {:?}",
        first_at.elapsed()
    );
    assert_eq!(again["fields"]["pitch_rate"], first["fields"]["pitch_rate"]);
    // Replaced by a hold: ticks no longer send the rate.
    vehicle.gimbal(GimbalCommand::Hold).unwrap();
    peer.expect("the hold", |m| {
        m["type"] == "GIMBAL_MANAGER_SET_PITCHYAW"
            && m["fields"]["pitch_rate"].as_f64() == Some(0.0)
    });
    let until = Instant::now() + Duration::from_millis(2500);
    while Instant::now() < until {
        vehicle.send_velocity(Velocity::ZERO).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    while let Ok(m) = peer.lines.try_recv() {
        assert!(!rate(&m), "the rate sent after the hold: {m}");
    }
}

#[test]
fn an_abort_during_a_guided_commit_hovers_and_lets_go_to_loiter() {
    let (mut peer, mut vehicle) = in_guided();
    vehicle.start_landing().unwrap();
    // In the air: the cancel keeps GUIDED (no mode change), the release goes to LOITER.
    vehicle.cancel_landing().unwrap();
    vehicle.send_velocity(Velocity::ZERO).unwrap();
    vehicle.release_authority().unwrap();
    let mode = peer.expect("the release's mode", |m| {
        m["type"] == "COMMAND_LONG" && m["fields"]["command"] == 176
    });
    fields_equal(&mode, &[("param1", 1.0), ("param2", LOITER as f32)]);
}

#[test]
fn px4_offboard_and_the_mount_protocol() {
    let mut peer = Peer::start();
    peer.heartbeat(PX4, 3 << 16);
    let mut vehicle = MavlinkVehicle::connect(
        config(peer.port, "[gimbal]\nprotocol = \"mount\"\n"),
        clock(),
    )
    .expect("connects");
    // Before the mount reports its attitude: a hold sends nothing, a relative move is refused
    // (the mount's angles are absolute, and where it points is not known).
    vehicle.gimbal(GimbalCommand::Hold).unwrap();
    assert!(matches!(
        vehicle.gimbal(GimbalCommand::RelativeAngle {
            pan_deg: 1.0,
            tilt_deg: 0.0
        }),
        Err(VehicleError::Timeout(_))
    ));
    peer.send(
        "ATTITUDE",
        1,
        json!({"time_boot_ms": 1, "roll": 0.0, "pitch": 0.0, "yaw": -0.5,
        "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0}),
    );
    peer.send(
        "GLOBAL_POSITION_INT",
        1,
        json!({"time_boot_ms": 1, "lat": 0, "lon": 0, "alt": 0,
        "relative_alt": 0, "vx": 150, "vy": -20, "vz": 5, "hdg": 0}),
    );
    peer.send(
        "MOUNT_ORIENTATION",
        1,
        json!({"time_boot_ms": 1, "roll": 0.0, "pitch": -60.0, "yaw": -15.0,
        "yaw_absolute": 0.0}),
    );
    let t = until_ok("PX4 telemetry", || {
        let t = vehicle.telemetry()?;
        if t.velocity_ned_mps[0] != 0.0 && t.gimbal != GimbalAngles::DOWN {
            Ok(t)
        } else {
            Err(VehicleError::Timeout("telemetry"))
        }
    });
    assert_eq!(t.velocity_ned_mps, [1.5, -0.2, 0.05]);
    assert!(
        (t.gimbal.dji_pitch_deg() + 60.0).abs() < 1e-4 && (t.gimbal.phi_g_deg + 15.0).abs() < 1e-4
    );

    until_ok("OFFBOARD", || vehicle.obtain_authority());
    peer.expect("the setpoint before OFFBOARD", |m| {
        m["type"] == "SET_POSITION_TARGET_LOCAL_NED"
    });
    let mode = peer.expect_command(176);
    fields_equal(&mode, &[("param1", 1.0), ("param2", 6.0), ("param3", 0.0)]);

    vehicle
        .gimbal(GimbalCommand::RelativeAngle {
            pan_deg: 10.0,
            tilt_deg: 20.0,
        })
        .unwrap();
    let m = peer.expect_command(205);
    fields_equal(&m, &[("param1", -40.0), ("param3", -5.0), ("param7", 2.0)]);
    vehicle.gimbal(GimbalCommand::Down).unwrap();
    let m = peer.expect_command(205);
    fields_equal(&m, &[("param1", -90.0), ("param3", 0.0)]);

    // Released into PX4's Hold (AUTO.LOITER: main 4, sub 3).
    vehicle.release_authority().unwrap();
    let m = peer.expect("AUTO.LOITER", |m| {
        m["type"] == "COMMAND_LONG"
            && m["fields"]["command"] == 176
            && m["fields"]["param2"].as_f64() == Some(4.0)
    });
    fields_equal(&m, &[("param3", 3.0)]);
    assert!(!vehicle.telemetry().unwrap().authority);
}

#[test]
fn no_heartbeat_is_a_clear_error() {
    let peer = Peer::start();
    let mut c = config(peer.port, "");
    c.connect_timeout = Duration::from_millis(500);
    let e = MavlinkVehicle::connect(c, clock())
        .err()
        .expect("no heartbeat, no vehicle");
    assert!(
        e.to_string()
            .contains("no heartbeat from system 1 component 1"),
        "{e}"
    );
}

#[test]
fn landing_target_carries_the_detection_in_the_body_frame() {
    let mut peer = Peer::start();
    peer.heartbeat(ARDUPILOT, GUIDED);
    let clock = clock();
    let mut vehicle = MavlinkVehicle::connect(
        config(peer.port, "[precland]\nmode = \"autopilot\"\n"),
        clock.clone(),
    )
    .expect("connects");
    // Heading east, level.
    peer.send(
        "ATTITUDE",
        1,
        json!({"time_boot_ms": 1, "roll": 0.0, "pitch": 0.0, "yaw": std::f64::consts::FRAC_PI_2,
        "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0}),
    );
    until_ok("attitude", || vehicle.telemetry());
    // The pad 45 degrees down toward the north: to the aircraft's left.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let captured_at = clock();
    vehicle
        .landing_target(&LandingTarget {
            captured_at,
            ray_ned: [s, 0.0, s],
        })
        .unwrap();
    let m = peer.expect("LANDING_TARGET", |m| m["type"] == "LANDING_TARGET");
    // The geometry runs on the attitude's f32 yaw: within 1e-6 rad of the exact angles.
    let f = &m["fields"];
    assert!(
        (f32_of(&f["angle_x"]) - (-45f32).to_radians()).abs() < 1e-6,
        "{m}"
    );
    assert!(f32_of(&f["angle_y"]).abs() < 1e-6, "{m}");
    fields_equal(&m, &[("distance", 0.0), ("size_x", 0.0)]);
    let f = &m["fields"];
    assert_eq!(f["frame"], 12, "MAV_FRAME_BODY_FRD");
    assert_eq!(f["type"], 2, "LANDING_TARGET_TYPE_VISION_FIDUCIAL");
    // An extension field: present only with the extensions emitted.
    assert_eq!(f["position_valid"], 0);
    assert_eq!(f["q"], json!([1.0, 0.0, 0.0, 0.0]));
    assert_eq!(
        f["time_usec"].as_u64(),
        Some(captured_at.as_micros() as u64)
    );
    // A pad above the body plane has no angles: nothing is sent, and nothing fails.
    vehicle
        .landing_target(&LandingTarget {
            captured_at: clock(),
            ray_ned: [0.0, 0.0, -1.0],
        })
        .unwrap();
}
