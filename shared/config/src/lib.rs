//! Typed, validated configuration read from TOML under `config/`.
//!
//! Every file is parsed with unknown keys rejected (`deny_unknown_fields`) and then checked
//! against physical ranges. Every failure names the file, the key, the value and what is
//! allowed, so a bad file is fixed in one look:
//!
//! ```text
//! config/robot.toml: motor.R = -0.18 is out of range (allowed: > 0)
//! ```
//!
//! Later crates add their own files (gait, observer, gateway, scenarios) with [`load`] and a
//! [`Validate`] impl built from [`Check`].

mod check;
pub mod hardware;
pub mod robot;

pub use check::Check;
pub use hardware::{HardwareMap, Joint, MotorMap};
pub use robot::RobotConfig;

use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Why a configuration file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {error}")]
    Io { file: PathBuf, error: std::io::Error },
    /// TOML syntax, a missing or unknown key, or a value of the wrong type. The message from the
    /// parser names the key and shows the line.
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    /// A value of the right type outside its allowed range.
    #[error("{file}: {key} = {value} is out of range (allowed: {allowed})")]
    OutOfRange { file: PathBuf, key: String, value: String, allowed: String },
}

/// A configuration that can check its own values.
pub trait Validate {
    /// Reports every value outside its allowed range to `check`.
    fn validate(&self, check: &mut Check);
}

/// Parses `text` (the contents of `file`) and validates it.
pub fn parse<T: DeserializeOwned + Validate>(file: &Path, text: &str) -> Result<T, ConfigError> {
    let value: T = toml::from_str(text)
        .map_err(|e| ConfigError::Parse { file: file.to_owned(), message: e.to_string() })?;
    let mut check = Check::new(file);
    value.validate(&mut check);
    check.finish()?;
    Ok(value)
}

/// Reads, parses and validates one configuration file.
pub fn load<T: DeserializeOwned + Validate>(file: impl AsRef<Path>) -> Result<T, ConfigError> {
    let file = file.as_ref();
    let text = std::fs::read_to_string(file)
        .map_err(|error| ConfigError::Io { file: file.to_owned(), error })?;
    parse(file, &text)
}
