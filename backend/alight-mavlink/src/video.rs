//! The camera's video: an H.264 stream (RTSP, UDP, MPEG-TS over UDP: whatever libavformat
//! opens from a URL) read on a thread of its own and decoded by alight's H.264 pipeline (the
//! PSDK backend's, shared with the simulator), the newest frame kept.
//!
//! A MAVLink camera's stream carries no capture time alight can trust, so frames are stamped at
//! arrival ([`FrameStamp::Arrival`]) with the gimbal and zoom of the newest telemetry; the loop
//! estimates the capture as the arrival less `liveview_latency_ms` and looks the gimbal up then,
//! as for DJI's live view.
//!
//! The stream is opened again whenever it ends or goes silent for `silence_s`, so a camera that
//! restarts, or starts after alight, is picked up. A libavformat interrupt callback ends every
//! blocking open and read on stop and on silence.
//!
//! Opening probes briefly ([`PROBE_BYTES`], [`ANALYZE_DURATION`]) and keeps nothing it read
//! while probing (`AVFMT_FLAG_NOBUFFER`). libavformat's defaults probe up to 5 s of stream and
//! wait for a decoded picture to learn the pixel format, which a stream without keyframes (the
//! H20T's kind: intra refresh, no IDR) joined mid-stream never gives: the open then lasted until
//! the silence interrupt ended it, the first read was interrupted at once, and the stream was
//! opened again, every `silence_s`, each time handing over the seconds buffered while probing
//! in one burst, stamped as arriving together. What the stream is (H.264, its size, SPS and
//! PPS) the decoder learns from the packets themselves.

use alight_core::{GimbalAngles, Sensor};
use alight_psdk::video::{DecodedFrame, VideoError, VideoInput, VideoPipeline};
use alight_vehicle::{Frame, FrameStamp};
use ffmpeg_next as ff;
use std::ffi::{c_int, c_void, CString};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most bytes libavformat reads to tell what the stream is before the first packet is read.
pub const PROBE_BYTES: i64 = 1 << 20;
/// Most stream time libavformat reads to tell what the stream is (its `max_analyze_duration`,
/// 5 s by default).
pub const ANALYZE_DURATION: Duration = Duration::from_millis(500);

/// The validated `[video]` table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VideoConfig {
    /// The camera's streams: the one of `camera.sensor` first, then, on a camera that streams
    /// each sensor separately, the others'.
    pub streams: Vec<StreamConfig>,
    /// No packet for this long: the stream is opened again.
    pub silence: Duration,
}

impl VideoConfig {
    /// The stream that shows `sensor`, if the camera has one.
    pub fn stream(&self, sensor: Sensor) -> Option<&StreamConfig> {
        self.streams.iter().find(|s| s.sensor == sensor)
    }
}

/// One sensor's stream.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StreamConfig {
    pub sensor: Sensor,
    /// Its id in the camera protocol (VIDEO_STREAM_INFORMATION, MAV_CMD_VIDEO_START_STREAMING).
    pub stream_id: u8,
    /// What libavformat opens: `rtsp://192.168.144.25:8554/main.264`, `udp://0.0.0.0:5600`.
    pub url: String,
}

/// The reader and decoder of one stream.
pub struct VideoStream {
    pipeline: VideoPipeline,
    stop: Arc<AtomicBool>,
    reader: Option<JoinHandle<()>>,
    counts: Arc<Counts>,
}

/// What the reader thread did, for tests and diagnostics.
#[derive(Debug, Default)]
struct Counts {
    packets: AtomicU64,
    opens: AtomicU64,
}

impl VideoStream {
    /// Starts the decoder and the reader; returns at once (the stream is opened on the reader's
    /// thread). `clock` stamps arrivals on the loop's clock.
    pub fn start(
        stream: &StreamConfig,
        silence: Duration,
        clock: crate::Clock,
    ) -> Result<VideoStream, VideoError> {
        let pipeline = VideoPipeline::start()?;
        let input = pipeline
            .input()
            .ok_or_else(|| VideoError::Thread("the decoder has no input".into()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let counts = Arc::new(Counts::default());
        let reader = {
            let (stream, stop, counts) = (stream.clone(), stop.clone(), counts.clone());
            std::thread::Builder::new()
                .name("mavlink-video".into())
                .spawn(move || read_loop(&stream, silence, &clock, &input, stop, &counts))
                .map_err(|e| VideoError::Thread(e.to_string()))?
        };
        Ok(VideoStream {
            pipeline,
            stop,
            reader: Some(reader),
            counts,
        })
    }

    /// The newest decoded frame not taken before, with the pointing and zoom given.
    pub fn latest(&self, gimbal: GimbalAngles, zoom: f64) -> Option<Frame> {
        let DecodedFrame {
            captured_at,
            sensor,
            width,
            height,
            stride,
            format,
            data,
        } = self.pipeline.latest()?;
        Some(Frame {
            captured_at,
            stamp: FrameStamp::Arrival,
            sensor,
            zoom: if sensor == Sensor::Zoom { zoom } else { 1.0 },
            gimbal,
            width,
            height,
            stride,
            format,
            data,
        })
    }

    /// Packets handed to the decoder so far.
    pub fn packets(&self) -> u64 {
        self.counts.packets.load(Ordering::Relaxed)
    }

    /// Times the stream was opened: 1 while it flows, one more after each end or silence.
    pub fn opens(&self) -> u64 {
        self.counts.opens.load(Ordering::Relaxed)
    }
}

impl Drop for VideoStream {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.reader.take() {
            let _ = t.join();
        }
    }
}

/// When libavformat's blocking calls give up: on stop, and after `silence` without a packet.
/// Read by [`interrupt`] on libavformat's side, touched by the reader on each packet.
struct Watch {
    stop: Arc<AtomicBool>,
    epoch: Instant,
    silence: Duration,
    /// The newest sign of life (an open begun, a packet read), since `epoch`, ms.
    alive_ms: AtomicU64,
}

impl Watch {
    fn touch(&self) {
        self.alive_ms
            .store(self.epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
    }

    fn quiet(&self) -> Duration {
        let alive = Duration::from_millis(self.alive_ms.load(Ordering::SeqCst));
        self.epoch.elapsed().saturating_sub(alive)
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    fn interrupted(&self) -> bool {
        self.stopped() || self.quiet() > self.silence
    }
}

/// libavformat's interrupt callback: `opaque` is the reader's [`Watch`].
extern "C" fn interrupt(opaque: *mut c_void) -> c_int {
    // SAFETY: `opaque` is the `Watch` given in `open`, which outlives every context opened
    // with it (the reader drops each context before the watch); only read through `&`.
    let watch = unsafe { &*(opaque as *const Watch) };
    c_int::from(watch.interrupted())
}

/// Opens `url` with the watch's interrupt, probing briefly and buffering nothing (module doc).
fn open(url: &CString, watch: &Watch) -> Result<ff::format::context::Input, ff::Error> {
    // SAFETY: the context is allocated here and either handed to `Input` (which closes it) or
    // freed by libavformat on a failed open / closed here on a failed probe; the interrupt's
    // opaque pointer is the watch, alive for as long as the context (see `interrupt`).
    unsafe {
        let mut ctx = ff::ffi::avformat_alloc_context();
        if ctx.is_null() {
            return Err(ff::Error::Other {
                errno: ff::util::error::ENOMEM,
            });
        }
        (*ctx).interrupt_callback = ff::ffi::AVIOInterruptCB {
            callback: Some(interrupt),
            opaque: watch as *const Watch as *mut c_void,
        };
        (*ctx).probesize = PROBE_BYTES;
        (*ctx).max_analyze_duration = ANALYZE_DURATION.as_micros() as i64;
        (*ctx).flags |= ff::ffi::AVFMT_FLAG_NOBUFFER;
        let opened = ff::ffi::avformat_open_input(
            &mut ctx,
            url.as_ptr(),
            std::ptr::null(),
            std::ptr::null_mut(),
        );
        if opened != 0 {
            // avformat_open_input freed the context.
            return Err(ff::Error::from(opened));
        }
        let probed = ff::ffi::avformat_find_stream_info(ctx, std::ptr::null_mut());
        if probed < 0 {
            ff::ffi::avformat_close_input(&mut ctx);
            return Err(ff::Error::from(probed));
        }
        Ok(ff::format::context::Input::wrap(ctx))
    }
}

fn read_loop(
    config: &StreamConfig,
    silence: Duration,
    clock: &crate::Clock,
    input: &VideoInput,
    stop: Arc<AtomicBool>,
    counts: &Counts,
) {
    if let Err(e) = ff::init() {
        tracing::error!(error = %e, "libavformat would not start: no video");
        return;
    }
    let Ok(url) = CString::new(config.url.as_str()) else {
        tracing::error!(url = %config.url, "the video URL holds a NUL byte: no video");
        return;
    };
    // Declared before any context, so it outlives them all (the interrupt reads it).
    let watch = Watch {
        stop,
        epoch: Instant::now(),
        silence,
        alive_ms: AtomicU64::new(0),
    };
    let mut logged_failure = false;
    while !watch.stopped() {
        watch.touch();
        let mut context = match open(&url, &watch) {
            Ok(c) => c,
            Err(e) => {
                if !logged_failure && !watch.stopped() {
                    tracing::warn!(url = %config.url, error = %e, "video stream would not open; trying again");
                    logged_failure = true;
                }
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
        };
        // Silence counts from here: the open's probing is not the stream going quiet.
        watch.touch();
        counts.opens.fetch_add(1, Ordering::Relaxed);
        let Some(stream) = context.streams().best(ff::media::Type::Video) else {
            tracing::warn!(url = %config.url, "no video in the stream; trying again");
            drop(context);
            std::thread::sleep(Duration::from_millis(500));
            continue;
        };
        let index = stream.index();
        let parameters = stream.parameters();
        if parameters.id() != ff::codec::Id::H264 {
            tracing::error!(url = %config.url, codec = ?parameters.id(), "the video is not H.264: no frames");
            return;
        }
        // SPS and PPS that RTSP carries out of band (the SDP): libavformat gives them as Annex-B
        // extradata; the decoder needs them before the first slice.
        // SAFETY: reading the codec parameters' extradata pointer and size, owned by `context`.
        let extradata = unsafe {
            let p = parameters.as_ptr();
            let (data, size) = ((*p).extradata, (*p).extradata_size);
            (!data.is_null() && size > 0)
                .then(|| std::slice::from_raw_parts(data, size as usize).to_vec())
        };
        if let Some(extra) = extradata {
            input.push(clock(), config.sensor, &extra);
        }
        tracing::info!(url = %config.url, "video stream open");
        logged_failure = false;
        // Not `Input::packets()`: it retries every error but the end of the stream forever,
        // the interrupt's AVERROR_EXIT included, so it never ends on stop or silence.
        let mut packet = ff::Packet::empty();
        loop {
            match packet.read(&mut context) {
                Ok(()) => {
                    if packet.stream() != index {
                        continue;
                    }
                    watch.touch();
                    if watch.stopped() {
                        break;
                    }
                    if let Some(data) = packet.data() {
                        input.push(clock(), config.sensor, data);
                        counts.packets.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(ff::Error::Eof | ff::Error::Exit) => break,
                // A damaged packet: the next one may be whole.
                Err(_) => {
                    if watch.interrupted() {
                        break;
                    }
                }
            }
        }
        if !watch.stopped() {
            tracing::warn!(url = %config.url, "video stream ended or went silent; opening it again");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_psdk::video::synthetic::encode_gdr_stream;
    use alight_vehicle::PixelFormat;
    use std::net::UdpSocket;

    /// A free port for the stream (bound, read, let go).
    fn free_port() -> u16 {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.local_addr().unwrap().port()
    }

    /// A UDP stream of `sensor` on the loopback `port`.
    fn on_port(sensor: Sensor, port: u16) -> StreamConfig {
        StreamConfig {
            sensor,
            stream_id: 1,
            url: format!("udp://127.0.0.1:{port}"),
        }
    }

    #[test]
    fn an_h264_stream_over_udp_becomes_frames_stamped_on_arrival() {
        let port = free_port();
        let epoch = Instant::now();
        let clock: crate::Clock = Arc::new(move || epoch.elapsed());
        let stream = VideoStream::start(
            &on_port(Sensor::Zoom, port),
            Duration::from_secs(3),
            clock.clone(),
        )
        .unwrap();
        let packets = encode_gdr_stream(320, 240, 30).unwrap();
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        let gimbal = GimbalAngles::from_dji(-30.0, 5.0);
        let deadline = Instant::now() + Duration::from_secs(30);
        let frame = 'sent: loop {
            // The stream again and again, as a camera sends it, until a frame comes out.
            for p in &packets {
                sender.send_to(p, ("127.0.0.1", port)).unwrap();
                std::thread::sleep(Duration::from_millis(10));
                if let Some(f) = stream.latest(gimbal, 12.0) {
                    break 'sent f;
                }
            }
            assert!(
                Instant::now() < deadline,
                "no frame from the UDP stream ({} packets read)",
                stream.packets()
            );
        };
        assert_eq!((frame.width, frame.height), (320, 240));
        assert_eq!(frame.stamp, FrameStamp::Arrival);
        assert_eq!(frame.format, PixelFormat::I420);
        assert_eq!(
            (frame.sensor, frame.zoom, frame.gimbal),
            (Sensor::Zoom, 12.0, gimbal)
        );
        assert!(frame.captured_at <= clock());
        assert!(frame.gray_plane().is_some());
        drop(stream);
    }

    /// A receiver tuning in to a stream without keyframes (intra refresh, no IDR, no
    /// recovery-point SEI, as the H20T sends): the first frame comes within a probe's time, the
    /// stream opens once and its frames come as they are sent. With libavformat's default
    /// probing the open lasted until the silence interrupt ended it.
    #[test]
    fn a_stream_without_keyframes_opens_once_and_flows() {
        use alight_psdk::video::synthetic::joined_mid_stream;
        let port = free_port();
        let silence = Duration::from_secs(3);
        let epoch = Instant::now();
        let clock: crate::Clock = Arc::new(move || epoch.elapsed());
        let stream = VideoStream::start(&on_port(Sensor::Ir, port), silence, clock).unwrap();
        let packets = encode_gdr_stream(320, 240, 60).unwrap();
        let tail = joined_mid_stream(&packets).expect("repeated SPS");
        let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
        let gimbal = GimbalAngles::from_dji(-90.0, 0.0);
        // Two silences' worth of stream at 30 frames a second, the frames taken as they come.
        let until = Instant::now() + 2 * silence;
        let sent_from = epoch.elapsed();
        let mut arrivals = Vec::new();
        for p in tail.iter().cycle() {
            sender.send_to(p, ("127.0.0.1", port)).unwrap();
            std::thread::sleep(Duration::from_millis(33));
            if let Some(f) = stream.latest(gimbal, 1.0) {
                arrivals.push(f.captured_at);
            }
            if Instant::now() >= until {
                break;
            }
        }
        assert_eq!(
            stream.opens(),
            1,
            "opened again while the stream flowed ({} frames taken)",
            arrivals.len()
        );
        let first = arrivals
            .first()
            .expect("frames from the stream")
            .saturating_sub(sent_from);
        assert!(
            first < silence / 2,
            "the first frame {first:?} after the stream began (probing {ANALYZE_DURATION:?})"
        );
        let longest_gap = arrivals
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]))
            .max()
            .unwrap_or_default();
        assert!(
            longest_gap < silence / 2,
            "frames in bursts: {longest_gap:?} between two of {}",
            arrivals.len()
        );
        drop(stream);
    }

    #[test]
    fn a_silent_stream_lets_go_on_drop() {
        let port = free_port();
        let epoch = Instant::now();
        let stream = VideoStream::start(
            &on_port(Sensor::Ir, port),
            Duration::from_secs(60),
            Arc::new(move || epoch.elapsed()),
        )
        .unwrap();
        // Dropped while libavformat waits for the first datagram: the interrupt ends the wait.
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            drop(stream);
            let _ = tx.send(());
        });
        rx.recv_timeout(Duration::from_secs(20))
            .expect("the reader thread ended");
    }
}
