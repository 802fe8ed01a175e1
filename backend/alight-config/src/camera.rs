//! A camera file (`config/cameras/h20t.toml`) -> [`CameraRig`] (the three sensors of SPEC §2),
//! [`GimbalLimits`] and [`CameraTiming`].
//!
//! A sensor table has either `focal_mm` (fixed lens) or `base_focal_mm` with `min_zoom` and
//! `max_zoom` (`f = Z * base_focal_mm`); the `zoom` sensor must have a zoom range. A measured
//! calibration replaces the field-of-view model: `[<sensor>.calibration]` on a fixed lens, and on
//! a zoom lens one `[[zoom.calibration]]` table per measured factor, each with its `zoom` (alight
//! interpolates between them, [`SensorModel::calibration`]).

use crate::check::Checker;
use crate::error::{ConfigError, ErrorKind};
use crate::gimbal::GimbalLimits;
use alight_core::camera::{Calibration, ZoomCalibration};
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
    pub calibration: Option<RawCalibrations>,
}

/// `[<sensor>.calibration]` (one table) or `[[<sensor>.calibration]]` (one per zoom factor).
#[derive(Debug, Clone)]
pub enum RawCalibrations {
    One(RawCalibration),
    PerZoom(Vec<RawCalibration>),
}

impl<'de> Deserialize<'de> for RawCalibrations {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::value::{MapAccessDeserializer, SeqAccessDeserializer};
        struct Tables;
        impl<'de> serde::de::Visitor<'de> for Tables {
            type Value = RawCalibrations;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a calibration table, or an array of them (one per zoom factor)")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                m: A,
            ) -> Result<Self::Value, A::Error> {
                RawCalibration::deserialize(MapAccessDeserializer::new(m)).map(RawCalibrations::One)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                s: A,
            ) -> Result<Self::Value, A::Error> {
                Vec::deserialize(SeqAccessDeserializer::new(s)).map(RawCalibrations::PerZoom)
            }
        }
        d.deserialize_any(Tables)
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCalibration {
    /// The zoom factor the calibration was measured at (zoom lens only).
    pub zoom: Option<f64>,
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
        let calibrations = self.validate_calibrations(c, sensor, focal)?;
        Ok(SensorModel {
            sensor,
            width_px: self.width_px,
            height_px: self.height_px,
            focal,
            sensor_width_mm: self.sensor_width_mm,
            sensor_height_mm: self.sensor_height_mm,
            calibrations,
        })
    }

    /// The calibrations, checked and in increasing zoom factor: on a fixed lens one table
    /// without a `zoom`; on a zoom lens one table or an array of them, each at its own factor
    /// within the zoom range.
    fn validate_calibrations(
        &self,
        c: &Checker,
        sensor: Sensor,
        focal: FocalLength,
    ) -> Result<Vec<ZoomCalibration>, ConfigError> {
        let base = format!("{sensor}.calibration");
        let tables: Vec<(String, RawCalibration)> = match &self.calibration {
            None => return Ok(Vec::new()),
            Some(RawCalibrations::One(cal)) => vec![(base.clone(), *cal)],
            Some(RawCalibrations::PerZoom(list)) => {
                if matches!(focal, FocalLength::Fixed { .. }) {
                    return Err(c.out_of_range(
                        &base,
                        format!(
                            "the {sensor} sensor has a fixed lens: give one [{base}] table, \
                             not a list"
                        ),
                    ));
                }
                if list.is_empty() {
                    return Err(c.out_of_range(&base, "an empty list of calibrations"));
                }
                list.iter()
                    .enumerate()
                    .map(|(i, cal)| (format!("{base}[{i}]"), *cal))
                    .collect()
            }
        };
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        let mut out = Vec::with_capacity(tables.len());
        for (at, cal) in tables {
            let k = |f: &str| format!("{at}.{f}");
            let zoom = match (focal, cal.zoom) {
                (FocalLength::Fixed { .. }, None) => 1.0,
                (FocalLength::Fixed { .. }, Some(_)) => {
                    return Err(c.out_of_range(
                        k("zoom"),
                        format!(
                            "the {sensor} sensor has a fixed lens; a zoom factor does not apply"
                        ),
                    ))
                }
                (FocalLength::Zoom { .. }, None) => {
                    return Err(ConfigError::new(
                        ErrorKind::MissingKey,
                        c.file(),
                        k("zoom"),
                        "a zoom lens' calibration says at which zoom factor it was measured",
                    ))
                }
                (
                    FocalLength::Zoom {
                        min_zoom, max_zoom, ..
                    },
                    Some(z),
                ) => {
                    c.in_range_closed(&k("zoom"), z, min_zoom, max_zoom)?;
                    z
                }
            };
            c.positive(&k("fx_px"), cal.fx_px)?;
            c.positive(&k("fy_px"), cal.fy_px)?;
            c.in_range_open_open(&k("cx_px"), cal.cx_px, 0.0, w)?;
            c.in_range_open_open(&k("cy_px"), cal.cy_px, 0.0, h)?;
            for (i, d) in cal.distortion.iter().enumerate() {
                c.finite(&format!("{}[{i}]", k("distortion")), *d)?;
            }
            if let Some(twin) = out
                .iter()
                .find(|o: &&ZoomCalibration| (o.zoom - zoom).abs() < ZOOM_EPS)
            {
                return Err(c.out_of_range(
                    k("zoom"),
                    format!("a second calibration at zoom factor {}", twin.zoom),
                ));
            }
            out.push(ZoomCalibration {
                zoom,
                calibration: Calibration {
                    fx_px: cal.fx_px,
                    fy_px: cal.fy_px,
                    cx_px: cal.cx_px,
                    cy_px: cal.cy_px,
                    distortion: cal.distortion,
                },
            });
        }
        out.sort_by(|a, b| a.zoom.total_cmp(&b.zoom));
        Ok(out)
    }
}

/// Two zoom factors closer than this are the same factor.
const ZOOM_EPS: f64 = 1e-6;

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

/// `text` (the camera file `file`) with the calibration `m` set, its comments and every other
/// key kept: on a fixed lens `[<sensor>.calibration]` is replaced; on the zoom lens the
/// `[[zoom.calibration]]` table at `m`'s zoom factor is replaced or added (the others kept, in
/// increasing factor). The result is checked as a whole camera file before it is returned, so
/// nothing invalid is ever written. Refused: images of another size than the sensor's stream (a
/// calibration is in pixels of the streamed frame), a zoom factor on a fixed lens, and none or
/// one out of range on the zoom lens.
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
        (
            FocalLength::Zoom {
                min_zoom, max_zoom, ..
            },
            Some(z),
        ) if (min_zoom..=max_zoom).contains(&z) => {}
        (
            FocalLength::Zoom {
                min_zoom, max_zoom, ..
            },
            z,
        ) => {
            return Err(refuse(format!(
                "give the zoom factor the views were taken at, {min_zoom} to {max_zoom} \
                 (given: {})",
                z.map_or("none".to_string(), |z| z.to_string())
            )))
        }
    }
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e: toml_edit::TomlError| {
        ConfigError::new(ErrorKind::Syntax, file, "", e.to_string())
    })?;
    let c = m.calibration;
    let mut table = toml_edit::Table::new();
    if let Some(z) = m.zoom {
        table["zoom"] = toml_edit::value(z);
    }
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
    let item = match m.zoom {
        None => toml_edit::Item::Table(table),
        Some(z) => {
            let zoom_of = |t: &toml_edit::Table| {
                let v = t.get("zoom")?;
                v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
            };
            // The tables already there (one, or a list), less the one at this factor.
            let mut tables: Vec<toml_edit::Table> = match sensor.remove("calibration") {
                Some(toml_edit::Item::Table(t)) => vec![t],
                Some(toml_edit::Item::ArrayOfTables(a)) => a.into_iter().collect(),
                _ => Vec::new(),
            };
            tables.retain(|t| zoom_of(t).is_none_or(|tz| (tz - z).abs() >= ZOOM_EPS));
            tables.push(table);
            tables.sort_by(|a, b| {
                zoom_of(a)
                    .unwrap_or(f64::NAN)
                    .total_cmp(&zoom_of(b).unwrap_or(f64::NAN))
            });
            let mut list = toml_edit::ArrayOfTables::new();
            for t in tables {
                list.push(t);
            }
            toml_edit::Item::ArrayOfTables(list)
        }
    };
    sensor.insert("calibration", item);
    let out = doc.to_string();
    let raw: RawCamera = crate::parse_toml(&out, file)?;
    raw.validate(file)?;
    Ok(out)
}
