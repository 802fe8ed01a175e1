//! Recorded video files (an MP4 from the camera's card, a raw `.h264` clip): their pictures'
//! luma planes, decoded with the same libavcodec as the live view, for `alight calibrate`.
//!
//! Any container libavformat opens and any codec libavcodec decodes is read (the H20T records
//! H.264 or H.265 in MP4). Pictures are taken in presentation order, at most one per `every`
//! of the clip's own time, so that a clip filmed while the target is moved gives distinct
//! views rather than hundreds of near-copies.

use crate::video::{Picture, VideoError};
use ffmpeg_next as ff;
use std::path::Path;
use std::time::Duration;

/// One picture of a recording: its luma plane, `width * height` bytes, rows contiguous.
#[derive(Debug, Clone, PartialEq)]
pub struct LumaFrame {
    /// Presentation time from the start of the clip.
    pub at: Duration,
    pub width: u32,
    pub height: u32,
    pub luma: Vec<u8>,
}

/// What a read went through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadSummary {
    /// Pictures the decoder produced.
    pub decoded: usize,
    /// Pictures handed to the caller.
    pub kept: usize,
}

/// Decodes the best video stream of `path` and calls `out` with the pictures at least `every`
/// apart in presentation time (the first picture is always kept; `every` of zero keeps all).
pub fn read_luma(
    path: &Path,
    every: Duration,
    out: &mut dyn FnMut(LumaFrame),
) -> Result<ReadSummary, VideoError> {
    let file = || path.display().to_string();
    let fail = |reason: String| VideoError::File {
        file: file(),
        reason,
    };
    ff::init()?;
    ff::util::log::set_level(ff::util::log::Level::Fatal);
    let mut input = ff::format::input(path).map_err(|e| fail(format!("cannot open: {e}")))?;
    let (index, time_base, rate, parameters) = {
        let stream = input
            .streams()
            .best(ff::media::Type::Video)
            .ok_or_else(|| fail("no video stream".into()))?;
        (
            stream.index(),
            stream.time_base(),
            stream.avg_frame_rate(),
            stream.parameters(),
        )
    };
    let mut decoder = ff::codec::Context::from_parameters(parameters)
        .and_then(|c| c.decoder().video())
        .map_err(|e| fail(format!("no decoder for its video stream: {e}")))?;
    let seconds_per_tick = if time_base.denominator() != 0 {
        f64::from(time_base.numerator()) / f64::from(time_base.denominator())
    } else {
        0.0
    };
    // Pictures without a timestamp are placed by the stream's frame rate.
    let frame_s = if rate.numerator() > 0 && rate.denominator() > 0 {
        f64::from(rate.denominator()) / f64::from(rate.numerator())
    } else {
        1.0 / 30.0
    };
    let mut reader = Reader {
        frame: ff::frame::Video::empty(),
        every_s: every.as_secs_f64(),
        seconds_per_tick,
        frame_s,
        start: None,
        next_s: f64::NEG_INFINITY,
        summary: ReadSummary {
            decoded: 0,
            kept: 0,
        },
    };
    for (stream, packet) in input.packets() {
        if stream.index() != index {
            continue;
        }
        // A damaged packet is skipped; the decoder resumes at the next decodable one.
        if decoder.send_packet(&packet).is_ok() {
            reader.drain(&mut decoder, out);
        }
    }
    if decoder.send_eof().is_ok() {
        reader.drain(&mut decoder, out);
    }
    if reader.summary.decoded == 0 {
        return Err(fail("no picture could be decoded".into()));
    }
    Ok(reader.summary)
}

struct Reader {
    frame: ff::frame::Video,
    every_s: f64,
    seconds_per_tick: f64,
    frame_s: f64,
    /// The first picture's timestamp, ticks.
    start: Option<i64>,
    /// The earliest presentation time of the next picture to keep, s.
    next_s: f64,
    summary: ReadSummary,
}

impl Reader {
    fn drain(&mut self, decoder: &mut ff::decoder::Video, out: &mut dyn FnMut(LumaFrame)) {
        while decoder.receive_frame(&mut self.frame).is_ok() {
            let n = self.summary.decoded;
            self.summary.decoded += 1;
            let at_s = match self.frame.timestamp() {
                Some(ts) => {
                    let start = *self.start.get_or_insert(ts);
                    (ts - start) as f64 * self.seconds_per_tick
                }
                None => n as f64 * self.frame_s,
            };
            if at_s < self.next_s {
                continue;
            }
            let Some(picture) = Picture::of(&self.frame) else {
                continue;
            };
            let (width, height) = (picture.width(), picture.height());
            let (_, mut luma) = picture.to_bytes();
            luma.truncate(width as usize * height as usize);
            self.next_s = at_s + self.every_s;
            self.summary.kept += 1;
            out(LumaFrame {
                at: Duration::from_secs_f64(at_s.max(0.0)),
                width,
                height,
                luma,
            });
        }
    }
}
