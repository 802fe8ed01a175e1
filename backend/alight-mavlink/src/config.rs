//! `mavlink.toml`: how alight reaches a PX4 or ArduPilot autopilot, read in two stages (raw
//! serde structs, then one validated [`MavlinkConfig`]). The repository holds
//! `config/mavlink.example.toml`, every key documented.

use crate::link::Endpoint;
use crate::modes::Autopilot;
use crate::video::{StreamConfig, VideoConfig};
use alight_config::{Checker, ConfigError, ErrorKind};
use alight_core::Sensor;
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMavlinkConfig {
    pub link: RawLink,
    #[serde(default)]
    pub autopilot: RawAutopilot,
    #[serde(default)]
    pub rc: RawRc,
    #[serde(default)]
    pub gimbal: RawGimbal,
    #[serde(default)]
    pub camera: RawCamera,
    #[serde(default)]
    pub precland: RawPrecland,
    pub video: Option<RawVideo>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawVideo {
    pub url: String,
    pub stream_id: Option<u8>,
    pub silence_s: Option<f64>,
    /// A camera that streams each of its sensors separately: the others' streams.
    pub wide: Option<RawStream>,
    pub zoom: Option<RawStream>,
    pub ir: Option<RawStream>,
}

/// One more sensor's stream of a multi-sensor camera (`[video.wide]`, `[video.zoom]`,
/// `[video.ir]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStream {
    pub url: String,
    pub stream_id: u8,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPrecland {
    pub mode: Option<Precland>,
}

/// Who flies the last metres of the descent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Precland {
    /// alight, to the ground: the commit stays in GUIDED / OFFBOARD and its velocity setpoints
    /// (the sink and the horizontal corrections) fly on until the autopilot's land detector
    /// reports the aircraft landed (EXTENDED_SYS_STATE), then LAND, which disarms it there. The
    /// method with no rangefinder, and corrected all the way down as on DJI's landing.
    Alight,
    /// The autopilot's LAND at the commit, alight's corrections ending there (the autopilot
    /// holds the position it had; a drift after it is not corrected).
    Land,
    /// The autopilot's LAND at the commit, and LANDING_TARGET (angles, `position_valid = 0`)
    /// for each detection, so that the autopilot's precision landing (ArduPilot PLND_TYPE = 1
    /// with a rangefinder) steers it.
    Autopilot,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLink {
    pub connection: String,
    pub system_id: Option<u8>,
    pub component_id: Option<u8>,
    pub target_system: Option<u8>,
    pub target_component: Option<u8>,
    pub heartbeat_timeout_s: Option<f64>,
    pub connect_timeout_s: Option<f64>,
    pub command_ack_wait_ms: Option<u64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAutopilot {
    pub kind: Option<Autopilot>,
    pub release_mode: Option<ReleaseMode>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRc {
    pub roll_channel: Option<u8>,
    pub pitch_channel: Option<u8>,
    pub throttle_channel: Option<u8>,
    pub yaw_channel: Option<u8>,
    pub trim_us: Option<u16>,
    pub half_range_us: Option<u16>,
    pub override_deflection: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGimbal {
    pub protocol: Option<GimbalProtocol>,
    pub component: Option<u8>,
    pub device_id: Option<u8>,
    pub mount_rate_lead_s: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    pub component: Option<u8>,
    pub sensor: Option<Sensor>,
    pub zoom: Option<ZoomKind>,
    pub min_zoom: Option<f64>,
    pub max_zoom: Option<f64>,
}

/// The mode alight hands the aircraft to when it lets go (abort, end of autonomy, a pilot's
/// stick): one that holds position and gives the sticks to the pilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReleaseMode {
    /// ArduPilot LOITER, PX4 AUTO.LOITER (Hold).
    Loiter,
    /// ArduPilot POSHOLD, PX4 POSCTL (Position): the pilot's sticks fly at once.
    Position,
    /// ArduPilot BRAKE (stops hard, then waits for a mode change); PX4 has none (Hold).
    Brake,
}

/// How the gimbal is pointed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GimbalProtocol {
    /// Gimbal protocol v2 when the aircraft reports GIMBAL_DEVICE_ATTITUDE_STATUS, else the
    /// mount commands.
    Auto,
    /// Gimbal protocol v2: GIMBAL_MANAGER_SET_PITCHYAW (rates and angles).
    V2,
    /// MAV_CMD_DO_MOUNT_CONTROL (angles only) and MOUNT_ORIENTATION, for old mounts.
    Mount,
}

/// The camera's zoom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoomKind {
    /// MAV_CMD_SET_CAMERA_ZOOM with ZOOM_TYPE_CONTINUOUS; CAMERA_SETTINGS reports the level.
    Continuous,
    /// A fixed lens: zoom commands do nothing and the zoom factor is 1.
    None,
}

/// The pilot's sticks on the remote controller, as RC_CHANNELS reports them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RcMap {
    /// 1-based channel numbers (ArduPilot's RCMAP_*, PX4's RC_MAP_*).
    pub roll: u8,
    pub pitch: u8,
    pub throttle: u8,
    pub yaw: u8,
    /// Pulse width of a centred stick, microseconds.
    pub trim_us: u16,
    /// Pulse width from centre to full deflection, microseconds.
    pub half_range_us: u16,
    /// Stick deflection (any axis, [0, 1]) beyond which the pilot takes over.
    pub override_deflection: f64,
}

/// The validated MAVLink settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MavlinkConfig {
    #[serde(skip)]
    pub endpoint: Endpoint,
    /// alight's own ids: the autopilot's system, the onboard computer's component (191).
    pub system_id: u8,
    pub component_id: u8,
    /// The autopilot's ids.
    pub target_system: u8,
    pub target_component: u8,
    /// No autopilot heartbeat for this long: the link is lost.
    pub heartbeat_timeout: Duration,
    /// How long [`crate::MavlinkVehicle::connect`] waits for the autopilot's first heartbeat.
    pub connect_timeout: Duration,
    /// How long a mode change waits for its COMMAND_ACK (below a control tick).
    pub command_ack_wait: Duration,
    /// The autopilot, or `None` to take it from the heartbeat.
    pub autopilot: Option<Autopilot>,
    pub release_mode: ReleaseMode,
    pub rc: RcMap,
    pub gimbal_protocol: GimbalProtocol,
    /// Who receives gimbal commands: the gimbal manager (ArduPilot: the autopilot, 1).
    pub gimbal_component: u8,
    /// The gimbal device (0: all).
    pub gimbal_device_id: u8,
    /// Mount protocol only: a speed command becomes an angle this far ahead, seconds.
    pub mount_rate_lead: Duration,
    /// The camera's component (MAV_COMP_ID_CAMERA = 100).
    pub camera_component: u8,
    /// The sensor the camera streams at start (`video.url`'s).
    pub sensor: Sensor,
    pub zoom: ZoomKind,
    /// The zoom factors at CAMERA_SETTINGS's zoom levels 0 % and 100 %.
    pub min_zoom: f64,
    pub max_zoom: f64,
    pub precland: Precland,
    /// The camera's stream; `None`: no frames (alight cannot see the pad and hovers).
    pub video: Option<VideoConfig>,
}

/// Reads and validates `path`.
pub fn load(path: &Path) -> Result<MavlinkConfig, ConfigError> {
    let raw: RawMavlinkConfig = alight_config::load_toml(path)?;
    raw.validate(path)
}

fn out_of_range(file: &Path, key: &str, reason: impl Into<String>) -> ConfigError {
    ConfigError::new(ErrorKind::OutOfRange, file, key, reason)
}

fn seconds(
    file: &Path,
    key: &str,
    value: Option<f64>,
    default: f64,
    lo: f64,
    hi: f64,
) -> Result<Duration, ConfigError> {
    Checker::new(file)
        .range(key, value.unwrap_or(default), lo, hi, "s")
        .map(Duration::from_secs_f64)
}

fn nonzero(file: &Path, key: &str, value: Option<u8>, default: u8) -> Result<u8, ConfigError> {
    match value.unwrap_or(default) {
        0 => Err(out_of_range(
            file,
            key,
            "must be in [1, 255], got 0 (0 is the broadcast id)",
        )),
        v => Ok(v),
    }
}

impl RawMavlinkConfig {
    pub fn validate(self, file: &Path) -> Result<MavlinkConfig, ConfigError> {
        let endpoint = Endpoint::parse(&self.link.connection)
            .map_err(|reason| out_of_range(file, "link.connection", reason))?;
        let ack_ms = self.link.command_ack_wait_ms.unwrap_or(40);
        if !(1..=200).contains(&ack_ms) {
            return Err(out_of_range(
                file,
                "link.command_ack_wait_ms",
                format!("must be in [1, 200] (a mode change waits at most this long in a control tick), got {ack_ms}"),
            ));
        }
        let heartbeat_timeout = seconds(
            file,
            "link.heartbeat_timeout_s",
            self.link.heartbeat_timeout_s,
            3.0,
            1.5,
            30.0,
        )?;
        let connect_timeout = seconds(
            file,
            "link.connect_timeout_s",
            self.link.connect_timeout_s,
            10.0,
            0.1,
            600.0,
        )?;

        let rc = {
            let mut channels = [0u8; 4];
            for (i, (key, value, default)) in [
                ("rc.roll_channel", self.rc.roll_channel, 1),
                ("rc.pitch_channel", self.rc.pitch_channel, 2),
                ("rc.throttle_channel", self.rc.throttle_channel, 3),
                ("rc.yaw_channel", self.rc.yaw_channel, 4),
            ]
            .into_iter()
            .enumerate()
            {
                let c = value.unwrap_or(default);
                if !(1..=18).contains(&c) {
                    return Err(out_of_range(
                        file,
                        key,
                        format!("must be an RC channel in [1, 18], got {c}"),
                    ));
                }
                if let Some(j) = channels[..i].iter().position(|&o| o == c) {
                    let other = ["rc.roll_channel", "rc.pitch_channel", "rc.throttle_channel"][j];
                    return Err(out_of_range(
                        file,
                        key,
                        format!("channel {c} is already `{other}`"),
                    ));
                }
                channels[i] = c;
            }
            let trim_us = self.rc.trim_us.unwrap_or(1500);
            if !(1000..=2000).contains(&trim_us) {
                return Err(out_of_range(
                    file,
                    "rc.trim_us",
                    format!("must be in [1000, 2000], got {trim_us}"),
                ));
            }
            let half_range_us = self.rc.half_range_us.unwrap_or(500);
            if !(100..=1000).contains(&half_range_us) {
                return Err(out_of_range(
                    file,
                    "rc.half_range_us",
                    format!("must be in [100, 1000], got {half_range_us}"),
                ));
            }
            let override_deflection = self.rc.override_deflection.unwrap_or(0.3);
            if !(override_deflection.is_finite()
                && override_deflection > 0.0
                && override_deflection < 1.0)
            {
                return Err(out_of_range(
                    file,
                    "rc.override_deflection",
                    format!("must be in (0, 1), got {override_deflection}"),
                ));
            }
            RcMap {
                roll: channels[0],
                pitch: channels[1],
                throttle: channels[2],
                yaw: channels[3],
                trim_us,
                half_range_us,
                override_deflection,
            }
        };

        let autopilot = self.autopilot.kind;
        let release_mode = self.autopilot.release_mode.unwrap_or(ReleaseMode::Loiter);
        if autopilot == Some(Autopilot::Px4) && release_mode == ReleaseMode::Brake {
            return Err(out_of_range(
                file,
                "autopilot.release_mode",
                "PX4 has no BRAKE mode: use \"loiter\" or \"position\"",
            ));
        }

        let mount_rate_lead = seconds(
            file,
            "gimbal.mount_rate_lead_s",
            self.gimbal.mount_rate_lead_s,
            0.1,
            0.01,
            1.0,
        )?;
        let zoom = self.camera.zoom.unwrap_or(ZoomKind::Continuous);
        let min_zoom = match zoom {
            ZoomKind::None => 1.0,
            ZoomKind::Continuous => self.camera.min_zoom.unwrap_or(1.0),
        };
        if !(min_zoom.is_finite() && min_zoom >= 1.0) {
            return Err(out_of_range(
                file,
                "camera.min_zoom",
                format!("must be >= 1, got {min_zoom}"),
            ));
        }
        let max_zoom = match (zoom, self.camera.max_zoom) {
            (ZoomKind::None, Some(z)) if z != 1.0 => {
                return Err(out_of_range(
                    file,
                    "camera.max_zoom",
                    format!("a camera with `zoom = \"none\"` has a zoom factor of 1, got {z}"),
                ));
            }
            (ZoomKind::None, _) => 1.0,
            (ZoomKind::Continuous, None) => {
                return Err(ConfigError::new(
                    ErrorKind::MissingKey,
                    file,
                    "camera.max_zoom",
                    "a zoom camera needs its zoom factor at 100 % (CAMERA_SETTINGS's zoomLevel), e.g. 30",
                ));
            }
            (ZoomKind::Continuous, Some(z)) => {
                if !(z.is_finite() && z > min_zoom && z <= 200.0) {
                    return Err(out_of_range(
                        file,
                        "camera.max_zoom",
                        format!("must be in (camera.min_zoom = {min_zoom}, 200], got {z}"),
                    ));
                }
                z
            }
        };

        Ok(MavlinkConfig {
            endpoint,
            system_id: nonzero(file, "link.system_id", self.link.system_id, 1)?,
            component_id: nonzero(file, "link.component_id", self.link.component_id, 191)?,
            target_system: nonzero(file, "link.target_system", self.link.target_system, 1)?,
            target_component: nonzero(
                file,
                "link.target_component",
                self.link.target_component,
                1,
            )?,
            heartbeat_timeout,
            connect_timeout,
            command_ack_wait: Duration::from_millis(ack_ms),
            autopilot,
            release_mode,
            rc,
            gimbal_protocol: self.gimbal.protocol.unwrap_or(GimbalProtocol::Auto),
            gimbal_component: nonzero(file, "gimbal.component", self.gimbal.component, 1)?,
            gimbal_device_id: self.gimbal.device_id.unwrap_or(0),
            mount_rate_lead,
            camera_component: nonzero(file, "camera.component", self.camera.component, 100)?,
            sensor: self.camera.sensor.unwrap_or(Sensor::Zoom),
            zoom,
            min_zoom,
            max_zoom,
            precland: self.precland.mode.unwrap_or(Precland::Alight),
            video: self
                .video
                .map(|v| v.validate(file, self.camera.sensor.unwrap_or(Sensor::Zoom)))
                .transpose()?,
        })
    }
}

/// A stream's id in the camera protocol (VIDEO_STREAM_INFORMATION's `stream_id`).
fn stream_id(file: &Path, key: &str, id: u8) -> Result<u8, ConfigError> {
    if id == 0 {
        return Err(out_of_range(
            file,
            key,
            "must be in [1, 255], got 0 (0 asks for all of the camera's streams)",
        ));
    }
    Ok(id)
}

impl RawVideo {
    /// The streams, `camera.sensor`'s (`video.url`) first, each sensor at most once and each
    /// stream id once.
    fn validate(self, file: &Path, streamed: Sensor) -> Result<VideoConfig, ConfigError> {
        let url = |key: &str, url: String| {
            if url.trim().is_empty() || url.contains(char::is_whitespace) {
                Err(out_of_range(file, key, format!("must be a URL such as rtsp://192.168.144.25:8554/main.264 or udp://0.0.0.0:5600, got {url:?}")))
            } else {
                Ok(url)
            }
        };
        let mut streams = vec![StreamConfig {
            sensor: streamed,
            stream_id: stream_id(file, "video.stream_id", self.stream_id.unwrap_or(1))?,
            url: url("video.url", self.url)?,
        }];
        for (sensor, raw) in [
            (Sensor::Wide, self.wide),
            (Sensor::Zoom, self.zoom),
            (Sensor::Ir, self.ir),
        ] {
            let Some(raw) = raw else { continue };
            let table = format!("video.{}", sensor.as_str());
            if sensor == streamed {
                return Err(out_of_range(
                    file,
                    &table,
                    format!(
                        "`camera.sensor` is \"{}\": its stream is `video.url`",
                        sensor.as_str()
                    ),
                ));
            }
            let id_key = format!("{table}.stream_id");
            let stream_id = stream_id(file, &id_key, raw.stream_id)?;
            if let Some(other) = streams.iter().find(|s| s.stream_id == stream_id) {
                return Err(out_of_range(
                    file,
                    &id_key,
                    format!(
                        "stream {stream_id} is already the {} sensor's",
                        other.sensor.as_str()
                    ),
                ));
            }
            streams.push(StreamConfig {
                sensor,
                stream_id,
                url: url(&format!("{table}.url"), raw.url)?,
            });
        }
        Ok(VideoConfig {
            streams,
            silence: seconds(file, "video.silence_s", self.silence_s, 3.0, 0.5, 60.0)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<MavlinkConfig, ConfigError> {
        let path = Path::new("mavlink.toml");
        let raw: RawMavlinkConfig = alight_config::parse_toml(text, path)?;
        raw.validate(path)
    }

    #[test]
    fn the_example_file_is_valid() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/mavlink.example.toml");
        let c = load(&path).unwrap();
        assert_eq!(c.component_id, 191);
        assert_eq!(c.autopilot, Some(Autopilot::ArduPilot));
        assert_eq!(c.gimbal_protocol, GimbalProtocol::Auto);
    }

    #[test]
    fn defaults_fill_a_minimal_file() {
        let c = parse("[link]\nconnection = \"udpin:0.0.0.0:14550\"\n[camera]\nzoom = \"none\"\n")
            .unwrap();
        assert_eq!(
            (
                c.system_id,
                c.component_id,
                c.target_system,
                c.target_component
            ),
            (1, 191, 1, 1)
        );
        assert_eq!(c.heartbeat_timeout, Duration::from_secs(3));
        assert_eq!(c.max_zoom, 1.0);
        assert_eq!(
            (c.rc.roll, c.rc.pitch, c.rc.throttle, c.rc.yaw),
            (1, 2, 3, 4)
        );
    }

    /// A camera that streams each sensor separately: `video.url` is `camera.sensor`'s, first.
    #[test]
    fn a_stream_per_sensor() {
        let c = parse(
            "[link]\nconnection = \"udpin:0.0.0.0:14550\"\n[camera]\nsensor = \"ir\"\nzoom = \"none\"\n\
             [video]\nurl = \"udp://0.0.0.0:5600\"\nstream_id = 3\n\
             [video.wide]\nurl = \"rtsp://192.168.144.25:8554/wide\"\nstream_id = 1\n",
        )
        .unwrap();
        let video = c.video.unwrap();
        let streams: Vec<(Sensor, u8, &str)> = video
            .streams
            .iter()
            .map(|s| (s.sensor, s.stream_id, s.url.as_str()))
            .collect();
        assert_eq!(
            streams,
            [
                (Sensor::Ir, 3, "udp://0.0.0.0:5600"),
                (Sensor::Wide, 1, "rtsp://192.168.144.25:8554/wide")
            ]
        );
        assert_eq!(video.stream(Sensor::Wide).map(|s| s.stream_id), Some(1));
        assert!(video.stream(Sensor::Zoom).is_none());
    }

    #[test]
    fn errors_name_the_key_and_the_reason() {
        let cases = [
            ("[link]\nconnection = \"carrier-pigeon:1\"\n[camera]\nzoom = \"none\"", "link.connection", "udpin"),
            ("[link]\nconnection = \"udpin:0.0.0.0:14550\"\nsystem_id = 0\n[camera]\nzoom = \"none\"", "link.system_id", "broadcast"),
            ("[link]\nconnection = \"tcp:127.0.0.1:5760\"\n[rc]\nyaw_channel = 1\n[camera]\nzoom = \"none\"", "rc.yaw_channel", "already `rc.roll_channel`"),
            ("[link]\nconnection = \"tcp:127.0.0.1:5760\"\n[rc]\noverride_deflection = 1.5\n[camera]\nzoom = \"none\"", "rc.override_deflection", "(0, 1)"),
            ("[link]\nconnection = \"tcp:127.0.0.1:5760\"", "camera.max_zoom", "zoom factor at 100 %"),
            ("[link]\nconnection = \"tcp:127.0.0.1:5760\"\n[autopilot]\nkind = \"px4\"\nrelease_mode = \"brake\"\n[camera]\nzoom = \"none\"", "autopilot.release_mode", "no BRAKE"),
            ("[link]\nconnection = \"tcp:127.0.0.1:5760\"\nheartbeat_timeout_s = 0.5\n[camera]\nzoom = \"none\"", "link.heartbeat_timeout_s", "[1.5, 30]"),
        ];
        let video = "[link]\nconnection = \"tcp:127.0.0.1:5760\"\n[camera]\nzoom = \"none\"\n[video]\nurl = \"udp://0.0.0.0:5600\"\n";
        let cases = cases
            .into_iter()
            .map(|(t, k, r)| (t.to_string(), k, r))
            .chain([
                (
                    format!("{video}[video.zoom]\nurl = \"udp://0.0.0.0:5601\"\nstream_id = 2"),
                    "video.zoom",
                    "its stream is `video.url`",
                ),
                (
                    format!("{video}[video.wide]\nurl = \"udp://0.0.0.0:5601\"\nstream_id = 1"),
                    "video.wide.stream_id",
                    "already the zoom sensor's",
                ),
                (
                    format!("{video}[video.ir]\nurl = \"udp://0.0.0.0:5601\"\nstream_id = 0"),
                    "video.ir.stream_id",
                    "all of the camera's streams",
                ),
                (
                    format!("{video}[video.ir]\nurl = \" \"\nstream_id = 3"),
                    "video.ir.url",
                    "must be a URL",
                ),
            ]);
        for (text, key, reason) in cases {
            let text = text.as_str();
            let e = parse(text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e}");
            assert!(e.reason.contains(reason), "{text}: {e}");
        }
        let e = parse("[link]\nconnection = \"udpin:0.0.0.0:14550\"\nbaud = 3\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey, "{e}");
    }
}
