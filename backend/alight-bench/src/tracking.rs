//! Tracking figures: the [`Tracker`] against full-frame detection on the approach frames
//! (speed, corners against each other and against the simulator's truth, detections by pad
//! size), and a range ladder that recedes from the pad until each detector loses it.

use crate::{best_of, BenchError};
use alight_core::{DetectorSettings, PadLayout, Sensor};
use alight_sim::{Scenario, Sim};
use alight_trials::Setup;
use alight_vehicle::Frame;
use alight_vision::{Detector, FrameDetections, Searched, Tracker, TrackerSettings};
use serde::Serialize;
use std::time::Instant;

/// A frame offered to the detector along the approach, with the pad's true corners in it
/// (from the simulator at capture; `None` when the pad is hidden or out of range).
#[derive(Debug, Clone)]
pub struct TruthFrame {
    pub frame: Frame,
    pub truth_px: Option<[[f64; 2]; 4]>,
}

/// Consecutive detector frames per group of the approach: tracking starts afresh at each
/// group's first frame (an acquisition, searched whole) and tracks through the rest.
pub const GROUP: usize = 10;

/// Corner error statistics, pixels: each detected pad corner against the nearest true one.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ErrorStats {
    pub frames: usize,
    pub mean_px: f64,
    pub max_px: f64,
}

impl ErrorStats {
    fn add(&mut self, e: &[f64]) {
        for &x in e {
            self.mean_px += x;
            self.max_px = self.max_px.max(x);
        }
        self.frames += 1;
    }

    fn finish(mut self) -> Self {
        if self.frames > 0 {
            self.mean_px /= (4 * self.frames) as f64;
        }
        self
    }
}

/// Detections in one band of pad sizes.
#[derive(Debug, Clone, Serialize)]
pub struct SizeBin {
    pub min_side_px: f64,
    pub max_side_px: f64,
    pub frames: usize,
    pub full_frame_found: usize,
    pub tracking_found: usize,
}

/// Pad-size bands of [`SizeBin`] (largest side of the pad's box, px).
pub const SIZE_EDGES: [f64; 10] = [
    0.0,
    8.0,
    16.0,
    32.0,
    64.0,
    128.0,
    256.0,
    512.0,
    1024.0,
    f64::INFINITY,
];

/// Empty bins over [`SIZE_EDGES`].
pub fn size_bins() -> Vec<SizeBin> {
    SIZE_EDGES
        .windows(2)
        .map(|w| SizeBin {
            min_side_px: w[0],
            max_side_px: w[1],
            frames: 0,
            full_frame_found: 0,
            tracking_found: 0,
        })
        .collect()
}

/// The tracker against full-frame detection over the approach frames.
#[derive(Debug, Clone, Serialize)]
pub struct TrackingFigures {
    /// Full-frame time over tracking time on the frames the tracker searched as a region
    /// (while tracking, acquisitions excluded).
    pub speedup_while_tracking: f64,
    /// The same over every frame, acquisitions (whole-frame searches) included.
    pub speedup_with_acquisition: f64,
    /// Frames searched as a region and found there, of `frames`.
    pub roi_frames: usize,
    pub frames: usize,
    /// Region frames by the region's decimation: `[d, frames]`.
    pub roi_decimation: Vec<[u32; 2]>,
    /// Largest pad-corner distance between the region's detection and the whole frame
    /// searched with the region's settings (its decimation, edge refinement): what taking a
    /// region changes, px.
    pub corner_error_vs_same_search_px: f64,
    /// Largest pad-corner distance between tracking and the configured full-frame detection,
    /// px (mostly the configured detector's own error at decimate 2 without refinement: see
    /// the truth figures).
    pub corner_error_vs_configured_px: f64,
    /// Against the simulator's true corners: tracking, and the configured full frame.
    pub truth_error_tracking: ErrorStats,
    pub truth_error_full_frame: ErrorStats,
    pub full_frame_found: usize,
    pub tracking_found: usize,
    pub found_by_size: Vec<SizeBin>,
    /// At equal CPU: the whole-frame detector and the tracker (its acquisitions included) each
    /// on ONE thread, process CPU time per frame.
    pub equal_cpu: EqualCpu,
}

/// The tracking speed-up at equal CPU (both detectors on one thread), with the misses that
/// buy it.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct EqualCpu {
    /// Frame width and height of the approach frames (the target is stated at 1080p).
    pub width: u32,
    pub height: u32,
    /// Whole frame, one thread: CPU ms per frame over every frame.
    pub full_frame_cpu_ms_per_frame: f64,
    /// Tracker, one thread (acquisitions searched whole included): CPU ms per frame.
    pub tracking_cpu_ms_per_frame: f64,
    /// The region detector alone: CPU ms per frame searched as a region (one core).
    pub region_cpu_ms_per_frame: f64,
    /// The whole frame's CPU time over the tracker's on the frames searched as a region.
    pub speedup_while_tracking: f64,
    /// The same over every frame, acquisitions included.
    pub speedup_with_acquisition: f64,
    /// Frames with the pad in view (truth) where each found nothing.
    pub full_frame_misses: usize,
    pub tracking_misses: usize,
}

/// Run the tracker over `frames` in order (reset at each group of [`GROUP`]) against
/// full-frame detection of each. The scored tracker run continues the track from the
/// previous frame; further repetitions time a second tracker brought to the same track by
/// detecting the previous frame first (the minimum is kept).
pub fn tracking(
    pad: &PadLayout,
    settings: &DetectorSettings,
    frames: &[TruthFrame],
    repeats: usize,
) -> Result<TrackingFigures, BenchError> {
    let tracker_settings = TrackerSettings::default();
    let mut full = Detector::new(pad, settings)?;
    let mut tracker = Tracker::new(pad, settings, tracker_settings, None)?;
    let mut shadow = Tracker::new(pad, settings, tracker_settings, None)?;
    // The whole frame searched the way the region is (one thread, refined, decimation set
    // per frame), for the corner comparison only.
    let mut same = Detector::new(
        pad,
        &DetectorSettings {
            threads: tracker_settings.threads,
            refine_edges: tracker_settings.refine_edges,
            ..*settings
        },
    )?;
    let (mut full_all, mut track_all, mut full_roi, mut track_roi) = (0.0, 0.0, 0.0, 0.0);
    let (mut err_same, mut err_cfg) = (0.0_f64, 0.0_f64);
    let (mut truth_track, mut truth_full) = (ErrorStats::default(), ErrorStats::default());
    let (mut full_found, mut tracking_found, mut roi_frames) = (0, 0, 0);
    let mut roi_decimation: Vec<[u32; 2]> = Vec::new();
    let mut bins = size_bins();
    let mut prev: Option<&Frame> = None;
    for (i, tf) in frames.iter().enumerate() {
        let f = &tf.frame;
        if i % GROUP == 0 {
            tracker.reset();
            prev = None;
        }
        let (best_full, whole) = best_of(repeats, || Ok(full.detect(f)?))?;
        let t0 = Instant::now();
        let tracked = tracker.detect(f)?;
        let mut best_track = t0.elapsed().as_secs_f64();
        let searched = tracker.last_searched();
        for _ in 1..repeats {
            shadow.reset();
            if let Some(p) = prev {
                shadow.detect(p)?;
            }
            let t0 = Instant::now();
            std::hint::black_box(shadow.detect(f)?);
            best_track = best_track.min(t0.elapsed().as_secs_f64());
        }
        full_all += best_full;
        track_all += best_track;
        if let Some(Searched::Roi { quad_decimate, .. }) = searched {
            roi_frames += 1;
            full_roi += best_full;
            track_roi += best_track;
            let d = quad_decimate.round() as u32;
            match roi_decimation.iter_mut().find(|e| e[0] == d) {
                Some(e) => e[1] += 1,
                None => roi_decimation.push([d, 1]),
            }
            same.set_quad_decimate(quad_decimate)?;
            if let Some(e) = corner_error(&tracked, &same.detect(f)?) {
                err_same = err_same.max(e);
            }
        }
        if let Some(e) = corner_error(&tracked, &whole) {
            err_cfg = err_cfg.max(e);
        }
        if let Some(truth) = &tf.truth_px {
            if let Some(p) = &tracked.pad {
                truth_track.add(&nearest_corner_distances(&p.corners_px, truth));
            }
            if let Some(p) = &whole.pad {
                truth_full.add(&nearest_corner_distances(&p.corners_px, truth));
            }
        }
        let side = whole
            .pad
            .as_ref()
            .or(tracked.pad.as_ref())
            .map(|p| box_side_px(&p.corners_px))
            .or(tf.truth_px.as_ref().map(box_side_px));
        if let Some(bin) = side.and_then(|s| {
            bins.iter_mut()
                .find(|b| s >= b.min_side_px && s < b.max_side_px)
        }) {
            bin.frames += 1;
            bin.full_frame_found += usize::from(whole.pad.is_some());
            bin.tracking_found += usize::from(tracked.pad.is_some());
        }
        full_found += usize::from(whole.pad.is_some());
        tracking_found += usize::from(tracked.pad.is_some());
        prev = Some(f);
    }
    bins.retain(|b| b.frames > 0);
    roi_decimation.sort_unstable();
    let equal_cpu = equal_cpu(pad, settings, frames)?;
    Ok(TrackingFigures {
        speedup_while_tracking: full_roi / track_roi.max(1e-12),
        speedup_with_acquisition: full_all / track_all.max(1e-12),
        roi_frames,
        frames: frames.len(),
        roi_decimation,
        corner_error_vs_same_search_px: err_same,
        corner_error_vs_configured_px: err_cfg,
        truth_error_tracking: truth_track.finish(),
        truth_error_full_frame: truth_full.finish(),
        full_frame_found: full_found,
        tracking_found,
        found_by_size: bins,
        equal_cpu,
    })
}

/// [`EqualCpu`]: the whole-frame detector and the tracker with the configured settings but
/// one thread, each frame timed in process CPU time (so a detector's worker threads would
/// count too), groups of [`GROUP`] as in [`tracking`].
pub fn equal_cpu(
    pad: &PadLayout,
    settings: &DetectorSettings,
    frames: &[TruthFrame],
) -> Result<EqualCpu, BenchError> {
    let one = DetectorSettings {
        threads: 1,
        ..*settings
    };
    let mut full = Detector::new(pad, &one)?;
    let tracker_settings = TrackerSettings {
        threads: 1,
        ..TrackerSettings::default()
    };
    let mut tracker = Tracker::new(pad, &one, tracker_settings, None)?;
    let cpu = |f: &mut dyn FnMut() -> Result<FrameDetections, BenchError>| {
        let t0 = crate::process_cpu_time();
        let d = f()?;
        Ok::<_, BenchError>(((crate::process_cpu_time() - t0).as_secs_f64(), d))
    };
    let mut out = EqualCpu::default();
    let (mut full_all, mut track_all, mut full_roi, mut track_roi) = (0.0, 0.0, 0.0, 0.0);
    let mut roi_frames = 0usize;
    for (i, tf) in frames.iter().enumerate() {
        let f = &tf.frame;
        (out.width, out.height) = (f.width, f.height);
        if i % GROUP == 0 {
            tracker.reset();
        }
        let (c_full, whole) = cpu(&mut || Ok(full.detect(f)?))?;
        let (c_track, tracked) = cpu(&mut || Ok(tracker.detect(f)?))?;
        full_all += c_full;
        track_all += c_track;
        if let Some(Searched::Roi { .. }) = tracker.last_searched() {
            roi_frames += 1;
            full_roi += c_full;
            track_roi += c_track;
        }
        if tf.truth_px.is_some() {
            out.full_frame_misses += usize::from(whole.pad.is_none());
            out.tracking_misses += usize::from(tracked.pad.is_none());
        }
    }
    let n = frames.len().max(1) as f64;
    out.full_frame_cpu_ms_per_frame = 1e3 * full_all / n;
    out.tracking_cpu_ms_per_frame = 1e3 * track_all / n;
    out.region_cpu_ms_per_frame = 1e3 * track_roi / roi_frames.max(1) as f64;
    out.speedup_while_tracking = full_roi / track_roi.max(1e-12);
    out.speedup_with_acquisition = full_all / track_all.max(1e-12);
    Ok(out)
}

/// Each corner of `a`'s distance to the nearest corner of `b`, px (detectors and the
/// simulator order corners each their own way).
pub(crate) fn nearest_corner_distances(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> [f64; 4] {
    a.map(|p| {
        b.iter()
            .map(|q| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(f64::INFINITY, f64::min)
    })
}

/// The larger side of the corners' bounding box, px.
pub fn box_side_px(c: &[[f64; 2]; 4]) -> f64 {
    let span = |k: usize| {
        let v = c.map(|p| p[k]);
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    span(0).max(span(1))
}

fn corner_error(a: &FrameDetections, b: &FrameDetections) -> Option<f64> {
    let (pa, pb) = (a.pad.as_ref()?, b.pad.as_ref()?);
    Some(
        pa.corners_px
            .iter()
            .zip(pb.corners_px.iter())
            .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
            .fold(0.0, f64::max),
    )
}

/// One step of the range ladder.
#[derive(Debug, Clone, Serialize)]
pub struct RangeStep {
    /// Camera to pad centre, m.
    pub slant_m: f64,
    /// The pad's true box side in the frame, px.
    pub side_px: f64,
    pub full_frame: bool,
    pub tracking: bool,
}

/// How far each detector keeps the pad as the drone recedes from it.
#[derive(Debug, Clone, Serialize)]
pub struct RangeFigures {
    pub sensor: Sensor,
    pub zoom: f64,
    /// Farthest slant range (m) and pad side (px) reached before the first miss.
    pub full_frame_max_m: f64,
    pub full_frame_min_side_px: f64,
    pub tracking_max_m: f64,
    pub tracking_min_side_px: f64,
    pub steps: Vec<RangeStep>,
}

/// Recede from the pad along the scenario's line of sight (its start's depression angle and
/// bearing), the zoom camera at its widest and aimed at the pad, from `near_m` slant range by
/// 6 % a step until both the full frame and the tracker (continuing its track step to step)
/// have missed the pad, at most `far_m`. Frames are rendered by the simulator (its noise and
/// blur) and read by the real detector.
pub fn range_ladder(
    setup: &Setup,
    scenario: &Scenario,
    pad: &PadLayout,
    near_m: f64,
    far_m: f64,
) -> Result<RangeFigures, BenchError> {
    let settings = &setup.detector;
    let mut full = Detector::new(pad, settings)?;
    let mut tracker = Tracker::new(pad, settings, TrackerSettings::default(), None)?;
    let zoom = setup.hardware.rig.sensor(Sensor::Zoom).zoom_range().0;
    let depression = scenario
        .start
        .altitude_m
        .atan2(scenario.start.distance_m.max(1e-6));
    let mut steps = Vec::new();
    let mut slant = near_m;
    let (mut full_lost, mut track_lost) = (false, false);
    let (mut full_max, mut full_side, mut track_max, mut track_side) =
        (0.0, f64::NAN, 0.0, f64::NAN);
    while slant <= far_m && !(full_lost && track_lost) {
        let mut s = scenario.clone();
        s.faults.clear();
        s.sensor = Sensor::Zoom;
        s.zoom = zoom;
        s.start.distance_m = slant * depression.cos();
        s.start.altitude_m = slant * depression.sin();
        s.start.heading_deg = s.start.bearing_deg;
        s.start.gimbal_yaw_deg = 0.0;
        s.start.gimbal_pitch_deg = -depression.to_degrees();
        let mut sim = Sim::new(&s, setup.hardware.clone(), pad.clone())
            .map_err(|e| BenchError::Scenario(e.to_string()))?;
        let Some(truth) = sim.pad_corners_px() else {
            break;
        };
        let frame = sim
            .render_now()
            .map_err(|e| BenchError::Scenario(e.to_string()))?;
        let by_full = full.detect(&frame)?.pad.is_some();
        let by_tracker = tracker.detect(&frame)?.pad.is_some();
        let side_px = box_side_px(&truth);
        if !by_full {
            full_lost = true;
        } else if !full_lost {
            (full_max, full_side) = (slant, side_px);
        }
        if !by_tracker {
            track_lost = true;
        } else if !track_lost {
            (track_max, track_side) = (slant, side_px);
        }
        steps.push(RangeStep {
            slant_m: slant,
            side_px,
            full_frame: by_full,
            tracking: by_tracker,
        });
        slant *= 1.06;
    }
    Ok(RangeFigures {
        sensor: Sensor::Zoom,
        zoom,
        full_frame_max_m: full_max,
        full_frame_min_side_px: full_side,
        tracking_max_m: track_max,
        tracking_min_side_px: track_side,
        steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_side_is_the_larger_span() {
        assert_eq!(
            box_side_px(&[[0.0, 0.0], [10.0, 0.0], [10.0, 4.0], [0.0, 4.0]]),
            10.0
        );
    }

    #[test]
    fn truth_errors_match_corners_in_any_order() {
        let truth = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let detected = [[10.0, 10.5], [0.0, 10.0], [0.3, 0.4], [10.0, 0.0]];
        assert_eq!(
            nearest_corner_distances(&detected, &truth),
            [0.5, 0.0, 0.5, 0.0]
        );
        let mut s = ErrorStats::default();
        s.add(&nearest_corner_distances(&detected, &truth));
        let s = s.finish();
        assert_eq!((s.frames, s.mean_px, s.max_px), (1, 0.25, 0.5));
    }

    use alight_sim::Hardware;
    use alight_vehicle::Vehicle;
    use std::path::Path;

    /// 1080p approach frames of the zoom sensor at the detector's pace, with their truth.
    fn approach_frames(n: usize) -> (PadLayout, Vec<TruthFrame>) {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pads");
        let pads = alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap();
        let text = "name = \"a\"\ntime_limit_s = 60\n[start]\ndistance_m = 30\naltitude_m = 20\n\
                    bearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -33.7\n[pad]\n\
                    id = \"visual\"\nside_m = 1.0\n[camera]\nsensor = \"zoom\"\nzoom = 3\n";
        let s = Scenario::parse(text, Path::new("a.toml")).unwrap();
        let pad = pads["visual"].clone();
        let mut sim = Sim::new(&s, Hardware::h20t(), pad.clone()).unwrap();
        sim.obtain_authority().unwrap();
        let mut frames = Vec::new();
        while frames.len() < n {
            sim.send_velocity(alight_core::Velocity {
                forward_mps: 1.0,
                right_mps: 0.0,
                up_mps: 0.0,
                yaw_rate_dps: 0.0,
            })
            .unwrap();
            for _ in 0..3 {
                sim.advance(std::time::Duration::from_millis(50));
            }
            let truth_px = sim.pad_corners_px();
            frames.push(TruthFrame {
                frame: sim.render_now().unwrap(),
                truth_px,
            });
        }
        (pad, frames)
    }

    #[test]
    fn tracking_is_faster_than_the_whole_frame_at_equal_cpu() {
        let (pad, frames) = approach_frames(20);
        let settings = DetectorSettings::default();
        let e = equal_cpu(&pad, &settings, &frames).unwrap();
        eprintln!("{e:?}");
        assert_eq!((e.width, e.height), (1920, 1080));
        assert_eq!(e.full_frame_misses, 0, "{e:?}");
        assert!(e.tracking_misses <= 1, "{e:?}");
        assert!(e.speedup_while_tracking > 3.0, "{e:?}");
        assert!(e.speedup_with_acquisition < e.speedup_while_tracking);
    }
}
