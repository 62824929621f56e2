//! The reader thread: blocking reads with a short timeout, a wire `Decoder`, and a bounded
//! channel to the tick loop, which drains it each tick without blocking. Decoder counters go
//! along whenever they change, so the board's record includes the receive side.

use std::io::{self, Read};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::Duration;

use crate::looptime::{LoopTimer, SentTimes};
use crate::Inbound;
use crossbeam_channel::Sender;
use proprio_wire::{Decoder, DecoderStats, Frame};
use serialport::TTYPort;
use tracing::{debug, info};

/// Counters the reader shares with the main thread.
#[derive(Debug, Default)]
pub struct ReaderCounters {
    pub bytes_read: AtomicU64,
    pub read_errors: AtomicU64,
    pub channel_full: AtomicU64,
}

/// Starts the reader; it runs until `stop` and returns the decoder's final counters, and with
/// `sent` (`--loop-timing`) the loop's timing, each command decoded timed against the send
/// time of the state it answers; with `done` too, `done.1` is raised once `done.0` states were
/// answered.
pub fn spawn(
    mut port: TTYPort,
    tx: Sender<Inbound>,
    stop: Arc<AtomicBool>,
    counters: Arc<ReaderCounters>,
    sent: Option<Arc<SentTimes>>,
    done: Option<(u64, Arc<AtomicBool>)>,
) -> io::Result<JoinHandle<(DecoderStats, Option<LoopTimer>)>> {
    thread::Builder::new().name("fakeboard-rx".into()).spawn(move || {
        let mut decoder = Decoder::new();
        let mut last = decoder.stats();
        let mut buf = [0u8; 4096];
        let mut failing = false;
        let mut timer = sent.as_ref().map(|_| LoopTimer::new());
        let send = |msg: Inbound| {
            if tx.try_send(msg).is_err() {
                counters.channel_full.fetch_add(1, Ordering::Relaxed);
            }
        };
        while !stop.load(Ordering::Relaxed) {
            match port.read(&mut buf) {
                Ok(0) => {
                    // End of file: nobody on the other end. Wait instead of spinning.
                    thread::sleep(Duration::from_millis(5));
                }
                Ok(n) => {
                    let now_ns = proprio_rt::clock::monotonic_ns();
                    if failing {
                        failing = false;
                        info!("serial port readable again");
                    }
                    counters.bytes_read.fetch_add(n as u64, Ordering::Relaxed);
                    decoder.feed(&buf[..n], |frame, seq| {
                        if let (Some(t), Some(sent), Frame::Command(c)) =
                            (timer.as_mut(), sent.as_deref(), &frame)
                        {
                            let answered = t.command(&c.pwm, now_ns, sent).is_some();
                            if let Some((n, flag)) = done.as_ref().filter(|_| answered) {
                                if t.answered() >= *n {
                                    flag.store(true, Ordering::Relaxed);
                                }
                            }
                        }
                        send(Inbound::Frame { frame, seq });
                    });
                    let stats = decoder.stats();
                    if stats != last {
                        last = stats;
                        send(Inbound::RxStats(stats));
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => {
                    // A hangup when the host closes (EIO, POLLHUP) is not fatal: the board
                    // keeps ticking and its watchdog takes over.
                    counters.read_errors.fetch_add(1, Ordering::Relaxed);
                    if !failing {
                        failing = true;
                        info!("serial read failed ({e}); ticking on, the watchdog takes over");
                    } else {
                        debug!("serial read failed: {e}");
                    }
                    thread::sleep(Duration::from_millis(10));
                }
            }
        }
        (decoder.stats(), timer)
    })
}
