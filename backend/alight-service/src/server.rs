//! Starting and stopping the whole service: loop thread, recorder, HTTP server.

use crate::api::auth::Auth;
use crate::api::{self, video::JpegEncoder, AppState};
use crate::error::ServiceError;
use crate::metrics::Metrics;
use crate::notify::Notifier;
use crate::pilot::Pilot;
use crate::recorder::Recorder;
use crate::runner::{self, LoopHandles, LoopThread, Status};
use crate::settings::{
    check_transport, resolve_token, LoopOptions, ResolvedToken, ServiceSettings,
};
use crate::tls::TlsListener;
use crate::transport::{ClientAddr, PlainListener, TransportOptions};
use axum::extract::connect_info::Connected;
use axum::serve::{IncomingStream, Listener};
use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

/// How long the HTTP server may take to close its connections on shutdown.
const HTTP_DRAIN: Duration = Duration::from_secs(5);

/// Extra start-up choices that are not configuration.
#[derive(Clone, Default)]
pub struct StartOptions {
    pub loop_options: LoopOptions,
    /// Serve the dashboard's files from here at `/`.
    pub static_dir: Option<PathBuf>,
    /// Encodes the video view; without one `/api/video.mjpeg` answers 503.
    pub video_encoder: Option<JpegEncoder>,
    /// The `ALIGHT_TOKEN` value (passed in so tests need not touch the environment).
    pub env_token: Option<String>,
    /// systemd's notification socket: ready, watchdog keep-alives, stopping.
    pub notify: Option<Arc<Notifier>>,
    /// The connections' write deadline and send buffer.
    pub transport: TransportOptions,
}

impl StartOptions {
    /// Start-up options from the validated configuration: the control period, the dashboard at
    /// `<root>/web` when it exists, the OpenCV video encoder, systemd's socket when there is
    /// one.
    pub fn from_config(config: &alight_config::Config, time_scale: f64) -> Self {
        let web = config.root.join("web");
        StartOptions {
            loop_options: LoopOptions {
                period: config.service.control_period(),
                time_scale,
                epoch: None,
            },
            static_dir: web.join("index.html").is_file().then_some(web),
            video_encoder: Some(Arc::new(crate::jpeg::encode)),
            // `Config::load_with_env` has read and checked ALIGHT_TOKEN.
            env_token: config
                .service
                .api
                .token
                .clone()
                .filter(|_| config.service.api.token_from_environment),
            notify: Notifier::from_env().map(Arc::new),
            transport: TransportOptions::default(),
        }
    }
}

/// A running service.
pub struct Running {
    addr: SocketAddr,
    tls: bool,
    token: ResolvedToken,
    handles: LoopHandles,
    loop_thread: Option<LoopThread>,
    shutdown_tx: watch::Sender<bool>,
    server: tokio::task::JoinHandle<std::io::Result<()>>,
    notify: Option<Arc<Notifier>>,
}

/// Start the loop thread and the HTTP server; returns once both run and the address is bound.
pub async fn start<P: Pilot>(
    pilot: P,
    settings: &ServiceSettings,
    options: StartOptions,
) -> Result<Running, ServiceError> {
    let token = resolve_token(
        settings.listen,
        settings.token.as_deref(),
        options.env_token.as_deref(),
    )?;
    check_transport(settings)?;
    let tls_config = match &settings.tls {
        Some(files) => Some(crate::tls::server_config(&files.cert, &files.key)?),
        None => None,
    };
    let listener = tokio::net::TcpListener::bind(settings.listen)
        .await
        .map_err(|source| ServiceError::Bind {
            addr: settings.listen,
            source,
        })?;
    let addr = listener.local_addr().map_err(ServiceError::Http)?;
    let flights_dir = settings.data_dir.clone();
    let metrics = Arc::new(Metrics::default());
    let recorder = Recorder::start(flights_dir.clone(), settings.recorder, metrics.clone())
        .map_err(|source| ServiceError::Thread {
            what: "flight recorder",
            source,
        })?;
    let pads = Arc::new(pilot.pads());
    let policy = Arc::new(api::handlers::PolicySummary::of(
        &pilot.flight_header().policy,
    ));
    let (loop_thread, handles) =
        runner::spawn(pilot, options.loop_options, recorder, metrics.clone()).map_err(
            |source| ServiceError::Thread {
                what: "control loop",
                source,
            },
        )?;
    let (shutdown_tx, shutting_down) = watch::channel(false);
    let first = runner_status(&handles);
    let (live_status, _) = watch::channel(api::live::status_message(&first, &metrics));
    let state = AppState {
        handles: handles.clone(),
        auth: Auth::new(
            token.token.clone(),
            settings.viewer_token.clone(),
            settings.reads_need_token,
        ),
        pads,
        policy,
        flights_dir,
        flight_index: Arc::default(),
        metrics: metrics.clone(),
        hover_on_client_loss: settings.hover_on_client_loss,
        live_status,
        shutting_down: shutting_down.clone(),
        video_encoder: options.video_encoder,
    };
    if let Some(n) = &options.notify {
        n.notify("READY=1");
        if let Some(timeout) = n.watchdog() {
            tokio::spawn(crate::notify::keep_alive(
                n.clone(),
                timeout,
                handles.status.clone(),
                shutting_down.clone(),
            ));
        }
    }
    tokio::spawn(api::live_sampler(state.clone()));
    let app = api::router(state, options.static_dir);
    let server = match tls_config {
        Some(config) => {
            let listener = TlsListener::new(listener, config, options.transport, metrics)
                .map_err(ServiceError::Http)?;
            spawn_server(listener, app, shutting_down)
        }
        None => {
            let listener = PlainListener::new(listener, options.transport, metrics);
            spawn_server(listener, app, shutting_down)
        }
    };
    Ok(Running {
        addr,
        tls: settings.tls.is_some(),
        token,
        handles,
        loop_thread: Some(loop_thread),
        shutdown_tx,
        server,
        notify: options.notify,
    })
}

/// Serve `app` on `listener` until `shutting_down` turns true, with each request's peer address
/// (the failed-authentication limit counts by it).
fn spawn_server<L>(
    listener: L,
    app: axum::Router,
    mut shutting_down: watch::Receiver<bool>,
) -> tokio::task::JoinHandle<std::io::Result<()>>
where
    L: Listener,
    L::Addr: std::fmt::Debug,
    for<'a> ClientAddr: Connected<IncomingStream<'a, L>>,
{
    tokio::spawn(async move {
        axum::serve(
            listener,
            app.into_make_service_with_connect_info::<ClientAddr>(),
        )
        .with_graceful_shutdown(async move {
            let _ = shutting_down.wait_for(|s| *s).await;
        })
        .await
    })
}

fn runner_status(handles: &LoopHandles) -> Arc<Status> {
    handles.status.borrow().clone()
}

impl Running {
    /// The bound address (useful with port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Where to connect: `http://ADDR` or `https://ADDR`.
    pub fn url(&self) -> String {
        let scheme = if self.tls { "https" } else { "http" };
        format!("{scheme}://{}", self.addr)
    }

    /// The token operators must send.
    pub fn token(&self) -> &ResolvedToken {
        &self.token
    }

    /// The loop's channels (the newest status, metrics), as the HTTP side sees them.
    pub fn handles(&self) -> &LoopHandles {
        &self.handles
    }

    /// Run until `shutdown` completes (or the loop thread dies), then stop.
    pub async fn run_until(self, shutdown: impl Future<Output = ()>) -> Result<(), ServiceError> {
        let mut closed = self.handles.status.clone();
        tokio::select! {
            () = shutdown => {}
            // The sender lives in the loop thread: closed means the thread is gone.
            _ = async { while closed.changed().await.is_ok() {} } => {}
        }
        self.stop().await
    }

    /// Abort safely (the loop's last tick), then close the HTTP server.
    pub async fn stop(mut self) -> Result<(), ServiceError> {
        if let Some(n) = &self.notify {
            n.notify("STOPPING=1");
        }
        let mut result = Ok(());
        if let Some(thread) = self.loop_thread.take() {
            let joined = tokio::task::spawn_blocking(move || thread.stop_and_join()).await;
            result = match joined {
                Ok(Ok(())) => Ok(()),
                Ok(Err(e)) => Err(ServiceError::LoopStopped(e)),
                Err(e) => Err(ServiceError::LoopStopped(e.to_string())),
            };
        }
        self.shutdown_tx.send_replace(true);
        match tokio::time::timeout(HTTP_DRAIN, &mut self.server).await {
            Ok(Ok(Ok(()))) => {}
            Ok(Ok(Err(e))) => result = result.and(Err(ServiceError::Http(e))),
            Ok(Err(e)) => result = result.and(Err(ServiceError::LoopStopped(e.to_string()))),
            Err(_) => {
                tracing::warn!("HTTP connections did not close in time; dropping them");
                self.server.abort();
            }
        }
        result
    }
}

/// Start, print where to connect, run until `shutdown`, stop.
pub async fn serve<P: Pilot>(
    pilot: P,
    settings: &ServiceSettings,
    options: StartOptions,
    shutdown: impl Future<Output = ()>,
) -> Result<(), ServiceError> {
    let running = start(pilot, settings, options).await?;
    println!("{}", login_banner(&running.url(), running.token()));
    running.run_until(shutdown).await
}

/// Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        () = terminate => {}
    }
}

/// What `alight serve` prints: the URL and how to log in.
pub fn login_banner(url: &str, token: &ResolvedToken) -> String {
    use crate::settings::TokenSource;
    let source = match token.source {
        TokenSource::Config => "from the configuration",
        TokenSource::Environment => "from ALIGHT_TOKEN",
        TokenSource::Generated => "generated for this run; set ALIGHT_TOKEN to choose one",
    };
    format!(
        "alight serving on {url}\n\
         dashboard: {url}/#token={t}\n\
         token ({source}): {t}\n\
         try: curl -s{k} {url}/api/status\n\
         \x20    curl -s{k} -X POST -H 'Authorization: Bearer {t}' {url}/api/arm\n\
         \x20    curl -s{k} -X POST -H 'Authorization: Bearer {t}' {url}/api/abort",
        t = token.token,
        // A self-signed certificate: curl must be told (or given it with --cacert).
        k = if url.starts_with("https") { " -k" } else { "" },
    )
}
