//! The raw round trips of `proprio bench loop`, each between this process and a child echoing
//! it (`proprio bench echo-iox`, `proprio bench echo-pty`): (a) an iceoryx2 `State` out and a
//! `Command` back, woken by events or busy-polled; (b) a state frame's bytes out over a
//! pseudo-terminal and a command frame's back. The initiator runs on a thread of its own, so
//! that its real-time priority and CPU are that thread's and not the supervisor's; it paces
//! the cycles on absolute deadlines and times each with the host clock.

use super::report::WakeMode;
use anyhow::{bail, Context};
use clap::Args;
use proprio_bus::status::ChildStatus;
use proprio_bus::{Bus, Command, LatencyStats, State, Topic, Wake};
use proprio_rt::monotonic_ns;
use proprio_rt::setup::{cpus_of, locked_kib, ProcessRt};
use proprio_rt::{Histogram, RtArgs};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use tracing::warn;

/// Cycles run before the measured ones (connections, caches, the first page faults).
pub const WARMUP: u64 = 200;
/// An answer later than this is not waited for: the cycle is missing.
pub const MISS_AFTER_NS: u64 = 50_000_000;
/// Longest wait for the echo's first answer.
const CONNECT: Duration = Duration::from_secs(10);

/// `proprio bench echo-iox`: answers every `State` with a `Command` computed from it.
#[derive(Args, Debug)]
pub struct EchoIoxArgs {
    /// iceoryx2 service prefix.
    #[arg(long)]
    pub prefix: String,
    /// `event` or `spin`.
    #[arg(long, value_parser = ["event", "spin"])]
    pub wake: String,
    #[command(flatten)]
    pub rt: RtArgs,
}

/// `proprio bench echo-pty`: answers every state frame's bytes with a command frame's.
#[derive(Args, Debug)]
pub struct EchoPtyArgs {
    /// The pseudo-terminal's slave side.
    #[arg(long)]
    pub path: String,
    /// Bytes of one message in, and of the answer.
    #[arg(long, num_args = 2, value_names = ["IN", "OUT"])]
    pub bytes: Vec<usize>,
    #[command(flatten)]
    pub rt: RtArgs,
}

pub fn wake_of(mode: WakeMode) -> Wake {
    match mode {
        WakeMode::Event => Wake::Event,
        WakeMode::Spin => Wake::Spin,
    }
}

/// What the initiator's thread asks for: a `SCHED_FIFO` priority, a CPU, locked memory.
#[derive(Debug, Clone, Copy, Default)]
pub struct Side {
    pub priority: Option<i32>,
    pub rt: RtArgs,
}

/// What a measurement gave: latencies of the cycles answered, cycles missing, and what the
/// initiator's thread got from the OS (and what it was refused).
pub struct Measured {
    pub latency: LatencyStats,
    pub missing: u64,
    pub got: ProcessRt,
    pub refused: Vec<String>,
}

/// Runs `measure` on a new thread set up as `side` asks.
pub fn on_thread(
    side: Side,
    measure: impl FnOnce() -> anyhow::Result<(LatencyStats, u64)> + Send,
) -> anyhow::Result<Measured> {
    std::thread::scope(|s| {
        let handle = std::thread::Builder::new()
            .name("bench-initiator".into())
            .spawn_scoped(s, move || {
                let mut refused = side.rt.apply();
                if let Some(p) = side.priority {
                    proprio_rt::sched::request(p);
                    if !proprio_rt::sched::is_realtime(0) {
                        refused.push(format!(
                            "the initiator has no SCHED_FIFO {p} (needs CAP_SYS_NICE or `ulimit -r`)"
                        ));
                    }
                }
                let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
                let got = ProcessRt {
                    fifo: proprio_rt::sched::is_realtime(0),
                    cpus: cpus_of(0).unwrap_or_default(),
                    locked_kib: locked_kib(&status),
                };
                measure().map(|(latency, missing)| Measured { latency, missing, got, refused })
            })
            .context("cannot start the initiator thread")?;
        handle.join().map_err(|_| anyhow::anyhow!("the initiator thread panicked"))?
    })
}

/// Runs `WARMUP` cycles, then cycles until `cycles` were answered (at most twice `cycles`),
/// one per `period_ns` on absolute deadlines (a deadline more than two periods past is let
/// slip, as the board does); `once(seq)` runs one and gives its latency, ns, or `None` when it
/// got no answer. The latencies and missing cycles after the warm-up.
pub fn paced(
    cycles: u64,
    period_ns: u64,
    first_seq: u64,
    stop: &AtomicBool,
    mut once: impl FnMut(u64) -> anyhow::Result<Option<u64>>,
) -> anyhow::Result<(LatencyStats, u64)> {
    let mut hist = Histogram::new();
    let mut missing = 0;
    let mut next = monotonic_ns();
    let mut k = 0;
    while k < WARMUP || (hist.count() < cycles && k < WARMUP + 2 * cycles) {
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        next += period_ns;
        proprio_rt::clock::sleep_until_through_signals(next);
        let now = monotonic_ns();
        if now > next + 2 * period_ns {
            next = now;
        }
        let answer = once(first_seq + k)?;
        if k >= WARMUP {
            match answer {
                Some(ns) => hist.record_ns(ns),
                None => missing += 1,
            }
        }
        k += 1;
    }
    Ok((hist.stats(), missing))
}

/// (a) The initiator of the iceoryx2 round trip, under `prefix` where an echo runs.
pub fn iceoryx2(
    prefix: &str,
    wake: Wake,
    cycles: u64,
    period_ns: u64,
    stop: &AtomicBool,
) -> anyhow::Result<(LatencyStats, u64)> {
    let bus = Bus::named(prefix, "bench", wake)?;
    let states = bus.publisher::<State>(Topic::State)?;
    let replies = bus.subscriber::<Command>(Topic::Command)?;
    let round_trip = |seq: u64, patience_ns: u64| -> anyhow::Result<Option<u64>> {
        let t0 = monotonic_ns();
        states.send(State { seq, received_ns: t0, ..State::default() })?;
        loop {
            let waited = monotonic_ns() - t0;
            if waited >= patience_ns {
                return Ok(None);
            }
            if let Some(c) = replies.wait(Duration::from_nanos(patience_ns - waited))? {
                if c.state_seq == seq {
                    return Ok(Some(monotonic_ns() - t0));
                }
            }
        }
    };
    let first = connect(stop, |seq| round_trip(seq, 10_000_000))?;
    paced(cycles, period_ns, first, stop, |seq| round_trip(seq, MISS_AFTER_NS))
}

/// Sends until the echo first answers (its subscriber may not be connected to the first
/// sends); the next sequence number to use.
fn connect(
    stop: &AtomicBool,
    mut try_once: impl FnMut(u64) -> anyhow::Result<Option<u64>>,
) -> anyhow::Result<u64> {
    let end = std::time::Instant::now() + CONNECT;
    let mut seq = 1;
    loop {
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        let answered = try_once(seq)?.is_some();
        seq += 1;
        if answered {
            return Ok(seq);
        }
        if std::time::Instant::now() > end {
            bail!("the echo did not answer within {CONNECT:?}");
        }
    }
}

/// The echo of (a): answers each state with a command carrying its sequence number, until
/// SIGINT/SIGTERM.
pub fn echo_iox(args: &EchoIoxArgs) -> anyhow::Result<()> {
    let stop = proprio_rt::stop_on_signals()?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let wake = if args.wake == "spin" { Wake::Spin } else { Wake::Event };
    let bus = Bus::named(&args.prefix, "bench-echo", wake)?;
    let states = bus.subscriber::<State>(Topic::State)?;
    let commands = bus.publisher::<Command>(Topic::Command)?;
    proprio_bus::status::send(&ChildStatus::Ready)?;
    while !stop.load(Ordering::Relaxed) {
        if let Some(s) = states.wait(Duration::from_millis(20))? {
            commands.send(Command {
                seq: s.seq,
                state_seq: s.seq,
                computed_ns: monotonic_ns(),
                ..Command::default()
            })?;
        }
    }
    Ok(())
}

/// (b) The initiator of the pseudo-terminal round trip on `master`, whose slave an echo has
/// open: `bytes[0]` out, `bytes[1]` back, the sequence number in the first 8 of each.
pub fn pty(
    master: &mut TTYPort,
    bytes: [usize; 2],
    cycles: u64,
    period_ns: u64,
    stop: &AtomicBool,
) -> anyhow::Result<(LatencyStats, u64)> {
    let [out_len, back_len] = bytes;
    if out_len < 8 || !(8..=256).contains(&back_len) {
        bail!("pty messages of {out_len} and {back_len} bytes cannot carry a sequence number");
    }
    let mut out = vec![0x55u8; out_len];
    // Bytes of answers read but not yet used (a late answer's tail, or the next one's head).
    let mut pending = [0u8; 512];
    let mut have = 0usize;
    let mut round_trip = |seq: u64, patience_ns: u64| -> anyhow::Result<Option<u64>> {
        out[..8].copy_from_slice(&seq.to_le_bytes());
        let t0 = monotonic_ns();
        master.write_all(&out).context("cannot write to the pseudo-terminal")?;
        loop {
            while have >= back_len {
                let got = u64::from_le_bytes(pending[..8].try_into().unwrap_or_default());
                pending.copy_within(back_len..have, 0);
                have -= back_len;
                if got == seq {
                    return Ok(Some(monotonic_ns() - t0));
                }
            }
            let waited = monotonic_ns() - t0;
            if waited >= patience_ns {
                return Ok(None);
            }
            master.set_timeout(Duration::from_nanos(patience_ns - waited))?;
            have += proprio_gateway::app::read_some(master, &mut pending[have..])
                .context("cannot read the pseudo-terminal")?;
        }
    };
    let first = connect(stop, |seq| round_trip(seq, 10_000_000))?;
    paced(cycles, period_ns, first, stop, |seq| round_trip(seq, MISS_AFTER_NS))
}

/// The echo of (b): opens the slave as the gateway opens a port, and answers every `IN` bytes
/// with `OUT` bytes starting with the same 8.
pub fn echo_pty(args: &EchoPtyArgs) -> anyhow::Result<()> {
    let stop = proprio_rt::stop_on_signals()?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let [in_len, out_len] = args.bytes[..] else { bail!("--bytes takes two numbers") };
    if in_len < 8 || out_len < 8 || in_len > 4096 {
        bail!("--bytes {in_len} {out_len}: each at least 8, IN at most 4096");
    }
    let mut port = serialport::new(&args.path, 3_000_000)
        .timeout(Duration::from_millis(20))
        .open_native()
        .with_context(|| format!("cannot open {}", args.path))?;
    proprio_bus::status::send(&ChildStatus::Ready)?;
    let mut frame = vec![0u8; in_len];
    let mut have = 0;
    let mut answer = vec![0xAAu8; out_len];
    let mut buf = [0u8; 4096];
    while !stop.load(Ordering::Relaxed) {
        let n = proprio_gateway::app::read_some(&mut port, &mut buf)?;
        for &b in &buf[..n] {
            frame[have] = b;
            have += 1;
            if have == in_len {
                have = 0;
                answer[..8].copy_from_slice(&frame[..8]);
                port.write_all(&answer)?;
            }
        }
    }
    Ok(())
}

/// A pseudo-terminal pair: the master, and the slave held open (so that the master sees no
/// hangup) with its path.
pub fn pty_pair() -> anyhow::Result<(TTYPort, TTYPort, String)> {
    let (master, slave) = TTYPort::pair().context("cannot create a pseudo-terminal pair")?;
    let path = slave.name().context("the pseudo-terminal's slave has no path")?;
    Ok((master, slave, path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pacing_counts_the_warmup_out_and_the_unanswered_as_missing() {
        let stop = AtomicBool::new(false);
        let mut seen = Vec::new();
        let (stats, missing) = paced(20, 10_000, 7, &stop, |seq| {
            seen.push(seq);
            Ok((seq % 5 != 0).then_some(3_000))
        })
        .unwrap();
        assert_eq!(seen[0], 7);
        // After the warm-up, from seq 207 on until 20 were answered: 210, 215, 220, 225, 230
        // unanswered, the last one 231.
        assert_eq!((stats.count, missing), (20, 5));
        assert_eq!(seen.len() as u64, WARMUP + 25);
        assert_eq!(stats.p50, 3.0);
        // Nothing answered: it gives up after twice the cycles.
        let (none, missing) = paced(10, 10_000, 0, &stop, |_| Ok(None)).unwrap();
        assert_eq!((none.count, missing), (0, 20));
        stop.store(true, Ordering::Relaxed);
        assert!(paced(1, 1, 0, &stop, |_| Ok(None)).is_err());
    }
}
