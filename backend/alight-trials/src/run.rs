//! One headless landing in lock-step: the simulator advances one control period at a time,
//! frames are rendered when the streaming sensor's clock says one is due and arrive through the
//! scenario's `[liveview]`, the real detector reads them at most at the configured rate and is
//! busy for the time the scenario's `[cpu]` model gives it (simulated time), and the
//! production [`ControlLoop`] flies the simulated aircraft through the `Vehicle` trait.

use crate::summary::{Outcome, RunResult};
use alight_autopilot::Detected;
use alight_autopilot::{ControlLoop, DetectionPacer, LoopConfig, OperatorInput, PadDetector};
use alight_autopilot::{FlightHeader, TickRecord, WorkerError};
use alight_config::camera::CameraFile;
use alight_config::Config;
use alight_core::{DetectorSettings, Mode, PadLayout, PolicyParams};
use alight_sim::cpu::DetectionWork;
use alight_sim::{Hardware, Scenario, Sim, SimError, Truth};
use alight_vehicle::{Frame, Vehicle};
use alight_vision::VisionError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Detections per second when none is configured: the flight-tested Raspberry Pi 4 reached
/// about 7 Hz (SPEC §6).
pub const DEFAULT_DETECTION_RATE_HZ: f64 = 7.0;

/// While the detector is busy, frames are still fetched this often (well inside the loop's
/// 500 ms staleness limit) so a stream that stops is noticed.
const FRAME_POLL_WHILE_BUSY: Duration = Duration::from_millis(200);

/// A touchdown faster than this is a crash, m/s downward.
pub const CRASH_VERTICAL_SPEED_MPS: f64 = 2.0;

/// Everything a run needs besides the scenario, from the service configuration.
#[derive(Debug, Clone)]
pub struct Setup {
    pub hardware: Hardware,
    pub pads: BTreeMap<String, PadLayout>,
    pub policy: PolicyParams,
    pub detector: DetectorSettings,
    /// Control ticks per second (SPEC §6: 20).
    pub control_rate_hz: f64,
    pub staleness_limit: Duration,
    pub pilot_override_fraction: f64,
    /// The live-view latency alight assumes (`control.liveview_latency_ms`).
    pub liveview_latency: Duration,
    /// Detector runs per second at most, > 0.
    pub detection_rate_hz: f64,
}

impl Setup {
    /// From the validated configuration (the simulator's gimbal response times and
    /// flight-controller facts are not configured: see [`Hardware::from_camera_file`]).
    pub fn from_config(cfg: &Config) -> Setup {
        let hardware = Hardware::from_camera_file(&CameraFile {
            rig: cfg.camera.clone(),
            timing: cfg.camera_timing,
            gimbal: cfg.gimbal,
        });
        Setup {
            hardware,
            pads: cfg.pads.clone(),
            policy: cfg.policy,
            detector: cfg.detector,
            control_rate_hz: cfg.service.control_rate_hz,
            staleness_limit: cfg.service.staleness_limit,
            pilot_override_fraction: cfg.service.pilot_override_fraction,
            liveview_latency: cfg.service.liveview_latency,
            detection_rate_hz: DEFAULT_DETECTION_RATE_HZ,
        }
    }
}

/// Why a run could not be carried out (a landing that fails is a [`RunResult`], not an error).
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    #[error("scenario {scenario}: `pad.id`: no pad `{pad}` in the configuration (pads: {known})")]
    UnknownPad {
        scenario: String,
        pad: String,
        known: String,
    },
    #[error("simulator: {0}")]
    Sim(#[from] SimError),
    #[error("detector: {0}")]
    Detector(#[from] VisionError),
    #[error("detection worker: {0}")]
    Worker(#[from] WorkerError),
    #[error("flight log {path}: {source}", path = path.display())]
    Log {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// One line of a `--log` file: the tick's record and the simulator's truth at that tick.
#[derive(Serialize)]
struct LogLine<'a> {
    #[serde(flatten)]
    record: &'a TickRecord,
    truth: &'a Truth,
}

/// A run's `--log` file, `DIR/SCENARIO-seedN.jsonl`: a [`FlightHeader`] line, then one line per
/// tick (the record and the world's truth), as `alight replay` and `alight plot` read them.
pub struct RunLog {
    path: PathBuf,
    out: BufWriter<File>,
}

impl RunLog {
    pub fn create(dir: &Path, scenario: &str, seed: u64) -> Result<RunLog, TrialError> {
        let path = dir.join(format!("{scenario}-seed{seed}.jsonl"));
        let err = |source| TrialError::Log {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(err)?;
        let file = File::create(&path).map_err(err)?;
        Ok(RunLog {
            out: BufWriter::new(file),
            path,
        })
    }

    /// The log's first line: what `alight replay` needs besides the ticks.
    pub fn header(&mut self, header: &FlightHeader) -> Result<(), TrialError> {
        self.line(header)
    }

    pub fn write(&mut self, record: &TickRecord, truth: &Truth) -> Result<(), TrialError> {
        self.line(&LogLine { record, truth })
    }

    fn line(&mut self, value: &impl Serialize) -> Result<(), TrialError> {
        let line = serde_json::to_string(value)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e));
        line.and_then(|l| writeln!(self.out, "{l}"))
            .map_err(|source| TrialError::Log {
                path: self.path.clone(),
                source,
            })
    }

    pub fn finish(mut self) -> Result<(), TrialError> {
        self.out.flush().map_err(|source| TrialError::Log {
            path: self.path.clone(),
            source,
        })
    }
}

/// The simulated time detection `d` of `frame` took on the onboard computer (the scenario's
/// `[cpu]`; zero under `ideal` conditions).
pub fn detection_cost(
    scenario: &Scenario,
    detector: &PadDetector,
    frame: &Frame,
    d: &Detected,
) -> Duration {
    let (tags, elapsed) = match &d.result {
        Ok(r) => (
            r.foreign.len() + r.pad.as_ref().map_or(0, |p| p.tags.len()),
            r.elapsed,
        ),
        Err(_) => (0, Duration::ZERO),
    };
    let work = DetectionWork::of(
        detector.last_searched(),
        frame.width,
        frame.height,
        detector.settings().quad_decimate,
        tags,
        elapsed,
    );
    scenario.cpu.cost(&work)
}

/// The simulator with the pad's texture drawn by the vision crate's renderer.
pub fn build_sim(scenario: &Scenario, setup: &Setup) -> Result<(Sim, PadLayout), TrialError> {
    let layout =
        setup
            .pads
            .get(&scenario.pad.id)
            .cloned()
            .ok_or_else(|| TrialError::UnknownPad {
                scenario: scenario.name.clone(),
                pad: scenario.pad.id.clone(),
                known: setup.pads.keys().cloned().collect::<Vec<_>>().join(", "),
            })?;
    let sim = Sim::new(scenario, setup.hardware.clone(), layout.clone())?;
    Ok((sim, layout))
}

/// The loop's configuration for `pad`.
pub fn loop_config(setup: &Setup, pad: PadLayout) -> LoopConfig {
    LoopConfig {
        policy: setup.policy,
        camera: setup.hardware.rig.clone(),
        pad,
        staleness_limit: setup.staleness_limit,
        pilot_override_fraction: setup.pilot_override_fraction,
        liveview_latency: setup.liveview_latency,
    }
}

/// A touchdown is a crash when the loop was not landing (Commit or Landed at that tick) or it
/// came down faster than [`CRASH_VERTICAL_SPEED_MPS`].
pub fn crashed(touchdown: &alight_sim::Touchdown, mode: Mode) -> bool {
    !matches!(mode, Mode::Commit | Mode::Landed)
        || touchdown.vertical_speed_mps > CRASH_VERTICAL_SPEED_MPS
}

/// Fly `scenario` with `seed` until landed, crashed, aborted or the time limit. With
/// `log_dir`, every tick's record and the true pose go to `DIR/<name>-seed<seed>.jsonl`.
///
/// Outcomes: `landed` when the policy reaches Landed; `crashed` when the aircraft touches the
/// ground outside Commit, or faster than [`CRASH_VERTICAL_SPEED_MPS`]; `aborted` when autonomy
/// ends by abort; `timeout` otherwise.
pub fn run_scenario(
    scenario: &Scenario,
    setup: &Setup,
    seed: u64,
    log_dir: Option<&Path>,
) -> Result<RunResult, TrialError> {
    run_with(scenario, setup, seed, log_dir, |_, _| {
        ControlFlow::Continue(())
    })
}

/// [`run_scenario`] with an observer called after every tick with its record and the truth
/// (for tests that compare what the loop computed with what the simulator knows). An observer
/// that returns `Break` ends the run there, as the time limit would (outcome `timeout`).
pub fn run_with(
    scenario: &Scenario,
    setup: &Setup,
    seed: u64,
    log_dir: Option<&Path>,
    observe: impl FnMut(&TickRecord, &Truth) -> ControlFlow<()>,
) -> Result<RunResult, TrialError> {
    struct Observer<F>(F);
    impl<F: FnMut(&TickRecord, &Truth) -> ControlFlow<()>> Watch for Observer<F> {
        fn ticked(&mut self, tick: &Tick<'_>) -> ControlFlow<()> {
            (self.0)(tick.record, tick.truth)
        }
    }
    run_watched(scenario, setup, seed, log_dir, &mut Observer(observe))
}

/// What a lock-step run shows a caller that measures it as it goes (`alight bench` times
/// rendering, detection and ticks, and keeps the frames the detector read with their truth).
/// Every method does nothing by default.
pub trait Watch {
    /// The simulator rendered `frame` for the detector in `took` (wall clock); `sim` is as it
    /// was right after (its [`Sim::delivered_corners_px`] are `frame`'s true corners).
    fn rendered(&mut self, frame: &Frame, sim: &Sim, took: Duration) {
        let _ = (frame, sim, took);
    }

    /// The detector read `frame` in `took` (wall clock).
    fn detected(&mut self, frame: &Frame, detection: &Detected, took: Duration) {
        let _ = (frame, detection, took);
    }

    /// A control tick ended. `Break` ends the run there, as the time limit would (outcome
    /// `timeout`).
    fn ticked(&mut self, tick: &Tick<'_>) -> ControlFlow<()> {
        let _ = tick;
        ControlFlow::Continue(())
    }
}

/// One control tick of a lock-step run, as [`Watch::ticked`] sees it.
#[derive(Debug)]
pub struct Tick<'a> {
    pub record: &'a TickRecord,
    pub truth: &'a Truth,
    /// A detection reached the loop at this tick.
    pub delivered: bool,
    /// Wall-clock time of [`ControlLoop::tick`].
    pub took: Duration,
}

/// [`run_scenario`] with a [`Watch`]: the one lock-step loop every run goes through.
pub fn run_watched(
    scenario: &Scenario,
    setup: &Setup,
    seed: u64,
    log_dir: Option<&Path>,
    watch: &mut impl Watch,
) -> Result<RunResult, TrialError> {
    let wall = Instant::now();
    let scenario = scenario.with_seed(seed);
    let (mut sim, pad) = build_sim(&scenario, setup)?;
    let mut control = ControlLoop::new(loop_config(setup, pad.clone()));
    let mut detector = PadDetector::new(&pad, &setup.detector, &setup.hardware.rig)?;
    let mut pacer = DetectionPacer::new(setup.detection_rate_hz, Duration::ZERO);
    let dt = Duration::from_secs_f64(1.0 / setup.control_rate_hz);
    let mut log = match log_dir {
        Some(dir) => {
            let mut log = RunLog::create(dir, &scenario.name, seed)?;
            log.header(&FlightHeader::new(control.config(), [pad.clone()]))?;
            Some(log)
        }
        None => None,
    };

    let mut modes: Vec<(f64, Mode)> = Vec::new();
    let mut armed = false;
    let mut last_fetch: Option<Duration> = None;
    let outcome = loop {
        let now = sim.now();
        // Frames are rendered on demand, and rendering is the run's main cost: fetch one when
        // the detector is free, and otherwise often enough that the loop's frame staleness
        // monitor sees the stream as it is.
        let fetch = pacer.is_free(now)
            || last_fetch.is_none_or(|t| now.saturating_sub(t) >= FRAME_POLL_WHILE_BUSY);
        // While the detector is busy only the frame's stamp matters (the loop's staleness
        // monitor): take it without rendering.
        let (frame, newest) = if pacer.is_free(now) {
            last_fetch = Some(now);
            let t0 = Instant::now();
            let frame = sim.latest_frame();
            let took = t0.elapsed();
            if let Some(e) = sim.take_render_error() {
                return Err(e.into());
            }
            if let Some(f) = &frame {
                watch.rendered(f, &sim, took);
            }
            let stamp = frame.as_ref().map(|f| f.captured_at);
            (frame, stamp)
        } else if fetch {
            last_fetch = Some(now);
            (None, sim.take_frame_stamp())
        } else {
            (None, None)
        };
        let expected = frame.as_ref().and_then(|f| control.expected_pad_px(f));
        let detected = pacer.step_costed(now, frame, |f| {
            let t0 = Instant::now();
            let d = detector.run_expecting(f, expected);
            watch.detected(f, &d, t0.elapsed());
            let cost = detection_cost(&scenario, &detector, f, &d);
            (d, cost)
        });
        let operator = OperatorInput {
            arm: !armed,
            ..OperatorInput::default()
        };
        armed = true;
        let t0 = Instant::now();
        let record = control.tick(&mut sim, now, detected.as_ref(), newest, operator);
        let took = t0.elapsed();
        let truth = sim.truth();
        let flow = watch.ticked(&Tick {
            record: &record,
            truth: &truth,
            delivered: detected.is_some(),
            took,
        });
        if let Some(log) = log.as_mut() {
            log.write(&record, &truth)?;
        }
        if modes.last().map(|m| m.1) != Some(record.mode) {
            modes.push((record.time_s, record.mode));
        }
        if sim.touchdown().is_some_and(|td| crashed(&td, record.mode)) {
            break Outcome::Crashed;
        }
        match record.mode {
            Mode::Landed => break Outcome::Landed,
            Mode::Aborted => break Outcome::Aborted,
            _ => {}
        }
        if now >= scenario.time_limit || flow.is_break() {
            break Outcome::Timeout;
        }
        sim.advance(dt);
    };
    if let Some(log) = log {
        log.finish()?;
    }
    let touchdown = sim.touchdown();
    Ok(RunResult {
        seed,
        outcome,
        on_pad: touchdown.is_some_and(|t| t.on_pad),
        error_m: touchdown.map(|t| t.error_m),
        sim_s: sim.now().as_secs_f64(),
        wall_s: wall.elapsed().as_secs_f64(),
        modes,
        closing_speed_mps: touchdown.map(|t| t.closing_speed_mps),
        hard: touchdown.is_some_and(|t| t.hard),
    })
}
