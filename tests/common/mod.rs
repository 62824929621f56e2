//! Shared helpers of the cross-process tests: unique service prefixes, child processes that
//! are killed when the test ends (also when it fails), paths into the repository.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// The `proprio` binary cargo built for these tests.
pub fn proprio() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_proprio"));
    c.env("RUST_LOG", "info");
    c
}

/// A file of the repository's `config/`.
pub fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

/// A service prefix no other test (or run) uses.
pub fn unique_prefix(test: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().subsec_nanos();
    format!(
        "proprio-test-{test}-{}-{nanos}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A scratch directory removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(unique_prefix(test));
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A child process that is killed and reaped when dropped.
pub struct Proc {
    pub name: &'static str,
    pub child: Child,
}

impl Proc {
    pub fn spawn(name: &'static str, mut cmd: Command) -> Self {
        let child =
            cmd.stdin(Stdio::null()).spawn().unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        Self { name, child }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on the pid of a child we have not reaped yet: it cannot name
        // another process.
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// Sends SIGTERM and waits up to `timeout` for the exit status.
    pub fn stop(&mut self, timeout: Duration) -> std::process::ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait(timeout).unwrap_or_else(|| panic!("{} did not stop after SIGTERM", self.name))
    }

    pub fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Some(status) = self.child.try_wait().unwrap() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }

    pub fn take_stdout(&mut self) -> ChildStdout {
        self.child.stdout.take().expect("stdout was not piped")
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Reads lines from `stdout` until one starts with `prefix`; returns the rest of it.
pub fn read_line_starting(stdout: ChildStdout, prefix: &str) -> (String, BufReader<ChildStdout>) {
    let mut reader = BufReader::new(stdout);
    let mut line = String::new();
    loop {
        line.clear();
        let n = reader.read_line(&mut line).unwrap();
        assert!(n > 0, "stream ended before a line starting with `{prefix}`");
        if let Some(rest) = line.trim_end().strip_prefix(prefix) {
            return (rest.trim().to_owned(), reader);
        }
    }
}

/// Held while a test runs a real-time system (a 1 kHz board, gateway and command source).
/// These tests check deadlines — the board's 50 ms watchdog, the command timeout — and a
/// 2-core machine cannot run several such systems at once without missing them, so they take
/// turns, across test binaries too (an advisory `flock` on a file in the temp directory).
pub struct RealtimeSlot(#[allow(dead_code)] std::fs::File);

pub fn realtime_slot() -> RealtimeSlot {
    use std::os::fd::AsRawFd;
    let path = std::env::temp_dir().join("proprio-tests-realtime.lock");
    let file =
        std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path).unwrap();
    // SAFETY: flock(2) on a file descriptor we own for the lifetime of the guard; the lock is
    // released when the file is closed, also if the test panics.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
    assert_eq!(rc, 0, "cannot lock {}", path.display());
    RealtimeSlot(file)
}
