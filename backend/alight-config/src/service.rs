//! `config/alight.toml`: the service's own settings and the references to the other files.

use crate::check::Checker;
use crate::error::{ConfigError, ErrorKind};
use alight_core::DetectorSettings;
use serde::{Deserialize, Serialize};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A megabyte of `[recorder]`, in bytes.
const MB: u64 = 1_000_000;
/// The largest `[recorder]` figure, MB (a petabyte).
const MAX_MB: i64 = 1_000_000_000;

/// The environment variable whose value, when set, replaces `api.token`.
pub const TOKEN_ENV: &str = "ALIGHT_TOKEN";
/// The environment variable whose value, when set, replaces `api.viewer_token`.
pub const VIEWER_TOKEN_ENV: &str = "ALIGHT_VIEWER_TOKEN";

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawService {
    /// Directory that relative paths resolve against, itself relative to the directory holding
    /// this file; absent means that directory's parent.
    pub root: Option<PathBuf>,
    /// The selected pad: the file stem of a file in `pads_dir`.
    pub pad: String,
    pub camera: PathBuf,
    pub pads_dir: PathBuf,
    pub policy: PathBuf,
    pub data_dir: PathBuf,
    pub recorder: RawRecorder,
    pub control: RawControl,
    pub detector: RawDetector,
    pub api: RawApi,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRecorder {
    pub max_total_mb: u64,
    pub min_free_mb: u64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawControl {
    pub rate_hz: f64,
    pub staleness_limit_ms: u64,
    pub pilot_override_fraction: f64,
    pub liveview_latency_ms: u64,
}

/// Mirrors [`DetectorSettings`] field for field.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDetector {
    pub quad_decimate: f32,
    pub quad_sigma: f32,
    pub refine_edges: bool,
    pub decode_sharpening: f64,
    pub threads: u32,
    pub max_hamming: u32,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawApi {
    pub listen: String,
    pub token: Option<String>,
    pub viewer_token: Option<String>,
    pub tls_cert: Option<PathBuf>,
    pub tls_key: Option<PathBuf>,
    pub allow_plain_http: bool,
    pub read_only_needs_auth: bool,
    pub hover_on_client_loss: bool,
}

/// The service's validated settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServiceConfig {
    /// Control ticks per second, Hz (SPEC §6: 20).
    pub control_rate_hz: f64,
    /// Telemetry or detections older than this make the loop hover.
    pub staleness_limit: Duration,
    /// A stick deflection above this fraction of its range hands control back to the pilot.
    pub pilot_override_fraction: f64,
    /// The capture-to-arrival delay alight assumes for frames stamped on arrival
    /// (`alight_vehicle::FrameStamp::Arrival`, the PSDK live view): their capture time is
    /// estimated as the arrival minus this.
    pub liveview_latency: Duration,
    /// Where flight logs go (resolved against the root).
    pub data_dir: PathBuf,
    pub recorder: RecorderConfig,
    pub api: ApiConfig,
}

/// The flight recorder's disk budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RecorderConfig {
    /// Flight logs may take this much together; the oldest are deleted first, never the flight
    /// being recorded. Bytes.
    pub max_total_bytes: u64,
    /// The file system keeps at least this much free: older logs are deleted, and when that is
    /// not enough the current flight stops being written. Bytes.
    pub min_free_bytes: u64,
}

impl ServiceConfig {
    /// Time between control ticks.
    pub fn control_period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.control_rate_hz)
    }
}

/// The HTTP/WebSocket API's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApiConfig {
    pub listen: SocketAddr,
    /// Bearer token for operator commands; `None` means no authentication. Never serialized.
    #[serde(skip_serializing)]
    pub token: Option<String>,
    /// `token` came from `ALIGHT_TOKEN` rather than the file's `api.token`.
    pub token_from_environment: bool,
    /// Bearer token of a viewer: status, live feed, video, flight logs, never a command. Never
    /// serialized.
    #[serde(skip_serializing)]
    pub viewer_token: Option<String>,
    /// `viewer_token` came from `ALIGHT_VIEWER_TOKEN` rather than the file's `api.viewer_token`.
    pub viewer_token_from_environment: bool,
    /// Serve HTTPS with this certificate chain and key (PEM files, resolved against the root).
    pub tls: Option<TlsFiles>,
    /// Serve plain HTTP on a non-loopback address (a private wired link only).
    pub allow_plain_http: bool,
    /// Whether read-only endpoints (state, logs, video) need the token too.
    pub read_only_needs_auth: bool,
    /// Hover when the last operator client disconnects.
    pub hover_on_client_loss: bool,
}

/// The API's TLS certificate chain and private key, PEM.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TlsFiles {
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// The validated service file and where the other files are.
#[derive(Debug, Clone)]
pub(crate) struct ServiceFile {
    pub(crate) root: PathBuf,
    pub(crate) pad: String,
    pub(crate) camera: PathBuf,
    pub(crate) pads_dir: PathBuf,
    pub(crate) policy: PathBuf,
    pub(crate) service: ServiceConfig,
    pub(crate) detector: DetectorSettings,
}

/// The directory relative paths of `file` resolve against by default: the parent of the
/// directory holding it (`config/alight.toml` -> the repository root).
pub fn default_root(file: &Path) -> PathBuf {
    let dir = file_dir(file);
    match dir.file_name() {
        Some(_) => dir.parent().map(Path::to_path_buf).unwrap_or_default(),
        None => dir.join(".."),
    }
}

/// The directory holding `file` (`.` for a bare file name).
fn file_dir(file: &Path) -> PathBuf {
    match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks a token: printable ASCII without spaces, so it fits an HTTP header unchanged.
pub(crate) fn check_token(token: &str, file: &Path, key: &str) -> Result<(), ConfigError> {
    if token.is_empty() || !token.bytes().all(|b| b.is_ascii_graphic()) {
        return Err(ConfigError::new(
            ErrorKind::OutOfRange,
            file,
            key,
            "must be non-empty printable ASCII without spaces",
        ));
    }
    Ok(())
}

impl RawService {
    pub(crate) fn validate(self, file: &Path) -> Result<ServiceFile, ConfigError> {
        let c = Checker::new(file);
        let root = match &self.root {
            Some(r) => file_dir(file).join(r),
            None => default_root(file),
        };
        if self.pad.trim().is_empty() {
            return Err(c.out_of_range("pad", "must name a pad file in pads_dir"));
        }

        let k = &self.control;
        c.in_range_closed("control.rate_hz", k.rate_hz, 1.0, 200.0)?;
        let staleness_limit = Duration::from_millis(k.staleness_limit_ms);
        let period_ms = 1000.0 / k.rate_hz;
        // A limit below one control period would call every sample stale.
        c.in_range_closed(
            "control.staleness_limit_ms",
            k.staleness_limit_ms as f64,
            period_ms.ceil(),
            10_000.0,
        )?;
        c.in_range_open_open(
            "control.pilot_override_fraction",
            k.pilot_override_fraction,
            0.0,
            1.0,
        )?;
        c.in_range_closed(
            "control.liveview_latency_ms",
            k.liveview_latency_ms as f64,
            0.0,
            2_000.0,
        )?;
        let liveview_latency = Duration::from_millis(k.liveview_latency_ms);

        let d = self.detector;
        c.in_range_closed(
            "detector.quad_decimate",
            f64::from(d.quad_decimate),
            1.0,
            16.0,
        )?;
        c.in_range_closed("detector.quad_sigma", f64::from(d.quad_sigma), 0.0, 10.0)?;
        c.in_range_closed("detector.decode_sharpening", d.decode_sharpening, 0.0, 10.0)?;
        c.int_in_range("detector.threads", i64::from(d.threads), 1, 64)?;
        c.int_in_range("detector.max_hamming", i64::from(d.max_hamming), 0, 3)?;
        let detector = DetectorSettings {
            quad_decimate: d.quad_decimate,
            quad_sigma: d.quad_sigma,
            refine_edges: d.refine_edges,
            decode_sharpening: d.decode_sharpening,
            threads: d.threads,
            max_hamming: d.max_hamming,
        };

        let r = self.recorder;
        c.int_in_range(
            "recorder.max_total_mb",
            i64::try_from(r.max_total_mb).unwrap_or(i64::MAX),
            1,
            MAX_MB,
        )?;
        c.int_in_range(
            "recorder.min_free_mb",
            i64::try_from(r.min_free_mb).unwrap_or(i64::MAX),
            0,
            MAX_MB,
        )?;
        let recorder = RecorderConfig {
            max_total_bytes: r.max_total_mb * MB,
            min_free_bytes: r.min_free_mb * MB,
        };

        let a = self.api;
        let listen: SocketAddr = a.listen.parse().map_err(|e| {
            c.out_of_range(
                "api.listen",
                format!(
                    "must be an IP address and port such as 127.0.0.1:8080, got `{}`: {e}",
                    a.listen
                ),
            )
        })?;
        if let Some(t) = &a.token {
            check_token(t, file, "api.token")?;
        }
        if let Some(t) = &a.viewer_token {
            check_token(t, file, "api.viewer_token")?;
            if a.token.as_ref() == Some(t) {
                return Err(c.out_of_range(
                    "api.viewer_token",
                    "is the operator's token: a viewer token must differ, or it could command",
                ));
            }
        }
        let tls = match (a.tls_cert, a.tls_key) {
            (Some(cert), Some(key)) => Some(TlsFiles {
                cert: root.join(cert),
                key: root.join(key),
            }),
            (None, None) => None,
            (Some(_), None) => {
                return Err(c.out_of_range("api.tls_key", "is missing: api.tls_cert needs its key"))
            }
            (None, Some(_)) => {
                return Err(c.out_of_range(
                    "api.tls_cert",
                    "is missing: api.tls_key needs its certificate",
                ))
            }
        };

        Ok(ServiceFile {
            pad: self.pad,
            camera: root.join(&self.camera),
            pads_dir: root.join(&self.pads_dir),
            policy: root.join(&self.policy),
            service: ServiceConfig {
                control_rate_hz: k.rate_hz,
                staleness_limit,
                pilot_override_fraction: k.pilot_override_fraction,
                liveview_latency,
                data_dir: root.join(&self.data_dir),
                recorder,
                api: ApiConfig {
                    listen,
                    token: a.token,
                    token_from_environment: false,
                    viewer_token: a.viewer_token,
                    viewer_token_from_environment: false,
                    tls,
                    allow_plain_http: a.allow_plain_http,
                    read_only_needs_auth: a.read_only_needs_auth,
                    hover_on_client_loss: a.hover_on_client_loss,
                },
            },
            detector,
            root,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_root_is_the_parent_of_the_files_directory() {
        assert_eq!(
            default_root(Path::new("config/alight.toml")),
            PathBuf::from("")
        );
        assert_eq!(
            default_root(Path::new("/srv/alight/config/alight.toml")),
            PathBuf::from("/srv/alight")
        );
        assert_eq!(
            default_root(Path::new("alight.toml")),
            PathBuf::from("./..")
        );
        assert_eq!(
            default_root(Path::new("./alight.toml")),
            PathBuf::from("./..")
        );
    }

    #[test]
    fn token_must_fit_a_header() {
        let f = Path::new("x.toml");
        assert!(check_token("s3cret-token", f, "api.token").is_ok());
        assert!(check_token("", f, "api.token").is_err());
        assert!(check_token("two words", f, "api.token").is_err());
        assert!(check_token("tab\tinside", f, "api.token").is_err());
    }
}
