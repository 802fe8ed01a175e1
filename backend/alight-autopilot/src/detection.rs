//! From the detector's pixels to the policy's angles (SPEC §3).
//!
//! The vision crate reports where the pad is in a frame; the angles need the gimbal pointing
//! and zoom at that frame's capture, which the detector does not know. [`Detected`] therefore
//! keeps the frame's metadata ([`FrameMeta`]) beside the detector's result, and
//! [`to_pad_detection`] turns the pair into an [`alight_core::PadDetection`].

use crate::record::TagRecord;
use alight_core::estimate::{plane_point, SideObservation};
use alight_core::geometry::{
    direction_deg, offset_angles, ray_level_frame, shoelace_area, undistorted_area_fraction,
};
use alight_core::{CameraRig, GimbalAngles, PadDetection, Sensor};
use alight_vehicle::{Frame, FrameStamp};
use alight_vision::{FrameDetections, PadObservation, VisionError};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the angle computation needs to know about the frame a detection came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMeta {
    /// The frame's stamp: its capture or its arrival (see `stamp`).
    pub captured_at: Duration,
    /// What `captured_at`, `zoom` and `gimbal` stand for.
    pub stamp: FrameStamp,
    pub sensor: Sensor,
    /// Zoom factor at capture, or arrival (1 for wide and IR).
    pub zoom: f64,
    /// Gimbal pointing at capture, or arrival.
    pub gimbal: GimbalAngles,
    pub width: u32,
    pub height: u32,
}

impl FrameMeta {
    pub fn of(frame: &Frame) -> Self {
        FrameMeta {
            captured_at: frame.captured_at,
            stamp: frame.stamp,
            sensor: frame.sensor,
            zoom: frame.zoom,
            gimbal: frame.gimbal,
            width: frame.width,
            height: frame.height,
        }
    }
}

/// Why a detector run has no result. Shared (`Arc`) so that a run's result can be handed on
/// and kept as it is.
#[derive(Debug, Clone, thiserror::Error)]
pub enum DetectionError {
    /// The detector failed on the frame.
    #[error(transparent)]
    Detector(Arc<VisionError>),
    /// The detector for a newly selected pad could not be built (the frame was not examined).
    #[error("detector for pad {pad}: {source}")]
    PadDetector {
        pad: String,
        #[source]
        source: Arc<VisionError>,
    },
}

/// One detector run: the frame's metadata, the pad the detector was looking for, and what it
/// found (or why it failed).
#[derive(Debug, Clone)]
pub struct Detected {
    pub meta: FrameMeta,
    /// The id of the pad the detector was built for.
    pub pad_id: String,
    pub result: Result<FrameDetections, DetectionError>,
    /// When the vehicle handed the frame over, wall clock: stamped by the real-time
    /// [`crate::DetectionWorker`] as the frame is submitted, for the service's frame-to-command
    /// latency. `None` in lock-step (the [`crate::DetectionPacer`] runs in simulated time).
    pub arrived_at: Option<Instant>,
}

/// The selected pad's detection with every angle the policy needs, and the tags it was seen by.
/// `None` when the detector failed or did not see the pad.
///
/// `meta` is the frame's, placed at its capture by the loop (for a frame stamped on arrival,
/// the estimated capture time and the gimbal and zoom read from the telemetry history there).
/// The camera model is the frame's sensor at the frame's zoom; the pixel is rescaled to the
/// model's resolution first when the frame was downscaled (the flight-tested Pi code detected
/// on 800x600), so the pinhole intrinsics apply.
pub fn to_pad_detection(
    rig: &CameraRig,
    meta: &FrameMeta,
    found: &FrameDetections,
) -> Option<(PadDetection, Vec<TagRecord>)> {
    let pad = found.pad.as_ref()?;
    let model = rig.sensor(meta.sensor);
    let zoom = model.clamp_zoom(meta.zoom);
    let [sx, sy] = model_px_per_frame_px(rig, meta);
    let offset = offset_angles(model, zoom, pad.center_px[0] * sx, pad.center_px[1] * sy);
    let area_fraction =
        undistorted_area_fraction(model, zoom, &pad.corners_px.map(|[u, v]| [u * sx, v * sy]));
    let (phi_deg, theta_deg) = direction_deg(meta.gimbal, offset);
    let tags = pad
        .tags
        .iter()
        .map(|t| TagRecord {
            family: t.family,
            id: t.id,
        })
        .collect();
    let detection = PadDetection {
        captured_at: meta.captured_at,
        sensor: meta.sensor,
        zoom,
        center_px: pad.center_px,
        corners_px: pad.corners_px,
        area_fraction,
        psi_deg: pad.psi_deg,
        offset,
        phi_deg,
        theta_deg,
        estimate_sigma_deg: None,
        ground: None,
        height_m: None,
        pad_velocity: None,
    };
    Some((detection, tags))
}

/// The least relative error of the pad's measured side ([`pad_side`]): the lens's distortion
/// across the frame and the video's compression, beyond the corners' pixel error.
pub const SIDE_MIN_RELATIVE_SIGMA: f64 = 0.01;

/// The pad's side on the plane one unit below the camera, the pad estimator's measurement of
/// its size ([`SideObservation`]): the rays to its corners, placed with the gimbal at capture
/// (`meta` as for [`to_pad_detection`]), meet that plane in the pad's own square shrunk by the
/// height, wherever it lies in the frame and wherever the camera points (the pad is level).
/// Its error is relative: the detector places the pad through its largest tag, so a tag corner's
/// `center_sigma_px` over that tag's side, and at least [`SIDE_MIN_RELATIVE_SIGMA`]. `None`
/// when a corner's ray is within `90 - MAX_THETA_DEG` of the horizon, or no tag is known.
pub fn pad_side(
    rig: &CameraRig,
    meta: &FrameMeta,
    pad: &PadObservation,
    center_sigma_px: f64,
) -> Option<SideObservation> {
    let model = rig.sensor(meta.sensor);
    let zoom = model.clamp_zoom(meta.zoom);
    let [sx, sy] = model_px_per_frame_px(rig, meta);
    let mut plane = [[0.0; 2]; 4];
    for (at, [u, v]) in plane.iter_mut().zip(pad.corners_px) {
        let ray = ray_level_frame(meta.gimbal, offset_angles(model, zoom, u * sx, v * sy));
        let point = plane_point(&ray)?;
        *at = [point.x, point.y];
    }
    let side = shoelace_area(&plane).sqrt();
    let tag_side_px = pad
        .tags
        .iter()
        .map(|t| t.quad_area_px())
        .fold(0.0, f64::max)
        .sqrt();
    if !(side.is_finite() && side > 0.0 && tag_side_px > 0.0) {
        return None;
    }
    let relative =
        (std::f64::consts::SQRT_2 * center_sigma_px / tag_side_px).max(SIDE_MIN_RELATIVE_SIGMA);
    Some(SideObservation {
        side,
        sigma: relative * side,
        sensor: meta.sensor,
        zoom,
    })
}

/// The angle one pixel of the detected frame spans at its centre, degrees: the scale of a
/// detection's error in the pad's direction (a frame downscaled from the model's resolution has
/// wider pixels).
pub fn frame_pixel_deg(rig: &CameraRig, meta: &FrameMeta) -> f64 {
    let model = rig.sensor(meta.sensor);
    let (fx, _, _, _) = model.intrinsics_px(model.clamp_zoom(meta.zoom));
    (model_px_per_frame_px(rig, meta)[0] / fx)
        .atan()
        .to_degrees()
}

/// How many pixels of the frame's sensor model one pixel of the frame spans, across and down
/// (above 1 for a frame downscaled from the model's resolution).
pub fn model_px_per_frame_px(rig: &CameraRig, meta: &FrameMeta) -> [f64; 2] {
    let model = rig.sensor(meta.sensor);
    [
        f64::from(model.width_px) / f64::from(meta.width.max(1)),
        f64::from(model.height_px) / f64::from(meta.height.max(1)),
    ]
}
