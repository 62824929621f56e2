//! The status channel from a child process to the supervisor that started it (`proprio sim`,
//! `proprio run`, `proprio loopback`): that it is ready, where its pseudo-terminal is, that the
//! gateway linked with a board, that the simulated robot fell. Typed messages ([`ChildStatus`]), defined once here for both sides, so
//! that supervision decides from data and no wording of a log line can break it; the children's
//! tracing stays for people to read.
//!
//! Transport: the supervisor gives each child the write end of a pipe and names its file
//! descriptor in the environment variable [`STATUS_FD_ENV`]. The child writes one
//! [`ChildStatus`] a line, as JSON (`{"status":"ready"}`, `{"status":"pty","path":"/dev/pts/3"}`,
//! `{"status":"fell","time_s":3.2}`), with [`send`]; the supervisor reads them back with
//! [`ChildStatus::from_line`]. A line is one `write(2)` of less than `PIPE_BUF` bytes, so lines
//! from different threads never interleave. A process started without the variable (by hand,
//! by a test) has no channel: [`send`] does nothing.

use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::Write;
use std::sync::{Mutex, OnceLock};

/// The environment variable naming the file descriptor of the status channel.
pub const STATUS_FD_ENV: &str = "PROPRIO_STATUS_FD";

/// What a child tells its supervisor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case", deny_unknown_fields)]
pub enum ChildStatus {
    /// Set up and serving: the observer and the behavior once built and on the bus (they only
    /// wait for states then).
    Ready,
    /// The simulated board's pseudo-terminal is open at `path`: the gateway's port.
    Pty { path: String },
    /// The gateway exchanged a hello with a board: the link is up (again, after a silence).
    Linked,
    /// The simulated robot fell at board time `time_s` (the world's truth).
    Fell {
        #[serde(with = "crate::finite")]
        time_s: f64,
    },
}

impl ChildStatus {
    /// One line of the channel (without its newline) back as the status.
    pub fn from_line(line: &str) -> Result<ChildStatus, serde_json::Error> {
        serde_json::from_str(line)
    }

    /// The line [`send`] writes, newline included.
    pub fn to_line(&self) -> String {
        // A unit variant, a string and a number: serialising cannot fail.
        let mut line = serde_json::to_string(self).unwrap_or_else(|_| "{}".into());
        line.push('\n');
        line
    }
}

/// Why the status channel could not be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StatusError {
    #[error("{STATUS_FD_ENV}={value} is not a file descriptor")]
    BadValue { value: String },
    #[error("{STATUS_FD_ENV}={fd} is not an open pipe")]
    NotAPipe { fd: i32 },
    #[error("cannot write to the supervisor's status channel: {0}")]
    Write(String),
}

/// The channel named by the environment, opened on first use.
fn channel() -> Result<Option<&'static Mutex<File>>, StatusError> {
    static CHANNEL: OnceLock<Result<Option<Mutex<File>>, StatusError>> = OnceLock::new();
    match CHANNEL.get_or_init(open_from_env) {
        Ok(c) => Ok(c.as_ref()),
        Err(e) => Err(e.clone()),
    }
}

fn open_from_env() -> Result<Option<Mutex<File>>, StatusError> {
    let Some(value) = std::env::var_os(STATUS_FD_ENV) else { return Ok(None) };
    let value = value.to_string_lossy().into_owned();
    let fd: i32 = match value.parse() {
        Ok(fd) if fd > 2 => fd,
        _ => return Err(StatusError::BadValue { value }),
    };
    // SAFETY: fstat(2) only writes the local `st`; on a closed descriptor it fails.
    let is_pipe = unsafe {
        let mut st: libc::stat = std::mem::zeroed();
        libc::fstat(fd, &mut st) == 0 && st.st_mode & libc::S_IFMT == libc::S_IFIFO
    };
    if !is_pipe {
        return Err(StatusError::NotAPipe { fd });
    }
    // SAFETY: the supervisor opened this pipe for this process alone and named it in the
    // environment; it is checked to be an open pipe above, and taken over once (the `OnceLock`
    // of `channel`), so nothing else in the process owns or closes it.
    let file = unsafe { <File as std::os::fd::FromRawFd>::from_raw_fd(fd) };
    Ok(Some(Mutex::new(file)))
}

/// Tells the supervisor `status`. Without a channel it does nothing.
pub fn send(status: &ChildStatus) -> Result<(), StatusError> {
    let Some(channel) = channel()? else { return Ok(()) };
    let line = status.to_line();
    let mut file = channel.lock().unwrap_or_else(|e| e.into_inner());
    file.write_all(line.as_bytes()).map_err(|e| StatusError::Write(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_are_one_json_line_each_and_read_back() {
        for (s, line) in [
            (ChildStatus::Ready, r#"{"status":"ready"}"#),
            (
                ChildStatus::Pty { path: "/dev/pts/7".into() },
                r#"{"status":"pty","path":"/dev/pts/7"}"#,
            ),
            (ChildStatus::Fell { time_s: 3.25 }, r#"{"status":"fell","time_s":3.25}"#),
        ] {
            assert_eq!(s.to_line(), format!("{line}\n"));
            assert_eq!(ChildStatus::from_line(line).unwrap(), s);
        }
        let lost = ChildStatus::Fell { time_s: f64::NAN }.to_line();
        assert_eq!(lost, "{\"status\":\"fell\",\"time_s\":null}\n");
        assert!(matches!(
            ChildStatus::from_line(lost.trim_end()),
            Ok(ChildStatus::Fell { time_s }) if time_s.is_nan()
        ));
        for bad in [r#"{"status":"readyy"}"#, r#"{"status":"pty"}"#, "observer ready", ""] {
            assert!(ChildStatus::from_line(bad).is_err(), "{bad}");
        }
    }
}
