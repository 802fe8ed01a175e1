//! A scenario flown through the MAVLink path: the simulated ArduCopter
//! ([`alight_sim::mavlink_fc`]) on loopback UDP, alight's MAVLink backend on the other end, the
//! camera's H.264 over UDP between them, and the loop ticking on the wall clock (scaled), as it
//! does on a real aircraft. `alight sim SCENARIO --vehicle mavlink` and the service's MAVLink
//! landing test fly it.

use alight_autopilot::{FlightHeader, TickRecord};
use alight_config::Config;
use alight_core::{Mode, Sensor};
use alight_mavlink::config::RawMavlinkConfig;
use alight_mavlink::MavlinkVehicle;
use alight_service::flight::LoopPilot;
use alight_service::{OperatorActions, Pilot, ServiceError};
use alight_sim::mavlink_fc::{CameraStream, SimAutopilot};
use alight_sim::{liveview, Scenario, Touchdown, Truth};
use std::net::UdpSocket;
use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The world, the pilot flying it, and their common clock.
pub struct MavlinkWorld {
    pub autopilot: SimAutopilot,
    pub pilot: LoopPilot<MavlinkVehicle>,
    /// The loop's (and the world's) clock reads zero here...
    pub epoch: Instant,
    /// ...and runs this many times faster than the wall clock.
    pub time_scale: f64,
}

/// The world's camera, an H20T behind a MAVLink camera: a stream per sensor (ids in this
/// order from 1), one shown at a time.
const STREAMED: [Sensor; 3] = [Sensor::Wide, Sensor::Zoom, Sensor::Ir];

/// The `mavlink.toml` of a simulated world: the flight controller's port, the camera's zoom
/// range (the camera file's), the scenario's starting sensor's stream as `video.url` and the
/// others' as `[video.<sensor>]`.
fn settings_text(
    autopilot_port: u16,
    streams: &[CameraStream],
    shown: Sensor,
    zoom: (f64, f64),
) -> String {
    let url = |c: &CameraStream| format!("url = \"udp://{}\"\nstream_id = {}\n", c.to, c.stream_id);
    let mut text = format!(
        "[link]\nconnection = \"udpout:127.0.0.1:{autopilot_port}\"\nconnect_timeout_s = 60\n\
         [camera]\nsensor = \"{}\"\nzoom = \"continuous\"\nmin_zoom = {}\nmax_zoom = {}\n[video]\n",
        shown.as_str(),
        zoom.0,
        zoom.1
    );
    if let Some(c) = streams.iter().find(|c| c.sensor == shown) {
        text.push_str(&url(c));
    }
    for c in streams.iter().filter(|c| c.sensor != shown) {
        text.push_str(&format!("[video.{}]\n{}", c.sensor.as_str(), url(c)));
    }
    text
}

/// Builds the world for `scenario` and connects alight's MAVLink backend to it (blocking: up to
/// the connect timeout).
pub fn world(
    config: &Config,
    scenario: &Scenario,
    time_scale: f64,
) -> Result<MavlinkWorld, ServiceError> {
    let scenario = &streamed(scenario);
    let (sim, pad) = crate::pilots::simulator(config, scenario)?;
    let zoom_range = sim.hardware().rig.zoom.zoom_range();
    let epoch = Instant::now();
    let clock: alight_mavlink::Clock = Arc::new(move || epoch.elapsed().mul_f64(time_scale));
    let mut streams = Vec::new();
    for (sensor, stream_id) in STREAMED.into_iter().zip(1..) {
        let port = UdpSocket::bind("127.0.0.1:0")
            .and_then(|s| s.local_addr())
            .map_err(|e| ServiceError::setup("a port for the video", e))?
            .port();
        streams.push(CameraStream {
            stream_id,
            sensor,
            to: ([127, 0, 0, 1], port).into(),
        });
    }
    let autopilot = SimAutopilot::start(sim, clock.clone(), streams.clone())
        .map_err(|e| ServiceError::setup("the simulated flight controller", e))?;
    let text = settings_text(autopilot.port(), &streams, scenario.sensor, zoom_range);
    let path = Path::new("mavlink.toml (simulated)");
    let raw: RawMavlinkConfig = alight_config::parse_toml(&text, path)
        .map_err(|e| ServiceError::setup("the MAVLink settings", e))?;
    let settings = raw
        .validate(path)
        .map_err(|e| ServiceError::setup("the MAVLink settings", e))?;
    let vehicle = MavlinkVehicle::connect(settings, clock)
        .map_err(|e| ServiceError::setup("the MAVLink link", e))?;
    let pilot = LoopPilot::from_config(vehicle, config, pad)?;
    Ok(MavlinkWorld {
        autopilot,
        pilot,
        epoch,
        time_scale,
    })
}

/// The scenario as a network camera shows it. A camera's stream is never instantaneous, and
/// the receiver stamps frames on arrival and takes the capture as the arrival less its
/// configured latency: a scenario without a live-view latency (the ideal conditions, where the
/// direct simulator stamps frames at their capture) streams with the simulator's realistic
/// latency and jitter here, the world's own figures. Without it the world's frames arrived
/// 0.25 s after alight believed they were captured: every gimbal move then read as the pad
/// moving, and on a loaded machine the landing lost the pad to the estimate's phantom velocity.
fn streamed(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    if s.liveview.latency.is_zero() && s.liveview.jitter.is_zero() {
        s.liveview.latency = Duration::from_secs_f64(liveview::REALISTIC_LATENCY_S);
        s.liveview.jitter = Duration::from_secs_f64(liveview::REALISTIC_JITTER_S);
    }
    s
}

/// One flight through the MAVLink path.
#[derive(Debug, Clone)]
pub struct MavlinkFlight {
    /// The last tick's mode: Landed, Aborted, or whatever it was at the time limit.
    pub mode: Mode,
    pub touchdown: Option<Touchdown>,
    /// Mode changes: `[time_s, mode]`.
    pub modes: Vec<(f64, Mode)>,
    /// World seconds flown, and the wall seconds they took.
    pub sim_s: f64,
    pub wall_s: f64,
    /// Frame to command (the vehicle handing a frame over to the command its detection
    /// steered being sent), wall time, for every detection taken while armed.
    pub frame_to_command: Vec<Duration>,
}

/// What [`fly`] shows its observer: the flight's header before the first tick, then each tick's
/// record with the world's truth at it (what a lock-step run's `--log` holds).
#[derive(Debug)]
pub enum Flown<'a> {
    Started(&'a FlightHeader),
    Ticked {
        record: &'a TickRecord,
        truth: &'a Truth,
    },
}

/// Arms once the detector has examined a frame of the camera's stream (as an operator arms with
/// the live view on the screen; the lock-step runs have frames from their first tick, and a
/// Static Search begun before the stream opens, about a second in, looks for the pad in half
/// its frames) and ticks at the control rate on the scaled wall clock until Landed, Aborted,
/// a touchdown outside them, or `time_limit` of world time. `observe` sees the header and every
/// tick; `Break` ends the flight there, as the time limit would.
pub fn fly(
    config: &Config,
    scenario: &Scenario,
    time_scale: f64,
    mut observe: impl FnMut(Flown<'_>) -> ControlFlow<()>,
) -> Result<MavlinkFlight, ServiceError> {
    let wall = Instant::now();
    let MavlinkWorld {
        autopilot,
        mut pilot,
        epoch,
        time_scale,
    } = world(config, scenario, time_scale)?;
    let wall_period = config.service.control_period().div_f64(time_scale);
    let mut due = Instant::now();
    let mut modes: Vec<(f64, Mode)> = Vec::new();
    let mut frame_to_command = Vec::new();
    let mut armed = false;
    let mut video_live = false;
    let mut stopped = observe(Flown::Started(&pilot.flight_header())).is_break();
    let (mode, now) = loop {
        let t = Instant::now();
        if t < due {
            std::thread::sleep(due - t);
        }
        due = due.max(Instant::now() - wall_period) + wall_period;
        let now = epoch.elapsed().mul_f64(time_scale);
        let out = pilot.tick(
            now,
            OperatorActions {
                arm: video_live && !armed,
                ..OperatorActions::default()
            },
        );
        armed = armed || video_live;
        video_live = out.record.policy.observation.examined_until.is_some();
        if let Some(d) = out.frame_to_command {
            frame_to_command.push(d);
        }
        if modes.last().map(|m| m.1) != Some(out.record.mode) {
            modes.push((out.record.time_s, out.record.mode));
        }
        let (touched, truth) = {
            let sim = autopilot.sim();
            (sim.touchdown().is_some(), sim.truth())
        };
        stopped = stopped
            || observe(Flown::Ticked {
                record: &out.record,
                truth: &truth,
            })
            .is_break();
        if matches!(out.record.mode, Mode::Landed | Mode::Aborted)
            || (touched && out.record.mode != Mode::Commit)
            || now >= scenario.time_limit
            || stopped
        {
            break (out.record.mode, now);
        }
    };
    let touchdown = autopilot.sim().touchdown();
    Ok(MavlinkFlight {
        mode,
        touchdown,
        modes,
        sim_s: now.as_secs_f64(),
        wall_s: wall.elapsed().as_secs_f64(),
        frame_to_command,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(name: &str) -> Scenario {
        let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        Scenario::load(&repo.join("config/scenarios").join(name)).expect("scenario")
    }

    #[test]
    fn a_network_camera_is_late_even_in_ideal_conditions() {
        let ideal = scenario("active-ir-15m.toml");
        assert!(
            ideal.liveview.latency.is_zero(),
            "premise: the ideal preset"
        );
        let s = streamed(&ideal);
        assert_eq!(
            (s.liveview.latency, s.liveview.jitter),
            (
                Duration::from_secs_f64(liveview::REALISTIC_LATENCY_S),
                Duration::from_secs_f64(liveview::REALISTIC_JITTER_S)
            )
        );
        // The scenario's own figures stand where it has them.
        let realistic = scenario("active-ir-15m-realistic.toml");
        assert!(!realistic.liveview.latency.is_zero());
        assert_eq!(streamed(&realistic).liveview, realistic.liveview);
    }
}
