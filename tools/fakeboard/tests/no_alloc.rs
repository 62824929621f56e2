//! `Board::tick` allocates nothing after construction, faults and all (docs/design.md
//! §Real-time rules: "Real-time paths allocate nothing after start-up").

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{arm_and_clear, command, robot};
use proprio_fakeboard::{Board, BoardConfig, FaultConfig, Inbound, Stall};
use proprio_testkit::allocations_during;
use proprio_wire::{Frame, Hello, Role};

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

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
    let ((), one) = allocations_during(|| drop(std::hint::black_box(vec![0u8; 16])));
    assert_eq!(one, 1);

    let mut bytes = 0usize;
    let ((), n) = allocations_during(|| {
        for (k, cmd) in commands.iter().enumerate() {
            let inbound = [*cmd, hello];
            let n = if k % 100 == 0 { 2 } else { 1 };
            bytes += board.tick(inbound.into_iter().take(n)).bytes.len();
        }
    });
    assert!(bytes > 100_000);
    assert_eq!(n, 0);
}
