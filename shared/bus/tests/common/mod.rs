//! Helpers shared by the integration tests.

use std::sync::atomic::{AtomicU64, Ordering};

/// A prefix no other test (in this or any concurrent process) uses, so tests run in parallel.
pub fn unique_prefix(test: &str) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("proprio-test/{}-{}-{test}-{n}", std::process::id(), proprio_bus::monotonic_ns())
}
