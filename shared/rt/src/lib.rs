//! What every real-time process of proprio needs around its loop, in one crate that the
//! services and the supervisor share instead of depending on each other (the observer and the
//! behavior once depended on the gateway for its histogram):
//!
//! - [`latency`] — the fixed-size latency histogram (p50/p99/p99.9/max) the gateway, observer,
//!   behavior and the in-process runner report with; recording never allocates.
//! - [`signals`] — the flags signals raise: stop on SIGINT/SIGTERM, installed before start-up
//!   so that a Ctrl-C while a service builds is a clean stop; the gateway's e-stop on SIGUSR1.
//! - [`sched`] — `SCHED_FIFO` for a 1 kHz process, and whether a process has it.
//! - [`setup`] — `--cpu N` and `--lock-memory` for every service (pinning, mlockall, a stack
//!   prefault), and what another process got, read from outside.
//! - [`process`] — sending a signal to another process (a child to stop, a gateway to e-stop).
//! - [`clock`] — the host clock, `CLOCK_MONOTONIC` nanoseconds ([`monotonic_ns`], whose stamps
//!   the bus's payloads carry), and sleeping to an absolute deadline on it.

pub mod clock;
pub mod latency;
pub mod process;
pub mod sched;
pub mod setup;
pub mod signals;

pub use clock::{monotonic_ns, sleep_until};
pub use latency::Histogram;
pub use process::send_signal;
pub use setup::RtArgs;
pub use signals::{estop_on_sigusr1, stop_on_signals};
