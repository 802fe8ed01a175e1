//! A long day on the aircraft, faster than real time: `alight soak`.
//!
//! [`soak`] starts the service in-process as `alight serve` does (router, loop runner, recorder,
//! video encoder, the simulated pilot from the configuration) at `time_scale` times real time,
//! connects `live_clients` WebSocket clients and `video_clients` MJPEG viewers that read all
//! they are sent, and `status_clients` that poll `/api/status` at 10 Hz and `/metrics` and
//! `/api/flights` each second. An operator task arms a landing whenever the last one has ended;
//! between landings the world's pilot carries the aircraft back to the scenario's start
//! ([`alight_sim::Sim::relaunch`]). This goes on until `sim_seconds` of simulated time have
//! passed. Nothing of the service restarts in between: the clients stay connected, the
//! recorder writes one log per landing.
//!
//! Reported: the resident memory (`VmRSS`) at the start, after the first landing and at the
//! end; each landing's loop tick p50/p99 (wall time of `Pilot::tick` while armed) and its
//! touchdown; what the clients received; the process's panics (a hook counts them).

use crate::service::{arm, connect, runtime, service_error};
use crate::{percentile, thread_cpu_time, BenchError};
use alight_config::Config;
use alight_core::Mode;
use alight_service::flight::LoopPilot;
use alight_service::pilot::PadSummary;
use alight_service::{
    server, OperatorActions, Pilot, Running, ServiceSettings, StartOptions, TickOutput,
};
use alight_sim::Sim;
use futures_util::StreamExt;
use http_body_util::{BodyExt, Empty};
use hyper::body::Bytes;
use hyper::header::{HeaderValue, AUTHORIZATION, HOST};
use hyper::{Method, Request};
use serde::Serialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// A landing not over in this much simulated time is aborted and counted as failed.
const LANDING_LIMIT: Duration = Duration::from_secs(600);
/// Simulated time on the ground before the pilot carries the aircraft back up.
const TURNAROUND: Duration = Duration::from_secs(2);

/// What [`soak`] runs.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    pub config: PathBuf,
    /// The scenario every landing starts from.
    pub scenario: PathBuf,
    /// Simulated seconds to go on for, > 0: no landing is armed after them.
    pub sim_seconds: f64,
    /// Stop after this many landings, if sooner.
    pub max_landings: Option<usize>,
    /// Loop-clock seconds per wall second, (0, 20].
    pub time_scale: f64,
    pub live_clients: usize,
    pub video_clients: usize,
    pub status_clients: usize,
}

/// One landing of the soak.
#[derive(Debug, Clone, Serialize)]
pub struct SoakLanding {
    /// Loop clock at arming and at the end, s.
    pub armed_s: f64,
    pub ended_s: f64,
    /// The mode it ended in (`landed`, or `aborted` past [`LANDING_LIMIT`]).
    pub ended_in: Mode,
    /// Touchdown error, m (`None` if it did not touch down).
    pub touchdown_error_m: Option<f64>,
    /// Wall time of the loop's ticks while armed, µs.
    pub tick_p50_us: f64,
    pub tick_p99_us: f64,
    /// The loop thread's CPU time in those ticks, µs: its own work, without the waits for a
    /// core that other threads and processes cause (the detector's workers are not counted).
    pub tick_cpu_p99_us: f64,
    pub ticks: usize,
    /// Ticks started more than one period late while armed.
    pub overruns: u64,
    /// The process's resident memory just after the landing ended, kB.
    pub rss_kb: u64,
}

/// The figures of one [`soak`].
#[derive(Debug, Clone, Serialize)]
pub struct Soak {
    pub sim_s: f64,
    pub wall_s: f64,
    pub time_scale: f64,
    pub landings: Vec<SoakLanding>,
    pub landed: usize,
    /// Resident memory, kB: once the clients are connected, after the first landing, at the
    /// end.
    pub rss_start_kb: u64,
    pub rss_after_first_landing_kb: u64,
    pub rss_end_kb: u64,
    /// Growth from after the first landing to the end, % (the first landing warms caches,
    /// thread pools and the allocator).
    pub rss_growth_pct: f64,
    /// Growth over the second half of the landings, % (a leak keeps growing; an allocator
    /// settling does not).
    pub rss_growth_second_half_pct: f64,
    /// How the loop tick p99 moved over the soak: the median p99 of the last quarter of the
    /// landings over that of the first quarter after the first landing, -1, %.
    pub tick_p99_drift_pct: f64,
    /// The smallest and largest loop tick p99 of the landings after the first, µs.
    pub tick_p99_min_us: f64,
    pub tick_p99_max_us: f64,
    /// [`Soak::tick_p99_drift_pct`] of the loop thread's CPU time per tick: a drift of the wall
    /// time that this does not show is the machine's (or other threads'), not the loop's work.
    pub tick_cpu_p99_drift_pct: f64,
    pub live_clients: usize,
    pub live_messages: u64,
    /// Live-feed connections that ended before the soak did (expected 0).
    pub live_disconnects: u64,
    pub video_clients: usize,
    pub video_bytes: u64,
    pub video_disconnects: u64,
    pub status_requests: u64,
    /// API answers that were not 2xx, and requests that failed at the connection (expected 0).
    pub api_non_2xx: u64,
    pub api_errors: u64,
    /// Panics anywhere in the process during the soak (expected 0).
    pub panics: u64,
}

impl SoakOptions {
    pub fn check(&self) -> Result<(), BenchError> {
        let bad = |option, reason: String| Err(BenchError::Option { option, reason });
        if !(self.sim_seconds.is_finite() && self.sim_seconds > 0.0) {
            return bad("sim-seconds", format!("{} is not > 0", self.sim_seconds));
        }
        if !(self.time_scale > 0.0 && self.time_scale <= 20.0) {
            return bad(
                "time-scale",
                format!("{} is not in (0, 20]", self.time_scale),
            );
        }
        if self.status_clients == 0 {
            return bad("status-clients", "must be at least 1".into());
        }
        if self.max_landings == Some(0) {
            return bad("landings", "must be at least 1".into());
        }
        Ok(())
    }
}

/// Fly back-to-back landings under client load until `sim_seconds` have passed.
pub fn soak(opts: &SoakOptions) -> Result<Soak, BenchError> {
    opts.check()?;
    let config = Config::load(&opts.config).map_err(|e| BenchError::Config(e.to_string()))?;
    let scenario = alight_sim::Scenario::load(&opts.scenario)
        .map_err(|e| BenchError::Scenario(e.to_string()))?;
    let panics = count_panics();
    let service_rt = runtime("alight-http")?;
    let load_rt = runtime("alight-load")?;
    let data = tempfile::tempdir().map_err(|e| service_error("temporary flight directory", e))?;
    let log = Arc::new(Mutex::new(LandingLog::default()));
    let period = config.service.control_period();
    let pilot = alight_onboard::sim_pilot(&config, &scenario)
        .map_err(|e| service_error("pilot", e))?
        .with_detection_wait(period.div_f64(2.0 * opts.time_scale.max(1.0)));
    let pilot = Relaunching {
        inner: pilot,
        log: log.clone(),
        landed_at: None,
        landings: 0,
    };
    let mut settings =
        ServiceSettings::from_config(&config, Some(SocketAddr::from(([127, 0, 0, 1], 0))));
    settings.data_dir = data.path().to_path_buf();
    let mut options = StartOptions::from_config(&config, opts.time_scale);
    options.notify = None;
    let running = service_rt
        .block_on(server::start(pilot, &settings, options))
        .map_err(|e| service_error("start", e))?;
    let measured = measure(&running, &log, &load_rt, opts, &panics);
    let stopped = service_rt.block_on(running.stop());
    let soak = measured?;
    stopped.map_err(|e| service_error("stop", e))?;
    Ok(soak)
}

/// Counts panics from now on, then calls the hook that was there before.
fn count_panics() -> Arc<AtomicU64> {
    let count = Arc::new(AtomicU64::new(0));
    let counter = count.clone();
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        counter.fetch_add(1, Ordering::SeqCst);
        previous(info);
    }));
    count
}

/// The process's resident memory, kB (`VmRSS` of /proc/self/status).
pub fn resident_kb() -> Result<u64, BenchError> {
    let status = std::fs::read_to_string("/proc/self/status")
        .map_err(|e| service_error("/proc/self/status", e))?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .ok_or_else(|| BenchError::Service("no VmRSS in /proc/self/status".into()))
}

/// What clients received, counted as they go.
#[derive(Default)]
struct Counters {
    live_messages: AtomicU64,
    live_disconnects: AtomicU64,
    video_bytes: AtomicU64,
    video_disconnects: AtomicU64,
    status_requests: AtomicU64,
    non_2xx: AtomicU64,
    errors: AtomicU64,
}

fn measure(
    running: &Running,
    log: &Arc<Mutex<LandingLog>>,
    load_rt: &tokio::runtime::Runtime,
    opts: &SoakOptions,
    panics: &AtomicU64,
) -> Result<Soak, BenchError> {
    let addr = running.addr();
    let token = running.token().token.clone();
    let auth =
        HeaderValue::from_str(&format!("Bearer {token}")).map_err(|e| service_error("token", e))?;
    let host = HeaderValue::from_str(&addr.to_string()).map_err(|e| service_error("host", e))?;
    let counters = Arc::new(Counters::default());
    let done = Arc::new(AtomicBool::new(false));
    let panics_before = panics.load(Ordering::SeqCst);
    let started = Instant::now();

    let mut tasks = Vec::new();
    let _guard = load_rt.enter();
    for _ in 0..opts.live_clients {
        let url = format!("ws://{addr}/api/live?token={token}");
        tasks.push(tokio::spawn(live_client(
            url,
            counters.clone(),
            done.clone(),
        )));
    }
    for _ in 0..opts.video_clients {
        tasks.push(tokio::spawn(video_client(
            addr,
            host.clone(),
            counters.clone(),
            done.clone(),
        )));
    }
    for _ in 0..opts.status_clients {
        tasks.push(tokio::spawn(status_client(
            addr,
            auth.clone(),
            host.clone(),
            counters.clone(),
            done.clone(),
        )));
    }
    let metrics = running.handles().metrics.clone();
    let all_connected = Instant::now() + Duration::from_secs(60);
    while metrics.live_clients.load(Ordering::SeqCst) < opts.live_clients as u64
        || metrics.video_clients.load(Ordering::SeqCst) < opts.video_clients as u64
    {
        if Instant::now() > all_connected {
            done.store(true, Ordering::SeqCst);
            return Err(BenchError::Service(
                "the clients did not connect in 60 s".into(),
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let rss_start_kb = resident_kb()?;
    let mut rss_after_first_landing_kb = None;
    lock(log).metrics = Some(metrics.clone());

    let status = running.handles().status.clone();
    let sim_end = Duration::from_secs_f64(opts.sim_seconds);
    let result: Result<(), BenchError> = load_rt.block_on(async {
        loop {
            let now = Duration::from_secs_f64(status.borrow().record.time_s);
            let flown = lock(log).landings.len();
            if now >= sim_end || opts.max_landings.is_some_and(|n| flown >= n) {
                return Ok(());
            }
            arm(addr, &auth, &host).await?;
            let armed_at = now;
            lock(log).start();
            // Wait for the wrapper to record the landing's end (or give up on it).
            loop {
                tokio::time::sleep(Duration::from_millis(50)).await;
                let st = status.borrow().clone();
                let now = Duration::from_secs_f64(st.record.time_s);
                if lock(log).ended() {
                    break;
                }
                if now > armed_at + LANDING_LIMIT && st.record.armed {
                    post(addr, &auth, &host, "/api/abort").await?;
                }
                if !st.record.armed && st.record.mode == Mode::Aborted {
                    lock(log).finish(now, Mode::Aborted, None);
                    break;
                }
            }
            let rss = resident_kb()?;
            if let Some(l) = lock(log).landings.last_mut() {
                l.rss_kb = rss;
            }
            if rss_after_first_landing_kb.is_none() {
                rss_after_first_landing_kb = Some(rss);
            }
        }
    });
    let rss_end_kb = resident_kb()?;
    done.store(true, Ordering::SeqCst);
    load_rt.block_on(async {
        for t in tasks {
            let _ = tokio::time::timeout(Duration::from_secs(10), t).await;
        }
    });
    result?;

    let landings = std::mem::take(&mut lock(log).landings);
    let rss_after = rss_after_first_landing_kb.unwrap_or(rss_start_kb);
    let later = landings.get(1..).unwrap_or_default();
    let p99: Vec<f64> = later.iter().map(|l| l.tick_p99_us).collect();
    let cpu_p99: Vec<f64> = later.iter().map(|l| l.tick_cpu_p99_us).collect();
    let half = landings
        .get(landings.len() / 2)
        .map_or(rss_after, |l| l.rss_kb);
    let c = &counters;
    let sim_s = status.borrow().record.time_s;
    Ok(Soak {
        sim_s,
        wall_s: started.elapsed().as_secs_f64(),
        time_scale: opts.time_scale,
        landed: landings
            .iter()
            .filter(|l| l.ended_in == Mode::Landed)
            .count(),
        landings,
        rss_start_kb,
        rss_after_first_landing_kb: rss_after,
        rss_end_kb,
        rss_growth_pct: growth(rss_after, rss_end_kb),
        rss_growth_second_half_pct: growth(half, rss_end_kb),
        tick_p99_drift_pct: drift(&p99),
        tick_cpu_p99_drift_pct: drift(&cpu_p99),
        tick_p99_min_us: p99.iter().copied().reduce(f64::min).unwrap_or(0.0),
        tick_p99_max_us: p99.iter().copied().reduce(f64::max).unwrap_or(0.0),
        live_clients: opts.live_clients,
        live_messages: c.live_messages.load(Ordering::SeqCst),
        live_disconnects: c.live_disconnects.load(Ordering::SeqCst),
        video_clients: opts.video_clients,
        video_bytes: c.video_bytes.load(Ordering::SeqCst),
        video_disconnects: c.video_disconnects.load(Ordering::SeqCst),
        status_requests: c.status_requests.load(Ordering::SeqCst),
        api_non_2xx: c.non_2xx.load(Ordering::SeqCst),
        api_errors: c.errors.load(Ordering::SeqCst),
        panics: panics.load(Ordering::SeqCst) - panics_before,
    })
}

/// The median of the last quarter of `p99` over the median of its first quarter, -1, %.
fn drift(p99: &[f64]) -> f64 {
    let quarter = (p99.len() / 4).max(1);
    match (
        p99.get(..quarter),
        p99.get(p99.len().saturating_sub(quarter)..),
    ) {
        (Some(first), Some(last)) if !first.is_empty() && !last.is_empty() => {
            (percentile(last, 0.5) / percentile(first, 0.5) - 1.0) * 100.0
        }
        _ => 0.0,
    }
}

fn growth(from_kb: u64, to_kb: u64) -> f64 {
    (to_kb as f64 / from_kb.max(1) as f64 - 1.0) * 100.0
}

/// A dashboard's live feed: reads every message until the soak ends.
async fn live_client(url: String, c: Arc<Counters>, done: Arc<AtomicBool>) {
    let Ok((mut ws, _)) = tokio_tungstenite::connect_async(url).await else {
        c.errors.fetch_add(1, Ordering::SeqCst);
        return;
    };
    while !done.load(Ordering::SeqCst) {
        match tokio::time::timeout(Duration::from_millis(500), ws.next()).await {
            Ok(Some(Ok(_))) => {
                c.live_messages.fetch_add(1, Ordering::Relaxed);
            }
            Ok(_) => {
                if !done.load(Ordering::SeqCst) {
                    c.live_disconnects.fetch_add(1, Ordering::SeqCst);
                }
                return;
            }
            Err(_) => {}
        }
    }
}

/// A video viewer: reads the MJPEG stream until the soak ends.
async fn video_client(
    addr: SocketAddr,
    host: HeaderValue,
    c: Arc<Counters>,
    done: Arc<AtomicBool>,
) {
    let Ok(mut sender) = connect(addr).await else {
        c.errors.fetch_add(1, Ordering::SeqCst);
        return;
    };
    let Ok(req) = Request::builder()
        .method(Method::GET)
        .uri("/api/video.mjpeg")
        .header(HOST, &host)
        .body(Empty::<Bytes>::new())
    else {
        return;
    };
    let Ok(resp) = sender.send_request(req).await else {
        c.errors.fetch_add(1, Ordering::SeqCst);
        return;
    };
    if !resp.status().is_success() {
        c.non_2xx.fetch_add(1, Ordering::SeqCst);
        return;
    }
    let mut body = resp.into_body();
    while !done.load(Ordering::SeqCst) {
        match tokio::time::timeout(Duration::from_millis(500), body.frame()).await {
            Ok(Some(Ok(frame))) => {
                if let Some(data) = frame.data_ref() {
                    c.video_bytes
                        .fetch_add(data.len() as u64, Ordering::Relaxed);
                }
            }
            Ok(_) => {
                if !done.load(Ordering::SeqCst) {
                    c.video_disconnects.fetch_add(1, Ordering::SeqCst);
                }
                return;
            }
            Err(_) => {}
        }
    }
}

/// API load: `/api/status` at 10 Hz, `/metrics` and `/api/flights` once a second.
async fn status_client(
    addr: SocketAddr,
    auth: HeaderValue,
    host: HeaderValue,
    c: Arc<Counters>,
    done: Arc<AtomicBool>,
) {
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    let mut n: u64 = 0;
    while !done.load(Ordering::SeqCst) {
        tick.tick().await;
        n += 1;
        let mut paths = vec!["/api/status"];
        if n.is_multiple_of(10) {
            paths.extend(["/metrics", "/api/flights"]);
        }
        for path in paths {
            match get(addr, &auth, &host, path).await {
                Ok(status) if status.is_success() => {
                    c.status_requests.fetch_add(1, Ordering::Relaxed);
                }
                Ok(_) => {
                    c.non_2xx.fetch_add(1, Ordering::SeqCst);
                }
                Err(_) => {
                    c.errors.fetch_add(1, Ordering::SeqCst);
                }
            }
        }
    }
}

async fn get(
    addr: SocketAddr,
    auth: &HeaderValue,
    host: &HeaderValue,
    path: &str,
) -> Result<hyper::StatusCode, BenchError> {
    request(addr, auth, host, Method::GET, path).await
}

async fn post(
    addr: SocketAddr,
    auth: &HeaderValue,
    host: &HeaderValue,
    path: &str,
) -> Result<hyper::StatusCode, BenchError> {
    request(addr, auth, host, Method::POST, path).await
}

/// One request on its own connection, body read.
async fn request(
    addr: SocketAddr,
    auth: &HeaderValue,
    host: &HeaderValue,
    method: Method,
    path: &str,
) -> Result<hyper::StatusCode, BenchError> {
    let mut sender = connect(addr).await?;
    let req = Request::builder()
        .method(method)
        .uri(path)
        .header(HOST, host)
        .header(AUTHORIZATION, auth)
        .body(Empty::<Bytes>::new())
        .map_err(|e| service_error("request", e))?;
    let resp = sender
        .send_request(req)
        .await
        .map_err(|e| service_error(path, e))?;
    let status = resp.status();
    resp.into_body()
        .collect()
        .await
        .map_err(|e| service_error(path, e))?;
    Ok(status)
}

/// The landings as the loop thread saw them.
#[derive(Default)]
struct LandingLog {
    /// The service's metrics (overruns), once it runs.
    metrics: Option<Arc<alight_service::metrics::Metrics>>,
    /// A landing is being flown (set by the operator task when it arms).
    flying: bool,
    armed_s: f64,
    overruns_at_arm: u64,
    tick_us: Vec<f64>,
    tick_cpu_us: Vec<f64>,
    landings: Vec<SoakLanding>,
}

impl LandingLog {
    fn overruns(&self) -> u64 {
        self.metrics
            .as_ref()
            .map_or(0, |m| m.overruns.load(Ordering::Relaxed))
    }

    fn start(&mut self) {
        self.flying = true;
        self.armed_s = f64::NAN;
        self.overruns_at_arm = self.overruns();
        self.tick_us.clear();
        self.tick_cpu_us.clear();
    }

    fn ended(&self) -> bool {
        !self.flying
    }

    fn finish(&mut self, now: Duration, ended_in: Mode, touchdown_error_m: Option<f64>) {
        if !self.flying {
            return;
        }
        self.flying = false;
        let ticks = std::mem::take(&mut self.tick_us);
        let cpu = std::mem::take(&mut self.tick_cpu_us);
        self.landings.push(SoakLanding {
            armed_s: self.armed_s,
            ended_s: now.as_secs_f64(),
            ended_in,
            touchdown_error_m,
            tick_p50_us: percentile(&ticks, 0.5),
            tick_p99_us: percentile(&ticks, 0.99),
            tick_cpu_p99_us: percentile(&cpu, 0.99),
            ticks: ticks.len(),
            overruns: self.overruns().saturating_sub(self.overruns_at_arm),
            rss_kb: 0,
        });
    }
}

fn lock(log: &Mutex<LandingLog>) -> MutexGuard<'_, LandingLog> {
    log.lock().unwrap_or_else(|e| e.into_inner())
}

/// The service's simulated pilot, its ticks timed while armed; once a landing is over and the
/// aircraft has stood [`TURNAROUND`] on the ground, the world's pilot carries it back to the
/// start.
struct Relaunching {
    inner: LoopPilot<Sim>,
    log: Arc<Mutex<LandingLog>>,
    /// When the current landing touched down (loop clock).
    landed_at: Option<Duration>,
    landings: u64,
}

impl Pilot for Relaunching {
    fn pads(&self) -> Vec<PadSummary> {
        self.inner.pads()
    }

    fn can_arm(&self) -> Result<(), alight_service::ArmRefused> {
        self.inner.can_arm()
    }
    fn flight_header(&self) -> alight_autopilot::FlightHeader {
        self.inner.flight_header()
    }

    fn tick(&mut self, now: Duration, operator: OperatorActions) -> TickOutput {
        let t0 = Instant::now();
        let cpu0 = thread_cpu_time();
        let out = self.inner.tick(now, operator);
        let took = t0.elapsed();
        let cpu = thread_cpu_time().saturating_sub(cpu0);
        let mut log = lock(&self.log);
        if out.record.armed {
            if log.armed_s.is_nan() {
                log.armed_s = now.as_secs_f64();
            }
            log.tick_us.push(took.as_secs_f64() * 1e6);
            log.tick_cpu_us.push(cpu.as_secs_f64() * 1e6);
        }
        if out.record.mode == Mode::Landed && self.landed_at.is_none() {
            self.landed_at = Some(now);
            let error = self.inner.vehicle_mut().touchdown().map(|t| t.error_m);
            log.finish(now, Mode::Landed, error);
        }
        drop(log);
        if let Some(at) = self.landed_at {
            if now >= at + TURNAROUND {
                self.landings += 1;
                self.inner.vehicle_mut().relaunch(self.landings);
                self.landed_at = None;
            }
        }
        out
    }

    fn shutdown(&mut self, now: Duration) -> TickOutput {
        self.inner.shutdown(now)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    /// Two back-to-back landings under a little of every load: both land, the aircraft is
    /// carried back up in between, every client is served throughout, nothing panics. No
    /// timing or memory thresholds here (a loaded 2-core machine only makes it slower); the
    /// hour-long figures are `alight soak`'s (BENCHMARKS.md).
    #[test]
    fn back_to_back_landings_under_client_load() {
        let soak = soak(&SoakOptions {
            config: repo().join("config/alight.toml"),
            scenario: repo().join("config/scenarios/active-ir-15m.toml"),
            sim_seconds: 3600.0,
            max_landings: Some(2),
            time_scale: 4.0,
            live_clients: 3,
            video_clients: 1,
            status_clients: 1,
        })
        .expect("the soak runs");
        assert_eq!(soak.landings.len(), 2, "{soak:#?}");
        assert_eq!(soak.landed, 2, "{soak:#?}");
        let (first, second) = (&soak.landings[0], &soak.landings[1]);
        assert!(second.armed_s > first.ended_s, "{soak:#?}");
        for l in &soak.landings {
            assert!(
                l.ticks > 0 && l.tick_p99_us > 0.0 && l.tick_cpu_p99_us > 0.0,
                "{l:?}"
            );
            // Each tick's CPU time is within its wall time, so the order statistics are too.
            assert!(l.tick_cpu_p99_us <= l.tick_p99_us + 50.0, "{l:?}");
            assert!(l.touchdown_error_m.is_some_and(|e| e < 1.0), "{l:?}");
        }
        assert!(soak.live_messages > 0 && soak.video_bytes > 0, "{soak:#?}");
        assert!(soak.status_requests > 0, "{soak:#?}");
        assert_eq!(
            (
                soak.live_disconnects,
                soak.video_disconnects,
                soak.api_non_2xx,
                soak.api_errors,
                soak.panics
            ),
            (0, 0, 0, 0, 0),
            "{soak:#?}"
        );
        assert!(soak.rss_start_kb > 0 && soak.rss_end_kb > 0);
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let ok = SoakOptions {
            config: repo().join("config/alight.toml"),
            scenario: repo().join("config/scenarios/active-ir-15m.toml"),
            sim_seconds: 10.0,
            max_landings: None,
            time_scale: 4.0,
            live_clients: 0,
            video_clients: 0,
            status_clients: 1,
        };
        for (bad, option) in [
            (
                SoakOptions {
                    sim_seconds: 0.0,
                    ..ok.clone()
                },
                "sim-seconds",
            ),
            (
                SoakOptions {
                    time_scale: 25.0,
                    ..ok.clone()
                },
                "time-scale",
            ),
            (
                SoakOptions {
                    status_clients: 0,
                    ..ok.clone()
                },
                "status-clients",
            ),
            (
                SoakOptions {
                    max_landings: Some(0),
                    ..ok.clone()
                },
                "landings",
            ),
        ] {
            match soak(&bad) {
                Err(BenchError::Option { option: o, .. }) => assert_eq!(o, option),
                other => panic!("{option}: {:?}", other.map(|_| ())),
            }
        }
    }
}
