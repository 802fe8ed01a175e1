//! The one error type of configuration, and the TOML reader every config file goes through.
//!
//! Every failure names the file, the key (a dotted path such as `gains.track_dps_per_deg`,
//! `tags[1].scale`, or empty when the whole file is at fault) and the reason, so an operator can
//! fix the file without reading code. Other crates that read their own TOML (the simulator's
//! scenario files) use [`load_toml`] and report errors the same way.

use serde::de::DeserializeOwned;
use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong, for callers (and tests) that branch on it. The text is in `reason`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read (missing, unreadable, not UTF-8) or a directory not listed.
    Unreadable,
    /// The file is not valid TOML.
    Syntax,
    /// A key that the file format does not have (a typo, or a setting from another file).
    UnknownKey,
    /// A required key is absent.
    MissingKey,
    /// A value of the wrong type (a string where a number belongs, ...).
    WrongType,
    /// A value of the right type outside its range, or otherwise invalid.
    OutOfRange,
    /// A reference to a pad, camera or file that does not exist.
    MissingReference,
}

/// A configuration error: which file, which key, and why.
///
/// Displays as `config/policy.toml: key `gains.track_dps_per_deg`: must be > 0, got -1`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    pub kind: ErrorKind,
    pub file: PathBuf,
    /// Dotted key path inside the file; empty when the error concerns the whole file.
    pub key: String,
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.reason)
        } else {
            write!(
                f,
                "{}: key `{}`: {}",
                self.file.display(),
                self.key,
                self.reason
            )
        }
    }
}

impl ConfigError {
    pub fn new(
        kind: ErrorKind,
        file: impl Into<PathBuf>,
        key: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        ConfigError {
            kind,
            file: file.into(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Reads `path` and deserializes it into `T`, mapping every failure to a [`ConfigError`]
/// that names the file, the key path and the reason (with line and column for syntax and type
/// errors). `T` should use `#[serde(deny_unknown_fields)]` so typos are reported.
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ConfigError::new(
            ErrorKind::Unreadable,
            path,
            "",
            format!("cannot read file: {e}"),
        )
    })?;
    parse_toml(&text, path)
}

/// Like [`load_toml`] on text already read; `path` is only used in errors.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    // Pass 1: syntax only, so a broken file is never reported as a type error.
    if let Err(e) = text.parse::<toml::Table>() {
        let at = e
            .span()
            .map(|s| format!(" at {}", line_column(text, s.start)))
            .unwrap_or_default();
        return Err(ConfigError::new(
            ErrorKind::Syntax,
            path,
            "",
            format!("TOML syntax error{at}: {}", e.message().trim_end()),
        ));
    }
    // Pass 2: the structure, tracking the key path of whatever fails.
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let parent = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.message().trim_end().to_string();
        let at = inner
            .span()
            .map(|s| format!(" (line {})", line_column(text, s.start).line))
            .unwrap_or_default();
        let (kind, key) = classify(&parent, &message);
        ConfigError::new(kind, path, key, format!("{message}{at}"))
    })
}

/// Sorts a serde message into a kind and completes the key path (a missing field is reported
/// against its parent table and named only in the message; an unknown one is already on the path).
fn classify(parent: &str, message: &str) -> (ErrorKind, String) {
    let parent = if parent == "." { "" } else { parent };
    let join = |field: &str| {
        if parent.is_empty() {
            field.to_string()
        } else {
            format!("{parent}.{field}")
        }
    };
    if let Some(field) = backticked_after(message, "unknown field ") {
        let on_path = parent.rsplit('.').next() == Some(field);
        (
            ErrorKind::UnknownKey,
            if on_path {
                parent.to_string()
            } else {
                join(field)
            },
        )
    } else if let Some(field) = backticked_after(message, "missing field ") {
        (ErrorKind::MissingKey, join(field))
    } else {
        (ErrorKind::WrongType, parent.to_string())
    }
}

/// The text between backticks right after `prefix`: "unknown field `x`, expected" -> "x".
fn backticked_after<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?.strip_prefix('`')?;
    rest.split('`').next()
}

/// A 1-based line and column of a byte offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LineColumn {
    line: usize,
    column: usize,
}

impl fmt::Display for LineColumn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}", self.line, self.column)
    }
}

fn line_column(text: &str, offset: usize) -> LineColumn {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    LineColumn { line, column }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)] // fields are read through Debug only
    struct Outer {
        rate_hz: f64,
        inner: Inner,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        count: u32,
    }

    fn parse(text: &str) -> Result<Outer, ConfigError> {
        parse_toml(text, Path::new("x.toml"))
    }

    #[test]
    fn syntax_error_names_line_and_column() {
        let e = parse("rate_hz = 1.0\n[inner\ncount = 1\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::Syntax);
        assert!(e.reason.contains("line 2"), "{e}");
        assert!(
            e.to_string().starts_with("x.toml: TOML syntax error"),
            "{e}"
        );
    }

    #[test]
    fn unknown_key_is_named_with_its_table() {
        let e = parse("rate_hz = 1.0\n[inner]\ncount = 1\ncuont = 2\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert_eq!(e.key, "inner.cuont");
    }

    #[test]
    fn unknown_top_level_key_is_named() {
        let e = parse("rate_hz = 1.0\nrate = 2\n[inner]\ncount = 1\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert_eq!(e.key, "rate");
    }

    #[test]
    fn missing_key_is_named_with_its_table() {
        let e = parse("rate_hz = 1.0\n[inner]\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::MissingKey);
        assert_eq!(e.key, "inner.count");
    }

    #[test]
    fn wrong_type_names_the_key_and_line() {
        let e = parse("rate_hz = 1.0\n[inner]\ncount = \"three\"\n").unwrap_err();
        assert_eq!(e.kind, ErrorKind::WrongType);
        assert_eq!(e.key, "inner.count");
        assert!(e.reason.contains("line 3"), "{e}");
        assert!(
            e.to_string().starts_with("x.toml: key `inner.count`: "),
            "{e}"
        );
    }

    #[test]
    fn unreadable_file_is_reported_with_its_path() {
        let e = load_toml::<Outer>(Path::new("/nonexistent/alight.toml")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unreadable);
        assert_eq!(e.file, Path::new("/nonexistent/alight.toml"));
    }

    #[test]
    fn line_column_is_one_based() {
        assert_eq!(line_column("ab\ncd", 0), LineColumn { line: 1, column: 1 });
        assert_eq!(line_column("ab\ncd", 4), LineColumn { line: 2, column: 2 });
    }
}
