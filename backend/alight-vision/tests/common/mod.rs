//! Frames for the detector tests: rendered pads placed in a frame by a known similarity
//! transform, so ground truth is exact.

#![allow(dead_code)]

use alight_core::{DetectorSettings, Inversion, PadLayout, PadTag, Sensor, TagFamily};
use alight_vision::render_pad;
use opencv::core::{Mat, Point2f, Scalar, Size, Vector, BORDER_CONSTANT, CV_8UC1};
use opencv::imgproc;
use opencv::prelude::*;

pub fn single_tag_pad(id_name: &str, family: TagFamily, id: u32) -> PadLayout {
    PadLayout {
        id: id_name.into(),
        name: id_name.into(),
        tags: vec![PadTag {
            id,
            family,
            scale: 1.0,
            offset: [0.0, 0.0],
        }],
        invert: Inversion::default(),
        sensor: Sensor::Zoom,
        yaw_offset_deg: 0.0,
    }
}

/// Settings for sharp rendered frames: full resolution, one thread (tests run in parallel).
pub fn settings() -> DetectorSettings {
    DetectorSettings {
        quad_decimate: 1.0,
        threads: 1,
        ..DetectorSettings::default()
    }
}

/// A uniform gray frame.
pub fn blank(width: i32, height: i32, value: u8) -> Mat {
    Mat::new_rows_cols_with_default(height, width, CV_8UC1, Scalar::all(f64::from(value)))
        .expect("blank frame")
}

/// Where a pad lands: centre in OpenCV pixels, side in pixels, rotation in degrees
/// (clockwise on screen, `v` down).
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    pub center: [f64; 2],
    pub side_px: f64,
    pub angle_deg: f64,
}

impl Placement {
    /// Pad units to frame pixels (OpenCV convention).
    pub fn to_px(self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let (x, y) = (p[0] * self.side_px, p[1] * self.side_px);
        [
            self.center[0] + c * x - s * y,
            self.center[1] + s * x + c * y,
        ]
    }
}

/// Draw `pad` into `frame` (CV_8UC1) at `at`: the pad image is rendered at about the target
/// resolution and warped (bilinear) by the similarity; `map` turns the rendered gray levels
/// (0 black, 255 white) into the frame's (e.g. IR polarity).
pub fn place_pad(frame: &mut Mat, pad: &PadLayout, at: Placement, map: impl Fn(u8) -> u8) {
    let side = (at.side_px.ceil() as u32).max(16) * 2;
    let mut img = render_pad(pad, side).expect("render");
    img.data_bytes_mut()
        .expect("bytes")
        .iter_mut()
        .for_each(|v| *v = map(*v));
    // Pixel centre x of the rendered image is at pad unit (x + 0.5) / side - 0.5.
    let src_pt = |x: f64, y: f64| Point2f::new(x as f32, y as f32);
    let unit = |x: f64| (x + 0.5) / f64::from(side) - 0.5;
    let corners = [(0.0, 0.0), (f64::from(side), 0.0), (0.0, f64::from(side))];
    let src: Vector<Point2f> = corners.iter().map(|&(x, y)| src_pt(x, y)).collect();
    let dst: Vector<Point2f> = corners
        .iter()
        .map(|&(x, y)| {
            let p = at.to_px([unit(x), unit(y)]);
            src_pt(p[0], p[1])
        })
        .collect();
    let m = imgproc::get_affine_transform(&src, &dst).expect("affine");
    // Warp a coverage mask along: outside the pad's square the frame stays as it was. The
    // warped image is already weighted by coverage (the border value is 0).
    let ones =
        Mat::new_rows_cols_with_default(side as i32, side as i32, CV_8UC1, Scalar::all(255.0))
            .expect("ones");
    let size = Size::new(frame.cols(), frame.rows());
    let mut warped = Mat::default();
    let mut mask = Mat::default();
    imgproc::warp_affine(
        &img,
        &mut warped,
        &m,
        size,
        imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .expect("warp");
    imgproc::warp_affine(
        &ones,
        &mut mask,
        &m,
        size,
        imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )
    .expect("warp mask");
    let w = warped.data_bytes().expect("warped").to_vec();
    let k = mask.data_bytes().expect("mask").to_vec();
    let f = frame.data_bytes_mut().expect("frame");
    for i in 0..f.len() {
        let a = u32::from(k[i]);
        let v = u32::from(w[i]) + (u32::from(f[i]) * (255 - a) + 127) / 255;
        f[i] = v.min(255) as u8;
    }
}

pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
