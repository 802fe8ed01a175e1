//! Range checks that produce [`ConfigError`]s with uniform wording
//! ("must be > 0, got -1", "must be in [0, 90], got 120").

use crate::error::{ConfigError, ErrorKind};
use std::path::{Path, PathBuf};

/// Checks values of one file.
pub(crate) struct Checker {
    file: PathBuf,
}

impl Checker {
    pub(crate) fn new(file: &Path) -> Self {
        Checker {
            file: file.to_path_buf(),
        }
    }

    pub(crate) fn file(&self) -> &Path {
        &self.file
    }

    pub(crate) fn out_of_range(&self, key: &str, reason: impl Into<String>) -> ConfigError {
        ConfigError::new(ErrorKind::OutOfRange, &self.file, key, reason)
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
        if v > lo && v <= hi {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be in ({lo}, {hi}], got {v}")))
        }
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
        if v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.out_of_range(key, format!("must be in [{lo}, {hi}], got {v}")))
        }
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
