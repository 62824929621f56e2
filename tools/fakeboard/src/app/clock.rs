//! The 1 kHz clock: absolute deadlines on CLOCK_MONOTONIC, so sleeping never accumulates
//! drift (a relative sleep would add each tick's work and wake-up latency to the period).
//! Both calls are `proprio_rt::clock`'s, shared with the other real-time loops.

/// Now on CLOCK_MONOTONIC, ns.
pub use proprio_rt::clock::monotonic_ns as now_ns;
/// Sleeps until CLOCK_MONOTONIC reaches a deadline, ns (returns at once if it has). A signal
/// ends the sleep early, so the caller's stop flag is seen within a tick.
pub use proprio_rt::clock::sleep_until;
