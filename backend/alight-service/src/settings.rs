//! The service's own settings and the token rules: `ALIGHT_TOKEN` over the configuration's
//! token, and a non-loopback address refused without one of at least [`MIN_TOKEN_LEN`]
//! characters.

use crate::error::ServiceError;
pub use alight_config::{RecorderConfig, TlsFiles};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// A token shorter than this is refused on a non-loopback address.
pub const MIN_TOKEN_LEN: usize = 16;

/// What the HTTP side and the runner need from the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceSettings {
    /// Address to listen on (`127.0.0.1:8080` by default; port 0 picks a free port).
    pub listen: SocketAddr,
    /// The operator token from the configuration; `ALIGHT_TOKEN` overrides it.
    pub token: Option<String>,
    /// A viewer's token (reads and the live feed, never a command), if any.
    pub viewer_token: Option<String>,
    /// Serve HTTPS with these files; `None` serves plain HTTP.
    pub tls: Option<TlsFiles>,
    /// Serve plain HTTP on a non-loopback address.
    pub allow_plain_http: bool,
    /// Read-only endpoints (status, pads, flights, video, metrics, OpenAPI) need the token too.
    /// `/healthz` is always open.
    pub reads_need_token: bool,
    /// Flight logs (one `<id>.jsonl` per armed flight) are written here.
    pub data_dir: PathBuf,
    /// The flight logs' disk budget and free-space floor.
    pub recorder: RecorderConfig,
    /// When the last dashboard WebSocket disconnects during a landing, abort (hover, authority
    /// released) instead of landing on.
    pub hover_on_client_loss: bool,
}

impl ServiceSettings {
    /// The service settings from the validated configuration; `listen` overrides `api.listen`.
    pub fn from_config(config: &alight_config::Config, listen: Option<SocketAddr>) -> Self {
        let api = &config.service.api;
        ServiceSettings {
            listen: listen.unwrap_or(api.listen),
            // A token from ALIGHT_TOKEN goes in as such (`StartOptions::from_config`), so that
            // `serve` says where it came from.
            token: api.token.clone().filter(|_| !api.token_from_environment),
            viewer_token: api.viewer_token.clone(),
            tls: api.tls.clone(),
            allow_plain_http: api.allow_plain_http,
            reads_need_token: api.read_only_needs_auth,
            data_dir: config.service.data_dir.clone(),
            recorder: config.service.recorder,
            hover_on_client_loss: api.hover_on_client_loss,
        }
    }
}

/// Options of the loop runner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOptions {
    /// Control period on the loop's clock (SPEC §6: 50 ms, 20 Hz).
    pub period: Duration,
    /// How many loop-clock seconds pass per wall-clock second (1 for a real aircraft; tests run
    /// the simulator faster). The loop ticks every `period / time_scale` of wall time, so the
    /// control rate on the loop's clock stays 20 Hz.
    pub time_scale: f64,
    /// The instant the loop's clock reads zero. `None`: when the loop starts. A real aircraft's
    /// backend stamps telemetry and frames with a clock from the same epoch.
    pub epoch: Option<std::time::Instant>,
}

impl Default for LoopOptions {
    fn default() -> Self {
        LoopOptions {
            period: Duration::from_millis(50),
            time_scale: 1.0,
            epoch: None,
        }
    }
}

/// Where the effective token came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TokenSource {
    Config,
    Environment,
    /// None configured on a loopback address: a random one was made for this run.
    Generated,
}

/// The token in force and where it came from.
#[derive(Clone, PartialEq, Eq)]
pub struct ResolvedToken {
    pub token: String,
    pub source: TokenSource,
}

impl std::fmt::Debug for ResolvedToken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // Never log the token itself.
        f.debug_struct("ResolvedToken")
            .field("len", &self.token.len())
            .field("source", &self.source)
            .finish()
    }
}

/// Pick the token (environment over config), and refuse a non-loopback address without a token
/// of at least [`MIN_TOKEN_LEN`] characters. On loopback without any token a random one is made,
/// so state-changing requests always need one.
pub fn resolve_token(
    listen: SocketAddr,
    config_token: Option<&str>,
    env_token: Option<&str>,
) -> Result<ResolvedToken, ServiceError> {
    let chosen = match (env_token.filter(|t| !t.is_empty()), config_token) {
        (Some(t), _) => Some((t, TokenSource::Environment)),
        (None, Some(t)) if !t.is_empty() => Some((t, TokenSource::Config)),
        _ => None,
    };
    let loopback = listen.ip().is_loopback();
    match chosen {
        Some((t, source)) => {
            if !loopback && t.chars().count() < MIN_TOKEN_LEN {
                return Err(ServiceError::InsecureListen {
                    addr: listen,
                    min_len: MIN_TOKEN_LEN,
                    reason: format!("the token has {} characters", t.chars().count()),
                });
            }
            if t.chars().any(|c| c.is_whitespace() || c.is_control()) {
                return Err(ServiceError::TokenCharacters);
            }
            Ok(ResolvedToken {
                token: t.to_string(),
                source,
            })
        }
        None if loopback => Ok(ResolvedToken {
            token: random_token()?,
            source: TokenSource::Generated,
        }),
        None => Err(ServiceError::InsecureListen {
            addr: listen,
            min_len: MIN_TOKEN_LEN,
            reason: "no token is set".into(),
        }),
    }
}

/// Refuse plain HTTP on an address other machines can reach, unless allowed, and a weak viewer
/// token there.
pub fn check_transport(settings: &ServiceSettings) -> Result<(), ServiceError> {
    let listen = settings.listen;
    if listen.ip().is_loopback() {
        return Ok(());
    }
    if settings.tls.is_none() && !settings.allow_plain_http {
        return Err(ServiceError::PlainHttp { addr: listen });
    }
    match &settings.viewer_token {
        Some(t) if t.chars().count() < MIN_TOKEN_LEN => Err(ServiceError::InsecureListen {
            addr: listen,
            min_len: MIN_TOKEN_LEN,
            reason: format!("the viewer token has {} characters", t.chars().count()),
        }),
        _ => Ok(()),
    }
}

/// 32 hex characters from the kernel's random source.
fn random_token() -> Result<String, ServiceError> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| ServiceError::setup("a token from /dev/urandom", e))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::server::StartOptions;
    use alight_config::Config;
    use std::path::Path;

    fn shipped(token_from_env: Option<&str>) -> Config {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/alight.toml");
        Config::load_with_token(&path, token_from_env.map(str::to_string)).expect("shipped config")
    }

    fn source(config: &Config) -> (String, TokenSource) {
        let s = ServiceSettings::from_config(config, None);
        let o = StartOptions::from_config(config, 1.0);
        let t = resolve_token(s.listen, s.token.as_deref(), o.env_token.as_deref())
            .expect("token resolves");
        (t.token, t.source)
    }

    #[test]
    fn serve_says_where_its_token_came_from() {
        let from_env = "an-operator-token-from-the-environment";
        assert_eq!(
            source(&shipped(Some(from_env))),
            (from_env.to_string(), TokenSource::Environment)
        );
        let mut config = shipped(None);
        config.service.api.token = Some("an-operator-token-from-the-file".into());
        assert_eq!(
            source(&config),
            (
                "an-operator-token-from-the-file".into(),
                TokenSource::Config
            )
        );
        config.service.api.token = None;
        assert_eq!(source(&config).1, TokenSource::Generated);
    }

    fn addr(s: &str) -> SocketAddr {
        s.parse().expect("test address")
    }

    #[test]
    fn environment_token_overrides_config() {
        let r = resolve_token(
            addr("127.0.0.1:8080"),
            Some("from-config"),
            Some("from-env"),
        )
        .expect("loopback");
        assert_eq!(r.token, "from-env");
        assert_eq!(r.source, TokenSource::Environment);
        let r = resolve_token(addr("127.0.0.1:8080"), Some("from-config"), Some("")).unwrap();
        assert_eq!(r.source, TokenSource::Config);
    }

    #[test]
    fn non_loopback_without_strong_token_is_refused() {
        for token in [None, Some("short")] {
            let err = resolve_token(addr("0.0.0.0:8080"), token, None).unwrap_err();
            assert!(matches!(err, ServiceError::InsecureListen { .. }), "{err}");
        }
        let ok = resolve_token(addr("0.0.0.0:8080"), Some("0123456789abcdef"), None).unwrap();
        assert_eq!(ok.token.len(), 16);
    }

    #[test]
    fn loopback_without_token_generates_one() {
        let a = resolve_token(addr("127.0.0.1:0"), None, None).unwrap();
        let b = resolve_token(addr("[::1]:0"), None, None).unwrap();
        assert_eq!(a.source, TokenSource::Generated);
        assert_eq!(a.token.len(), 32);
        assert_ne!(a.token, b.token);
    }

    fn settings(listen: &str) -> ServiceSettings {
        ServiceSettings {
            listen: addr(listen),
            token: Some("0123456789abcdef".into()),
            viewer_token: None,
            tls: None,
            allow_plain_http: false,
            reads_need_token: false,
            data_dir: PathBuf::from("data/flights"),
            recorder: RecorderConfig {
                max_total_bytes: 1,
                min_free_bytes: 0,
            },
            hover_on_client_loss: false,
        }
    }

    #[test]
    fn plain_http_only_on_loopback_unless_allowed() {
        assert!(check_transport(&settings("127.0.0.1:8080")).is_ok());
        assert!(check_transport(&settings("[::1]:8080")).is_ok());
        let open = settings("0.0.0.0:8080");
        let err = check_transport(&open).unwrap_err();
        assert!(matches!(err, ServiceError::PlainHttp { .. }), "{err}");
        let allowed = ServiceSettings {
            allow_plain_http: true,
            ..open.clone()
        };
        assert!(check_transport(&allowed).is_ok());
        let tls = ServiceSettings {
            tls: Some(TlsFiles {
                cert: "cert.pem".into(),
                key: "key.pem".into(),
            }),
            ..open.clone()
        };
        assert!(check_transport(&tls).is_ok());
        let weak_viewer = ServiceSettings {
            viewer_token: Some("short".into()),
            ..tls
        };
        let err = check_transport(&weak_viewer).unwrap_err();
        assert!(err.to_string().contains("viewer token"), "{err}");
    }

    #[test]
    fn debug_never_shows_the_token() {
        let r = resolve_token(addr("127.0.0.1:0"), Some("secret-secret-secret"), None).unwrap();
        assert!(!format!("{r:?}").contains("secret"));
    }
}
