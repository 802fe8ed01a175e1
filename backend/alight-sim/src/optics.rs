//! The simulated camera's TRUE optics, apart from alight's configured model.
//!
//! alight reads its beliefs about the camera from `config/cameras/*.toml` (`Hardware.rig`); the
//! simulated world has its own camera, set by the scenario's `[truth.wide]`, `[truth.zoom]` and
//! `[truth.ir]` tables (STYLE "Fakes and simulated worlds": the world owns its truth). The
//! renderer, [`crate::Sim::pad_corners_px`] and [`crate::Truth`] use it; nothing alight is
//! handed (frames, telemetry) carries it, so a wrong focal length, principal point or
//! distortion in alight's model shows as an error in the landing.
//!
//! Model (OpenCV's pinhole + Brown-Conrady, pixels of the streamed frame, centres at integers):
//! a camera-frame point `(X, Y, Z)` goes to `(x, y) = (X / Z, Y / Z)`, then
//! `r² = x² + y²`, `R = 1 + k1 r² + k2 r⁴ + k3 r⁶`,
//! `x_d = x R + 2 p1 x y + p2 (r² + 2 x²)`, `y_d = y R + p1 (r² + 2 y²) + 2 p2 x y`,
//! `u = fx x_d + cx`, `v = fy y_d + cy`.
//!
//! Zoom lens: with `s(Z) = ln(Z / Zmin) / ln(Zmax / Zmin)` (0 at the widest factor, 1 at the
//! longest; a zoom's errors grow with its travel),
//! `fx(Z) = fx(Zmin) (Z / Zmin) (1 + focal_drift s(Z))` (fy likewise),
//! `cx(Z) = cx(Zmin) + cx_drift_px s(Z)`, `cy(Z) = cy(Zmin) + cy_drift_px s(Z)`; the distortion
//! does not vary with Z (a simplification: the H20T's zoom lens is not wide at any factor).
//!
//! Defaults of every key a scenario leaves unset come from its `conditions`: `ideal` is
//! alight's configured model exactly (today's world); `realistic` deviates from it as
//! [`RealisticLens`] documents (sources in `config/scenarios/README.md`).
//!
//! # Layout
//! - [`RawTruth`], [`RawLens`]: the TOML tables as written.
//! - [`TruthSpec`], [`LensSpec`]: validated values, still relative to the hardware's nominal
//!   model where unset; [`TruthSpec::resolve`] turns them into a [`TrueCamera`].
//! - [`TrueCamera`], [`TrueLens`]: the world's camera per sensor; [`Intrinsics`]: one sensor at
//!   one zoom, with the projection and its inverse.

use crate::scenario::Conditions;
use alight_config::{ConfigError, ErrorKind};
use alight_core::{CameraRig, FocalLength, Sensor, SensorModel};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Raw `[truth]`: the world's camera, one table per sensor. All optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTruth {
    #[serde(default)]
    pub wide: RawLens,
    #[serde(default)]
    pub zoom: RawLens,
    #[serde(default)]
    pub ir: RawLens,
}

/// Raw `[truth.wide]`, `[truth.zoom]`, `[truth.ir]`: a lens's true intrinsics and distortion,
/// pixels of the streamed frame (the zoom lens' at its lowest factor). Unset keys take the
/// conditions' defaults. The drift keys describe the zoom lens' travel and are refused on the
/// fixed lenses.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLens {
    /// Focal length along u, px, (0, 100000].
    pub fx_px: Option<f64>,
    /// Focal length along v, px, (0, 100000]. Unset: the nominal model's `fy / fx` times `fx`.
    pub fy_px: Option<f64>,
    /// Principal point, px, inside the frame.
    pub cx_px: Option<f64>,
    pub cy_px: Option<f64>,
    /// Radial distortion coefficients (OpenCV), [-1, 1].
    pub k1: Option<f64>,
    pub k2: Option<f64>,
    pub k3: Option<f64>,
    /// Tangential (decentring) distortion coefficients (OpenCV), [-0.05, 0.05].
    pub p1: Option<f64>,
    pub p2: Option<f64>,
    /// Zoom only: relative focal-length error at the longest factor on top of `Z / Zmin`,
    /// [-0.5, 0.5].
    pub focal_drift: Option<f64>,
    /// Zoom only: principal-point drift from the lowest to the longest factor, px, [-500, 500].
    pub cx_drift_px: Option<f64>,
    pub cy_drift_px: Option<f64>,
}

/// How the `realistic` conditions' lens differs from the nominal model of the same sensor
/// (values and sources: `config/scenarios/README.md`, "[truth.*]").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealisticLens {
    /// `fx = nominal fx (1 + focal_error)` (fy keeps the nominal aspect).
    pub focal_error: f64,
    /// Principal point = nominal + this, px.
    pub principal_offset_px: [f64; 2],
    /// `[k1, k2, p1, p2, k3]`.
    pub distortion: [f64; 5],
    pub focal_drift: f64,
    pub principal_drift_px: [f64; 2],
}

impl RealisticLens {
    /// The realistic defaults of `sensor`.
    pub fn of(sensor: Sensor) -> RealisticLens {
        match sensor {
            // 4.5 mm wide-angle: focal length 2 % short of the data sheet, principal point
            // about 1 % of the width off centre, barrel distortion (about 10 % at the frame's
            // corners, like DJI's published calibrations of lenses of this field of view).
            Sensor::Wide => RealisticLens {
                focal_error: -0.02,
                principal_offset_px: [14.0, -9.0],
                distortion: [-0.20, 0.08, 0.0001, -0.0003, -0.02],
                focal_drift: 0.0,
                principal_drift_px: [0.0; 2],
            },
            // Zoom lens: 3 % long at Zmin, 4 % less at the long end; the optical axis wanders
            // some tens of px over the travel; distortion neglected (below 1 %).
            Sensor::Zoom => RealisticLens {
                focal_error: 0.03,
                principal_offset_px: [-11.0, 7.0],
                distortion: [0.0; 5],
                focal_drift: -0.04,
                principal_drift_px: [24.0, -18.0],
            },
            // Germanium 13.5 mm IR lens: 1.5 % long, a few px off centre on a 640 px frame,
            // mild barrel distortion.
            Sensor::Ir => RealisticLens {
                focal_error: 0.015,
                principal_offset_px: [6.0, -4.0],
                distortion: [-0.06, 0.02, 0.0, 0.0, 0.0],
                focal_drift: 0.0,
                principal_drift_px: [0.0; 2],
            },
        }
    }
}

/// One sensor's validated truth: every set key range-checked; `None` takes the conditions'
/// default when resolved against the nominal model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LensSpec {
    pub fx_px: Option<f64>,
    pub fy_px: Option<f64>,
    pub cx_px: Option<f64>,
    pub cy_px: Option<f64>,
    /// `[k1, k2, p1, p2, k3]`, each unset or set.
    pub distortion: [Option<f64>; 5],
    pub focal_drift: Option<f64>,
    pub cx_drift_px: Option<f64>,
    pub cy_drift_px: Option<f64>,
}

/// The validated `[truth]` tables with the conditions they resolve under.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthSpec {
    pub conditions: Conditions,
    /// The scenario file, named in errors found when resolving against the hardware.
    pub file: PathBuf,
    pub wide: LensSpec,
    pub zoom: LensSpec,
    pub ir: LensSpec,
}

fn err(file: &Path, key: String, reason: String) -> ConfigError {
    ConfigError::new(ErrorKind::OutOfRange, PathBuf::from(file), key, reason)
}

fn checked(
    file: &Path,
    key: String,
    value: Option<f64>,
    lo: f64,
    hi: f64,
    open_low: bool,
) -> Result<Option<f64>, ConfigError> {
    match value {
        None => Ok(None),
        Some(v) if v.is_finite() && (v > lo || (!open_low && v == lo)) && v <= hi => Ok(Some(v)),
        Some(v) => {
            let left = if open_low { '(' } else { '[' };
            Err(err(file, key, format!("{v} is outside {left}{lo}, {hi}]")))
        }
    }
}

impl RawLens {
    /// Range-check `[truth.<at>]`; `travels`: whether the lens zooms (the drift keys are its
    /// own).
    fn validate(&self, file: &Path, at: &str, travels: bool) -> Result<LensSpec, ConfigError> {
        let key = |k: &str| format!("truth.{at}.{k}");
        if !travels {
            let drift = [
                ("focal_drift", self.focal_drift),
                ("cx_drift_px", self.cx_drift_px),
                ("cy_drift_px", self.cy_drift_px),
            ];
            if let Some((name, _)) = drift.iter().find(|(_, v)| v.is_some()) {
                return Err(ConfigError::new(
                    ErrorKind::UnknownKey,
                    PathBuf::from(file),
                    key(name),
                    "only the zoom lens has a travel to drift over".to_string(),
                ));
            }
        }
        let k = [self.k1, self.k2, self.p1, self.p2, self.k3];
        let names = ["k1", "k2", "p1", "p2", "k3"];
        let mut distortion = [None; 5];
        for i in 0..5 {
            let lim = if i == 2 || i == 3 { 0.05 } else { 1.0 };
            distortion[i] = checked(file, key(names[i]), k[i], -lim, lim, false)?;
        }
        Ok(LensSpec {
            fx_px: checked(file, key("fx_px"), self.fx_px, 0.0, 100_000.0, true)?,
            fy_px: checked(file, key("fy_px"), self.fy_px, 0.0, 100_000.0, true)?,
            // Inside the frame is checked when resolved (the frame size is the hardware's).
            cx_px: checked(file, key("cx_px"), self.cx_px, -100_000.0, 100_000.0, false)?,
            cy_px: checked(file, key("cy_px"), self.cy_px, -100_000.0, 100_000.0, false)?,
            distortion,
            focal_drift: checked(file, key("focal_drift"), self.focal_drift, -0.5, 0.5, false)?,
            cx_drift_px: checked(
                file,
                key("cx_drift_px"),
                self.cx_drift_px,
                -500.0,
                500.0,
                false,
            )?,
            cy_drift_px: checked(
                file,
                key("cy_drift_px"),
                self.cy_drift_px,
                -500.0,
                500.0,
                false,
            )?,
        })
    }
}

impl RawTruth {
    /// Range-check every set key; `file` is named in errors.
    pub fn validate_in(
        self,
        file: &Path,
        conditions: Conditions,
    ) -> Result<TruthSpec, ConfigError> {
        Ok(TruthSpec {
            conditions,
            file: PathBuf::from(file),
            wide: self.wide.validate(file, "wide", false)?,
            zoom: self.zoom.validate(file, "zoom", true)?,
            ir: self.ir.validate(file, "ir", false)?,
        })
    }
}

impl TruthSpec {
    /// The world's camera: each sensor's keys, defaults from the conditions applied to the
    /// hardware's nominal model `rig` (alight's belief). Errors name the scenario file, the key
    /// and the reason (a principal point outside the frame, a distortion that folds over).
    pub fn resolve(&self, rig: &CameraRig) -> Result<TrueCamera, ConfigError> {
        let lens = |spec: &LensSpec, sensor: Sensor| {
            TrueLens::resolve(spec, rig.sensor(sensor), self.conditions, &self.file)
        };
        Ok(TrueCamera {
            wide: lens(&self.wide, Sensor::Wide)?,
            zoom: lens(&self.zoom, Sensor::Zoom)?,
            ir: lens(&self.ir, Sensor::Ir)?,
        })
    }
}

/// The world's three sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueCamera {
    pub wide: TrueLens,
    pub zoom: TrueLens,
    pub ir: TrueLens,
}

impl TrueCamera {
    /// alight's configured model exactly (the `ideal` world).
    pub fn nominal(rig: &CameraRig) -> TrueCamera {
        let lens = |s| TrueLens::nominal(rig.sensor(s));
        TrueCamera {
            wide: lens(Sensor::Wide),
            zoom: lens(Sensor::Zoom),
            ir: lens(Sensor::Ir),
        }
    }

    pub fn sensor(&self, sensor: Sensor) -> &TrueLens {
        match sensor {
            Sensor::Wide => &self.wide,
            Sensor::Zoom => &self.zoom,
            Sensor::Ir => &self.ir,
        }
    }
}

/// One sensor of the world's camera, over its zoom range.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueLens {
    /// The nominal model the unset values derive from (frame size, zoom range, focal law).
    nominal: SensorModel,
    /// Explicit focal lengths at the lowest zoom factor, px (`None`: nominal times `focal_scale`).
    fx_px: Option<f64>,
    fy_px: Option<f64>,
    focal_scale: f64,
    /// Principal point at the lowest factor: explicit, or nominal plus `principal_offset_px`.
    cx_px: Option<f64>,
    cy_px: Option<f64>,
    principal_offset_px: [f64; 2],
    focal_drift: f64,
    principal_drift_px: [f64; 2],
    /// `None`: the nominal model's at each zoom factor (its calibration's, or none).
    distortion: Option<[f64; 5]>,
}

impl TrueLens {
    /// The nominal model itself.
    pub fn nominal(model: &SensorModel) -> TrueLens {
        TrueLens {
            nominal: model.clone(),
            fx_px: None,
            fy_px: None,
            focal_scale: 1.0,
            cx_px: None,
            cy_px: None,
            principal_offset_px: [0.0; 2],
            focal_drift: 0.0,
            principal_drift_px: [0.0; 2],
            distortion: None,
        }
    }

    fn resolve(
        spec: &LensSpec,
        model: &SensorModel,
        conditions: Conditions,
        file: &Path,
    ) -> Result<TrueLens, ConfigError> {
        // The realistic world is the camera as built: it derives from the data sheet, never
        // from a calibration alight was given (alight's belief, which the world must not
        // borrow: a calibration could then never be shown wrong, nor right). The ideal world is
        // alight's own model, its calibration included.
        let sheet;
        let model = match conditions {
            Conditions::Ideal => model,
            Conditions::Realistic => {
                sheet = SensorModel {
                    calibrations: Vec::new(),
                    ..model.clone()
                };
                &sheet
            }
        };
        let base = TrueLens::nominal(model);
        let d = match conditions {
            Conditions::Ideal => RealisticLens {
                focal_error: 0.0,
                principal_offset_px: [0.0; 2],
                distortion: model
                    .calibration(model.zoom_range().0)
                    .map_or([0.0; 5], |c| c.distortion),
                focal_drift: 0.0,
                principal_drift_px: [0.0; 2],
            },
            Conditions::Realistic => RealisticLens::of(model.sensor),
        };
        // The ideal world follows alight's model at every zoom unless the scenario sets terms.
        let distortion =
            if conditions == Conditions::Ideal && spec.distortion.iter().all(Option::is_none) {
                None
            } else {
                let mut k = d.distortion;
                for (k, v) in k.iter_mut().zip(spec.distortion) {
                    if let Some(v) = v {
                        *k = v;
                    }
                }
                Some(k)
            };
        let zoom = matches!(model.focal, FocalLength::Zoom { .. });
        let lens = TrueLens {
            fx_px: spec.fx_px,
            fy_px: spec.fy_px,
            focal_scale: 1.0 + d.focal_error,
            cx_px: spec.cx_px,
            cy_px: spec.cy_px,
            principal_offset_px: d.principal_offset_px,
            focal_drift: if zoom {
                spec.focal_drift.unwrap_or(d.focal_drift)
            } else {
                0.0
            },
            principal_drift_px: if zoom {
                [
                    spec.cx_drift_px.unwrap_or(d.principal_drift_px[0]),
                    spec.cy_drift_px.unwrap_or(d.principal_drift_px[1]),
                ]
            } else {
                [0.0; 2]
            },
            distortion,
            ..base
        };
        let at = model.sensor.as_str();
        let (lo, hi) = model.zoom_range();
        let (w, h) = (f64::from(model.width_px), f64::from(model.height_px));
        for z in [lo, hi] {
            let i = lens.at(z);
            for (name, v, size) in [("cx_px", i.cx_px, w), ("cy_px", i.cy_px, h)] {
                if !(v > 0.0 && v < size) {
                    return Err(err(
                        file,
                        format!("truth.{at}.{name}"),
                        format!("the principal point {v:.1} px at Z = {z} is outside the frame (0, {size})"),
                    ));
                }
            }
            if let Some(r) = i.fold_radius() {
                return Err(err(
                    file,
                    format!("truth.{at}.k1"),
                    format!(
                        "the distortion folds over at {r:.3} focal lengths from the axis, inside \
                         the frame: the image would mirror there"
                    ),
                ));
            }
        }
        Ok(lens)
    }

    /// The sensor and frame this lens images onto.
    pub fn sensor(&self) -> Sensor {
        self.nominal.sensor
    }

    /// The intrinsics at zoom factor `zoom` (clamped to the range; ignored for a fixed lens).
    pub fn at(&self, zoom: f64) -> Intrinsics {
        let m = &self.nominal;
        let (lo, hi) = m.zoom_range();
        let z = m.clamp_zoom(zoom);
        let (nfx, nfy, ncx, ncy) = m.intrinsics_px(z);
        let travel = if hi > lo {
            (z / lo).ln() / (hi / lo).ln()
        } else {
            0.0
        };
        let ratio = if hi > lo { z / lo } else { 1.0 };
        let drift = 1.0 + self.focal_drift * travel;
        let fx = match self.fx_px {
            Some(f) => f * ratio * drift,
            None => nfx * self.focal_scale * drift,
        };
        let fy = match self.fy_px {
            Some(f) => f * ratio * drift,
            // The nominal aspect (exactly the nominal fy when fx is nominal).
            None if fx == nfx => nfy,
            None => fx * (nfy / nfx),
        };
        Intrinsics {
            sensor: m.sensor,
            width_px: m.width_px,
            height_px: m.height_px,
            fx_px: fx,
            fy_px: fy,
            cx_px: self.cx_px.unwrap_or(ncx + self.principal_offset_px[0])
                + self.principal_drift_px[0] * travel,
            cy_px: self.cy_px.unwrap_or(ncy + self.principal_offset_px[1])
                + self.principal_drift_px[1] * travel,
            distortion: self
                .distortion
                .unwrap_or_else(|| m.calibration(z).map_or([0.0; 5], |c| c.distortion)),
        }
    }
}

/// One sensor at one zoom: pinhole intrinsics and Brown-Conrady distortion, pixels of the
/// streamed frame (pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub sensor: Sensor,
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub distortion: [f64; 5],
}

impl Intrinsics {
    /// alight's model of `model` at `zoom` (distortion from its calibration, if any).
    pub fn of_model(model: &SensorModel, zoom: f64) -> Intrinsics {
        TrueLens::nominal(model).at(zoom)
    }

    /// Whether any distortion coefficient is non-zero (then the renderer remaps).
    pub fn is_distorted(&self) -> bool {
        self.distortion.iter().any(|&k| k != 0.0)
    }

    /// The same pinhole without distortion.
    pub fn pinhole(&self) -> Intrinsics {
        Intrinsics {
            distortion: [0.0; 5],
            ..*self
        }
    }

    /// Distort normalized coordinates (OpenCV's model, module doc).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Invert [`Intrinsics::distort`] by Newton's method (exact to about 1e-12 within the
    /// frame, where [`Intrinsics::fold_radius`] guarantees the map is one-to-one).
    pub fn undistort(&self, xd: f64, yd: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (mut x, mut y) = (xd, yd);
        for _ in 0..20 {
            let (fx, fy) = self.distort(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex.abs() < 1e-14 && ey.abs() < 1e-14 {
                break;
            }
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            // dR/d(r²)
            let rp = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
            let a = radial + 2.0 * x * x * rp + 2.0 * p1 * y + 6.0 * p2 * x;
            let b = 2.0 * x * y * rp + 2.0 * p1 * x + 2.0 * p2 * y;
            let d = radial + 2.0 * y * y * rp + 6.0 * p1 * y + 2.0 * p2 * x;
            let det = a * d - b * b;
            if det.abs() < 1e-12 {
                break;
            }
            x -= (d * ex - b * ey) / det;
            y -= (a * ey - b * ex) / det;
        }
        (x, y)
    }

    /// Pixel of a camera-frame point (OpenCV axes), or `None` behind the camera.
    pub fn project(&self, cam: &Vector3<f64>) -> Option<(f64, f64)> {
        (cam.z > 1e-9).then(|| {
            let (xd, yd) = self.distort(cam.x / cam.z, cam.y / cam.z);
            (self.cx_px + self.fx_px * xd, self.cy_px + self.fy_px * yd)
        })
    }

    /// The undistorted normalized ray of pixel `(u, v)`.
    pub fn ray(&self, u: f64, v: f64) -> (f64, f64) {
        self.undistort((u - self.cx_px) / self.fx_px, (v - self.cy_px) / self.fy_px)
    }

    /// The smallest undistorted radius (normalized) where the radial factor `r R(r)` stops
    /// increasing, if it does within the frame's reach (with 25 % margin): past it barrel
    /// distortion folds the image back.
    pub fn fold_radius(&self) -> Option<f64> {
        let [k1, k2, _, _, k3] = self.distortion;
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        let reach = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .iter()
            .map(|&(u, v)| ((u - self.cx_px) / self.fx_px).hypot((v - self.cy_px) / self.fy_px))
            .fold(0.0, f64::max);
        // Undistorted radii grow past distorted ones under barrel distortion: search far enough.
        let limit = reach * 1.25 + 0.05;
        let steps = 400;
        (1..=steps)
            .map(|i| limit * f64::from(i) / f64::from(steps))
            .find(|&r| {
                let r2 = r * r;
                // d(r R)/dr = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶
                1.0 + r2 * (3.0 * k1 + r2 * (5.0 * k2 + 7.0 * k3 * r2)) <= 0.0
            })
            .filter(|&r| {
                // Only a fold whose distorted radius is inside the frame matters.
                let r2 = r * r;
                r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) < reach
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(conditions: Conditions, text: &str) -> Result<TrueCamera, ConfigError> {
        let raw: RawTruth = toml::from_str(text).unwrap();
        raw.validate_in(Path::new("s.toml"), conditions)?
            .resolve(&CameraRig::h20t())
    }

    #[test]
    fn ideal_truth_is_alights_model_exactly() {
        let rig = CameraRig::h20t();
        let cam = spec(Conditions::Ideal, "").unwrap();
        for (s, z) in [
            (Sensor::Wide, 1.0),
            (Sensor::Zoom, 2.0),
            (Sensor::Zoom, 7.3),
            (Sensor::Zoom, 23.0),
            (Sensor::Ir, 1.0),
        ] {
            let i = cam.sensor(s).at(z);
            let (fx, fy, cx, cy) = rig.sensor(s).intrinsics_px(z);
            assert_eq!(
                (i.fx_px, i.fy_px, i.cx_px, i.cy_px),
                (fx, fy, cx, cy),
                "{s}"
            );
            assert!(!i.is_distorted());
        }
        assert_eq!(cam, TrueCamera::nominal(&rig));
    }

    #[test]
    fn realistic_truth_differs_from_alights_model() {
        let rig = CameraRig::h20t();
        let cam = spec(Conditions::Realistic, "").unwrap();
        let wide = cam.wide.at(1.0);
        let (fx, _, cx, cy) = rig.wide.intrinsics_px(1.0);
        assert!((wide.fx_px / fx - 0.98).abs() < 1e-12);
        assert_eq!((wide.cx_px - cx, wide.cy_px - cy), (14.0, -9.0));
        assert!(wide.is_distorted() && wide.distortion[0] < 0.0, "barrel");
        // Zoom: focal error +3 % at Z = 2 falling to -1 % at Z = 23, axis drifting 24, -18 px.
        let (z2, z23) = (cam.zoom.at(2.0), cam.zoom.at(23.0));
        assert!((z2.fx_px / rig.zoom.intrinsics_px(2.0).0 - 1.03).abs() < 1e-12);
        let r23 = z23.fx_px / rig.zoom.intrinsics_px(23.0).0;
        assert!((r23 - 1.03 * 0.96).abs() < 1e-12, "{r23}");
        assert!((z23.cx_px - z2.cx_px - 24.0).abs() < 1e-9);
        assert!((z23.cy_px - z2.cy_px + 18.0).abs() < 1e-9);
        assert!(!z2.is_distorted());
        assert!(cam.ir.at(1.0).is_distorted());
    }

    #[test]
    fn the_realistic_world_ignores_alights_calibration_and_the_ideal_one_follows_it() {
        let mut calibrated = CameraRig::h20t();
        for m in [
            &mut calibrated.wide,
            &mut calibrated.zoom,
            &mut calibrated.ir,
        ] {
            let (fx, fy, cx, cy) = m.intrinsics_px(m.zoom_range().0);
            m.calibrations = vec![alight_core::camera::ZoomCalibration {
                zoom: m.zoom_range().0,
                calibration: alight_core::camera::Calibration {
                    fx_px: fx * 1.1,
                    fy_px: fy * 1.1,
                    cx_px: cx + 20.0,
                    cy_px: cy - 10.0,
                    distortion: [-0.2, 0.05, 0.0, 0.0, 0.0],
                },
            }];
        }
        let resolve = |conditions, rig: &CameraRig| {
            let raw: RawTruth = toml::from_str("").unwrap();
            raw.validate_in(Path::new("s.toml"), conditions)
                .unwrap()
                .resolve(rig)
                .unwrap()
        };
        let (plain, cal) = (
            resolve(Conditions::Realistic, &CameraRig::h20t()),
            resolve(Conditions::Realistic, &calibrated),
        );
        for (s, z) in [(Sensor::Wide, 1.0), (Sensor::Zoom, 5.0), (Sensor::Ir, 1.0)] {
            assert_eq!(plain.sensor(s).at(z), cal.sensor(s).at(z), "{s}");
        }
        let ideal = resolve(Conditions::Ideal, &calibrated).ir.at(1.0);
        let c = calibrated.ir.calibration(1.0).unwrap();
        assert_eq!(
            (ideal.fx_px, ideal.cx_px, ideal.distortion),
            (c.fx_px, c.cx_px, c.distortion)
        );
    }

    #[test]
    fn set_keys_win_over_the_conditions_defaults() {
        let cam = spec(
            Conditions::Realistic,
            "[wide]\nfx_px = 1400\ncx_px = 950\nk1 = 0\nk2 = 0\np1 = 0\np2 = 0\nk3 = 0\n[zoom]\nfx_px = 3600\nfocal_drift = 0\n",
        )
        .unwrap();
        let w = cam.wide.at(1.0);
        assert_eq!((w.fx_px, w.fy_px, w.cx_px), (1400.0, 1400.0, 950.0));
        assert!(!w.is_distorted());
        assert!((cam.zoom.at(4.0).fx_px - 7200.0).abs() < 1e-9);
    }

    #[test]
    fn bad_truth_names_file_key_and_reason() {
        let e = spec(Conditions::Ideal, "[wide]\nfx_px = -3\n").unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.file.as_path()),
            ("truth.wide.fx_px", Path::new("s.toml"))
        );
        assert!(e.reason.contains("-3"), "{e}");
        let e = spec(Conditions::Ideal, "[ir]\ncx_px = 700\n").unwrap_err();
        assert_eq!(e.key, "truth.ir.cx_px");
        assert!(e.reason.contains("outside the frame"), "{e}");
        let e = spec(Conditions::Ideal, "[wide]\nk1 = -0.9\n").unwrap_err();
        assert_eq!(e.key, "truth.wide.k1");
        assert!(e.reason.contains("folds over"), "{e}");
        let e = spec(Conditions::Ideal, "[zoom]\nfocal_drift = 2\n").unwrap_err();
        assert_eq!(e.key, "truth.zoom.focal_drift");
        let e = spec(Conditions::Ideal, "[ir]\nfocal_drift = 0.1\n").unwrap_err();
        assert_eq!(
            (e.kind, e.key.as_str()),
            (ErrorKind::UnknownKey, "truth.ir.focal_drift")
        );
        assert!(e.reason.contains("zoom lens"), "{e}");
    }

    #[test]
    fn undistort_inverts_distort_over_the_frame() {
        let cam = spec(Conditions::Realistic, "").unwrap();
        let i = cam.wide.at(1.0);
        for (u, v) in [(0.0, 0.0), (1919.0, 1079.0), (960.0, 10.0), (3.0, 700.0)] {
            let (x, y) = i.ray(u, v);
            let (pu, pv) = i.project(&Vector3::new(x, y, 1.0)).unwrap();
            assert!(
                (pu - u).abs() < 1e-9 && (pv - v).abs() < 1e-9,
                "{u} {v}: {pu} {pv}"
            );
        }
    }
}
