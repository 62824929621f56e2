//! Child-process supervision for the commands that start services (`proprio sim`,
//! `proprio run`, `proprio loopback`). Each child is described as data ([`ChildSpec`]: its
//! name, its arguments, its real-time priority, what it reports when it is ready, where its
//! output goes, whether its exit ends the run), started from this same executable
//! (`proprio <service> …`) as a [`Service`], watched, and stopped — SIGINT first, SIGKILL after
//! a grace period — when the supervisor ends for any reason, including an error or Ctrl-C (a
//! dropped [`Service`] is stopped too).
//!
//! What the supervisor decides from — a child is ready, where the simulated board's
//! pseudo-terminal is, the robot fell — comes over each child's status channel
//! ([`proprio_bus::status`]): a pipe whose write end the child inherits, carrying typed
//! [`ChildStatus`] lines. The children's output is only streamed for people to read; no wording
//! of it can change what the supervisor does.

use crate::realtime;
use anyhow::{anyhow, bail, Context};
use proprio_bus::status::{ChildStatus, STATUS_FD_ENV};
use std::collections::VecDeque;
use std::ffi::OsString;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How long a child has to exit after SIGINT before it is killed.
pub const GRACE: Duration = Duration::from_secs(5);

/// One argument of a child: text, or the simulated board's pseudo-terminal, known once the
/// board has reported it ([`Readiness::Pty`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Arg {
    Text(OsString),
    /// The path of the board's [`ChildStatus::Pty`].
    BoardPty,
}

macro_rules! text_args {
    ($($t:ty),*) => {$(
        impl From<$t> for Arg {
            fn from(t: $t) -> Self {
                Arg::Text(OsString::from(t))
            }
        }
    )*};
}
text_args!(&str, String, OsString, &PathBuf, PathBuf);

impl From<&Path> for Arg {
    fn from(p: &Path) -> Self {
        Arg::Text(p.as_os_str().to_owned())
    }
}

/// What the supervisor waits for once a child has started, before it starts the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Readiness {
    /// Nothing: up once started.
    Started,
    /// [`ChildStatus::Ready`], within the time given.
    Ready(Duration),
    /// [`ChildStatus::Pty`], within the time given: its path is the board's pseudo-terminal.
    Pty(Duration),
}

/// Where a child's output goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// stdout and stderr streamed to our stderr, each line prefixed `[name] `; with
    /// `hide_report_dump`, the lines of the pretty JSON report the board dumps at exit (it is
    /// in its report file) are left out.
    Prefixed { hide_report_dump: bool },
    /// stderr shared with ours, stdout discarded.
    Inherit,
    /// stderr shared with ours, stdout piped for the caller ([`Service::take_stdout`]).
    CaptureStdout,
}

/// A child process, described as data.
#[derive(Debug, Clone, PartialEq)]
pub struct ChildSpec {
    /// What messages and errors call it (`board`, `gateway`, …).
    pub name: &'static str,
    /// `proprio <args…>`.
    pub args: Vec<Arg>,
    /// The `SCHED_FIFO` priority to ask for ([`crate::realtime`]), if any.
    pub realtime: Option<i32>,
    pub ready: Readiness,
    pub output: Output,
    /// Its exiting successfully ends the run (the simulated board, after its `--seconds`);
    /// any other exit of a child is a failure.
    pub exit_ends_run: bool,
    /// Stopped before the others (which stop in the reverse of their start order): the
    /// simulated board, so that simulated time stops with the run.
    pub stop_first: bool,
}

impl ChildSpec {
    /// `proprio <args…>` named `name`: started and up, output inherited, not real-time.
    pub fn new(name: &'static str, args: Vec<Arg>) -> Self {
        Self {
            name,
            args,
            realtime: None,
            ready: Readiness::Started,
            output: Output::Inherit,
            exit_ends_run: false,
            stop_first: false,
        }
    }
}

/// A started child, stopped when dropped.
pub struct Service {
    pub spec: ChildSpec,
    child: Child,
    /// The threads streaming its output and reading its status channel.
    threads: Vec<JoinHandle<()>>,
    statuses: mpsc::Receiver<Result<ChildStatus, String>>,
    /// Statuses received that no wait took, oldest first.
    pending: VecDeque<ChildStatus>,
}

impl Service {
    /// Starts the child of `spec`, with `pty` for [`Arg::BoardPty`], its status channel on a
    /// new pipe, and `PR_SET_PDEATHSIG` SIGTERM so that it does not outlive a killed supervisor.
    pub fn start(spec: &ChildSpec, pty: Option<&str>) -> anyhow::Result<Self> {
        let exe = std::env::current_exe().context("cannot find the proprio executable")?;
        Self::start_program(&exe, spec, pty)
    }

    /// [`Service::start`] of `program <args…>` (tests start a shell as a child).
    fn start_program(program: &Path, spec: &ChildSpec, pty: Option<&str>) -> anyhow::Result<Self> {
        let name = spec.name;
        let args = spec
            .args
            .iter()
            .map(|a| match a {
                Arg::Text(t) => Ok(t.clone()),
                Arg::BoardPty => pty.map(OsString::from).ok_or_else(|| {
                    anyhow!("the {name} needs the board's pseudo-terminal; no board reported one")
                }),
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        let (status_in, status_out) =
            status_pipe().with_context(|| format!("cannot make the {name}'s status pipe"))?;
        let fd = status_out.as_raw_fd();
        let mut cmd = std::process::Command::new(program);
        cmd.args(&args).stdin(Stdio::null()).env(STATUS_FD_ENV, fd.to_string());
        match spec.output {
            Output::Prefixed { .. } => cmd.stdout(Stdio::piped()).stderr(Stdio::piped()),
            Output::Inherit => cmd.stdout(Stdio::null()),
            Output::CaptureStdout => cmd.stdout(Stdio::piped()),
        };
        let priority = spec.realtime;
        // SAFETY: getpid(2) has no preconditions.
        let parent = unsafe { libc::getpid() };
        // SAFETY: prctl(2), getppid(2), fcntl(2) and sched_setscheduler(2) are
        // async-signal-safe; the closure allocates nothing (`from_raw_os_error` does not) and
        // touches no state of the parent. A child is sent SIGTERM when the supervisor's thread
        // dies — and stops as on Ctrl-C, writing its report; a supervisor that died between the
        // fork and the prctl is caught by the parent check (the child was re-parented). The
        // status pipe's write end (opened close-on-exec, like every other descriptor of ours)
        // is kept open across the exec.
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) == -1 {
                    return Err(std::io::Error::last_os_error());
                }
                if libc::getppid() != parent {
                    return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
                }
                if libc::fcntl(fd, libc::F_SETFD, 0) == -1 {
                    return Err(std::io::Error::last_os_error());
                }
                if let Some(p) = priority {
                    realtime::request(p);
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().with_context(|| format!("cannot start the {name}"))?;
        // Only the child writes to it now: the reader sees the end when the child exits.
        drop(status_out);
        let (tx, statuses) = mpsc::channel();
        let mut threads: Vec<JoinHandle<()>> =
            read_statuses(name, status_in, tx).into_iter().collect();
        if let Output::Prefixed { hide_report_dump } = spec.output {
            let out = child.stdout.take().context("child stdout")?;
            let err = child.stderr.take().context("child stderr")?;
            threads.extend(pump(name, out, false));
            threads.extend(pump(name, err, hide_report_dump));
        }
        let rt = realtime::is_realtime(child.id());
        if let (Some(p), false) = (priority, rt) {
            warn!(
                name,
                "no real-time priority (needs CAP_SYS_NICE or `ulimit -r` ≥ {p}): its 1 kHz loop \
                 shares the CPU with everything else"
            );
        }
        info!(name, pid = child.id(), realtime = rt, "started");
        Ok(Self { spec: spec.clone(), child, threads, statuses, pending: VecDeque::new() })
    }

    pub fn name(&self) -> &'static str {
        self.spec.name
    }

    /// Its process id (a reaped child's too: what its dead bus nodes are known by).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits for what `self.spec.ready` names; the board's pseudo-terminal for
    /// [`Readiness::Pty`]. A child that exits first, a status that does not read, a wait past
    /// its time and `stop` raised (Ctrl-C during start-up) are errors naming the child.
    pub fn wait_ready(&mut self, stop: &AtomicBool) -> anyhow::Result<Option<String>> {
        let (timeout, what) = match self.spec.ready {
            Readiness::Started => return Ok(None),
            Readiness::Ready(t) => (t, "that it is ready"),
            Readiness::Pty(t) => (t, "its pseudo-terminal"),
        };
        let end = Instant::now() + timeout;
        loop {
            if stop.load(Ordering::Relaxed) {
                bail!("interrupted while the {} was starting", self.name());
            }
            match self.statuses.recv_timeout(Duration::from_millis(50)) {
                Ok(Ok(ChildStatus::Ready)) if matches!(self.spec.ready, Readiness::Ready(_)) => {
                    return Ok(None)
                }
                Ok(Ok(ChildStatus::Pty { path }))
                    if matches!(self.spec.ready, Readiness::Pty(_)) =>
                {
                    return Ok(Some(path))
                }
                Ok(Ok(other)) => self.pending.push_back(other),
                Ok(Err(e)) => bail!("the {}'s status does not read: {e}", self.name()),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                // It closed its status channel: it has exited (or is exiting).
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    let status = self
                        .child
                        .wait()
                        .with_context(|| format!("cannot wait for the {}", self.name()))?;
                    self.drain();
                    return Err(self.exited_while_starting(status, stop));
                }
            }
            if let Some(status) = self.exited()? {
                self.drain();
                return Err(self.exited_while_starting(status, stop));
            }
            if Instant::now() > end {
                bail!("the {} did not report {what} within {timeout:?}", self.name());
            }
        }
    }

    /// Every status received so far that no wait took, oldest first; a status that does not
    /// read is an error naming the child.
    pub fn statuses(&mut self) -> anyhow::Result<Vec<ChildStatus>> {
        while let Ok(s) = self.statuses.try_recv() {
            match s {
                Ok(s) => self.pending.push_back(s),
                Err(e) => bail!("the {}'s status does not read: {e}", self.name()),
            }
        }
        Ok(self.pending.drain(..).collect())
    }

    /// Why a child that exited before it was ready ended the start: the user's interrupt when
    /// one came meanwhile (a Ctrl-C at a terminal reaches the whole process group, and a child
    /// that has not installed its handler yet dies of it), else its unexpected exit.
    fn exited_while_starting(&self, status: ExitStatus, stop: &AtomicBool) -> anyhow::Error {
        if stop.load(Ordering::Relaxed) {
            anyhow!("interrupted while the {} was starting", self.name())
        } else {
            anyhow!("the {} exited unexpectedly ({status})", self.name())
        }
    }

    /// Waits until everything an exited child wrote has been streamed and its statuses read
    /// (its last words are usually why it exited).
    pub fn drain(&mut self) {
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }

    /// The exit status, if it has exited.
    pub fn exited(&mut self) -> anyhow::Result<Option<ExitStatus>> {
        self.child.try_wait().with_context(|| format!("cannot wait for the {}", self.name()))
    }

    /// Fails naming this child if it has exited.
    pub fn ensure_running(&mut self) -> anyhow::Result<()> {
        match self.exited()? {
            None => Ok(()),
            Some(status) => {
                self.drain();
                bail!("the {} exited unexpectedly ({status})", self.name())
            }
        }
    }

    /// Its stdout, with [`Output::CaptureStdout`].
    pub fn take_stdout(&mut self) -> Option<ChildStdout> {
        self.child.stdout.take()
    }

    /// SIGINT, up to `grace` to exit, then SIGKILL; the exit status.
    pub fn stop(&mut self, grace: Duration) -> anyhow::Result<ExitStatus> {
        if let Some(status) = self.exited()? {
            return Ok(status);
        }
        // Our own child, not reaped yet: its pid cannot have been reused. A failure (it has
        // just exited) is seen below.
        let _ = proprio_rt::send_signal(self.child.id(), libc::SIGINT);
        let end = Instant::now() + grace;
        while Instant::now() < end {
            if let Some(status) = self.exited()? {
                return Ok(status);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        warn!(name = self.name(), "did not stop on SIGINT; killing it");
        self.child.kill().with_context(|| format!("cannot kill the {}", self.name()))?;
        self.child.wait().with_context(|| format!("cannot wait for the {}", self.name()))
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.stop(GRACE);
    }
}

/// Starts `specs` in order, each once the one before it is ready (on an error, or `stop`
/// raised, the ones started are stopped); `on_pty` is told the board's pseudo-terminal when it
/// reports it.
pub fn start_all(
    specs: &[ChildSpec],
    stop: &AtomicBool,
    mut on_pty: impl FnMut(&str),
) -> anyhow::Result<Vec<Service>> {
    let mut started: Vec<Service> = Vec::with_capacity(specs.len());
    let mut pty: Option<String> = None;
    for spec in specs {
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted before the {} started", spec.name);
        }
        let mut service = Service::start(spec, pty.as_deref())?;
        if let Some(path) = service.wait_ready(stop)? {
            on_pty(&path);
            pty = Some(path);
        }
        started.push(service);
    }
    Ok(started)
}

/// Stops every child — those to stop first, then the others in the reverse of their start
/// order — and returns the first failure: a child that exited non-zero, or could not be
/// stopped.
pub fn stop_all(services: &mut [Service]) -> Option<anyhow::Error> {
    let mut failure = None;
    for (name, stopped) in stop_each(services) {
        match stopped {
            Ok(s) if s.success() => {}
            Ok(s) => {
                failure.get_or_insert_with(|| anyhow!("the {name} failed while stopping ({s})"));
            }
            Err(e) => {
                failure.get_or_insert(e);
            }
        }
    }
    failure
}

/// Stops every child in [`stop_all`]'s order; each one's name and exit status (or why it could
/// not be stopped), in that order. A child that had already exited — on its own, or on a
/// terminal's Ctrl-C that reached it first — gives the status it exited with.
pub fn stop_each(services: &mut [Service]) -> Vec<(&'static str, anyhow::Result<ExitStatus>)> {
    let order = services
        .iter()
        .enumerate()
        .filter(|(_, s)| s.spec.stop_first)
        .map(|(i, _)| i)
        .chain((0..services.len()).rev().filter(|&i| !services[i].spec.stop_first))
        .collect::<Vec<_>>();
    order
        .into_iter()
        .map(|i| {
            let service = &mut services[i];
            (service.name(), service.stop(GRACE))
        })
        .collect()
}

/// The report `who` wrote to `path`, read with the type it was written with: a missing file, a
/// key renamed, missing or unknown is an error naming the child and the file, never a zero.
pub fn read_report<T: serde::de::DeserializeOwned>(path: &Path, who: &str) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("the {who} wrote no report ({})", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("the {who}'s report {} does not read", path.display()))
}

/// A pipe, both ends close-on-exec: the reading end and the writing end.
fn status_pipe() -> std::io::Result<(File, OwnedFd)> {
    let mut fds = [0i32; 2];
    // SAFETY: pipe2(2) writes two new descriptors into `fds`; they are taken over just below,
    // once each.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: both descriptors were just opened by pipe2 and nothing else owns them.
    unsafe { Ok((File::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1]))) }
}

/// A thread reading `name`'s status channel: each line, typed, into `tx`, until the child
/// closes it.
fn read_statuses(
    name: &'static str,
    from: File,
    tx: mpsc::Sender<Result<ChildStatus, String>>,
) -> Option<JoinHandle<()>> {
    spawn(format!("status-{name}"), name, move || {
        for line in BufReader::new(from).lines() {
            let status = match line {
                Ok(line) => ChildStatus::from_line(&line).map_err(|e| format!("{line:?}: {e}")),
                Err(e) => Err(e.to_string()),
            };
            let stop = status.is_err();
            if tx.send(status).is_err() || stop {
                break;
            }
        }
    })
}

/// A thread copying `from`'s lines to our stderr as `[name] line`; with `hide_report_dump`,
/// not the lines of a pretty JSON dump.
fn pump(
    name: &'static str,
    from: impl Read + Send + 'static,
    hide_report_dump: bool,
) -> Option<JoinHandle<()>> {
    spawn(format!("pump-{name}"), name, move || {
        for line in BufReader::new(from).lines() {
            let Ok(line) = line else { break };
            let dump = hide_report_dump && (line.starts_with(['{', '}', ' ']) || line.is_empty());
            if !dump {
                let _ = writeln!(std::io::stderr().lock(), "[{name}] {line}");
            }
        }
    })
}

fn spawn(
    thread: String,
    name: &'static str,
    f: impl FnOnce() + Send + 'static,
) -> Option<JoinHandle<()>> {
    match std::thread::Builder::new().name(thread).spawn(f) {
        Ok(handle) => Some(handle),
        Err(e) => {
            warn!(name, "cannot start the output thread: {e}");
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A child that runs `script` in a shell (`$PROPRIO_STATUS_FD` is its status channel).
    fn shell(name: &'static str, ready: Readiness, script: &str) -> anyhow::Result<Service> {
        let spec = ChildSpec { ready, ..ChildSpec::new(name, vec!["-c".into(), script.into()]) };
        Service::start_program(Path::new("/bin/sh"), &spec, None)
    }

    const WAIT: Duration = Duration::from_secs(10);
    /// A stop flag nobody raises.
    static NEVER: AtomicBool = AtomicBool::new(false);

    #[test]
    fn the_supervisor_gets_each_status_typed() {
        // Log lines that look like the old markers decide nothing: only the channel counts.
        let mut board = shell(
            "board",
            Readiness::Pty(WAIT),
            r#"echo "PTY /dev/pts/decoy"; echo 'truth t=0.1 event=Fell' >&2
               echo '{"status":"pty","path":"/dev/pts/42"}' >&$PROPRIO_STATUS_FD
               echo '{"status":"fell","time_s":0.25}' >&$PROPRIO_STATUS_FD"#,
        )
        .unwrap();
        assert_eq!(board.wait_ready(&NEVER).unwrap().as_deref(), Some("/dev/pts/42"));
        let status = loop {
            if let Some(s) = board.exited().unwrap() {
                break s;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        assert!(status.success());
        board.drain();
        assert_eq!(board.statuses().unwrap(), [ChildStatus::Fell { time_s: 0.25 }]);
        assert!(board.statuses().unwrap().is_empty(), "each status is handed over once");

        let mut observer = shell(
            "observer",
            Readiness::Ready(WAIT),
            r#"echo 'observer ready' >&2; sleep 0.2
               echo '{"status":"ready"}' >&$PROPRIO_STATUS_FD; sleep 5"#,
        )
        .unwrap();
        let t0 = Instant::now();
        assert_eq!(observer.wait_ready(&NEVER).unwrap(), None);
        assert!(t0.elapsed() >= Duration::from_millis(150), "ready only on the status");
        assert!(observer.stop(GRACE).is_ok());
    }

    #[test]
    fn a_child_that_says_nothing_or_garbles_is_named() {
        let mut quiet =
            shell("observer", Readiness::Ready(Duration::from_millis(300)), "sleep 5").unwrap();
        let e = quiet.wait_ready(&NEVER).unwrap_err().to_string();
        assert!(e.contains("the observer did not report that it is ready within"), "{e}");

        let mut gone = shell("behavior", Readiness::Ready(WAIT), "exit 3").unwrap();
        let e = gone.wait_ready(&NEVER).unwrap_err().to_string();
        assert!(e.contains("the behavior exited unexpectedly") && e.contains('3'), "{e}");

        let mut garbled =
            shell("board", Readiness::Pty(WAIT), "echo 'PTY /dev/pts/1' >&$PROPRIO_STATUS_FD")
                .unwrap();
        let e = garbled.wait_ready(&NEVER).unwrap_err().to_string();
        assert!(
            e.contains("the board's status does not read") && e.contains("PTY /dev/pts/1"),
            "{e}"
        );
    }

    #[test]
    fn children_stop_first_ones_first_then_in_reverse_start_order() {
        let specs: Vec<ChildSpec> = ["a", "b", "c"]
            .into_iter()
            .map(|name| ChildSpec {
                stop_first: name == "b",
                // `exec`: the signal reaches the sleep itself. A shell waiting on a child
                // defers SIGINT until the child ends, which raced the stop's grace period.
                ..ChildSpec::new(name, vec!["-c".into(), "exec sleep 30".into()])
            })
            .collect();
        let mut kids: Vec<Service> = specs
            .iter()
            .map(|s| Service::start_program(Path::new("/bin/sh"), s, None).unwrap())
            .collect();
        // The shells die of the SIGINT: a failure, named after the first one stopped.
        let e = stop_all(&mut kids).expect("killed by a signal is a failure").to_string();
        assert!(e.starts_with("the b failed while stopping"), "{e}");
        for k in &mut kids {
            assert!(k.exited().unwrap().is_some());
        }
        // A child needing the board's pseudo-terminal when none was reported.
        let spec = ChildSpec::new("gateway", vec!["--port".into(), Arg::BoardPty]);
        let e = Service::start_program(Path::new("/bin/true"), &spec, None).err().unwrap();
        assert!(e.to_string().contains("needs the board's pseudo-terminal"), "{e}");
    }

    #[test]
    fn a_renamed_or_missing_report_field_is_an_error_naming_the_file() {
        use proprio_bus::LinkHealth;
        use proprio_gateway::GatewayReport;
        let dir = std::env::temp_dir().join(format!("proprio-report-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("gateway.json");
        let good =
            GatewayReport::new(&LinkHealth { frames_ok: 7, ..LinkHealth::default() }, 0, 0, 0);
        let text = serde_json::to_string_pretty(&good).unwrap();
        std::fs::write(&path, &text).unwrap();
        let back: GatewayReport = read_report(&path, "gateway").unwrap();
        assert_eq!(back, good);
        for (bad, field) in [
            (text.replace("\"commands_zeroed_by_timeout\"", "\"zeroed\""), "zeroed"),
            (text.replace("\"frames_ok\": 7,", ""), "frames_ok"),
        ] {
            std::fs::write(&path, bad).unwrap();
            let e = format!("{:#}", read_report::<GatewayReport>(&path, "gateway").unwrap_err());
            assert!(
                e.contains("the gateway's report") && e.contains(&path.display().to_string()),
                "{e}"
            );
            assert!(e.contains(field), "{e}");
        }
        std::fs::remove_file(&path).unwrap();
        let e = format!("{:#}", read_report::<GatewayReport>(&path, "gateway").unwrap_err());
        assert!(e.contains("the gateway wrote no report") && e.contains("gateway.json"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
