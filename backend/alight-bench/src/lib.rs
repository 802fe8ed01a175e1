//! alight's speed figures: `alight bench`.
//!
//! One lock-step landing of a scenario (the visual 168 m preset by default) with full rendering
//! and the real (tracking) detector gives the simulator's real-time factor, the wall-clock
//! latency from frame arrival to command sent (detection plus the control tick, in lock-step)
//! and the control tick's time; frames offered to the detector along the way (the pad from a
//! few pixels to most of the frame) are kept, and on them (and on the real photograph) alight's
//! full-frame detector is timed against `apriltag_detector_detect` called directly on the same
//! buffer with the same settings, and the [`Tracker`] against full-frame detection (speed-up,
//! corner error, detections by pad size).
//!
//! # Layout
//! - [`run`]: everything, in order, into one [`Report`] (a field per figure).
//! - [`BenchOptions`]: the scenario, configuration and how many frames and repetitions.
//! - [`BenchError`]: the typed error.
//! - `text`: the report as text (its `Display`: `alight bench` without `--json`).
//! - `bare`: libapriltag's detector driven directly (the reference of the ratio).
//! - [`service_load`] (`service`): the running service (`alight serve`'s router and loop
//!   runner, in-process) under `/api/status` load, with the loop's tick time and its
//!   frame-to-command latency.
//! - `kornia` (feature `kornia-peer`): the pure-Rust kornia-apriltag detector beside the C
//!   library (time, detections by pad size and range, corner agreement, the photo).

use alight_autopilot::Detected;
use alight_config::Config;
use alight_core::{DetectorSettings, Mode, PadLayout, TagFamily};
use alight_sim::{Scenario, Sim};
use alight_trials::{run_watched, Setup, Tick, Watch};
use alight_vehicle::{Frame, PixelFormat};
use alight_vision::{ffi, load_gray, mat_gray_view, Detector, VisionError};
use serde::Serialize;
use std::collections::VecDeque;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

mod service;
mod text;
pub use service::{service_load, ServiceLoad, ServiceLoadOptions};

mod soak;
pub use soak::{resident_kb, soak, Soak, SoakLanding, SoakOptions};

#[cfg(feature = "kornia-peer")]
pub mod kornia;

pub mod tracking;
pub use tracking::{RangeFigures, SizeBin, TrackingFigures, TruthFrame};

/// What `alight bench` runs on and how long.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub config: PathBuf,
    /// The approach scenario (default: the visual 168 m preset).
    pub scenario: PathBuf,
    /// The real photograph (a tag36h11 tag).
    pub photo: PathBuf,
    /// Frames kept from the approach for the detector figures, >= 2.
    pub frames: usize,
    /// Timed repetitions per frame and detector (the minimum is kept), >= 1.
    pub repeats: usize,
    /// Simulated seconds of the landing at most.
    pub max_sim_s: f64,
    /// The running service under load ([`service_load`], flying `scenario`): concurrent
    /// `/api/status` clients (>= 1) and the length of each window, seconds (> 0).
    pub service_clients: usize,
    pub service_seconds: f64,
}

/// Why the bench could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("configuration: {0}")]
    Config(String),
    #[error("scenario: {0}")]
    Scenario(String),
    #[error("trial: {0}")]
    Trial(#[from] alight_trials::TrialError),
    #[error("vision: {0}")]
    Vision(#[from] VisionError),
    #[error("libapriltag: {0}")]
    Bare(String),
    #[error("kornia-apriltag: {0}")]
    Kornia(String),
    #[error("bad option {option}: {reason}")]
    Option {
        option: &'static str,
        reason: String,
    },
    #[error("no frames with the pad along the approach (the landing found nothing to measure)")]
    NoFrames,
    #[error("service: {0}")]
    Service(String),
}

/// Every figure of one run; `alight bench --json` prints it as one object.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Full-frame `Detector::detect` time over bare `apriltag_detector_detect`, summed over the
    /// approach frames (minimum of the repetitions per frame); target <= 1.05.
    pub full_frame_ratio_vs_c: f64,
    /// The same on the real photograph.
    pub photo_ratio_vs_c: f64,
    /// Full-frame detection time over tracking detection time while tracking (the approach
    /// frames searched as a region; acquisitions excluded): the "while tracking".
    pub tracking_speedup: f64,
    /// The same over every approach frame, acquisitions (whole-frame searches) included.
    pub tracking_speedup_with_acquisition: f64,
    /// Largest pad-corner distance between a region's detection and the whole frame searched
    /// the same way (the region's decimation and refinement): what the region changes, px.
    pub tracking_corner_error_px: f64,
    /// Mean pad-corner error against the simulator's true corners, px: tracking, and the
    /// configured full-frame detector.
    pub tracking_truth_error_px: f64,
    pub full_frame_truth_error_px: f64,
    /// Frames where tracking found the pad / where full-frame detection did.
    pub tracking_found: usize,
    pub full_frame_found: usize,
    pub frames: usize,
    /// Everything of the tracking comparison (per-decimation counts, maxima, size bins).
    pub tracking: TrackingFigures,
    /// How far full-frame detection and tracking keep the pad as the drone recedes (the zoom
    /// camera at its widest).
    pub range: RangeFigures,
    /// Frame arrival to command sent, wall clock, lock-step: the detector's run on the frame
    /// plus the control tick that sends the command using it, ms.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
    /// The control tick (policy step, vehicle I/O to the simulator, record), µs.
    pub loop_tick_p50_us: f64,
    pub loop_tick_p99_us: f64,
    /// Simulated seconds per wall-clock second of the lock-step landing (full rendering, real
    /// detection with the configured threads).
    pub sim_real_time_factor: f64,
    /// Simulated seconds per CPU second of the same landing flown with one detector thread
    /// and OpenCV single-threaded: the real-time factor on one dedicated core, whatever else
    /// the machine runs.
    pub sim_real_time_factor_one_core: f64,
    pub one_core_sim_s: f64,
    pub one_core_cpu_s: f64,
    /// Its wall-clock split, seconds (render, detect).
    pub one_core_render_s: f64,
    pub one_core_detect_s: f64,
    pub one_core_landing_mode: Mode,
    pub sim_s: f64,
    pub wall_s: f64,
    /// Wall-clock split of the landing, seconds.
    pub wall_render_s: f64,
    pub wall_detect_s: f64,
    pub wall_tick_s: f64,
    pub landing_mode: Mode,
    /// The detector settings used.
    pub quad_decimate: f32,
    pub threads: u32,
    /// The pure-Rust kornia-apriltag detector beside the C library (feature `kornia-peer`;
    /// without it the report has no `kornia` field).
    #[cfg(feature = "kornia-peer")]
    pub kornia: kornia::KorniaPeer,
    /// The running service under `/api/status` load (fields flattened into the report).
    #[serde(flatten)]
    pub service: ServiceLoad,
}

/// Run every figure.
pub fn run(opts: &BenchOptions) -> Result<Report, BenchError> {
    if opts.frames < 2 {
        return Err(BenchError::Option {
            option: "frames",
            reason: format!("{} is below 2", opts.frames),
        });
    }
    if opts.repeats == 0 {
        return Err(BenchError::Option {
            option: "repeats",
            reason: "must be at least 1".into(),
        });
    }
    if !(opts.max_sim_s.is_finite() && opts.max_sim_s > 0.0) {
        return Err(BenchError::Option {
            option: "max-sim-s",
            reason: format!("{} is not > 0", opts.max_sim_s),
        });
    }
    let service_options = ServiceLoadOptions {
        config: opts.config.clone(),
        scenario: opts.scenario.clone(),
        clients: opts.service_clients,
        seconds: opts.service_seconds,
    };
    service_options.check()?;
    let config = Config::load(&opts.config).map_err(|e| BenchError::Config(e.to_string()))?;
    let setup = Setup::from_config(&config);
    let scenario =
        Scenario::load(&opts.scenario).map_err(|e| BenchError::Scenario(e.to_string()))?;
    let settings = setup.detector;
    let landing = landing(&scenario, &setup, &settings, opts)?;
    let one_core = one_core_landing(&scenario, &setup, opts)?;
    let frames = landing.frames;
    if frames.is_empty() {
        return Err(BenchError::NoFrames);
    }
    let truth_frames: Vec<TruthFrame> = frames
        .iter()
        .zip(landing.truth.iter())
        .map(|(f, t)| TruthFrame {
            frame: f.clone(),
            truth_px: *t,
        })
        .collect();
    let full_frame_ratio_vs_c = ratio_vs_c(&landing.pad, &settings, &frames, opts.repeats)?;
    let photo = photo_frame(&opts.photo)?;
    let photo_pad = Detector::for_family(TagFamily::Tag36h11, &settings)?
        .pad()
        .clone();
    // One small frame: its minimum over a few repetitions swung from 0.8 to 1.8 run to run.
    let photo_repeats = opts.repeats.max(PHOTO_REPEATS);
    let photo_ratio_vs_c = ratio_vs_c(&photo_pad, &settings, &[photo], photo_repeats)?;
    let t = tracking::tracking(&landing.pad, &settings, &truth_frames, opts.repeats)?;
    let range = tracking::range_ladder(&setup, &scenario, &landing.pad, 40.0, 1000.0)?;
    #[cfg(feature = "kornia-peer")]
    let peer = kornia::kornia_peer(&setup, &landing.pad, &frames, &opts.photo, opts.repeats)?;
    let (latency_p50_ms, latency_p99_ms) = (
        percentile(&landing.latency_ms, 0.5),
        percentile(&landing.latency_ms, 0.99),
    );
    let service = service_load(&service_options)?;
    Ok(Report {
        full_frame_ratio_vs_c,
        photo_ratio_vs_c,
        tracking_speedup: t.speedup_while_tracking,
        tracking_speedup_with_acquisition: t.speedup_with_acquisition,
        tracking_corner_error_px: t.corner_error_vs_same_search_px,
        tracking_truth_error_px: t.truth_error_tracking.mean_px,
        full_frame_truth_error_px: t.truth_error_full_frame.mean_px,
        tracking_found: t.tracking_found,
        full_frame_found: t.full_frame_found,
        frames: frames.len(),
        tracking: t,
        range,
        latency_p50_ms,
        latency_p99_ms,
        loop_tick_p50_us: percentile(&landing.tick_us, 0.5),
        loop_tick_p99_us: percentile(&landing.tick_us, 0.99),
        sim_real_time_factor: landing.sim_s / landing.wall_s.max(1e-12),
        sim_real_time_factor_one_core: one_core.sim_s / one_core.cpu_s.max(1e-12),
        one_core_sim_s: one_core.sim_s,
        one_core_cpu_s: one_core.cpu_s,
        one_core_render_s: one_core.render_s,
        one_core_detect_s: one_core.detect_s,
        one_core_landing_mode: one_core.mode,
        sim_s: landing.sim_s,
        wall_s: landing.wall_s,
        wall_render_s: landing.render_s,
        wall_detect_s: landing.detect_s,
        wall_tick_s: landing.tick_s,
        landing_mode: landing.mode,
        quad_decimate: settings.quad_decimate,
        threads: settings.threads,
        #[cfg(feature = "kornia-peer")]
        kornia: peer,
        service,
    })
}

struct Landing {
    pad: PadLayout,
    frames: Vec<Frame>,
    /// The pad's true corners in each of `frames`.
    truth: Vec<Option<[[f64; 2]; 4]>>,
    latency_ms: Vec<f64>,
    tick_us: Vec<f64>,
    sim_s: f64,
    wall_s: f64,
    /// CPU time of the whole process over the landing, seconds.
    cpu_s: f64,
    render_s: f64,
    detect_s: f64,
    tick_s: f64,
    mode: Mode,
}

/// The landing flown on one core: one detector thread and OpenCV single-threaded for its
/// duration (restored after), timed in process CPU seconds.
fn one_core_landing(
    scenario: &Scenario,
    setup: &Setup,
    opts: &BenchOptions,
) -> Result<Landing, BenchError> {
    let settings = DetectorSettings {
        threads: 1,
        ..setup.detector
    };
    let cv = |e: opencv::Error| BenchError::Scenario(format!("OpenCV threads: {e}"));
    let before = opencv::core::get_num_threads().map_err(cv)?;
    opencv::core::set_num_threads(1).map_err(cv)?;
    let landing = landing(scenario, setup, &settings, opts);
    opencv::core::set_num_threads(before).map_err(cv)?;
    landing
}

/// CPU time consumed by the whole process so far (every thread).
fn process_cpu_time() -> Duration {
    cpu_time(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// CPU time consumed by the calling thread so far: its own work, without the time other
/// threads or processes held its core.
pub(crate) fn thread_cpu_time() -> Duration {
    cpu_time(libc::CLOCK_THREAD_CPUTIME_ID)
}

fn cpu_time(clock: libc::clockid_t) -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid out-pointer for the call's duration.
    let rc = unsafe { libc::clock_gettime(clock, &mut t) };
    if rc != 0 {
        return Duration::ZERO;
    }
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

/// One lock-step landing as `alight sim` flies it (the trials runner's loop, `run_watched`)
/// with `settings`, timed by parts; every frame the detector ran on is kept with the pad's true
/// corners (then thinned to `opts.frames`, evenly in time).
fn landing(
    scenario: &Scenario,
    setup: &Setup,
    settings: &DetectorSettings,
    opts: &BenchOptions,
) -> Result<Landing, BenchError> {
    let cpu = process_cpu_time();
    let mut scenario = scenario.clone();
    scenario.time_limit = Duration::from_secs_f64(opts.max_sim_s).min(scenario.time_limit);
    let setup = Setup {
        detector: *settings,
        ..setup.clone()
    };
    let mut watch = Timings::default();
    let run = run_watched(&scenario, &setup, scenario.seed, None, &mut watch)?;
    let cpu_s = process_cpu_time().saturating_sub(cpu).as_secs_f64();
    let pad = setup
        .pads
        .get(&scenario.pad.id)
        .cloned()
        .ok_or_else(|| BenchError::Scenario(format!("no pad `{}`", scenario.pad.id)))?;
    let (frames, truth) = thin(watch.kept, opts.frames).into_iter().unzip();
    Ok(Landing {
        pad,
        frames,
        truth,
        cpu_s,
        latency_ms: watch.latency_ms,
        tick_us: watch.tick_us,
        sim_s: run.sim_s,
        wall_s: run.wall_s,
        render_s: watch.render.as_secs_f64(),
        detect_s: watch.detect.as_secs_f64(),
        tick_s: watch.tick.as_secs_f64(),
        mode: run.modes.last().map_or(Mode::Idle, |m| m.1),
    })
}

/// What the bench measures of a lock-step landing as it is flown.
#[derive(Default)]
struct Timings {
    render: Duration,
    detect: Duration,
    tick: Duration,
    /// Each frame the detector read, with the pad's true corners in it.
    kept: Vec<(Frame, Option<[[f64; 2]; 4]>)>,
    /// The true corners of the frames rendered lately, by capture time.
    rendered: VecDeque<(Duration, Option<[[f64; 2]; 4]>)>,
    latency_ms: Vec<f64>,
    tick_us: Vec<f64>,
    /// Wall time of the detection delivered later (lock-step latency is simulated time).
    pending_detect: Option<Duration>,
}

impl Watch for Timings {
    fn rendered(&mut self, frame: &Frame, sim: &Sim, took: Duration) {
        self.render += took;
        self.rendered
            .push_back((frame.captured_at, sim.delivered_corners_px()));
        if self.rendered.len() > 64 {
            self.rendered.pop_front();
        }
    }

    fn detected(&mut self, frame: &Frame, _: &Detected, took: Duration) {
        self.detect += took;
        self.pending_detect = Some(took);
        let truth = self
            .rendered
            .iter()
            .rev()
            .find(|(t, _)| *t == frame.captured_at)
            .and_then(|(_, c)| *c);
        self.kept.push((frame.clone(), truth));
    }

    fn ticked(&mut self, tick: &Tick<'_>) -> ControlFlow<()> {
        self.tick += tick.took;
        self.tick_us.push(tick.took.as_secs_f64() * 1e6);
        if tick.delivered {
            if let Some(d) = self.pending_detect.take() {
                self.latency_ms.push((d + tick.took).as_secs_f64() * 1e3);
            }
        }
        ControlFlow::Continue(())
    }
}

/// Frames kept for the detector figures: groups of [`GROUP`] consecutive detector frames
/// spread evenly over the landing (order kept), about `n` frames in all. Tracking starts
/// afresh at each group's first frame, as after a search.
fn thin<T>(frames: Vec<T>, n: usize) -> Vec<T> {
    let groups = n.div_ceil(GROUP).max(1);
    if frames.len() <= groups * GROUP {
        return frames;
    }
    let step = (frames.len() - GROUP) as f64 / groups as f64;
    let starts: Vec<usize> = (0..groups).map(|i| (i as f64 * step) as usize).collect();
    frames
        .into_iter()
        .enumerate()
        .filter(|(i, _)| starts.iter().any(|s| (*s..*s + GROUP).contains(i)))
        .map(|(_, f)| f)
        .collect()
}

use tracking::GROUP;

/// Timed repetitions of the photograph at least (see `run`).
const PHOTO_REPEATS: usize = 25;

fn photo_frame(path: &std::path::Path) -> Result<Frame, BenchError> {
    let mat = load_gray(path)?;
    let view = mat_gray_view(&mat)?;
    let width = view.width;
    let data: Vec<u8> = (0..view.height as usize)
        .flat_map(|r| view.data[r * view.stride..r * view.stride + width as usize].to_vec())
        .collect();
    Ok(Frame {
        captured_at: Duration::ZERO,
        stamp: alight_vehicle::FrameStamp::Capture,
        sensor: alight_core::Sensor::Zoom,
        zoom: 2.0,
        gimbal: alight_core::GimbalAngles::DOWN,
        width,
        height: view.height,
        stride: width as usize,
        format: PixelFormat::Gray8,
        data: Arc::new(data),
    })
}

/// alight's full-frame detect over the bare call, same buffer and settings, interleaved.
fn ratio_vs_c(
    pad: &PadLayout,
    settings: &DetectorSettings,
    frames: &[Frame],
    repeats: usize,
) -> Result<f64, BenchError> {
    let mut ours = Detector::new(pad, settings)?;
    let mut bare = bare::Bare::new(pad, settings)?;
    let (mut a, mut b) = (0.0, 0.0);
    for f in frames {
        let (mut best_a, mut best_b) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..repeats {
            let t0 = Instant::now();
            std::hint::black_box(ours.detect(f)?);
            best_a = best_a.min(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            std::hint::black_box(bare.detect(f)?);
            best_b = best_b.min(t0.elapsed().as_secs_f64());
        }
        a += best_a;
        b += best_b;
    }
    Ok(a / b.max(1e-12))
}

/// Minimum time of `repeats` runs of `f`, s, and its last result.
pub(crate) fn best_of<T>(
    repeats: usize,
    mut f: impl FnMut() -> Result<T, BenchError>,
) -> Result<(f64, T), BenchError> {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let r = f()?;
        best = best.min(t0.elapsed().as_secs_f64());
        last = Some(r);
    }
    last.map(|r| (best, r)).ok_or(BenchError::NoFrames)
}

/// The `q` quantile (nearest rank) of `v`; 0 for no samples.
pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[rank - 1]
}

mod bare {
    //! libapriltag's detector driven directly through the vision crate's declarations: the
    //! reference the ratio is taken against (create, add families, set the same fields, detect,
    //! destroy the list). It keeps the library's own worker pool, which alight's `Detector`
    //! replaces (alight-vision's `pool` module): above one thread the ratio includes the two
    //! pools' difference, and the library's pool can crash in its first detection.

    use super::{ffi, BenchError};
    use alight_core::{DetectorSettings, PadLayout};
    use alight_vehicle::Frame;
    use alight_vision::ffi::{Family, ImageU8};
    use std::ptr::NonNull;

    pub struct Bare {
        td: NonNull<ffi::ApriltagDetector>,
        /// Must outlive `td` (destroyed after it in `Drop`).
        _families: Vec<Family>,
    }

    impl Bare {
        pub fn new(pad: &PadLayout, s: &DetectorSettings) -> Result<Bare, BenchError> {
            // SAFETY: plain constructor; null checked.
            let td = NonNull::new(unsafe { ffi::apriltag_detector_create() })
                .ok_or_else(|| BenchError::Bare("apriltag_detector_create failed".into()))?;
            let mut bare = Bare {
                td,
                _families: Vec::new(),
            };
            for f in pad.families() {
                let fam = Family::create(f)
                    .ok_or_else(|| BenchError::Bare(format!("family {f} not created")))?;
                // SAFETY: `td` and `fam` live; `fam` is kept until after `td` is destroyed.
                unsafe {
                    ffi::apriltag_detector_add_family_bits(
                        bare.td.as_ptr(),
                        fam.as_ptr(),
                        s.max_hamming as i32,
                    )
                };
                bare._families.push(fam);
            }
            // SAFETY: `td` is live and ours.
            unsafe {
                let d = bare.td.as_ptr();
                (*d).nthreads = s.threads as i32;
                (*d).quad_decimate = s.quad_decimate;
                (*d).quad_sigma = s.quad_sigma;
                (*d).refine_edges = s.refine_edges;
                (*d).decode_sharpening = s.decode_sharpening;
            }
            Ok(bare)
        }

        /// Detections found in the frame's gray plane.
        pub fn detect(&mut self, f: &Frame) -> Result<usize, BenchError> {
            let plane = f
                .gray_plane()
                .ok_or_else(|| BenchError::Bare("the bare reference needs gray frames".into()))?;
            let mut im = ImageU8 {
                width: i32::try_from(f.width).map_err(|e| BenchError::Bare(e.to_string()))?,
                height: i32::try_from(f.height).map_err(|e| BenchError::Bare(e.to_string()))?,
                stride: i32::try_from(f.stride).map_err(|e| BenchError::Bare(e.to_string()))?,
                buf: plane.as_ptr().cast_mut(),
            };
            // SAFETY: `td` live and ours; `im` points into `plane` (`stride * height` bytes,
            // checked by `gray_plane`), only read, alive for the call.
            unsafe {
                let list = ffi::apriltag_detector_detect(self.td.as_ptr(), &mut im);
                if list.is_null() {
                    return Err(BenchError::Bare("detect returned no list".into()));
                }
                let n = ffi::zarray_size(list);
                ffi::apriltag_detections_destroy(list);
                Ok(n as usize)
            }
        }
    }

    impl Drop for Bare {
        fn drop(&mut self) {
            // SAFETY: created by apriltag_detector_create, destroyed once, before the families.
            unsafe { ffi::apriltag_detector_destroy(self.td.as_ptr()) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&[3.0], 0.99), 3.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let opts = BenchOptions {
            config: "config/alight.toml".into(),
            scenario: "config/scenarios/visual-168m.toml".into(),
            photo: "x.jpg".into(),
            frames: 1,
            repeats: 1,
            max_sim_s: 10.0,
            service_clients: 1,
            service_seconds: 1.0,
        };
        assert!(matches!(
            run(&opts),
            Err(BenchError::Option {
                option: "frames",
                ..
            })
        ));
        let opts = BenchOptions {
            frames: 10,
            config: "/nonexistent/alight.toml".into(),
            ..opts
        };
        assert!(matches!(run(&opts), Err(BenchError::Config(_))));
    }
}
