//! The live view: H.264 bytes from the PSDK decoded with FFmpeg's libavcodec on a thread of
//! their own, the newest frame kept in a single-slot mailbox.
//!
//! - The PSDK's callback hands over an Annex-B byte stream in arbitrary chunks; the H.264 parser
//!   (`av_parser_parse2`) cuts it into access units.
//! - The H20T sends a gradual-decoder-refresh stream with no IDR frames. libavcodec drops frames
//!   until it sees a keyframe or a recovery point unless told otherwise: the decoder is opened
//!   with `AV_CODEC_FLAG_OUTPUT_CORRUPT` and `AV_CODEC_FLAG2_SHOW_ALL`, so frames come out from
//!   the first decodable slice on (partly grey until the refresh has swept the picture).
//! - Resolution changes (1920x1080 zoom/wide <-> 640x512 IR) arrive as a new SPS; libavcodec
//!   reconfigures itself and every output frame carries its own size.
//! - The callback never blocks the SDK: chunks go into a bounded channel with `try_send`; if the
//!   decoder falls that far behind, chunks are dropped (the refresh repairs the picture).
//! - Frames are repacked into contiguous I420 (`stride == width`); any other YUV layout is
//!   delivered as its luma plane in `Gray8`.

use alight_core::Sensor;
use alight_vehicle::PixelFormat;
use ffmpeg_next as ff;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Chunks buffered between the SDK callback and the decoder thread.
const CHANNEL_CHUNKS: usize = 256;

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("libavcodec has no H.264 decoder (install libavcodec59 / libavcodec-dev)")]
    NoDecoder,
    #[error("libavcodec: {0}")]
    Codec(#[from] ff::Error),
    #[error("libavcodec has no libx264 encoder (needed only for synthetic test streams)")]
    NoEncoder,
    #[error("the H.264 parser could not be created")]
    NoParser,
    #[error("the decoder thread could not start: {0}")]
    Thread(String),
    #[error("{file}: {reason}")]
    File { file: String, reason: String },
}

/// One decoded picture, before the vehicle adds gimbal and zoom.
#[derive(Debug, Clone)]
pub struct DecodedFrame {
    /// Arrival time of the bytes that completed the picture, on the loop's clock.
    pub captured_at: Duration,
    /// The stream source when those bytes arrived.
    pub sensor: Sensor,
    pub width: u32,
    pub height: u32,
    pub stride: usize,
    pub format: PixelFormat,
    pub data: Arc<Vec<u8>>,
}

/// A synchronous H.264 Annex-B decoder: bytes in, pictures out.
pub struct H264Decoder {
    decoder: ff::decoder::Video,
    parser: *mut ff::ffi::AVCodecParserContext,
    frame: ff::frame::Video,
}

// SAFETY: the parser context is owned by this struct and only used through &mut self; FFmpeg
// contexts may move between threads (they are not used concurrently).
unsafe impl Send for H264Decoder {}

impl Drop for H264Decoder {
    fn drop(&mut self) {
        // SAFETY: created by av_parser_init in new(), closed once.
        unsafe { ff::ffi::av_parser_close(self.parser) };
    }
}

impl H264Decoder {
    /// A decoder that outputs every picture, keyframe or not (what the H20T's stream needs).
    pub fn new() -> Result<H264Decoder, VideoError> {
        Self::open(true)
    }

    /// `gdr_tolerant = false` is libavcodec's default behaviour, kept for the test that shows
    /// why the flags are needed.
    fn open(gdr_tolerant: bool) -> Result<H264Decoder, VideoError> {
        ff::init()?;
        ff::util::log::set_level(ff::util::log::Level::Fatal);
        let codec = ff::decoder::find(ff::codec::Id::H264).ok_or(VideoError::NoDecoder)?;
        let mut context = ff::codec::Context::new_with_codec(codec);
        if gdr_tolerant {
            context.set_flags(ff::codec::Flags::OUTPUT_CORRUPT | ff::codec::Flags::LOW_DELAY);
            // SAFETY: setting a plain field of the context before it is opened.
            unsafe {
                (*context.as_mut_ptr()).flags2 |= ff::ffi::AV_CODEC_FLAG2_SHOW_ALL;
            }
        } else {
            context.set_flags(ff::codec::Flags::LOW_DELAY);
            // SAFETY: as above.
            unsafe {
                (*context.as_mut_ptr()).flags &= !(ff::ffi::AV_CODEC_FLAG_OUTPUT_CORRUPT as i32);
            }
        }
        let decoder = context.decoder().open_as(codec)?.video()?;
        // SAFETY: plain constructor; null checked.
        let parser =
            unsafe { ff::ffi::av_parser_init(ff::ffi::AVCodecID::AV_CODEC_ID_H264 as i32) };
        if parser.is_null() {
            return Err(VideoError::NoParser);
        }
        Ok(H264Decoder {
            decoder,
            parser,
            frame: ff::frame::Video::empty(),
        })
    }

    /// Feeds bytes of the stream; calls `out` for every picture completed by them. Corrupt data
    /// is skipped (the decoder recovers at the next decodable slice), never an error.
    pub fn decode(&mut self, mut bytes: &[u8], out: &mut dyn FnMut(Picture<'_>)) {
        while !bytes.is_empty() {
            let mut au: *mut u8 = std::ptr::null_mut();
            let mut au_len: i32 = 0;
            let len = i32::try_from(bytes.len()).unwrap_or(i32::MAX);
            // SAFETY: parser and codec context are live; `bytes` is readable for `len` bytes;
            // the parser returns a pointer into its own buffer valid until the next call.
            let used = unsafe {
                ff::ffi::av_parser_parse2(
                    self.parser,
                    self.decoder.as_mut_ptr(),
                    &mut au,
                    &mut au_len,
                    bytes.as_ptr(),
                    len,
                    ff::ffi::AV_NOPTS_VALUE,
                    ff::ffi::AV_NOPTS_VALUE,
                    0,
                )
            };
            if used < 0 {
                return;
            }
            bytes = &bytes[(used as usize).min(bytes.len())..];
            if au_len > 0 && !au.is_null() {
                // SAFETY: the parser's output buffer holds `au_len` bytes.
                let unit = unsafe { std::slice::from_raw_parts(au, au_len as usize) };
                self.decode_unit(unit, out);
            }
            if used == 0 && au_len == 0 {
                break;
            }
        }
    }

    fn decode_unit(&mut self, unit: &[u8], out: &mut dyn FnMut(Picture<'_>)) {
        let packet = ff::Packet::copy(unit);
        if self.decoder.send_packet(&packet).is_err() {
            // Broken data: drop it, keep decoding what follows.
            return;
        }
        while self.decoder.receive_frame(&mut self.frame).is_ok() {
            if let Some(p) = Picture::of(&self.frame) {
                out(p);
            }
        }
    }
}

/// A decoded picture borrowed from the decoder.
pub struct Picture<'a> {
    frame: &'a ff::frame::Video,
}

impl<'a> Picture<'a> {
    pub(crate) fn of(frame: &'a ff::frame::Video) -> Option<Picture<'a>> {
        (frame.width() > 0 && frame.height() > 0 && frame.planes() > 0).then_some(Picture { frame })
    }

    pub fn width(&self) -> u32 {
        self.frame.width()
    }

    pub fn height(&self) -> u32 {
        self.frame.height()
    }

    /// Contiguous I420 for 4:2:0 input, otherwise the luma plane as Gray8.
    pub fn to_bytes(&self) -> (PixelFormat, Vec<u8>) {
        let (w, h) = (self.width() as usize, self.height() as usize);
        let planar_420 = matches!(
            self.frame.format(),
            ff::format::Pixel::YUV420P | ff::format::Pixel::YUVJ420P
        ) && self.frame.planes() >= 3;
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let mut out = Vec::with_capacity(if planar_420 {
            w * h + 2 * cw * ch
        } else {
            w * h
        });
        let mut copy_plane = |plane: usize, pw: usize, ph: usize| {
            let stride = self.frame.stride(plane);
            let data = self.frame.data(plane);
            for row in 0..ph {
                let start = row * stride;
                match data.get(start..start + pw) {
                    Some(line) => out.extend_from_slice(line),
                    None => out.resize(out.len() + pw, 128),
                }
            }
        };
        copy_plane(0, w, h);
        if planar_420 {
            copy_plane(1, cw, ch);
            copy_plane(2, cw, ch);
            (PixelFormat::I420, out)
        } else {
            (PixelFormat::Gray8, out)
        }
    }
}

/// The newest decoded frame, overwritten by each new one (never a queue).
#[derive(Default)]
pub struct Mailbox {
    slot: Mutex<Option<DecodedFrame>>,
}

impl Mailbox {
    pub fn put(&self, frame: DecodedFrame) {
        *self.slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(frame);
    }

    pub fn take(&self) -> Option<DecodedFrame> {
        self.slot.lock().unwrap_or_else(|e| e.into_inner()).take()
    }
}

struct Chunk {
    arrived_at: Duration,
    sensor: Sensor,
    bytes: Vec<u8>,
}

/// The decoder thread with its input channel and output mailbox.
pub struct VideoPipeline {
    input: Option<SyncSender<Chunk>>,
    mailbox: Arc<Mailbox>,
    thread: Option<JoinHandle<()>>,
    dropped: Arc<std::sync::atomic::AtomicU64>,
}

/// The sending side, cloned into the SDK callback's shared state.
#[derive(Clone)]
pub struct VideoInput {
    tx: SyncSender<Chunk>,
    dropped: Arc<std::sync::atomic::AtomicU64>,
}

impl VideoInput {
    /// Hands bytes to the decoder thread without blocking; `false` if they were dropped.
    pub fn push(&self, arrived_at: Duration, sensor: Sensor, bytes: &[u8]) -> bool {
        let chunk = Chunk {
            arrived_at,
            sensor,
            bytes: bytes.to_vec(),
        };
        match self.tx.try_send(chunk) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                false
            }
        }
    }
}

impl VideoPipeline {
    /// Opens the decoder and starts its thread.
    pub fn start() -> Result<VideoPipeline, VideoError> {
        let decoder = H264Decoder::new()?;
        let (tx, rx) = sync_channel::<Chunk>(CHANNEL_CHUNKS);
        let mailbox = Arc::new(Mailbox::default());
        let out = Arc::clone(&mailbox);
        let thread = std::thread::Builder::new()
            .name("alight-h264".into())
            .spawn(move || decode_loop(decoder, rx, &out))
            .map_err(|e| VideoError::Thread(e.to_string()))?;
        Ok(VideoPipeline {
            input: Some(tx),
            mailbox,
            thread: Some(thread),
            dropped: Arc::default(),
        })
    }

    pub fn input(&self) -> Option<VideoInput> {
        self.input.as_ref().map(|tx| VideoInput {
            tx: tx.clone(),
            dropped: Arc::clone(&self.dropped),
        })
    }

    /// The newest frame not taken before.
    pub fn latest(&self) -> Option<DecodedFrame> {
        self.mailbox.take()
    }

    /// Chunks dropped because the decoder was behind.
    pub fn dropped_chunks(&self) -> u64 {
        self.dropped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Stops the thread once every sender (this one and the callbacks') is gone.
    pub fn stop(&mut self) {
        self.input = None;
    }
}

impl Drop for VideoPipeline {
    fn drop(&mut self) {
        self.input = None;
        if let Some(t) = self.thread.take() {
            // Other senders (a VideoInput still held by the SDK's shared state) may keep the
            // thread alive; it then ends when they go. Only join when it already finished.
            if t.is_finished() {
                let _ = t.join();
            }
        }
    }
}

fn decode_loop(mut decoder: H264Decoder, rx: Receiver<Chunk>, out: &Mailbox) {
    while let Ok(chunk) = rx.recv() {
        let (arrived_at, sensor) = (chunk.arrived_at, chunk.sensor);
        decoder.decode(&chunk.bytes, &mut |p| {
            let (format, data) = p.to_bytes();
            out.put(DecodedFrame {
                captured_at: arrived_at,
                sensor,
                width: p.width(),
                height: p.height(),
                stride: p.width() as usize,
                format,
                data: Arc::new(data),
            });
        });
    }
}

/// Synthetic H.264 streams shaped like the H20T's, for tests, benchmarks and dry runs (e.g.
/// feeding the `fake-psdk` live view). Needs libavcodec with libx264 (Debian's has it).
pub mod synthetic {
    use super::{ff, VideoError};

    /// Encodes `frames` pictures of a moving pattern with libx264 as a gradual-decoder-refresh
    /// stream (periodic intra refresh, no IDR after the first picture), Annex-B, one packet per
    /// picture.
    pub fn encode_gdr_stream(
        width: u32,
        height: u32,
        frames: usize,
    ) -> Result<Vec<Vec<u8>>, VideoError> {
        ff::init()?;
        ff::util::log::set_level(ff::util::log::Level::Fatal);
        let codec = ff::encoder::find_by_name("libx264").ok_or(VideoError::NoEncoder)?;
        let mut enc = ff::codec::Context::new_with_codec(codec)
            .encoder()
            .video()?;
        enc.set_width(width);
        enc.set_height(height);
        enc.set_format(ff::format::Pixel::YUV420P);
        enc.set_time_base((1, 30));
        enc.set_frame_rate(Some((30, 1)));
        enc.set_max_b_frames(0);
        let mut opts = ff::Dictionary::new();
        opts.set("preset", "ultrafast");
        opts.set("tune", "zerolatency");
        opts.set(
            "x264-params",
            "intra-refresh=1:keyint=10:repeat-headers=1:scenecut=0",
        );
        let mut enc = enc.open_as_with(codec, opts)?;
        let mut packets = Vec::new();
        let mut pic = ff::frame::Video::new(ff::format::Pixel::YUV420P, width, height);
        let drain = |enc: &mut ff::encoder::Video, packets: &mut Vec<Vec<u8>>| {
            let mut p = ff::Packet::empty();
            while enc.receive_packet(&mut p).is_ok() {
                packets.push(p.data().map(<[u8]>::to_vec).unwrap_or_default());
            }
        };
        for i in 0..frames {
            for plane in 0..3 {
                let stride = pic.stride(plane);
                let (pw, ph) = if plane == 0 {
                    (width as usize, height as usize)
                } else {
                    (width as usize / 2, height as usize / 2)
                };
                let data = pic.data_mut(plane);
                for y in 0..ph {
                    for x in 0..pw {
                        data[y * stride + x] = if plane == 0 {
                            ((x + y + 4 * i) % 256) as u8
                        } else {
                            128
                        };
                    }
                }
            }
            pic.set_pts(Some(i as i64));
            enc.send_frame(&pic)?;
            drain(&mut enc, &mut packets);
        }
        enc.send_eof()?;
        drain(&mut enc, &mut packets);
        Ok(packets)
    }

    /// `packets` of [`encode_gdr_stream`] as a receiver tuning in mid-stream gets them: from
    /// the first picture after the fifth that repeats SPS/PPS (recovery-point pictures carry
    /// them), with no IDR and no recovery-point SEI, so nothing tells the decoder where a clean
    /// picture begins, as with the H20T's stream. `None` if no picture repeats SPS.
    pub fn joined_mid_stream(packets: &[Vec<u8>]) -> Option<Vec<Vec<u8>>> {
        let start = (5..packets.len()).find(|&i| nal_types(&packets[i]).contains(&7))?;
        Some(
            packets[start..]
                .iter()
                .map(|p| strip_nals(p, &[5, 6]))
                .collect(),
        )
    }

    /// NAL unit types in an Annex-B buffer.
    pub fn nal_types(data: &[u8]) -> Vec<u8> {
        let mut types = Vec::new();
        let mut i = 0;
        while i + 3 < data.len() {
            if data[i] == 0 && data[i + 1] == 0 && data[i + 2] == 1 {
                types.push(data[i + 3] & 0x1F);
                i += 3;
            }
            i += 1;
        }
        types
    }

    /// Rewrites an Annex-B stream without the NAL unit types in `drop`.
    pub fn strip_nals(data: &[u8], drop: &[u8]) -> Vec<u8> {
        let mut starts = Vec::new();
        let mut i = 0;
        while i + 3 <= data.len() {
            if data[i] == 0 && data[i + 1] == 0 && data[i + 2] == 1 {
                starts.push(i + 3);
                i += 3;
            } else {
                i += 1;
            }
        }
        let mut out = Vec::with_capacity(data.len());
        for (k, &start) in starts.iter().enumerate() {
            let mut end = starts.get(k + 1).map_or(data.len(), |&n| n - 3);
            while end > start && data[end - 1] == 0 {
                end -= 1;
            }
            if start < end && !drop.contains(&(data[start] & 0x1F)) {
                out.extend_from_slice(&[0, 0, 0, 1]);
                out.extend_from_slice(&data[start..end]);
            }
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::synthetic::nal_types;
    use super::*;

    pub fn encode_gdr_stream(width: u32, height: u32, frames: usize) -> Vec<Vec<u8>> {
        super::synthetic::encode_gdr_stream(width, height, frames).expect("libx264 encodes")
    }

    fn decode_all(packets: &[Vec<u8>], chunk: usize) -> Vec<(u32, u32)> {
        decode_with(H264Decoder::new().expect("decoder"), packets, chunk)
    }

    fn decode_with(mut d: H264Decoder, packets: &[Vec<u8>], chunk: usize) -> Vec<(u32, u32)> {
        let mut sizes = Vec::new();
        let stream: Vec<u8> = packets.concat();
        for piece in stream.chunks(chunk) {
            d.decode(piece, &mut |p| sizes.push((p.width(), p.height())));
        }
        sizes
    }

    #[test]
    fn gdr_stream_from_mid_stream_decodes_without_any_idr() {
        let packets = encode_gdr_stream(320, 240, 40);
        assert!(
            nal_types(&packets[0]).contains(&5),
            "the encoder starts with one IDR"
        );
        let idr_after_first = packets[1..].iter().any(|p| nal_types(p).contains(&5));
        assert!(
            !idr_after_first,
            "intra refresh: no IDR after the first picture"
        );
        // Join mid-stream like a receiver tuning in, no IDR and no recovery-point SEI.
        let tail = super::synthetic::joined_mid_stream(&packets).expect("repeated SPS");
        assert!(tail
            .iter()
            .all(|p| !nal_types(p).contains(&5) && !nal_types(p).contains(&6)));
        // Odd chunk size: the parser must reassemble access units across callback boundaries.
        let sizes = decode_all(&tail, 1000);
        assert!(
            sizes.len() + 2 >= tail.len(),
            "{} pictures from {} packets",
            sizes.len(),
            tail.len()
        );
        // libavcodec's defaults would wait for a keyframe that never comes.
        let strict = decode_with(H264Decoder::open(false).expect("decoder"), &tail, 1000);
        assert!(
            strict.is_empty(),
            "{} pictures without the flags",
            strict.len()
        );
        assert!(sizes.iter().all(|&s| s == (320, 240)));
    }

    #[test]
    fn resolution_change_is_followed() {
        let mut packets = encode_gdr_stream(1920, 1080, 4);
        packets.extend(encode_gdr_stream(640, 512, 4));
        packets.extend(encode_gdr_stream(1920, 1080, 4));
        let sizes = decode_all(&packets, 4096);
        let mut runs: Vec<(u32, u32)> = Vec::new();
        for s in sizes {
            if runs.last() != Some(&s) {
                runs.push(s);
            }
        }
        assert_eq!(runs, vec![(1920, 1080), (640, 512), (1920, 1080)]);
    }

    #[test]
    fn pictures_are_contiguous_i420() {
        let packets = encode_gdr_stream(64, 48, 3);
        let mut d = H264Decoder::new().expect("decoder");
        let mut got = Vec::new();
        d.decode(&packets.concat(), &mut |p| got.push(p.to_bytes()));
        // The parser holds the last access unit until the next one starts; a final empty call
        // is not needed in streaming use, where bytes keep coming.
        assert!(!got.is_empty());
        let (format, data) = &got[0];
        assert_eq!(*format, PixelFormat::I420);
        assert_eq!(data.len(), 64 * 48 + 2 * 32 * 24);
    }

    #[test]
    fn garbage_is_skipped_not_fatal() {
        let mut d = H264Decoder::new().expect("decoder");
        let mut n = 0;
        let junk: Vec<u8> = (0..5000u32).map(|i| (i * 7919 % 251) as u8).collect();
        d.decode(&junk, &mut |_| n += 1);
        let packets = encode_gdr_stream(64, 48, 6);
        d.decode(&packets.concat(), &mut |_| n += 1);
        assert!(n > 0, "decoding resumes after garbage");
    }

    #[test]
    fn mailbox_keeps_only_the_newest_frame() {
        let m = Mailbox::default();
        let frame = |t: u64| DecodedFrame {
            captured_at: Duration::from_millis(t),
            sensor: Sensor::Zoom,
            width: 2,
            height: 2,
            stride: 2,
            format: PixelFormat::Gray8,
            data: Arc::new(vec![0; 4]),
        };
        m.put(frame(1));
        m.put(frame(2));
        m.put(frame(3));
        assert_eq!(
            m.take().map(|f| f.captured_at),
            Some(Duration::from_millis(3))
        );
        assert!(m.take().is_none(), "stale frames are gone, not queued");
    }

    #[test]
    fn pipeline_decodes_on_its_own_thread_and_hands_over_the_newest() {
        let pipeline = VideoPipeline::start().expect("pipeline");
        let input = pipeline.input().expect("input");
        let packets = encode_gdr_stream(160, 128, 12);
        for (i, p) in packets.iter().enumerate() {
            assert!(input.push(Duration::from_millis(i as u64 * 33), Sensor::Ir, p));
        }
        let mut last = None;
        for _ in 0..2000 {
            if let Some(f) = pipeline.latest() {
                let done = f.captured_at >= Duration::from_millis(33 * (packets.len() as u64 - 2));
                last = Some(f);
                if done {
                    break;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let f = last.expect("frames arrive");
        assert_eq!((f.width, f.height, f.sensor), (160, 128, Sensor::Ir));
        assert_eq!(f.data.len(), 160 * 128 + 2 * 80 * 64);
        assert_eq!(pipeline.dropped_chunks(), 0);
    }
}
