//! Child-process supervision for the commands that start services (`loopback`, later `sim`):
//! each child is started from this same executable (`proprio <service> …`), named, watched,
//! and stopped — SIGTERM first, SIGKILL after a grace period — when the supervisor ends for any
//! reason, including an error or Ctrl-C.

use anyhow::{anyhow, bail, Context};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tracing::{debug, warn};

/// A named child process, stopped when dropped.
pub struct Service {
    pub name: &'static str,
    child: Child,
}

impl Service {
    /// Starts `proprio <args…>` with stdout piped (for the lines it prints) and stderr shared
    /// with ours (its tracing).
    pub fn start(name: &'static str, args: &[String]) -> anyhow::Result<Self> {
        let exe: PathBuf = std::env::current_exe().context("cannot find the proprio executable")?;
        let child = Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start the {name}"))?;
        debug!(name, pid = child.id(), "started");
        Ok(Self { name, child })
    }

    /// The exit status, if it has exited.
    pub fn exited(&mut self) -> anyhow::Result<Option<ExitStatus>> {
        Ok(self.child.try_wait()?)
    }

    /// Fails naming this service if it has exited.
    pub fn ensure_running(&mut self) -> anyhow::Result<()> {
        match self.exited()? {
            None => Ok(()),
            Some(status) => bail!("the {} exited unexpectedly ({status})", self.name),
        }
    }

    pub fn take_stdout(&mut self) -> Option<ChildStdout> {
        self.child.stdout.take()
    }

    /// SIGTERM, then up to `grace` for it to exit, then SIGKILL.
    pub fn stop(&mut self, grace: Duration) -> anyhow::Result<ExitStatus> {
        if let Some(status) = self.exited()? {
            return Ok(status);
        }
        // SAFETY: kill(2) on our own unreaped child's pid, which cannot have been reused.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let end = Instant::now() + grace;
        while Instant::now() < end {
            if let Some(status) = self.exited()? {
                return Ok(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        warn!(name = self.name, "did not stop on SIGTERM; killing it");
        self.child.kill()?;
        Ok(self.child.wait()?)
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.stop(Duration::from_secs(2));
    }
}

/// The report `who` wrote to `path`, read with the type it was written with: a missing file, a
/// key renamed, missing or unknown is an error naming the child and the file, never a zero.
pub fn read_report<T: serde::de::DeserializeOwned>(path: &Path, who: &str) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("the {who} wrote no report ({})", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("the {who}'s report {} does not read", path.display()))
}

/// Waits up to `timeout` for a line on `stdout` starting with `prefix` and returns the rest;
/// the remaining lines are collected in the background and come back from the receiver.
pub fn expect_line(
    stdout: ChildStdout,
    prefix: &'static str,
    timeout: Duration,
) -> anyhow::Result<(String, mpsc::Receiver<String>)> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let end = Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(line) => {
                if let Some(rest) = line.strip_prefix(prefix) {
                    return Ok((rest.trim().to_owned(), rx));
                }
            }
            Err(_) => return Err(anyhow!("no `{prefix}` line within {timeout:?}")),
        }
    }
}
