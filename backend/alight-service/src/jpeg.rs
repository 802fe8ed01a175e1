//! The video view's frames: downscaled, annotated (pad outline and centre, image centre, mode)
//! and JPEG-encoded with OpenCV. Runs on the blocking pool, never on the loop thread.

use crate::pilot::VideoFrame;
use alight_vehicle::PixelFormat;
use opencv::core::{Mat, Point, Scalar, Size, Vector};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc};

/// Frames wider than this are scaled down to it, pixels.
pub const MAX_WIDTH: u32 = 640;
/// JPEG quality, 0..=100.
pub const QUALITY: i32 = 75;

/// Annotate and encode `v`.
pub fn encode(v: &VideoFrame) -> Result<Vec<u8>, String> {
    encode_with(v, MAX_WIDTH, QUALITY).map_err(|e| e.to_string())
}

fn contiguous(v: &VideoFrame, channels: usize) -> Result<Vec<u8>, String> {
    let f = &v.frame;
    let row = f.width as usize * channels;
    let rows = f.height as usize;
    if f.stride < row || f.data.len() < f.stride * rows.saturating_sub(1) + row {
        return Err(format!(
            "frame {}x{} stride {} has only {} bytes",
            f.width,
            f.height,
            f.stride,
            f.data.len()
        ));
    }
    let mut out = Vec::with_capacity(row * rows);
    for r in 0..rows {
        out.extend_from_slice(&f.data[r * f.stride..r * f.stride + row]);
    }
    Ok(out)
}

fn encode_with(v: &VideoFrame, max_width: u32, quality: i32) -> Result<Vec<u8>, EncodeError> {
    let f = &v.frame;
    if f.width == 0 || f.height == 0 {
        return Err(EncodeError::Frame("empty frame".into()));
    }
    let (channels, conversion) = match f.format {
        PixelFormat::Gray8 | PixelFormat::I420 => (1, Some(imgproc::COLOR_GRAY2BGR)),
        PixelFormat::Bgr8 => (3, None),
    };
    let bytes = contiguous(v, channels).map_err(EncodeError::Frame)?;
    let flat = Mat::from_slice(&bytes)?;
    let src = flat.reshape(channels as i32, f.height as i32)?;
    let scale = (f64::from(max_width) / f64::from(f.width)).min(1.0);
    let size = Size::new(
        ((f64::from(f.width) * scale).round() as i32).max(1),
        ((f64::from(f.height) * scale).round() as i32).max(1),
    );
    let mut small = Mat::default();
    imgproc::resize(&src, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA)?;
    let mut img = match conversion {
        Some(code) => {
            let mut bgr = Mat::default();
            imgproc::cvt_color_def(&small, &mut bgr, code)?;
            bgr
        }
        None => small,
    };
    let px = |p: [f64; 2]| Point::new((p[0] * scale).round() as i32, (p[1] * scale).round() as i32);
    // Image centre: the aim point.
    let c = Point::new(size.width / 2, size.height / 2);
    let white = Scalar::new(255.0, 255.0, 255.0, 0.0);
    for (a, b) in [
        (Point::new(c.x - 12, c.y), Point::new(c.x + 12, c.y)),
        (Point::new(c.x, c.y - 12), Point::new(c.x, c.y + 12)),
    ] {
        imgproc::line(&mut img, a, b, white, 1, imgproc::LINE_8, 0)?;
    }
    if let Some(pad) = &v.pad {
        let green = Scalar::new(0.0, 220.0, 0.0, 0.0);
        let outline: Vector<Point> = pad.corners_px.iter().map(|p| px(*p)).collect();
        let mut polys: Vector<Vector<Point>> = Vector::new();
        polys.push(outline);
        imgproc::polylines(&mut img, &polys, true, green, 2, imgproc::LINE_AA, 0)?;
        imgproc::circle(
            &mut img,
            px(pad.center_px),
            4,
            green,
            -1,
            imgproc::LINE_AA,
            0,
        )?;
    }
    let label = format!("{}  {} x{:.1}", v.mode, f.sensor, f.zoom);
    for (color, thickness) in [(Scalar::new(0.0, 0.0, 0.0, 0.0), 3), (white, 1)] {
        imgproc::put_text(
            &mut img,
            &label,
            Point::new(8, 22),
            imgproc::FONT_HERSHEY_SIMPLEX,
            0.6,
            color,
            thickness,
            imgproc::LINE_AA,
            false,
        )?;
    }
    let mut out: Vector<u8> = Vector::new();
    let params: Vector<i32> = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    if !imgcodecs::imencode(".jpg", &img, &mut out, &params)? {
        return Err(EncodeError::Frame(
            "the JPEG encoder refused the frame".into(),
        ));
    }
    Ok(out.to_vec())
}

#[derive(Debug, thiserror::Error)]
enum EncodeError {
    #[error("{0}")]
    Frame(String),
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::PadOverlay;
    use alight_core::{GimbalAngles, Mode, Sensor};
    use alight_vehicle::Frame;
    use std::sync::Arc;
    use std::time::Duration;

    fn frame(width: u32, height: u32, stride: usize, format: PixelFormat) -> VideoFrame {
        let channels = if format == PixelFormat::Bgr8 { 3 } else { 1 };
        let data: Vec<u8> = (0..stride * height as usize * channels)
            .map(|i| (i % 251) as u8)
            .collect();
        VideoFrame {
            frame: Frame {
                captured_at: Duration::ZERO,
                sensor: Sensor::Zoom,
                zoom: 2.0,
                gimbal: GimbalAngles::DOWN,
                width,
                height,
                stride: stride * channels,
                format,
                data: Arc::new(data),
            },
            mode: Mode::Approach,
            pad: Some(PadOverlay {
                center_px: [960.0, 540.0],
                corners_px: [
                    [900.0, 480.0],
                    [1020.0, 480.0],
                    [1020.0, 600.0],
                    [900.0, 600.0],
                ],
            }),
        }
    }

    fn jpeg_size(jpeg: &[u8]) -> (i32, i32) {
        let buf = Vector::<u8>::from_slice(jpeg);
        let img = imgcodecs::imdecode(&buf, imgcodecs::IMREAD_COLOR).expect("decodes");
        (img.cols(), img.rows())
    }

    #[test]
    fn gray_frames_are_downscaled_annotated_jpegs() {
        let jpeg = encode(&frame(1920, 1080, 1920, PixelFormat::Gray8)).expect("encodes");
        assert_eq!(&jpeg[..2], &[0xff, 0xd8], "JPEG start of image");
        assert_eq!(jpeg_size(&jpeg), (640, 360));
    }

    #[test]
    fn strided_and_colour_frames_encode() {
        let jpeg = encode(&frame(320, 240, 400, PixelFormat::Bgr8)).expect("encodes");
        assert_eq!(jpeg_size(&jpeg), (320, 240), "small frames keep their size");
        let i420 = encode(&frame(640, 512, 640, PixelFormat::I420)).expect("encodes");
        assert_eq!(jpeg_size(&i420), (640, 512));
    }

    #[test]
    fn truncated_frames_are_errors_not_panics() {
        let mut v = frame(64, 64, 64, PixelFormat::Gray8);
        v.frame.data = Arc::new(vec![0; 100]);
        assert!(encode(&v).is_err());
        v.frame.width = 0;
        assert!(encode(&v).is_err());
    }
}
