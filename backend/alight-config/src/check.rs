//! Range checks that produce [`ConfigError`]s with uniform wording
//! ("must be > 0, got -1", "must be in [0, 90], got 120", "must be in (0, 500] m, got 600"):
//! the one checker of the service's configuration, the simulator's scenarios and the vehicle
//! backends' files.

use crate::error::{ConfigError, ErrorKind};
use std::path::{Path, PathBuf};

/// Checks values of one file.
#[derive(Debug, Clone)]
pub struct Checker {
    file: PathBuf,
}

impl Checker {
    pub fn new(file: &Path) -> Self {
        Checker {
            file: file.to_path_buf(),
        }
    }

    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The value at `key` is refused for `reason`.
    pub fn out_of_range(&self, key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
        ConfigError::new(ErrorKind::OutOfRange, &self.file, key, reason)
    }

    /// `v` finite and in `[lo, hi]`, returned; `unit` follows the bounds in the reason ("" for
    /// none).
    pub fn range(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<f64, ConfigError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(self.out_of_range(
                key,
                format!("must be in [{lo}, {hi}]{}, got {v}", spaced(unit)),
            ))
        }
    }

    /// `v` finite and in `(lo, hi]`, returned; `unit` as in [`Checker::range`].
    pub fn above(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
        unit: &str,
    ) -> Result<f64, ConfigError> {
        if v.is_finite() && v > lo && v <= hi {
            Ok(v)
        } else {
            Err(self.out_of_range(
                key,
                format!("must be in ({lo}, {hi}]{}, got {v}", spaced(unit)),
            ))
        }
    }

    pub(crate) fn finite(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be a finite number, got {v}")))
        }
    }

    pub(crate) fn positive(&self, key: &str, v: f64) -> Result<(), ConfigError> {
        self.greater_than(key, v, 0.0)
    }

    pub(crate) fn greater_than(&self, key: &str, v: f64, lo: f64) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v > lo {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be > {lo}, got {v}")))
        }
    }

    pub(crate) fn at_most(&self, key: &str, v: f64, hi: f64) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v <= hi {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be <= {hi}, got {v}")))
        }
    }

    /// `lo < v < hi`.
    pub(crate) fn in_range_open_open(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        if v > lo && v < hi {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be in ({lo}, {hi}), got {v}")))
        }
    }

    /// `lo < v <= hi`.
    pub(crate) fn in_range_open_closed(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        self.above(key, v, lo, hi, "").map(drop)
    }

    /// `lo <= v <= hi`.
    pub(crate) fn in_range_closed(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<(), ConfigError> {
        self.finite(key, v)?;
        self.range(key, v, lo, hi, "").map(drop)
    }

    /// `min < max` for two keys `min_name` and `max_name` of the table `key`.
    pub(crate) fn ordered(
        &self,
        key: &str,
        min_name: &str,
        min: f64,
        max_name: &str,
        max: f64,
    ) -> Result<(), ConfigError> {
        if min < max {
            Ok(())
        } else {
            Err(self.out_of_range(
                key,
                format!("{min_name} must be < {max_name}, got {min} >= {max}"),
            ))
        }
    }

    /// An integer in `[lo, hi]`.
    pub(crate) fn int_in_range(
        &self,
        key: &str,
        v: i64,
        lo: i64,
        hi: i64,
    ) -> Result<(), ConfigError> {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}

/// `unit` with a leading space, or nothing.
fn spaced(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_value_names_the_file_the_key_the_bounds_the_unit_and_the_value() {
        let c = Checker::new(Path::new("scenario.toml"));
        assert_eq!(c.range("k", 500.0, 0.0, 500.0, "m").unwrap(), 500.0);
        assert_eq!(c.above("k", 0.5, 0.0, 1.0, "").unwrap(), 0.5);
        let e = c
            .range("start.altitude_m", 600.0, 0.0, 500.0, "m")
            .unwrap_err();
        assert_eq!(e.kind, ErrorKind::OutOfRange);
        assert_eq!(e.file, Path::new("scenario.toml"));
        assert_eq!(e.key, "start.altitude_m");
        assert_eq!(e.reason, "must be in [0, 500] m, got 600");
        let e = c.above("link.timeout_s", 0.0, 0.0, 5.0, "s").unwrap_err();
        assert_eq!(e.reason, "must be in (0, 5] s, got 0");
        let e = c.above("k", f64::NAN, 0.0, 1.0, "").unwrap_err();
        assert_eq!(e.reason, "must be in (0, 1], got NaN");
        let e = c.in_range_closed("k", f64::INFINITY, 0.0, 1.0).unwrap_err();
        assert_eq!(e.reason, "must be a finite number, got inf");
    }
}
