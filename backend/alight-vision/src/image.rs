//! OpenCV helpers around the detector: loading, colour conversion, inversion, resizing,
//! undistortion, the video view's overlay and JPEG encoding.

use crate::detector::{FrameDetections, TagDetection};
use crate::VisionError;
use alight_core::camera::Calibration;
use opencv::core::{self, Mat, Point, Scalar, Size, Vector, CV_64F, CV_8UC1, CV_8UC3};
use opencv::prelude::*;
use opencv::{calib3d, imgcodecs, imgproc};
use std::path::Path;

/// Read an image file (any format OpenCV decodes: JPEG, PNG, ...) as 8-bit gray.
pub fn load_gray(path: &Path) -> Result<Mat, VisionError> {
    load(path, imgcodecs::IMREAD_GRAYSCALE)
}

/// Read an image file as 8-bit BGR.
pub fn load_bgr(path: &Path) -> Result<Mat, VisionError> {
    load(path, imgcodecs::IMREAD_COLOR)
}

fn load(path: &Path, flags: i32) -> Result<Mat, VisionError> {
    let err = |reason: String| VisionError::ImageRead {
        path: path.display().to_string(),
        reason,
    };
    // OpenCV reports a missing or undecodable file only as an empty matrix: ask the file
    // system first for a precise reason.
    let meta = std::fs::metadata(path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        return Err(err("not a regular file".into()));
    }
    let mat = imgcodecs::imread(path, flags).map_err(|e| err(e.to_string()))?;
    if mat.empty() {
        return Err(err("not an image OpenCV can decode".into()));
    }
    Ok(mat)
}

/// An 8-bit gray image from `width * height` bytes, rows contiguous (a decoded picture's luma).
pub fn gray_from_bytes(width: u32, height: u32, bytes: &[u8]) -> Result<Mat, VisionError> {
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 || bytes.len() != w * h {
        return Err(VisionError::BadImage(format!(
            "{} bytes for a {width}x{height} gray image",
            bytes.len()
        )));
    }
    let rows =
        i32::try_from(height).map_err(|_| VisionError::BadImage(format!("{height} rows")))?;
    Ok(Mat::from_slice(bytes)?.reshape(1, rows)?.try_clone()?)
}

/// BGR to gray.
pub fn to_gray(bgr: &Mat) -> Result<Mat, VisionError> {
    expect_type(bgr, CV_8UC3, "8-bit BGR")?;
    let mut gray = Mat::default();
    imgproc::cvt_color_def(bgr, &mut gray, imgproc::COLOR_BGR2GRAY)?;
    Ok(gray)
}

/// Gray to BGR (for drawing coloured overlays on a gray frame).
pub fn to_bgr(gray: &Mat) -> Result<Mat, VisionError> {
    expect_type(gray, CV_8UC1, "8-bit gray")?;
    let mut bgr = Mat::default();
    imgproc::cvt_color_def(gray, &mut bgr, imgproc::COLOR_GRAY2BGR)?;
    Ok(bgr)
}

/// `255 - v` per pixel (an IR frame of a heated pad).
pub fn invert(mat: &Mat) -> Result<Mat, VisionError> {
    let mut out = Mat::default();
    core::bitwise_not_def(mat, &mut out)?;
    Ok(out)
}

/// Resize to `width x height` (area averaging when shrinking, bilinear when enlarging).
pub fn resize_to(mat: &Mat, width: u32, height: u32) -> Result<Mat, VisionError> {
    let (w, h) = (
        i32::try_from(width).map_err(|_| VisionError::BadImage(format!("width {width}")))?,
        i32::try_from(height).map_err(|_| VisionError::BadImage(format!("height {height}")))?,
    );
    if w == 0 || h == 0 || mat.empty() {
        return Err(VisionError::BadImage(format!(
            "resize {}x{} to {width}x{height}",
            mat.cols(),
            mat.rows()
        )));
    }
    let shrink = w < mat.cols() || h < mat.rows();
    let interpolation = if shrink {
        imgproc::INTER_AREA
    } else {
        imgproc::INTER_LINEAR
    };
    let mut out = Mat::default();
    imgproc::resize(mat, &mut out, Size::new(w, h), 0.0, 0.0, interpolation)?;
    Ok(out)
}

/// Remove lens distortion with a sensor's calibration (same intrinsics for the output).
pub fn undistort(mat: &Mat, calibration: &Calibration) -> Result<Mat, VisionError> {
    let c = calibration;
    let k = Mat::from_slice_2d(&[
        [c.fx_px, 0.0, c.cx_px],
        [0.0, c.fy_px, c.cy_px],
        [0.0, 0.0, 1.0],
    ])?;
    let d = Mat::from_slice(&c.distortion)?.try_clone()?;
    debug_assert_eq!(k.typ(), CV_64F);
    let mut out = Mat::default();
    calib3d::undistort(mat, &mut out, &k, &d, &core::no_array())?;
    Ok(out)
}

/// Write `mat` to `path` as PNG (the format is the file's; OpenCV's `imwrite`).
pub fn write_png(path: &Path, mat: &Mat) -> Result<(), VisionError> {
    let err = |reason: String| VisionError::ImageWrite {
        path: path.display().to_string(),
        reason,
    };
    let name = path
        .to_str()
        .ok_or_else(|| err("the path is not UTF-8".into()))?;
    let mut buf = opencv::core::Vector::<u8>::new();
    if !imgcodecs::imencode(".png", mat, &mut buf, &opencv::core::Vector::new())? {
        return Err(err("OpenCV could not encode a PNG".into()));
    }
    std::fs::write(name, buf.as_slice()).map_err(|e| err(e.to_string()))
}

/// Encode as JPEG, `quality` 0..=100.
pub fn encode_jpeg(mat: &Mat, quality: i32) -> Result<Vec<u8>, VisionError> {
    if !(0..=100).contains(&quality) {
        return Err(VisionError::BadSettings {
            field: "jpeg quality",
            reason: format!("{quality} is outside 0..=100"),
        });
    }
    if mat.empty() {
        return Err(VisionError::BadImage("cannot encode an empty image".into()));
    }
    let mut buf = Vector::<u8>::new();
    let params = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    if !imgcodecs::imencode(".jpg", mat, &mut buf, &params)? {
        return Err(VisionError::BadImage(
            "OpenCV refused to encode the image".into(),
        ));
    }
    Ok(buf.to_vec())
}

const PAD_COLOUR: (f64, f64, f64) = (0.0, 255.0, 0.0);
const TAG_COLOUR: (f64, f64, f64) = (255.0, 200.0, 0.0);
const FOREIGN_COLOUR: (f64, f64, f64) = (0.0, 0.0, 255.0);

fn bgr((b, g, r): (f64, f64, f64)) -> Scalar {
    Scalar::new(b, g, r, 0.0)
}

/// Draw the detections on a BGR frame for the video view: the pad's outline and centre
/// (green), its tags (cyan, with ids), foreign tags (red, with ids) and `label` in the top-left
/// corner. The frame may be a scaled copy of the detected one: coordinates are scaled to it.
pub fn annotate(
    frame_bgr: &mut Mat,
    detections: &FrameDetections,
    label: &str,
) -> Result<(), VisionError> {
    expect_type(frame_bgr, CV_8UC3, "8-bit BGR")?;
    let sx = f64::from(frame_bgr.cols()) / f64::from(detections.width.max(1));
    let sy = f64::from(frame_bgr.rows()) / f64::from(detections.height.max(1));
    let thick = ((f64::from(frame_bgr.cols()) / 640.0).round() as i32).max(1);
    // Pixel centres at integers (OpenCV convention); rounded for drawing.
    let pt = |p: [f64; 2]| Point::new((p[0] * sx).round() as i32, (p[1] * sy).round() as i32);
    let quad = |img: &mut Mat, corners: &[[f64; 2]; 4], colour| -> Result<(), VisionError> {
        let pts: Vector<Point> = corners.iter().map(|&c| pt(c)).collect();
        let polys: Vector<Vector<Point>> = std::iter::once(pts).collect();
        imgproc::polylines(img, &polys, true, colour, thick, imgproc::LINE_AA, 0)?;
        Ok(())
    };
    let tag_label = |img: &mut Mat, t: &TagDetection, colour| -> Result<(), VisionError> {
        imgproc::put_text(
            img,
            &t.id.to_string(),
            pt(t.center_px),
            imgproc::FONT_HERSHEY_SIMPLEX,
            0.5 * f64::from(thick),
            colour,
            thick,
            imgproc::LINE_AA,
            false,
        )?;
        Ok(())
    };
    for t in &detections.foreign {
        quad(frame_bgr, &t.corners_px, bgr(FOREIGN_COLOUR))?;
        tag_label(frame_bgr, t, bgr(FOREIGN_COLOUR))?;
    }
    if let Some(pad) = &detections.pad {
        for t in &pad.tags {
            quad(frame_bgr, &t.corners_px, bgr(TAG_COLOUR))?;
            tag_label(frame_bgr, t, bgr(TAG_COLOUR))?;
        }
        quad(frame_bgr, &pad.corners_px, bgr(PAD_COLOUR))?;
        imgproc::draw_marker(
            frame_bgr,
            pt(pad.center_px),
            bgr(PAD_COLOUR),
            imgproc::MARKER_CROSS,
            20 * thick,
            thick,
            imgproc::LINE_AA,
        )?;
    }
    if !label.is_empty() {
        let org = Point::new(8 * thick, 24 * thick);
        for (colour, width) in [(Scalar::all(0.0), 3 * thick), (Scalar::all(255.0), thick)] {
            imgproc::put_text(
                frame_bgr,
                label,
                org,
                imgproc::FONT_HERSHEY_SIMPLEX,
                0.7 * f64::from(thick),
                colour,
                width,
                imgproc::LINE_AA,
                false,
            )?;
        }
    }
    Ok(())
}

fn expect_type(mat: &Mat, typ: i32, what: &str) -> Result<(), VisionError> {
    if mat.empty() || mat.typ() != typ {
        return Err(VisionError::BadImage(format!(
            "expected a non-empty {what} image, got type {} of {}x{}",
            mat.typ(),
            mat.cols(),
            mat.rows()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::PadObservation;
    use std::time::Duration;

    fn detections() -> FrameDetections {
        let tag = TagDetection {
            family: alight_core::TagFamily::Tag36h11,
            id: 5,
            center_px: [50.0, 40.0],
            corners_px: [[40.0, 50.0], [60.0, 50.0], [60.0, 30.0], [40.0, 30.0]],
            homography: [[10.0, 0.0, 50.0], [0.0, 10.0, 40.0], [0.0, 0.0, 1.0]],
            margin: 80.0,
            hamming: 0,
        };
        FrameDetections {
            captured_at: Duration::ZERO,
            sensor: alight_core::Sensor::Zoom,
            width: 160,
            height: 120,
            pad: Some(PadObservation {
                tags: vec![tag.clone()],
                center_px: [50.0, 40.0],
                corners_px: [[30.0, 20.0], [70.0, 20.0], [70.0, 60.0], [30.0, 60.0]],
                area_fraction: 1600.0 / 19200.0,
                psi_deg: 0.0,
            }),
            foreign: vec![TagDetection {
                id: 9,
                center_px: [120.0, 90.0],
                corners_px: [[110.0, 100.0], [130.0, 100.0], [130.0, 80.0], [110.0, 80.0]],
                ..tag
            }],
            elapsed: Duration::ZERO,
        }
    }

    #[test]
    fn annotate_draws_pad_in_green_and_foreign_in_red() {
        let mut img =
            Mat::new_rows_cols_with_default(120, 160, CV_8UC3, Scalar::all(0.0)).expect("mat");
        annotate(&mut img, &detections(), "zoom 2.0x").expect("annotate");
        let px = |x: i32, y: i32| *img.at_2d::<core::Vec3b>(y, x).expect("px");
        // Pad outline's bottom edge at y = 60, foreign tag's bottom edge at y = 100 (BGR).
        let (pad, foreign) = (px(50, 60), px(120, 100));
        assert!(pad[1] > 200 && pad[2] < 50, "{pad:?}");
        assert!(foreign[2] > 200 && foreign[1] < 50, "{foreign:?}");
        // The label, white on black, in the top-left corner.
        let white = (8..100).any(|x| (8..26).any(|y| px(x, y) == core::Vec3b::from([255; 3])));
        assert!(white);
        // Far from everything: untouched.
        assert_eq!(px(150, 60), core::Vec3b::from([0, 0, 0]));
        let mut gray =
            Mat::new_rows_cols_with_default(120, 160, CV_8UC1, Scalar::all(0.0)).expect("mat");
        assert!(annotate(&mut gray, &detections(), "").is_err());
    }

    #[test]
    fn jpeg_round_trips_and_rejects_bad_quality() {
        let mut img =
            Mat::new_rows_cols_with_default(60, 80, CV_8UC3, Scalar::all(90.0)).expect("mat");
        annotate(&mut img, &detections(), "x").expect("annotate");
        let jpeg = encode_jpeg(&img, 80).expect("jpeg");
        assert_eq!(&jpeg[..2], &[0xFF, 0xD8]);
        let back = imgcodecs::imdecode(&Vector::from_slice(&jpeg), imgcodecs::IMREAD_COLOR)
            .expect("decode");
        assert_eq!((back.cols(), back.rows()), (80, 60));
        assert!(encode_jpeg(&img, 101).is_err());
        assert!(encode_jpeg(&Mat::default(), 80).is_err());
    }

    #[test]
    fn missing_and_undecodable_files_are_typed_errors() {
        let missing = load_gray(Path::new("/nonexistent/x.png"));
        assert!(matches!(missing, Err(VisionError::ImageRead { .. })));
        let dir = std::env::temp_dir().join(format!("alight-vision-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let junk = dir.join("junk.jpg");
        std::fs::write(&junk, b"not a jpeg").expect("write");
        let err = load_gray(&junk).expect_err("junk");
        assert!(err.to_string().contains("junk.jpg"), "{err}");
        assert!(load_gray(&dir).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn invert_resize_and_undistort_keep_shapes() {
        let img =
            Mat::new_rows_cols_with_default(40, 60, CV_8UC1, Scalar::all(200.0)).expect("mat");
        let inv = invert(&img).expect("invert");
        assert_eq!(*inv.at_2d::<u8>(3, 3).expect("px"), 55);
        let small = resize_to(&img, 30, 20).expect("resize");
        assert_eq!((small.cols(), small.rows()), (30, 20));
        assert!(resize_to(&img, 0, 20).is_err());
        let cal = Calibration {
            fx_px: 50.0,
            fy_px: 50.0,
            cx_px: 30.0,
            cy_px: 20.0,
            distortion: [0.0; 5],
        };
        // Zero distortion: the identity (inside the image).
        let same = undistort(&inv, &cal).expect("undistort");
        assert_eq!(*same.at_2d::<u8>(20, 30).expect("px"), 55);
        let bgr = to_bgr(&img).expect("bgr");
        let gray = to_gray(&bgr).expect("gray");
        assert_eq!(*gray.at_2d::<u8>(0, 0).expect("px"), 200);
    }
}
