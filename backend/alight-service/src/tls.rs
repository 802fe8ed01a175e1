//! HTTPS for the API: the Wi-Fi link is shared with anything in range.
//!
//! [`TlsListener`] hands axum connections whose TLS handshake has completed. Handshakes run in
//! their own tasks with a deadline and a bound on how many run at once, so a client that
//! connects and says nothing holds neither the accept loop nor unbounded memory.
//! [`self_signed`] makes the pair `alight gen-cert` writes.

use crate::error::ServiceError;
use crate::metrics::Metrics;
use crate::transport::{TransportOptions, WriteDeadline};
use axum::serve::Listener;
use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, Semaphore};
use tokio_rustls::rustls::pki_types::pem::PemObject;
use tokio_rustls::rustls::pki_types::{CertificateDer, PrivateKeyDer};
use tokio_rustls::rustls::ServerConfig;
use tokio_rustls::server::TlsStream;
use tokio_rustls::TlsAcceptor;

/// A handshake not finished in this long is dropped.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);
/// Handshakes in progress at once; connections beyond are closed at once.
const MAX_HANDSHAKES: usize = 64;
/// Finished handshakes waiting for axum to take them.
const ACCEPTED_QUEUE: usize = 16;

/// The server's rustls configuration from a PEM certificate chain and private key. The key file
/// must be open to its owner only, as ssh asks of a private key.
pub fn server_config(cert: &Path, key: &Path) -> Result<Arc<ServerConfig>, ServiceError> {
    let fail = |file: &Path, reason: String| ServiceError::Tls {
        file: file.to_path_buf(),
        reason,
    };
    check_private(key).map_err(|reason| fail(key, reason))?;
    let chain = CertificateDer::pem_file_iter(cert)
        .and_then(|certs| certs.collect::<Result<Vec<_>, _>>())
        .map_err(|e| fail(cert, format!("cannot read a PEM certificate chain: {e}")))?;
    if chain.is_empty() {
        return Err(fail(cert, "holds no certificate".into()));
    }
    let private = PrivateKeyDer::from_pem_file(key)
        .map_err(|e| fail(key, format!("cannot read a PEM private key: {e}")))?;
    // ring, not rustls's default aws-lc-rs: aws-lc-rs would add a long C build to the Raspberry
    // Pi's on-drone build. rustls 0.23.48 deprecates ring's provider for lacking post-quantum
    // key exchange (X25519MLKEM768); the classical suites it keeps are the ones browsers use
    // without it. Revisit when ring gains ML-KEM.
    #[allow(deprecated)]
    let provider = Arc::new(tokio_rustls::rustls::crypto::ring::default_provider());
    let mut config = ServerConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| fail(cert, e.to_string()))?
        .with_no_client_auth()
        .with_single_cert(chain, private)
        .map_err(|e| fail(key, format!("does not fit the certificate: {e}")))?;
    config.alpn_protocols = vec![b"http/1.1".to_vec()];
    Ok(Arc::new(config))
}

fn check_private(key: &Path) -> Result<(), String> {
    match alight_config::secret::open_to_others(key) {
        Ok(None) => Ok(()),
        Ok(Some(mode)) => Err(format!(
            "is the TLS private key, but other users may open it (mode {mode:03o}): `chmod 600` it"
        )),
        Err(e) => Err(format!("cannot read: {e}")),
    }
}

/// A TLS connection over TCP with a deadline on writes.
pub type TlsConnection = TlsStream<WriteDeadline<TcpStream>>;

/// Accepts TCP connections and hands over those whose TLS handshake completed.
pub struct TlsListener {
    accepted: mpsc::Receiver<(TlsConnection, SocketAddr)>,
    local: SocketAddr,
}

impl TlsListener {
    /// Start accepting on `tcp`; the accept task ends when the listener is dropped.
    pub fn new(
        tcp: TcpListener,
        config: Arc<ServerConfig>,
        options: TransportOptions,
        metrics: Arc<Metrics>,
    ) -> std::io::Result<Self> {
        let local = tcp.local_addr()?;
        let (tx, accepted) = mpsc::channel(ACCEPTED_QUEUE);
        let acceptor = TlsAcceptor::from(config);
        tokio::spawn(accept_loop(tcp, acceptor, tx, options, metrics));
        Ok(TlsListener { accepted, local })
    }
}

impl Listener for TlsListener {
    type Io = TlsConnection;
    type Addr = SocketAddr;

    async fn accept(&mut self) -> (Self::Io, Self::Addr) {
        match self.accepted.recv().await {
            Some(conn) => conn,
            // The accept task only ends once this listener is gone: nothing more will come.
            None => std::future::pending().await,
        }
    }

    fn local_addr(&self) -> std::io::Result<Self::Addr> {
        Ok(self.local)
    }
}

async fn accept_loop(
    tcp: TcpListener,
    acceptor: TlsAcceptor,
    tx: mpsc::Sender<(TlsConnection, SocketAddr)>,
    options: TransportOptions,
    metrics: Arc<Metrics>,
) {
    let handshakes = Arc::new(Semaphore::new(MAX_HANDSHAKES));
    loop {
        let (stream, peer) = tokio::select! {
            accepted = crate::transport::accept(&tcp, &options) => accepted,
            () = tx.closed() => return,
        };
        let stream = WriteDeadline::new(stream, options.write_stall_limit, metrics.clone());
        let Ok(permit) = handshakes.clone().try_acquire_owned() else {
            metrics.tls_failures.fetch_add(1, Ordering::Relaxed);
            tracing::debug!(client = %peer, "too many TLS handshakes at once: connection closed");
            continue;
        };
        let acceptor = acceptor.clone();
        let tx = tx.clone();
        let metrics = metrics.clone();
        tokio::spawn(async move {
            let _permit = permit;
            match tokio::time::timeout(HANDSHAKE_TIMEOUT, acceptor.accept(stream)).await {
                Ok(Ok(tls)) => {
                    let _ = tx.send((tls, peer)).await;
                }
                Ok(Err(e)) => {
                    metrics.tls_failures.fetch_add(1, Ordering::Relaxed);
                    tracing::debug!(client = %peer, error = %e, "TLS handshake failed");
                }
                Err(_) => {
                    metrics.tls_failures.fetch_add(1, Ordering::Relaxed);
                    tracing::debug!(client = %peer, "TLS handshake timed out");
                }
            }
        });
    }
}

/// A self-signed certificate for `hosts` (DNS names or IP addresses) and its private key, PEM.
pub struct SelfSigned {
    pub cert_pem: String,
    pub key_pem: String,
    /// SHA-256 of the certificate (DER), as browsers show it: `AB:CD:...`.
    pub fingerprint: String,
}

/// Make a self-signed pair valid for `hosts`, for ten years (an operator pins it once).
pub fn self_signed(hosts: &[String]) -> Result<SelfSigned, String> {
    let mut params =
        rcgen::CertificateParams::new(hosts.to_vec()).map_err(|e| format!("host names: {e}"))?;
    params
        .distinguished_name
        .push(rcgen::DnType::CommonName, "alight onboard service");
    let now = std::time::SystemTime::now();
    params.not_before = now.into();
    params.not_after = (now + Duration::from_secs(10 * 365 * 24 * 3600)).into();
    let key = rcgen::KeyPair::generate().map_err(|e| format!("key: {e}"))?;
    let cert = params
        .self_signed(&key)
        .map_err(|e| format!("certificate: {e}"))?;
    let digest = ring::digest::digest(&ring::digest::SHA256, cert.der());
    let fingerprint = digest
        .as_ref()
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(":");
    Ok(SelfSigned {
        cert_pem: cert.pem(),
        key_pem: key.serialize_pem(),
        fingerprint,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_self_signed_pair_loads_and_a_shared_key_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let pair = self_signed(&["localhost".into(), "127.0.0.1".into()]).unwrap();
        assert_eq!(pair.fingerprint.len(), 32 * 3 - 1);
        let cert = dir.path().join("cert.pem");
        let key = dir.path().join("key.pem");
        std::fs::write(&cert, &pair.cert_pem).unwrap();
        std::fs::write(&key, &pair.key_pem).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
        let err = server_config(&cert, &key).expect_err("shared key refused");
        assert!(err.to_string().contains("chmod 600"), "{err}");
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
        server_config(&cert, &key).expect("the pair loads");
        let err = server_config(&key, &key).expect_err("a key is not a chain");
        assert!(err.to_string().contains("no certificate"), "{err}");
    }
}
