//! Recorded-call tests: the real [`PsdkVehicle`] (and the real OS/HAL layer it registers)
//! linked against the fake SDK, which logs every call with its arguments. Each test asserts the
//! exact sequence the aircraft would receive.

use crate::config::tests::{creds, EXAMPLE};
use crate::config::{PsdkConfig, RawPsdkConfig};
use crate::fake;
use crate::sys::*;
use crate::{Clock, PsdkError, PsdkVehicle};
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::Sensor;
use alight_vehicle::{FlightStatus, Vehicle, VehicleCall, VehicleError, VehicleEvent};
use serialport::{SerialPort, TTYPort};
use std::io::Read;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, MutexGuard};
use std::time::Duration;

/// The example `psdk.toml` with the UART on `uart_device` and the network on loopback.
pub(crate) fn config(uart_device: &str) -> PsdkConfig {
    let text = EXAMPLE
        .replace(
            "device = \"/dev/serial0\"",
            &format!("device = \"{uart_device}\""),
        )
        .replace("interface = \"usb0\"", "interface = \"lo\"");
    let raw: RawPsdkConfig =
        alight_config::parse_toml(&text, Path::new("psdk.toml")).expect("example parses");
    raw.validate(Path::new("psdk.toml"), creds).expect("valid")
}

/// A connected vehicle on the fake SDK, a pseudo-terminal standing in for the UART, and a
/// hand-driven clock.
struct Rig {
    vehicle: PsdkVehicle,
    clock_ms: Arc<AtomicU64>,
    uart_peer: TTYPort,
    _uart_device: TTYPort,
    _guard: MutexGuard<'static, ()>,
}

fn lock() -> MutexGuard<'static, ()> {
    crate::hal::TEST_LOCK
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

fn clock(ms: &Arc<AtomicU64>) -> Clock {
    let ms = Arc::clone(ms);
    Arc::new(move || Duration::from_millis(ms.load(Ordering::SeqCst)))
}

fn connect_rig() -> Rig {
    let guard = lock();
    fake::reset();
    let (peer, device, name) = fake::uart_pair().expect("pty pair");
    let clock_ms = Arc::new(AtomicU64::new(1_000));
    let vehicle = PsdkVehicle::connect(config(&name), clock(&clock_ms)).expect("connects");
    Rig {
        vehicle,
        clock_ms,
        uart_peer: peer,
        _uart_device: device,
        _guard: guard,
    }
}

/// The log since the last call, and forget it.
fn take_log() -> Vec<String> {
    let log = fake::log();
    fake::reset_log_only();
    log
}

impl Rig {
    fn at(&self, ms: u64) {
        self.clock_ms.store(ms, Ordering::SeqCst);
    }

    /// Publishes one sample: heading 30 deg, gimbal down, velocity north 1, east -0.5, down
    /// -0.5 (climbing), with the given sticks, flight status, display mode and height.
    fn publish(&self, sticks: [f32; 4], status: u8, display: u8, height_m: f32) {
        assert!(fake::publish(&fake::Sample {
            heading_deg: 30.0,
            velocity_ned_mps: [1.0, -0.5, -0.5],
            sticks,
            flight_status: status,
            display_mode: display,
            height_m,
            ..fake::Sample::default()
        }));
    }

    fn publish_flying(&self) {
        self.publish([0.0; 4], 2, 6, 20.0);
    }
}

/// How long a test waits for the payload worker (the fake sleeps as DJI's library does: a
/// stream switch takes over a second).
const SETTLE: Duration = Duration::from_secs(20);

impl Rig {
    /// Waits until the payload worker has carried out every command posted so far.
    fn settle(&self) {
        assert!(
            self.vehicle.wait_payload_settled(SETTLE),
            "payload worker still busy after {SETTLE:?}"
        );
    }
}

/// The log without the payload worker's renewals of a speed rotation (a speed-mode rotate line
/// equal to the gimbal line before it), which come at the pace of DJI's blocking call.
fn without_renewals(log: Vec<String>) -> Vec<String> {
    let mut last_gimbal: Option<String> = None;
    let mut out = Vec::new();
    for line in log {
        if line.starts_with("DjiGimbalManager_") {
            let renewal = line.contains("mode=2,") && last_gimbal.as_deref() == Some(&line);
            last_gimbal = Some(line.clone());
            if renewal {
                continue;
            }
        }
        out.push(line);
    }
    out
}

fn strings(lines: &[&str]) -> Vec<String> {
    lines.iter().map(|s| s.to_string()).collect()
}

/// After core init, the same on every link: subscription, application start, then the
/// flight-control, gimbal and camera modules (the gimbal centred, the zoom at 2x).
const MODULES_UP: [&str; 17] = [
    "DjiFcSubscription_Init()",
    "DjiFcSubscription_SubscribeTopic(topic=0, freq=50, callback=set)",
    "DjiFcSubscription_SubscribeTopic(topic=4, freq=50, callback=null)",
    "DjiFcSubscription_SubscribeTopic(topic=26, freq=50, callback=null)",
    "DjiFcSubscription_SubscribeTopic(topic=25, freq=50, callback=null)",
    "DjiFcSubscription_SubscribeTopic(topic=28, freq=10, callback=null)",
    "DjiFcSubscription_SubscribeTopic(topic=29, freq=10, callback=null)",
    "DjiFcSubscription_SubscribeTopic(topic=10, freq=10, callback=null)",
    "DjiCore_ApplicationStart()",
    "DjiFlightController_Init(lat=0.000000, lon=0.000000, alt=0)",
    "DjiFlightController_RegJoystickCtrlAuthorityEventCallback(set)",
    "DjiGimbalManager_Init()",
    "DjiGimbalManager_SetMode(position=1, mode=2)",
    "DjiGimbalManager_Reset(position=1, mode=3)",
    "DjiCameraManager_Init()",
    "DjiCameraManager_SetStreamSource(position=1, source=2)",
    "DjiCameraManager_SetOpticalZoomParam(position=1, direction=1, factor=2.000)",
];

/// The start-up on the network link, up to the live view.
fn start_up() -> Vec<String> {
    let mut lines = strings(&[
        "DjiPlatform_RegOsalHandler()",
        "DjiPlatform_RegHalUartHandler()",
        "DjiPlatform_RegHalNetworkHandler()",
        "DjiPlatform_RegSocketHandler()",
        "DjiLogger_AddConsole(level=3, color=0)",
        CORE_INIT,
        "osal ok",
        "uart ok (baud=460800, read=, connected=1)",
        "network ok (usb net adapter 0955:7020)",
    ]);
    lines.extend(strings(&MODULES_UP));
    lines
}

const CORE_INIT: &str = "DjiCore_Init(appName=alight, appId=123456, appKey_len=31, license_len=12, developerAccount=pilot@example.com, baudRate=460800)";

#[test]
fn start_up_registers_the_os_layer_opens_the_link_and_starts_every_module_in_order() {
    let mut rig = connect_rig();
    let mut expected = start_up();
    expected.extend(strings(&[
        "DjiLiveview_Init()",
        "liveview udp channel open (socket bound, receive task started)",
        "DjiLiveview_StartH264Stream(position=1, source=2, callback=set)",
    ]));
    assert_eq!(take_log(), expected);
    // The SDK's bytes went out through alight's UART layer to the (pseudo) serial device.
    let mut hello = [0u8; 10];
    rig.uart_peer
        .set_timeout(Duration::from_secs(5))
        .expect("timeout");
    rig.uart_peer
        .read_exact(&mut hello)
        .expect("bytes on the UART");
    assert_eq!(&hello, b"psdk-hello");
    assert!(rig.vehicle.poll_event().is_none());
}

/// The same start-up on the USB bulk link (`link.connection = "uart_and_usb_bulk"`, DJI's
/// `DJI_USE_UART_AND_USB_BULK_DEVICE`): the bulk handler instead of the network handler, and the
/// bulk device's info, channel inits, a write and a read at core init.
fn start_up_usb_bulk() -> Vec<String> {
    let mut lines = strings(&[
        "DjiPlatform_RegOsalHandler()",
        "DjiPlatform_RegHalUartHandler()",
        "DjiPlatform_RegHalUsbBulkHandler()",
        "DjiLogger_AddConsole(level=3, color=0)",
        CORE_INIT,
        "osal ok",
        "uart ok (baud=460800, read=, connected=1)",
        "usb bulk device 2ca3:f001, channels 0:if0/81/01 1:if1/82/02",
        "usb bulk ok (wrote 15, read=aircraft-bulk)",
    ]);
    lines.extend(strings(&MODULES_UP));
    lines
}

/// The example switched to the USB bulk link, its endpoints on FIFOs in `dir`.
fn usb_bulk_config(uart_device: &str, dir: &crate::usb_bulk::tests::TempDir) -> PsdkConfig {
    use crate::usb_bulk::tests::mkfifo;
    let mut text = crate::config::tests::usb_bulk_example().replace(
        "device = \"/dev/serial0\"",
        &format!("device = \"{uart_device}\""),
    );
    for n in 1..=2 {
        for ep in 1..=2 {
            let path = dir.path(&format!("bulk{n}-ep{ep}"));
            mkfifo(&path);
            text = text.replace(&format!("/dev/usb-ffs/bulk{n}/ep{ep}"), &path);
        }
    }
    let raw: RawPsdkConfig =
        alight_config::parse_toml(&text, Path::new("psdk.toml")).expect("example parses");
    raw.validate(Path::new("psdk.toml"), creds).expect("valid")
}

#[test]
fn start_up_on_the_usb_bulk_link_registers_the_bulk_handler_and_exercises_its_channels() {
    use crate::usb_bulk::tests::{peer, read_until, TempDir};
    use std::io::Write;
    let _guard = lock();
    fake::reset();
    let (_uart_peer, _uart_device, name) = fake::uart_pair().expect("pty pair");
    let dir = TempDir::new("bulk-start");
    let config = usb_bulk_config(&name, &dir);
    let video = config.usb_bulk.as_ref().expect("usb bulk").channels[0].clone();
    assert_eq!(config.network, None);
    // The aircraft's ends of the video channel; it has sent its greeting already.
    let mut aircraft_in = peer(&video.in_file);
    let mut aircraft_out = peer(&video.out_file);
    aircraft_out.write_all(b"aircraft-bulk").expect("greeting");
    fake::set_usb_bulk_reply("aircraft-bulk");

    let clock_ms = Arc::new(AtomicU64::new(1_000));
    let mut vehicle = PsdkVehicle::connect(config, clock(&clock_ms)).expect("connects");
    let mut expected = start_up_usb_bulk();
    expected.extend(strings(&[
        "DjiLiveview_Init()",
        "DjiLiveview_StartH264Stream(position=1, source=2, callback=set)",
    ]));
    assert_eq!(take_log(), expected);
    // The SDK's bytes went out through alight's bulk layer to the IN endpoint's file.
    assert_eq!(
        read_until(&mut aircraft_in, 15, Duration::from_secs(10)),
        b"psdk-bulk-hello"
    );
    vehicle.shutdown().expect("shutdown");
    assert_eq!(
        take_log().last().map(String::as_str),
        Some("DjiCore_DeInit()")
    );
}

/// Waits for `done`, polling, for at most `within`; whether it came true.
fn eventually(within: Duration, mut done: impl FnMut() -> bool) -> bool {
    let deadline = std::time::Instant::now() + within;
    while std::time::Instant::now() < deadline {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    done()
}

/// Live view over the network link runs the SDK's UDP stream channel: a socket through
/// alight's socket handler and a receive task with the library's 1.1 MiB stack frame that
/// calls UdpRecvData, each call bounded, until live view is deinitialised, which joins the task
/// and closes the socket. With the old 256 KiB task stacks this crashed the process (SIGSEGV);
/// without the socket handler the library dereferences null (the fake aborts).
#[test]
fn live_view_runs_its_udp_receive_task_on_a_big_enough_stack_until_deinit() {
    let mut rig = connect_rig();
    assert!(
        fake::liveview_udp_open(),
        "DjiLiveview_Init opened the channel"
    );
    assert!(
        eventually(Duration::from_secs(30), || fake::liveview_udp_recv_calls()
            >= 2),
        "the receive task ran its frame and its receives return (got {} calls)",
        fake::liveview_udp_recv_calls()
    );
    rig.vehicle.shutdown().expect("shutdown");
    assert!(
        !fake::liveview_udp_open(),
        "DjiLiveview_Deinit joined the task and closed the socket"
    );
    let calls = fake::liveview_udp_recv_calls();
    assert!(
        !eventually(
            Duration::from_millis(100),
            || fake::liveview_udp_recv_calls() > calls
        ),
        "no receive after the task was destroyed"
    );
}

/// The fake behaves like the library where alight's registration matters: with a network
/// handler and no socket handler, `DjiLiveview_Init` dereferences null. Run in a child
/// process (this test binary, this test only) because it ends that process.
#[test]
fn live_view_over_the_network_without_a_socket_handler_aborts_like_the_real_library() {
    const CHILD: &str = "ALIGHT_PSDK_TEST_NO_SOCKET_HANDLER_CHILD";
    if std::env::var_os(CHILD).is_some() {
        fake::reset();
        let osal = crate::osal::handler();
        let network = crate::hal::network_handler();
        // SAFETY: the fake copies both tables; this process is expected to abort in the call.
        unsafe {
            assert_eq!(DjiPlatform_RegOsalHandler(&osal), 0);
            assert_eq!(DjiPlatform_RegHalNetworkHandler(&network), 0);
            let code = DjiLiveview_Init();
            eprintln!("DjiLiveview_Init returned 0x{code:X} without a socket handler");
        }
        std::process::exit(0);
    }
    use std::os::unix::process::{CommandExt, ExitStatusExt};
    let exe = std::env::current_exe().expect("test binary");
    let mut child = std::process::Command::new(exe);
    child
        .args([
            "--exact",
            "recorded_calls::live_view_over_the_network_without_a_socket_handler_aborts_like_the_real_library",
            "--test-threads=1",
            "--nocapture",
        ])
        .env(CHILD, "1");
    // SAFETY: runs in the forked child before exec and only calls setrlimit, which is
    // async-signal-safe: the expected abort leaves no core file behind.
    unsafe {
        child.pre_exec(|| {
            let none = libc::rlimit {
                rlim_cur: 0,
                rlim_max: 0,
            };
            libc::setrlimit(libc::RLIMIT_CORE, &none);
            Ok(())
        });
    }
    let out = child.output().expect("child runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGABRT),
        "{:?}: {stderr}",
        out.status
    );
    assert!(
        stderr.contains("DjiPlatform_GetSocketHandler() is NULL")
            && stderr.contains("DjiPlatform_RegSocketHandler"),
        "{stderr}"
    );
}

#[test]
fn telemetry_is_converted_to_alight_units_and_frames() {
    let mut rig = connect_rig();
    assert_eq!(
        rig.vehicle.telemetry(),
        Err(VehicleError::LinkLost),
        "nothing received yet"
    );
    rig.at(2_000);
    // Roll, pitch, yaw, throttle.
    rig.publish([0.0, 0.2, -0.05, 0.0], 2, 6, 20.0);
    fake::set_zoom(5.0, 23.0);
    let mut t = rig.vehicle.telemetry().expect("telemetry");
    for _ in 0..1000 {
        if t.zoom == 5.0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
        t = rig.vehicle.telemetry().expect("telemetry");
    }
    assert_eq!(
        t.time,
        Duration::from_millis(2_000),
        "stamped on the loop's clock"
    );
    assert!((t.heading_deg() - 30.0).abs() < 1e-4);
    assert!(
        t.gimbal.theta_g_deg.abs() < 1e-6,
        "DJI pitch -90 is straight down"
    );
    assert!(
        t.gimbal.phi_g_deg.abs() < 1e-4,
        "gimbal yaw relative to the heading"
    );
    assert_eq!(
        t.velocity_ned_mps,
        [1.0, -0.5, -0.5],
        "NEU up 0.5 is NED down -0.5"
    );
    assert_eq!(t.flight_status, FlightStatus::InAir);
    assert_eq!((t.sticks.pitch, t.sticks.yaw), (0.2, -0.05));
    assert!(
        t.sticks.max_deflection() > 0.1,
        "pilot input visible to the loop's override check"
    );
    assert_eq!((t.sensor, t.zoom, t.authority), (Sensor::Zoom, 5.0, false));
}

fn settled(v: &PsdkVehicle) {
    assert!(
        v.wait_payload_settled(SETTLE),
        "payload worker still busy after {SETTLE:?}"
    );
}

#[test]
fn arm_tracked_approach_commit_and_landing_send_exactly_these_calls() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.telemetry().expect("telemetry");
    take_log();

    // Each payload command is let through the worker before the next, so that the log's order
    // is the order of the calls (the loop itself never waits).
    let v = &mut rig.vehicle;
    v.obtain_authority().expect("arm");
    // Search down: yaw 5 deg/s, tilt -10 deg/s.
    v.send_velocity(Velocity {
        yaw_rate_dps: 5.0,
        ..Velocity::ZERO
    })
    .expect("velocity");
    v.gimbal(GimbalCommand::Speed {
        pan_dps: 0.0,
        tilt_dps: -10.0,
    })
    .expect("gimbal");
    settled(v);
    // Aim camera: a relative move, zoom in for three ticks (one start).
    v.gimbal(GimbalCommand::RelativeAngle {
        pan_deg: 2.4,
        tilt_deg: -1.2,
    })
    .expect("gimbal");
    settled(v);
    for _ in 0..3 {
        v.zoom(ZoomAction::In).expect("zoom");
        settled(v);
    }
    // Approach: forward 2 m/s, right 0.5 m/s, tracking the pad with the gimbal.
    v.send_velocity(Velocity {
        forward_mps: 2.0,
        right_mps: 0.5,
        up_mps: 0.0,
        yaw_rate_dps: 0.0,
    })
    .expect("velocity");
    v.gimbal(GimbalCommand::Speed {
        pan_dps: 5.0,
        tilt_dps: 2.5,
    })
    .expect("gimbal");
    settled(v);
    v.zoom(ZoomAction::Stop).expect("zoom");
    settled(v);
    v.zoom(ZoomAction::Stop).expect("nothing to stop");
    v.zoom(ZoomAction::None).expect("none");
    settled(v);
    // Zoomed out below Z = 2: switch to the wide stream.
    v.set_stream(Sensor::Wide).expect("stream");
    settled(v);
    // Hold twice (one stop), gimbal down three times (one reset).
    v.gimbal(GimbalCommand::Hold).expect("hold");
    settled(v);
    v.gimbal(GimbalCommand::Hold).expect("hold");
    settled(v);
    for _ in 0..3 {
        v.gimbal(GimbalCommand::Down).expect("down");
        settled(v);
    }
    // Descent, then commit.
    v.send_velocity(Velocity {
        forward_mps: 0.1,
        right_mps: -0.05,
        up_mps: -0.5,
        yaw_rate_dps: 0.0,
    })
    .expect("velocity");
    v.start_landing().expect("land");
    assert_eq!(
        without_renewals(take_log()),
        strings(&[
            "DjiFlightController_ObtainJoystickCtrlAuthority()",
            "DjiFlightController_SetJoystickMode(horizontal=1, vertical=0, yaw=1, coordinate=1, stable=1)",
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=5.000)",
            "DjiGimbalManager_Rotate(position=1, mode=2, pitch=-10.000, roll=0.000, yaw=0.000, time=0.050)",
            "DjiGimbalManager_Rotate(position=1, mode=0, pitch=-1.200, roll=0.000, yaw=2.400, time=0.500)",
            "DjiCameraManager_StartContinuousOpticalZoom(position=1, direction=1, speed=75)",
            "DjiFlightController_ExecuteJoystickAction(x=2.000, y=0.500, z=0.000, yaw=0.000)",
            "DjiGimbalManager_Rotate(position=1, mode=2, pitch=2.500, roll=0.000, yaw=5.000, time=0.050)",
            "DjiCameraManager_StopContinuousOpticalZoom(position=1)",
            "DjiCameraManager_SetStreamSource(position=1, source=1)",
            "DjiLiveview_StopH264Stream(position=1, source=2)",
            "DjiLiveview_StartH264Stream(position=1, source=1, callback=set)",
            "DjiGimbalManager_Rotate(position=1, mode=2, pitch=0.000, roll=0.000, yaw=0.000, time=0.050)",
            "DjiGimbalManager_Reset(position=1, mode=11)",
            "DjiFlightController_ExecuteJoystickAction(x=0.100, y=-0.050, z=-0.500, yaw=0.000)",
            "DjiFlightController_StartLanding()",
        ])
    );
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert_eq!((t.sensor, t.zoom, t.authority), (Sensor::Wide, 1.0, true));

    // Landing protection: hovering at 0.7 m in auto-landing, the FC waits for confirmation.
    rig.publish([0.0; 4], 2, 12, 0.7);
    rig.vehicle.telemetry().expect("telemetry");
    rig.vehicle.telemetry().expect("telemetry");
    assert_eq!(
        rig.vehicle.poll_event(),
        Some(VehicleEvent::LandingConfirmationNeeded)
    );
    assert_eq!(rig.vehicle.poll_event(), None, "asked once within a second");
    rig.vehicle.confirm_landing().expect("confirm");
    assert_eq!(
        take_log(),
        strings(&["DjiFlightController_StartConfirmLanding()"])
    );
    rig.publish([0.0; 4], 0, 0, 0.0);
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert!(t.flight_status.on_ground(), "motors stopped on the pad");
}

#[test]
fn shutdown_hands_back_first_then_stops_zoom_resets_the_gimbal_and_stops_the_sdk() {
    let mut rig = connect_rig();
    rig.vehicle.obtain_authority().expect("arm");
    rig.vehicle.zoom(ZoomAction::Out).expect("zoom");
    rig.settle();
    take_log();
    rig.vehicle.shutdown().expect("shutdown");
    assert_eq!(
        take_log(),
        strings(&[
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=0.000)",
            "DjiFlightController_ReleaseJoystickCtrlAuthority()",
            "DjiCameraManager_StopContinuousOpticalZoom(position=1)",
            "DjiGimbalManager_Reset(position=1, mode=3)",
            "DjiLiveview_StopH264Stream(position=1, source=2)",
            "DjiLiveview_Deinit()",
            "DjiCameraManager_DeInit()",
            "DjiGimbalManager_Deinit()",
            "DjiFlightController_DeInit()",
            "DjiFcSubscription_DeInit()",
            "DjiLogger_RemoveConsole()",
            "DjiCore_DeInit()",
        ])
    );
    rig.vehicle.shutdown().expect("idempotent");
    assert!(take_log().is_empty(), "a second shutdown sends nothing");
}

#[test]
fn release_brakes_to_hover_and_commands_need_authority_again() {
    let mut rig = connect_rig();
    rig.vehicle.obtain_authority().expect("arm");
    take_log();
    rig.vehicle.release_authority().expect("release");
    assert_eq!(
        rig.vehicle.send_velocity(Velocity {
            forward_mps: 1.0,
            ..Velocity::ZERO
        }),
        Err(VehicleError::NoAuthority)
    );
    assert_eq!(
        take_log(),
        strings(&[
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=0.000)",
            "DjiFlightController_ReleaseJoystickCtrlAuthority()",
        ])
    );
}

#[test]
fn pilot_override_through_the_authority_callback_ends_autonomy_at_once() {
    let mut rig = connect_rig();
    rig.vehicle.obtain_authority().expect("arm");
    take_log();
    // The flight controller confirming our own authority is not a loss.
    assert_eq!(
        fake::fire_authority_event(
            DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_OSDK,
            DJI_FLIGHT_CONTROLLER_OSDK_GET_JOYSTICK_CTRL_AUTH_EVENT
        ),
        0
    );
    assert_eq!(rig.vehicle.poll_event(), None);
    // The pilot flips the flight-mode switch.
    fake::fire_authority_event(
        DJI_FLIGHT_CONTROLLER_JOYSTICK_CTRL_AUTHORITY_RC,
        DJI_FLIGHT_CONTROLLER_RC_SWITCH_MODE_GET_JOYSTICK_CTRL_AUTH_EVENT,
    );
    match rig.vehicle.poll_event() {
        Some(VehicleEvent::AuthorityLost { reason }) => {
            assert!(reason.contains("switched flight mode"), "{reason}")
        }
        other => panic!("expected AuthorityLost, got {other:?}"),
    }
    assert_eq!(
        rig.vehicle.send_velocity(Velocity {
            forward_mps: 2.0,
            ..Velocity::ZERO
        }),
        Err(VehicleError::NoAuthority),
        "no command reaches the aircraft after the pilot took over"
    );
    assert!(take_log().is_empty());
    rig.publish_flying();
    assert!(!rig.vehicle.telemetry().expect("telemetry").authority);
}

#[test]
fn a_panic_in_the_owner_still_releases_authority() {
    let mut rig = connect_rig();
    rig.vehicle.obtain_authority().expect("arm");
    take_log();
    let Rig {
        vehicle,
        _guard,
        uart_peer,
        _uart_device,
        ..
    } = rig;
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        let _owned = vehicle;
        panic!("control loop bug");
    }));
    assert!(result.is_err());
    let log = take_log();
    assert!(
        log.contains(&"DjiFlightController_ReleaseJoystickCtrlAuthority()".to_string()),
        "{log:?}"
    );
    assert_eq!(log.last().map(String::as_str), Some("DjiCore_DeInit()"));
    drop((uart_peer, _uart_device, _guard));
}

#[test]
fn telemetry_older_than_the_timeout_is_a_lost_link_until_it_comes_back() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.telemetry().expect("fresh");
    rig.at(1_500);
    assert!(
        rig.vehicle.telemetry().is_ok(),
        "500 ms is still within the timeout"
    );
    rig.at(1_501);
    assert_eq!(rig.vehicle.telemetry(), Err(VehicleError::LinkLost));
    assert_eq!(rig.vehicle.telemetry(), Err(VehicleError::LinkLost));
    assert_eq!(rig.vehicle.poll_event(), Some(VehicleEvent::LinkLost));
    assert_eq!(rig.vehicle.poll_event(), None, "reported once");
    rig.publish_flying();
    assert_eq!(
        rig.vehicle.telemetry().map(|t| t.time),
        Ok(Duration::from_millis(1_501))
    );
    assert_eq!(rig.vehicle.poll_event(), Some(VehicleEvent::LinkRestored));
}

#[test]
fn non_finite_velocity_hovers_and_is_reported() {
    let mut rig = connect_rig();
    rig.vehicle.obtain_authority().expect("arm");
    take_log();
    let r = rig.vehicle.send_velocity(Velocity {
        forward_mps: f64::NAN,
        ..Velocity::ZERO
    });
    assert!(
        matches!(
            r,
            Err(VehicleError::Rejected {
                what: "velocity",
                ..
            })
        ),
        "{r:?}"
    );
    assert_eq!(
        take_log(),
        strings(&[
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=0.000)"
        ])
    );
}

#[test]
fn sdk_rejections_become_typed_errors() {
    let mut rig = connect_rig();
    fake::fail("DjiFlightController_ObtainJoystickCtrlAuthority", 0xE4);
    let r = rig.vehicle.obtain_authority();
    assert!(
        matches!(
            r,
            Err(VehicleError::Rejected {
                what: "joystick authority",
                ..
            })
        ),
        "{r:?}"
    );
    assert!(
        matches!(
            rig.vehicle.gimbal(GimbalCommand::Speed {
                pan_dps: f64::NAN,
                tilt_dps: 0.0
            }),
            Err(VehicleError::Rejected { what: "gimbal", .. })
        ),
        "a command that cannot be sent is refused at once"
    );
    // A payload call fails on the worker: reported as an event, and a failing speed rotation
    // is not renewed into a stream of errors.
    fake::fail(
        "DjiGimbalManager_Rotate",
        DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT,
    );
    take_log();
    rig.vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: 1.0,
            tilt_dps: 0.0,
        })
        .expect("queued");
    rig.settle();
    match rig.vehicle.poll_event() {
        Some(VehicleEvent::CommandFailed { call, error }) => {
            assert_eq!(call, VehicleCall::Gimbal);
            assert!(error.starts_with("Speed"), "{error}");
            assert!(error.ends_with(": gimbal timed out"), "{error}");
        }
        other => panic!("expected CommandFailed, got {other:?}"),
    }
    let rotations = |log: &[String]| log.iter().filter(|l| l.contains("_Rotate(")).count();
    assert_eq!(rotations(&fake::log()), 1);
    rig.vehicle.gimbal(GimbalCommand::Down).expect("queued");
    rig.settle();
    assert_eq!(rotations(&fake::log()), 1, "no renewal after the failure");
}

#[test]
fn no_aircraft_link_is_a_clear_error_and_the_sdk_can_be_started_again() {
    let _guard = lock();
    fake::reset();
    let clock_ms = Arc::new(AtomicU64::new(0));
    let e = PsdkVehicle::connect(config("/dev/alight-no-uart"), clock(&clock_ms))
        .err()
        .expect("no UART, no aircraft");
    assert!(matches!(e, PsdkError::NoAircraftLink { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("/dev/alight-no-uart") && text.contains("460800"),
        "{text}"
    );

    let (_peer, device) = TTYPort::pair().expect("pty pair");
    let name = device.name().expect("pty name");
    fake::reset();
    fake::fail("DjiCore_Init", DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT);
    let e = PsdkVehicle::connect(config(&name), clock(&clock_ms))
        .err()
        .expect("the aircraft does not answer");
    assert!(
        matches!(e, PsdkError::NoAircraftLink { code: 0xE1, .. }),
        "{e}"
    );
    fake::reset();
    let mut v = PsdkVehicle::connect(config(&name), clock(&clock_ms)).expect("starts again");
    let second = PsdkVehicle::connect(config(&name), clock(&clock_ms)).err();
    assert!(matches!(second, Some(PsdkError::AlreadyRunning)));
    v.shutdown().expect("shutdown");
}

#[test]
fn a_failing_module_tears_down_what_was_started() {
    let _guard = lock();
    fake::reset();
    let (_peer, device) = TTYPort::pair().expect("pty pair");
    let name = device.name().expect("pty name");
    fake::fail("DjiLiveview_Init", 0xEC);
    let clock_ms = Arc::new(AtomicU64::new(0));
    let e = PsdkVehicle::connect(config(&name), clock(&clock_ms)).err();
    assert!(
        matches!(
            e,
            Some(PsdkError::Sdk {
                call: "DjiLiveview_Init",
                code: 0xEC
            })
        ),
        "{e:?}"
    );
    let log = fake::log();
    assert!(log.contains(&"DjiFlightController_ReleaseJoystickCtrlAuthority()".to_string()));
    assert_eq!(log.last().map(String::as_str), Some("DjiCore_DeInit()"));
}

#[cfg(feature = "video")]
#[test]
fn live_view_frames_carry_sensor_zoom_and_gimbal_and_follow_stream_switches() {
    use crate::video::synthetic::strip_nals;
    use crate::video::tests::encode_gdr_stream;
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.telemetry().expect("telemetry");
    assert!(rig.vehicle.latest_frame().is_none());

    let wait_frame = |v: &mut PsdkVehicle, width: u32| {
        for _ in 0..2000 {
            if let Some(f) = v.latest_frame() {
                if f.width == width {
                    return f;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("no {width}-wide frame decoded");
    };
    // Mid-stream, as on the H20T: no IDR and no recovery-point SEI in what is fed.
    let zoom = encode_gdr_stream(1920, 1080, 12);
    for p in &zoom[1..] {
        assert!(fake::feed_h264(&strip_nals(p, &[5, 6])));
    }
    let f = wait_frame(&mut rig.vehicle, 1920);
    assert_eq!((f.sensor, f.height), (Sensor::Zoom, 1080));
    assert_eq!(f.captured_at, Duration::from_millis(1_000));
    assert!(f.gimbal.theta_g_deg.abs() < 1e-6);
    assert_eq!(f.gray_plane().map(<[u8]>::len), Some(1920 * 1080));

    rig.vehicle.set_stream(Sensor::Ir).expect("IR stream");
    rig.settle();
    rig.at(1_100);
    for p in encode_gdr_stream(640, 512, 6) {
        assert!(fake::feed_h264(&p));
    }
    let f = wait_frame(&mut rig.vehicle, 640);
    assert_eq!((f.sensor, f.height, f.zoom), (Sensor::Ir, 512, 1.0));
    assert_eq!(f.captured_at, Duration::from_millis(1_100));
}

#[test]
fn rust_layouts_match_the_c_compiler() {
    /// `(name, size_of)` for each type, the name as the C side spells it.
    macro_rules! sizes {
        ($($t:ident),* $(,)?) => {
            [$((stringify!($t), std::mem::size_of::<$t>())),*]
        };
    }
    let cases = sizes![
        T_DjiUserInfo,
        T_DjiOsalHandler,
        T_DjiHalUartHandler,
        T_DjiHalNetworkHandler,
        T_DjiSocketHandler,
        T_DjiHalNetworkDeviceInfo,
        T_DjiHalUsbBulkChannelInfo,
        T_DjiHalUsbBulkInfo,
        T_DjiHalUsbBulkDeviceInfo,
        T_DjiHalUsbBulkHandler,
        T_DjiDataTimestamp,
        T_DjiFcSubscriptionQuaternion,
        T_DjiFcSubscriptionVelocity,
        T_DjiFcSubscriptionRC,
        T_DjiFlightControllerJoystickCommand,
        T_DjiFlightControllerRidInfo,
        T_DjiFlightControllerJoystickCtrlAuthorityEventInfo,
        T_DjiFlightControllerJoystickMode,
        T_DjiGimbalManagerRotation,
        T_DjiCameraManagerOpticalZoomParam,
        T_DjiLoggerConsole,
    ];
    for (name, rust) in cases {
        assert_eq!(fake::c_sizeof(name), rust, "{name}");
    }
}

/// The control loop's part of a tracked approach at 20 Hz: a velocity every tick, a gimbal rate
/// that changes every tick, a relative move and a stream switch on the way. DJI's library (and
/// the fake) block in the gimbal and live-view calls for 50 ms to over a second.
#[test]
fn joystick_commands_are_never_held_up_by_gimbal_moves_or_a_stream_switch() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.telemetry().expect("telemetry");
    rig.vehicle.obtain_authority().expect("arm");
    take_log();
    let period = Duration::from_millis(50);
    let start = std::time::Instant::now();
    let mut worst = Duration::ZERO;
    let mut sends = Vec::new();
    for i in 0..60u32 {
        let deadline = start + period * i;
        if let Some(wait) = deadline.checked_duration_since(std::time::Instant::now()) {
            std::thread::sleep(wait);
        }
        let tick = std::time::Instant::now();
        let v = &mut rig.vehicle;
        v.send_velocity(Velocity {
            forward_mps: 2.0,
            ..Velocity::ZERO
        })
        .expect("velocity");
        sends.push(tick);
        v.gimbal(GimbalCommand::Speed {
            pan_dps: 1.0 + f64::from(i) * 0.1,
            tilt_dps: -2.0,
        })
        .expect("gimbal");
        if i == 20 {
            v.gimbal(GimbalCommand::RelativeAngle {
                pan_deg: 3.0,
                tilt_deg: -1.0,
            })
            .expect("gimbal");
        }
        if i == 30 {
            v.set_stream(Sensor::Wide).expect("stream");
        }
        v.telemetry().expect("telemetry");
        worst = worst.max(tick.elapsed());
    }
    // What the aircraft sees is the period plus the time the loop spent in the vehicle's calls
    // (plus the scheduler's own delay, which no vehicle can remove). The fake's shortest
    // blocking payload call is a 50 ms speed rotation: a tick well under that made none of
    // them, and its commands go out at most 50 ms + its call time apart (about 51 ms here;
    // 60 ms is the limit a blocking call would break at once, by 450 ms with the old 0.5 s).
    assert!(
        worst < Duration::from_millis(40),
        "a tick spent {worst:?} in vehicle calls (period {period:?})"
    );
    let longest_gap = sends
        .windows(2)
        .map(|w| w[1] - w[0])
        .max()
        .unwrap_or_default();
    // The figures, for the record (`cargo test -p alight-psdk joystick -- --nocapture`).
    eprintln!(
        "joystick stream: slowest tick in vehicle calls {worst:?}, longest gap {longest_gap:?}"
    );
    rig.settle();
    let log = take_log();
    let count = |p: &str| log.iter().filter(|l| l.starts_with(p)).count();
    assert_eq!(
        count("DjiFlightController_ExecuteJoystickAction"),
        60,
        "every tick's velocity reached the aircraft (longest gap {longest_gap:?})"
    );
    // The worker did carry the payload commands out: rates, the move and the switch.
    assert!(
        count("DjiGimbalManager_Rotate(position=1, mode=2,") >= 5,
        "{log:?}"
    );
    assert_eq!(
        count("DjiGimbalManager_Rotate(position=1, mode=0,"),
        1,
        "{log:?}"
    );
    assert_eq!(
        count("DjiLiveview_StartH264Stream(position=1, source=1,"),
        1,
        "{log:?}"
    );
    assert_eq!(rig.vehicle.telemetry().map(|t| t.sensor), Ok(Sensor::Wide));
}

#[test]
fn a_failed_stream_start_keeps_the_old_sensor_streaming_and_is_retried() {
    let mut rig = connect_rig();
    rig.publish_flying();
    take_log();
    fake::fail_times("DjiLiveview_StartH264Stream", 0xEC, 1);
    rig.vehicle.set_stream(Sensor::Ir).expect("queued");
    rig.settle();
    assert_eq!(
        take_log(),
        strings(&[
            "DjiCameraManager_SetStreamSource(position=1, source=3)",
            "DjiLiveview_StopH264Stream(position=1, source=2)",
            "DjiLiveview_StartH264Stream(position=1, source=3, callback=set)",
            // Back to the stream the loop believes it has.
            "DjiCameraManager_SetStreamSource(position=1, source=2)",
            "DjiLiveview_StartH264Stream(position=1, source=2, callback=set)",
        ])
    );
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert_eq!(t.sensor, Sensor::Zoom, "the old sensor still streams");
    match rig.vehicle.poll_event() {
        Some(VehicleEvent::CommandFailed { call, error }) => {
            assert_eq!(call, VehicleCall::SetStream);
            assert!(error.starts_with("to ir: "), "{error}");
        }
        other => panic!("expected CommandFailed, got {other:?}"),
    }
    // Retried by the worker a second later, without the loop asking again.
    let deadline = std::time::Instant::now() + SETTLE;
    while rig.vehicle.telemetry().map(|t| t.sensor) != Ok(Sensor::Ir) {
        assert!(
            std::time::Instant::now() < deadline,
            "no retry: {:?}",
            fake::log()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(
        take_log(),
        strings(&[
            "DjiCameraManager_SetStreamSource(position=1, source=3)",
            "DjiLiveview_StopH264Stream(position=1, source=2)",
            "DjiLiveview_StartH264Stream(position=1, source=3, callback=set)",
        ])
    );
    assert_eq!(rig.vehicle.poll_event(), None);
    // Switched: nothing is retried any more, and the worker rests.
    rig.settle();
    let batches = rig.vehicle.payload_batches();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(rig.vehicle.payload_batches(), batches, "the worker spins");
    assert!(take_log().is_empty());
}

#[test]
fn a_second_refusal_while_restoring_still_restarts_the_old_stream() {
    let mut rig = connect_rig();
    rig.publish_flying();
    take_log();
    // The switch fails, and so does setting the old source back.
    fake::fail("DjiCameraManager_SetStreamSource", 0xEC);
    rig.vehicle.set_stream(Sensor::Ir).expect("queued");
    rig.settle();
    assert_eq!(
        take_log(),
        strings(&["DjiCameraManager_SetStreamSource(position=1, source=3)"]),
        "a refused source changes nothing else"
    );
    // Now the new stream's start fails, and then the old source is refused too.
    fake::reset_failures();
    fake::fail_times("DjiLiveview_StartH264Stream", 0xEC, 1);
    fake::fail_after("DjiCameraManager_SetStreamSource", 0xEC, 1, 1);
    rig.vehicle.set_stream(Sensor::Wide).expect("queued");
    rig.settle();
    let log = take_log();
    assert_eq!(
        log.last().map(String::as_str),
        Some("DjiLiveview_StartH264Stream(position=1, source=2, callback=set)"),
        "{log:?}"
    );
    assert_eq!(rig.vehicle.telemetry().map(|t| t.sensor), Ok(Sensor::Zoom));
    // A request for the sensor that streams ends the pending retry.
    rig.vehicle.set_stream(Sensor::Zoom).expect("queued");
    rig.settle();
    std::thread::sleep(Duration::from_millis(1_500));
    assert!(
        !take_log().iter().any(|l| l.contains("SetStreamSource")),
        "no retry after the request changed"
    );
}

#[test]
fn a_stalled_loop_stops_the_gimbal_renewals() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: 5.0,
            tilt_dps: 0.0,
        })
        .expect("gimbal");
    rig.settle();
    let rotations = || {
        fake::log()
            .iter()
            .filter(|l| l.starts_with("DjiGimbalManager_Rotate(position=1, mode=2"))
            .count()
    };
    // The loop ticks (telemetry every 50 ms): the rotation is renewed.
    let before = rotations();
    for _ in 0..10 {
        rig.vehicle.telemetry().expect("telemetry");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(rotations() >= before + 2, "renewed while the loop runs");
    // The loop stops calling: within the silence limit the renewals stop.
    std::thread::sleep(crate::payload::LOOP_SILENCE + Duration::from_millis(200));
    let stalled = rotations();
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(rotations(), stalled, "no renewal without the loop");
    // It resumes with the loop.
    let deadline = std::time::Instant::now() + SETTLE;
    while rotations() == stalled {
        assert!(std::time::Instant::now() < deadline, "never resumed");
        rig.vehicle.telemetry().expect("telemetry");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_failed_zoom_stop_is_tried_again() {
    let mut rig = connect_rig();
    rig.vehicle.zoom(ZoomAction::In).expect("zoom");
    rig.settle();
    fake::fail_times("DjiCameraManager_StopContinuousOpticalZoom", 0xEC, 2);
    take_log();
    rig.vehicle.zoom(ZoomAction::Stop).expect("queued");
    let deadline = std::time::Instant::now() + SETTLE;
    let stops = || {
        fake::log()
            .iter()
            .filter(|l| l.starts_with("DjiCameraManager_StopContinuousOpticalZoom"))
            .count()
    };
    while stops() < 3 {
        assert!(
            std::time::Instant::now() < deadline,
            "stop not retried: {:?}",
            fake::log()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    rig.settle();
    std::thread::sleep(crate::payload::ZOOM_STOP_RETRY * 3);
    assert_eq!(stops(), 3, "stopped on the third try, then left alone");
    let failures = std::iter::from_fn(|| rig.vehicle.poll_event())
        .filter(|e| matches!(e, VehicleEvent::CommandFailed { .. }))
        .count();
    assert_eq!(failures, 2);
}

#[test]
fn landing_is_confirmed_in_the_window_and_asked_again_when_refused() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.obtain_authority().expect("arm");
    rig.vehicle.start_landing().expect("land");
    let mut now = 1_000;
    // Auto-landing (display mode 12), descending past the window's top and into it.
    for height in [5.0, 0.9, 0.8, 0.76] {
        now += 50;
        rig.at(now);
        rig.publish([0.0; 4], 2, 12, height);
        rig.vehicle.telemetry().expect("telemetry");
        assert_eq!(rig.vehicle.poll_event(), None, "at {height} m");
    }
    now += 50;
    rig.at(now);
    rig.publish([0.0; 4], 2, 12, 0.7);
    rig.vehicle.telemetry().expect("telemetry");
    assert_eq!(
        rig.vehicle.poll_event(),
        Some(VehicleEvent::LandingConfirmationNeeded)
    );
    fake::fail_times("DjiFlightController_StartConfirmLanding", 0xEC, 1);
    assert!(rig.vehicle.confirm_landing().is_err(), "refused once");
    // Still waiting at 0.7 m: asked again after a second, not before.
    for step in 1..=20u64 {
        rig.at(now + step * 50);
        rig.publish([0.0; 4], 2, 12, 0.7);
        rig.vehicle.telemetry().expect("telemetry");
        let event = rig.vehicle.poll_event();
        if step < 20 {
            assert_eq!(event, None, "{} ms after the refusal", step * 50);
        } else {
            assert_eq!(event, Some(VehicleEvent::LandingConfirmationNeeded));
        }
    }
    rig.vehicle.confirm_landing().expect("confirmed");
    // Below the window (the aircraft descends after the confirmation): not asked.
    rig.at(now + 2_500);
    rig.publish([0.0; 4], 2, 12, 0.5);
    rig.vehicle.telemetry().expect("telemetry");
    assert_eq!(rig.vehicle.poll_event(), None);
}

#[test]
fn cancel_landing_stops_the_flight_controllers_landing() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.obtain_authority().expect("arm");
    rig.vehicle.start_landing().expect("land");
    take_log();
    rig.vehicle.cancel_landing().expect("cancel");
    assert_eq!(
        take_log(),
        strings(&["DjiFlightController_CancelLanding()"])
    );
    // No confirmation is asked for a landing that was cancelled.
    rig.publish([0.0; 4], 2, 12, 0.7);
    rig.vehicle.telemetry().expect("telemetry");
    assert_eq!(rig.vehicle.poll_event(), None);
    fake::fail("DjiFlightController_CancelLanding", 0xEC);
    assert!(matches!(
        rig.vehicle.cancel_landing(),
        Err(VehicleError::Rejected {
            what: "cancel landing",
            ..
        })
    ));
}

#[test]
fn release_comes_right_after_the_zero_velocity_while_the_payload_is_busy() {
    let mut rig = connect_rig();
    rig.publish_flying();
    rig.vehicle.obtain_authority().expect("arm");
    rig.vehicle
        .gimbal(GimbalCommand::Speed {
            pan_dps: 10.0,
            tilt_dps: 0.0,
        })
        .expect("gimbal");
    rig.settle();
    take_log();
    // A stream switch in progress on the worker: DJI's Stop sleeps 500 ms and Start stops
    // again first, so the worker is inside the library for over a second.
    rig.vehicle.set_stream(Sensor::Ir).expect("stream");
    let deadline = std::time::Instant::now() + SETTLE;
    while !fake::log()
        .iter()
        .any(|l| l.starts_with("DjiCameraManager_SetStreamSource(position=1, source=3)"))
    {
        assert!(std::time::Instant::now() < deadline, "switch never began");
        std::thread::sleep(Duration::from_millis(2));
    }
    // The loop's exit on abort or pilot override: zero velocity, release, then the payload.
    let started = std::time::Instant::now();
    let v = &mut rig.vehicle;
    v.send_velocity(Velocity::ZERO).expect("zero");
    v.release_authority().expect("release");
    let released_in = started.elapsed();
    v.zoom(ZoomAction::Stop).expect("zoom stop");
    v.gimbal(GimbalCommand::Down).expect("down");
    rig.settle();
    let log = without_renewals(take_log());
    let flight: Vec<&String> = log
        .iter()
        .filter(|l| l.starts_with("DjiFlightController_"))
        .collect();
    assert_eq!(
        flight,
        [
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=0.000)",
            "DjiFlightController_ExecuteJoystickAction(x=0.000, y=0.000, z=0.000, yaw=0.000)",
            "DjiFlightController_ReleaseJoystickCtrlAuthority()",
        ]
    );
    let at = |p: &str| {
        log.iter()
            .position(|l| l.starts_with(p))
            .unwrap_or_else(|| panic!("no {p} in {log:?}"))
    };
    let release = at("DjiFlightController_ReleaseJoystickCtrlAuthority");
    let started_ir = at("DjiLiveview_StartH264Stream(position=1, source=3");
    let reset = at("DjiGimbalManager_Reset(position=1, mode=11)");
    assert!(release < started_ir && started_ir < reset, "{log:?}");
    assert!(
        released_in < Duration::from_millis(300),
        "the release waited {released_in:?} (the switch holds the library for over 1 s)"
    );
}

#[test]
fn the_gimbal_heading_offset_is_measured_after_the_start_up_reset_settles() {
    let mut rig = connect_rig();
    // Before the reset settles (2 s on the loop's clock) no offset is applied.
    assert!(fake::publish(&fake::Sample {
        heading_deg: 30.0,
        gimbal_yaw_relative_deg: 3.0,
        ..fake::Sample::default()
    }));
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert!((t.gimbal.phi_g_deg - 3.0).abs() < 1e-3, "{:?}", t.gimbal);
    // Settled and centred, the gimbal still reads 3 deg off the heading: that is the offset.
    rig.at(3_000);
    assert!(fake::publish(&fake::Sample {
        heading_deg: 30.0,
        gimbal_yaw_relative_deg: 3.0,
        ..fake::Sample::default()
    }));
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert!(t.gimbal.phi_g_deg.abs() < 1e-3, "{:?}", t.gimbal);
    // Later readings are corrected by it.
    assert!(fake::publish(&fake::Sample {
        heading_deg: 30.0,
        gimbal_yaw_relative_deg: 13.0,
        ..fake::Sample::default()
    }));
    let t = rig.vehicle.telemetry().expect("telemetry");
    assert!((t.gimbal.phi_g_deg - 10.0).abs() < 1e-3, "{:?}", t.gimbal);
}

#[test]
fn start_up_failures_of_stream_source_and_gimbal_mode_are_flown_through() {
    let _guard = lock();
    fake::reset();
    let (_peer, device, name) = fake::uart_pair().expect("pty pair");
    let clock_ms = Arc::new(AtomicU64::new(1_000));
    fake::fail("DjiCameraManager_SetStreamSource", 0xEC);
    let mut v = PsdkVehicle::connect(config(&name), clock(&clock_ms))
        .expect("a stream source the camera refused at start does not stop the aircraft");
    assert!(fake::log()
        .contains(&"DjiLiveview_StartH264Stream(position=1, source=2, callback=set)".to_string()));
    v.shutdown().expect("shutdown");
    fake::reset();
    fake::fail("DjiGimbalManager_SetMode", 0xEC);
    let mut v = PsdkVehicle::connect(config(&name), clock(&clock_ms)).expect("starts");
    v.shutdown().expect("shutdown");
    drop(device);
}

/// Everything logged in this test binary, once `capture_log` has installed the subscriber.
static LOG: std::sync::Mutex<Vec<u8>> = std::sync::Mutex::new(Vec::new());

/// Installs a process-wide subscriber that keeps every line in `LOG` (a scoped subscriber
/// would miss events whose call sites other test threads registered first).
fn capture_log() {
    struct Writer;
    impl std::io::Write for Writer {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            LOG.lock()
                .unwrap_or_else(|e| e.into_inner())
                .extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    static INSTALL: std::sync::Once = std::sync::Once::new();
    INSTALL.call_once(|| {
        let subscriber = tracing_subscriber::fmt()
            .with_writer(|| Writer)
            .with_ansi(false)
            .with_max_level(tracing::Level::DEBUG)
            .finish();
        tracing::subscriber::set_global_default(subscriber).expect("the only subscriber");
    });
}

#[test]
fn the_sdks_own_log_lines_reach_alights_log() {
    capture_log();
    let start = LOG.lock().unwrap_or_else(|e| e.into_inner()).len();
    let rig = connect_rig();
    let text = String::from_utf8_lossy(&LOG.lock().unwrap_or_else(|e| e.into_inner())[start..])
        .into_owned();
    assert!(
        text.contains("INFO dji_psdk:") && text.contains("Payload SDK Version : V3.13.1"),
        "{text}"
    );
    assert!(!text.contains('\r'), "line ends stripped: {text:?}");
    drop(rig);
}
