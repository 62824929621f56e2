//! `Link` allocates nothing after `Link::new` (docs/design.md §Real-time rules: real-time paths
//! allocate nothing after start-up): not when it decodes the board's bytes — clean, duplicated
//! or corrupted — nor when it answers a state, fresh command or stale, nor for its health.
//!
//! Counted with a global allocator that tallies the allocations of the current thread only.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::Command as BusCommand;
use proprio_config::RobotConfig;
use proprio_gateway::{Inbound, Limits, Link};
use proprio_testkit::allocations_during;
use proprio_wire::{encode, Frame, Hello, Role, State, Status, MAX_FRAME};
use std::path::PathBuf;

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

const MS: u64 = 1_000_000;

fn frame(f: Frame, seq: u32, into: &mut Vec<u8>) {
    let mut out = [0u8; MAX_FRAME];
    let n = encode(&f, seq, &mut out).unwrap();
    into.extend_from_slice(&out[..n]);
}

#[test]
fn feeding_and_answering_allocate_nothing() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/robot.toml");
    let robot: RobotConfig = proprio_config::load(path).unwrap();
    let mut link = Link::new(robot.hardware_map().unwrap(), Limits::for_robot(&robot, 5.0, 30.0));
    let mut hello = Vec::new();
    frame(Frame::Hello(Hello::new(Role::Board, 1)), 0, &mut hello);
    // A second of the board's bytes, one tick each: states (every tenth repeated, every
    // hundredth with a flipped bit), all built before counting.
    let mut ticks: Vec<Vec<u8>> = Vec::with_capacity(1000);
    for seq in 1..=1000u32 {
        let mut s = State { status: Status::ARMED, last_command_seq: seq - 1, ..State::default() };
        s.board_time_us = u64::from(seq) * 1000;
        s.set_supply_v(16.0);
        let mut bytes = Vec::with_capacity(4 * MAX_FRAME);
        frame(Frame::State(s), seq, &mut bytes);
        if seq % 10 == 0 {
            frame(Frame::State(s), seq, &mut bytes);
        }
        if seq % 100 == 0 {
            bytes[5] ^= 0x40;
        }
        ticks.push(bytes);
    }
    let mut out = [0u8; MAX_FRAME];
    let mut states = [proprio_bus::State::default(); 4];
    let mut answered = 0u64;
    let ((), n) = allocations_during(|| {
        link.feed(&hello, 0, |_, _| {});
        for (k, bytes) in ticks.iter().enumerate() {
            let now = (k as u64 + 1) * MS;
            let mut count = 0;
            link.feed(bytes, now, |_, inbound| {
                if let Inbound::State(s) = inbound {
                    states[count % states.len()] = s;
                    count += 1;
                }
            });
            // Commands stop after half a second: the second half is answered stale.
            let latest = BusCommand {
                seq: k as u64,
                pwm: [0.2; 8],
                arm: 1,
                state_seq: k as u64,
                computed_ns: now.min(500 * MS),
                ..BusCommand::default()
            };
            for s in &states[..count.min(states.len())] {
                let (len, _) = link.answer(s, Some(&latest), now + 30_000, &mut out).unwrap();
                assert!(len > 0);
                answered += 1;
            }
            let _ = link.health(true);
        }
        let _ = link.disarm_frame(1001 * MS, &mut out).unwrap();
    });
    assert_eq!(n, 0, "the link allocated {n} times");
    let h = link.health(true);
    assert!(answered > 900 && h.commands_sent == answered + 1, "{answered} {h:?}");
    assert!(h.commands_zeroed_by_timeout > 400 && h.duplicates > 0, "{h:?}");
}
