//! The API's connections below HTTP: the peer's address for every request, and a deadline on
//! writes, so that a peer that stops reading (a stalled MJPEG viewer, a WebSocket client that
//! never reads, a half-open Wi-Fi link) is closed instead of holding its connection, its buffers
//! and its streaming slot forever. So a stalled client costs bounded memory and never slows
//! the loop.
//!
//! A stalled stream costs no work while it waits: the MJPEG body is only encoded when the
//! connection asks for more, and the live feed's per-client task waits on the socket. The
//! deadline is what ends the wait.

use crate::metrics::Metrics;
use axum::extract::connect_info::Connected;
use axum::serve::{IncomingStream, Listener};
use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::time::Sleep;

/// How connections are held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TransportOptions {
    /// A connection whose peer takes no data for this long while a write waits is closed.
    pub write_stall_limit: Duration,
    /// Each connection's kernel send buffer (`SO_SNDBUF`; Linux doubles it for bookkeeping).
    /// Fixed rather than autotuned up to 4 MB, so that a peer that stops reading holds little
    /// of a Raspberry Pi's memory and is found stalled soon; 256 KiB is ten times what the
    /// video needs over a 50 ms Wi-Fi round trip.
    pub send_buffer_bytes: usize,
}

impl Default for TransportOptions {
    fn default() -> Self {
        TransportOptions {
            write_stall_limit: Duration::from_secs(20),
            send_buffer_bytes: 256 * 1024,
        }
    }
}

/// The peer address of a connection, plain or TLS: what the failed-authentication limit counts
/// by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClientAddr(pub SocketAddr);

impl Connected<IncomingStream<'_, PlainListener>> for ClientAddr {
    fn connect_info(stream: IncomingStream<'_, PlainListener>) -> Self {
        ClientAddr(*stream.remote_addr())
    }
}

impl Connected<IncomingStream<'_, crate::tls::TlsListener>> for ClientAddr {
    fn connect_info(stream: IncomingStream<'_, crate::tls::TlsListener>) -> Self {
        ClientAddr(*stream.remote_addr())
    }
}

/// A stream whose writes fail with `TimedOut` once the peer has taken nothing for `limit` while
/// a write waited. Reads are untouched (an idle keep-alive connection is fine).
pub struct WriteDeadline<S> {
    inner: S,
    limit: Duration,
    stalled: Option<Pin<Box<Sleep>>>,
    metrics: Arc<Metrics>,
}

impl<S> WriteDeadline<S> {
    pub fn new(inner: S, limit: Duration, metrics: Arc<Metrics>) -> Self {
        WriteDeadline {
            inner,
            limit,
            stalled: None,
            metrics,
        }
    }

    /// The inner write made progress (or failed on its own): the clock stops.
    fn progressed<T>(
        &mut self,
        r: Poll<io::Result<T>>,
        cx: &mut Context<'_>,
    ) -> Poll<io::Result<T>> {
        match r {
            Poll::Ready(r) => {
                self.stalled = None;
                Poll::Ready(r)
            }
            Poll::Pending => {
                let limit = self.limit;
                let timer = self
                    .stalled
                    .get_or_insert_with(|| Box::pin(tokio::time::sleep(limit)));
                match timer.as_mut().poll(cx) {
                    Poll::Ready(()) => {
                        self.metrics.write_stalls.fetch_add(1, Ordering::Relaxed);
                        tracing::info!(
                            limit_s = limit.as_secs_f64(),
                            "closing a connection whose peer takes no data"
                        );
                        Poll::Ready(Err(io::Error::new(
                            io::ErrorKind::TimedOut,
                            format!("the peer took no data for {limit:?}"),
                        )))
                    }
                    Poll::Pending => Poll::Pending,
                }
            }
        }
    }
}

impl<S: AsyncRead + Unpin> AsyncRead for WriteDeadline<S> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_read(cx, buf)
    }
}

impl<S: AsyncWrite + Unpin> AsyncWrite for WriteDeadline<S> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        self.progressed(r, cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        self.progressed(r, cx)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let r = Pin::new(&mut self.inner).poll_flush(cx);
        self.progressed(r, cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let r = Pin::new(&mut self.inner).poll_shutdown(cx);
        self.progressed(r, cx)
    }
}

/// Plain TCP connections, each with a [`WriteDeadline`].
pub struct PlainListener {
    tcp: TcpListener,
    options: TransportOptions,
    metrics: Arc<Metrics>,
}

impl PlainListener {
    pub fn new(tcp: TcpListener, options: TransportOptions, metrics: Arc<Metrics>) -> Self {
        PlainListener {
            tcp,
            options,
            metrics,
        }
    }
}

impl Listener for PlainListener {
    type Io = WriteDeadline<TcpStream>;
    type Addr = SocketAddr;

    async fn accept(&mut self) -> (Self::Io, Self::Addr) {
        let (stream, peer) = accept(&self.tcp, &self.options).await;
        let limit = self.options.write_stall_limit;
        (
            WriteDeadline::new(stream, limit, self.metrics.clone()),
            peer,
        )
    }

    fn local_addr(&self) -> io::Result<Self::Addr> {
        self.tcp.local_addr()
    }
}

/// The next connection, its send buffer set; an accept error (out of file descriptors and the
/// like) is logged and waited out instead of spun on.
pub(crate) async fn accept(
    tcp: &TcpListener,
    options: &TransportOptions,
) -> (TcpStream, SocketAddr) {
    loop {
        match tcp.accept().await {
            Ok((stream, peer)) => {
                // Small writes (WebSocket frames, MJPEG part headers) go out at once.
                let _ = stream.set_nodelay(true);
                let sndbuf = options.send_buffer_bytes;
                if let Err(e) = rustix::net::sockopt::set_socket_send_buffer_size(&stream, sndbuf) {
                    tracing::warn!(error = %e, "cannot set a connection's send buffer");
                }
                return (stream, peer);
            }
            Err(e) => {
                tracing::warn!(error = %e, "cannot accept a connection");
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tokio::io::AsyncWriteExt;

    /// A peer that reads nothing: writes fill the buffers, then fail at the deadline.
    #[tokio::test]
    async fn a_write_to_a_peer_that_reads_nothing_fails_at_the_deadline() {
        let (near, _far) = tokio::io::duplex(1024);
        let metrics = Arc::new(Metrics::default());
        let limit = Duration::from_millis(300);
        let mut w = WriteDeadline::new(near, limit, metrics.clone());
        let t0 = tokio::time::Instant::now();
        let chunk = [7u8; 4096];
        let err = loop {
            if let Err(e) = w.write_all(&chunk).await {
                break e;
            }
        };
        assert_eq!(err.kind(), io::ErrorKind::TimedOut);
        assert!(t0.elapsed() >= limit, "{:?}", t0.elapsed());
        assert_eq!(metrics.write_stalls.load(Ordering::Relaxed), 1);
    }

    /// A peer that reads, however slowly, restarts the clock with each piece it takes: 256 reads
    /// 20 ms apart take over 5 s altogether, longer than the 3 s limit, yet none waits long.
    #[tokio::test]
    async fn a_slow_reader_is_not_a_stalled_one() {
        use tokio::io::AsyncReadExt;
        const TOTAL: usize = 256 * 64;
        let (near, mut far) = tokio::io::duplex(64);
        let metrics = Arc::new(Metrics::default());
        let limit = Duration::from_secs(3);
        let mut w = WriteDeadline::new(near, limit, metrics.clone());
        let t0 = tokio::time::Instant::now();
        let reader = tokio::spawn(async move {
            let mut got = 0;
            let mut buf = [0u8; 64];
            while got < TOTAL {
                tokio::time::sleep(Duration::from_millis(20)).await;
                got += far.read(&mut buf).await.unwrap();
            }
            got
        });
        w.write_all(&[1u8; TOTAL])
            .await
            .expect("a slow reader takes it all");
        assert_eq!(reader.await.unwrap(), TOTAL);
        assert!(t0.elapsed() > limit, "{:?}", t0.elapsed());
        assert_eq!(metrics.write_stalls.load(Ordering::Relaxed), 0);
    }
}
