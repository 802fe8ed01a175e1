//! When the detector runs, and on which frame.
//!
//! Both runners follow the same rule: the detector takes the newest frame whenever it is free;
//! older frames are dropped, never queued (a queued frame only adds latency).
//! - [`DetectionPacer`] is the lock-step form (simulator runner): the detector runs
//!   synchronously, but its result is delivered `latency` later in simulated time, and it starts
//!   at most `rate_hz` times a second, so a landing sees the same delays as on the aircraft
//!   however fast the host is.
//! - [`DetectionWorker`] is the real-time form (onboard service): a thread owning the detector
//!   takes frames from a single-slot mailbox and publishes results, each stamped with the wall
//!   clock instant its frame was submitted ([`Detected::arrived_at`]).

use crate::detection::{Detected, DetectionError, FrameMeta};
use alight_core::{CameraRig, DetectorSettings, PadLayout};
use alight_vehicle::Frame;
use alight_vision::{Tracker, TrackerSettings, VisionError};
use std::sync::{mpsc, Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A detector built for one pad, producing [`Detected`] results that carry the frame's
/// metadata and the pad's id. It tracks: once the pad is found, the next frame is searched
/// around its predicted position first ([`Tracker`]).
pub struct PadDetector {
    pad_id: String,
    settings: DetectorSettings,
    rig: CameraRig,
    detector: Tracker,
}

impl PadDetector {
    /// A detector for `pad`; `rig` lets the tracker move its region with the gimbal's and
    /// the zoom's change between frames.
    pub fn new(
        pad: &PadLayout,
        settings: &DetectorSettings,
        rig: &CameraRig,
    ) -> Result<Self, VisionError> {
        Ok(PadDetector {
            pad_id: pad.id.clone(),
            settings: *settings,
            rig: rig.clone(),
            detector: Tracker::new(pad, settings, TrackerSettings::default(), Some(rig.clone()))?,
        })
    }

    /// Follow another pad (rebuilds the detector).
    pub fn set_pad(&mut self, pad: &PadLayout) -> Result<(), VisionError> {
        self.detector = Tracker::new(
            pad,
            &self.settings,
            TrackerSettings::default(),
            Some(self.rig.clone()),
        )?;
        self.pad_id = pad.id.clone();
        Ok(())
    }

    pub fn pad_id(&self) -> &str {
        &self.pad_id
    }

    /// Where the last [`PadDetector::run`] searched (for a CPU model).
    pub fn last_searched(&self) -> Option<alight_vision::Searched> {
        self.detector.last_searched()
    }

    /// The whole frame's detector settings.
    pub fn settings(&self) -> &DetectorSettings {
        &self.settings
    }

    /// Run the detector on `frame` (the result's `arrived_at` is left `None`).
    pub fn run(&mut self, frame: &Frame) -> Detected {
        self.run_expecting(frame, None)
    }

    /// Run the detector on `frame`, told where the loop expects the pad in it
    /// ([`crate::ControlLoop::expected_pad_px`]; see [`Tracker::detect_expecting`]).
    pub fn run_expecting(&mut self, frame: &Frame, expected: Option<[f64; 2]>) -> Detected {
        Detected {
            meta: FrameMeta::of(frame),
            pad_id: self.pad_id.clone(),
            result: self
                .detector
                .detect_expecting(frame, expected)
                .map_err(|e| DetectionError::Detector(Arc::new(e))),
            arrived_at: None,
        }
    }
}

/// Lock-step detection scheduling in simulated time.
#[derive(Debug, Clone)]
pub struct DetectionPacer {
    period: Duration,
    latency: Duration,
    /// The detector is busy until then.
    free_at: Duration,
    newest: Option<Frame>,
    in_flight: Option<(Duration, Detected)>,
}

impl DetectionPacer {
    /// At most `rate_hz` detections a second (> 0), each result delivered `latency` after the
    /// detector took its frame.
    pub fn new(rate_hz: f64, latency: Duration) -> Self {
        let period = if rate_hz.is_finite() && rate_hz > 0.0 {
            Duration::from_secs_f64(1.0 / rate_hz)
        } else {
            Duration::ZERO
        };
        DetectionPacer {
            period,
            latency,
            free_at: Duration::ZERO,
            newest: None,
            in_flight: None,
        }
    }

    /// Whether the detector would take a frame at `now` (a runner that renders frames on
    /// demand fetches one only then).
    pub fn is_free(&self, now: Duration) -> bool {
        now >= self.free_at
    }

    /// Offer the newest frame received since the last call (if any). When the detector is free
    /// it runs `detect` on the newest frame now. Returns a result whose delivery time has come.
    pub fn step(
        &mut self,
        now: Duration,
        frame: Option<Frame>,
        detect: impl FnOnce(&Frame) -> Detected,
    ) -> Option<Detected> {
        self.step_costed(now, frame, |f| (detect(f), Duration::ZERO))
    }

    /// [`DetectionPacer::step`] with a detector that also says how long it took in simulated
    /// time (a CPU model): the detector is busy for that long, and its result is delivered
    /// `latency` plus that time after it took the frame. The rate cap still applies.
    pub fn step_costed(
        &mut self,
        now: Duration,
        frame: Option<Frame>,
        detect: impl FnOnce(&Frame) -> (Detected, Duration),
    ) -> Option<Detected> {
        if let Some(f) = frame {
            self.newest = Some(f);
        }
        let delivered = match &self.in_flight {
            Some((ready_at, _)) if *ready_at <= now => self.in_flight.take().map(|(_, d)| d),
            _ => None,
        };
        if self.in_flight.is_none() && now >= self.free_at {
            if let Some(frame) = self.newest.take() {
                let (result, busy) = detect(&frame);
                let ready_at = now + self.latency + busy;
                self.in_flight = Some((ready_at, result));
                self.free_at = ready_at.max(now + self.period);
            }
        }
        // A zero latency delivers in the same step.
        match delivered {
            Some(d) => Some(d),
            None => match &self.in_flight {
                Some((ready_at, _)) if *ready_at <= now => self.in_flight.take().map(|(_, d)| d),
                _ => None,
            },
        }
    }
}

/// Why the detection worker could not start.
#[derive(Debug, thiserror::Error)]
pub enum WorkerError {
    #[error("the detector for pad {pad}: {source}")]
    Detector {
        pad: String,
        #[source]
        source: VisionError,
    },
    #[error("the detection thread could not start: {0}")]
    Spawn(String),
}

#[derive(Default)]
struct Mailbox {
    /// The newest frame not yet taken, when it was submitted, and where the loop expects the
    /// pad in it.
    frame: Option<(Frame, Instant, Option<[f64; 2]>)>,
    pad: Option<PadLayout>,
    result: Option<Detected>,
    stop: bool,
}

struct Shared {
    mailbox: Mutex<Mailbox>,
    /// The worker waits on it for a frame (or a pad, or stop).
    wake: Condvar,
    /// Callers of [`DetectionWorker::wait_for`] wait on it for a result.
    done: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Mailbox> {
        // A poisoned lock only means the other side panicked mid-update; the mailbox holds
        // plain values that are still consistent, so keep going.
        self.mailbox.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Real-time detection: a thread owns the detector and always works on the newest frame.
pub struct DetectionWorker {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl DetectionWorker {
    /// Start the thread with a detector for `pad`. Fails if the detector cannot be built.
    pub fn spawn(
        pad: PadLayout,
        settings: DetectorSettings,
        rig: CameraRig,
    ) -> Result<Self, WorkerError> {
        let shared = Arc::new(Shared {
            mailbox: Mutex::new(Mailbox::default()),
            wake: Condvar::new(),
            done: Condvar::new(),
        });
        let (ready_tx, ready_rx) = mpsc::channel();
        let thread_shared = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("alight-detect".into())
            .spawn(move || {
                // The detector is built on its own thread: it never crosses threads.
                let mut detector = match PadDetector::new(&pad, &settings, &rig) {
                    Ok(d) => {
                        let _ = ready_tx.send(Ok(()));
                        d
                    }
                    Err(source) => {
                        let _ = ready_tx.send(Err(WorkerError::Detector {
                            pad: pad.id.clone(),
                            source,
                        }));
                        return;
                    }
                };
                worker_loop(&thread_shared, &mut detector);
            })
            .map_err(|e| WorkerError::Spawn(e.to_string()))?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(DetectionWorker {
                shared,
                thread: Some(thread),
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => {
                let _ = thread.join();
                Err(WorkerError::Spawn(
                    "the detection thread ended at start".into(),
                ))
            }
        }
    }

    /// Hand the newest frame to the detector; a frame not yet taken is replaced (dropped).
    /// Submit a frame as soon as the vehicle hands it over: this call's instant is its arrival,
    /// carried to the result as [`Detected::arrived_at`]. `expected`: where the loop expects
    /// the pad in it ([`crate::ControlLoop::expected_pad_px`]), if anywhere.
    pub fn submit(&self, frame: Frame, expected: Option<[f64; 2]>) {
        let arrived_at = Instant::now();
        self.shared.lock().frame = Some((frame, arrived_at, expected));
        self.shared.wake.notify_one();
    }

    /// The newest result not returned before, if any.
    pub fn latest(&self) -> Option<Detected> {
        self.shared.lock().result.take()
    }

    /// Wait until the result for the frame captured at `captured_at` (or a newer one) is
    /// ready, but not past `deadline`; then the newest result not returned before, as
    /// [`DetectionWorker::latest`] (an older one, or none, when the deadline came first). A
    /// loop that waits here for the frame it just submitted sends the command computed from
    /// it in the same tick, instead of one period later.
    pub fn wait_for(&self, captured_at: Duration, deadline: Instant) -> Option<Detected> {
        let mut m = self.shared.lock();
        loop {
            let fresh = m
                .result
                .as_ref()
                .is_some_and(|r| r.meta.captured_at >= captured_at);
            let now = Instant::now();
            if fresh || now >= deadline {
                return m.result.take();
            }
            m = self
                .shared
                .done
                .wait_timeout(m, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
    }

    /// Follow another pad from the next frame on. A pending frame is dropped: it would be
    /// searched for the old pad's tags.
    pub fn set_pad(&self, pad: PadLayout) {
        let mut m = self.shared.lock();
        m.pad = Some(pad);
        m.frame = None;
        drop(m);
        self.shared.wake.notify_one();
    }
}

impl Drop for DetectionWorker {
    fn drop(&mut self) {
        self.shared.lock().stop = true;
        self.shared.wake.notify_one();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn worker_loop(shared: &Shared, detector: &mut PadDetector) {
    // Set when the detector for a newly selected pad could not be built: every frame then
    // yields that error for the new pad, so the loop (which follows the new pad) shows a fault.
    let mut broken: Option<(String, DetectionError)> = None;
    loop {
        let (frame, pad) = {
            let mut m = shared.lock();
            while !m.stop && m.frame.is_none() && m.pad.is_none() {
                m = shared.wake.wait(m).unwrap_or_else(|e| e.into_inner());
            }
            if m.stop {
                return;
            }
            (m.frame.take(), m.pad.take())
        };
        if let Some(pad) = pad {
            broken = match detector.set_pad(&pad) {
                Ok(()) => None,
                Err(e) => Some((
                    pad.id.clone(),
                    DetectionError::PadDetector {
                        pad: pad.id.clone(),
                        source: Arc::new(e),
                    },
                )),
            };
        }
        if let Some((frame, arrived_at, expected)) = frame {
            let mut detected = match &broken {
                None => detector.run_expecting(&frame, expected),
                Some((pad_id, error)) => Detected {
                    meta: FrameMeta::of(&frame),
                    pad_id: pad_id.clone(),
                    result: Err(error.clone()),
                    arrived_at: None,
                },
            };
            detected.arrived_at = Some(arrived_at);
            shared.lock().result = Some(detected);
            shared.done.notify_all();
        }
    }
}
