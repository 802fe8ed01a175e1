//! Operator authentication (issue 5 item 3): `Authorization: Bearer TOKEN`, compared in
//! constant time. `GET` requests may carry the token as `?token=` instead (a browser cannot set
//! headers on a WebSocket or an `<img>`); state-changing requests need the header, which a
//! cross-site form cannot send.

use super::error::ApiError;
use axum::http::{header, HeaderMap, Method};
use subtle::ConstantTimeEq;

/// Who may do what.
#[derive(Clone)]
pub struct Auth {
    token: String,
    reads_need_token: bool,
}

/// What a request wants to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Status, pads, flights, video, metrics, OpenAPI.
    Read,
    /// The live WebSocket: always needs the token (it can keep a landing going, see
    /// `hover_on_client_loss`).
    Live,
    /// Arm, abort, select pad.
    Write,
}

impl Auth {
    pub fn new(token: String, reads_need_token: bool) -> Self {
        Auth {
            token,
            reads_need_token,
        }
    }

    /// Allow or refuse a request: 401 when no usable credential was sent, 403 when the token is
    /// wrong or a state-changing request comes from another origin.
    pub fn check(
        &self,
        access: Access,
        method: &Method,
        headers: &HeaderMap,
        query: Option<&str>,
    ) -> Result<(), ApiError> {
        if access == Access::Read && !self.reads_need_token {
            return Ok(());
        }
        if access == Access::Write {
            check_same_origin(headers)?;
        }
        let presented = match headers.get(header::AUTHORIZATION) {
            Some(value) => {
                let value = value
                    .to_str()
                    .map_err(|_| ApiError::unauthorized("the Authorization header is not text"))?;
                let (scheme, token) = value.split_once(' ').ok_or_else(|| {
                    ApiError::unauthorized("the Authorization header must be `Bearer TOKEN`")
                })?;
                if !scheme.eq_ignore_ascii_case("bearer") || token.trim().is_empty() {
                    return Err(ApiError::unauthorized(
                        "the Authorization header must be `Bearer TOKEN`",
                    ));
                }
                token.trim().to_string()
            }
            None => match query_token(query) {
                Some(t) if method == Method::GET => t,
                _ => {
                    return Err(ApiError::unauthorized(
                        "this request needs `Authorization: Bearer TOKEN`",
                    ))
                }
            },
        };
        if self.matches(&presented) {
            Ok(())
        } else {
            Err(ApiError::forbidden("the token is not valid"))
        }
    }

    /// Constant-time in the token's content (only its length can be learned).
    fn matches(&self, presented: &str) -> bool {
        let a = presented.as_bytes();
        let b = self.token.as_bytes();
        a.len() == b.len() && bool::from(a.ct_eq(b))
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
fn check_same_origin(headers: &HeaderMap) -> Result<(), ApiError> {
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
        _ => Err(ApiError::forbidden(
            "cross-origin requests may not change anything",
        )),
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

    fn status(r: Result<(), ApiError>) -> Option<StatusCode> {
        r.err().map(|e| e.status)
    }

    #[test]
    fn bearer_token_rules() {
        let auth = Auth::new("0123456789abcdef".into(), true);
        let post = Method::POST;
        let w = Access::Write;
        let ok = headers(&[(header::AUTHORIZATION, "Bearer 0123456789abcdef")]);
        assert_eq!(status(auth.check(w, &post, &ok, None)), None);
        let lower = headers(&[(header::AUTHORIZATION, "bearer 0123456789abcdef")]);
        assert_eq!(status(auth.check(w, &post, &lower, None)), None);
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
            assert_eq!(status(auth.check(w, &post, &h, None)), Some(want), "{h:?}");
        }
    }

    #[test]
    fn query_token_only_for_get() {
        let auth = Auth::new("0123456789abcdef".into(), true);
        let q = Some("a=1&token=0123456789abcdef");
        let none = HeaderMap::new();
        assert_eq!(
            status(auth.check(Access::Live, &Method::GET, &none, q)),
            None
        );
        assert_eq!(
            status(auth.check(Access::Write, &Method::POST, &none, q)),
            Some(StatusCode::UNAUTHORIZED)
        );
        assert_eq!(
            status(auth.check(Access::Read, &Method::GET, &none, Some("token=nope"))),
            Some(StatusCode::FORBIDDEN)
        );
    }

    #[test]
    fn query_tokens_are_percent_decoded() {
        let auth = Auth::new("a&b%c=d".into(), true);
        let none = HeaderMap::new();
        let q = Some("token=a%26b%25c%3Dd");
        assert_eq!(
            status(auth.check(Access::Live, &Method::GET, &none, q)),
            None
        );
        assert_eq!(percent_decode("%zz"), None);
        assert_eq!(percent_decode("%4"), None);
    }

    #[test]
    fn open_reads_still_guard_writes_and_live() {
        let auth = Auth::new("0123456789abcdef".into(), false);
        let none = HeaderMap::new();
        assert_eq!(
            status(auth.check(Access::Read, &Method::GET, &none, None)),
            None
        );
        assert!(auth.check(Access::Live, &Method::GET, &none, None).is_err());
        assert!(auth
            .check(Access::Write, &Method::POST, &none, None)
            .is_err());
    }

    #[test]
    fn cross_origin_writes_are_refused() {
        let auth = Auth::new("0123456789abcdef".into(), true);
        let bearer = "Bearer 0123456789abcdef";
        let same = headers(&[
            (header::AUTHORIZATION, bearer),
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://127.0.0.1:8080"),
        ]);
        assert_eq!(
            status(auth.check(Access::Write, &Method::POST, &same, None)),
            None
        );
        let other = headers(&[
            (header::AUTHORIZATION, bearer),
            (header::HOST, "127.0.0.1:8080"),
            (header::ORIGIN, "http://evil.example"),
        ]);
        assert_eq!(
            status(auth.check(Access::Write, &Method::POST, &other, None)),
            Some(StatusCode::FORBIDDEN)
        );
    }
}
