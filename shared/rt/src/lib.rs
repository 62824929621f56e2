//! What every real-time process of proprio needs around its loop, in one crate that the
//! services share instead of depending on each other (the observer and the behavior once
//! depended on the gateway for its histogram):
//!
//! - [`latency`] — the fixed-size latency histogram (p50/p99/p99.9/max) the gateway, observer,
//!   behavior and the in-process runner report with; recording never allocates.
//! - [`signals`] — the stop flag that SIGINT and SIGTERM raise, installed before start-up so
//!   that a Ctrl-C while a service builds is a clean stop.

pub mod latency;
pub mod signals;

pub use latency::Histogram;
pub use signals::stop_on_signals;
