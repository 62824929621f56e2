//! Range checks that name the key: the shared vocabulary of every config's `validate`.

use crate::ConfigError;
use std::path::{Path, PathBuf};

/// Collects the first out-of-range value of a file.
#[derive(Debug)]
pub struct Check {
    file: PathBuf,
    /// `(key, flag)`: keys set by a command-line flag, whose failures name the flag.
    flags: Vec<(String, String)>,
    first: Option<ConfigError>,
}

impl Check {
    pub fn new(file: &Path) -> Self {
        Self { file: file.to_owned(), flags: Vec::new(), first: None }
    }

    /// A check of `file`'s values after command-line flags replaced some of them: a failure of
    /// a key of `flags` (`(key, flag)` pairs) is reported as the flag's
    /// ([`ConfigError::Flag`]).
    pub fn with_flags(file: &Path, flags: &[(&str, &str)]) -> Self {
        let flags = flags.iter().map(|&(k, f)| (k.to_owned(), f.to_owned())).collect();
        Self { file: file.to_owned(), flags, first: None }
    }

    /// Records a failure of `key` with `value`, unless an earlier one was recorded.
    pub fn fail(&mut self, key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) {
        if self.first.is_some() {
            return;
        }
        let (file, key, value, allowed) =
            (self.file.clone(), key.to_owned(), value.to_string(), allowed.into());
        self.first = Some(match self.flags.iter().find(|(k, _)| *k == key) {
            Some((_, flag)) => ConfigError::Flag { flag: flag.clone(), file, key, value, allowed },
            None => ConfigError::OutOfRange { file, key, value, allowed },
        });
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
