//! `alight bench [--json]`: alight's speed figures, see the `alight-bench` crate.
//! Text by default, one JSON object with a field per figure with `--json`. Exit code 2 for a
//! bad option or configuration, 1 when a measurement could not be made.

use alight_bench::{run as bench, BenchError, BenchOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// The approach scenario.
    #[arg(long, default_value = "config/scenarios/visual-168m.toml")]
    pub scenario: PathBuf,
    /// The real photograph (tag36h11).
    #[arg(
        long,
        default_value = "tests/data/apriltag-photos/34085369442_304b6bafd9_c.jpg"
    )]
    pub photo: PathBuf,
    /// Approach frames kept for the detector figures (fewer: faster).
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Timed repetitions per frame and detector (the minimum is kept).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Simulated seconds of the landing at most.
    #[arg(long, default_value_t = 600.0)]
    pub max_sim_s: f64,
    /// The running service under load: concurrent keep-alive `GET /api/status` clients.
    #[arg(long, default_value_t = 16)]
    pub service_clients: usize,
    /// The running service under load: seconds of each window (no load, then load).
    #[arg(long, default_value_t = 10.0)]
    pub service_seconds: f64,
}

pub fn run(args: Args) -> ExitCode {
    let opts = BenchOptions {
        config: args.config,
        scenario: args.scenario,
        photo: args.photo,
        frames: args.frames,
        repeats: args.repeats,
        max_sim_s: args.max_sim_s,
        service_clients: args.service_clients,
        service_seconds: args.service_seconds,
    };
    match bench(&opts) {
        Ok(report) if args.json => match serde_json::to_string(&report) {
            Ok(s) => {
                println!("{s}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Ok(r) => {
            println!(
                "full-frame detect / bare C: {:.3} (approach), {:.3} (photo)",
                r.full_frame_ratio_vs_c, r.photo_ratio_vs_c
            );
            println!(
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
            );
            let e = &r.tracking.equal_cpu;
            println!(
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
            );
            for b in &r.tracking.found_by_size {
                println!(
                    "  pad {:>5.0}..{:<5.0} px: {:>3} frames, full-frame {:>3}, tracking {:>3}",
                    b.min_side_px, b.max_side_px, b.frames, b.full_frame_found, b.tracking_found
                );
            }
            println!(
                "range (zoom camera at Z = {}): full frame to {:.0} m (pad {:.0} px), tracking \
                 to {:.0} m (pad {:.0} px)",
                r.range.zoom,
                r.range.full_frame_max_m,
                r.range.full_frame_min_side_px,
                r.range.tracking_max_m,
                r.range.tracking_min_side_px
            );
            println!(
                "latency frame -> command (lock-step wall clock): p50 {:.1} ms, p99 {:.1} ms",
                r.latency_p50_ms, r.latency_p99_ms
            );
            println!(
                "control tick: p50 {:.0} us, p99 {:.0} us",
                r.loop_tick_p50_us, r.loop_tick_p99_us
            );
            println!(
                "simulator real-time factor: {:.2} ({:.1} sim s in {:.1} s: render {:.1}, \
                 detect {:.1}, ticks {:.1}; ended in {})",
                r.sim_real_time_factor,
                r.sim_s,
                r.wall_s,
                r.wall_render_s,
                r.wall_detect_s,
                r.wall_tick_s,
                r.landing_mode.as_str()
            );
            println!(
                "one core: {:.2} sim s per CPU s ({:.1} sim s, {:.1} CPU s: render {:.1}, \
                 detect {:.1}; ended in {})",
                r.sim_real_time_factor_one_core,
                r.one_core_sim_s,
                r.one_core_cpu_s,
                r.one_core_render_s,
                r.one_core_detect_s,
                r.one_core_landing_mode.as_str()
            );
            #[cfg(feature = "kornia-peer")]
            println!(
                "kornia-apriltag {} / bare C time, one thread: {:.2} (decimate 2), {:.2} \
                 (decimate 1); {:.2} with {} threads; corners within {:.2} px of C",
                r.kornia.kornia_version,
                r.kornia.kornia_vs_c_time_ratio_d2,
                r.kornia.kornia_vs_c_time_ratio_d1,
                r.kornia.kornia_vs_c_time_ratio_d2_threads,
                r.kornia.threads,
                r.kornia.kornia_corner_diff_px
            );
            let s = &r.service;
            let ms = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1}"));
            println!(
                "service, /api/status from {} clients for {:.0} s: {:.0} req/s, p50 {:.2} ms, \
                 p99 {:.2} ms, {} non-2xx, {} failed",
                s.status_clients,
                s.status_window_s,
                s.status_rps,
                s.status_p50_ms,
                s.status_p99_ms,
                s.status_non_2xx,
                s.status_errors
            );
            println!(
                "service loop tick: p50 {:.0} us, p99 {:.0} us under load; p50 {:.0} us, \
                 p99 {:.0} us without (overruns {} / {})",
                s.loop_tick_p50_under_load_us,
                s.loop_tick_p99_under_load_us,
                s.loop_tick_p50_no_load_us,
                s.loop_tick_p99_no_load_us,
                s.loop_overruns_under_load,
                s.loop_overruns_no_load
            );
            println!(
                "service latency frame -> command: p50 {} ms, p99 {} ms under load ({} samples); \
                 p50 {} ms, p99 {} ms without ({} samples); ended in {}",
                ms(s.service_latency_p50_ms),
                ms(s.service_latency_p99_ms),
                s.service_latency_samples,
                ms(s.service_latency_p50_no_load_ms),
                ms(s.service_latency_p99_no_load_ms),
                s.service_latency_samples_no_load,
                s.service_mode_at_end.as_str()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                BenchError::Option { .. } | BenchError::Config(_) | BenchError::Scenario(_) => {
                    ExitCode::from(2)
                }
                _ => ExitCode::FAILURE,
            }
        }
    }
}
