//! The operator dashboard in real headless Chromium, against the real service
//! (`alight_service::start` on `127.0.0.1:0`) flying the simulated drone, time-scaled.
//!
//! Each test starts its own service and browser; they run one at a time (2-core machines).
//! Screenshots of every step go to `target/browser-screenshots/`.

use alight_browser_tests::{Browser, Chromedriver, HarnessError, ESCAPE};
use alight_service::{Running, ServiceSettings, StartOptions};
use serde_json::Value;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

const TOKEN: &str = "browser-test-token-0123456789";
/// Simulated seconds per wall-clock second. The detector runs in real time on its own thread,
/// so a faster clock is a slower detector in simulated time; 3x keeps it near the
/// flight-tested rate on a loaded 2-core machine.
const TIME_SCALE: f64 = 3.0;
/// Wall-clock limit for a landing of the test scenario (about 90 s simulated).
const LANDING_TIMEOUT: Duration = Duration::from_secs(150);
/// One test at a time: each runs a simulator, a service and a browser.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The real service flying the simulated drone (`scenarios/dashboard.toml`), on `127.0.0.1:0`,
/// serving `web/`, with a fresh data directory.
struct Service {
    running: Running,
    /// The pad in the simulated world.
    pad: String,
    /// The diagram's label of each timed transition, by timeout, from the policy the service
    /// runs (`"9.5 s"`).
    timeout_labels: serde_json::Map<String, Value>,
    _data: tempfile::TempDir,
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A free loopback port chosen by the kernel.
const ANY_PORT: SocketAddr =
    SocketAddr::new(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST), 0);

async fn start_service(listen: SocketAddr) -> Service {
    start_service_with(listen, |_| {}).await
}

/// [`start_service`] with the settings edited by `tweak`.
async fn start_service_with(
    listen: SocketAddr,
    tweak: impl FnOnce(&mut ServiceSettings),
) -> Service {
    let root = repo_root();
    let config = alight_config::Config::load(&root.join("config/alight.toml")).expect("config");
    let scenario = alight_sim::Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/dashboard.toml"),
    )
    .expect("the browser tests' scenario");
    let pad = scenario.pad.id.clone();
    let cfg = config.clone();
    let pilot = tokio::task::spawn_blocking(move || alight_onboard::sim_pilot(&cfg, &scenario))
        .await
        .expect("simulator set-up thread")
        .expect("simulated pilot");
    let t = config.policy.timeouts;
    let timeout_labels: serde_json::Map<String, Value> = [
        ("static_search", t.static_search),
        ("search_down", t.search_down),
        ("search_up", t.search_up),
        ("zoom_out_1", t.zoom_out_1),
        ("zoom_out_2", t.zoom_out_2),
        ("ascent", t.ascent),
    ]
    .into_iter()
    .map(|(k, d)| (k.to_string(), Value::from(format!("{} s", d.as_secs_f64()))))
    .collect();
    let data = tempfile::tempdir().expect("data directory");
    let mut settings = ServiceSettings::from_config(&config, Some(listen));
    settings.token = Some(TOKEN.to_string());
    settings.data_dir = data.path().to_path_buf();
    settings.reads_need_token = false;
    settings.hover_on_client_loss = false;
    tweak(&mut settings);
    let mut options = StartOptions::from_config(&config, TIME_SCALE);
    options.static_dir = Some(root.join("web"));
    options.env_token = None;
    let running = alight_service::start(pilot, &settings, options)
        .await
        .expect("service start");
    Service {
        running,
        pad,
        timeout_labels,
        _data: data,
    }
}

impl Service {
    fn url(&self) -> String {
        format!("http://{}", self.running.addr())
    }

    async fn stop(self) {
        self.running.stop().await.expect("service stop");
    }
}

/// Starts a recorder of every mode the page shows (a MutationObserver on the indicator) and
/// returns the list so far.
const RECORD_MODES: &str = r#"
if (!window.__modes) {
  window.__modes = [];
  const el = document.getElementById('mode-name');
  const push = () => {
    const m = el.dataset.mode;
    if (m && window.__modes[window.__modes.length - 1] !== m) window.__modes.push(m);
  };
  push();
  new MutationObserver(push).observe(el, { attributes: true, attributeFilter: ['data-mode'] });
}
return { ok: true, seen: window.__modes };
"#;

/// Starts a recorder of what the page's pad estimate line has said (a MutationObserver on it):
/// whether it ever gave the height above the pad, and the pad as still or moving.
const RECORD_ESTIMATES: &str = r#"
if (!window.__estimate) {
  window.__estimate = { height: false, still: false, moving: false };
  const el = document.getElementById('estimate');
  const note = () => {
    const t = el.textContent;
    if (t.includes('m above the pad')) window.__estimate.height = true;
    if (t.includes('pad still')) window.__estimate.still = true;
    if (t.includes('pad moving')) window.__estimate.moving = true;
  };
  note();
  new MutationObserver(note).observe(el, { childList: true, characterData: true, subtree: true });
}
return { ok: true, seen: window.__estimate };
"#;

/// The mode changes in the page's event log, oldest first: `[from of the first, to, to, ...]`.
/// Every change arrives as its own event, so none is missed (the 10 Hz status may skip a mode
/// that lasts one tick).
const LOGGED_MODES: &str = r#"
const modes = [];
for (const li of [...document.querySelectorAll('#events li')].reverse()) {
  const m = /^mode (\S+) \u2192 (\S+)$/.exec(li.lastChild ? li.lastChild.textContent : '');
  if (m) {
    if (!modes.length) modes.push(m[1]);
    modes.push(m[2]);
  }
}
return { ok: true, seen: modes };
"#;

const SHOWN_MODE: &str = "return document.getElementById('mode-name').dataset.mode || '';";

const ARM_DIALOG_OPEN: &str =
    "const d = document.getElementById('arm-dialog'); return { ok: d.open, seen: d.open };";

const MESSAGE_CLOSED: &str =
    "const m = document.getElementById('message'); return { ok: m.hidden, seen: m.textContent };";

const FLIGHT_LISTED: &str = "const f = document.querySelector('.flight-list button.flight'); \
     return { ok: !!f, seen: document.getElementById('flight-list').textContent };";

const DOWNLOAD_READY: &str = "const a = document.getElementById('flight-download'); \
     return { ok: !a.hidden && a.href.startsWith('blob:') && a.download.endsWith('.jsonl'), \
     seen: a.href };";

/// The service's status, fetched by the page itself.
const STATUS: &str = "return fetch('/api/status').then(r => r.json());";

const ABORTED_AND_STILL: &str = "return fetch('/api/status').then(r => r.json()).then(s => { \
     const c = s.command; \
     return { ok: s.mode === 'aborted' && !s.armed && !s.vehicle.authority && c.forward === 0 \
       && c.right === 0 && c.up === 0 && c.yaw === 0, seen: s }; });";

const SEARCH: &[&str] = &["static_search", "search_down", "search_up"];

fn modes_of(v: &Value) -> Vec<String> {
    let list = v.get("seen").and_then(Value::as_array);
    list.map(|a| {
        a.iter()
            .filter_map(|m| m.as_str().map(String::from))
            .collect()
    })
    .unwrap_or_default()
}

/// True when `modes` visits one of each group, in this order.
fn passes_through(modes: &[String], groups: &[&[&str]]) -> bool {
    let mut i = 0;
    for g in groups {
        match modes[i..].iter().position(|m| g.contains(&m.as_str())) {
            Some(p) => i += p + 1,
            None => return false,
        }
    }
    true
}

#[test]
fn passes_through_requires_the_order() {
    let m: Vec<String> = ["idle", "static_search", "approach", "descent", "landed"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let path: &[&[&str]] = &[SEARCH, &["approach"], &["descent"], &["landed"]];
    assert!(passes_through(&m, path));
    assert!(!passes_through(&m, &[&["descent"], &["approach"]]));
    assert!(!passes_through(&m, &[&["aborted"]]));
}

/// The modes the page showed (since [`RECORD_MODES`] was first run) and the mode changes in
/// its event log.
struct Seen {
    shown: Vec<String>,
    logged: Vec<String>,
    /// What the pad estimate line said ([`RECORD_ESTIMATES`]), if recorded.
    estimate: Value,
}

async fn seen(b: &Browser) -> Result<Seen, HarnessError> {
    Ok(Seen {
        shown: modes_of(&b.js(RECORD_MODES).await?),
        logged: modes_of(&b.js(LOGGED_MODES).await?),
        estimate: b.js(RECORD_ESTIMATES).await?["seen"].clone(),
    })
}

/// Waits until the page shows `target`, taking a screenshot the first time each of `stages`
/// (a name and its modes) is shown; a stage never shown is an error.
async fn watch_until(
    b: &mut Browser,
    target: &str,
    stages: &[(&str, &[&str])],
    timeout: Duration,
) -> Result<(), HarnessError> {
    let start = std::time::Instant::now();
    let mut shot = vec![false; stages.len()];
    loop {
        let mode = b.js(SHOWN_MODE).await?;
        let mode = mode.as_str().unwrap_or_default();
        for (i, (name, modes)) in stages.iter().enumerate() {
            if !shot[i] && modes.contains(&mode) {
                shot[i] = true;
                b.screenshot(name).await?;
            }
        }
        if mode == target {
            return match shot.iter().position(|s| !s) {
                Some(i) => Err(HarnessError::Check(format!(
                    "the page reached {target} without showing {}",
                    stages[i].0
                ))),
                None => Ok(()),
            };
        }
        if start.elapsed() > timeout {
            return Err(HarnessError::Timeout {
                what: format!("the page to show {target}"),
                secs: start.elapsed().as_secs_f64(),
                last: b.js(RECORD_MODES).await?.to_string(),
            });
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Waits until the message bar is shown and contains `needle`.
async fn wait_message(b: &Browser, needle: &str) -> Result<String, HarnessError> {
    let script = format!(
        "const m = document.getElementById('message'); const t = m.textContent; \
         return {{ ok: !m.hidden && t.includes({n}), seen: (m.hidden ? '(hidden) ' : '') + t }};",
        n = serde_json::json!(needle)
    );
    let what = format!("the message {needle:?}");
    let seen = b.wait_js(&what, &script, SHORT).await?;
    Ok(seen.as_str().unwrap_or_default().to_string())
}

/// How long a page reaction (a reply shown, a dialog opened) may take.
const SHORT: Duration = Duration::from_secs(10);

/// Opens the live page and logs in with `token` through the token field.
async fn open_and_log_in(b: &mut Browser, url: &str, token: &str) -> Result<(), HarnessError> {
    b.goto(url).await?;
    b.wait_text("#mode-name", "Idle", SHORT).await?;
    b.screenshot("opened").await?;
    b.type_into("#token-input", token).await?;
    b.click("#token-save").await?;
    b.wait_text("#token-state", "set", SHORT).await?;
    Ok(())
}

/// Arms through the confirmation dialog.
async fn arm(b: &mut Browser) -> Result<(), HarnessError> {
    b.click("#arm-button").await?;
    b.wait_js("the arm confirmation", ARM_DIALOG_OPEN, SHORT)
        .await?;
    b.screenshot("arm-confirmation").await?;
    b.click("#arm-confirm").await
}

/// A fresh service, driver and browser for one test.
struct Run {
    service: Service,
    browser: Browser,
    _driver: Chromedriver,
}

impl Run {
    async fn start(prefix: &str) -> Run {
        Run::start_with(prefix, |_| {}).await
    }

    async fn start_with(prefix: &str, tweak: impl FnOnce(&mut ServiceSettings)) -> Run {
        let service = start_service_with(ANY_PORT, tweak).await;
        let driver = Chromedriver::start().expect("chromedriver");
        let browser = Browser::open(&driver, prefix, 1400, 1000)
            .await
            .expect("browser session");
        Run {
            service,
            browser,
            _driver: driver,
        }
    }

    /// Closes the browser and stops the service whatever happened, then unwraps `outcome`.
    async fn finish<T>(self, outcome: Result<T, HarnessError>) -> T {
        let closed = self.browser.close().await;
        self.service.stop().await;
        let value = outcome.unwrap_or_else(|e| panic!("{e}"));
        closed.expect("close the browser");
        value
    }
}

/// The whole landing from the browser: log in, select a pad, arm through the confirmation,
/// watch the search, approach and descent states to Landed, then open the flight's log.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_lands_the_simulated_drone() {
    let _one = SERIAL.lock().await;
    let mut run = Run::start("land").await;
    let outcome = land(&mut run.browser, &run.service).await;
    let seen = run.finish(outcome).await;
    let path: &[&[&str]] = &[SEARCH, &["approach"], &["descent"], &["landed"]];
    assert!(passes_through(&seen.shown, path), "shown: {:?}", seen.shown);
    assert!(
        passes_through(&seen.logged, path),
        "logged: {:?}",
        seen.logged
    );
    assert_eq!(seen.logged.first().map(String::as_str), Some("idle"));
    assert!(
        !seen.logged.iter().any(|m| m == "aborted"),
        "{:?}",
        seen.logged
    );
    // The pad estimate line showed the height the motion implied and the (still) pad.
    assert_eq!(seen.estimate["height"], true, "{}", seen.estimate);
    assert_eq!(seen.estimate["still"], true, "{}", seen.estimate);
}

async fn land(b: &mut Browser, service: &Service) -> Result<Seen, HarnessError> {
    open_and_log_in(b, &service.url(), TOKEN).await?;
    b.wait_text("#conn-badge", "live", SHORT).await?;
    // Recording: no recorder banner.
    b.wait_js("no recorder fault", RECORDER_FAULT_HIDDEN, SHORT)
        .await?;
    b.screenshot("logged-in").await?;
    // The state diagram's timed transitions read the running policy's timeouts.
    let script = format!(
        "const want = {want}; const got = Object.fromEntries([...document.querySelectorAll(\
         '#diagram text[data-timeout]')].map((t) => [t.dataset.timeout, t.textContent])); \
         return {{ ok: Object.keys(got).length === 6 && \
         Object.keys(want).every((k) => got[k] === want[k]), seen: got }};",
        want = Value::Object(service.timeout_labels.clone())
    );
    b.wait_js("the diagram's timeouts from the policy", &script, SHORT)
        .await?;

    // Select another pad, then the one in the simulated world: the status follows each time.
    let other = if service.pad == "visual" {
        "passive-ir"
    } else {
        "visual"
    };
    for pad in [other, service.pad.as_str()] {
        b.select("#pad-select", pad).await?;
        wait_message(b, &format!("Pad {pad} selected")).await?;
        let script = format!(
            "return fetch('/api/status').then(r => r.json()).then(s => \
             ({{ ok: s.pad === {p}, seen: s.pad }}));",
            p = serde_json::json!(pad)
        );
        b.wait_js("the status to name the selected pad", &script, SHORT)
            .await?;
    }
    b.screenshot("pad-selected").await?;

    b.js(RECORD_MODES).await?;
    b.js(RECORD_ESTIMATES).await?;
    arm(b).await?;
    wait_message(b, "Armed").await?;
    let stages: &[(&str, &[&str])] = &[
        ("search", SEARCH),
        ("approach", &["approach"]),
        ("descent", &["descent"]),
    ];
    watch_until(b, "landed", stages, LANDING_TIMEOUT).await?;
    b.wait_text("#armed-badge", "disarmed", SHORT).await?;
    b.screenshot("landed").await?;
    // The chart drew the flight's modes.
    b.wait_text("#legend", "Descent", SHORT).await?;
    let seen = seen(b).await?;

    // The flight's log, plotted in the browser, with its download.
    b.goto(&format!("{}/flights.html", service.url())).await?;
    b.wait_js("a recorded flight in the list", FLIGHT_LISTED, SHORT)
        .await?;
    // Listed by start time, with its duration, pad, outcome and size.
    let listed = b.wait_text("#flight-list", " UTC", SHORT).await?;
    for part in [" s \u{b7} ", service.pad.as_str(), "landed", " MB"] {
        assert!(listed.contains(part), "{part:?} in {listed:?}");
    }
    b.click(".flight-list button.flight").await?;
    b.wait_text("#flight-summary", "final mode Landed", SHORT)
        .await?;
    b.wait_text("#flight-runs", "Approach", SHORT).await?;
    b.wait_js("the download link", DOWNLOAD_READY, SHORT)
        .await?;
    b.screenshot("flight-log").await?;
    Ok(seen)
}

/// Abort during approach with one click: the page shows Aborted, the next tick commands no
/// motion and authority is released.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_aborts_during_approach() {
    let _one = SERIAL.lock().await;
    let mut run = Run::start("abort").await;
    let outcome = abort_during_approach(&mut run.browser, &run.service).await;
    let seen = run.finish(outcome).await;
    let path: &[&[&str]] = &[SEARCH, &["approach"], &["aborted"]];
    assert!(passes_through(&seen.shown, path), "shown: {:?}", seen.shown);
    assert!(
        passes_through(&seen.logged, path),
        "logged: {:?}",
        seen.logged
    );
    assert_eq!(seen.logged.last().map(String::as_str), Some("aborted"));
    assert!(
        !seen.logged.iter().any(|m| m == "descent" || m == "landed"),
        "{:?}",
        seen.logged
    );
}

async fn abort_during_approach(b: &mut Browser, service: &Service) -> Result<Seen, HarnessError> {
    open_and_log_in(b, &service.url(), TOKEN).await?;
    b.wait_text("#conn-badge", "live", SHORT).await?;
    b.js(RECORD_MODES).await?;
    arm(b).await?;
    let stages: &[(&str, &[&str])] = &[("search", SEARCH), ("approach", &["approach"])];
    watch_until(b, "approach", stages, LANDING_TIMEOUT).await?;
    b.click("#abort-button").await?;
    watch_until(b, "aborted", &[], SHORT).await?;
    wait_message(b, "Abort sent").await?;
    b.wait_text("#events", "abort: reason operator", SHORT)
        .await?;
    // The mode line says why the landing was aborted.
    b.wait_text("#mode-wire", "aborted \u{b7} operator", SHORT)
        .await?;
    b.screenshot("aborted").await?;
    b.wait_js(
        "Aborted with zero velocity and no authority",
        ABORTED_AND_STILL,
        SHORT,
    )
    .await?;
    seen(b).await
}

/// Without a token and with a wrong one, Arm and the keyboard abort (Space, Escape) are
/// refused, the page shows the server's reason, and nothing changes state.
/// A flight log directory that cannot be made (a file in its way): before anyone arms, the
/// dashboard says that flights are not being recorded, and why.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_says_when_flights_are_not_recorded() {
    let _one = SERIAL.lock().await;
    let mut run = Run::start_with("recorder", |settings| {
        let blocker = settings.data_dir.join("blocker");
        std::fs::write(&blocker, "a file where the log directory should be").expect("write");
        settings.data_dir = blocker.join("flights");
    })
    .await;
    let b = &mut run.browser;
    let url = run.service.url();
    let outcome = async {
        open_and_log_in(b, &url, TOKEN).await?;
        b.wait_js("the recorder's fault", RECORDER_FAULT_SHOWN, SHORT)
            .await?;
        b.screenshot("not-recording").await
    }
    .await;
    run.finish(outcome).await;
}

const RECORDER_FAULT_SHOWN: &str = "const f = document.getElementById('recorder-fault'); \
     return { ok: !f.hidden && f.textContent.startsWith('NOT RECORDING: cannot create the flight log directory'), \
     seen: [f.hidden, f.textContent] };";

const RECORDER_FAULT_HIDDEN: &str = "const f = document.getElementById('recorder-fault'); \
     return { ok: f.hidden, seen: [f.hidden, f.textContent] };";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_shows_the_reason_for_a_missing_or_wrong_token() {
    let _one = SERIAL.lock().await;
    let mut run = Run::start("token").await;
    let outcome = refused(&mut run.browser, &run.service).await;
    run.finish(outcome).await;
}

async fn refused(b: &mut Browser, service: &Service) -> Result<(), HarnessError> {
    b.goto(&service.url()).await?;
    // No token: the live feed is refused; the page polls the open status instead.
    b.wait_text("#conn-badge", "retrying: no token", SHORT)
        .await?;
    b.wait_text("#mode-name", "Idle", SHORT).await?;
    arm(b).await?;
    let text = wait_message(b, "Arm rejected (401").await?;
    if !text.contains("Authorization: Bearer") {
        return Err(HarnessError::Check(format!("no reason shown: {text}")));
    }
    b.screenshot("no-token").await?;

    b.type_into("#token-input", "wrong-token-wrong-token")
        .await?;
    b.click("#token-save").await?;
    b.wait_text("#token-state", "set", SHORT).await?;
    arm(b).await?;
    let text = wait_message(b, "Arm rejected (403").await?;
    if !text.contains("the token is not valid") {
        return Err(HarnessError::Check(format!("no reason shown: {text}")));
    }
    b.screenshot("wrong-token").await?;

    // Space and Escape abort from anywhere on the page: each sends an abort, refused here.
    for (key, name) in [(' ', "space"), (ESCAPE, "escape")] {
        b.click("#message-close").await?;
        b.wait_js("the message to close", MESSAGE_CLOSED, SHORT)
            .await?;
        b.js("document.activeElement.blur(); return null;").await?;
        b.press(key).await?;
        wait_message(b, "Abort rejected (403").await?;
        b.screenshot(&format!("wrong-token-{name}")).await?;
    }

    let status = b.js(STATUS).await?;
    let mode = status.get("mode").and_then(Value::as_str);
    let armed = status.get("armed").and_then(Value::as_bool);
    if mode != Some("idle") || armed != Some(false) {
        return Err(HarnessError::Check(format!("state changed: {status}")));
    }
    Ok(())
}

const TOKEN_NOT_IN_ADDRESS: &str = "return { ok: !location.href.includes('token'), \
     seen: location.href };";

const NO_SIDEWAYS_SCROLL: &str = "const w = document.documentElement.scrollWidth; \
     return { ok: w <= window.innerWidth, seen: [w, window.innerWidth] };";

const ABORT_IN_VIEW: &str = "const r = document.getElementById('abort-button').getBoundingClientRect(); \
     return { ok: r.top >= 0 && r.bottom <= window.innerHeight && r.width >= 120 && r.height >= 48, \
     seen: [r.top, r.bottom, r.width, r.height] };";

const STALE_SHOWN: &str = "const b = document.getElementById('stale-badge'); \
     return { ok: !b.hidden && document.body.classList.contains('stale'), seen: b.textContent };";

const FRESH_SHOWN: &str = "const b = document.getElementById('stale-badge'); \
     return { ok: b.hidden && !document.body.classList.contains('stale'), seen: b.textContent };";

/// Opened from the address `alight serve` prints (`/#token=...`), on a tablet-sized window:
/// the token is taken into the session, the layout fits without sideways scrolling and Abort
/// stays in view when scrolled; when the service goes away the data is marked stale within
/// seconds, and when it comes back on the same address the page reconnects by itself.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dashboard_marks_stale_data_and_reconnects_on_a_tablet() {
    let _one = SERIAL.lock().await;
    let first = start_service(ANY_PORT).await;
    let addr = first.running.addr();
    let driver = Chromedriver::start().expect("chromedriver");
    let mut b = Browser::open(&driver, "tablet", 820, 1180)
        .await
        .expect("browser session");
    let mut second = None;
    let outcome = reconnect(&mut b, first, addr, &mut second).await;
    let closed = b.close().await;
    if let Some(service) = second {
        service.stop().await;
    }
    outcome.unwrap_or_else(|e| panic!("{e}"));
    closed.expect("close the browser");
}

async fn reconnect(
    b: &mut Browser,
    first: Service,
    addr: SocketAddr,
    second: &mut Option<Service>,
) -> Result<(), HarnessError> {
    let before = async {
        // The address `alight serve` prints: the page keeps the token and drops it from the
        // address bar.
        b.goto(&format!("{}/#token={TOKEN}", first.url())).await?;
        b.wait_text("#token-state", "set", SHORT).await?;
        b.wait_js(
            "the token gone from the address",
            TOKEN_NOT_IN_ADDRESS,
            SHORT,
        )
        .await?;
        b.wait_text("#conn-badge", "live", SHORT).await?;
        b.wait_js("fresh data", FRESH_SHOWN, SHORT).await?;
        b.wait_js(
            "the layout to fit the tablet's width",
            NO_SIDEWAYS_SCROLL,
            SHORT,
        )
        .await?;
        b.screenshot("live").await?;
        b.js("window.scrollTo(0, document.body.scrollHeight); return null;")
            .await?;
        b.wait_js("Abort in view after scrolling", ABORT_IN_VIEW, SHORT)
            .await?;
        b.screenshot("scrolled").await?;
        b.js("window.scrollTo(0, 0); return null;").await?;
        Ok::<(), HarnessError>(())
    }
    .await;
    // The first service stops here whatever happened above.
    first.stop().await;
    before?;

    b.wait_js("the stale marking", STALE_SHOWN, SHORT).await?;
    b.wait_text("#conn-badge", "retrying", SHORT).await?;
    b.screenshot("stale").await?;

    *second = Some(start_service(addr).await);
    // Back-off is at most 10 s between attempts.
    b.wait_text("#conn-badge", "live", Duration::from_secs(30))
        .await?;
    b.wait_js("fresh data again", FRESH_SHOWN, SHORT).await?;
    b.wait_text("#mode-name", "Idle", SHORT).await?;
    b.screenshot("reconnected").await?;
    Ok(())
}
