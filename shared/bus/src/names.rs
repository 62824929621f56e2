//! Service names: every topic lives at `<prefix>/<topic>`.
//!
//! The prefix lets several runs (or parallel tests) share one machine without seeing each other.
//! iceoryx2 itself accepts almost any non-empty string up to 255 bytes as a service name; the
//! prefix rules here are stricter so that prefixes are also safe in file names, log lines and
//! command lines.

use crate::error::BusError;

/// The topics of the runtime. Payloads of `Residuals` and `Behavior` are defined by later crates;
/// their names are reserved here so every process agrees on them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// [`crate::State`], gateway → all.
    State,
    /// [`crate::Command`], command source → gateway.
    Command,
    /// [`crate::LinkHealth`], gateway → all.
    Link,
    /// Observer residuals and detection events, observer → behavior, recorder.
    Residuals,
    /// Behavior status (mode, phases, expected flight windows), behavior → observer, recorder.
    Behavior,
    /// [`crate::TerrainEstimate`], the staircase as felt, behavior → recorder, monitors.
    Terrain,
}

impl Topic {
    /// Every topic, in declaration order.
    pub const ALL: [Topic; 6] = [
        Topic::State,
        Topic::Command,
        Topic::Link,
        Topic::Residuals,
        Topic::Behavior,
        Topic::Terrain,
    ];

    /// The last path segment of the topic's service name.
    pub const fn name(self) -> &'static str {
        match self {
            Topic::State => "state",
            Topic::Command => "command",
            Topic::Link => "link",
            Topic::Residuals => "residuals",
            Topic::Behavior => "behavior",
            Topic::Terrain => "terrain",
        }
    }
}

impl std::fmt::Display for Topic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// iceoryx2's limit on a service name, bytes (`iceoryx2::constants::MAX_SERVICE_NAME_LENGTH`).
const MAX_SERVICE_NAME_LEN: usize = iceoryx2::constants::MAX_SERVICE_NAME_LENGTH;

const fn longest_topic_name() -> usize {
    let mut longest = 0;
    let mut i = 0;
    while i < Topic::ALL.len() {
        let len = Topic::ALL[i].name().len();
        if len > longest {
            longest = len;
        }
        i += 1;
    }
    longest
}

/// Longest accepted prefix, bytes: `<prefix>/<topic>` must fit iceoryx2's 255-byte service name
/// for every topic.
pub const MAX_PREFIX_LEN: usize = MAX_SERVICE_NAME_LEN - 1 - longest_topic_name();

/// Checks a prefix: 1..=[`MAX_PREFIX_LEN`] bytes of ASCII letters, digits, `-`, `_`, `.` and `/`,
/// where `/` separates non-empty segments (no leading, trailing or doubled `/`).
pub fn validate_prefix(prefix: &str) -> Result<(), BusError> {
    let invalid = |reason: String| BusError::InvalidPrefix { prefix: prefix.to_owned(), reason };
    if prefix.is_empty() {
        return Err(invalid("the prefix must not be empty".into()));
    }
    if prefix.len() > MAX_PREFIX_LEN {
        return Err(invalid(format!(
            "the prefix is {} bytes long, at most {MAX_PREFIX_LEN} are allowed",
            prefix.len()
        )));
    }
    if let Some(c) =
        prefix.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '/')))
    {
        return Err(invalid(format!(
            "character {c:?} is not allowed (allowed: ASCII letters, digits, '-', '_', '.', '/')"
        )));
    }
    if prefix.split('/').any(str::is_empty) {
        return Err(invalid(
            "'/' must separate non-empty segments (no leading, trailing or doubled '/')".into(),
        ));
    }
    Ok(())
}

/// `<prefix>/<topic>`, after validating the prefix.
pub fn service_name(prefix: &str, topic: Topic) -> Result<String, BusError> {
    validate_prefix(prefix)?;
    Ok(format!("{prefix}/{}", topic.name()))
}

/// The service names of all topics under one validated prefix, computed once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
    names: [String; Topic::ALL.len()],
}

impl ServiceNames {
    /// Validates `prefix` and builds the name of every topic under it.
    pub fn new(prefix: &str) -> Result<Self, BusError> {
        validate_prefix(prefix)?;
        Ok(Self {
            prefix: prefix.to_owned(),
            names: Topic::ALL.map(|t| format!("{prefix}/{}", t.name())),
        })
    }

    /// The prefix these names live under.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The service name of `topic`: `<prefix>/<topic>`.
    pub fn get(&self, topic: Topic) -> &str {
        &self.names[topic as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names() {
        let names: Vec<_> = Topic::ALL.iter().map(|t| t.name()).collect();
        assert_eq!(names, ["state", "command", "link", "residuals", "behavior", "terrain"]);
        // `ServiceNames::get` indexes by discriminant.
        for (i, t) in Topic::ALL.iter().enumerate() {
            assert_eq!(*t as usize, i);
        }
    }

    #[test]
    fn names_under_prefix() {
        assert_eq!(service_name("proprio/run-1", Topic::State).unwrap(), "proprio/run-1/state");
        let names = ServiceNames::new("p").unwrap();
        assert_eq!(names.prefix(), "p");
        assert_eq!(names.get(Topic::Command), "p/command");
        assert_eq!(names.get(Topic::Residuals), "p/residuals");
    }

    #[test]
    fn invalid_prefixes_are_rejected() {
        for bad in ["", "/p", "p/", "a//b", "sp ace", "colon:", "ü", "iox2://x"] {
            let err = validate_prefix(bad).unwrap_err();
            assert!(
                matches!(err, BusError::InvalidPrefix { ref prefix, .. } if prefix == bad),
                "{bad:?}: {err}"
            );
        }
        let longest = "x".repeat(MAX_PREFIX_LEN);
        validate_prefix(&longest).unwrap();
        assert!(validate_prefix(&format!("{longest}x")).is_err());
        // The longest prefix still yields a name iceoryx2 accepts.
        let name = service_name(&longest, Topic::Residuals).unwrap();
        iceoryx2::prelude::ServiceName::new(&name).unwrap();
    }
}
