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

use alight_core::{GimbalAngles, Sensor};
use alight_psdk::video::{DecodedFrame, VideoError, VideoInput, VideoPipeline};
use alight_vehicle::{Frame, FrameStamp};
use ffmpeg_next as ff;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The validated `[video]` table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VideoConfig {
    /// What libavformat opens: `rtsp://192.168.144.25:8554/main.264`, `udp://0.0.0.0:5600`.
    pub url: String,
    /// No packet for this long: the stream is opened again.
    pub silence: Duration,
}

/// The reader and decoder of one stream.
pub struct VideoStream {
    pipeline: VideoPipeline,
    stop: Arc<AtomicBool>,
    reader: Option<JoinHandle<()>>,
    frames: Arc<AtomicU64>,
}

impl VideoStream {
    /// Starts the decoder and the reader; returns at once (the stream is opened on the reader's
    /// thread). `clock` stamps arrivals on the loop's clock.
    pub fn start(
        config: &VideoConfig,
        sensor: Sensor,
        clock: crate::Clock,
    ) -> Result<VideoStream, VideoError> {
        let pipeline = VideoPipeline::start()?;
        let input = pipeline
            .input()
            .ok_or_else(|| VideoError::Thread("the decoder has no input".into()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let frames = Arc::new(AtomicU64::new(0));
        let reader = {
            let (config, stop, frames) = (config.clone(), stop.clone(), frames.clone());
            std::thread::Builder::new()
                .name("mavlink-video".into())
                .spawn(move || read_loop(&config, sensor, &clock, &input, stop, &frames))
                .map_err(|e| VideoError::Thread(e.to_string()))?
        };
        Ok(VideoStream {
            pipeline,
            stop,
            reader: Some(reader),
            frames,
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
        self.frames.load(Ordering::Relaxed)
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

fn read_loop(
    config: &VideoConfig,
    sensor: Sensor,
    clock: &crate::Clock,
    input: &VideoInput,
    stop: Arc<AtomicBool>,
    packets: &AtomicU64,
) {
    if let Err(e) = ff::init() {
        tracing::error!(error = %e, "libavformat would not start: no video");
        return;
    }
    // Read by the interrupt callback: the newest packet's arrival, ms since `epoch`.
    let epoch = Instant::now();
    let last = Arc::new(AtomicU64::new(0));
    let mut logged_failure = false;
    while !stop.load(Ordering::SeqCst) {
        last.store(epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
        let interrupt = {
            let last = last.clone();
            let silence = config.silence.as_millis() as u64;
            let stop = stop.clone();
            move || {
                stop.load(Ordering::SeqCst)
                    || (epoch.elapsed().as_millis() as u64)
                        .saturating_sub(last.load(Ordering::SeqCst))
                        > silence
            }
        };
        let mut context = match ff::format::input_with_interrupt(&config.url, interrupt) {
            Ok(c) => c,
            Err(e) => {
                if !logged_failure && !stop.load(Ordering::SeqCst) {
                    tracing::warn!(url = %config.url, error = %e, "video stream would not open; trying again");
                    logged_failure = true;
                }
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
        };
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
            input.push(clock(), sensor, &extra);
        }
        tracing::info!(url = %config.url, "video stream open");
        logged_failure = false;
        // Not `Input::packets()`: it retries every error but the end of the stream forever,
        // the interrupt's AVERROR_EXIT included, so it never ends on stop or silence.
        let silence_ms = config.silence.as_millis() as u64;
        let mut packet = ff::Packet::empty();
        loop {
            match packet.read(&mut context) {
                Ok(()) => {
                    if packet.stream() != index {
                        continue;
                    }
                    last.store(epoch.elapsed().as_millis() as u64, Ordering::SeqCst);
                    if let Some(data) = packet.data() {
                        input.push(clock(), sensor, data);
                        packets.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(ff::Error::Eof | ff::Error::Exit) => break,
                // A damaged packet: the next one may be whole.
                Err(_) => {
                    let quiet = (epoch.elapsed().as_millis() as u64)
                        .saturating_sub(last.load(Ordering::SeqCst));
                    if stop.load(Ordering::SeqCst) || quiet > silence_ms {
                        break;
                    }
                }
            }
        }
        if !stop.load(Ordering::SeqCst) {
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

    #[test]
    fn an_h264_stream_over_udp_becomes_frames_stamped_on_arrival() {
        let port = free_port();
        let config = VideoConfig {
            url: format!("udp://127.0.0.1:{port}"),
            silence: Duration::from_secs(3),
        };
        let epoch = Instant::now();
        let clock: crate::Clock = Arc::new(move || epoch.elapsed());
        let stream = VideoStream::start(&config, Sensor::Zoom, clock.clone()).unwrap();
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

    #[test]
    fn a_silent_stream_lets_go_on_drop() {
        let port = free_port();
        let config = VideoConfig {
            url: format!("udp://127.0.0.1:{port}"),
            silence: Duration::from_secs(60),
        };
        let epoch = Instant::now();
        let stream =
            VideoStream::start(&config, Sensor::Ir, Arc::new(move || epoch.elapsed())).unwrap();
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
