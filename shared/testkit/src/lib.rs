//! Test support shared by the crates' tests (a dev-dependency only).
//!
//! [`CountingAllocator`] checks docs/design.md §Real-time rules, "real-time paths allocate
//! nothing after start-up":
//! a test binary installs it as its global allocator and reads [`allocations`] before and
//! after the code under test. It counts the current thread's allocations only, so tests
//! running in parallel threads do not disturb each other.
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;
//!
//! let (_, n) = proprio_testkit::allocations_during(|| world.tick(&pwm));
//! assert_eq!(n, 0);
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator and counts allocations and reallocations per thread.
pub struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counter is a
// const-initialised thread-local, so counting never allocates or recurses.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's layout contract is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's contract is passed on as is.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made by this thread so far (meaningful only with [`CountingAllocator`]
/// installed).
pub fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f` and returns its result with the number of allocations it made on this thread.
pub fn allocations_during<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations();
    let r = f();
    (r, allocations() - before)
}

/// Runs `binary` with each of `values` given to `--flag=value`, and checks every run is refused
/// cleanly: exit `code` (2 from clap, 1 from a config check), no panic, and stderr holding each
/// of `must_name` (the flag and its allowed range).
pub fn assert_flag_refused(
    binary: &str,
    dir: &std::path::Path,
    flag: &str,
    values: &[&str],
    code: i32,
    must_name: &[&str],
) {
    for value in values {
        let out = std::process::Command::new(binary)
            .current_dir(dir)
            .arg(format!("{flag}={value}"))
            .output()
            .unwrap_or_else(|e| panic!("cannot run {binary}: {e}"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{flag}={value}: {err}");
        assert!(!err.contains("panicked"), "{flag}={value}: {err}");
        for text in must_name {
            assert!(err.contains(text), "{flag}={value}: {text:?} not in: {err}");
        }
    }
}
