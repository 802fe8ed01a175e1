//! The running service under load: `/api/status` requests per second while the loop's tick
//! time and its frame-to-command latency are recorded.
//!
//! [`service_load`] starts the service in-process as `alight serve` does (the same router,
//! loop runner, recorder and simulated pilot from the configuration, at real time) on
//! `127.0.0.1:0`, arms a landing through `POST /api/arm`, waits until a command has been
//! computed from a detection, then records two equal windows: one with no HTTP load, one with
//! `clients` concurrent keep-alive HTTP/1.1 connections (hyper's client, on a runtime of their
//! own, as an outside load generator would be) each sending `GET /api/status` back to back.
//!
//! Tick times are the runner's `Pilot::tick` calls, timed around the same pilot the runner
//! drives (`Observed`); frame-to-command latencies are the pilot's own
//! ([`alight_service::TickOutput::frame_to_command`], also the service's
//! `alight_frame_to_command_seconds` metric): from the vehicle handing a frame over to the
//! velocity command computed from that frame's detection being sent, wall clock.

use crate::{percentile, BenchError};
use alight_config::Config;
use alight_core::Mode;
use alight_service::pilot::PadSummary;
use alight_service::{
    server, OperatorActions, Pilot, Running, ServiceSettings, StartOptions, TickOutput,
};
use http_body_util::{BodyExt, Empty};
use hyper::body::Bytes;
use hyper::header::{HeaderValue, AUTHORIZATION, HOST};
use hyper::{Method, Request};
use hyper_util::rt::TokioIo;
use serde::Serialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// How long after arming the first command computed from a detection may take (the simulator
/// renders and the detector searches on a loaded machine).
const FIRST_COMMAND_LIMIT: Duration = Duration::from_secs(120);

/// How long the loop may take to accept the arm request (it needs telemetry first).
const ARM_LIMIT: Duration = Duration::from_secs(30);

/// What [`service_load`] runs.
#[derive(Debug, Clone)]
pub struct ServiceLoadOptions {
    pub config: PathBuf,
    /// The simulator scenario the service flies.
    pub scenario: PathBuf,
    /// Concurrent keep-alive connections sending `GET /api/status`, >= 1.
    pub clients: usize,
    /// Length of each window (no load, then load), seconds, > 0.
    pub seconds: f64,
}

/// The figures of one [`service_load`] run. Names are unique within the bench's report (it is
/// flattened into it).
#[derive(Debug, Clone, Serialize)]
pub struct ServiceLoad {
    /// Concurrent connections and the length of each window, seconds.
    pub status_clients: usize,
    pub status_window_s: f64,
    /// `GET /api/status` answered during the load window, and per second.
    pub status_requests: u64,
    pub status_rps: f64,
    /// Response time, request written to body read, ms.
    pub status_p50_ms: f64,
    pub status_p99_ms: f64,
    /// Answers that were not 2xx (expected 0).
    pub status_non_2xx: u64,
    /// Requests that failed at the connection (expected 0).
    pub status_errors: u64,
    /// The loop's tick (`Pilot::tick`: simulator advance and rendering, detector hand-off,
    /// control tick) during the load window, µs.
    pub loop_tick_p50_under_load_us: f64,
    pub loop_tick_p99_under_load_us: f64,
    /// The same over the window without load, just before.
    pub loop_tick_p50_no_load_us: f64,
    pub loop_tick_p99_no_load_us: f64,
    /// Ticks started more than one period late, in each window.
    pub loop_overruns_under_load: u64,
    pub loop_overruns_no_load: u64,
    /// Frame handed over by the vehicle to the velocity command computed from its detection
    /// sent, wall clock, in the running service during the load window, ms (`None` when no
    /// tick took a new detection in the window).
    pub service_latency_p50_ms: Option<f64>,
    pub service_latency_p99_ms: Option<f64>,
    pub service_latency_samples: usize,
    /// The same over the window without load.
    pub service_latency_p50_no_load_ms: Option<f64>,
    pub service_latency_p99_no_load_ms: Option<f64>,
    pub service_latency_samples_no_load: usize,
    /// The loop's mode when the load window ended.
    pub service_mode_at_end: Mode,
}

impl ServiceLoadOptions {
    /// Refuse bad options before anything runs.
    pub fn check(&self) -> Result<(), BenchError> {
        if self.clients == 0 {
            return Err(BenchError::Option {
                option: "service-clients",
                reason: "must be at least 1".into(),
            });
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0) {
            return Err(BenchError::Option {
                option: "service-seconds",
                reason: format!("{} is not > 0", self.seconds),
            });
        }
        Ok(())
    }
}

/// Start the service, arm, and measure a window without and a window with HTTP load.
pub fn service_load(opts: &ServiceLoadOptions) -> Result<ServiceLoad, BenchError> {
    opts.check()?;
    let window = Duration::from_secs_f64(opts.seconds);
    let config = Config::load(&opts.config).map_err(|e| BenchError::Config(e.to_string()))?;
    let scenario = alight_sim::Scenario::load(&opts.scenario)
        .map_err(|e| BenchError::Scenario(e.to_string()))?;
    // The service's runtime as `alight serve` builds it (`alight_onboard::launch::run_blocking`).
    let service_rt = runtime("alight-http")?;
    // The load generator's own threads, as an outside client would be.
    let load_rt = runtime("alight-load")?;
    let data = tempfile::tempdir().map_err(|e| service_error("temporary flight directory", e))?;
    let samples = Arc::new(Mutex::new(Samples::default()));
    let pilot =
        alight_onboard::sim_pilot(&config, &scenario).map_err(|e| service_error("pilot", e))?;
    let pilot = Observed {
        inner: pilot,
        samples: Arc::clone(&samples),
    };
    let mut settings =
        ServiceSettings::from_config(&config, Some(SocketAddr::from(([127, 0, 0, 1], 0))));
    settings.data_dir = data.path().to_path_buf();
    let options = StartOptions::from_config(&config, 1.0);
    let running = service_rt
        .block_on(server::start(pilot, &settings, options))
        .map_err(|e| service_error("start", e))?;
    let measured = measure(&running, &samples, &load_rt, opts.clients, window);
    // Stop (safe abort, loop thread joined) whatever the measurement gave.
    let stopped = service_rt.block_on(running.stop());
    let load = measured?;
    stopped.map_err(|e| service_error("stop", e))?;
    Ok(load)
}

pub(crate) fn runtime(name: &str) -> Result<tokio::runtime::Runtime, BenchError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .thread_name(name)
        .build()
        .map_err(|e| service_error("runtime", e))
}

pub(crate) fn service_error(what: &str, e: impl std::fmt::Display) -> BenchError {
    BenchError::Service(format!("{what}: {e}"))
}

/// Arm, wait for the first command from a detection, then the two windows.
fn measure(
    running: &Running,
    samples: &Arc<Mutex<Samples>>,
    load_rt: &tokio::runtime::Runtime,
    clients: usize,
    window: Duration,
) -> Result<ServiceLoad, BenchError> {
    let addr = running.addr();
    let auth = HeaderValue::from_str(&format!("Bearer {}", running.token().token))
        .map_err(|e| service_error("token", e))?;
    let host = HeaderValue::from_str(&addr.to_string()).map_err(|e| service_error("host", e))?;
    load_rt.block_on(arm(addr, &auth, &host))?;
    let limit = Instant::now() + FIRST_COMMAND_LIMIT;
    lock(samples).recording = true;
    while lock(samples).latency_ms.is_empty() {
        if Instant::now() > limit {
            return Err(BenchError::Service(format!(
                "no command computed from a detection within {} s of arming (mode {})",
                FIRST_COMMAND_LIMIT.as_secs(),
                running.handles().status.borrow().record.mode
            )));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let metrics = &running.handles().metrics;
    let overruns = || metrics.overruns.load(std::sync::atomic::Ordering::Relaxed);

    lock(samples).restart();
    let before = overruns();
    std::thread::sleep(window);
    let quiet = lock(samples).restart();
    let quiet_overruns = overruns() - before;

    let before = overruns();
    let started = Instant::now();
    let until = started + window;
    let tallies = load_rt.block_on(async {
        let tasks: Vec<_> = (0..clients)
            .map(|_| tokio::spawn(client(addr, auth.clone(), host.clone(), until)))
            .collect();
        let mut tallies = Vec::with_capacity(tasks.len());
        for t in tasks {
            tallies.push(t.await);
        }
        tallies
    });
    let elapsed = started.elapsed().as_secs_f64();
    let loaded = {
        let mut s = lock(samples);
        s.recording = false;
        s.restart()
    };
    let load_overruns = overruns() - before;
    let mut tally = Tally::default();
    for t in tallies {
        let t = t.map_err(|e| service_error("load client", e))?;
        tally.latency_ms.extend(t.latency_ms);
        tally.non_2xx += t.non_2xx;
        tally.errors += t.errors;
    }
    let requests = tally.latency_ms.len() as u64;
    let quantile = |v: &[f64], q| (!v.is_empty()).then(|| percentile(v, q));
    Ok(ServiceLoad {
        status_clients: clients,
        status_window_s: window.as_secs_f64(),
        status_requests: requests,
        status_rps: requests as f64 / elapsed.max(1e-9),
        status_p50_ms: percentile(&tally.latency_ms, 0.5),
        status_p99_ms: percentile(&tally.latency_ms, 0.99),
        status_non_2xx: tally.non_2xx,
        status_errors: tally.errors,
        loop_tick_p50_under_load_us: percentile(&loaded.tick_us, 0.5),
        loop_tick_p99_under_load_us: percentile(&loaded.tick_us, 0.99),
        loop_tick_p50_no_load_us: percentile(&quiet.tick_us, 0.5),
        loop_tick_p99_no_load_us: percentile(&quiet.tick_us, 0.99),
        loop_overruns_under_load: load_overruns,
        loop_overruns_no_load: quiet_overruns,
        service_latency_p50_ms: quantile(&loaded.latency_ms, 0.5),
        service_latency_p99_ms: quantile(&loaded.latency_ms, 0.99),
        service_latency_samples: loaded.latency_ms.len(),
        service_latency_p50_no_load_ms: quantile(&quiet.latency_ms, 0.5),
        service_latency_p99_no_load_ms: quantile(&quiet.latency_ms, 0.99),
        service_latency_samples_no_load: quiet.latency_ms.len(),
        service_mode_at_end: running.handles().status.borrow().record.mode,
    })
}

/// `POST /api/arm` with the operator token until the loop accepts (409 while it has no
/// telemetry yet).
pub(crate) async fn arm(
    addr: SocketAddr,
    auth: &HeaderValue,
    host: &HeaderValue,
) -> Result<(), BenchError> {
    let limit = Instant::now() + ARM_LIMIT;
    loop {
        let mut sender = connect(addr).await?;
        let req = Request::builder()
            .method(Method::POST)
            .uri("/api/arm")
            .header(HOST, host)
            .header(AUTHORIZATION, auth)
            .body(Empty::<Bytes>::new())
            .map_err(|e| service_error("arm request", e))?;
        let resp = sender
            .send_request(req)
            .await
            .map_err(|e| service_error("POST /api/arm", e))?;
        let status = resp.status();
        let body = resp
            .into_body()
            .collect()
            .await
            .map_err(|e| service_error("POST /api/arm body", e))?
            .to_bytes();
        if status.is_success() {
            return Ok(());
        }
        if status.as_u16() != 409 || Instant::now() > limit {
            return Err(BenchError::Service(format!(
                "POST /api/arm answered {status}: {}",
                String::from_utf8_lossy(&body)
            )));
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

pub(crate) type Sender = hyper::client::conn::http1::SendRequest<Empty<Bytes>>;

/// One HTTP/1.1 connection (keep-alive), its driver on its own task.
pub(crate) async fn connect(addr: SocketAddr) -> Result<Sender, BenchError> {
    let stream = tokio::net::TcpStream::connect(addr)
        .await
        .map_err(|e| service_error("connect", e))?;
    stream
        .set_nodelay(true)
        .map_err(|e| service_error("TCP_NODELAY", e))?;
    let (sender, conn) = hyper::client::conn::http1::handshake(TokioIo::new(stream))
        .await
        .map_err(|e| service_error("HTTP handshake", e))?;
    tokio::spawn(async move {
        // Ends when the sender is dropped or the server closes; errors show as failed requests.
        let _ = conn.await;
    });
    Ok(sender)
}

/// One client's requests.
#[derive(Default)]
struct Tally {
    latency_ms: Vec<f64>,
    non_2xx: u64,
    errors: u64,
}

/// `GET /api/status` back to back on one keep-alive connection until `until`; a failed
/// connection is counted and replaced.
async fn client(addr: SocketAddr, auth: HeaderValue, host: HeaderValue, until: Instant) -> Tally {
    let mut tally = Tally::default();
    let mut sender: Option<Sender> = None;
    while Instant::now() < until {
        if sender.is_none() {
            match connect(addr).await {
                Ok(s) => sender = Some(s),
                Err(_) => {
                    tally.errors += 1;
                    tokio::time::sleep(Duration::from_millis(10)).await;
                    continue;
                }
            }
        }
        let Some(s) = sender.as_mut() else { continue };
        // Read endpoints need no token by default; sent anyway in case the configuration
        // demands one (`read_only_needs_auth`).
        let req = Request::builder()
            .method(Method::GET)
            .uri("/api/status")
            .header(HOST, &host)
            .header(AUTHORIZATION, &auth)
            .body(Empty::<Bytes>::new());
        let Ok(req) = req else {
            tally.errors += 1;
            break;
        };
        let t0 = Instant::now();
        let answered = async {
            s.ready().await?;
            let resp = s.send_request(req).await?;
            let status = resp.status();
            resp.into_body().collect().await?;
            Ok::<_, hyper::Error>(status)
        }
        .await;
        match answered {
            Ok(status) => {
                tally.latency_ms.push(t0.elapsed().as_secs_f64() * 1e3);
                if !status.is_success() {
                    tally.non_2xx += 1;
                }
            }
            Err(_) => {
                tally.errors += 1;
                sender = None;
            }
        }
    }
    tally
}

/// What the loop thread recorded while `recording`.
#[derive(Default)]
struct Samples {
    recording: bool,
    tick_us: Vec<f64>,
    latency_ms: Vec<f64>,
}

impl Samples {
    /// The samples so far; recording goes on from empty.
    fn restart(&mut self) -> Window {
        Window {
            tick_us: std::mem::take(&mut self.tick_us),
            latency_ms: std::mem::take(&mut self.latency_ms),
        }
    }
}

struct Window {
    tick_us: Vec<f64>,
    latency_ms: Vec<f64>,
}

fn lock(samples: &Mutex<Samples>) -> MutexGuard<'_, Samples> {
    // Plain numbers: a panic elsewhere leaves them usable.
    samples.lock().unwrap_or_else(|e| e.into_inner())
}

/// The service's pilot, each `tick` timed as the runner times it (`metrics.tick`) and its
/// frame-to-command latency kept, for exact quantiles (the service's histograms have coarse
/// buckets).
struct Observed<P> {
    inner: P,
    samples: Arc<Mutex<Samples>>,
}

impl<P: Pilot> Pilot for Observed<P> {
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
        let out = self.inner.tick(now, operator);
        let took = t0.elapsed();
        let mut s = lock(&self.samples);
        if s.recording {
            s.tick_us.push(took.as_secs_f64() * 1e6);
            if let Some(l) = out.frame_to_command {
                s.latency_ms.push(l.as_secs_f64() * 1e3);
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

    /// A short run against the real service: every request answered 2xx, and the loop's
    /// figures present. No timing thresholds (a loaded 2-core machine only makes it slower).
    #[test]
    fn status_under_load_is_answered_while_the_loop_records_its_figures() {
        let load = service_load(&ServiceLoadOptions {
            config: repo().join("config/alight.toml"),
            scenario: repo().join("config/scenarios/active-ir-15m.toml"),
            clients: 2,
            seconds: 2.0,
        })
        .expect("the service runs under load");
        assert!(load.status_requests > 0, "{load:?}");
        assert!(
            load.status_rps > 0.0 && load.status_rps.is_finite(),
            "{load:?}"
        );
        assert_eq!(
            (load.status_non_2xx, load.status_errors),
            (0, 0),
            "{load:?}"
        );
        for v in [
            load.status_p50_ms,
            load.status_p99_ms,
            load.loop_tick_p50_under_load_us,
            load.loop_tick_p99_under_load_us,
            load.loop_tick_p99_no_load_us,
        ] {
            assert!(v.is_finite() && v > 0.0, "{load:?}");
        }
        // The loop ticks at 20 Hz: both windows hold ticks.
        for v in [load.service_latency_p50_ms, load.service_latency_p99_ms] {
            let v = v.expect("a command computed from a detection under load");
            assert!(v.is_finite() && v > 0.0, "{load:?}");
        }
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let opts = ServiceLoadOptions {
            config: repo().join("config/alight.toml"),
            scenario: repo().join("config/scenarios/active-ir-15m.toml"),
            clients: 0,
            seconds: 1.0,
        };
        assert!(matches!(
            service_load(&opts),
            Err(BenchError::Option {
                option: "service-clients",
                ..
            })
        ));
        let opts = ServiceLoadOptions {
            clients: 1,
            seconds: f64::NAN,
            ..opts
        };
        assert!(matches!(
            service_load(&opts),
            Err(BenchError::Option {
                option: "service-seconds",
                ..
            })
        ));
    }
}
