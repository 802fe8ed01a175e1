//! Security of the Wi-Fi link, over real sockets with the simulated drone: HTTPS with a pinned
//! self-signed certificate, plain HTTP refused off loopback, viewer and operator tokens, and the
//! failed-authentication limit.

mod common;

use alight_core::Mode;
use common::{error_body, start, Service, LANDINGS, SCENARIO, SPEED, TOKEN};
use futures_util::StreamExt;
use std::time::Duration;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

const VIEWER: &str = "viewer-token-0123456789";

/// A self-signed pair for 127.0.0.1 in `dir`, the key open to its owner only.
fn pair(dir: &std::path::Path) -> (alight_service::settings::TlsFiles, String) {
    use std::os::unix::fs::PermissionsExt;
    let made = alight_service::tls::self_signed(&["127.0.0.1".into()]).expect("self-signed");
    let files = alight_service::settings::TlsFiles {
        cert: dir.join("cert.pem"),
        key: dir.join("key.pem"),
    };
    std::fs::write(&files.cert, &made.cert_pem).unwrap();
    std::fs::write(&files.key, &made.key_pem).unwrap();
    std::fs::set_permissions(&files.key, std::fs::Permissions::from_mode(0o600)).unwrap();
    (files, made.cert_pem)
}

/// A client that trusts only `cert_pem` (what an operator's pinned browser does).
fn pinned(cert_pem: &str) -> reqwest::Client {
    let cert = reqwest::Certificate::from_pem(cert_pem.as_bytes()).expect("PEM");
    reqwest::Client::builder()
        .use_rustls_tls()
        .tls_built_in_root_certs(false)
        .add_root_certificate(cert)
        .build()
        .expect("client")
}

/// A counter from `/metrics`, read with `token`.
/// rustls trusting only `cert_pem`, for the WebSocket client.
fn pinned_rustls(cert_pem: &str) -> std::sync::Arc<tokio_rustls::rustls::ClientConfig> {
    use tokio_rustls::rustls;
    use tokio_rustls::rustls::pki_types::{pem::PemObject, CertificateDer};
    let mut roots = rustls::RootCertStore::empty();
    roots
        .add(CertificateDer::from_pem_slice(cert_pem.as_bytes()).expect("PEM"))
        .expect("root");
    // The server's provider (see alight_service::tls).
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .expect("TLS versions")
        .with_root_certificates(roots)
        .with_no_client_auth();
    std::sync::Arc::new(config)
}

async fn metric(s: &Service, client: &reqwest::Client, token: &str, name: &str) -> u64 {
    let text = client
        .get(s.url("/metrics"))
        .bearer_auth(token)
        .send()
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    text.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
        .unwrap_or_else(|| panic!("{name} missing from /metrics"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn https_with_a_pinned_certificate_and_nothing_in_plain_text() {
    let certs = tempfile::tempdir().unwrap();
    let (files, cert_pem) = pair(certs.path());
    let s = start(SCENARIO, 1.0, |set| set.tls = Some(files)).await;
    assert!(s.base.starts_with("https://"), "{}", s.base);
    let https = pinned(&cert_pem);
    let r = https.get(s.url("/api/status")).send().await.expect("HTTPS");
    assert_eq!(r.status(), 200);
    let r = https
        .post(s.url("/api/abort"))
        .bearer_auth(TOKEN)
        .send()
        .await
        .expect("HTTPS");
    assert!(r.status().is_success(), "{}", r.status());

    // Plain HTTP on the TLS port gets no answer; neither does a client that does not trust the
    // certificate. Both count as failed handshakes.
    let plain = format!("http://{}/api/status", s.running.addr());
    let err = reqwest::Client::new().get(&plain).send().await.unwrap_err();
    assert!(!err.is_status(), "{err}");
    let untrusting = reqwest::Client::builder()
        .use_rustls_tls()
        .tls_built_in_root_certs(false)
        .build()
        .unwrap();
    let err = untrusting
        .get(s.url("/api/status"))
        .send()
        .await
        .unwrap_err();
    assert!(err.is_connect(), "{err:?}");
    let deadline = tokio::time::Instant::now() + Duration::from_secs(30);
    loop {
        let failed = metric(&s, &https, TOKEN, "alight_tls_handshake_failures_total").await;
        if failed >= 2 {
            break;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "{failed} failed handshakes counted, 2 expected"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    // The live feed over wss (what the dashboard opens on an https page).
    let url = s.ws_url(&format!("?token={TOKEN}"));
    let connector = tokio_tungstenite::Connector::Rustls(pinned_rustls(&cert_pem));
    let (mut ws, _) = tokio_tungstenite::connect_async_tls_with_config(
        url.into_client_request().unwrap(),
        None,
        false,
        Some(connector),
    )
    .await
    .expect("wss");
    let first = tokio::time::timeout(Duration::from_secs(30), ws.next())
        .await
        .expect("a status within 30 s")
        .expect("a message")
        .expect("not an error");
    let msg: serde_json::Value = serde_json::from_str(first.to_text().unwrap()).unwrap();
    assert_eq!(msg["type"], "status");
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plain_http_off_loopback_only_when_allowed_and_the_key_must_be_private() {
    use alight_service::ServiceError;
    let config = common::config();
    let scenario = alight_sim::Scenario::load(&common::repo().join(SCENARIO)).unwrap();
    let certs = tempfile::tempdir().unwrap();
    let (files, _) = pair(certs.path());
    let public = |tweak: &dyn Fn(&mut alight_service::settings::ServiceSettings)| {
        let mut settings = alight_service::ServiceSettings::from_config(
            &config,
            Some("0.0.0.0:0".parse().unwrap()),
        );
        settings.token = Some(TOKEN.into());
        settings.data_dir = certs.path().join("flights");
        tweak(&mut settings);
        settings
    };
    let start = |settings: alight_service::settings::ServiceSettings| {
        let pilot = alight_onboard::sim_pilot(&config, &scenario).unwrap();
        let mut options = alight_service::StartOptions::from_config(&config, 1.0);
        options.env_token = None;
        options.notify = None;
        async move { alight_service::start(pilot, &settings, options).await }
    };
    match start(public(&|_| {})).await {
        Err(ServiceError::PlainHttp { .. }) => {}
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("served plain HTTP on 0.0.0.0"),
    }
    let allowed = start(public(&|s| s.allow_plain_http = true))
        .await
        .expect("plain HTTP when allowed");
    allowed.stop().await.unwrap();
    let with_tls = start(public(&|s| s.tls = Some(files.clone())))
        .await
        .expect("TLS off loopback");
    with_tls.stop().await.unwrap();

    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&files.key, std::fs::Permissions::from_mode(0o640)).unwrap();
    match start(public(&|s| s.tls = Some(files.clone()))).await {
        Err(e @ ServiceError::Tls { .. }) => {
            assert!(e.to_string().contains("key.pem"), "{e}");
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("started with a key other users can read"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_viewer_watches_but_cannot_command() {
    let s = start(SCENARIO, 1.0, |set| {
        set.viewer_token = Some(VIEWER.into());
        set.reads_need_token = true;
    })
    .await;
    let c = &s.http;
    for path in ["/api/status", "/api/pads", "/api/flights", "/metrics"] {
        let r = c.get(s.url(path)).bearer_auth(VIEWER).send().await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
    }
    let req = s
        .ws_url(&format!("?token={VIEWER}"))
        .into_client_request()
        .unwrap();
    let (ws, _) = tokio_tungstenite::connect_async(req)
        .await
        .expect("a viewer's live feed");
    for (method, path) in [
        (reqwest::Method::POST, "/api/arm"),
        (reqwest::Method::POST, "/api/abort"),
        (reqwest::Method::PUT, "/api/pad"),
    ] {
        let r = c
            .request(method, s.url(path))
            .bearer_auth(VIEWER)
            .json(&serde_json::json!({"id": "visual"}))
            .send()
            .await
            .unwrap();
        let e = error_body(r, 403).await;
        assert!(
            e["detail"].as_str().unwrap().contains("viewer"),
            "{path}: {e}"
        );
    }
    let status = s.status();
    assert_eq!(status.record.mode, Mode::Idle);
    assert!(!status.record.armed);
    assert_eq!(status.record.pad, "active-ir");
    // A viewer's refusals are not wrong tokens: nothing counted against the address.
    assert_eq!(metric(&s, c, VIEWER, "alight_auth_failures_total").await, 0);
    drop(ws);
    s.running.stop().await.unwrap();
}

/// With `hover_on_client_loss`, a viewer's open screen does not keep a landing going once the
/// operator's is gone.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_operators_screen_keeps_a_landing_going() {
    let _one = LANDINGS.lock().await;
    let s = start(SCENARIO, SPEED, |set| {
        set.viewer_token = Some(VIEWER.into());
        set.hover_on_client_loss = true;
    })
    .await;
    let connect = |token: &str| {
        let req = s
            .ws_url(&format!("?token={token}"))
            .into_client_request()
            .unwrap();
        tokio_tungstenite::connect_async(req)
    };
    let (viewer, _) = connect(VIEWER).await.expect("viewer ws");
    let (operator, _) = connect(TOKEN).await.expect("operator ws");
    s.wait_for_clients(2, Duration::from_secs(30)).await;
    let r = s.post("/api/arm").await;
    assert!(r.status().is_success(), "{}", r.status());
    s.wait_for("armed", Duration::from_secs(30), |st| st.record.armed)
        .await;
    drop(operator);
    let st = s
        .wait_for("aborted", Duration::from_secs(30), |st| {
            st.record.mode == Mode::Aborted
        })
        .await;
    assert!(!st.record.armed);
    drop(viewer);
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wrong_tokens_are_limited_per_address_but_abort_always_works() {
    use alight_service::api::auth::MAX_FAILURES;
    let s = start(SCENARIO, 1.0, |_| {}).await;
    let c = &s.http;
    for i in 0..MAX_FAILURES {
        let r = c
            .post(s.url("/api/arm"))
            .bearer_auth(format!("guess-{i:016}"))
            .send()
            .await
            .unwrap();
        error_body(r, 403).await;
    }
    // The address is refused now, whatever it sends...
    for token in ["guess-again-0123456789", TOKEN] {
        let r = c
            .post(s.url("/api/arm"))
            .bearer_auth(token)
            .send()
            .await
            .unwrap();
        let retry: u64 = r.headers()["retry-after"]
            .to_str()
            .unwrap()
            .parse()
            .unwrap();
        assert!((1..=60).contains(&retry), "Retry-After {retry}");
        let e = error_body(r, 429).await;
        assert_eq!(e["error"], "too_many_failures");
    }
    let req = s
        .ws_url(&format!("?token={TOKEN}"))
        .into_client_request()
        .unwrap();
    match tokio_tungstenite::connect_async(req).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => assert_eq!(r.status(), 429),
        other => panic!("live feed not limited: {:?}", other.map(|_| ())),
    }
    // ...except the operator's abort.
    let r = s.post("/api/abort").await;
    assert!(
        r.status().is_success(),
        "abort while limited: {}",
        r.status()
    );
    s.wait_for("aborted", Duration::from_secs(30), |st| {
        st.record.mode == Mode::Aborted
    })
    .await;
    // Open reads carry no check and stay open; the metrics count what happened.
    let failures = metric(&s, c, TOKEN, "alight_auth_failures_total").await;
    let limited = metric(&s, c, TOKEN, "alight_auth_limited_total").await;
    assert_eq!(failures, u64::from(MAX_FAILURES));
    assert_eq!(limited, 3);
    s.running.stop().await.unwrap();
}
