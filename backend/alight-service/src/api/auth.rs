//! Authentication: `Authorization: Bearer TOKEN`, compared in constant time. `GET` requests may
//! carry the token as `?token=` instead (a browser cannot set headers on a WebSocket or an
//! `<img>`); state-changing requests need the header, which a cross-site form cannot send.
//!
//! Two roles: the operator's token may do everything; a viewer's token may read and watch
//! (status, pads, flights, video, metrics, the live feed) but never arm, abort or choose the pad.
//! An address that sends [`MAX_FAILURES`] wrong tokens within [`FAILURE_WINDOW`] is refused (429)
//! until the window ends, except that the operator's own token can always abort.

use super::error::ApiError;
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::response::{IntoResponse, Response};
use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use subtle::ConstantTimeEq;

/// Wrong tokens from one address within [`FAILURE_WINDOW`] before it is refused.
pub const MAX_FAILURES: u32 = 10;
/// The window over which wrong tokens are counted, and how long an address is then refused.
pub const FAILURE_WINDOW: Duration = Duration::from_secs(60);
/// Addresses the limiter remembers at once (bounded memory under a spray of addresses).
const MAX_TRACKED: usize = 4096;

/// Who may do what.
#[derive(Clone)]
pub struct Auth {
    operator: String,
    viewer: Option<String>,
    reads_need_token: bool,
    limiter: Arc<Mutex<FailureLimiter>>,
}

/// What a request wants to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Status, pads, flights, video, metrics, OpenAPI.
    Read,
    /// The live WebSocket: always needs a token (an operator's connection can keep a landing
    /// going, see `hover_on_client_loss`).
    Live,
    /// Arm, select pad.
    Write,
    /// Abort: a write that the failed-authentication limit never blocks for the operator.
    Abort,
}

impl Access {
    fn is_command(self) -> bool {
        matches!(self, Access::Write | Access::Abort)
    }
}

/// Whose token a request carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Operator,
    Viewer,
}

/// Why a request is refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Denied {
    /// No usable credential (401).
    NoCredential(&'static str),
    /// A token that is neither the operator's nor the viewer's (403; counted).
    WrongToken,
    /// A viewer's token on a command (403).
    ViewerCannotCommand,
    /// A state change from another origin (403).
    CrossOrigin,
    /// The address sent too many wrong tokens (429).
    Limited { retry_after: Duration },
}

impl Denied {
    fn api_error(&self) -> ApiError {
        match self {
            Denied::NoCredential(detail) => ApiError::unauthorized(*detail),
            Denied::WrongToken => ApiError::forbidden("the token is not valid"),
            Denied::ViewerCannotCommand => {
                ApiError::forbidden("a viewer's token cannot arm, abort or choose the pad")
            }
            Denied::CrossOrigin => {
                ApiError::forbidden("cross-origin requests may not change anything")
            }
            Denied::Limited { .. } => ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_failures",
                "too many wrong tokens from this address; wait and retry",
            ),
        }
    }
}

impl IntoResponse for Denied {
    /// 401 answers name the scheme; 429 answers say when to retry.
    fn into_response(self) -> Response {
        let mut r = self.api_error().into_response();
        match self {
            Denied::NoCredential(_) => {
                r.headers_mut()
                    .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
            }
            Denied::Limited { retry_after } => {
                let secs = retry_after.as_secs_f64().ceil().max(1.0) as u64;
                r.headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(secs));
            }
            _ => {}
        }
        r
    }
}

impl Auth {
    /// `operator` may do everything, `viewer` (when set) may read and watch.
    pub fn new(operator: String, viewer: Option<String>, reads_need_token: bool) -> Self {
        Auth {
            operator,
            viewer,
            reads_need_token,
            limiter: Arc::new(Mutex::new(FailureLimiter::default())),
        }
    }

    /// Allow or refuse a request from `client` (`None`: the address is unknown, no limit) at
    /// `now`. `Ok(None)` is an open read that carried no check.
    pub fn check(
        &self,
        access: Access,
        method: &Method,
        headers: &HeaderMap,
        query: Option<&str>,
        client: Option<IpAddr>,
        now: Instant,
    ) -> Result<Option<Role>, Denied> {
        if access == Access::Read && !self.reads_need_token {
            return Ok(None);
        }
        if access.is_command() {
            check_same_origin(headers)?;
        }
        let presented = presented_token(method, headers, query);
        let role = presented.as_deref().ok().and_then(|t| self.role_of(t));
        let mut limiter = self
            .limiter
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(retry_after) = client.and_then(|c| limiter.refused_for(c, now)) {
            // Abort always works for the operator: it can only stop the aircraft.
            if !(access == Access::Abort && role == Some(Role::Operator)) {
                return Err(Denied::Limited { retry_after });
            }
        }
        presented?;
        match role {
            Some(Role::Operator) => Ok(Some(Role::Operator)),
            Some(Role::Viewer) if access.is_command() => Err(Denied::ViewerCannotCommand),
            Some(Role::Viewer) => Ok(Some(Role::Viewer)),
            None => {
                if let Some(c) = client {
                    limiter.failed(c, now);
                }
                Err(Denied::WrongToken)
            }
        }
    }

    /// Compares with both tokens, each in constant time in its content (only lengths can be
    /// learned).
    fn role_of(&self, presented: &str) -> Option<Role> {
        let operator = same(presented, &self.operator);
        let viewer = self.viewer.as_deref().is_some_and(|v| same(presented, v));
        if operator {
            Some(Role::Operator)
        } else if viewer {
            Some(Role::Viewer)
        } else {
            None
        }
    }
}

fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    a.len() == b.len() && bool::from(a.ct_eq(b))
}

/// The token a request presents: the `Authorization` header, or `?token=` on a `GET`.
fn presented_token(
    method: &Method,
    headers: &HeaderMap,
    query: Option<&str>,
) -> Result<String, Denied> {
    const BEARER: &str = "the Authorization header must be `Bearer TOKEN`";
    match headers.get(header::AUTHORIZATION) {
        Some(value) => {
            let value = value
                .to_str()
                .map_err(|_| Denied::NoCredential("the Authorization header is not text"))?;
            let (scheme, token) = value.split_once(' ').ok_or(Denied::NoCredential(BEARER))?;
            if !scheme.eq_ignore_ascii_case("bearer") || token.trim().is_empty() {
                return Err(Denied::NoCredential(BEARER));
            }
            Ok(token.trim().to_string())
        }
        None => match query_token(query) {
            Some(t) if method == Method::GET => Ok(t),
            _ => Err(Denied::NoCredential(
                "this request needs `Authorization: Bearer TOKEN`",
            )),
        },
    }
}

/// Wrong tokens per address in fixed windows: after [`MAX_FAILURES`] in one window, the address
/// is refused until the window ends. Pure: time is passed in.
#[derive(Debug, Default)]
pub struct FailureLimiter {
    by_address: HashMap<IpAddr, Window>,
}

#[derive(Debug, Clone, Copy)]
struct Window {
    start: Instant,
    failures: u32,
}

impl FailureLimiter {
    /// How long `client` is still refused, if it is.
    pub fn refused_for(&self, client: IpAddr, now: Instant) -> Option<Duration> {
        let w = self.by_address.get(&client)?;
        let left = (w.start + FAILURE_WINDOW).checked_duration_since(now)?;
        (w.failures >= MAX_FAILURES && !left.is_zero()).then_some(left)
    }

    /// Count a wrong token from `client`.
    pub fn failed(&mut self, client: IpAddr, now: Instant) {
        if !self.by_address.contains_key(&client) && self.by_address.len() >= MAX_TRACKED {
            self.forget_oldest(now);
        }
        let w = self.by_address.entry(client).or_insert(Window {
            start: now,
            failures: 0,
        });
        if now.saturating_duration_since(w.start) >= FAILURE_WINDOW {
            *w = Window {
                start: now,
                failures: 0,
            };
        }
        w.failures = w.failures.saturating_add(1);
    }

    /// Drop ended windows; if none has ended, the oldest.
    fn forget_oldest(&mut self, now: Instant) {
        self.by_address
            .retain(|_, w| now.saturating_duration_since(w.start) < FAILURE_WINDOW);
        if self.by_address.len() >= MAX_TRACKED {
            if let Some(oldest) = self
                .by_address
                .iter()
                .min_by_key(|(_, w)| w.start)
                .map(|(a, _)| *a)
            {
                self.by_address.remove(&oldest);
            }
        }
    }

    /// Addresses remembered.
    pub fn tracked(&self) -> usize {
        self.by_address.len()
    }
}

/// The `token` query parameter, percent-decoded (the dashboard sends
/// `encodeURIComponent(token)`).
fn query_token(query: Option<&str>) -> Option<String> {
    query?
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == "token")
        .and_then(|(_, v)| percent_decode(v))
        .filter(|v| !v.is_empty())
}

/// `%XX` escapes and `+` as space; `None` for a malformed escape or non-UTF-8 result.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'%' => {
                let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            b => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// A browser sends `Origin` on cross-site requests; refuse state changes from another origin
/// than the one serving the API (no CORS for other origins).
fn check_same_origin(headers: &HeaderMap) -> Result<(), Denied> {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return Ok(());
    };
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    let origin_host = origin
        .to_str()
        .ok()
        .and_then(|o| o.split_once("://"))
        .map(|(_, rest)| rest.trim_end_matches('/'));
    match (origin_host, host) {
        (Some(o), Some(h)) if o.eq_ignore_ascii_case(h) => Ok(()),
        _ => Err(Denied::CrossOrigin),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::{HeaderValue, StatusCode};

    fn headers(pairs: &[(header::HeaderName, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(k.clone(), HeaderValue::from_str(v).unwrap());
        }
        h
    }

    fn status(r: Result<Option<Role>, Denied>) -> Option<StatusCode> {
        r.err().map(|e| e.api_error().status)
    }

    const OPERATOR: &str = "0123456789abcdef";
    const VIEWER: &str = "viewer-viewer-viewer";

    /// A check from an unknown address (no limit), now.
    trait CheckNow {
        fn check_now(
            &self,
            access: Access,
            method: &Method,
            headers: &HeaderMap,
            query: Option<&str>,
        ) -> Result<Option<Role>, Denied>;
    }

    impl CheckNow for Auth {
        fn check_now(
            &self,
            access: Access,
            method: &Method,
            headers: &HeaderMap,
            query: Option<&str>,
        ) -> Result<Option<Role>, Denied> {
            Auth::check(self, access, method, headers, query, None, Instant::now())
        }
    }

    fn operator_only(reads_need_token: bool) -> Auth {
        Auth::new(OPERATOR.into(), None, reads_need_token)
    }

    #[test]
    fn bearer_token_rules() {
        let auth = operator_only(true);
        let post = Method::POST;
        let w = Access::Write;
        let ok = headers(&[(header::AUTHORIZATION, "Bearer 0123456789abcdef")]);
        assert_eq!(status(auth.check_now(w, &post, &ok, None)), None);
        let lower = headers(&[(header::AUTHORIZATION, "bearer 0123456789abcdef")]);
        assert_eq!(status(auth.check_now(w, &post, &lower, None)), None);
        let cases = [
            (headers(&[]), StatusCode::UNAUTHORIZED),
            (
                headers(&[(header::AUTHORIZATION, "Basic abc")]),
                StatusCode::UNAUTHORIZED,
            ),
            (
                headers(&[(header::AUTHORIZATION, "Bearer")]),
                StatusCode::UNAUTHORIZED,
            ),
            (
                headers(&[(header::AUTHORIZATION, "Bearer  ")]),
                StatusCode::UNAUTHORIZED,
            ),
            (
                headers(&[(header::AUTHORIZATION, "Bearer wrong")]),
                StatusCode::FORBIDDEN,
            ),
            (
                headers(&[(header::AUTHORIZATION, "Bearer 0123456789abcdeF")]),
                StatusCode::FORBIDDEN,
            ),
        ];
        for (h, want) in cases {
            assert_eq!(
                status(auth.check_now(w, &post, &h, None)),
                Some(want),
                "{h:?}"
            );
        }
    }

    #[test]
    fn query_token_only_for_get() {
        let auth = operator_only(true);
        let q = Some("a=1&token=0123456789abcdef");
        let none = HeaderMap::new();
        assert_eq!(
            status(auth.check_now(Access::Live, &Method::GET, &none, q)),
            None
        );
        assert_eq!(
            status(auth.check_now(Access::Write, &Method::POST, &none, q)),
            Some(StatusCode::UNAUTHORIZED)
        );
        assert_eq!(
            status(auth.check_now(Access::Read, &Method::GET, &none, Some("token=nope"))),
            Some(StatusCode::FORBIDDEN)
        );
    }

    #[test]
    fn query_tokens_are_percent_decoded() {
        let auth = Auth::new("a&b%c=d".into(), None, true);
        let none = HeaderMap::new();
        let q = Some("token=a%26b%25c%3Dd");
        assert_eq!(
            status(auth.check_now(Access::Live, &Method::GET, &none, q)),
            None
        );
        assert_eq!(percent_decode("%zz"), None);
        assert_eq!(percent_decode("%4"), None);
    }

    #[test]
    fn open_reads_still_guard_writes_and_live() {
        let auth = operator_only(false);
        let none = HeaderMap::new();
        assert_eq!(
            status(auth.check_now(Access::Read, &Method::GET, &none, None)),
            None
        );
        assert!(auth
            .check_now(Access::Live, &Method::GET, &none, None)
            .is_err());
        assert!(auth
            .check_now(Access::Write, &Method::POST, &none, None)
            .is_err());
    }

    #[test]
    fn cross_origin_writes_are_refused() {
        let auth = operator_only(true);
        let bearer = "Bearer 0123456789abcdef";
        let same = headers(&[
            (header::AUTHORIZATION, bearer),
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://127.0.0.1:8080"),
        ]);
        assert_eq!(
            status(auth.check_now(Access::Write, &Method::POST, &same, None)),
            None
        );
        let other = headers(&[
            (header::AUTHORIZATION, bearer),
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://evil.example"),
        ]);
        assert_eq!(
            status(auth.check_now(Access::Write, &Method::POST, &other, None)),
            Some(StatusCode::FORBIDDEN)
        );
    }

    fn bearer(token: &str) -> HeaderMap {
        headers(&[(header::AUTHORIZATION, &format!("Bearer {token}"))])
    }

    #[test]
    fn a_viewer_reads_and_watches_but_never_commands() {
        let auth = Auth::new(OPERATOR.into(), Some(VIEWER.into()), true);
        let (get, post) = (Method::GET, Method::POST);
        let v = bearer(VIEWER);
        assert_eq!(
            auth.check_now(Access::Read, &get, &v, None),
            Ok(Some(Role::Viewer))
        );
        assert_eq!(
            auth.check_now(Access::Live, &get, &v, None),
            Ok(Some(Role::Viewer))
        );
        for access in [Access::Write, Access::Abort] {
            assert_eq!(
                auth.check_now(access, &post, &v, None),
                Err(Denied::ViewerCannotCommand)
            );
        }
        let o = bearer(OPERATOR);
        for access in [Access::Read, Access::Live, Access::Write, Access::Abort] {
            assert_eq!(
                auth.check_now(access, &post, &o, None),
                Ok(Some(Role::Operator))
            );
        }
        // Without a viewer token configured, nothing else is a viewer.
        let auth = operator_only(true);
        assert_eq!(
            auth.check_now(Access::Read, &get, &v, None),
            Err(Denied::WrongToken)
        );
    }

    #[test]
    fn wrong_tokens_from_one_address_are_limited_but_the_operator_can_abort() {
        let auth = Auth::new(OPERATOR.into(), Some(VIEWER.into()), true);
        let t0 = Instant::now();
        let attacker: IpAddr = "192.168.1.66".parse().unwrap();
        let other: IpAddr = "192.168.1.7".parse().unwrap();
        let (wrong, operator, viewer) = (
            bearer("guess-guess-guess"),
            bearer(OPERATOR),
            bearer(VIEWER),
        );
        // A request of `access` with `h` from `client`, `s` seconds in.
        let ask = |access, h: &HeaderMap, client, s: u64| {
            let method = if access == Access::Read {
                Method::GET
            } else {
                Method::POST
            };
            let now = t0 + Duration::from_secs(s);
            Auth::check(&auth, access, &method, h, None, Some(client), now)
        };
        for i in 0..MAX_FAILURES {
            let r = ask(Access::Write, &wrong, attacker, 1);
            assert_eq!(r, Err(Denied::WrongToken), "failure {i}");
        }
        // Now even the right token is refused from that address, for the rest of the window...
        assert_eq!(
            ask(Access::Write, &operator, attacker, 2),
            Err(Denied::Limited {
                retry_after: Duration::from_secs(59)
            })
        );
        let r = ask(Access::Read, &viewer, attacker, 2);
        assert!(matches!(r, Err(Denied::Limited { .. })), "{r:?}");
        // ...except the operator's abort, and a wrong token there is still refused.
        assert_eq!(
            ask(Access::Abort, &operator, attacker, 2),
            Ok(Some(Role::Operator))
        );
        let r = ask(Access::Abort, &wrong, attacker, 2);
        assert!(matches!(r, Err(Denied::Limited { .. })), "{r:?}");
        // Other addresses are not affected, and the window ends.
        assert_eq!(
            ask(Access::Write, &operator, other, 2),
            Ok(Some(Role::Operator))
        );
        assert_eq!(
            ask(Access::Write, &operator, attacker, 61),
            Ok(Some(Role::Operator))
        );
    }

    #[test]
    fn the_limiter_forgets_addresses_rather_than_grow() {
        let mut limiter = FailureLimiter::default();
        let t0 = Instant::now();
        for i in 0..(MAX_TRACKED as u32 + 100) {
            limiter.failed(
                IpAddr::from(i.to_be_bytes()),
                t0 + Duration::from_millis(i.into()),
            );
        }
        assert_eq!(limiter.tracked(), MAX_TRACKED);
        // The newest address is still counted.
        let newest = IpAddr::from((MAX_TRACKED as u32 + 99).to_be_bytes());
        assert!(limiter.by_address.contains_key(&newest));
    }

    #[test]
    fn refusals_carry_their_headers() {
        let r = Denied::Limited {
            retry_after: Duration::from_millis(1500),
        }
        .into_response();
        assert_eq!(r.status(), StatusCode::TOO_MANY_REQUESTS);
        assert_eq!(r.headers()[header::RETRY_AFTER], "2");
        let r = Denied::NoCredential("x").into_response();
        assert_eq!(r.status(), StatusCode::UNAUTHORIZED);
        assert_eq!(r.headers()[header::WWW_AUTHENTICATE], "Bearer");
    }
}
