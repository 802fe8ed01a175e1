//! A recording of rendered views as the camera's own recording would hold them: H.264 in a
//! container chosen by the file's extension (`.mp4`, `.mkv`, raw `.h264`), each view held for a
//! while as a user holds the target still in front of the gimbal. `alight calibrate` reads it
//! back through libavformat and libavcodec like a clip from the aircraft's card.

use crate::SimError;
use ffmpeg_next as ff;
use opencv::core::{Mat, CV_8UC1};
use opencv::prelude::*;
use std::path::Path;

/// How the clip is recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipSpec {
    /// Pictures per second.
    pub frame_rate_hz: u32,
    /// Pictures each view is held for.
    pub hold_frames: u32,
    /// libx264's constant rate factor: 0 lossless, 18 visually lossless; a camera's recording
    /// at 60 Mbit/s of 1080p is about 12.
    pub crf: u32,
}

impl Default for ClipSpec {
    fn default() -> Self {
        ClipSpec {
            frame_rate_hz: 5,
            hold_frames: 5,
            crf: 12,
        }
    }
}

/// Writes `views` (8-bit gray, all of one size) to `path`.
pub fn write_clip(path: &Path, views: &[Mat], spec: ClipSpec) -> Result<(), SimError> {
    let fail = |reason: String| SimError::Clip {
        file: path.display().to_string(),
        reason,
    };
    let ff_fail = |what: &str, e: ff::Error| fail(format!("{what}: {e}"));
    let first = views
        .first()
        .ok_or_else(|| fail("no views to record".into()))?;
    let (w, h) = (first.cols(), first.rows());
    if views
        .iter()
        .any(|v| v.typ() != CV_8UC1 || (v.cols(), v.rows()) != (w, h))
    {
        return Err(fail("views must be 8-bit gray and of one size".into()));
    }
    let fps = i32::try_from(spec.frame_rate_hz.max(1)).unwrap_or(30);
    ff::init().map_err(|e| ff_fail("FFmpeg", e))?;
    // libx264's statistics on stderr are not the caller's business.
    ff::util::log::set_level(ff::util::log::Level::Fatal);
    let mut out = ff::format::output(path).map_err(|e| ff_fail("cannot create", e))?;
    let global_header = out
        .format()
        .flags()
        .contains(ff::format::Flags::GLOBAL_HEADER);
    let codec = ff::encoder::find_by_name("libx264")
        .ok_or_else(|| fail("libavcodec has no libx264 encoder".into()))?;
    let mut encoder = ff::codec::Context::new_with_codec(codec)
        .encoder()
        .video()
        .map_err(|e| ff_fail("encoder", e))?;
    encoder.set_width(w as u32);
    encoder.set_height(h as u32);
    encoder.set_format(ff::format::Pixel::YUV420P);
    encoder.set_time_base((1, fps));
    encoder.set_frame_rate(Some((fps, 1)));
    if global_header {
        encoder.set_flags(ff::codec::Flags::GLOBAL_HEADER);
    }
    let mut opts = ff::Dictionary::new();
    opts.set("preset", "veryfast");
    opts.set("crf", &spec.crf.to_string());
    opts.set("x264-params", "threads=1");
    let mut encoder = encoder
        .open_as_with(codec, opts)
        .map_err(|e| ff_fail("libx264", e))?;
    let stream_index = {
        let mut stream = out.add_stream(codec).map_err(|e| ff_fail("stream", e))?;
        stream.set_parameters(&encoder);
        stream.set_time_base((1, fps));
        stream.index()
    };
    out.write_header().map_err(|e| ff_fail("header", e))?;
    let muxed_time_base = out
        .stream(stream_index)
        .map(|s| s.time_base())
        .ok_or_else(|| fail("the stream vanished".into()))?;
    let mut packet = ff::Packet::empty();
    let mut write_ready = |encoder: &mut ff::encoder::Video,
                           out: &mut ff::format::context::Output|
     -> Result<(), SimError> {
        while encoder.receive_packet(&mut packet).is_ok() {
            packet.set_stream(stream_index);
            // One picture long: MP4 gives a sample without a duration none, and drops it.
            packet.set_duration(1);
            packet.rescale_ts((1, fps), muxed_time_base);
            packet
                .write_interleaved(out)
                .map_err(|e| ff_fail("write", e))?;
        }
        Ok(())
    };
    let mut pts = 0i64;
    for view in views {
        let owned;
        let view = if view.is_continuous() {
            view
        } else {
            owned = view.try_clone()?;
            &owned
        };
        let mut picture = crate::liveview::gray_picture(view.data_bytes()?, w as u32, h as u32);
        for _ in 0..spec.hold_frames.max(1) {
            picture.set_pts(Some(pts));
            pts += 1;
            encoder
                .send_frame(&picture)
                .map_err(|e| ff_fail("encode", e))?;
            write_ready(&mut encoder, &mut out)?;
        }
    }
    encoder.send_eof().map_err(|e| ff_fail("encode", e))?;
    write_ready(&mut encoder, &mut out)?;
    out.write_trailer().map_err(|e| ff_fail("trailer", e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_psdk::recording::read_luma;
    use std::time::Duration;

    /// A gray ramp whose phase tells the views apart.
    fn view(phase: u8) -> Mat {
        let (w, h) = (160usize, 96usize);
        let bytes: Vec<u8> = (0..w * h)
            .map(|i| ((i % w) as u8).wrapping_mul(3).wrapping_add(phase) / 2 + 40)
            .collect();
        Mat::from_slice(&bytes)
            .and_then(|m| m.reshape(1, h as i32).and_then(|m| m.try_clone()))
            .expect("view")
    }

    #[test]
    fn a_recorded_clip_reads_back_one_picture_per_held_view() {
        let dir = std::env::temp_dir().join(format!("alight-clip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let views = [view(0), view(60), view(120)];
        for name in ["clip.mkv", "clip.h264", "clip.mp4"] {
            let path = dir.join(name);
            write_clip(&path, &views, ClipSpec::default()).expect("written");
            let mut got = Vec::new();
            let summary =
                read_luma(&path, Duration::from_secs(1), &mut |f| got.push(f)).expect("read");
            assert_eq!((summary.decoded, summary.kept), (15, 3), "{name}");
            for (i, (f, v)) in got.iter().zip(&views).enumerate() {
                assert_eq!((f.width, f.height), (160, 96), "{name}");
                let want = v.data_bytes().expect("bytes");
                let err = f
                    .luma
                    .iter()
                    .zip(want)
                    .map(|(a, b)| f64::from(a.abs_diff(*b)))
                    .sum::<f64>()
                    / want.len() as f64;
                assert!(err < 2.0, "{name} view {i}: mean error {err}");
                assert!(
                    (f.at.as_secs_f64() - i as f64).abs() < 0.05,
                    "{name} view {i} at {:?}",
                    f.at
                );
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        // Not a video: a clear error naming the file.
        let e = read_luma(
            Path::new("/nonexistent/clip.mp4"),
            Duration::ZERO,
            &mut |_| {},
        )
        .expect_err("no file");
        assert!(e.to_string().contains("/nonexistent/clip.mp4"), "{e}");
    }
}
