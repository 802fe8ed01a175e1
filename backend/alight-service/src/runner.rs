//! The loop runner: the control loop on its own std thread, paced by the wall clock.
//!
//! The thread owns the [`Pilot`] (and through it the vehicle). Each period it drains the
//! operator's requests (`mpsc`, never blocking), calls [`Pilot::tick`], then publishes without
//! ever waiting on a reader: the newest [`Status`] through a `watch`, events through a
//! `broadcast` (lagging receivers lose messages, the sender never waits), the newest frame
//! through a `watch` slot, and the tick to the [`Recorder`]'s bounded channel with `try_send`.
//! On stop it calls [`Pilot::shutdown`] (safe abort) and publishes that last state.

use crate::event::{Event, OperatorAction, ServiceEvent};
use crate::metrics::Metrics;
use crate::pilot::{AbortReason, ArmRefused, OperatorActions, Pilot, TickOutput, VideoFrame};
use crate::recorder::Recorder;
use crate::settings::LoopOptions;
use alight_autopilot::TickRecord;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::sync::{broadcast, mpsc, oneshot, watch};

/// Events a slow WebSocket client may fall behind before it loses some.
pub const EVENT_BUFFER: usize = 256;
/// Operator requests waiting for the next tick before new ones are refused.
pub const OPERATOR_QUEUE: usize = 64;

/// The newest tick as the HTTP side sees it.
#[derive(Debug, Clone)]
pub struct Status {
    /// Ticks since the runner started.
    pub tick: u64,
    /// The flight being recorded, if any.
    pub flight: Option<String>,
    /// The loop's tick record (body of `/api/status`).
    pub record: Arc<TickRecord>,
}

/// The live feed's message for one event of a tick.
#[derive(Serialize)]
struct EventMessage<'a> {
    #[serde(rename = "type")]
    kind: &'static str,
    time_s: f64,
    event: &'a Event,
}

/// A request from the operator to the loop.
#[derive(Debug)]
pub enum OperatorRequest {
    /// Start a landing; the reply says whether the loop accepted it (else the 409 reason).
    Arm {
        reply: oneshot::Sender<Result<(), ArmRefused>>,
    },
    /// End autonomy at the next tick.
    Abort { reason: AbortReason },
    /// Follow another pad (the id is checked by the HTTP side).
    SelectPad { id: String },
}

/// Everything the HTTP side holds: receivers and senders only, never the loop itself.
#[derive(Clone)]
pub struct LoopHandles {
    pub status: watch::Receiver<Arc<Status>>,
    pub operator: mpsc::Sender<OperatorRequest>,
    /// Serialized `{"type":"event", ...}` messages.
    pub events: broadcast::Sender<Arc<str>>,
    pub video: watch::Receiver<Option<Arc<VideoFrame>>>,
    pub metrics: Arc<Metrics>,
}

/// The running loop thread.
pub struct LoopThread {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LoopThread {
    /// Ask the loop to abort safely and stop, and wait for it. Blocks: call it from a blocking
    /// context.
    pub fn stop_and_join(mut self) -> Result<(), String> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| "the control loop thread panicked".to_string()),
            None => Ok(()),
        }
    }

    /// The thread has ended (it only ends when asked to, or by a panic).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }
}

impl Drop for LoopThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Run the first tick on the calling thread (so a status exists before anyone asks), then
/// start the loop thread.
pub fn spawn<P: Pilot>(
    mut pilot: P,
    options: LoopOptions,
    recorder: Recorder,
    metrics: Arc<Metrics>,
) -> std::io::Result<(LoopThread, LoopHandles)> {
    let (op_tx, op_rx) = mpsc::channel(OPERATOR_QUEUE);
    let (events_tx, _) = broadcast::channel(EVENT_BUFFER);
    let (video_tx, video_rx) = watch::channel(None);
    let start = options.epoch.unwrap_or_else(Instant::now);
    let first = pilot.tick(start.elapsed(), OperatorActions::default());
    let first_status = Arc::new(Status {
        tick: 0,
        flight: None,
        record: Arc::new(first.record),
    });
    let (status_tx, status_rx) = watch::channel(first_status);
    let stop = Arc::new(AtomicBool::new(false));
    let mut state = LoopState {
        pilot,
        options,
        recorder,
        metrics: metrics.clone(),
        op_rx,
        status_tx,
        events_tx: events_tx.clone(),
        video_tx,
        tick: 0,
        frames_in_window: 0,
        window_start: start,
    };
    let stop_flag = stop.clone();
    let thread = std::thread::Builder::new()
        .name("alight-loop".into())
        .spawn(move || state.run(start, &stop_flag))?;
    Ok((
        LoopThread {
            stop,
            thread: Some(thread),
        },
        LoopHandles {
            status: status_rx,
            operator: op_tx,
            events: events_tx,
            video: video_rx,
            metrics,
        },
    ))
}

struct LoopState<P: Pilot> {
    pilot: P,
    options: LoopOptions,
    recorder: Recorder,
    metrics: Arc<Metrics>,
    op_rx: mpsc::Receiver<OperatorRequest>,
    status_tx: watch::Sender<Arc<Status>>,
    events_tx: broadcast::Sender<Arc<str>>,
    video_tx: watch::Sender<Option<Arc<VideoFrame>>>,
    tick: u64,
    frames_in_window: u64,
    window_start: Instant,
}

impl<P: Pilot> LoopState<P> {
    fn run(&mut self, start: Instant, stop: &AtomicBool) {
        let scale = if self.options.time_scale.is_finite() && self.options.time_scale > 0.0 {
            self.options.time_scale
        } else {
            1.0
        };
        let wall_period = self.options.period.div_f64(scale);
        let mut due = start + wall_period;
        loop {
            let now = Instant::now();
            if now < due {
                std::thread::sleep(due - now);
            } else if now - due > wall_period {
                // More than a period late (stalled machine): count it and re-anchor instead of
                // bursting ticks to catch up.
                self.metrics.overruns.fetch_add(1, Ordering::Relaxed);
                due = now;
            }
            due += wall_period;
            let loop_now = start.elapsed().mul_f64(scale);
            if stop.load(Ordering::SeqCst) {
                let out = self.pilot.shutdown(loop_now);
                self.publish(out, vec![ServiceEvent::Shutdown]);
                break;
            }
            let (actions, op_events) = self.drain_operator();
            let t0 = Instant::now();
            let out = self.pilot.tick(loop_now, actions);
            self.metrics.tick.observe(t0.elapsed());
            self.publish(out, op_events);
        }
    }

    fn drain_operator(&mut self) -> (OperatorActions, Vec<ServiceEvent>) {
        let mut actions = OperatorActions::default();
        let mut events = Vec::new();
        while let Ok(req) = self.op_rx.try_recv() {
            match req {
                OperatorRequest::Arm { reply } => {
                    let verdict = if actions.arm {
                        Err(ArmRefused::ArmPending)
                    } else if actions.abort.is_some() {
                        Err(ArmRefused::AbortPending)
                    } else {
                        self.pilot.can_arm()
                    };
                    actions.arm = verdict.is_ok();
                    events.push(ServiceEvent::Operator(OperatorAction::Arm {
                        accepted: verdict.is_ok(),
                        reason: verdict.err(),
                    }));
                    // The HTTP side may have given up waiting; the verdict stands either way.
                    let _ = reply.send(verdict);
                }
                OperatorRequest::Abort { reason } => {
                    actions.abort = Some(reason);
                    actions.arm = false;
                    events.push(ServiceEvent::Operator(OperatorAction::Abort { reason }));
                }
                OperatorRequest::SelectPad { id } => {
                    events.push(ServiceEvent::Operator(OperatorAction::SelectPad {
                        id: id.clone(),
                    }));
                    actions.select_pad = Some(id);
                }
            }
        }
        (actions, events)
    }

    fn publish(&mut self, out: TickOutput, service_events: Vec<ServiceEvent>) {
        self.tick += 1;
        let record = Arc::new(out.record);
        let events: Vec<Event> = service_events
            .into_iter()
            .map(Event::Service)
            .chain(record.events.iter().cloned().map(Event::Loop))
            .collect();
        for event in &events {
            let msg = EventMessage {
                kind: "event",
                time_s: record.time_s,
                event,
            };
            if let Ok(text) = serde_json::to_string(&msg) {
                // No receivers is fine: nobody is watching.
                let _ = self.events_tx.send(Arc::from(text));
            }
        }
        let pilot = &self.pilot;
        self.recorder
            .tick(record.clone(), events, || pilot.flight_header());
        self.status_tx.send_replace(Arc::new(Status {
            tick: self.tick,
            flight: self.recorder.current_flight().map(str::to_string),
            record,
        }));
        if let Some(d) = out.detection_time {
            self.metrics.detection.observe(d);
        }
        if let Some(d) = out.frame_to_command {
            self.metrics.frame_to_command.observe(d);
        }
        if let Some(frame) = out.frame {
            self.metrics.frames.fetch_add(1, Ordering::Relaxed);
            self.frames_in_window += 1;
            self.video_tx.send_replace(Some(frame));
        }
        let window = self.window_start.elapsed();
        if window >= Duration::from_secs(1) {
            let fps = self.frames_in_window as f64 / window.as_secs_f64();
            self.metrics
                .frame_rate_milli
                .store((fps * 1000.0) as u64, Ordering::Relaxed);
            self.frames_in_window = 0;
            self.window_start = Instant::now();
        }
    }
}
