//! The camera sensors and their pinhole models (SPEC §2).
//!
//! Field of view (paper eq. 5): `FOV_u = 2 atan(w / 2f)`, `FOV_v = 2 atan(h / 2f)`, with
//! `f = Z * F_b` for the zoom sensor and the fixed focal length otherwise. Each sensor uses its
//! own sensor size (the flight-tested code used the zoom sensor's width for IR: a defect).
//!
//! `w` and `h` are the size on the sensor of the STREAMED frame, not the sensor's: the H20T's
//! visible streams are 16:9 crops of 4:3 sensors with square pixels, spanning the sensor's
//! width, so `w` is the sensor width and `h = w * height_px / width_px`
//! ([`SensorModel::stream_height_mm`]). Taking `h` from the 4:3 sensor height made `fy` 25 %
//! short of `fx` and read `theta_v` a third too high; the sensor height now only checks that
//! the crop fits on the sensor.

use serde::{Deserialize, Serialize};

/// Which of the gimbal camera's sensors is streaming.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    Wide,
    Zoom,
    Ir,
}

impl Sensor {
    pub const ALL: [Sensor; 3] = [Sensor::Wide, Sensor::Zoom, Sensor::Ir];

    /// The wire name (`wide`, `zoom`, `ir`).
    pub fn as_str(self) -> &'static str {
        match self {
            Sensor::Wide => "wide",
            Sensor::Zoom => "zoom",
            Sensor::Ir => "ir",
        }
    }
}

impl std::fmt::Display for Sensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A sensor's focal length: fixed, or a base focal length times a reported zoom factor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FocalLength {
    /// Fixed focal length in millimetres.
    Fixed { focal_mm: f64 },
    /// `f = Z * base_focal_mm` for `Z` in `[min_zoom, max_zoom]`.
    Zoom {
        base_focal_mm: f64,
        min_zoom: f64,
        max_zoom: f64,
    },
}

/// Pinhole intrinsics and radial-tangential (OpenCV `k1 k2 p1 p2 k3`) distortion, in pixels of
/// the streamed frame. When present, it replaces the field-of-view model for that sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub distortion: [f64; 5],
}

impl Calibration {
    /// `self` with its focal lengths times `s` (the principal point and distortion kept).
    fn scaled(self, s: f64) -> Calibration {
        Calibration {
            fx_px: self.fx_px * s,
            fy_px: self.fy_px * s,
            ..self
        }
    }

    /// `a + t (b - a)`, term by term.
    fn lerp(a: Calibration, b: Calibration, t: f64) -> Calibration {
        let l = |x: f64, y: f64| x + t * (y - x);
        Calibration {
            fx_px: l(a.fx_px, b.fx_px),
            fy_px: l(a.fy_px, b.fy_px),
            cx_px: l(a.cx_px, b.cx_px),
            cy_px: l(a.cy_px, b.cy_px),
            distortion: std::array::from_fn(|i| l(a.distortion[i], b.distortion[i])),
        }
    }
}

/// A calibration measured at one zoom factor (a fixed lens' at factor 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZoomCalibration {
    pub zoom: f64,
    #[serde(flatten)]
    pub calibration: Calibration,
}

/// One sensor of the gimbal camera, validated (all lengths positive, zoom range ordered).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorModel {
    pub sensor: Sensor,
    /// Streamed frame width in pixels.
    pub width_px: u32,
    /// Streamed frame height in pixels.
    pub height_px: u32,
    pub focal: FocalLength,
    /// Sensor width in millimetres; the streamed frame spans it (square pixels of
    /// `sensor_width_mm / width_px`).
    pub sensor_width_mm: f64,
    /// Sensor height in millimetres. Does not set the vertical scale (pixels are square, see
    /// [`SensorModel::stream_height_mm`]); the config checks that the stream's crop fits in it.
    pub sensor_height_mm: f64,
    /// Measured calibrations, in increasing zoom factor, at distinct factors within the zoom
    /// range (a fixed lens: at most one, at factor 1). Empty: the data sheet's model.
    pub calibrations: Vec<ZoomCalibration>,
}

impl SensorModel {
    /// Whether any calibration is configured (otherwise the data sheet's model is used).
    pub fn is_calibrated(&self) -> bool {
        !self.calibrations.is_empty()
    }

    /// The calibration at zoom factor `zoom` (clamped to the range), from the measured ones:
    /// at a measured factor, that measurement; between two, the focal lengths over the zoom
    /// factor (`fx / Z`, `fy / Z`), the principal point and the distortion interpolated linearly
    /// in `Z`; beyond the measured factors (or with one), the nearest measurement with its
    /// focal lengths scaled by the zoom ratio (a lens whose focal length follows the reported
    /// factor). `None` when the sensor is not calibrated.
    pub fn calibration(&self, zoom: f64) -> Option<Calibration> {
        let z = self.clamp_zoom(zoom);
        let cals = &self.calibrations;
        let first = cals.first()?;
        let last = cals.last()?;
        if z <= first.zoom {
            return Some(first.calibration.scaled(z / first.zoom));
        }
        if z >= last.zoom {
            return Some(last.calibration.scaled(z / last.zoom));
        }
        let i = cals.partition_point(|c| c.zoom <= z);
        let (a, b) = (cals[i - 1], cals[i]);
        let t = (z - a.zoom) / (b.zoom - a.zoom);
        let per_zoom = Calibration::lerp(
            a.calibration.scaled(1.0 / a.zoom),
            b.calibration.scaled(1.0 / b.zoom),
            t,
        );
        Some(per_zoom.scaled(z))
    }

    /// The zoom factor this sensor counts as for policy purposes: wide and IR count as 1.
    pub fn clamp_zoom(&self, zoom: f64) -> f64 {
        match self.focal {
            FocalLength::Fixed { .. } => 1.0,
            FocalLength::Zoom {
                min_zoom, max_zoom, ..
            } => zoom.clamp(min_zoom, max_zoom),
        }
    }

    /// The lowest and highest zoom factor (1, 1 for a fixed lens).
    pub fn zoom_range(&self) -> (f64, f64) {
        match self.focal {
            FocalLength::Fixed { .. } => (1.0, 1.0),
            FocalLength::Zoom {
                min_zoom, max_zoom, ..
            } => (min_zoom, max_zoom),
        }
    }

    /// Focal length in millimetres at zoom factor `zoom` (ignored for a fixed lens).
    pub fn focal_mm(&self, zoom: f64) -> f64 {
        match self.focal {
            FocalLength::Fixed { focal_mm } => focal_mm,
            FocalLength::Zoom { base_focal_mm, .. } => base_focal_mm * self.clamp_zoom(zoom),
        }
    }

    /// Height on the sensor of the streamed frame, mm: the stream spans the sensor's width with
    /// square pixels, so `sensor_width_mm * height_px / width_px` (H20T: 16:9 crops of the 4:3
    /// visible sensors, 3.538 mm wide, 4.168 mm zoom; IR 640x512 is the whole 5:4 sensor).
    pub fn stream_height_mm(&self) -> f64 {
        self.sensor_width_mm * f64::from(self.height_px) / f64::from(self.width_px)
    }

    /// Horizontal and vertical field of view in degrees at zoom `zoom` (paper eq. 5, with the
    /// streamed frame's size on the sensor).
    pub fn fov_deg(&self, zoom: f64) -> (f64, f64) {
        let f = self.focal_mm(zoom);
        (
            2.0 * (self.sensor_width_mm / (2.0 * f)).atan().to_degrees(),
            2.0 * (self.stream_height_mm() / (2.0 * f)).atan().to_degrees(),
        )
    }

    /// Pinhole intrinsics `(fx, fy, cx, cy)` in pixels at zoom `zoom`. From the calibrations
    /// when any is configured ([`SensorModel::calibration`]); otherwise from the field of view
    /// with square pixels (`fy = fx`) and the principal point at the image centre.
    pub fn intrinsics_px(&self, zoom: f64) -> (f64, f64, f64, f64) {
        if let Some(c) = self.calibration(zoom) {
            return (c.fx_px, c.fy_px, c.cx_px, c.cy_px);
        }
        let f = self.focal_mm(zoom);
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        let fx = f * w / self.sensor_width_mm;
        (fx, fx, w / 2.0, h / 2.0)
    }

    /// The frame's footprint on a plane 1 m in front of the lens, facing it, in m² (the
    /// product of the tangents of the half fields of view, times 4; from the calibration's
    /// focal lengths where one is configured). A pad of area `P` m² at distance `d` m on the
    /// optical axis fills `P / (d² A)` of a frame whose value here is `A`, so the ratio of two
    /// sensors' values is the factor a stream switch scales the pad's area fraction by (H20T:
    /// wide 1.099, zoom at Z = 2 0.166, IR 0.259).
    pub fn frame_area_at_unit_distance(&self, zoom: f64) -> f64 {
        let (fx, fy, _, _) = self.intrinsics_px(zoom);
        (f64::from(self.width_px) / fx) * (f64::from(self.height_px) / fy)
    }

    /// Frame area in pixels.
    pub fn frame_area_px(&self) -> f64 {
        f64::from(self.width_px) * f64::from(self.height_px)
    }
}

/// A gimbal's controllable range in DJI's convention (pitch -90 = straight down; yaw relative
/// to the aircraft, positive clockwise), degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GimbalRange {
    pub pitch_min_deg: f64,
    pub pitch_max_deg: f64,
    pub yaw_min_deg: f64,
    pub yaw_max_deg: f64,
}

impl GimbalRange {
    /// The Zenmuse H20T's (SPEC §2): pitch -120..+30, yaw +-320. The service reads its gimbal
    /// from `config/cameras/h20t.toml`, whose shipped range equals this (alight-config's tests).
    pub const H20T: GimbalRange = GimbalRange {
        pitch_min_deg: -120.0,
        pitch_max_deg: 30.0,
        yaw_min_deg: -320.0,
        yaw_max_deg: 320.0,
    };
}

/// The three sensors of the gimbal camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraRig {
    pub name: String,
    pub wide: SensorModel,
    pub zoom: SensorModel,
    pub ir: SensorModel,
}

impl CameraRig {
    /// The Zenmuse H20T's three sensors as SPEC §2 gives them (sources in the camera file's
    /// comments): the reference hardware for tests, the demo and the simulator's defaults. The
    /// service reads `config/cameras/h20t.toml`, whose shipped values equal these (checked by
    /// alight-config's tests); its gimbal is [`GimbalRange::H20T`].
    pub fn h20t() -> CameraRig {
        CameraRig {
            name: "Zenmuse H20T".into(),
            wide: SensorModel {
                sensor: Sensor::Wide,
                width_px: 1920,
                height_px: 1080,
                focal: FocalLength::Fixed { focal_mm: 4.5 },
                sensor_width_mm: 6.29,
                sensor_height_mm: 4.71,
                calibrations: Vec::new(),
            },
            zoom: SensorModel {
                sensor: Sensor::Zoom,
                width_px: 1920,
                height_px: 1080,
                focal: FocalLength::Zoom {
                    base_focal_mm: 6.83,
                    min_zoom: 2.0,
                    max_zoom: 23.0,
                },
                sensor_width_mm: 7.41,
                sensor_height_mm: 5.56,
                calibrations: Vec::new(),
            },
            ir: SensorModel {
                sensor: Sensor::Ir,
                width_px: 640,
                height_px: 512,
                focal: FocalLength::Fixed { focal_mm: 13.5 },
                sensor_width_mm: 7.68,
                sensor_height_mm: 6.144,
                calibrations: Vec::new(),
            },
        }
    }

    pub fn sensor(&self, sensor: Sensor) -> &SensorModel {
        match sensor {
            Sensor::Wide => &self.wide,
            Sensor::Zoom => &self.zoom,
            Sensor::Ir => &self.ir,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The H20T of SPEC §2.
    pub fn h20t() -> CameraRig {
        CameraRig::h20t()
    }

    #[test]
    fn wide_fov_matches_hand_computation() {
        // 2 atan(6.29 / 9) = 69.90 deg; the 16:9 stream is 6.29 x 1080 / 1920 = 3.538 mm high:
        // 2 atan(3.538 / 9) = 42.92 deg (not the 4:3 sensor's 55.25 deg).
        let (u, v) = h20t().wide.fov_deg(1.0);
        assert!((u - 69.90).abs() < 0.01, "{u}");
        assert!((v - 42.92).abs() < 0.01, "{v}");
    }

    #[test]
    fn streamed_pixels_are_square() {
        let rig = h20t();
        for (model, zoom) in [
            (&rig.wide, 1.0),
            (&rig.zoom, 2.0),
            (&rig.zoom, 9.0),
            (&rig.ir, 1.0),
        ] {
            let (fx, fy, _, _) = model.intrinsics_px(zoom);
            assert_eq!(fx, fy, "{}", model.sensor);
            assert!(model.stream_height_mm() <= model.sensor_height_mm + 1e-9);
        }
        // Wide: 4.5 mm x 1920 px / 6.29 mm.
        assert!((rig.wide.intrinsics_px(1.0).0 - 1373.6).abs() < 0.05);
        // IR 640x512 is the whole sensor: the stream height is the sensor height.
        assert!((rig.ir.stream_height_mm() - 6.144).abs() < 1e-12);
    }

    #[test]
    fn zoom_fov_shrinks_with_zoom_and_clamps_to_range() {
        let rig = h20t();
        // Z = 2: f = 13.66 mm, 2 atan(7.41 / 27.32) = 30.36 deg.
        let (u2, _) = rig.zoom.fov_deg(2.0);
        assert!((u2 - 30.36).abs() < 0.01, "{u2}");
        let (u23, _) = rig.zoom.fov_deg(23.0);
        assert!((u23 - 2.0 * (7.41f64 / (2.0 * 6.83 * 23.0)).atan().to_degrees()).abs() < 1e-9);
        assert_eq!(rig.zoom.fov_deg(50.0), rig.zoom.fov_deg(23.0));
        assert_eq!(rig.zoom.fov_deg(1.0), rig.zoom.fov_deg(2.0));
    }

    #[test]
    fn ir_uses_its_own_sensor_width() {
        // 2 atan(7.68 / 27) = 31.76 deg, 2 atan(6.144 / 27) = 25.64 deg: not the zoom sensor's 7.41 mm (flight-tested defect).
        let (u, v) = h20t().ir.fov_deg(1.0);
        assert!((u - 31.76).abs() < 0.01, "{u}");
        assert!((v - 25.64).abs() < 0.01, "{v}");
        assert_eq!(h20t().ir.clamp_zoom(7.0), 1.0);
    }

    #[test]
    fn intrinsics_follow_fov() {
        let rig = h20t();
        let (fx, fy, cx, cy) = rig.wide.intrinsics_px(1.0);
        let (fov_u, fov_v) = rig.wide.fov_deg(1.0);
        assert!((fx - 960.0 / (fov_u.to_radians() / 2.0).tan()).abs() < 1e-9);
        assert!((fy - 540.0 / (fov_v.to_radians() / 2.0).tan()).abs() < 1e-9);
        assert_eq!((cx, cy), (960.0, 540.0));
    }

    #[test]
    fn frame_area_at_unit_distance_is_the_product_of_the_sensor_over_focal_ratios() {
        let rig = h20t();
        let cases = [
            (&rig.wide, 1.0, (6.29 / 4.5) * (6.29 * 0.5625 / 4.5)),
            (&rig.ir, 1.0, (7.68 / 13.5) * (6.144 / 13.5)),
            (&rig.zoom, 2.0, (7.41 / 13.66) * (7.41 * 0.5625 / 13.66)),
            (&rig.zoom, 8.0, (7.41 / 54.64) * (7.41 * 0.5625 / 54.64)),
        ];
        for (model, zoom, want) in cases {
            let got = model.frame_area_at_unit_distance(zoom);
            assert!(
                (got - want).abs() < 1e-12,
                "{} Z={zoom}: {got} {want}",
                model.sensor
            );
        }
        assert!((rig.wide.frame_area_at_unit_distance(1.0) - 1.099).abs() < 0.001);
        assert!((rig.ir.frame_area_at_unit_distance(1.0) - 0.259).abs() < 0.001);
    }

    fn at(zoom: f64, fx_px: f64, cx_px: f64, k1: f64) -> ZoomCalibration {
        ZoomCalibration {
            zoom,
            calibration: Calibration {
                fx_px,
                fy_px: fx_px * 1.01,
                cx_px,
                cy_px: 540.0,
                distortion: [k1, 0.0, 0.0, 0.0, 0.0],
            },
        }
    }

    #[test]
    fn zoom_calibrations_interpolate_per_zoom_focal_length_principal_point_and_distortion() {
        let mut zoom = h20t().zoom;
        zoom.calibrations = vec![at(2.0, 3600.0, 950.0, -0.02), at(10.0, 17000.0, 990.0, 0.0)];
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        // At a measured factor: the measurement.
        assert_eq!(
            zoom.calibration(10.0),
            Some(zoom.calibrations[1].calibration)
        );
        // A quarter of the way from 2 to 10: fx / Z from 1800 to 1700.
        let c = zoom.calibration(4.0).expect("calibrated");
        assert!(close(c.fx_px, 4.0 * 1775.0), "{c:?}");
        assert!(close(c.fy_px, 4.0 * 1775.0 * 1.01), "{c:?}");
        assert!(close(c.cx_px, 960.0) && close(c.cy_px, 540.0), "{c:?}");
        assert!(close(c.distortion[0], -0.015), "{c:?}");
        assert_eq!(
            zoom.intrinsics_px(4.0),
            (c.fx_px, c.fy_px, c.cx_px, c.cy_px)
        );
        // Beyond the last measurement: its per-zoom focal length, its principal point.
        let c = zoom.calibration(20.0).expect("calibrated");
        assert!(close(c.fx_px, 34000.0) && close(c.cx_px, 990.0), "{c:?}");
        // Out of the zoom range: clamped to it.
        assert_eq!(zoom.calibration(50.0), zoom.calibration(23.0));
        // One calibration scales with the zoom ratio; none is the data sheet's model.
        zoom.calibrations.truncate(1);
        let c = zoom.calibration(8.0).expect("calibrated");
        assert!(close(c.fx_px, 14400.0) && close(c.cx_px, 950.0), "{c:?}");
        zoom.calibrations.clear();
        assert_eq!(zoom.calibration(8.0), None);
        assert!(!zoom.is_calibrated());
        // A fixed lens' single calibration holds at every reported factor.
        let mut wide = h20t().wide;
        wide.calibrations = vec![at(1.0, 1380.0, 955.0, -0.2)];
        assert_eq!(
            wide.calibration(7.0),
            Some(wide.calibrations[0].calibration)
        );
    }
}
