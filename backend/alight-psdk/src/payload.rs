//! The payload worker: every gimbal, zoom and live-view call, on a thread of its own.
//!
//! DJI's library blocks in these calls: a speed-mode `DjiGimbalManager_Rotate` for its whole
//! `time` (it loops `time*1000/50` times, sleeping up to 50 ms), `DjiLiveview_StopH264Stream`
//! for 500 ms, and `DjiLiveview_StartH264Stream` calls Stop first; gimbal resets and camera
//! requests wait for the payload's reply. On the control loop's thread any of them would stop
//! the joystick stream. So the loop only posts commands into a mailbox and returns at once; the
//! worker carries them out in order, the newest command of each kind winning (a gimbal rate not
//! yet sent is replaced by the next, never queued behind it).
//!
//! - A gimbal speed command lasts `speed_command_s` on the aircraft and is renewed by the
//!   worker while it is the current command, so a stopped worker (or process) stops the gimbal
//!   within that time.
//! - A gimbal speed rotation is renewed only while the control loop calls
//!   [`PayloadWorker::alive`]: a stalled loop stops the gimbal.
//! - A stream switch that fails keeps the old sensor streaming (restarted if it was stopped),
//!   is reported as [`VehicleEvent::CommandFailed`], and is retried after
//!   [`STREAM_RETRY_PERIOD`], doubling up to [`STREAM_RETRY_MAX`], until another sensor (or the
//!   one streaming) is requested.
//! - A failed zoom stop is retried while the zoom runs.
//! - Repeats of a state the payload is already in (hold after hold, down after down, the same
//!   zoom direction, a stop with no zoom running) are not sent.

use crate::convert::{self, GimbalCall, ZoomCall};
use crate::sys::*;
use alight_core::command::GimbalCommand;
use alight_core::Sensor;
use alight_vehicle::{VehicleCall, VehicleError, VehicleEvent};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long after a failed stream switch it is tried again; each further failure doubles the
/// wait, up to [`STREAM_RETRY_MAX`] (a switch that fails costs the old stream a second or more).
pub const STREAM_RETRY_PERIOD: Duration = Duration::from_secs(1);
pub const STREAM_RETRY_MAX: Duration = Duration::from_secs(8);

/// A failed zoom stop is tried again after this long, while the zoom runs.
pub const ZOOM_STOP_RETRY: Duration = Duration::from_millis(200);

/// A speed rotation is renewed only while the control loop shows it is alive (it calls
/// [`PayloadWorker::alive`] every tick): a stalled loop stops the gimbal within this plus one
/// speed command.
pub const LOOP_SILENCE: Duration = Duration::from_millis(250);

/// What the worker needs to talk to the payload.
#[derive(Clone, Copy)]
pub struct PayloadSettings {
    pub mount_position: E_DjiMountPosition,
    pub zoom_speed: E_DjiCameraZoomSpeed,
    pub speed_command_s: f64,
    pub relative_angle_s: f64,
    /// The live-view callback a (re)started stream delivers to.
    pub on_h264: DjiLiveview_H264Callback,
}

/// Where the worker reports to the vehicle: events for the loop, and the sensor that frames
/// decoded from now on belong to.
pub trait PayloadSink: Send + Sync {
    fn event(&self, event: VehicleEvent);
    fn frames_from(&self, sensor: Sensor);
}

/// The last gimbal command actually sent, to avoid re-sending holds and resets.
#[derive(Debug, Clone, Copy, PartialEq)]
enum GimbalState {
    Unknown,
    Held,
    /// A speed rotation: renewed while it is the current command.
    Speed(GimbalCommand),
    Angle,
    Down,
}

/// Commands posted and not yet taken by the worker.
#[derive(Debug)]
struct Mailbox {
    gimbal: Option<GimbalCommand>,
    zoom: Option<ZoomCall>,
    stream: Option<Sensor>,
    stop: bool,
    /// Commands posted so far, and how many of them the worker has carried out (a batch counts
    /// once it is finished).
    posted: u64,
    taken: u64,
    done: u64,
    /// When the control loop last said it is alive.
    heartbeat: Instant,
    /// Batches carried out (work taken from the mailbox or done on a timer).
    batches: u64,
}

impl Mailbox {
    fn pending(&self) -> bool {
        self.gimbal.is_some() || self.zoom.is_some() || self.stream.is_some()
    }
}

/// What the payload is doing, as far as the worker knows; read by the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    /// The sensor whose stream runs (changes only when a switch succeeded).
    pub streaming: Sensor,
    /// The continuous zoom running, if any.
    pub zoom_direction: Option<E_DjiCameraZoomDirection>,
}

struct Inner {
    mailbox: Mutex<Mailbox>,
    wake: Condvar,
    state: Mutex<PayloadState>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The worker thread and its mailbox.
pub struct PayloadWorker {
    inner: Arc<Inner>,
    thread: Option<JoinHandle<()>>,
}

impl PayloadWorker {
    /// Starts the worker; `streaming` is the sensor whose stream the start-up started.
    pub fn start(
        settings: PayloadSettings,
        streaming: Sensor,
        sink: Arc<dyn PayloadSink>,
    ) -> std::io::Result<PayloadWorker> {
        let inner = Arc::new(Inner {
            mailbox: Mutex::new(Mailbox {
                gimbal: None,
                zoom: None,
                stream: None,
                stop: false,
                posted: 0,
                taken: 0,
                done: 0,
                heartbeat: Instant::now(),
                batches: 0,
            }),
            wake: Condvar::new(),
            state: Mutex::new(PayloadState {
                streaming,
                zoom_direction: None,
            }),
        });
        let worker = Worker {
            settings,
            sink,
            inner: Arc::clone(&inner),
            gimbal: GimbalState::Unknown,
            renew_at: Instant::now(),
            retry: None,
            zoom_stop_retry: None,
        };
        let thread = std::thread::Builder::new()
            .name("alight-psdk-payload".into())
            .spawn(move || worker.run())?;
        Ok(PayloadWorker {
            inner,
            thread: Some(thread),
        })
    }

    fn post(&self, f: impl FnOnce(&mut Mailbox)) {
        let mut m = lock(&self.inner.mailbox);
        f(&mut m);
        m.posted += 1;
        drop(m);
        self.inner.wake.notify_all();
    }

    /// Queues a gimbal command (replacing one not yet sent).
    pub fn gimbal(&self, command: GimbalCommand) {
        self.post(|m| m.gimbal = Some(command));
    }

    /// Queues a zoom call (replacing one not yet sent).
    pub fn zoom(&self, call: ZoomCall) {
        self.post(|m| m.zoom = Some(call));
    }

    /// Queues a stream switch (replacing one not yet started).
    pub fn stream(&self, sensor: Sensor) {
        self.post(|m| m.stream = Some(sensor));
    }

    pub fn state(&self) -> PayloadState {
        *lock(&self.inner.state)
    }

    /// The control loop is alive: speed rotations may be renewed for another
    /// [`LOOP_SILENCE`].
    pub fn alive(&self) {
        lock(&self.inner.mailbox).heartbeat = Instant::now();
        self.inner.wake.notify_all();
    }

    /// Batches the worker has carried out so far (for tests: an idle worker does none).
    pub fn batches(&self) -> u64 {
        lock(&self.inner.mailbox).batches
    }

    /// Waits until every posted command has been carried out at least once (a speed rotation
    /// keeps being renewed afterwards), or `limit` passes. Returns whether it settled.
    pub fn wait_settled(&self, limit: Duration) -> bool {
        let deadline = Instant::now() + limit;
        let mut m = lock(&self.inner.mailbox);
        let target = m.posted;
        while m.done < target {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            m = self
                .inner
                .wake
                .wait_timeout(m, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        true
    }

    /// Stops the worker after the call it is in (if any) and returns the payload's state.
    /// Commands not yet taken are dropped. Idempotent.
    pub fn stop(&mut self) -> PayloadState {
        self.post(|m| {
            m.stop = true;
            m.gimbal = None;
            m.zoom = None;
            m.stream = None;
        });
        if let Some(thread) = self.thread.take() {
            if thread.join().is_err() {
                tracing::error!("the payload worker panicked");
            }
        }
        self.state()
    }
}

impl Drop for PayloadWorker {
    fn drop(&mut self) {
        self.stop();
    }
}

/// One batch of work: commands taken from the mailbox, or the timed duties due (a speed
/// rotation to renew, a zoom stop or a stream switch to retry), posted commands first.
struct Batch {
    gimbal: Option<GimbalCommand>,
    zoom: Option<ZoomCall>,
    /// The sensor to switch to, and how long to wait before a retry if it fails.
    stream: Option<(Sensor, Duration)>,
}

struct Worker {
    settings: PayloadSettings,
    sink: Arc<dyn PayloadSink>,
    inner: Arc<Inner>,
    gimbal: GimbalState,
    /// When the current speed rotation is due for renewal: its call's start plus its time, so
    /// a library that returned early is not called in a busy loop.
    renew_at: Instant,
    /// A failed switch: to this sensor, tried again at that instant, after this wait.
    retry: Option<StreamRetry>,
    /// A failed zoom stop, tried again at that instant.
    zoom_stop_retry: Option<Instant>,
}

#[derive(Debug, Clone, Copy)]
struct StreamRetry {
    sensor: Sensor,
    at: Instant,
    wait: Duration,
}

impl Worker {
    fn run(mut self) {
        while let Some(batch) = self.next_batch() {
            self.carry_out(batch);
            let mut m = lock(&self.inner.mailbox);
            m.done = m.taken;
            m.batches += 1;
            drop(m);
            self.inner.wake.notify_all();
        }
    }

    /// The speed rotation to renew and when, while the loop is alive.
    fn renewal(&self, heartbeat: Instant, now: Instant) -> Option<(Instant, GimbalCommand)> {
        match self.gimbal {
            GimbalState::Speed(command)
                if now.saturating_duration_since(heartbeat) <= LOOP_SILENCE =>
            {
                Some((self.renew_at, command))
            }
            _ => None,
        }
    }

    /// Blocks until there is work: posted commands or a timed duty due. `None` when stopped.
    fn next_batch(&mut self) -> Option<Batch> {
        let mut m = lock(&self.inner.mailbox);
        loop {
            if m.stop {
                return None;
            }
            let now = Instant::now();
            let renewal = self.renewal(m.heartbeat, now);
            let next = [
                renewal.map(|(at, _)| at),
                self.retry.map(|r| r.at),
                self.zoom_stop_retry,
            ]
            .into_iter()
            .flatten()
            .min();
            if m.pending() || next.is_some_and(|at| at <= now) {
                m.taken = m.posted;
                let due = |at: Instant| at <= now;
                return Some(Batch {
                    gimbal: m
                        .gimbal
                        .take()
                        .or(renewal.filter(|(at, _)| due(*at)).map(|(_, c)| c)),
                    zoom: m.zoom.take().or(self
                        .zoom_stop_retry
                        .filter(|at| due(*at))
                        .map(|_| ZoomCall::Stop)),
                    stream: m.stream.take().map(|s| (s, STREAM_RETRY_PERIOD)).or(self
                        .retry
                        .filter(|r| due(r.at))
                        .map(|r| (r.sensor, (r.wait * 2).min(STREAM_RETRY_MAX)))),
                });
            }
            m = match next {
                Some(at) => {
                    self.inner
                        .wake
                        .wait_timeout(m, at.saturating_duration_since(now))
                        .unwrap_or_else(|e| e.into_inner())
                        .0
                }
                None => self.inner.wake.wait(m).unwrap_or_else(|e| e.into_inner()),
            };
        }
    }

    fn carry_out(&mut self, batch: Batch) {
        if let Some((sensor, _)) = batch.stream {
            let streaming = lock(&self.inner.state).streaming;
            if sensor != Sensor::Zoom && sensor != streaming {
                // Leaving the zoom lens: a zoom still running would go on unseen.
                self.zoom(ZoomCall::Stop);
            }
        }
        if let Some(call) = batch.zoom {
            self.zoom(call);
        }
        if let Some(command) = batch.gimbal {
            self.gimbal(command);
        }
        // A switch replaces any retry of an older one (`switch_stream` clears it first).
        if let Some((sensor, wait)) = batch.stream {
            self.switch_stream(sensor, wait);
        }
    }

    /// `what`: the command as sent (its arguments), which goes into the event's error text.
    fn report(&self, call: VehicleCall, what: String, error: &VehicleError) {
        tracing::warn!(?call, %what, %error, "payload command failed");
        self.sink.event(VehicleEvent::CommandFailed {
            call,
            error: format!("{what}: {error}"),
        });
    }

    fn gimbal(&mut self, command: GimbalCommand) {
        let next = match command {
            GimbalCommand::Hold => GimbalState::Held,
            GimbalCommand::Down => GimbalState::Down,
            GimbalCommand::Speed { .. } => GimbalState::Speed(command),
            GimbalCommand::RelativeAngle { .. } => GimbalState::Angle,
        };
        if next == self.gimbal && matches!(next, GimbalState::Held | GimbalState::Down) {
            return;
        }
        let s = &self.settings;
        let Some(call) = convert::gimbal_call(command, s.speed_command_s, s.relative_angle_s)
        else {
            // The vehicle checks commands before posting them; nothing reaches the gimbal.
            return;
        };
        if matches!(next, GimbalState::Speed(_)) {
            self.renew_at = Instant::now() + Duration::from_secs_f64(s.speed_command_s);
        }
        // SAFETY: by-value arguments only; the SDK is initialised while the worker runs.
        let code = unsafe {
            match call {
                GimbalCall::Rotate(r) => DjiGimbalManager_Rotate(s.mount_position, r),
                GimbalCall::Reset(mode) => DjiGimbalManager_Reset(s.mount_position, mode),
            }
        };
        match crate::vehicle::vehicle_check("gimbal", code) {
            Ok(()) => self.gimbal = next,
            Err(e) => {
                // Unknown after a failure: the next command is sent whatever it is, and a
                // failing speed rotation is not renewed into a stream of errors.
                self.gimbal = GimbalState::Unknown;
                self.report(VehicleCall::Gimbal, format!("{command:?}"), &e);
            }
        }
    }

    fn zoom(&mut self, call: ZoomCall) {
        let pos = self.settings.mount_position;
        let running = lock(&self.inner.state).zoom_direction;
        let (code, after) = match call {
            ZoomCall::Start(direction) => {
                if running == Some(direction) {
                    return;
                }
                // SAFETY: by-value arguments only; the SDK is initialised while the worker runs.
                let code = unsafe {
                    DjiCameraManager_StartContinuousOpticalZoom(
                        pos,
                        direction,
                        self.settings.zoom_speed,
                    )
                };
                (code, Some(direction))
            }
            ZoomCall::Stop => {
                if running.is_none() {
                    self.zoom_stop_retry = None;
                    return;
                }
                // SAFETY: by-value argument only; the SDK is initialised while the worker runs.
                (
                    unsafe { DjiCameraManager_StopContinuousOpticalZoom(pos) },
                    None,
                )
            }
        };
        match crate::vehicle::vehicle_check("zoom", code) {
            Ok(()) => {
                lock(&self.inner.state).zoom_direction = after;
                self.zoom_stop_retry = None;
            }
            Err(e) => {
                // A zoom left running would run to its end stop: a stop is tried again.
                self.zoom_stop_retry =
                    matches!(call, ZoomCall::Stop).then(|| Instant::now() + ZOOM_STOP_RETRY);
                self.report(VehicleCall::Zoom, format!("{call:?}"), &e);
            }
        }
    }

    /// Switches the live view to `to`. On failure the old sensor streams again and a retry is
    /// scheduled `wait` later.
    fn switch_stream(&mut self, to: Sensor, wait: Duration) {
        self.retry = None;
        let old = lock(&self.inner.state).streaming;
        if to == old {
            return;
        }
        match self.try_switch(old, to) {
            Ok(()) => {
                lock(&self.inner.state).streaming = to;
                tracing::info!(from = %old, %to, "live view switched");
            }
            Err(e) => {
                self.retry = Some(StreamRetry {
                    sensor: to,
                    at: Instant::now() + wait,
                    wait,
                });
                self.report(VehicleCall::SetStream, format!("to {to}"), &e);
            }
        }
    }

    fn try_switch(&self, old: Sensor, to: Sensor) -> Result<(), VehicleError> {
        let pos = self.settings.mount_position;
        let check = crate::vehicle::vehicle_check;
        // Every call below takes its arguments by value (and a 'static callback), and the SDK is
        // initialised while the worker runs.
        // SAFETY: by-value arguments into the initialised SDK.
        check("stream source", unsafe {
            DjiCameraManager_SetStreamSource(pos, convert::stream_source(to))
        })?;
        // SAFETY: by-value arguments into the initialised SDK.
        if let Err(e) = check("stop live view", unsafe {
            DjiLiveview_StopH264Stream(pos, convert::liveview_source(old))
        }) {
            // Start stops the stream again itself; go on.
            tracing::warn!(error = %e, "stopping the old live view failed");
        }
        // Frames decoded from here on belong to the new sensor.
        self.sink.frames_from(to);
        // SAFETY: by-value arguments and a 'static callback into the initialised SDK.
        let started = check("start live view", unsafe {
            DjiLiveview_StartH264Stream(pos, convert::liveview_source(to), self.settings.on_h264)
        });
        if let Err(e) = started {
            // Back to the old sensor, so that the loop keeps the video it believes it has.
            self.sink.frames_from(old);
            // The live view is restarted whatever the camera says to the source, so that a
            // second refusal does not leave the video dead.
            // SAFETY: by-value arguments into the initialised SDK.
            if let Err(r) = check("stream source", unsafe {
                DjiCameraManager_SetStreamSource(pos, convert::stream_source(old))
            }) {
                tracing::error!(error = %r, sensor = %old, "setting the old stream source back failed");
            }
            // SAFETY: by-value arguments and a 'static callback into the initialised SDK.
            if let Err(r) = check("start live view", unsafe {
                DjiLiveview_StartH264Stream(
                    pos,
                    convert::liveview_source(old),
                    self.settings.on_h264,
                )
            }) {
                tracing::error!(error = %r, sensor = %old, "restarting the old live view failed");
            }
            return Err(e);
        }
        Ok(())
    }
}
