//! Typed errors at the service's boundary.

use std::net::SocketAddr;

/// Why the service could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    /// The listen address is reachable from other machines and no strong token is set.
    #[error(
        "refusing to listen on {addr}: a non-loopback address needs a token of at least \
         {min_len} characters (config `api.token` or ALIGHT_TOKEN); {reason}"
    )]
    InsecureListen {
        addr: SocketAddr,
        min_len: usize,
        reason: String,
    },
    /// Plain HTTP on an address other machines can reach, without `api.allow_plain_http`.
    #[error(
        "refusing to serve plain HTTP on {addr}: the link is shared with anything in range; set \
         api.tls_cert and api.tls_key (or --tls-cert/--tls-key; `alight gen-cert` makes a pair), \
         or api.allow_plain_http = true for a private wired link"
    )]
    PlainHttp { addr: SocketAddr },
    /// The TLS certificate or key cannot be used.
    #[error("TLS: {file}: {reason}")]
    Tls {
        file: std::path::PathBuf,
        reason: String,
    },
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot start the {what} thread: {source}")]
    Thread {
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The control loop thread ended before it published its first tick, or panicked.
    #[error("the control loop stopped: {0}")]
    LoopStopped(String),
    #[error("HTTP server: {0}")]
    Http(#[source] std::io::Error),
    /// The vehicle backend cannot run in this build (not compiled in, or its SDK not linked):
    /// the message says how to build one that can.
    #[error("{0}")]
    VehicleNotInBuild(String),
    /// Setting up the vehicle, the simulator or the loop failed: `what` could not be set up
    /// because of `source`.
    #[error("{what}: {source}")]
    Setup {
        what: &'static str,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A pad the configuration or the scenario names is not among the configured pads.
    #[error("no pad `{id}` in the configuration (pads: {known})")]
    UnknownPad { id: String, known: String },
    /// The API token has whitespace or control characters in it.
    #[error("the token must not contain whitespace or control characters")]
    TokenCharacters,
}

impl ServiceError {
    /// [`ServiceError::Setup`] of `what`, caused by `source`.
    pub fn setup(
        what: &'static str,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> ServiceError {
        ServiceError::Setup {
            what,
            source: source.into(),
        }
    }

    /// [`ServiceError::UnknownPad`] for `id` among `known`.
    pub fn unknown_pad<'a>(id: &str, known: impl IntoIterator<Item = &'a String>) -> ServiceError {
        let known: Vec<&str> = known.into_iter().map(String::as_str).collect();
        ServiceError::UnknownPad {
            id: id.to_string(),
            known: known.join(", "),
        }
    }
}
