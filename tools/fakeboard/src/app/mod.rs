//! The imperative shell around [`crate::Board`], run by `proprio-fakeboard` and
//! `proprio fakeboard`: the serial port or pseudo-terminal, the reader thread, 1 kHz absolute
//! deadlines, signals, tracing, the sent log and the exit report; with `--pace-prefix`, the
//! host pacing's bus subscriber and wait after each tick (`app/pacer.rs`; the rule is
//! [`crate::pacing`]). All behaviour of the board itself lives in the library.

pub mod cli;
mod clock;
mod link;
mod pacer;
mod reader;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use crate::{Board, SentLog, TICK_US};
use anyhow::{Context, Result};
use proprio_bus::status::{self, ChildStatus};
use proprio_config::RobotConfig;
use proprio_sim::Event;
use proprio_wire::Kind;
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
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let config = args.board_config()?;
    let pace = args.pace_rule()?;
    let mut board = Board::new(&robot, &config)?;

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal while the first is being handled ends the process at once.
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }

    let mut link = match &args.port {
        Some(path) => {
            let link = Link::open_device(path, args.baud)?;
            info!(port = %path, baud = args.baud, "serial port open");
            link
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
            link
        }
    };
    let mut sent_log = match &args.sent_log {
        Some(path) => Some(
            File::create(path)
                .map(BufWriter::new)
                .and_then(SentLog::new)
                .with_context(|| format!("cannot create the sent log {}", path.display()))?,
        ),
        None => None,
    };

    let mut truth_log = match &args.truth_log {
        Some(path) => Some(BufWriter::new(
            File::create(path)
                .with_context(|| format!("cannot create the truth log {}", path.display()))?,
        )),
        None => None,
    };

    let (tx, rx) = crossbeam_channel::bounded(CHANNEL_CAPACITY);
    let reader_stop = Arc::new(AtomicBool::new(false));
    let reader_counters = Arc::new(ReaderCounters::default());
    let reader = reader::spawn(
        link.reader(READ_TIMEOUT)?,
        tx,
        Arc::clone(&reader_stop),
        Arc::clone(&reader_counters),
    )
    .context("cannot start the reader thread")?;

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

    let mut pacer = match &pace {
        Some((prefix, rule)) => {
            info!(%prefix, after_ms = rule.after_ticks, max_ms = rule.max_hold_ns / 1_000_000,
                "host pacing: the world waits for a host lagging further");
            Some(pacer::HostPacer::open(prefix, *rule)?)
        }
        None => None,
    };
    // Sequence number of the newest state frame put on the wire, for the pacing.
    let mut state_sent: Option<u64> = None;

    let ticks = args.ticks();
    let mut log_error = None;
    let mut stalled = false;
    let mut next = clock::now_ns();
    loop {
        if stop.load(Ordering::Relaxed) {
            info!("signal received: stopping");
            break;
        }
        if ticks.is_some_and(|n| board.counters().ticks >= n) {
            break;
        }
        let tick = board.tick(rx.try_iter());
        let ev = tick.events;
        if ev.watchdog_tripped {
            info!(board_ms = tick.board_time_us / 1000, "watchdog timeout latched: PWM zero");
        }
        if ev.watchdog_cleared {
            info!(board_ms = tick.board_time_us / 1000, "watchdog cleared: re-armed");
        }
        if let Some(mismatch) = ev.hello_mismatch {
            warn!("host Hello refused: {mismatch}");
        } else if ev.hellos_received > 0 {
            debug!(count = ev.hellos_received, "host Hello: replying");
        }
        if ev.stalled != stalled {
            stalled = ev.stalled;
            info!(board_ms = tick.board_time_us / 1000, stalled, "stall injection");
        }
        link.send(tick.bytes, tick.frames, |f, on_wire| {
            if f.kind == Kind::State && on_wire && !f.dropped {
                state_sent = Some(u64::from(f.seq));
            }
            if let Some(log) = sent_log.as_mut() {
                let mut f = *f;
                f.dropped |= !on_wire;
                if let Err(e) = log.record(&f) {
                    log_error.get_or_insert(e);
                }
            }
        });

        if let Some(world) = board.world() {
            for e in world.output().events.as_slice() {
                if let Some(log) = truth_log.as_mut() {
                    info!(t = e.time_s, event = ?e.event, "truth");
                    if let Err(err) = serde_json::to_writer(&mut *log, e)
                        .map_err(std::io::Error::from)
                        .and_then(|()| log.write_all(b"\n"))
                    {
                        log_error.get_or_insert(err);
                    }
                }
                if let Event::Fell { .. } = e.event {
                    // The supervisor ends the run on this, not on the trace above.
                    if let Err(err) = status::send(&ChildStatus::Fell { time_s: e.time_s }) {
                        warn!("{err}");
                    }
                }
            }
        }

        if let Some(p) = pacer.as_mut() {
            if p.hold(state_sent, &stop)? > 0 {
                // The world was paused: the next tick is a period after the host caught up.
                next = clock::now_ns();
            }
        }
        next += TICK_NS;
        let now = clock::now_ns();
        if now < next {
            clock::sleep_until(next).context("clock_nanosleep failed")?;
        } else {
            let late = now - next;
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
                next = now;
            }
        }
    }

    reader_stop.store(true, Ordering::Relaxed);
    let rx_stats = match reader.join() {
        Ok(stats) => Some(stats),
        Err(_) => {
            warn!("the reader thread panicked");
            None
        }
    };
    let c = &reader_counters;
    link.counters.bytes_read = c.bytes_read.load(Ordering::Relaxed);
    link.counters.read_errors = c.read_errors.load(Ordering::Relaxed);
    link.counters.rx_channel_full = c.channel_full.load(Ordering::Relaxed);
    if let Some(p) = &pacer {
        board.note_pacing(p.counters());
    }
    let mut report = board.report(link.counters);
    if let Some(stats) = rx_stats {
        // Includes anything decoded after the last tick.
        report.board.rx = stats.into();
    }

    if let Some(mut log) = sent_log {
        if let Some(e) = log_error {
            warn!("the sent log is incomplete: {e}");
        }
        log.flush().context("cannot write the sent log")?;
    }
    if let Some(mut log) = truth_log {
        log.flush().context("cannot write the truth log")?;
    }
    let json = serde_json::to_string_pretty(&report)?;
    eprintln!("{json}");
    if let Some(path) = &args.report {
        std::fs::write(path, format!("{json}\n"))
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    info!(ticks = report.board.ticks, late_ticks = report.board.late_ticks, "fake board stopped");
    Ok(())
}
