//! The imperative shell around [`crate::Board`], run by `proprio-fakeboard` and
//! `proprio fakeboard`: the serial port or pseudo-terminal, the reader thread, 1 kHz absolute
//! deadlines, signals, tracing, the sent and truth logs, the status channel to a supervisor
//! (`proprio_bus::status`: the pseudo-terminal, a fall) and the exit report; with
//! `--pace-prefix`, the host pacing's bus subscriber and wait after each tick (`app/pacer.rs`;
//! the rule is [`crate::pacing`]). All behaviour of the board itself lives in the library.
//!
//! [`run`] reads as the lifecycle: set up (`open_link`, `Logs::create`, `Reader::start`,
//! `open_pacer`), tick until `--seconds` or a signal (`tick`, then the pacer's hold and
//! `Deadlines::wait`), and `finish` with the report.

pub mod cli;
mod clock;
mod link;
mod pacer;
mod reader;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::looptime::{LoopTimer, SentTimes};
use crate::{Board, BoardConfig, Inbound, PaceRule, Report, SentFrame, SentLog, TICK_US};
use anyhow::{Context, Result};
use crossbeam_channel::Receiver;
use proprio_bus::status::{self, ChildStatus};
use proprio_config::RobotConfig;
use proprio_sim::{Event, TruthEvent};
use proprio_wire::{DecoderStats, Kind};
use tracing::{debug, info, warn};

pub use cli::Args;
use link::Link;
use reader::ReaderCounters;

const TICK_NS: u64 = TICK_US * 1000;
/// How far behind the board catches up tick after tick before its clock slips. Well inside
/// the gateway's command timeout (10 ms by default): ticks raced back-to-back are ticks the
/// host has no time to answer.
const MAX_CATCH_UP_NS: u64 = 2 * TICK_NS;
/// Inbound messages buffered between ticks; a host sends about one per tick.
const CHANNEL_CAPACITY: usize = 4096;
/// The reader's read timeout: how soon it notices the stop flag.
const READ_TIMEOUT: Duration = Duration::from_millis(10);

/// Runs the simulated board until `--seconds` or SIGINT/SIGTERM (the body of
/// `proprio-fakeboard` and `proprio fakeboard`). The caller installs the tracing subscriber.
pub fn run(args: Args) -> Result<()> {
    // First: a signal during start-up is a clean stop too, not death by SIGINT.
    let stop = stop_on_signals()?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let config = args.board_config()?;
    let pace = args.pace_rule()?;
    let mut board = Board::new(&robot, &config).map_err(|e| args.name_flag(e))?;
    let mut link = open_link(&args)?;
    let mut logs = Logs::create(&args)?;
    let sent_times = args.loop_timing.then(|| Arc::new(SentTimes::default()));
    let done = args.loop_answers.map(|n| (n, Arc::clone(&stop)));
    let reader = Reader::start(&link, sent_times.clone(), done)?;
    trace_start(&board, &config, &args);
    let mut pacer = open_pacer(pace.as_ref())?;

    let ticks = args.ticks();
    let mut state = TickState { sent_times, ..TickState::default() };
    let mut deadlines = Deadlines::new();
    loop {
        if stop.load(Ordering::Relaxed) {
            info!("stopping (a signal, or --loop-answers reached)");
            break;
        }
        if ticks.is_some_and(|n| board.counters().ticks >= n) {
            break;
        }
        tick(&mut board, &reader.rx, &mut link, &mut logs, &mut state);
        if let Some(p) = pacer.as_mut() {
            if p.hold(state.state_sent, &stop)? > 0 {
                // The world was paused: the next tick is a period after the host caught up.
                deadlines.restart();
            }
        }
        deadlines.wait(&mut board, &mut link)?;
    }
    finish(board, link, reader, pacer, logs, &args, state.state_sent)
}

/// The stop flag, raised by SIGINT or SIGTERM. Any number of them is one clean stop: a
/// terminal's Ctrl-C reaches the whole process group, and the supervisor then signals the
/// board again; each time it finishes its tick and writes its report.
fn stop_on_signals() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }
    Ok(stop)
}

/// The serial device of `--port`, else a new pseudo-terminal: its path is the first stdout
/// line, `PTY <path>`, and goes to a supervisor as [`ChildStatus::Pty`].
fn open_link(args: &Args) -> Result<Link> {
    match &args.port {
        Some(path) => {
            let link = Link::open_device(path, args.baud)?;
            info!(port = %path, baud = args.baud, "serial port open");
            Ok(link)
        }
        None => {
            let (link, path) = Link::open_pty()?;
            // People and tests started by hand read this line to find the board: exactly
            // `PTY <path>`, first. A supervisor reads the typed status instead.
            let mut out = std::io::stdout().lock();
            writeln!(out, "PTY {path}").context("cannot write the PTY line")?;
            out.flush().context("cannot write the PTY line")?;
            info!(pty = %path, "pseudo-terminal ready");
            status::send(&ChildStatus::Pty { path })?;
            Ok(link)
        }
    }
}

/// The files written as the board runs: the sent log (`--sent-log`) and the truth log
/// (`--truth-log`). Writing them is best effort — a full disk must not stop the board — and the
/// first error is kept for the end.
struct Logs {
    sent: Option<SentLog<BufWriter<File>>>,
    truth: Option<BufWriter<File>>,
    error: Option<std::io::Error>,
}

impl Logs {
    fn create(args: &Args) -> Result<Self> {
        let sent = match &args.sent_log {
            Some(path) => Some(
                File::create(path)
                    .map(BufWriter::new)
                    .and_then(SentLog::new)
                    .with_context(|| format!("cannot create the sent log {}", path.display()))?,
            ),
            None => None,
        };
        let truth = match &args.truth_log {
            Some(path) => Some(BufWriter::new(
                File::create(path)
                    .with_context(|| format!("cannot create the truth log {}", path.display()))?,
            )),
            None => None,
        };
        Ok(Self { sent, truth, error: None })
    }

    /// One frame copy the board tried to send; `on_wire` whether the port took it all.
    fn frame(&mut self, f: &SentFrame, on_wire: bool) {
        if let Some(log) = self.sent.as_mut() {
            let mut f = *f;
            f.dropped |= !on_wire;
            if let Err(e) = log.record(&f) {
                self.error.get_or_insert(e);
            }
        }
    }

    /// One truth event, traced and written as a JSON line, when there is a truth log.
    fn truth(&mut self, e: &TruthEvent) {
        if let Some(log) = self.truth.as_mut() {
            info!(t = e.time_s, event = ?e.event, "truth");
            if let Err(err) = serde_json::to_writer(&mut *log, e)
                .map_err(std::io::Error::from)
                .and_then(|()| log.write_all(b"\n"))
            {
                self.error.get_or_insert(err);
            }
        }
    }

    /// Flushes both, warning if a write failed.
    fn finish(self) -> Result<()> {
        if let Some(mut log) = self.sent {
            if let Some(e) = self.error {
                warn!("the sent log is incomplete: {e}");
            }
            log.flush().context("cannot write the sent log")?;
        }
        if let Some(mut log) = self.truth {
            log.flush().context("cannot write the truth log")?;
        }
        Ok(())
    }
}

/// The reader thread (`fakeboard-rx`) and what it shares with the tick loop: the decoded
/// messages, its stop flag and its counters.
struct Reader {
    rx: Receiver<Inbound>,
    stop: Arc<AtomicBool>,
    counters: Arc<ReaderCounters>,
    thread: JoinHandle<(DecoderStats, Option<LoopTimer>)>,
}

impl Reader {
    fn start(
        link: &Link,
        sent: Option<Arc<SentTimes>>,
        done: Option<(u64, Arc<AtomicBool>)>,
    ) -> Result<Self> {
        let (tx, rx) = crossbeam_channel::bounded(CHANNEL_CAPACITY);
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(ReaderCounters::default());
        let thread = reader::spawn(
            link.reader(READ_TIMEOUT)?,
            tx,
            Arc::clone(&stop),
            Arc::clone(&counters),
            sent,
            done,
        )
        .context("cannot start the reader thread")?;
        Ok(Self { rx, stop, counters, thread })
    }

    /// Stops the thread and adds its counters to `link`'s; the decoder's final counters and the
    /// loop's timing, unless it panicked.
    fn stop(self, link: &mut Link) -> Option<(DecoderStats, Option<LoopTimer>)> {
        self.stop.store(true, Ordering::Relaxed);
        let stats = match self.thread.join() {
            Ok(stats) => Some(stats),
            Err(_) => {
                warn!("the reader thread panicked");
                None
            }
        };
        let c = &self.counters;
        link.counters.bytes_read = c.bytes_read.load(Ordering::Relaxed);
        link.counters.read_errors = c.read_errors.load(Ordering::Relaxed);
        link.counters.rx_channel_full = c.channel_full.load(Ordering::Relaxed);
        stats
    }
}

fn trace_start(board: &Board, config: &BoardConfig, args: &Args) {
    let truth = board.truth_params();
    info!(
        seed = config.seed,
        board_id = config.board_id,
        protocol_version = config.protocol_version,
        delay_ms = board.truth_delay_ms(),
        supply_v = board.supply_v(),
        kt = truth.kt,
        r = truth.r,
        seconds = ?args.seconds,
        "fake board started"
    );
}

/// With `--pace-prefix`, the host pacer on the bus.
fn open_pacer(pace: Option<&(String, PaceRule)>) -> Result<Option<pacer::HostPacer>> {
    let Some((prefix, rule)) = pace else { return Ok(None) };
    info!(%prefix, after_ms = rule.after_ticks, max_ms = rule.max_hold_ns / 1_000_000,
        "host pacing: the world waits for a host lagging further");
    Ok(Some(pacer::HostPacer::open(prefix, *rule)?))
}

/// What the tick loop remembers from one tick to the next.
#[derive(Debug, Default)]
struct TickState {
    /// Sequence number of the newest state frame put on the wire, for the pacing.
    state_sent: Option<u64>,
    /// The stall injection is on.
    stalled: bool,
    /// With `--loop-timing`: each state's send time, for the reader.
    sent_times: Option<Arc<SentTimes>>,
}

/// One tick: the board steps on the messages the reader decoded, its events are traced, its
/// bytes go on the wire (and into the sent log), its world's truth into the truth log, and a
/// fall to the supervisor.
fn tick(
    board: &mut Board,
    rx: &Receiver<Inbound>,
    link: &mut Link,
    logs: &mut Logs,
    state: &mut TickState,
) {
    let tick = board.tick(rx.try_iter());
    let ev = tick.events;
    let board_ms = tick.board_time_us / 1000;
    if ev.watchdog_tripped {
        info!(board_ms, "watchdog timeout latched: PWM zero");
    }
    if ev.watchdog_cleared {
        info!(board_ms, "watchdog cleared: re-armed");
    }
    if let Some(mismatch) = ev.hello_mismatch {
        warn!("host Hello refused: {mismatch}");
    } else if ev.hellos_received > 0 {
        debug!(count = ev.hellos_received, "host Hello: replying");
    }
    if ev.stalled != state.stalled {
        state.stalled = ev.stalled;
        info!(board_ms, stalled = ev.stalled, "stall injection");
    }
    link.send(tick.bytes, tick.frames, |f, on_wire| {
        if f.kind == Kind::State && on_wire && !f.dropped {
            state.state_sent = Some(u64::from(f.seq));
            if let Some(times) = &state.sent_times {
                times.sent(u64::from(f.seq), clock::now_ns());
            }
        }
        logs.frame(f, on_wire);
    });
    if let Some(world) = board.world() {
        for e in world.output().events.as_slice() {
            logs.truth(e);
            if let Event::Fell { .. } = e.event {
                // The supervisor ends the run on this, not on the trace.
                if let Err(err) = status::send(&ChildStatus::Fell { time_s: e.time_s }) {
                    warn!("{err}");
                }
            }
        }
    }
}

/// The 1 ms deadlines: absolute, caught up tick after tick while a little behind, let slip
/// when far behind.
struct Deadlines {
    next: u64,
}

impl Deadlines {
    fn new() -> Self {
        Self { next: clock::now_ns() }
    }

    /// The world was paused: count the next period from now.
    fn restart(&mut self) {
        self.next = clock::now_ns();
    }

    /// Sleeps until the next tick's deadline; a tick that is late is counted in the board's
    /// and the link's counters.
    fn wait(&mut self, board: &mut Board, link: &mut Link) -> Result<()> {
        self.next += TICK_NS;
        let now = clock::now_ns();
        if now < self.next {
            clock::sleep_until(self.next).context("clock_nanosleep failed")?;
        } else {
            let late = now - self.next;
            link.counters.max_late_us = link.counters.max_late_us.max(late / 1000);
            // The next tick runs at once; more than a tick behind it counts as late. Catching
            // up back-to-back keeps board time locked to the clock instead of drifting...
            if late > TICK_NS {
                board.note_late_ticks(1);
            }
            // ...but a board that fell far behind (the machine was busy) lets its clock slip
            // instead: racing through the backlog would give the host no chance to answer, and
            // the watchdog would trip on a silence of board time that the host never caused.
            if late > MAX_CATCH_UP_NS {
                link.counters.clock_slips += 1;
                self.next = now;
            }
        }
        Ok(())
    }
}

/// Stops the reader, writes the logs out and the report: to `--report`, then dumped on stderr
/// as pretty JSON. The dump is best effort: a supervisor that was killed leaves stderr a
/// closed pipe, and the report file is what counts.
fn finish(
    mut board: Board,
    mut link: Link,
    reader: Reader,
    pacer: Option<pacer::HostPacer>,
    logs: Logs,
    args: &Args,
    newest_state: Option<u64>,
) -> Result<()> {
    let (rx_stats, timer) = reader.stop(&mut link).unzip();
    if let Some(p) = &pacer {
        board.note_pacing(p.counters());
    }
    let mut report: Report = board.report(link.counters);
    if let Some(stats) = rx_stats {
        // Includes anything decoded after the last tick.
        report.board.rx = stats.into();
    }
    report.loop_timing = timer.flatten().map(|t| t.timing(newest_state));
    logs.finish()?;
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(path) = &args.report {
        std::fs::write(path, format!("{json}\n"))
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    // Not `eprintln!`, which panics when stderr is gone.
    let _ = writeln!(std::io::stderr().lock(), "{json}");
    info!(ticks = report.board.ticks, late_ticks = report.board.late_ticks, "fake board stopped");
    Ok(())
}
