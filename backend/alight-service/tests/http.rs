//! The API over real HTTP on 127.0.0.1:0 with the simulated drone: auth, bad input, pads,
//! documents. No landing is flown here (see `landing.rs`).

mod common;

use alight_core::Mode;
use alight_service::notify::Notifier;
use alight_service::pilot::{OperatorActions, PadSummary, Pilot, TickOutput};
use common::{assert_security_headers, error_body, start, start_with, Service, SCENARIO, TOKEN};
use futures_util::StreamExt;
use std::os::unix::net::UnixDatagram;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

async fn service() -> Service {
    start(SCENARIO, 1.0, |_| {}).await
}

/// Nothing a refused request does may change the loop's state.
fn assert_untouched(s: &Service) {
    let status = s.status();
    assert_eq!(status.record.mode, Mode::Idle);
    assert!(!status.record.armed);
    assert_eq!(status.record.pad, "active-ir");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_auth_failure_is_a_json_401_or_403() {
    let s = service().await;
    let c = &s.http;
    // Writes without a header: 401 naming the scheme.
    for path in ["/api/arm", "/api/abort"] {
        let r = c.post(s.url(path)).send().await.unwrap();
        assert_eq!(
            r.headers()
                .get("www-authenticate")
                .unwrap()
                .to_str()
                .unwrap(),
            "Bearer"
        );
        let e = error_body(r, 401).await;
        assert_eq!(e["error"], "unauthorized");
    }
    let cases: [(&str, u16); 5] = [
        ("Basic dXNlcjpwYXNz", 401),
        ("Bearer", 401),
        ("Token test-token-0123456789", 401),
        ("Bearer wrong-token-0123456789", 403),
        ("Bearer test-token-012345678", 403),
    ];
    for (header, want) in cases {
        let r = c
            .post(s.url("/api/arm"))
            .header("authorization", header)
            .send()
            .await
            .unwrap();
        error_body(r, want).await;
    }
    // A query token does not authorise a state change.
    let r = c
        .post(s.url(&format!("/api/arm?token={TOKEN}")))
        .send()
        .await
        .unwrap();
    error_body(r, 401).await;
    let r = c
        .put(s.url("/api/pad"))
        .json(&serde_json::json!({"id": "visual"}))
        .send()
        .await
        .unwrap();
    error_body(r, 401).await;
    // A cross-origin write with the right token is refused.
    let r = c
        .post(s.url("/api/abort"))
        .bearer_auth(TOKEN)
        .header("origin", "http://evil.example")
        .send()
        .await
        .unwrap();
    error_body(r, 403).await;
    // The WebSocket needs the token on its upgrade request.
    for (query, want) in [("", 401), ("?token=nope", 403)] {
        let req = s.ws_url(query).into_client_request().unwrap();
        match tokio_tungstenite::connect_async(req).await {
            Err(tokio_tungstenite::tungstenite::Error::Http(r)) => {
                assert_eq!(r.status().as_u16(), want, "ws {query:?}")
            }
            other => panic!(
                "ws {query:?} should be refused, got {:?}",
                other.map(|_| ())
            ),
        }
    }
    assert_untouched(&s);
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn closed_reads_need_the_token_and_healthz_stays_open() {
    let s = start(SCENARIO, 1.0, |set| set.reads_need_token = true).await;
    let c = &s.http;
    for path in [
        "/api/status",
        "/api/pads",
        "/api/flights",
        "/metrics",
        "/api/openapi.json",
    ] {
        let r = c.get(s.url(path)).send().await.unwrap();
        error_body(r, 401).await;
        let r = c.get(s.url(path)).bearer_auth("nope").send().await.unwrap();
        error_body(r, 403).await;
        let r = c.get(s.url(path)).bearer_auth(TOKEN).send().await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
        let r = c
            .get(s.url(&format!("{path}?token={TOKEN}")))
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{path} with ?token=");
    }
    let r = c.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_security_headers(&r);
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn refuses_a_public_address_without_a_strong_token() {
    let config = common::config();
    let scenario = alight_sim::Scenario::load(&common::repo().join(SCENARIO)).unwrap();
    for token in [None, Some("short-token")] {
        let pilot = alight_onboard::sim_pilot(&config, &scenario).unwrap();
        let mut settings = alight_service::ServiceSettings::from_config(
            &config,
            Some("0.0.0.0:0".parse().unwrap()),
        );
        settings.token = token.map(str::to_string);
        let options = alight_service::StartOptions::from_config(&config, 1.0);
        match alight_service::start(pilot, &settings, options).await {
            Err(alight_service::ServiceError::InsecureListen { .. }) => {}
            Err(e) => panic!("wrong error {e}"),
            Ok(_) => panic!("started on 0.0.0.0 with token {token:?}"),
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_is_a_json_4xx_and_changes_nothing() {
    let s = service().await;
    let c = &s.http;
    let pad = || c.put(s.url("/api/pad")).bearer_auth(TOKEN);
    let json = |r: reqwest::RequestBuilder, body: &str| {
        r.header("content-type", "application/json")
            .body(body.to_string())
    };
    let cases: Vec<(reqwest::RequestBuilder, u16, &str)> = vec![
        (json(pad(), "{\"id\": "), 400, "malformed_json"),
        (json(pad(), "not json"), 400, "malformed_json"),
        (json(pad(), "{\"id\": 5}"), 422, "invalid_body"),
        (json(pad(), "[\"visual\"]"), 422, "invalid_body"),
        (json(pad(), "{}"), 422, "invalid_body"),
        (
            json(pad(), "{\"id\": \"visual\", \"force\": true}"),
            422,
            "invalid_body",
        ),
        (json(pad(), "{\"id\": \"nope\"}"), 422, "unknown_pad"),
        (
            pad().body("{\"id\": \"visual\"}"),
            415,
            "unsupported_media_type",
        ),
        (
            json(pad(), &format!("{{\"id\": \"{}\"}}", "v".repeat(17 * 1024))),
            413,
            "body_too_large",
        ),
        (
            // Chunked, no Content-Length: limited where it is read.
            pad()
                .header("content-type", "application/json")
                .body(reqwest::Body::wrap_stream(futures_util::stream::iter(
                    (0..40).map(|_| Ok::<_, std::io::Error>(vec![b' '; 1024])),
                ))),
            413,
            "body_too_large",
        ),
        (
            c.post(s.url("/api/arm"))
                .bearer_auth(TOKEN)
                .body(vec![b'x'; 20 * 1024]),
            413,
            "body_too_large",
        ),
        (c.get(s.url("/api/nope")), 404, "not_found"),
        (
            c.get(s.url("/api/flights/..%2F..%2Fetc%2Fpasswd")),
            404,
            "not_found",
        ),
        (c.get(s.url("/api/flights/flight-none")), 404, "not_found"),
        (
            c.get(s.url("/api/arm")).bearer_auth(TOKEN),
            405,
            "method_not_allowed",
        ),
        (
            c.delete(s.url("/api/pad")).bearer_auth(TOKEN),
            405,
            "method_not_allowed",
        ),
        (c.post(s.url("/api/status")), 405, "method_not_allowed"),
    ];
    for (req, want, code) in cases {
        let r = req.send().await.unwrap();
        let url = r.url().to_string();
        let e = error_body(r, want).await;
        assert_eq!(e["error"], code, "{url}: {e}");
        if code == "unknown_pad" {
            let ids: Vec<&str> = e["valid_ids"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            assert_eq!(ids, ["active-ir", "passive-ir", "visual"]);
        }
    }
    // A WebSocket client cannot do anything by sending.
    let req = s
        .ws_url(&format!("?token={TOKEN}"))
        .into_client_request()
        .unwrap();
    let (mut ws, _) = tokio_tungstenite::connect_async(req).await.expect("ws");
    use futures_util::SinkExt;
    let _ = ws.send("{\"arm\": true}".into()).await;
    let _ = ws.send(vec![0u8; 64 * 1024].into()).await;
    // The message over the size limit makes the server close the connection: once it has,
    // it has read both (a wait on that, not on a fixed time).
    let closed = tokio::time::timeout(Duration::from_secs(30), async {
        while let Some(Ok(_)) = ws.next().await {}
    })
    .await;
    assert!(closed.is_ok(), "the server kept a client that sent 64 KiB");
    drop(ws);
    let r = c.get(s.url("/healthz")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_untouched(&s);
    assert_eq!(
        s.running
            .handles()
            .metrics
            .recorder_dropped
            .load(std::sync::atomic::Ordering::Relaxed),
        0
    );
    s.running.stop().await.unwrap();
}

/// The simulated pilot, with a switch that holds the loop inside a tick: a call that never
/// returns (a hung library, a stuck detector), as far as the rest of the service can tell.
struct Stalling<P> {
    inner: P,
    hold: Arc<AtomicBool>,
    held: Arc<AtomicBool>,
}

impl<P: Pilot> Pilot for Stalling<P> {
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
        while self.hold.load(Ordering::SeqCst) {
            self.held.store(true, Ordering::SeqCst);
            std::thread::sleep(Duration::from_millis(5));
        }
        self.held.store(false, Ordering::SeqCst);
        self.inner.tick(now, operator)
    }
    fn shutdown(&mut self, now: Duration) -> TickOutput {
        self.inner.shutdown(now)
    }
}

struct Release(Arc<AtomicBool>);

impl Drop for Release {
    fn drop(&mut self) {
        self.0.store(false, Ordering::SeqCst);
    }
}

/// The next notification within `limit`, if one comes.
fn next_notification(socket: &UnixDatagram, limit: Duration) -> Option<String> {
    socket.set_read_timeout(Some(limit)).unwrap();
    let mut buf = [0u8; 256];
    match socket.recv(&mut buf) {
        Ok(n) => Some(String::from_utf8_lossy(&buf[..n]).into_owned()),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            None
        }
        Err(e) => panic!("notification socket: {e}"),
    }
}

/// Receives `want` in order, each within `limit`, off the async workers.
async fn expect_notifications(
    socket: UnixDatagram,
    want: &'static [&'static str],
    limit: Duration,
) -> UnixDatagram {
    tokio::task::spawn_blocking(move || {
        for w in want {
            assert_eq!(next_notification(&socket, limit).as_deref(), Some(*w));
        }
        socket
    })
    .await
    .unwrap()
}

/// Under systemd: READY=1 once serving, WATCHDOG=1 while the loop ticks, none while it is held
/// inside a tick (so systemd's watchdog runs out and restarts the service), again once it
/// ticks, and STOPPING=1 on the way out.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_watchdog_is_kept_alive_only_while_the_loop_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notify.sock");
    let systemd = UnixDatagram::bind(&path).unwrap();
    let timeout = Duration::from_millis(400);
    let hold = Arc::new(AtomicBool::new(false));
    let held = Arc::new(AtomicBool::new(false));
    let (h, d) = (hold.clone(), held.clone());
    let notifier = Arc::new(Notifier::new(path.to_str().unwrap(), Some(timeout)).unwrap());
    let s = start_with(
        SCENARIO,
        1.0,
        move |inner| Stalling {
            inner,
            hold: h,
            held: d,
        },
        |_| {},
        move |o| o.notify = Some(notifier),
    )
    .await;
    // A failed assertion while the loop is held must not leave it held: declared after the
    // service, this is dropped first, and the service's drop can join the loop thread.
    let _release = Release(hold.clone());
    let wait = Duration::from_secs(30);
    let systemd = expect_notifications(systemd, &["READY=1", "WATCHDOG=1"], wait).await;

    hold.store(true, Ordering::SeqCst);
    let deadline = std::time::Instant::now() + wait;
    while !held.load(Ordering::SeqCst) {
        assert!(
            std::time::Instant::now() < deadline,
            "the loop never reached the hold"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // Held: at most the keep-alive for the last tick before the hold, then silence for a whole
    // watchdog timeout, which is what makes systemd act.
    let systemd = tokio::task::spawn_blocking(move || {
        // What was sent before the hold, however late this thread runs, is not counted.
        while next_notification(&systemd, Duration::from_millis(1)).is_some() {}
        let mut after_hold = 0;
        while let Some(m) = next_notification(&systemd, timeout) {
            assert_eq!(m, "WATCHDOG=1");
            after_hold += 1;
            assert!(after_hold <= 1, "keep-alives while the loop is held");
        }
        systemd
    })
    .await
    .unwrap();
    assert!(held.load(Ordering::SeqCst));

    hold.store(false, Ordering::SeqCst);
    let systemd = expect_notifications(systemd, &["WATCHDOG=1"], wait).await;
    s.running.stop().await.unwrap();
    let mut rest = Vec::new();
    while let Some(m) = next_notification(&systemd, Duration::from_millis(200)) {
        rest.push(m);
    }
    assert!(rest.iter().any(|m| m == "STOPPING=1"), "{rest:?}");
}

/// A flight log whose writer was killed mid-line (SIGKILL, a full disk) reads up to its last
/// complete line.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_torn_flight_log_is_served_up_to_its_last_complete_line() {
    let s = service().await;
    let whole = "{\"tick\":0,\"mode\":\"idle\"}\n{\"tick\":1,\"mode\":\"idle\"}\n";
    let id = "flight-20261223T120000Z";
    std::fs::write(
        s.data.path().join(format!("{id}.jsonl")),
        format!("{whole}{{\"tick\":2,\"mo"),
    )
    .unwrap();
    let list = s.get_json("/api/flights").await;
    assert_eq!(list["flights"][0]["id"], id, "{list}");
    assert_eq!(list["flights"][0]["ticks"], 2, "{list}");
    let r = s
        .http
        .get(s.url(&format!("/api/flights/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.text().await.unwrap(), whole);
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pads_list_and_select() {
    let s = service().await;
    let c = &s.http;
    let r = c.get(s.url("/api/pads")).send().await.unwrap();
    assert_security_headers(&r);
    let body: serde_json::Value = r.json().await.unwrap();
    assert_eq!(body["selected"], "active-ir");
    let ids: Vec<&str> = body["pads"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["active-ir", "passive-ir", "visual"]);
    assert_eq!(body["pads"][0]["tags"][0], "tag36h11:564");
    let r = c
        .put(s.url("/api/pad"))
        .bearer_auth(TOKEN)
        .json(&serde_json::json!({"id": "visual"}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let st = s
        .wait_for("pad visual", Duration::from_secs(20), |st| {
            st.record.pad == "visual"
        })
        .await;
    assert_eq!(
        st.record.mode,
        Mode::Idle,
        "selecting while idle does not arm"
    );
    let body: serde_json::Value = s.get_json("/api/pads").await;
    assert_eq!(body["selected"], "visual");
    assert_eq!(body["pads"][2]["selected"], true);
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn documents_metrics_health_video_and_live_feed() {
    let s = service().await;
    let c = &s.http;
    let doc: serde_json::Value = s.get_json("/api/openapi.json").await;
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    for path in [
        "/api/status",
        "/api/live",
        "/api/arm",
        "/api/abort",
        "/api/pads",
        "/api/pad",
        "/api/video.mjpeg",
        "/api/flights",
        "/api/flights/{id}",
        "/api/openapi.json",
        "/metrics",
        "/healthz",
    ] {
        assert!(doc["paths"][path].is_object(), "{path} documented");
    }
    let status: serde_json::Value = s.get_json("/api/status").await;
    for key in [
        "time_s", "mode", "armed", "pad", "sensor", "zoom", "command", "vehicle",
    ] {
        assert!(status.get(key).is_some(), "status has {key}: {status}");
    }
    let metrics = s.get_text("/metrics").await;
    assert!(metrics.contains("alight_loop_tick_seconds_count"));
    assert!(metrics.contains("alight_clients{endpoint=\"live\"}"));
    let health: serde_json::Value = s.get_json("/healthz").await;
    assert_eq!(health["ok"], true);
    // The dashboard is served at `/`.
    let r = c.get(s.url("/")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_security_headers(&r);
    // The MJPEG stream: the first part is a JPEG.
    let r = c.get(s.url("/api/video.mjpeg")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let ct = r.headers()["content-type"].to_str().unwrap().to_string();
    assert!(
        ct.starts_with("multipart/x-mixed-replace; boundary="),
        "{ct}"
    );
    let mut body = r.bytes_stream();
    let mut got = Vec::new();
    while got.len() < 4096 {
        let chunk = tokio::time::timeout(Duration::from_secs(30), body.next())
            .await
            .expect("a frame in time")
            .expect("stream open")
            .expect("bytes");
        got.extend_from_slice(&chunk);
    }
    let start = got
        .windows(2)
        .position(|w| w == [0xff, 0xd8])
        .expect("JPEG start");
    assert!(std::str::from_utf8(&got[..start])
        .unwrap()
        .contains("image/jpeg"));
    drop(body);
    // The live feed: status first, then more status messages.
    let req = s
        .ws_url(&format!("?token={TOKEN}"))
        .into_client_request()
        .unwrap();
    let (mut ws, _) = tokio_tungstenite::connect_async(req).await.expect("ws");
    for _ in 0..3 {
        let msg = tokio::time::timeout(Duration::from_secs(10), ws.next())
            .await
            .expect("a message in time")
            .expect("open")
            .expect("message");
        let v: serde_json::Value = serde_json::from_str(msg.to_text().unwrap()).unwrap();
        assert_eq!(v["type"], "status");
        assert_eq!(v["data"]["mode"], "idle");
    }
    s.running.stop().await.unwrap();
}

/// A generic HTTP client (a fuzzer, a browser's address bar) gets a JSON 400 at once from the
/// WebSocket route, naming the handshake header it lacks, instead of a hang or a bare 400.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_get_of_the_live_feed_is_a_quick_json_400() {
    let s = service().await;
    let live = || s.http.get(s.url("/api/live")).bearer_auth(TOKEN);
    let handshake = |version: &str, key: &str| {
        live()
            .header("connection", "keep-alive, Upgrade")
            .header("upgrade", "websocket")
            .header("sec-websocket-version", version)
            .header("sec-websocket-key", key)
    };
    let key = "dGhlIHNhbXBsZSBub25jZQ==";
    let cases = [
        (live(), "`Connection` must list `Upgrade`"),
        (handshake("8", key), "`Sec-WebSocket-Version` must be 13"),
        (
            handshake("13", "not base64"),
            "`Sec-WebSocket-Key` must be 16 bytes",
        ),
        (
            handshake("13", "dGhlIHNhbXBsZSBub25jZR=="),
            "`Sec-WebSocket-Key`",
        ),
    ];
    for (req, detail) in cases {
        let r = tokio::time::timeout(Duration::from_secs(5), req.send())
            .await
            .expect("an answer in time")
            .unwrap();
        let e = error_body(r, 400).await;
        assert_eq!(e["error"], "bad_handshake", "{e}");
        assert!(e["detail"].as_str().unwrap().contains(detail), "{e}");
    }
    // The token is checked first: no credential, no hint about the handshake.
    let r = s.http.get(s.url("/api/live")).send().await.unwrap();
    error_body(r, 401).await;
    let doc: serde_json::Value = s.get_json("/api/openapi.json").await;
    let live_doc = &doc["paths"]["/api/live"]["get"];
    for code in ["101", "400", "401", "403"] {
        assert!(live_doc["responses"][code].is_object(), "{code} documented");
    }
    let headers: Vec<&str> = live_doc["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["in"] == "header" && p["required"] == true)
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        headers,
        [
            "Connection",
            "Upgrade",
            "Sec-WebSocket-Version",
            "Sec-WebSocket-Key"
        ]
    );
    s.running.stop().await.unwrap();
}

/// `PUT /api/pad` answers 422 `unknown_pad` for any id that is not configured: the schema says
/// so, and admits exactly the configured ids (`{"id": ""}` is not schema-valid).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_pad_schema_admits_only_the_configured_pad_ids() {
    let s = service().await;
    let doc: serde_json::Value = s.get_json("/api/openapi.json").await;
    let id = &doc["components"]["schemas"]["SelectPad"]["properties"]["id"];
    assert_eq!(
        id["enum"],
        serde_json::json!(["active-ir", "passive-ir", "visual"])
    );
    assert_eq!(id["examples"], serde_json::json!(["active-ir"]));
    assert!(doc["paths"]["/api/pad"]["put"]["responses"]["422"].is_object());
    let r = s
        .http
        .put(s.url("/api/pad"))
        .bearer_auth(TOKEN)
        .json(&serde_json::json!({"id": ""}))
        .send()
        .await
        .unwrap();
    assert_eq!(error_body(r, 422).await["error"], "unknown_pad");
    assert_untouched(&s);
    s.running.stop().await.unwrap();
}

/// `alight serve --vehicle KIND` with the shipped configuration: the start-up error.
async fn serve_error(kind: alight_onboard::launch::VehicleKind) -> alight_service::ServiceError {
    alight_onboard::launch::run(
        &common::config(),
        kind,
        None,
        Some("127.0.0.1:0".parse().unwrap()),
        1.0,
        std::future::pending::<()>(),
    )
    .await
    .unwrap_err()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mavlink_without_its_settings_names_the_file() {
    let text = serve_error(alight_onboard::launch::VehicleKind::Mavlink)
        .await
        .to_string();
    assert!(
        text.contains("MAVLink settings") && text.contains("mavlink.toml"),
        "{text}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn psdk_without_the_feature_says_how_to_build_it() {
    let err = serve_error(alight_onboard::launch::VehicleKind::Psdk).await;
    let text = err.to_string();
    assert!(matches!(
        err,
        alight_service::ServiceError::VehicleNotInBuild(_)
    ));
    assert!(
        text.contains("cargo build --release") && text.contains("--features psdk"),
        "{text}"
    );
    assert!(
        text.contains("PSDK_LIB_DIR") && text.contains("deploy/FLYING.md"),
        "{text}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_policy_route_serves_the_running_policys_timeouts() {
    let s = service().await;
    let r = s.http.get(s.url("/api/policy")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    assert_security_headers(&r);
    let body: serde_json::Value = r.json().await.unwrap();
    let t = common::config().policy.timeouts;
    let expected = serde_json::json!({
        "timeouts_s": {
            "static_search": t.static_search.as_secs_f64(),
            "search_down": t.search_down.as_secs_f64(),
            "search_up": t.search_up.as_secs_f64(),
            "zoom_out_1": t.zoom_out_1.as_secs_f64(),
            "zoom_out_2": t.zoom_out_2.as_secs_f64(),
            "ascent": t.ascent.as_secs_f64(),
        }
    });
    assert_eq!(body, expected);
    s.running.stop().await.unwrap();
}

/// The dashboard's typedefs of the server's answers, by schema name: each `@typedef {{ ... }}
/// Name` whose comment says "(`Name` in /api/openapi.json)", with its property names.
fn dashboard_typedefs() -> Vec<(String, String, std::collections::BTreeSet<String>)> {
    let dir = common::repo().join("web/js");
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("web/js") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|e| e != "js") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("a script");
        let file = path.file_name().unwrap().to_string_lossy().to_string();
        for comment in text.split("/**").skip(1) {
            let comment = comment.split("*/").next().unwrap_or_default();
            let Some(at) = comment.find("@typedef {{") else {
                continue;
            };
            let body = &comment[at + "@typedef {{".len()..];
            let Some(end) = body.find("}}") else { continue };
            let name = body[end + 2..]
                .split_whitespace()
                .find(|w| *w != "*")
                .unwrap_or_default();
            if !comment.contains(&format!("(`{name}` in /api/openapi.json)")) {
                continue;
            }
            // Top-level `key: type` pairs, the comment's leading `*` removed.
            let fields: String = body[..end].replace("\n *", " ");
            let (mut depth, mut keys, mut part) =
                (0i32, std::collections::BTreeSet::new(), String::new());
            for ch in fields.chars().chain([',']) {
                match ch {
                    '{' | '[' | '(' | '<' => depth += 1,
                    '}' | ']' | ')' | '>' => depth -= 1,
                    ',' if depth == 0 => {
                        if let Some((key, _)) = part.split_once(':') {
                            keys.insert(key.trim().trim_end_matches('?').to_string());
                        }
                        part.clear();
                        continue;
                    }
                    _ => {}
                }
                part.push(ch);
            }
            found.push((file.clone(), name.to_string(), keys));
        }
    }
    found
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_dashboards_typedefs_are_the_openapi_schemas() {
    let s = service().await;
    let doc: serde_json::Value = s.get_json("/api/openapi.json").await;
    let typedefs = dashboard_typedefs();
    let names: Vec<&str> = typedefs.iter().map(|t| t.1.as_str()).collect();
    for expected in [
        "FlightSummary",
        "PadSummary",
        "StateTimeouts",
        "TickRecord",
        "DetectionRecord",
        "CommandRecord",
        "VehicleRecord",
    ] {
        assert!(
            names.contains(&expected),
            "no typedef of {expected}: {names:?}"
        );
    }
    for (file, name, keys) in &typedefs {
        let schema = &doc["components"]["schemas"][name];
        let properties: std::collections::BTreeSet<String> = schema["properties"]
            .as_object()
            .unwrap_or_else(|| panic!("{file}: no schema {name} in the document"))
            .keys()
            .cloned()
            .collect();
        assert_eq!(
            keys, &properties,
            "{file}: typedef {name} against the schema"
        );
    }
    s.running.stop().await.unwrap();
}
