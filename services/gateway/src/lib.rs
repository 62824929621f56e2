//! The gateway: owns the serial link to the motor board and its safety (docs/design.md §Processes).
//!
//! - [`link`] — the functional core: decodes the board's frames, maps raw motor angles to
//!   model angles, decides the command frame that answers each state frame (fresh command →
//!   clamped PWM, stale or missing → zero), and keeps the link's counters and latencies. Two
//!   calls: [`Link::feed`] with the bytes read, [`Link::answer`] with each state it yields,
//!   which returns the bytes to write. No I/O, no clock (times are passed in), no allocation
//!   after construction (`tests/no_alloc.rs`).
//! - [`config`] — `config/gateway.toml`.
//! - [`report`] — the exit report ([`GatewayReport`]), written here and read by the supervisor.
//! - [`app`] — the imperative shell run by `proprio-gateway` and `proprio gateway`: the port
//!   (open, handshake, reopen with backoff), the bus, signals, tracing events, the exit report.

pub mod app;
pub mod config;
pub mod link;
pub mod report;

pub use config::GatewayConfig;
pub use link::{lag_ticks, Inbound, Limits, Link, Reply};
pub use report::GatewayReport;
