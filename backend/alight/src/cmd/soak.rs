//! `alight soak [--json]`: back-to-back simulated landings under client load, faster than real
//! time, with the service's memory and loop tick over the run (see
//! `alight_bench::soak`). Exit code 2 for a bad option or configuration, 1 when the soak could
//! not run or missed a target (memory growth under 5 %, tick p99 steady within 20 %, every
//! landing landed, no panic, every client served).

use alight_bench::{soak, BenchError, Soak, SoakOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Targets: memory growth from after the first landing to the end, and the
/// drift of the loop tick p99 from the first quarter of the landings to the last.
const MAX_RSS_GROWTH_PCT: f64 = 5.0;
const MAX_TICK_P99_DRIFT_PCT: f64 = 20.0;

#[derive(clap::Args)]
pub struct Args {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// The scenario every landing starts from.
    #[arg(long, default_value = "config/scenarios/active-ir-15m.toml")]
    pub scenario: PathBuf,
    /// Simulated hours to go on for (no landing is armed after them).
    #[arg(long, default_value_t = 1.0)]
    pub sim_hours: f64,
    /// Stop after this many landings, if sooner.
    #[arg(long)]
    pub landings: Option<usize>,
    /// Loop-clock seconds per wall second, (0, 20].
    #[arg(long, default_value_t = 4.0)]
    pub time_scale: f64,
    /// Live-feed (WebSocket) clients.
    #[arg(long, default_value_t = 50)]
    pub live_clients: usize,
    /// MJPEG viewers.
    #[arg(long, default_value_t = 5)]
    pub video_clients: usize,
    /// API clients (`/api/status` at 10 Hz, `/metrics` and `/api/flights` each second).
    #[arg(long, default_value_t = 2)]
    pub status_clients: usize,
}

pub fn run(args: Args) -> ExitCode {
    let opts = SoakOptions {
        config: args.config,
        scenario: args.scenario,
        sim_seconds: args.sim_hours * 3600.0,
        max_landings: args.landings,
        time_scale: args.time_scale,
        live_clients: args.live_clients,
        video_clients: args.video_clients,
        status_clients: args.status_clients,
    };
    let soak = match soak(&opts) {
        Ok(s) => s,
        Err(e @ (BenchError::Option { .. } | BenchError::Config(_) | BenchError::Scenario(_))) => {
            eprintln!("alight soak: {e}");
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("alight soak: {e}");
            return ExitCode::FAILURE;
        }
    };
    if args.json {
        match serde_json::to_string(&soak) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("alight soak: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        print!("{}", summary(&soak));
    }
    let missed = missed_targets(&soak);
    for m in &missed {
        eprintln!("alight soak: target missed: {m}");
    }
    if missed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

fn summary(s: &Soak) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:.0} s simulated in {:.0} s ({:.1}x): {} landings, {} landed",
        s.sim_s,
        s.wall_s,
        s.sim_s / s.wall_s.max(1e-9),
        s.landings.len(),
        s.landed
    );
    let _ = writeln!(
        out,
        "resident memory: {} kB at the start, {} kB after the first landing, {} kB at the end \
         ({:+.2} %; {:+.2} % over the second half)",
        s.rss_start_kb,
        s.rss_after_first_landing_kb,
        s.rss_end_kb,
        s.rss_growth_pct,
        s.rss_growth_second_half_pct
    );
    let _ = writeln!(
        out,
        "loop tick p99 per landing after the first: {:.0}..{:.0} us, drift {:+.1} % (last \
         quarter's median over the first's); the loop thread's CPU time per tick: drift {:+.1} %",
        s.tick_p99_min_us, s.tick_p99_max_us, s.tick_p99_drift_pct, s.tick_cpu_p99_drift_pct
    );
    for (i, l) in s.landings.iter().enumerate() {
        let error = l
            .touchdown_error_m
            .map_or("-".to_string(), |e| format!("{e:.3} m"));
        let _ = writeln!(
            out,
            "  {:>3}: {:>7.1}..{:>7.1} s {:<8} error {:>8}  tick p50 {:>7.0} us  p99 {:>7.0} us  \
             (CPU {:>7.0} us)  overruns {}  rss {} kB",
            i + 1,
            l.armed_s,
            l.ended_s,
            l.ended_in.to_string(),
            error,
            l.tick_p50_us,
            l.tick_p99_us,
            l.tick_cpu_p99_us,
            l.overruns,
            l.rss_kb
        );
    }
    let _ = writeln!(
        out,
        "clients: {} live ({} messages, {} dropped), {} video ({} MB, {} dropped), {} API \
         requests ({} not 2xx, {} failed); panics {}",
        s.live_clients,
        s.live_messages,
        s.live_disconnects,
        s.video_clients,
        s.video_bytes / 1_000_000,
        s.video_disconnects,
        s.status_requests,
        s.api_non_2xx,
        s.api_errors,
        s.panics
    );
    out
}

fn missed_targets(s: &Soak) -> Vec<String> {
    let mut missed = Vec::new();
    if s.rss_growth_pct >= MAX_RSS_GROWTH_PCT {
        missed.push(format!(
            "memory grew {:.2} % (target < {MAX_RSS_GROWTH_PCT} %)",
            s.rss_growth_pct
        ));
    }
    if s.tick_p99_drift_pct.abs() > MAX_TICK_P99_DRIFT_PCT {
        missed.push(format!(
            "tick p99 drifted {:+.1} % (target within {MAX_TICK_P99_DRIFT_PCT} %)",
            s.tick_p99_drift_pct
        ));
    }
    if s.landed < s.landings.len() {
        missed.push(format!(
            "{} of {} landings landed",
            s.landed,
            s.landings.len()
        ));
    }
    let faults = s.live_disconnects + s.video_disconnects + s.api_non_2xx + s.api_errors;
    if faults > 0 || s.panics > 0 {
        missed.push(format!("{faults} client faults, {} panics", s.panics));
    }
    missed
}
