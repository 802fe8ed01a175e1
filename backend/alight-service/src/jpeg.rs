//! The video view's frames: downscaled, annotated with `alight_vision::annotate` (pad outline
//! and centre, its tags, foreign tags, a label with mode, sensor and zoom) and encoded with
//! `alight_vision::encode_jpeg`. Runs on the blocking pool, never on the loop thread.

use crate::pilot::VideoFrame;
use alight_vehicle::PixelFormat;
use alight_vision::FrameDetections;
use opencv::core::Mat;
use opencv::prelude::*;

/// Frames wider than this are scaled down to it, pixels.
pub const MAX_WIDTH: u32 = 640;
/// JPEG quality, 0..=100.
pub const QUALITY: i32 = 75;

/// Annotate and encode `v`.
pub fn encode(v: &VideoFrame) -> Result<Vec<u8>, String> {
    encode_with(v, MAX_WIDTH, QUALITY)
}

/// The frame's first `width * channels` bytes of each row, rows packed.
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

fn encode_with(v: &VideoFrame, max_width: u32, quality: i32) -> Result<Vec<u8>, String> {
    let f = &v.frame;
    if f.width == 0 || f.height == 0 {
        return Err("empty frame".into());
    }
    let cv = |e: opencv::Error| format!("OpenCV: {e}");
    let vision = |e: alight_vision::VisionError| e.to_string();
    let channels = match f.format {
        PixelFormat::Gray8 | PixelFormat::I420 => 1,
        PixelFormat::Bgr8 => 3,
    };
    let bytes = contiguous(v, channels)?;
    let flat = Mat::from_slice(&bytes).map_err(cv)?;
    let src = flat.reshape(channels as i32, f.height as i32).map_err(cv)?;
    let scale = (f64::from(max_width) / f64::from(f.width)).min(1.0);
    let width = ((f64::from(f.width) * scale).round() as u32).max(1);
    let height = ((f64::from(f.height) * scale).round() as u32).max(1);
    let small = src.try_clone().map_err(cv)?;
    let small = alight_vision::image::resize_to(&small, width, height).map_err(vision)?;
    let mut bgr = if channels == 1 {
        alight_vision::image::to_bgr(&small).map_err(vision)?
    } else {
        small
    };
    let none = FrameDetections {
        captured_at: f.captured_at,
        sensor: f.sensor,
        width: f.width,
        height: f.height,
        pad: None,
        foreign: Vec::new(),
        elapsed: std::time::Duration::ZERO,
    };
    let detections = v.detections.as_deref().unwrap_or(&none);
    let label = format!("{}  {} x{:.1}", v.mode, f.sensor, f.zoom);
    alight_vision::image::annotate(&mut bgr, detections, &label).map_err(vision)?;
    alight_vision::image::encode_jpeg(&bgr, quality).map_err(vision)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_core::{GimbalAngles, Mode, Sensor};
    use alight_vehicle::Frame;
    use opencv::core::Vector;
    use opencv::imgcodecs;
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
                stamp: alight_vehicle::FrameStamp::Capture,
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
            detections: None,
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
