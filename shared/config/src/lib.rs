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
//!
//! A command-line flag that overrides a key goes through the same check, after the override
//! ([`check_overrides`]), and the failure names the flag:
//!
//! ```text
//! --command-timeout-ms = NaN is out of range (allowed: 1 to 1000); it overrides safety.command_timeout_ms of config/gateway.toml
//! ```
//!
//! Flags that set no file's key are checked as clap parses them, by the parsers of [`cli`].
//!
//! A default path such as `config/robot.toml` is read from the configuration directory
//! (`--config-dir`, `$PROPRIO_CONFIG_DIR`, `./config`, `/etc/proprio`, else the copies built
//! into the binary): [`dir`].

mod check;
pub mod cli;
pub mod dir;
pub mod hardware;
pub mod robot;
pub mod task;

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
    /// A file of the configuration directory ([`dir`]) it does not hold.
    #[error(
        "{file}: cannot read: {error} (configuration directory: {dir}; `proprio config dump DIR` \
         writes a complete set)"
    )]
    InDir { file: PathBuf, dir: String, error: std::io::Error },
    /// A `config/…` path with no configuration directory that the built-in copies lack.
    #[error(
        "{file}: no such built-in file (no configuration directory; built in: {})",
        known.join(", ")
    )]
    NotBuiltIn { file: PathBuf, known: Vec<String> },
    /// `--config-dir` or `$PROPRIO_CONFIG_DIR` is not a usable directory.
    #[error(transparent)]
    Dir(#[from] dir::DirError),
    /// TOML syntax, a missing or unknown key, or a value of the wrong type. The message from the
    /// parser names the key and shows the line.
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    /// A value of the right type outside its allowed range.
    #[error("{file}: {key} = {value} is out of range (allowed: {allowed})")]
    OutOfRange { file: PathBuf, key: String, value: String, allowed: String },
    /// A command-line flag's value for a key of `file` outside the key's allowed range.
    #[error("{flag} = {value} is out of range (allowed: {allowed}); it overrides {key} of {file}")]
    Flag { flag: String, file: PathBuf, key: String, value: String, allowed: String },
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

/// Checks `value`, read from `file`, again after command-line flags replaced some of its keys:
/// the file's own [`Validate`], so that a flag has exactly the range of the key it overrides.
/// `flags` lists `(key, flag, given)`; a failure of the key of a given flag names the flag
/// ([`ConfigError::Flag`]), any other failure (a key checked against an overridden one) the
/// key of the file, as [`load`] would.
pub fn check_overrides<T: Validate>(
    value: &T,
    file: &Path,
    flags: &[(&str, &str, bool)],
) -> Result<(), ConfigError> {
    let given: Vec<(&str, &str)> =
        flags.iter().filter(|(_, _, given)| *given).map(|&(key, flag, _)| (key, flag)).collect();
    let mut check = Check::with_flags(file, &given);
    value.validate(&mut check);
    check.finish()
}

/// Reads, parses and validates one configuration file. A logical path (`config/…`) is read
/// from the configuration directory ([`dir`]); every message names the file actually read.
pub fn load<T: DeserializeOwned + Validate>(file: impl AsRef<Path>) -> Result<T, ConfigError> {
    let (file, text) = dir::chosen()?.read(file.as_ref())?;
    parse(&file, &text)
}

/// The file [`load`] reads for `file`: on disk, or `<built-in>/NAME`.
pub fn resolve(file: impl AsRef<Path>) -> Result<PathBuf, ConfigError> {
    Ok(dir::chosen()?.source(file.as_ref())?.shown())
}
