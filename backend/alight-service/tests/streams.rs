//! Bounded resources: a live-feed client that never reads and an MJPEG viewer that stalls are
//! disconnected and counted, while the loop ticks on and other clients keep being served.

mod common;

use alight_service::transport::TransportOptions;
use common::{start_with, Service, SCENARIO, TOKEN};
use futures_util::StreamExt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpSocket, TcpStream};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

/// A TCP connection to the service whose receive buffer is as small as the kernel allows, so
/// that a peer that reads nothing fills it within seconds.
async fn tiny_window(s: &Service) -> TcpStream {
    let socket = TcpSocket::new_v4().expect("socket");
    socket.set_recv_buffer_size(2048).expect("SO_RCVBUF");
    socket.connect(s.running.addr()).await.expect("connect")
}

/// Wait until `pred` holds of the metrics, polling within a wall-clock `limit`.
async fn wait_metrics(
    s: &Service,
    what: &str,
    limit: Duration,
    pred: impl Fn(&alight_service::metrics::Metrics) -> bool,
) {
    let metrics = s.running.handles().metrics.clone();
    let reached = tokio::time::timeout(limit, async {
        while !pred(&metrics) {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    })
    .await;
    assert!(reached.is_ok(), "{what} not within {limit:?}");
}

/// Counts what a well-behaved client receives, in the background.
fn count_live_messages(s: &Service) -> (Arc<AtomicU64>, tokio::task::JoinHandle<()>) {
    let count = Arc::new(AtomicU64::new(0));
    let req = s
        .ws_url(&format!("?token={TOKEN}"))
        .into_client_request()
        .unwrap();
    let counter = count.clone();
    let task = tokio::spawn(async move {
        let (mut ws, _) = tokio_tungstenite::connect_async(req).await.expect("ws");
        while let Some(Ok(_)) = ws.next().await {
            counter.fetch_add(1, Ordering::SeqCst);
        }
    });
    (count, task)
}

/// The service with send buffers of `send_buffer_bytes` (the kernel's minimum is about 4.6 kB),
/// so that a peer that reads nothing fills them within seconds.
async fn service(send_buffer_bytes: usize, write_stall_limit: Duration) -> Service {
    start_with(
        SCENARIO,
        1.0,
        |p| p,
        |_| {},
        |o| {
            o.transport = TransportOptions {
                write_stall_limit,
                send_buffer_bytes,
            }
        },
    )
    .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_live_client_that_never_reads_is_dropped_and_nobody_waits_for_it() {
    // The write deadline is longer than the live feed's own 5 s send timeout, which acts first.
    let s = service(8 * 1024, Duration::from_secs(20)).await;
    let (received, reader) = count_live_messages(&s);
    s.wait_for_clients(1, Duration::from_secs(30)).await;
    let stream = tiny_window(&s).await;
    let req = s
        .ws_url(&format!("?token={TOKEN}"))
        .into_client_request()
        .unwrap();
    let (silent, _) = tokio_tungstenite::client_async(req, stream)
        .await
        .expect("handshake");
    s.wait_for_clients(2, Duration::from_secs(30)).await;
    let tick0 = s.status().tick;
    let got0 = received.load(Ordering::SeqCst);

    // Its buffers fill at the status rate (10 Hz), then a send waits 5 s and it is dropped.
    wait_metrics(
        &s,
        "the silent client dropped",
        Duration::from_secs(120),
        |m| m.live_dropped.load(Ordering::SeqCst) >= 1,
    )
    .await;
    s.wait_for_clients(1, Duration::from_secs(30)).await;
    // Meanwhile the loop ticked on and the other client was served.
    let ticks = s.status().tick - tick0;
    let got = received.load(Ordering::SeqCst) - got0;
    assert!(
        ticks >= 20,
        "{ticks} ticks while the silent client was open"
    );
    assert!(got >= 5, "{got} messages for the reading client meanwhile");
    drop(silent);
    reader.abort();
    s.running.stop().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_video_viewer_is_closed_at_the_write_deadline() {
    let s = service(64 * 1024, Duration::from_secs(2)).await;
    // A viewer that reads its stream.
    let r = s.http.get(s.url("/api/video.mjpeg")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let bytes = Arc::new(AtomicU64::new(0));
    let counter = bytes.clone();
    let viewer = tokio::spawn(async move {
        let mut body = r.bytes_stream();
        while let Some(Ok(chunk)) = body.next().await {
            counter.fetch_add(chunk.len() as u64, Ordering::SeqCst);
        }
    });
    // A viewer that asks, then reads nothing.
    let mut stalled = tiny_window(&s).await;
    stalled
        .write_all(b"GET /api/video.mjpeg HTTP/1.1\r\nHost: alight\r\n\r\n")
        .await
        .unwrap();
    wait_metrics(&s, "two video clients", Duration::from_secs(30), |m| {
        m.video_clients.load(Ordering::SeqCst) == 2
    })
    .await;
    let bytes0 = bytes.load(Ordering::SeqCst);
    wait_metrics(
        &s,
        "the stalled viewer closed",
        Duration::from_secs(120),
        |m| {
            m.write_stalls.load(Ordering::SeqCst) >= 1
                && m.video_clients.load(Ordering::SeqCst) == 1
        },
    )
    .await;
    let served = bytes.load(Ordering::SeqCst) - bytes0;
    assert!(
        served > 10_000,
        "{served} bytes for the reading viewer while the other stalled"
    );
    let text = s.get_text("/metrics").await;
    assert!(
        text.lines().any(|l| l
            .strip_prefix("alight_write_stalls_total ")
            .is_some_and(|v| v != "0")),
        "counted in /metrics"
    );
    drop(stalled);
    viewer.abort();
    s.running.stop().await.unwrap();
}
