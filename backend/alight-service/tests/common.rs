//! Shared set-up for the HTTP tests: the real service (router, loop thread, recorder) with the
//! simulated drone on `127.0.0.1:0`.

#![allow(dead_code)]

use alight_config::Config;
use alight_service::flight::LoopPilot;
use alight_service::pilot::Pilot;
use alight_service::server::StartOptions;
use alight_service::settings::ServiceSettings;
use alight_service::{server, Running};
use alight_sim::Sim;
use std::path::PathBuf;
use std::time::Duration;

pub const TOKEN: &str = "test-token-0123456789";

/// Landings share two cores with everything else: run them one at a time.
pub static LANDINGS: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The scenario of the landing tests: the paper's active-IR start (15 m out, 15 m up), about
/// 90 s of simulated flight, run at `SPEED` times real time.
pub const SCENARIO: &str = "config/scenarios/active-ir-15m.toml";
pub const SPEED: f64 = 4.0;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

pub fn config() -> Config {
    Config::load(&repo().join("config/alight.toml")).expect("the shipped configuration loads")
}

pub struct Service {
    pub running: Running,
    pub base: String,
    pub http: reqwest::Client,
    pub data: tempfile::TempDir,
}

impl Service {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// The live feed's URL: `ws://`, or `wss://` when the service serves TLS.
    pub fn ws_url(&self, query: &str) -> String {
        let scheme = if self.base.starts_with("https") {
            "wss"
        } else {
            "ws"
        };
        format!("{scheme}://{}/api/live{}", self.running.addr(), query)
    }

    pub fn status(&self) -> std::sync::Arc<alight_service::runner::Status> {
        self.running.handles().status.borrow().clone()
    }

    /// GET `path` without a token and read the body as JSON.
    pub async fn get_json(&self, path: &str) -> serde_json::Value {
        self.http
            .get(self.url(path))
            .send()
            .await
            .expect("request")
            .json()
            .await
            .expect("JSON body")
    }

    /// GET `path` without a token and read the body as text.
    pub async fn get_text(&self, path: &str) -> String {
        self.http
            .get(self.url(path))
            .send()
            .await
            .expect("request")
            .text()
            .await
            .expect("text body")
    }

    pub async fn post(&self, path: &str) -> reqwest::Response {
        self.http
            .post(self.url(path))
            .bearer_auth(TOKEN)
            .send()
            .await
            .expect("request")
    }

    /// Wait until the server counts exactly `n` live WebSocket clients. A client's handshake
    /// completes before the server's upgraded handler counts it, so a client that has just
    /// connected (or dropped) is not yet counted: poll the metric, within a wall-clock limit.
    pub async fn wait_for_clients(&self, n: u64, limit: Duration) {
        use std::sync::atomic::Ordering;
        let live = &self.running.handles().metrics.live_clients;
        let counted = tokio::time::timeout(limit, async {
            while live.load(Ordering::SeqCst) != n {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        })
        .await;
        assert!(
            counted.is_ok(),
            "{n} live clients not counted within {limit:?}; {} counted",
            live.load(Ordering::SeqCst)
        );
    }

    /// Wait (on the loop's clock, through the status watch) until `pred` holds.
    pub async fn wait_for(
        &self,
        what: &str,
        limit: Duration,
        pred: impl Fn(&alight_service::runner::Status) -> bool,
    ) -> std::sync::Arc<alight_service::runner::Status> {
        let mut rx = self.running.handles().status.clone();
        let found = tokio::time::timeout(limit, async {
            loop {
                let s = rx.borrow_and_update().clone();
                if pred(&s) {
                    return s;
                }
                if rx.changed().await.is_err() {
                    panic!("the loop stopped while waiting for {what}");
                }
            }
        })
        .await;
        match found {
            Ok(s) => s,
            Err(_) => panic!(
                "{what} not reached within {limit:?}; mode {}",
                self.status().record.mode
            ),
        }
    }
}

/// A flight-log line's command is zero velocity on every axis.
pub fn command_is_zero(line: &serde_json::Value) -> bool {
    ["forward", "right", "up", "yaw"]
        .iter()
        .all(|k| line["command"][k].as_f64() == Some(0.0))
}

/// A flight-log line has an event of `kind` (and `action`, if given).
pub fn has_event(line: &serde_json::Value, kind: &str, action: Option<&str>) -> bool {
    line["events"].as_array().is_some_and(|evs| {
        evs.iter()
            .any(|e| e["kind"] == kind && action.is_none_or(|a| e["action"] == a))
    })
}

/// The text of the single flight log in `dir`.
pub fn flight_log(dir: &std::path::Path) -> String {
    let flights = alight_service::recorder::list_flights(dir).expect("list");
    assert_eq!(flights.len(), 1, "one flight: {flights:?}");
    let path = dir.join(format!("{}.jsonl", flights[0].id));
    std::fs::read_to_string(path).expect("flight log")
}

/// The ticks of the single flight log in `dir`, parsed (its header line checked and left out).
pub fn flight_lines(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let text = flight_log(dir);
    let mut lines = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("JSON line"));
    let header = lines.next().expect("a header line");
    assert_eq!(
        header["version"],
        alight_autopilot::FLIGHT_LOG_VERSION,
        "the first line is the header"
    );
    lines.collect()
}

/// `alight replay` of the single flight log in `dir` with its own policy reproduces every
/// recorded command; returns the number of ticks replayed.
pub fn replays_exactly(dir: &std::path::Path) -> usize {
    let text = flight_log(dir);
    let (header, ticks) = alight_autopilot::read_log(&text).expect("a replayable log");
    let report = alight_autopilot::replay(&header, header.policy, &ticks).expect("replay");
    assert_eq!(
        (report.differing_ticks, &report.first_difference),
        (0, &None),
        "the recorded policy reproduces its flight"
    );
    assert_eq!(report.ticks, ticks.len());
    report.ticks
}

/// Start the service flying `scenario` at `speed` x real time; `tweak` edits the settings.
pub async fn start(
    scenario: &str,
    speed: f64,
    tweak: impl FnOnce(&mut ServiceSettings),
) -> Service {
    start_with(scenario, speed, |pilot| pilot, tweak, |_| {}).await
}

/// [`start`] with the simulated pilot wrapped by `wrap` and the start options edited by
/// `options`.
pub async fn start_with<P: Pilot>(
    scenario: &str,
    speed: f64,
    wrap: impl FnOnce(LoopPilot<Sim>) -> P,
    tweak: impl FnOnce(&mut ServiceSettings),
    options: impl FnOnce(&mut StartOptions),
) -> Service {
    let config = config();
    let scenario = alight_sim::Scenario::load(&repo().join(scenario)).expect("scenario");
    let pilot = wrap(alight_onboard::sim_pilot(&config, &scenario).expect("simulated pilot"));
    let data = tempfile::tempdir().expect("temp dir");
    let mut settings = ServiceSettings::from_config(&config, Some("127.0.0.1:0".parse().unwrap()));
    settings.data_dir = data.path().to_path_buf();
    settings.token = Some(TOKEN.into());
    tweak(&mut settings);
    let mut start_options = StartOptions::from_config(&config, speed);
    start_options.env_token = None;
    start_options.notify = None;
    options(&mut start_options);
    let running = server::start(pilot, &settings, start_options)
        .await
        .expect("service starts");
    Service {
        base: running.url(),
        running,
        http: reqwest::Client::new(),
        data,
    }
}

/// The security headers every response carries.
pub fn assert_security_headers(r: &reqwest::Response) {
    let h = r.headers();
    for (name, value) in [
        ("x-content-type-options", "nosniff"),
        ("x-frame-options", "DENY"),
        ("content-security-policy", "default-src 'self'"),
        ("referrer-policy", "no-referrer"),
        ("cache-control", "no-store"),
    ] {
        assert_eq!(
            h.get(name).and_then(|v| v.to_str().ok()),
            Some(value),
            "{name} on {} {}",
            r.status(),
            r.url()
        );
    }
    assert!(h.get("access-control-allow-origin").is_none(), "no CORS");
}

/// A JSON error body with `error` and `detail`.
pub async fn error_body(r: reqwest::Response, status: u16) -> serde_json::Value {
    assert_eq!(r.status().as_u16(), status, "{}", r.url());
    assert_security_headers(&r);
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    assert!(ct.starts_with("application/json"), "JSON error, got {ct}");
    let v: serde_json::Value = r.json().await.expect("JSON body");
    assert!(v["error"].is_string() && v["detail"].is_string(), "{v}");
    v
}
