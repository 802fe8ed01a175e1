//! The live view as the aircraft delivers it: frames captured from the world, delivered a
//! link latency later, optionally through H.264, and stamped the way the PSDK backend stamps
//! them (`alight_psdk::vehicle`, `latest_frame`).
//!
//! What the PSDK backend does, and so what `stamping = "arrival"` copies:
//! - `captured_at` is the ARRIVAL time of the bytes that completed the picture
//!   (`alight_psdk::video::DecodedFrame::captured_at`), not the capture time;
//! - `gimbal` is the gimbal of the NEWEST telemetry read before the frame is fetched (no
//!   telemetry yet: the frame is dropped);
//! - `sensor` is the stream source when the bytes arrived; `zoom` is the zoom lens' factor at
//!   arrival when that sensor is the zoom sensor, else 1;
//! - pixels are what libavcodec decoded: contiguous I420 (`stride == width`).
//!
//! Frames are not rendered ahead: [`LiveView::record`] keeps, per simulator tick, the inputs a
//! frame depends on ([`Capture`]: camera pose, sensor, zoom, ground height, pad, heat,
//! visibility), and a frame is rendered only when it is fetched, from the capture that was
//! current at its capture instant (arrival minus this frame's latency). Frames nobody fetches
//! cost nothing.
//!
//! H.264 ([`H264Link`]): the rendered frame is encoded with libx264 (single thread, fixed
//! settings, so deterministic) and decoded with the PSDK backend's own decoder
//! (`alight_psdk::video::H264Decoder`). Only fetched frames are encoded, so the encoder sees a
//! stream at the detector's pace, not at the camera's frame rate; its rate control is still
//! told the camera's frame rate, so each encoded frame gets the budget `bitrate / frame rate`
//! of a real stream frame (a one-frame VBV). The approximation: consecutive encoded frames lie
//! farther apart in time than on the real stream, so inter prediction has more to code and
//! artefacts are, if anything, stronger than on the aircraft; the intra refresh sweeps over
//! `refresh_frames` ENCODED frames.

use crate::pose::CameraPose;
use crate::render::{HeatReflection, PadView};
use crate::scenario::Conditions;
use alight_config::{ConfigError, ErrorKind};
use alight_core::{GimbalAngles, Sensor};
use alight_psdk::video::{H264Decoder, VideoError};
use alight_vehicle::{FrameStamp, PixelFormat};
use ffmpeg_next as ff;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Realistic capture-to-arrival latency, s. An ESTIMATE: searching DJI's PSDK live-view pages
/// (developer.dji.com payload-sdk-tutorial, function-set/advanced-function/liveview) found no
/// latency figure for the M300/M350 or for OcuSync/O3; 0.25 s is the "few hundred ms" the
/// aircraft is known to show, to be replaced by a measurement on the aircraft.
pub const REALISTIC_LATENCY_S: f64 = 0.25;
/// Realistic latency jitter (half-width of a uniform spread), s. An estimate.
pub const REALISTIC_JITTER_S: f64 = 0.03;
/// Realistic live-view bitrate, Mbit/s. An ESTIMATE: DJI does not publish the bitrate of the
/// PSDK live view; 4 Mbit/s is a typical 1080p30 low-latency link stream.
pub const REALISTIC_BITRATE_MBPS: f64 = 4.0;
/// Realistic intra-refresh period, frames: the H20T sends a gradual-decoder-refresh stream
/// (SPEC §2); the period is an estimate (one second at 30 fps).
pub const REALISTIC_REFRESH_FRAMES: u32 = 30;

/// Raw `[liveview]`: every key optional; unset keys take the conditions' defaults.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLiveView {
    /// Mean capture-to-arrival latency, s, [0, 2].
    pub latency_s: Option<f64>,
    /// Half-width of the uniform latency jitter, s, [0, latency_s].
    pub jitter_s: Option<f64>,
    /// Whether frames pass through H.264.
    pub h264: Option<bool>,
    /// H.264 bitrate, Mbit/s, [0.1, 100].
    pub bitrate_mbps: Option<f64>,
    /// Intra-refresh period (GOP), frames, [1, 600].
    pub refresh_frames: Option<u32>,
    /// How delivered frames are stamped: `capture` (the simulator's old kindness: capture time,
    /// gimbal and zoom at capture) or `arrival` (as the PSDK backend: arrival time, gimbal of
    /// the newest telemetry, sensor and zoom at arrival).
    pub stamping: Option<FrameStamp>,
}

/// H.264 settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct H264Spec {
    pub bitrate_bps: u64,
    pub refresh_frames: u32,
}

/// Validated `[liveview]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveViewSpec {
    pub latency: Duration,
    pub jitter: Duration,
    pub h264: Option<H264Spec>,
    pub stamping: FrameStamp,
}

impl LiveViewSpec {
    /// Whether frames are rendered at the fetch, from the world now, as before the model.
    pub fn is_pass_through(&self) -> bool {
        self.latency.is_zero()
            && self.jitter.is_zero()
            && self.h264.is_none()
            && self.stamping == FrameStamp::Capture
    }

    /// The longest capture-to-arrival delay.
    pub fn max_delay(&self) -> Duration {
        self.latency + self.jitter
    }
}

impl RawLiveView {
    /// Validate against the defaults of `conditions`; errors name `file` and the key.
    pub fn validate(
        &self,
        file: &Path,
        conditions: Conditions,
    ) -> Result<LiveViewSpec, ConfigError> {
        let realistic = conditions == Conditions::Realistic;
        let err = |key: &str, reason: String| {
            ConfigError::new(
                ErrorKind::OutOfRange,
                PathBuf::from(file),
                format!("liveview.{key}"),
                reason,
            )
        };
        let range = |key: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(v)
            } else {
                Err(err(key, format!("{v} {unit} is outside [{lo}, {hi}]")))
            }
        };
        let default = |ideal: f64, real: f64| if realistic { real } else { ideal };
        let latency_s = range(
            "latency_s",
            self.latency_s.unwrap_or(default(0.0, REALISTIC_LATENCY_S)),
            0.0,
            2.0,
            "s",
        )?;
        let jitter_s = range(
            "jitter_s",
            self.jitter_s.unwrap_or(default(0.0, REALISTIC_JITTER_S)),
            0.0,
            2.0,
            "s",
        )?;
        if jitter_s > latency_s {
            return Err(err(
                "jitter_s",
                format!("{jitter_s} s is more than latency_s {latency_s} s (a frame cannot arrive before its capture)"),
            ));
        }
        let bitrate = range(
            "bitrate_mbps",
            self.bitrate_mbps.unwrap_or(REALISTIC_BITRATE_MBPS),
            0.1,
            100.0,
            "Mbit/s",
        )?;
        let refresh = self.refresh_frames.unwrap_or(REALISTIC_REFRESH_FRAMES);
        if !(1..=600).contains(&refresh) {
            return Err(err(
                "refresh_frames",
                format!("{refresh} frames is outside [1, 600]"),
            ));
        }
        let h264 = self.h264.unwrap_or(realistic).then_some(H264Spec {
            bitrate_bps: (bitrate * 1e6).round() as u64,
            refresh_frames: refresh,
        });
        let stamping = self.stamping.unwrap_or(if realistic {
            FrameStamp::Arrival
        } else {
            FrameStamp::Capture
        });
        Ok(LiveViewSpec {
            latency: Duration::from_secs_f64(latency_s),
            jitter: Duration::from_secs_f64(jitter_s),
            h264,
            stamping,
        })
    }
}

/// Everything a frame depends on at one instant (the renderer's inputs besides the fixed
/// scenario settings).
#[derive(Debug, Clone, Copy)]
pub struct Capture {
    pub pose: CameraPose,
    /// The world's true camera of the streaming sensor at its zoom.
    pub camera: crate::optics::Intrinsics,
    /// The gimbal's angles as it reported them at capture.
    pub gimbal: GimbalAngles,
    pub sensor: Sensor,
    /// Zoom of the streaming sensor (1 for wide and IR).
    pub zoom: f64,
    pub ground_height_m: f64,
    pub pad: PadView,
    pub heat: Option<HeatReflection>,
    /// No frames during a stream switch.
    pub switching: bool,
    /// What the frame effects need: the camera's motion, range, zoom and switch times.
    pub effects: crate::effects::FrameState,
}

/// The history of captures and the per-frame latency draw.
pub struct LiveView {
    spec: LiveViewSpec,
    history: VecDeque<(Duration, Capture)>,
    rng: ChaCha8Rng,
    last_capture_at: Option<Duration>,
}

impl LiveView {
    pub fn new(spec: LiveViewSpec, seed: u64) -> LiveView {
        LiveView {
            spec,
            history: VecDeque::new(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x6c69_7665_7669_6577),
            last_capture_at: None,
        }
    }

    pub fn spec(&self) -> &LiveViewSpec {
        &self.spec
    }

    /// Record the world at `now` (called once per simulator step, after it). Keeps what a
    /// frame arriving later may still need: every capture newer than `now - max_delay`, and
    /// the one before them.
    pub fn record(&mut self, now: Duration, capture: Capture) {
        self.history.push_back((now, capture));
        let oldest_needed = now.saturating_sub(self.spec.max_delay());
        while self.history.len() > 1 && self.history[1].0 <= oldest_needed {
            self.history.pop_front();
        }
    }

    /// The capture of the frame arriving at `now`: its capture instant is `now` minus this
    /// frame's latency (drawn per frame; never before the previous frame's, the stream is in
    /// order), its content the newest capture recorded at or before that instant. `None` when
    /// the stream has nothing captured that long ago yet.
    pub fn capture_for(&mut self, now: Duration) -> Option<(Duration, Capture)> {
        let jitter = self.spec.jitter.as_secs_f64();
        let delay = if jitter > 0.0 {
            self.spec.latency.as_secs_f64() + self.rng.random_range(-jitter..=jitter)
        } else {
            self.spec.latency.as_secs_f64()
        };
        let at = now.checked_sub(Duration::from_secs_f64(delay.max(0.0)))?;
        let at = self.last_capture_at.map_or(at, |last| at.max(last));
        let (t, c) = self.history.iter().rev().find(|(t, _)| *t <= at).copied()?;
        self.last_capture_at = Some(at);
        Some((t, c))
    }
}

/// H.264 Annex-B access unit delimiter. The PSDK's decoder feeds libavcodec's parser, which
/// hands over an access unit only when the next one begins; on the aircraft the next frame's
/// bytes do that, here a delimiter after each encoded frame does (the H.264 parser ends an
/// access unit at an AUD).
const ACCESS_UNIT_DELIMITER: [u8; 6] = [0, 0, 0, 1, 9, 0xF0];

/// A picture as the PSDK backend's decoder delivers it.
#[derive(Debug, Clone)]
pub struct Decoded {
    pub format: PixelFormat,
    pub data: Vec<u8>,
    pub width: u32,
    pub height: u32,
}

/// libx264 as a camera's encoder: gray frames in, Annex-B access units out (a new stream, with
/// its SPS, whenever the size or the frame rate changes). Gradual decoder refresh, no IDR
/// after the first picture, one frame's bit budget per frame, as the H20T streams.
pub struct H264Encoder {
    spec: H264Spec,
    /// The open encoder with its width, height and frame rate (Hz, rounded).
    encoder: Option<(u32, u32, i32, ff::encoder::Video)>,
    pts: i64,
}

impl H264Encoder {
    pub fn new(spec: H264Spec) -> H264Encoder {
        H264Encoder {
            spec,
            encoder: None,
            pts: 0,
        }
    }

    fn open(&self, width: u32, height: u32, fps: i32) -> Result<ff::encoder::Video, VideoError> {
        ff::init()?;
        let codec = ff::encoder::find_by_name("libx264").ok_or(VideoError::NoEncoder)?;
        let mut enc = ff::codec::Context::new_with_codec(codec)
            .encoder()
            .video()?;
        enc.set_width(width);
        enc.set_height(height);
        enc.set_format(ff::format::Pixel::YUV420P);
        enc.set_time_base((1, fps));
        enc.set_frame_rate(Some((fps, 1)));
        enc.set_max_b_frames(0);
        let bitrate = self.spec.bitrate_bps as usize;
        enc.set_bit_rate(bitrate);
        enc.set_max_bit_rate(bitrate);
        // A one-frame VBV: each frame gets the budget of one frame of the real stream.
        let per_frame = (self.spec.bitrate_bps as f64 / f64::from(fps)).round() as i32;
        // SAFETY: a plain field of the context, set before it is opened.
        unsafe {
            (*enc.as_mut_ptr()).rc_buffer_size = per_frame;
        }
        let mut opts = ff::Dictionary::new();
        opts.set("preset", "ultrafast");
        opts.set("tune", "zerolatency");
        opts.set(
            "x264-params",
            &format!(
                "threads=1:sliced-threads=0:intra-refresh=1:keyint={}:repeat-headers=1:scenecut=0",
                self.spec.refresh_frames
            ),
        );
        Ok(enc.open_as_with(codec, opts)?)
    }

    /// Encodes a gray frame (`width * height` bytes, rows contiguous) of a stream at
    /// `frame_rate_hz`: the access unit's bytes, ending with an access unit delimiter so a
    /// parser downstream completes the picture at once.
    pub fn encode(
        &mut self,
        gray: &[u8],
        width: u32,
        height: u32,
        frame_rate_hz: f64,
    ) -> Result<Vec<u8>, VideoError> {
        let fps = frame_rate_hz.round().clamp(1.0, 240.0) as i32;
        if self
            .encoder
            .as_ref()
            .is_none_or(|(w, h, f, _)| (*w, *h, *f) != (width, height, fps))
        {
            // A new resolution starts a new stream (on the aircraft: a new SPS after a switch).
            self.encoder = Some((width, height, fps, self.open(width, height, fps)?));
        }
        let Some((_, _, _, enc)) = self.encoder.as_mut() else {
            return Ok(Vec::new());
        };
        let mut pic = gray_picture(gray, width, height);
        pic.set_pts(Some(self.pts));
        self.pts += 1;
        enc.send_frame(&pic)?;
        let mut bytes = Vec::new();
        let mut packet = ff::Packet::empty();
        while enc.receive_packet(&mut packet).is_ok() {
            bytes.extend_from_slice(packet.data().unwrap_or_default());
        }
        if !bytes.is_empty() {
            bytes.extend_from_slice(&ACCESS_UNIT_DELIMITER);
        }
        Ok(bytes)
    }
}

/// Encoder (libx264) and the PSDK backend's decoder, one frame in, one frame out.
pub struct H264Link {
    encoder: H264Encoder,
    decoder: H264Decoder,
    /// Bytes of the last encoded frame (for tests and figures).
    pub last_encoded_bytes: usize,
}

impl H264Link {
    pub fn new(spec: H264Spec) -> Result<H264Link, VideoError> {
        Ok(H264Link {
            encoder: H264Encoder::new(spec),
            decoder: H264Decoder::new()?,
            last_encoded_bytes: 0,
        })
    }

    /// Encode a gray frame (as Y, neutral chroma) of a stream at `frame_rate_hz` and decode
    /// it; returns the decoded picture as the PSDK backend delivers it (I420), or `None` if
    /// the decoder produced nothing.
    pub fn round_trip(
        &mut self,
        gray: &[u8],
        width: u32,
        height: u32,
        frame_rate_hz: f64,
    ) -> Result<Option<Decoded>, VideoError> {
        let bytes = self.encoder.encode(gray, width, height, frame_rate_hz)?;
        self.last_encoded_bytes = bytes.len().saturating_sub(ACCESS_UNIT_DELIMITER.len());
        let mut out = None;
        self.decoder.decode(&bytes, &mut |p| {
            let (format, data) = p.to_bytes();
            out = Some(Decoded {
                format,
                data,
                width: p.width(),
                height: p.height(),
            });
        });
        Ok(out)
    }
}

/// A gray frame (`width * height` bytes, rows contiguous) as an encoder's YUV 4:2:0 picture:
/// the gray as luma, neutral chroma.
pub(crate) fn gray_picture(gray: &[u8], width: u32, height: u32) -> ff::frame::Video {
    let mut pic = ff::frame::Video::new(ff::format::Pixel::YUV420P, width, height);
    let (w, h) = (width as usize, height as usize);
    let stride = pic.stride(0);
    let y = pic.data_mut(0);
    for row in 0..h {
        y[row * stride..row * stride + w].copy_from_slice(&gray[row * w..row * w + w]);
    }
    for plane in 1..3 {
        pic.data_mut(plane).fill(128);
    }
    pic
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_conditions_and_file_keys_win() {
        let f = Path::new("s.toml");
        let ideal = RawLiveView::default()
            .validate(f, Conditions::Ideal)
            .unwrap();
        assert!(ideal.is_pass_through(), "{ideal:?}");
        let real = RawLiveView::default()
            .validate(f, Conditions::Realistic)
            .unwrap();
        assert_eq!(real.latency, Duration::from_millis(250));
        assert_eq!(real.stamping, FrameStamp::Arrival);
        assert_eq!(real.h264.map(|h| h.bitrate_bps), Some(4_000_000));
        let raw = RawLiveView {
            h264: Some(false),
            latency_s: Some(0.1),
            ..RawLiveView::default()
        };
        let s = raw.validate(f, Conditions::Realistic).unwrap();
        assert_eq!((s.h264, s.latency), (None, Duration::from_millis(100)));
    }

    #[test]
    fn errors_name_file_key_and_reason() {
        let f = Path::new("s.toml");
        let raw = RawLiveView {
            latency_s: Some(0.1),
            jitter_s: Some(0.2),
            ..RawLiveView::default()
        };
        let e = raw.validate(f, Conditions::Ideal).unwrap_err();
        assert_eq!((e.file.as_path(), e.key.as_str()), (f, "liveview.jitter_s"));
        assert!(e.reason.contains("more than latency_s"), "{e}");
        let raw = RawLiveView {
            bitrate_mbps: Some(0.0),
            ..RawLiveView::default()
        };
        let e = raw.validate(f, Conditions::Realistic).unwrap_err();
        assert_eq!(e.key, "liveview.bitrate_mbps");
    }
}
