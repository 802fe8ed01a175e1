//! `psdk.toml`: how alight reaches the aircraft through the Payload SDK, read in two stages
//! (raw serde structs, then one validated [`PsdkConfig`]).
//!
//! Developer credentials (from developer.dji.com, "Apps") come from the file's `[app]` table
//! or, taking precedence, from the environment: `ALIGHT_PSDK_APP_NAME`, `ALIGHT_PSDK_APP_ID`,
//! `ALIGHT_PSDK_APP_KEY`, `ALIGHT_PSDK_APP_LICENSE`, `ALIGHT_PSDK_DEVELOPER_ACCOUNT`. They are
//! never committed: the repository holds only `config/psdk.example.toml`.

use alight_config::{Checker, ConfigError, ErrorKind};
use alight_core::Sensor;
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

/// The environment variables that override `[app]`, by key.
pub const CREDENTIAL_ENV: [(&str, &str); 5] = [
    ("name", "ALIGHT_PSDK_APP_NAME"),
    ("id", "ALIGHT_PSDK_APP_ID"),
    ("key", "ALIGHT_PSDK_APP_KEY"),
    ("license", "ALIGHT_PSDK_APP_LICENSE"),
    ("developer_account", "ALIGHT_PSDK_DEVELOPER_ACCOUNT"),
];

/// Baud rates the PSDK's UART link supports.
pub const BAUD_RATES: [u32; 4] = [115_200, 230_400, 460_800, 921_600];

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawApp {
    pub name: Option<String>,
    pub id: Option<String>,
    pub key: Option<String>,
    pub license: Option<String>,
    pub developer_account: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUart {
    pub device: String,
    pub baud_rate: u32,
    pub usb_vid: Option<u16>,
    pub usb_pid: Option<u16>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawNetwork {
    pub interface: String,
    #[serde(default)]
    pub configure_address: bool,
    pub usb_vid: u16,
    pub usb_pid: u16,
}

/// Continuous optical zoom speed (DJI's seven steps).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoomSpeed {
    Slowest,
    Slow,
    ModeratelySlow,
    Normal,
    ModeratelyFast,
    Fast,
    Fastest,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    pub mount_position: Option<u32>,
    pub initial_sensor: Option<Sensor>,
    pub zoom_speed: Option<ZoomSpeed>,
    pub speed_command_s: Option<f64>,
    pub relative_angle_s: Option<f64>,
    pub initial_zoom: Option<f64>,
}

/// How the payload reaches the aircraft besides the UART (DJI's `CONFIG_HARDWARE_CONNECTION` in
/// the samples' `dji_sdk_config.h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Connection {
    /// `DJI_USE_ONLY_UART`: control and telemetry, no live view.
    UartOnly,
    /// `DJI_USE_UART_AND_NETWORK_DEVICE`: a USB ethernet gadget (`[network]`).
    UartAndNetwork,
    /// `DJI_USE_UART_AND_USB_BULK_DEVICE`: FunctionFS bulk endpoints (`[usb_bulk]`), the link
    /// the flight-tested app used.
    UartAndUsbBulk,
}

impl Connection {
    pub fn as_str(self) -> &'static str {
        match self {
            Connection::UartOnly => "uart_only",
            Connection::UartAndNetwork => "uart_and_network",
            Connection::UartAndUsbBulk => "uart_and_usb_bulk",
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLink {
    pub connection: Option<Connection>,
    pub telemetry_timeout_ms: Option<u64>,
    pub landing_confirm_min_m: Option<f64>,
    pub landing_confirm_max_m: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUsbBulkChannel {
    pub interface: u16,
    pub endpoint_in: u16,
    pub endpoint_out: u16,
    pub in_file: String,
    pub out_file: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUsbBulk {
    pub usb_vid: Option<u16>,
    pub usb_pid: Option<u16>,
    pub channel: Option<Vec<RawUsbBulkChannel>>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRemoteId {
    pub latitude_deg: Option<f64>,
    pub longitude_deg: Option<f64>,
    pub altitude_m: Option<u16>,
}

/// `psdk.toml` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPsdkConfig {
    #[serde(default)]
    pub app: RawApp,
    pub uart: RawUart,
    pub network: Option<RawNetwork>,
    pub usb_bulk: Option<RawUsbBulk>,
    pub camera: Option<RawCamera>,
    pub link: Option<RawLink>,
    #[serde(default)]
    pub remote_id: RawRemoteId,
}

/// The developer app's credentials, each checked to fit its `T_DjiUserInfo` field.
#[derive(Clone, PartialEq)]
pub struct AppCredentials {
    pub name: String,
    pub id: String,
    pub key: String,
    pub license: String,
    pub developer_account: String,
}

impl std::fmt::Debug for AppCredentials {
    /// Never prints the key or the licence.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AppCredentials")
            .field("name", &self.name)
            .field("id", &self.id)
            .field("key", &"<redacted>")
            .field("license", &"<redacted>")
            .field("developer_account", &self.developer_account)
            .finish()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct UartConfig {
    /// Serial device to the aircraft (`/dev/serial0` on the Raspberry Pi's GPIO header).
    pub device: String,
    /// Baud rate, one of [`BAUD_RATES`]; the E-port default is 460800.
    pub baud_rate: u32,
    /// USB vendor and product id when the UART is a USB-serial adapter (reported to the SDK).
    pub usb_vid_pid: Option<(u16, u16)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NetworkConfig {
    /// The E-port's USB ethernet interface (`usb0`).
    pub interface: String,
    /// Whether alight sets the SDK's address on the interface itself (needs CAP_NET_ADMIN).
    pub configure_address: bool,
    /// USB vendor and product id of the network adapter as the aircraft sees it.
    pub usb_vid: u16,
    pub usb_pid: u16,
}

/// USB ids DJI's Raspberry Pi sample gives its bulk gadget (`hal_usb_bulk.h`); the aircraft
/// expects 2CA3:F001 for a USB bulk device.
pub const USB_BULK_DEFAULT_VID: u16 = 0x2CA3;
pub const USB_BULK_DEFAULT_PID: u16 = 0xF001;

/// One bulk channel: an interface with an IN and an OUT endpoint, reached through two files of
/// a FunctionFS mount (`deploy/usb-bulk-gadget.sh`).
#[derive(Debug, Clone, PartialEq)]
pub struct UsbBulkChannel {
    /// `bInterfaceNumber` of the channel's interface in the gadget's configuration.
    pub interface: u16,
    /// Endpoint addresses as the host sees them: IN (device to aircraft, 0x81..=0x8F) and OUT
    /// (aircraft to device, 0x01..=0x0F).
    pub endpoint_in: u16,
    pub endpoint_out: u16,
    /// The FunctionFS file of the IN endpoint (alight writes it), e.g. `/dev/usb-ffs/bulk1/ep1`.
    pub in_file: String,
    /// The FunctionFS file of the OUT endpoint (alight reads it), e.g. `/dev/usb-ffs/bulk1/ep2`.
    pub out_file: String,
}

/// The USB bulk device (`connection = "uart_and_usb_bulk"`).
#[derive(Debug, Clone, PartialEq)]
pub struct UsbBulkConfig {
    /// USB ids of the gadget (its `idVendor` / `idProduct`), reported to the SDK.
    pub usb_vid: u16,
    pub usb_pid: u16,
    /// 1 to 3 channels, in the SDK's order: channel 0 carries the camera video stream,
    /// channel 1 perception images and media files (DJI's `hal_usb_bulk.c`).
    pub channels: Vec<UsbBulkChannel>,
}

impl UsbBulkConfig {
    /// The two FunctionFS bulk functions of DJI's Raspberry Pi sample (`hal_usb_bulk.h`):
    /// interfaces 0 and 1, endpoints 0x81/0x01 and 0x82/0x02, under `/dev/usb-ffs/bulk{1,2}`.
    pub fn dji_sample() -> UsbBulkConfig {
        let channel = |n: u16| UsbBulkChannel {
            interface: n - 1,
            endpoint_in: 0x80 | n,
            endpoint_out: n,
            in_file: format!("/dev/usb-ffs/bulk{n}/ep1"),
            out_file: format!("/dev/usb-ffs/bulk{n}/ep2"),
        };
        UsbBulkConfig {
            usb_vid: USB_BULK_DEFAULT_VID,
            usb_pid: USB_BULK_DEFAULT_PID,
            channels: vec![channel(1), channel(2)],
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct CameraConfig {
    /// Gimbal port of the camera (1..=3; the M350's single gimbal is port 1).
    pub mount_position: u32,
    /// Stream at start-up.
    pub initial_sensor: Sensor,
    pub zoom_speed: ZoomSpeed,
    /// How long one gimbal speed command lasts, s. DJI's library blocks in a speed rotation
    /// for this long; the payload worker renews it while it is the current command, so a
    /// stopped worker stops the gimbal after this long; a longer one also delays every other
    /// gimbal command by up to that much. (0.02, 0.2], default 0.05 (the flight-tested app's
    /// value).
    pub speed_command_s: f64,
    /// Execution time given to a relative-angle gimbal move, s. (0.05, 5], default 0.5.
    pub relative_angle_s: f64,
    /// Optical zoom factor set at start-up, as the flight-tested app did. [2, 23] (the H20T's
    /// optical range), default 2.
    pub initial_zoom: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// Which USB link goes with the UART. Default: `uart_and_network` when `[network]` is
    /// present, else `uart_only`.
    pub connection: Connection,
    /// No attitude sample for this long means the link is lost. [100, 5000] ms, default 500.
    pub telemetry_timeout: Duration,
    /// After a landing request, the window of fused height (m) in which the flight
    /// controller is taken to wait for landing confirmation (its landing protection pauses at
    /// about 0.7 m). (0.2, 2] each, min < max; default 0.65 to 0.75 (DJI's sample).
    pub landing_confirm_min_m: f64,
    pub landing_confirm_max_m: f64,
}

/// Remote ID position given to `DjiFlightController_Init`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RemoteId {
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub altitude_m: u16,
}

/// The validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct PsdkConfig {
    pub app: AppCredentials,
    pub uart: UartConfig,
    /// Present exactly when `link.connection` is `uart_and_network`.
    pub network: Option<NetworkConfig>,
    /// Present exactly when `link.connection` is `uart_and_usb_bulk`.
    pub usb_bulk: Option<UsbBulkConfig>,
    pub camera: CameraConfig,
    pub link: LinkConfig,
    pub remote_id: RemoteId,
}

/// Reads and validates `path`, with credentials from the process environment.
pub fn load(path: &Path) -> Result<PsdkConfig, ConfigError> {
    let raw: RawPsdkConfig = alight_config::load_toml(path)?;
    if raw.app.key.is_some() || raw.app.license.is_some() {
        check_private(path)?;
    }
    raw.validate(path, |var| {
        std::env::var(var).ok().filter(|v| !v.is_empty())
    })
}

/// A file that holds the developer app's key or licence is open to its owner only, as ssh
/// asks of a private key: anyone else on the computer could take them.
fn check_private(path: &Path) -> Result<(), ConfigError> {
    let mode = alight_config::secret::open_to_others(path)
        .map_err(|e| ConfigError::new(ErrorKind::Unreadable, path, "", e.to_string()))?;
    let Some(mode) = mode else {
        return Ok(());
    };
    Err(ConfigError::new(
        ErrorKind::OutOfRange,
        path,
        "app",
        format!(
            "holds the developer app's key or licence, but other users may open the file \
             (mode {mode:03o}): `chmod 600` it, or move them to the environment \
             (/etc/alight/psdk.env, see deploy/alight.service)"
        ),
    ))
}

fn out_of_range(file: &Path, key: &str, reason: String) -> ConfigError {
    ConfigError::new(ErrorKind::OutOfRange, file, key, reason)
}

impl RawPsdkConfig {
    /// Validates; `env` looks up an environment variable (credentials override the file).
    pub fn validate(
        self,
        file: &Path,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<PsdkConfig, ConfigError> {
        let c = Checker::new(file);
        let app = self.app.validate(file, env)?;
        let uart = self.uart.validate(&c)?;
        let network = self.network.map(|n| n.validate(&c)).transpose()?;
        let camera = validate_camera(&c, self.camera)?;
        let (link, usb_bulk) = validate_link(&c, self.link, network.is_some(), self.usb_bulk)?;
        let remote_id = self.remote_id.validate(&c)?;
        Ok(PsdkConfig {
            app,
            uart,
            network,
            usb_bulk,
            camera,
            link,
            remote_id,
        })
    }
}

impl RawApp {
    /// The developer app's credentials, each from its environment variable or else the file.
    fn validate(
        self,
        file: &Path,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<AppCredentials, ConfigError> {
        let from_file = |key: &str| match key {
            "name" => self.name.clone(),
            "id" => self.id.clone(),
            "key" => self.key.clone(),
            "license" => self.license.clone(),
            _ => self.developer_account.clone(),
        };
        // Field capacities of T_DjiUserInfo, including the terminating NUL.
        let capacity = |key: &str| match key {
            "name" => 32,
            "id" => 16,
            "key" => 32,
            "license" => 512,
            _ => 64,
        };
        let mut values = Vec::with_capacity(CREDENTIAL_ENV.len());
        for (key, var) in CREDENTIAL_ENV {
            let value = env(var).or_else(|| from_file(key)).ok_or_else(|| {
                ConfigError::new(
                    ErrorKind::MissingKey,
                    file,
                    format!("app.{key}"),
                    format!("the developer app's {key} is not set: put it in the file or in {var}"),
                )
            })?;
            let value = value.trim().to_string();
            if value.is_empty() || value.len() >= capacity(key) || value.contains('\0') {
                return Err(out_of_range(
                    file,
                    &format!("app.{key}"),
                    format!(
                        "must be 1..{} bytes, got {}",
                        capacity(key) - 1,
                        value.len()
                    ),
                ));
            }
            values.push(value);
        }
        let [name, id, key, license, developer_account]: [String; 5] = values
            .try_into()
            .map_err(|_| out_of_range(file, "app", "internal: credential count".to_string()))?;
        Ok(AppCredentials {
            name,
            id,
            key,
            license,
            developer_account,
        })
    }
}

impl RawUart {
    fn validate(self, c: &Checker) -> Result<UartConfig, ConfigError> {
        if self.device.trim().is_empty() {
            return Err(c.out_of_range("uart.device", "must name a serial device"));
        }
        if !BAUD_RATES.contains(&self.baud_rate) {
            return Err(c.out_of_range(
                "uart.baud_rate",
                format!("must be one of {BAUD_RATES:?}, got {}", self.baud_rate),
            ));
        }
        let usb_vid_pid = match (self.usb_vid, self.usb_pid) {
            (Some(v), Some(p)) => Some((v, p)),
            (None, None) => None,
            _ => return Err(c.out_of_range("uart.usb_pid", "usb_vid and usb_pid go together")),
        };
        Ok(UartConfig {
            device: self.device,
            baud_rate: self.baud_rate,
            usb_vid_pid,
        })
    }
}

impl RawNetwork {
    fn validate(self, c: &Checker) -> Result<NetworkConfig, ConfigError> {
        let ok = !self.interface.is_empty()
            && self.interface.len() < 16
            && self
                .interface
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b));
        if !ok {
            return Err(c.out_of_range(
                "network.interface",
                format!("must be a Linux interface name, got {:?}", self.interface),
            ));
        }
        Ok(NetworkConfig {
            interface: self.interface,
            configure_address: self.configure_address,
            usb_vid: self.usb_vid,
            usb_pid: self.usb_pid,
        })
    }
}

/// The `[camera]` table (every key has a default).
fn validate_camera(c: &Checker, camera: Option<RawCamera>) -> Result<CameraConfig, ConfigError> {
    let cam = camera.unwrap_or(RawCamera {
        mount_position: None,
        initial_sensor: None,
        zoom_speed: None,
        speed_command_s: None,
        relative_angle_s: None,
        initial_zoom: None,
    });
    let mount_position = cam.mount_position.unwrap_or(1);
    if !(1..=3).contains(&mount_position) {
        return Err(c.out_of_range(
            "camera.mount_position",
            format!("must be 1, 2 or 3, got {mount_position}"),
        ));
    }
    Ok(CameraConfig {
        mount_position,
        initial_sensor: cam.initial_sensor.unwrap_or(Sensor::Zoom),
        zoom_speed: cam.zoom_speed.unwrap_or(ZoomSpeed::Normal),
        speed_command_s: c.above(
            "camera.speed_command_s",
            cam.speed_command_s.unwrap_or(0.05),
            0.02,
            0.2,
            "s",
        )?,
        relative_angle_s: c.above(
            "camera.relative_angle_s",
            cam.relative_angle_s.unwrap_or(0.5),
            0.05,
            5.0,
            "s",
        )?,
        initial_zoom: c.range(
            "camera.initial_zoom",
            cam.initial_zoom.unwrap_or(2.0),
            2.0,
            23.0,
            "",
        )?,
    })
}

/// The `[link]` table and the USB bulk channels it needs; `network`: a `[network]` table is
/// configured.
fn validate_link(
    c: &Checker,
    link: Option<RawLink>,
    network: bool,
    usb_bulk: Option<RawUsbBulk>,
) -> Result<(LinkConfig, Option<UsbBulkConfig>), ConfigError> {
    let link = link.unwrap_or(RawLink {
        connection: None,
        telemetry_timeout_ms: None,
        landing_confirm_min_m: None,
        landing_confirm_max_m: None,
    });
    let connection = link.connection.unwrap_or(if network {
        Connection::UartAndNetwork
    } else {
        Connection::UartOnly
    });
    let usb_bulk = validate_usb_bulk(c, connection, network, usb_bulk)?;
    let timeout_ms = link.telemetry_timeout_ms.unwrap_or(500);
    if !(100..=5000).contains(&timeout_ms) {
        return Err(c.out_of_range(
            "link.telemetry_timeout_ms",
            format!("must be in [100, 5000], got {timeout_ms}"),
        ));
    }
    let link = LinkConfig {
        connection,
        telemetry_timeout: Duration::from_millis(timeout_ms),
        landing_confirm_min_m: c.above(
            "link.landing_confirm_min_m",
            link.landing_confirm_min_m.unwrap_or(0.65),
            0.2,
            2.0,
            "m",
        )?,
        landing_confirm_max_m: c.above(
            "link.landing_confirm_max_m",
            link.landing_confirm_max_m.unwrap_or(0.75),
            0.2,
            2.0,
            "m",
        )?,
    };
    if link.landing_confirm_min_m >= link.landing_confirm_max_m {
        return Err(c.out_of_range(
            "link.landing_confirm_max_m",
            format!(
                "must be above link.landing_confirm_min_m ({}), got {}",
                link.landing_confirm_min_m, link.landing_confirm_max_m
            ),
        ));
    }
    Ok((link, usb_bulk))
}

impl RawRemoteId {
    fn validate(self, c: &Checker) -> Result<RemoteId, ConfigError> {
        Ok(RemoteId {
            latitude_deg: c.range(
                "remote_id.latitude_deg",
                self.latitude_deg.unwrap_or(0.0),
                -90.0,
                90.0,
                "deg",
            )?,
            longitude_deg: c.range(
                "remote_id.longitude_deg",
                self.longitude_deg.unwrap_or(0.0),
                -180.0,
                180.0,
                "deg",
            )?,
            altitude_m: self.altitude_m.unwrap_or(0),
        })
    }
}

/// Checks that the tables match `link.connection` and validates `[usb_bulk]` (DJI's Raspberry
/// Pi sample when the connection needs it and the table is absent).
fn validate_usb_bulk(
    c: &Checker,
    connection: Connection,
    has_network: bool,
    usb_bulk: Option<RawUsbBulk>,
) -> Result<Option<UsbBulkConfig>, ConfigError> {
    check_tables(c, connection, has_network, usb_bulk.is_some())?;
    let Some(raw) = usb_bulk else {
        return Ok((connection == Connection::UartAndUsbBulk).then(UsbBulkConfig::dji_sample));
    };
    let (usb_vid, usb_pid) = match (raw.usb_vid, raw.usb_pid) {
        (Some(v), Some(p)) => (v, p),
        (None, None) => (USB_BULK_DEFAULT_VID, USB_BULK_DEFAULT_PID),
        _ => {
            return Err(c.out_of_range("usb_bulk.usb_pid", "usb_vid and usb_pid go together"));
        }
    };
    let channels = match raw.channel {
        None => UsbBulkConfig::dji_sample().channels,
        Some(raw_channels) => {
            if raw_channels.is_empty() || raw_channels.len() > USB_BULK_MAX_CHANNELS {
                return Err(c.out_of_range(
                    "usb_bulk.channel",
                    format!(
                        "must list 1 to {USB_BULK_MAX_CHANNELS} channels, got {}",
                        raw_channels.len()
                    ),
                ));
            }
            let mut channels: Vec<UsbBulkChannel> = Vec::with_capacity(raw_channels.len());
            for (i, raw_channel) in raw_channels.into_iter().enumerate() {
                let channel = validate_channel(c, i, raw_channel, &channels)?;
                channels.push(channel);
            }
            channels
        }
    };
    Ok(Some(UsbBulkConfig {
        usb_vid,
        usb_pid,
        channels,
    }))
}

/// `[network]` and `[usb_bulk]` are present exactly when `connection` uses them (`[usb_bulk]`
/// may be left out: it defaults to DJI's sample).
fn check_tables(
    c: &Checker,
    connection: Connection,
    has_network: bool,
    has_usb_bulk: bool,
) -> Result<(), ConfigError> {
    let wrong_table = |table: &str| {
        c.out_of_range(
            table,
            format!(
                "[{table}] is not used with link.connection = \"{}\": remove it or change \
                 the connection",
                connection.as_str()
            ),
        )
    };
    match connection {
        Connection::UartOnly | Connection::UartAndUsbBulk if has_network => {
            Err(wrong_table("network"))
        }
        Connection::UartAndNetwork if !has_network => Err(ConfigError::new(
            ErrorKind::MissingKey,
            c.file(),
            "network",
            "link.connection = \"uart_and_network\" needs a [network] table",
        )),
        _ if has_usb_bulk && connection != Connection::UartAndUsbBulk => {
            Err(wrong_table("usb_bulk"))
        }
        _ => Ok(()),
    }
}

/// `usb_bulk.channel[i]`: a valid interface, endpoint pair and pair of endpoint files, none
/// of them used by an `earlier` channel.
fn validate_channel(
    c: &Checker,
    i: usize,
    raw: RawUsbBulkChannel,
    earlier: &[UsbBulkChannel],
) -> Result<UsbBulkChannel, ConfigError> {
    let key = |k: &str| format!("usb_bulk.channel[{i}].{k}");
    if raw.interface > 0xFF {
        return Err(c.out_of_range(
            key("interface"),
            format!(
                "must be a bInterfaceNumber in [0, 255], got {}",
                raw.interface
            ),
        ));
    }
    if !(0x81..=0x8F).contains(&raw.endpoint_in) {
        return Err(c.out_of_range(
            key("endpoint_in"),
            format!(
                "must be an IN endpoint address in [0x81, 0x8F], got 0x{:X}",
                raw.endpoint_in
            ),
        ));
    }
    if !(0x01..=0x0F).contains(&raw.endpoint_out) {
        return Err(c.out_of_range(
            key("endpoint_out"),
            format!(
                "must be an OUT endpoint address in [0x01, 0x0F], got 0x{:X}",
                raw.endpoint_out
            ),
        ));
    }
    for (k, path) in [("in_file", &raw.in_file), ("out_file", &raw.out_file)] {
        if !path.starts_with('/') || path.contains('\0') {
            return Err(c.out_of_range(key(k), format!("must be an absolute path, got {path:?}")));
        }
    }
    if raw.in_file == raw.out_file {
        return Err(c.out_of_range(
            key("out_file"),
            "the IN and OUT endpoints are different files",
        ));
    }
    let clash = earlier.iter().find_map(|o| {
        if o.interface == raw.interface {
            Some("interface")
        } else if o.endpoint_in == raw.endpoint_in {
            Some("endpoint_in")
        } else if o.endpoint_out == raw.endpoint_out {
            Some("endpoint_out")
        } else if [&o.in_file, &o.out_file].contains(&&raw.in_file) {
            Some("in_file")
        } else if [&o.in_file, &o.out_file].contains(&&raw.out_file) {
            Some("out_file")
        } else {
            None
        }
    });
    if let Some(k) = clash {
        return Err(c.out_of_range(key(k), "already used by an earlier channel"));
    }
    Ok(UsbBulkChannel {
        interface: raw.interface,
        endpoint_in: raw.endpoint_in,
        endpoint_out: raw.endpoint_out,
        in_file: raw.in_file,
        out_file: raw.out_file,
    })
}

/// `DJI_HAL_USB_BULK_NUM_MAX` of `dji_platform.h`.
pub const USB_BULK_MAX_CHANNELS: usize = 3;

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The shipped example file (also read by the recorded-call tests).
    pub(crate) const EXAMPLE: &str = include_str!("../../../config/psdk.example.toml");

    fn parse(text: &str) -> Result<RawPsdkConfig, ConfigError> {
        alight_config::parse_toml(text, Path::new("psdk.toml"))
    }

    /// Credentials for every variable the example names (also used by the recorded-call
    /// tests).
    pub(crate) fn creds(var: &str) -> Option<String> {
        Some(
            match var {
                "ALIGHT_PSDK_APP_NAME" => "alight",
                "ALIGHT_PSDK_APP_ID" => "123456",
                "ALIGHT_PSDK_APP_KEY" => "0123456789abcdef0123456789abcde",
                "ALIGHT_PSDK_APP_LICENSE" => "LICENSE-TEXT",
                _ => "pilot@example.com",
            }
            .to_string(),
        )
    }

    #[test]
    fn credentials_in_a_file_others_may_open_are_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("psdk.toml");
        let chmod = |mode: u32| {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).expect("chmod")
        };
        let with_key = EXAMPLE.replace("[app]", "[app]\nkey = \"0123456789abcdef0123456789abcde\"");
        std::fs::write(&path, &with_key).expect("write");
        for mode in [0o644, 0o640, 0o604, 0o660] {
            chmod(mode);
            let e = load(&path).expect_err("a key others may read");
            assert_eq!(
                (e.kind, e.file.as_path(), e.key.as_str()),
                (ErrorKind::OutOfRange, path.as_path(), "app"),
                "{e}"
            );
            assert!(
                e.reason.contains(&format!("mode {mode:03o}")) && e.reason.contains("chmod 600"),
                "{e}"
            );
        }
        // Private, it passes; without secrets in it the file may be world-readable (what
        // `load` then says depends on the environment's credentials, never on the mode).
        chmod(0o600);
        assert!(check_private(&path).is_ok());
        std::fs::write(&path, EXAMPLE).expect("write");
        chmod(0o644);
        if let Err(e) = load(&path) {
            assert_ne!(e.key, "app", "{e}");
        }
    }

    #[test]
    fn the_example_is_valid_with_credentials_from_the_environment() {
        let c = parse(EXAMPLE)
            .expect("example parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("example validates");
        assert_eq!(c.uart.device, "/dev/serial0");
        assert_eq!(c.uart.baud_rate, 460_800);
        let net = c.network.expect("example uses the E-port network");
        assert_eq!(net.interface, "usb0");
        assert!(!net.configure_address);
        assert_eq!(c.camera.mount_position, 1);
        assert_eq!(c.link.telemetry_timeout, Duration::from_millis(500));
        assert_eq!(c.app.name, "alight");
        assert!(
            !format!("{:?}", c.app).contains("0123456789abcdef"),
            "key never printed"
        );
    }

    #[test]
    fn missing_credentials_name_the_key_and_the_variable() {
        let e = parse(EXAMPLE)
            .expect("parses")
            .validate(Path::new("psdk.toml"), |_| None)
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::MissingKey);
        assert_eq!(e.key, "app.name");
        assert!(e.reason.contains("ALIGHT_PSDK_APP_NAME"), "{e}");
    }

    #[test]
    fn environment_overrides_the_file() {
        let text = format!("{EXAMPLE}\n");
        let text = text.replace("[app]", "[app]\nid = \"from-file\"");
        let c = parse(&text)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.app.id, "123456");
        let only_file = parse(&text)
            .expect("parses")
            .validate(Path::new("psdk.toml"), |v| {
                (v != "ALIGHT_PSDK_APP_ID").then(|| creds(v)).flatten()
            })
            .expect("valid");
        assert_eq!(only_file.app.id, "from-file");
    }

    #[test]
    fn bad_values_are_reported_with_their_key() {
        let cases = [
            ("baud_rate = 460800", "baud_rate = 9600", "uart.baud_rate"),
            (
                "interface = \"usb0\"",
                "interface = \"usb0; rm -rf /\"",
                "network.interface",
            ),
            (
                "mount_position = 1",
                "mount_position = 4",
                "camera.mount_position",
            ),
            (
                "telemetry_timeout_ms = 500",
                "telemetry_timeout_ms = 50",
                "link.telemetry_timeout_ms",
            ),
        ];
        for (from, to, key) in cases {
            assert!(EXAMPLE.contains(from), "example has {from}");
            let e = parse(&EXAMPLE.replace(from, to))
                .expect("parses")
                .validate(Path::new("psdk.toml"), creds)
                .unwrap_err();
            assert_eq!(e.key, key, "{e}");
            assert_eq!(e.kind, ErrorKind::OutOfRange);
        }
        let long_key = |v: &str| {
            (v == "ALIGHT_PSDK_APP_KEY")
                .then(|| "k".repeat(32))
                .or_else(|| creds(v))
        };
        let e = parse(EXAMPLE)
            .expect("parses")
            .validate(Path::new("psdk.toml"), long_key)
            .unwrap_err();
        assert_eq!(e.key, "app.key");
    }

    /// The example switched to the USB bulk link the way its comments say: `[network]` removed,
    /// the commented `[usb_bulk]` block uncommented, `connection = "uart_and_usb_bulk"`.
    /// Where the table `[name]` starts in `text` (a line of its own, not a mention in a comment).
    pub(crate) fn table(text: &str, name: &str) -> usize {
        text.find(&format!("\n[{name}]\n"))
            .map(|i| i + 1)
            .unwrap_or_else(|| panic!("no [{name}] table"))
    }

    pub(crate) fn usb_bulk_example() -> String {
        let begin = EXAMPLE
            .find("# --- uart_and_usb_bulk: begin ---")
            .expect("example has the usb_bulk block");
        let end = EXAMPLE
            .find("# --- uart_and_usb_bulk: end ---")
            .expect("block ends");
        let block: String = EXAMPLE[begin..end]
            .lines()
            .skip(1)
            .map(|l| l.strip_prefix("# ").unwrap_or(l))
            .map(|l| format!("{l}\n"))
            .collect();
        let network = table(EXAMPLE, "network");
        let camera = table(EXAMPLE, "camera");
        format!("{}{}\n{}", &EXAMPLE[..network], block, &EXAMPLE[camera..]).replace(
            "connection = \"uart_and_network\"",
            "connection = \"uart_and_usb_bulk\"",
        )
    }

    #[test]
    fn the_example_names_its_connection_and_defaults_to_it_without_the_key() {
        let c = parse(EXAMPLE)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.link.connection, Connection::UartAndNetwork);
        assert_eq!(c.usb_bulk, None);
        let implicit = EXAMPLE.replace("connection = \"uart_and_network\"", "");
        let c = parse(&implicit)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.link.connection, Connection::UartAndNetwork);
        let network = table(EXAMPLE, "network");
        let camera = table(EXAMPLE, "camera");
        let without_network = format!("{}{}", &EXAMPLE[..network], &EXAMPLE[camera..])
            .replace("connection = \"uart_and_network\"", "");
        let c = parse(&without_network)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.link.connection, Connection::UartOnly);
        assert_eq!((c.network, c.usb_bulk), (None, None));
    }

    #[test]
    fn the_usb_bulk_block_of_the_example_is_dji_s_raspberry_pi_sample() {
        let text = usb_bulk_example();
        let c = parse(&text)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.link.connection, Connection::UartAndUsbBulk);
        assert_eq!(c.network, None);
        let bulk = c.usb_bulk.expect("usb bulk configured");
        assert_eq!(bulk, UsbBulkConfig::dji_sample());
        assert_eq!((bulk.usb_vid, bulk.usb_pid), (0x2CA3, 0xF001));
        assert_eq!(bulk.channels.len(), 2);
        assert_eq!(
            (
                bulk.channels[1].interface,
                bulk.channels[1].endpoint_in,
                bulk.channels[1].endpoint_out,
                bulk.channels[1].in_file.as_str(),
                bulk.channels[1].out_file.as_str()
            ),
            (
                1,
                0x82,
                0x02,
                "/dev/usb-ffs/bulk2/ep1",
                "/dev/usb-ffs/bulk2/ep2"
            )
        );
        // Every key of [usb_bulk] has the sample's default: the bare table is the same.
        let start = table(&text, "usb_bulk");
        let camera = table(&text, "camera");
        let bare = format!("{}[usb_bulk]\n\n{}", &text[..start], &text[camera..]);
        let c = parse(&bare)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.usb_bulk, Some(UsbBulkConfig::dji_sample()));
        // And so is no table at all.
        let none = format!("{}{}", &text[..start], &text[camera..]);
        let c = parse(&none)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .expect("valid");
        assert_eq!(c.usb_bulk, Some(UsbBulkConfig::dji_sample()));
    }

    #[test]
    fn bad_usb_bulk_values_are_reported_with_their_key() {
        let text = usb_bulk_example();
        let cases = [
            (
                "endpoint_in = 0x81",
                "endpoint_in = 0x01",
                "usb_bulk.channel[0].endpoint_in",
            ),
            (
                "endpoint_out = 0x02",
                "endpoint_out = 0x82",
                "usb_bulk.channel[1].endpoint_out",
            ),
            (
                "interface = 1",
                "interface = 0",
                "usb_bulk.channel[1].interface",
            ),
            (
                "interface = 1",
                "interface = 256",
                "usb_bulk.channel[1].interface",
            ),
            (
                "endpoint_in = 0x82",
                "endpoint_in = 0x81",
                "usb_bulk.channel[1].endpoint_in",
            ),
            (
                "out_file = \"/dev/usb-ffs/bulk1/ep2\"",
                "out_file = \"/dev/usb-ffs/bulk1/ep1\"",
                "usb_bulk.channel[0].out_file",
            ),
            (
                "in_file = \"/dev/usb-ffs/bulk2/ep1\"",
                "in_file = \"/dev/usb-ffs/bulk1/ep2\"",
                "usb_bulk.channel[1].in_file",
            ),
            (
                "in_file = \"/dev/usb-ffs/bulk1/ep1\"",
                "in_file = \"bulk1/ep1\"",
                "usb_bulk.channel[0].in_file",
            ),
            ("usb_pid = 0xF001", "", "usb_bulk.usb_pid"),
        ];
        for (from, to, key) in cases {
            assert!(text.contains(from), "usb bulk example has {from}");
            let e = parse(&text.replacen(from, to, 1))
                .expect("parses")
                .validate(Path::new("psdk.toml"), creds)
                .unwrap_err();
            assert_eq!(
                (e.key.as_str(), e.kind),
                (key, ErrorKind::OutOfRange),
                "{e}"
            );
            assert_eq!(e.file, Path::new("psdk.toml"));
        }
        let extra = |n: u16| {
            format!(
                "[[usb_bulk.channel]]\ninterface = {n}\nendpoint_in = 0x8{n}\n\
                 endpoint_out = 0x0{n}\nin_file = \"/ep{n}in\"\nout_file = \"/ep{n}out\"\n"
            )
        };
        let four = text.replace("[camera]", &format!("{}{}[camera]", extra(3), extra(4)));
        let e = parse(&four)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .unwrap_err();
        assert_eq!(e.key, "usb_bulk.channel", "{e}");
        assert!(e.reason.contains("1 to 3"), "{e}");
    }

    #[test]
    fn the_tables_must_match_the_connection() {
        // USB bulk with a [network] table left in.
        let both = usb_bulk_example().replace(
            "[camera]",
            "[network]\ninterface = \"usb0\"\nusb_vid = 1\nusb_pid = 2\n\n[camera]",
        );
        let e = parse(&both)
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.kind),
            ("network", ErrorKind::OutOfRange),
            "{e}"
        );
        assert!(e.reason.contains("uart_and_usb_bulk"), "{e}");
        // The network link with a [usb_bulk] table.
        let e = parse(&EXAMPLE.replace("[camera]", "[usb_bulk]\n\n[camera]"))
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .unwrap_err();
        assert_eq!(e.key, "usb_bulk", "{e}");
        // The network link without [network].
        let text = usb_bulk_example().replace(
            "connection = \"uart_and_usb_bulk\"",
            "connection = \"uart_and_network\"",
        );
        let start = table(&text, "usb_bulk");
        let camera = table(&text, "camera");
        let e = parse(&format!("{}{}", &text[..start], &text[camera..]))
            .expect("parses")
            .validate(Path::new("psdk.toml"), creds)
            .unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.kind),
            ("network", ErrorKind::MissingKey),
            "{e}"
        );
        // An unknown connection and an unknown key are refused by the parser.
        let e = parse(&EXAMPLE.replace("\"uart_and_network\"", "\"usb_bulk\"")).unwrap_err();
        assert_eq!(e.key, "link.connection", "{e}");
        let e = parse(&usb_bulk_example().replace("interface = 0", "interface = 0\nendpoint = 1"))
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey, "{e}");
        assert!(e.key.starts_with("usb_bulk.channel"), "{e}");
    }

    #[test]
    fn unknown_keys_are_refused() {
        let e = parse(&EXAMPLE.replace("[uart]", "[uart]\nbaud = 1")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert_eq!(e.key, "uart.baud");
    }
}
