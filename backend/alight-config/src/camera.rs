//! A camera file (`config/cameras/h20t.toml`) -> [`CameraRig`] (the three sensors of SPEC §2),
//! [`GimbalLimits`] and [`CameraTiming`].
//!
//! A sensor table has either `focal_mm` (fixed lens) or `base_focal_mm` with `min_zoom` and
//! `max_zoom` (`f = Z * base_focal_mm`); the `zoom` sensor must have a zoom range. An optional
//! `[<sensor>.calibration]` table replaces the field-of-view model for that sensor.

use crate::check::Checker;
use crate::error::{ConfigError, ErrorKind};
use crate::gimbal::GimbalLimits;
use alight_core::camera::Calibration;
use alight_core::{CameraRig, FocalLength, Sensor, SensorModel};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Duration;

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCamera {
    pub name: String,
    pub wide: RawSensor,
    pub zoom: RawSensor,
    pub ir: RawSensor,
    pub timing: RawTiming,
    pub gimbal: GimbalLimits,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    pub width_px: u32,
    pub height_px: u32,
    /// Fixed lens.
    pub focal_mm: Option<f64>,
    /// Zoom lens: `f = Z * base_focal_mm`.
    pub base_focal_mm: Option<f64>,
    pub min_zoom: Option<f64>,
    pub max_zoom: Option<f64>,
    pub sensor_width_mm: f64,
    pub sensor_height_mm: f64,
    pub calibration: Option<RawCalibration>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCalibration {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub distortion: [f64; 5],
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTiming {
    pub frame_rate_hz: f64,
    pub zoom_rate_per_s: f64,
    pub stream_switch_delay_s: f64,
}

/// Timing facts of the camera that the simulator (and a latency budget) need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraTiming {
    /// Live-stream frame rate of every sensor, Hz.
    pub frame_rate_hz: f64,
    /// Change of the zoom factor per second during a continuous zoom, 1/s.
    pub zoom_rate_per_s: f64,
    /// Time from a stream-source switch request to the first frame of the new sensor.
    pub stream_switch_delay: Duration,
}

/// A validated camera file.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFile {
    pub rig: CameraRig,
    pub timing: CameraTiming,
    pub gimbal: GimbalLimits,
}

impl RawCamera {
    pub fn validate(self, file: &Path) -> Result<CameraFile, ConfigError> {
        let c = Checker::new(file);
        if self.name.trim().is_empty() {
            return Err(c.out_of_range("name", "must not be empty"));
        }
        let rig = CameraRig {
            name: self.name,
            wide: self.wide.validate(&c, Sensor::Wide)?,
            zoom: self.zoom.validate(&c, Sensor::Zoom)?,
            ir: self.ir.validate(&c, Sensor::Ir)?,
        };
        if !matches!(rig.zoom.focal, FocalLength::Zoom { .. }) {
            return Err(c.out_of_range(
                "zoom",
                "the zoom sensor needs base_focal_mm, min_zoom and max_zoom",
            ));
        }
        let t = self.timing;
        c.in_range_open_closed("timing.frame_rate_hz", t.frame_rate_hz, 0.0, 240.0)?;
        c.positive("timing.zoom_rate_per_s", t.zoom_rate_per_s)?;
        c.in_range_closed(
            "timing.stream_switch_delay_s",
            t.stream_switch_delay_s,
            0.0,
            30.0,
        )?;
        let timing = CameraTiming {
            frame_rate_hz: t.frame_rate_hz,
            zoom_rate_per_s: t.zoom_rate_per_s,
            stream_switch_delay: Duration::from_secs_f64(t.stream_switch_delay_s),
        };
        let gimbal = self.gimbal.validate(file)?;
        Ok(CameraFile {
            rig,
            timing,
            gimbal,
        })
    }
}

impl RawSensor {
    fn validate(self, c: &Checker, sensor: Sensor) -> Result<SensorModel, ConfigError> {
        let key = |k: &str| format!("{sensor}.{k}");
        c.int_in_range(&key("width_px"), i64::from(self.width_px), 16, 16384)?;
        c.int_in_range(&key("height_px"), i64::from(self.height_px), 16, 16384)?;
        c.in_range_open_open(&key("sensor_width_mm"), self.sensor_width_mm, 0.0, 100.0)?;
        c.in_range_open_open(&key("sensor_height_mm"), self.sensor_height_mm, 0.0, 100.0)?;
        // Square pixels: the stream spans the sensor's width, so its height on the sensor is
        // sensor_width_mm * height_px / width_px; the sensor height only bounds that crop.
        let stream_height_mm =
            self.sensor_width_mm * f64::from(self.height_px) / f64::from(self.width_px);
        if stream_height_mm > self.sensor_height_mm * (1.0 + 1e-9) {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                c.file(),
                key("sensor_height_mm"),
                format!(
                    "{} mm is less than the streamed frame's height on the sensor ({stream_height_mm:.3} mm \
                     = sensor_width_mm x height_px / width_px, square pixels)",
                    self.sensor_height_mm
                ),
            ));
        }
        let focal = match (
            self.focal_mm,
            self.base_focal_mm,
            self.min_zoom,
            self.max_zoom,
        ) {
            (Some(focal_mm), None, None, None) => {
                c.in_range_open_open(&key("focal_mm"), focal_mm, 0.0, 2000.0)?;
                FocalLength::Fixed { focal_mm }
            }
            (None, Some(base_focal_mm), Some(min_zoom), Some(max_zoom)) => {
                c.in_range_open_open(&key("base_focal_mm"), base_focal_mm, 0.0, 2000.0)?;
                c.in_range_closed(&key("min_zoom"), min_zoom, 1.0, 1000.0)?;
                c.in_range_closed(&key("max_zoom"), max_zoom, 1.0, 1000.0)?;
                c.ordered(
                    &sensor.to_string(),
                    "min_zoom",
                    min_zoom,
                    "max_zoom",
                    max_zoom,
                )?;
                FocalLength::Zoom {
                    base_focal_mm,
                    min_zoom,
                    max_zoom,
                }
            }
            _ => {
                return Err(ConfigError::new(
                    ErrorKind::MissingKey,
                    c.file(),
                    sensor.to_string(),
                    "give either focal_mm (fixed lens) or all of base_focal_mm, min_zoom and \
                     max_zoom (zoom lens), not a mix",
                ))
            }
        };
        let calibration = match self.calibration {
            None => None,
            Some(cal) => {
                let k = |f: &str| format!("{sensor}.calibration.{f}");
                let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
                c.positive(&k("fx_px"), cal.fx_px)?;
                c.positive(&k("fy_px"), cal.fy_px)?;
                c.in_range_open_open(&k("cx_px"), cal.cx_px, 0.0, w)?;
                c.in_range_open_open(&k("cy_px"), cal.cy_px, 0.0, h)?;
                for (i, d) in cal.distortion.iter().enumerate() {
                    c.finite(&format!("{sensor}.calibration.distortion[{i}]"), *d)?;
                }
                Some(Calibration {
                    fx_px: cal.fx_px,
                    fy_px: cal.fy_px,
                    cx_px: cal.cx_px,
                    cy_px: cal.cy_px,
                    distortion: cal.distortion,
                })
            }
        };
        Ok(SensorModel {
            sensor,
            width_px: self.width_px,
            height_px: self.height_px,
            focal,
            sensor_width_mm: self.sensor_width_mm,
            sensor_height_mm: self.sensor_height_mm,
            calibration,
        })
    }
}

/// A measured calibration of one sensor, to be written into a camera file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredCalibration {
    pub sensor: Sensor,
    /// The zoom factor the views were taken at (zoom sensor only).
    pub zoom: Option<f64>,
    /// The size of the calibrated images, px.
    pub width_px: u32,
    pub height_px: u32,
    pub calibration: Calibration,
}

/// `text` (the camera file `file`) with `[<sensor>.calibration]` set to `m`, its comments and
/// every other key kept. The result is checked as a whole camera file before it is returned, so
/// nothing invalid is ever written. Refused: images of another size than the sensor's stream
/// (a calibration is in pixels of the streamed frame), and on the zoom sensor a factor other
/// than its lowest (the model scales one calibration by `zoom / min_zoom`; a table per factor
/// is not supported yet).
pub fn with_calibration(
    text: &str,
    file: &Path,
    m: &MeasuredCalibration,
) -> Result<String, ConfigError> {
    let raw: RawCamera = crate::parse_toml(text, file)?;
    let current = raw.validate(file)?;
    let model = current.rig.sensor(m.sensor);
    let key = format!("{}.calibration", m.sensor);
    let refuse = |reason: String| ConfigError::new(ErrorKind::OutOfRange, file, &key, reason);
    if (m.width_px, m.height_px) != (model.width_px, model.height_px) {
        return Err(refuse(format!(
            "the calibrated images are {}x{} px, but the {} stream is {}x{}: calibrate on \
             frames of the stream itself",
            m.width_px, m.height_px, m.sensor, model.width_px, model.height_px
        )));
    }
    match (model.focal, m.zoom) {
        (FocalLength::Fixed { .. }, None) => {}
        (FocalLength::Fixed { .. }, Some(z)) => {
            return Err(refuse(format!(
                "the {} sensor has a fixed lens; a zoom factor ({z}) does not apply",
                m.sensor
            )))
        }
        (FocalLength::Zoom { min_zoom, .. }, Some(z)) if (z - min_zoom).abs() < 1e-6 => {}
        (FocalLength::Zoom { min_zoom, .. }, z) => {
            return Err(refuse(format!(
                "the zoom sensor is calibrated at its lowest factor {min_zoom} (given: {}); \
                 alight scales that calibration to other factors, and does not yet hold one \
                 per factor",
                z.map_or("none".to_string(), |z| z.to_string())
            )))
        }
    }
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        ConfigError::new(ErrorKind::Syntax, file, "", e.to_string())
    })?;
    let c = m.calibration;
    let mut table = toml_edit::Table::new();
    table["fx_px"] = toml_edit::value(c.fx_px);
    table["fy_px"] = toml_edit::value(c.fy_px);
    table["cx_px"] = toml_edit::value(c.cx_px);
    table["cy_px"] = toml_edit::value(c.cy_px);
    table["distortion"] =
        toml_edit::value(c.distortion.iter().copied().collect::<toml_edit::Array>());
    let sensor = doc
        .get_mut(m.sensor.as_str())
        .and_then(toml_edit::Item::as_table_mut)
        .ok_or_else(|| {
            ConfigError::new(
                ErrorKind::MissingKey,
                file,
                m.sensor.as_str(),
                "no such sensor table",
            )
        })?;
    sensor.insert("calibration", toml_edit::Item::Table(table));
    let out = doc.to_string();
    let raw: RawCamera = crate::parse_toml(&out, file)?;
    raw.validate(file)?;
    Ok(out)
}
