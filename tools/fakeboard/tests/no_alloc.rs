//! `Board::tick` allocates nothing after construction, faults and all (DESIGN.md:
//! "Real-time paths allocate nothing after start-up").

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::{arm_and_clear, command, robot};
use proprio_fakeboard::{Board, BoardConfig, FaultConfig, Inbound, Stall};
use proprio_wire::{Frame, Hello, Role};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; the bookkeeping touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|a| a.set(a.get() + 1));
        }
        // SAFETY: the caller's layout contract is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ticking_allocates_nothing() {
    let robot = robot();
    let config = BoardConfig {
        faults: FaultConfig {
            corrupt_rate: 1e-3,
            drop_rate: 0.1,
            duplicate_rate: 0.1,
            garbage_rate: 0.1,
            stall: Some(Stall { at_ms: 200, ms: 20 }),
        },
        ..BoardConfig::default()
    };
    let mut board = Board::new(&robot, &config).unwrap();
    let hello = Inbound::Frame { frame: Frame::Hello(Hello::new(Role::Host, 0)), seq: 0 };
    let commands: Vec<Inbound> =
        (0..1000).map(|k| command(&[0.1; 8], arm_and_clear(), k, &board)).collect();
    // The counter works: one allocation counts as one.
    COUNTING.with(|c| c.set(true));
    drop(std::hint::black_box(vec![0u8; 16]));
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.with(|a| a.replace(0)), 1);

    let mut bytes = 0usize;
    COUNTING.with(|c| c.set(true));
    for (k, cmd) in commands.iter().enumerate() {
        let inbound = [*cmd, hello];
        let n = if k % 100 == 0 { 2 } else { 1 };
        bytes += board.tick(inbound.into_iter().take(n)).bytes.len();
    }
    COUNTING.with(|c| c.set(false));
    assert!(bytes > 100_000);
    assert_eq!(ALLOCATIONS.with(Cell::get), 0);
}
