//! The report as text: `alight bench` without `--json`, a line per group of figures.

use crate::{Report, ServiceLoad};
use std::fmt::{self, Formatter};

impl fmt::Display for Report {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        detectors(self, f)?;
        landing(self, f)?;
        service(&self.service, f)
    }
}

/// alight's detector against the bare C library, the tracker, detections by pad size, range.
fn detectors(r: &Report, f: &mut Formatter<'_>) -> fmt::Result {
    writeln!(
        f,
        "full-frame detect / bare C: {:.3} (approach), {:.3} (photo)",
        r.full_frame_ratio_vs_c, r.photo_ratio_vs_c
    )?;
    writeln!(
        f,
        "tracking: {:.1}x faster while tracking ({} of {} frames in a region), {:.1}x \
         with acquisitions; region vs whole frame searched alike: {:.2} px; mean \
         corner error vs truth {:.2} px tracking, {:.2} px full frame; found {} vs \
         full-frame {}",
        r.tracking_speedup,
        r.tracking.roi_frames,
        r.frames,
        r.tracking_speedup_with_acquisition,
        r.tracking_corner_error_px,
        r.tracking_truth_error_px,
        r.full_frame_truth_error_px,
        r.tracking_found,
        r.full_frame_found
    )?;
    let e = &r.tracking.equal_cpu;
    writeln!(
        f,
        "tracking at equal CPU (one thread each, {}x{}): {:.1}x while tracking, {:.1}x \
         with acquisitions; CPU per frame: whole frame {:.1} ms, tracking {:.1} ms, \
         region detector {:.2} ms (one core); misses: whole frame {}, tracking {}",
        e.width,
        e.height,
        e.speedup_while_tracking,
        e.speedup_with_acquisition,
        e.full_frame_cpu_ms_per_frame,
        e.tracking_cpu_ms_per_frame,
        e.region_cpu_ms_per_frame,
        e.full_frame_misses,
        e.tracking_misses
    )?;
    for b in &r.tracking.found_by_size {
        writeln!(
            f,
            "  pad {:>5.0}..{:<5.0} px: {:>3} frames, full-frame {:>3}, tracking {:>3}",
            b.min_side_px, b.max_side_px, b.frames, b.full_frame_found, b.tracking_found
        )?;
    }
    writeln!(
        f,
        "range (zoom camera at Z = {}): full frame to {:.0} m (pad {:.0} px), tracking \
         to {:.0} m (pad {:.0} px)",
        r.range.zoom,
        r.range.full_frame_max_m,
        r.range.full_frame_min_side_px,
        r.range.tracking_max_m,
        r.range.tracking_min_side_px
    )?;
    Ok(())
}

/// The lock-step landing: latency, the control tick, real-time factors (and the kornia peer).
fn landing(r: &Report, f: &mut Formatter<'_>) -> fmt::Result {
    writeln!(
        f,
        "latency frame -> command (lock-step wall clock): p50 {:.1} ms, p99 {:.1} ms",
        r.latency_p50_ms, r.latency_p99_ms
    )?;
    writeln!(
        f,
        "control tick: p50 {:.0} us, p99 {:.0} us",
        r.loop_tick_p50_us, r.loop_tick_p99_us
    )?;
    writeln!(
        f,
        "simulator real-time factor: {:.2} ({:.1} sim s in {:.1} s: render {:.1}, \
         detect {:.1}, ticks {:.1}; ended in {})",
        r.sim_real_time_factor,
        r.sim_s,
        r.wall_s,
        r.wall_render_s,
        r.wall_detect_s,
        r.wall_tick_s,
        r.landing_mode.as_str()
    )?;
    writeln!(
        f,
        "one core: {:.2} sim s per CPU s ({:.1} sim s, {:.1} CPU s: render {:.1}, \
         detect {:.1}; ended in {})",
        r.sim_real_time_factor_one_core,
        r.one_core_sim_s,
        r.one_core_cpu_s,
        r.one_core_render_s,
        r.one_core_detect_s,
        r.one_core_landing_mode.as_str()
    )?;
    #[cfg(feature = "kornia-peer")]
    writeln!(
        f,
        "kornia-apriltag {} / bare C time, one thread: {:.2} (decimate 2), {:.2} \
         (decimate 1); {:.2} with {} threads; corners within {:.2} px of C",
        r.kornia.kornia_version,
        r.kornia.kornia_vs_c_time_ratio_d2,
        r.kornia.kornia_vs_c_time_ratio_d1,
        r.kornia.kornia_vs_c_time_ratio_d2_threads,
        r.kornia.threads,
        r.kornia.kornia_corner_diff_px
    )?;
    #[cfg(not(feature = "kornia-peer"))]
    writeln!(
        f,
        "kornia-apriltag peer: not built (`cargo run --release --features kornia-peer -- bench` \
         adds it)"
    )?;
    Ok(())
}

/// The running service under `/api/status` load.
fn service(s: &ServiceLoad, f: &mut Formatter<'_>) -> fmt::Result {
    let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
    writeln!(
        f,
        "service, /api/status from {} clients for {:.0} s: {:.0} req/s, p50 {:.2} ms, \
         p99 {:.2} ms, {} non-2xx, {} failed",
        s.status_clients,
        s.status_window_s,
        s.status_rps,
        s.status_p50_ms,
        s.status_p99_ms,
        s.status_non_2xx,
        s.status_errors
    )?;
    writeln!(
        f,
        "service loop tick: p50 {:.0} us, p99 {:.0} us under load; p50 {:.0} us, \
         p99 {:.0} us without (overruns {} / {})",
        s.loop_tick_p50_under_load_us,
        s.loop_tick_p99_under_load_us,
        s.loop_tick_p50_no_load_us,
        s.loop_tick_p99_no_load_us,
        s.loop_overruns_under_load,
        s.loop_overruns_no_load
    )?;
    writeln!(
        f,
        "service latency frame -> command: p50 {} ms, p99 {} ms under load ({} samples); \
         p50 {} ms, p99 {} ms without ({} samples); ended in {}",
        ms(s.service_latency_p50_ms),
        ms(s.service_latency_p99_ms),
        s.service_latency_samples,
        ms(s.service_latency_p50_no_load_ms),
        ms(s.service_latency_p99_no_load_ms),
        s.service_latency_samples_no_load,
        s.service_mode_at_end.as_str()
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracking::{size_bins, EqualCpu, ErrorStats, RangeFigures, TrackingFigures};
    use alight_core::{Mode, Sensor};

    fn report() -> Report {
        let mut found_by_size = size_bins();
        found_by_size[2].frames = 17;
        Report {
            full_frame_ratio_vs_c: 1.0123,
            photo_ratio_vs_c: 0.9876,
            tracking_speedup: 4.25,
            tracking_speedup_with_acquisition: 3.5,
            tracking_corner_error_px: 0.125,
            tracking_truth_error_px: 0.5,
            full_frame_truth_error_px: 0.75,
            tracking_found: 38,
            full_frame_found: 39,
            frames: 40,
            tracking: TrackingFigures {
                speedup_while_tracking: 4.25,
                speedup_with_acquisition: 3.5,
                roi_frames: 31,
                frames: 40,
                roi_decimation: vec![[1, 31]],
                corner_error_vs_same_search_px: 0.125,
                corner_error_vs_configured_px: 0.25,
                truth_error_tracking: ErrorStats::default(),
                truth_error_full_frame: ErrorStats::default(),
                full_frame_found: 39,
                tracking_found: 38,
                found_by_size,
                equal_cpu: EqualCpu {
                    width: 1920,
                    height: 1080,
                    ..EqualCpu::default()
                },
            },
            range: RangeFigures {
                sensor: Sensor::Zoom,
                zoom: 2.0,
                full_frame_max_m: 412.0,
                full_frame_min_side_px: 11.0,
                tracking_max_m: 655.0,
                tracking_min_side_px: 7.0,
                steps: Vec::new(),
            },
            latency_p50_ms: 41.5,
            latency_p99_ms: 88.25,
            loop_tick_p50_us: 120.0,
            loop_tick_p99_us: 480.0,
            sim_real_time_factor: 1.75,
            sim_real_time_factor_one_core: 0.625,
            one_core_sim_s: 95.0,
            one_core_cpu_s: 152.0,
            one_core_render_s: 60.0,
            one_core_detect_s: 80.0,
            one_core_landing_mode: Mode::Landed,
            sim_s: 95.0,
            wall_s: 54.3,
            wall_render_s: 20.0,
            wall_detect_s: 30.0,
            wall_tick_s: 1.5,
            landing_mode: Mode::Landed,
            quad_decimate: 2.0,
            threads: 4,
            #[cfg(feature = "kornia-peer")]
            kornia: crate::kornia::KorniaPeer::default(),
            service: ServiceLoad {
                status_clients: 16,
                status_window_s: 10.0,
                status_requests: 52_000,
                status_rps: 5200.0,
                status_p50_ms: 2.5,
                status_p99_ms: 9.75,
                status_non_2xx: 0,
                status_errors: 0,
                loop_tick_p50_under_load_us: 900.0,
                loop_tick_p99_under_load_us: 4100.0,
                loop_tick_p50_no_load_us: 700.0,
                loop_tick_p99_no_load_us: 2900.0,
                loop_overruns_under_load: 3,
                loop_overruns_no_load: 1,
                service_latency_p50_ms: Some(62.5),
                service_latency_p99_ms: None,
                service_latency_samples: 70,
                service_latency_p50_no_load_ms: Some(48.0),
                service_latency_p99_no_load_ms: Some(91.0),
                service_latency_samples_no_load: 71,
                service_mode_at_end: Mode::Descent,
            },
        }
    }

    #[test]
    fn the_text_report_gives_each_figure_once_on_its_line() {
        let text = report().to_string();
        let lines: Vec<&str> = text.lines().collect();
        let line = |start: &str| -> &str {
            let found: Vec<&&str> = lines.iter().filter(|l| l.starts_with(start)).collect();
            assert_eq!(found.len(), 1, "one line starting {start:?} in\n{text}");
            found[0]
        };
        assert_eq!(
            line("full-frame detect / bare C:"),
            "full-frame detect / bare C: 1.012 (approach), 0.988 (photo)"
        );
        assert!(
            line("tracking: 4.2x faster while tracking (31 of 40 frames")
                .contains("3.5x with acquisitions; region vs whole frame searched alike: 0.12 px")
        );
        assert!(line("tracking at equal CPU (one thread each, 1920x1080)").contains("misses"));
        assert!(
            text.contains("\n  pad    16..32    px:  17 frames, full-frame   0, tracking   0\n")
        );
        assert!(line("range (zoom camera at Z = 2)").contains("full frame to 412 m (pad 11 px)"));
        assert_eq!(
            line("latency frame -> command"),
            "latency frame -> command (lock-step wall clock): p50 41.5 ms, p99 88.2 ms"
        );
        assert!(line("simulator real-time factor: 1.75").ends_with("ended in landed)"));
        assert!(line("one core: 0.62 sim s per CPU s").contains("152.0 CPU s"));
        assert!(line("service, /api/status from 16 clients").contains("5200 req/s"));
        assert!(line("service loop tick:").contains("(overruns 3 / 1)"));
        assert!(line("service latency frame -> command:")
            .contains("p50 62.5 ms, p99 - ms under load (70 samples)"));
        assert!(text.ends_with("ended in descent\n"), "{text}");
        assert_eq!(lines.len(), 12 + size_bins().len());
    }
}
