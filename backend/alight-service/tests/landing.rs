//! Whole landings through the real service with the simulated drone, over HTTP on
//! 127.0.0.1:0: arm and land (every tick recorded), abort during approach, pad selection
//! during a landing, and 50 WebSocket clients through a landing.
//!
//! The scenario is the paper's active-IR start (15 m out, 15 m up: about 90 s of flight), run
//! at 4x real time (the loop ticks at 80 Hz of wall time so the control rate stays 20 Hz on the
//! loop's clock). Landings run one at a time. Tick-time figures are printed, never asserted.

mod common;

use alight_core::Mode;
use common::{command_is_zero, has_event, start, Service, LANDINGS, SCENARIO, SPEED, TOKEN};
use futures_util::StreamExt;
use std::sync::atomic::Ordering;
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

/// Generous wall-clock limit for one landing on a loaded machine (the landing takes ~25 s).
const LANDING_LIMIT: Duration = Duration::from_secs(600);

async fn arm(s: &Service) {
    let r = s.post("/api/arm").await;
    assert_eq!(r.status(), 200, "{}", r.text().await.unwrap_or_default());
}

/// Fly to Landed with `clients` WebSocket clients reading all along; returns the tick-time
/// p50 and p99 (bucket upper bounds, seconds) and the flight log.
async fn land(clients: usize) -> (f64, f64, Vec<serde_json::Value>) {
    let s = start(SCENARIO, SPEED, |_| {}).await;
    let mut readers = Vec::new();
    for _ in 0..clients {
        let req = s
            .ws_url(&format!("?token={TOKEN}"))
            .into_client_request()
            .unwrap();
        let (ws, _) = tokio_tungstenite::connect_async(req).await.expect("ws");
        readers.push(tokio::spawn(async move {
            let (_, mut rx) = ws.split();
            let mut n = 0u64;
            while let Some(Ok(_)) = rx.next().await {
                n += 1;
            }
            n
        }));
    }
    if clients > 0 {
        s.wait_for_clients(clients as u64, Duration::from_secs(30))
            .await;
    }
    arm(&s).await;
    // A second arm while armed is refused with a reason.
    s.wait_for("armed", Duration::from_secs(30), |st| st.record.armed)
        .await;
    let r = s.post("/api/arm").await;
    assert_eq!(r.status(), 409);
    let e: serde_json::Value = r.json().await.unwrap();
    assert!(
        e["detail"].as_str().unwrap().contains("already armed"),
        "{e}"
    );
    let landed = s
        .wait_for("landed", LANDING_LIMIT, |st| st.record.mode == Mode::Landed)
        .await;
    assert!(!landed.record.armed);
    let m = &s.running.handles().metrics;
    let p50 = m.tick.quantile_upper_bound_s(0.5).unwrap_or(f64::NAN);
    let p99 = m.tick.quantile_upper_bound_s(0.99).unwrap_or(f64::NAN);
    assert_eq!(m.recorder_dropped.load(Ordering::Relaxed), 0);
    s.running.stop().await.unwrap();
    let mut received = 0;
    for r in readers {
        received += r.await.unwrap();
    }
    if clients > 0 {
        assert!(received > clients as u64, "clients received the feed");
    }
    let lines = common::flight_lines(s.data.path());
    assert_eq!(common::replays_exactly(s.data.path()), lines.len());
    (p50, p99, lines)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn arm_and_land_records_every_tick_and_50_clients_change_nothing() {
    let _one = LANDINGS.lock().await;
    let (p50_alone, p99_alone, lines) = land(0).await;
    // The recorder has every tick from the arming one to the landed one.
    assert!(lines.len() > 100, "{} ticks", lines.len());
    for (n, l) in lines.iter().enumerate() {
        assert_eq!(l["tick"], n as u64, "tick numbers are consecutive");
    }
    assert!(has_event(&lines[0], "operator", Some("arm")));
    assert_eq!(lines[0]["mode"], "static_search");
    let last = lines.last().unwrap();
    assert_eq!(last["mode"], "landed");
    for w in lines.windows(2) {
        let (a, b) = (
            w[0]["time_s"].as_f64().unwrap(),
            w[1]["time_s"].as_f64().unwrap(),
        );
        assert!(b > a, "time advances tick by tick");
    }
    // The same landing with 50 WebSocket clients.
    let (p50_clients, p99_clients, lines_clients) = land(50).await;
    assert_eq!(lines_clients.last().unwrap()["mode"], "landed");
    for (n, l) in lines_clients.iter().enumerate() {
        assert_eq!(l["tick"], n as u64);
    }
    println!(
        "loop tick time (bucket upper bounds): alone p50 {:.2} ms p99 {:.2} ms over {} ticks; \
         50 clients p50 {:.2} ms p99 {:.2} ms over {} ticks",
        p50_alone * 1e3,
        p99_alone * 1e3,
        lines.len(),
        p50_clients * 1e3,
        p99_clients * 1e3,
        lines_clients.len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn abort_during_approach_hovers_at_the_next_tick() {
    let _one = LANDINGS.lock().await;
    let s = start(SCENARIO, SPEED, |_| {}).await;
    arm(&s).await;
    s.wait_for("approach", LANDING_LIMIT, |st| {
        st.record.mode == Mode::Approach
    })
    .await;
    let r = s.post("/api/abort").await;
    assert_eq!(r.status(), 202);
    let st = s
        .wait_for("aborted", Duration::from_secs(30), |st| {
            st.record.mode == Mode::Aborted
        })
        .await;
    assert!(!st.record.armed);
    assert!(!st.record.vehicle.authority);
    // Abort is accepted in every state, Aborted included.
    assert_eq!(s.post("/api/abort").await.status(), 202);
    s.running.stop().await.unwrap();
    let lines = common::flight_lines(s.data.path());
    // The tick that took the abort request is the one that hovered.
    let i = lines
        .iter()
        .position(|l| has_event(l, "operator", Some("abort")))
        .expect("abort recorded");
    assert_eq!(lines[i - 1]["mode"], "approach");
    assert_eq!(lines[i]["mode"], "aborted");
    assert!(
        command_is_zero(&lines[i]),
        "zero velocity: {}",
        lines[i]["command"]
    );
    assert_eq!(lines[i]["command"]["zoom"], "stop");
    assert_eq!(lines[i]["vehicle"]["authority"], false);
    assert_eq!(i, lines.len() - 1, "the flight ends with the abort");
}

/// A flight log directory that cannot be made (a file stands in its way, as a full or
/// read-only SD card would refuse it): the service starts, the landing goes on, and
/// `/api/status`, `/metrics` and the dropped-line count say that nothing is recorded.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unwritable_log_directory_is_reported_and_the_landing_goes_on() {
    let _one = LANDINGS.lock().await;
    let s = start(SCENARIO, SPEED, |settings| {
        let blocker = settings.data_dir.join("blocker");
        std::fs::write(&blocker, "a file where the log directory should be").unwrap();
        settings.data_dir = blocker.join("flights");
    })
    .await;
    let status = s.get_json("/api/status").await;
    let fault = status["recorder_fault"]
        .as_str()
        .unwrap_or_else(|| panic!("a recorder fault in {status}"));
    assert!(
        fault.contains("cannot create the flight log directory") && fault.contains("blocker"),
        "{fault}"
    );
    let exposition = s.get_text("/metrics").await;
    assert!(
        exposition.contains("\nalight_recorder_fault 1\n"),
        "{exposition}"
    );
    arm(&s).await;
    s.wait_for("approach", LANDING_LIMIT, |st| {
        st.record.mode == Mode::Approach
    })
    .await;
    assert_eq!(s.post("/api/abort").await.status(), 202);
    let st = s
        .wait_for("aborted", Duration::from_secs(30), |st| {
            st.record.mode == Mode::Aborted
        })
        .await;
    assert!(!st.record.vehicle.authority);
    assert!(s.get_json("/api/status").await["recorder_fault"].is_string());
    let m = s.running.handles().metrics.clone();
    s.running.stop().await.unwrap();
    // Stopped, the writer has seen every line: all of them were dropped and counted.
    let dropped = m.recorder_dropped.load(Ordering::Relaxed);
    assert!(dropped > 20, "{dropped} lines dropped");
    assert!(s.data.path().join("blocker").is_file());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn selecting_a_pad_during_a_landing_restarts_from_static_search() {
    let _one = LANDINGS.lock().await;
    let s = start(SCENARIO, SPEED, |_| {}).await;
    arm(&s).await;
    s.wait_for("aim", LANDING_LIMIT, |st| {
        matches!(st.record.mode, Mode::AimDrone | Mode::Approach)
    })
    .await;
    let r = s
        .http
        .put(s.url("/api/pad"))
        .bearer_auth(TOKEN)
        .json(&serde_json::json!({"id": "visual"}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let body: serde_json::Value = r.json().await.unwrap();
    assert!(
        body["detail"].as_str().unwrap().contains("static_search"),
        "{body}"
    );
    s.wait_for("pad visual", Duration::from_secs(30), |st| {
        st.record.pad == "visual"
    })
    .await;
    // The visual pad is not in this world: the landing searches, it does not fly on.
    let st = s.status();
    assert!(st.record.armed);
    assert_eq!(s.post("/api/abort").await.status(), 202);
    s.wait_for("aborted", Duration::from_secs(30), |st| {
        st.record.mode == Mode::Aborted
    })
    .await;
    s.running.stop().await.unwrap();
    let lines = common::flight_lines(s.data.path());
    let i = lines
        .iter()
        .position(|l| has_event(l, "operator", Some("select_pad")))
        .expect("selection recorded");
    assert_eq!(lines[i]["mode"], "static_search", "restarted");
    assert_eq!(lines[i]["pad"], "visual");
    assert!(has_event(&lines[i], "pad_selected", None));
    assert_eq!(lines[i]["policy"]["restarted"], true);
    // The replay builds the visual pad's policy where the loop did, and the abort replays.
    common::replays_exactly(s.data.path());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn losing_the_last_dashboard_aborts_only_when_configured() {
    let _one = LANDINGS.lock().await;
    for hover in [false, true] {
        let s = start(SCENARIO, SPEED, |set| set.hover_on_client_loss = hover).await;
        let req = s
            .ws_url(&format!("?token={TOKEN}"))
            .into_client_request()
            .unwrap();
        let (ws, _) = tokio_tungstenite::connect_async(req).await.expect("ws");
        arm(&s).await;
        s.wait_for("armed", Duration::from_secs(30), |st| st.record.armed)
            .await;
        drop(ws);
        if hover {
            let st = s
                .wait_for("aborted", Duration::from_secs(30), |st| {
                    st.record.mode == Mode::Aborted
                })
                .await;
            assert!(!st.record.armed);
        } else {
            // The landing goes on: still armed a second of loop time after the server saw the
            // client leave.
            s.wait_for_clients(0, Duration::from_secs(30)).await;
            let t0 = s.status().record.time_s;
            let st = s
                .wait_for("a second later", Duration::from_secs(60), |st| {
                    st.record.time_s > t0 + 1.0
                })
                .await;
            assert!(st.record.armed, "mode {}", st.record.mode);
        }
        s.running.stop().await.unwrap();
        let lines = common::flight_lines(s.data.path());
        let client_lost = lines.iter().any(|l| {
            l["events"].as_array().is_some_and(|evs| {
                evs.iter()
                    .any(|e| e["action"] == "abort" && e["reason"] == "client_lost")
            })
        });
        assert_eq!(client_lost, hover, "client-loss abort iff configured");
        // The loop's own abort says why, and so does the record while the landing stays
        // aborted: the client's loss, or else the service's shutdown.
        let why = if hover { "client_lost" } else { "shutdown" };
        let loop_abort = lines.iter().any(|l| {
            l["events"].as_array().is_some_and(|evs| {
                evs.iter()
                    .any(|e| e["kind"] == "abort" && e["reason"] == why)
            })
        });
        assert!(loop_abort, "the loop's abort event has reason {why}");
        // Stopping the service ends autonomy safely either way.
        let last = lines.last().unwrap();
        assert_eq!(last["mode"], "aborted");
        assert_eq!(last["abort_reason"], why);
        assert!(command_is_zero(last));
    }
}
