//! Helpers shared by the integration tests.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

/// A nanosecond stamp for the payloads' time fields (the services stamp them with
/// `proprio_rt::monotonic_ns`, which depends on this crate; any increasing clock does here).
// Each test binary uses some of the helpers.
#[allow(dead_code)]
pub fn now_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// A prefix no other test (in this or any concurrent process) uses, so tests run in parallel.
pub fn unique_prefix(test: &str) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("proprio-test/{}-{}-{test}-{n}", std::process::id(), now_ns())
}
