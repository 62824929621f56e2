//! Range checks that name the key: the shared vocabulary of every config's `validate`.

use crate::ConfigError;
use std::path::{Path, PathBuf};

/// Collects the first out-of-range value of a file.
#[derive(Debug)]
pub struct Check {
    file: PathBuf,
    first: Option<ConfigError>,
}

impl Check {
    pub fn new(file: &Path) -> Self {
        Self { file: file.to_owned(), first: None }
    }

    /// Records a failure of `key` with `value`, unless an earlier one was recorded.
    pub fn fail(&mut self, key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) {
        if self.first.is_none() {
            self.first = Some(ConfigError::OutOfRange {
                file: self.file.clone(),
                key: key.to_owned(),
                value: value.to_string(),
                allowed: allowed.into(),
            });
        }
    }

    /// `value > 0` and finite.
    pub fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(key, value, "> 0");
        }
    }

    /// `value ≥ 0` and finite.
    pub fn non_negative(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(key, value, ">= 0");
        }
    }

    /// `lo ≤ value ≤ hi`.
    pub fn within(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && (lo..=hi).contains(&value)) {
            self.fail(key, value, format!("{lo} to {hi}"));
        }
    }

    /// `value > bound` where the bound is another key's value.
    pub fn greater_than(&mut self, key: &str, value: f64, other_key: &str, bound: f64) {
        if !(value.is_finite() && value > bound) {
            self.fail(key, value, format!("> {other_key} ({bound})"));
        }
    }

    /// The first failure, if any.
    pub fn finish(self) -> Result<(), ConfigError> {
        self.first.map_or(Ok(()), Err)
    }
}
