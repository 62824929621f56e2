//! `Subscriber::wait` in both wake modes. No wall-clock assertions: only that the value
//! arrived, or that nothing did.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::thread;
use std::time::Duration;

use common::unique_prefix;
use proprio_bus::{Bus, State, Topic, Wake};

// Generous, so a loaded CI machine never times out; the tests never rely on it being reached.
const LONG: Duration = Duration::from_secs(20);
const SHORT: Duration = Duration::from_millis(30);

fn wakes_on_send_from_another_thread(wake: Wake) {
    let prefix = unique_prefix("wake");
    let bus = Bus::new(&prefix, wake).unwrap();
    let sub = bus.subscriber::<State>(Topic::State).unwrap();

    let sender = thread::spawn(move || {
        // Ports are per thread: the sender opens its own node, like another process would.
        let bus = Bus::new(&prefix, Wake::Spin).unwrap();
        let publisher = bus.publisher::<State>(Topic::State).unwrap();
        // Give the receiver time to fall asleep, so the wake-up path is what gets tested.
        thread::sleep(Duration::from_millis(50));
        publisher.send(State { seq: 99, ..State::default() }).unwrap();
        // Keep the publisher alive until the receiver had its chance.
        thread::sleep(Duration::from_millis(50));
    });

    let got = sub.wait(LONG).unwrap();
    sender.join().unwrap();
    assert_eq!(got.map(|s| s.seq), Some(99));
}

#[test]
fn event_wait_wakes_on_send_from_another_thread() {
    wakes_on_send_from_another_thread(Wake::Event);
}

#[test]
fn spin_wait_wakes_on_send_from_another_thread() {
    wakes_on_send_from_another_thread(Wake::Spin);
}

#[test]
fn wait_times_out_with_none() {
    for wake in [Wake::Event, Wake::Spin] {
        let bus = Bus::new(&unique_prefix("timeout"), wake).unwrap();
        let sub = bus.subscriber::<State>(Topic::State).unwrap();
        let _publisher = bus.publisher::<State>(Topic::State).unwrap();
        assert_eq!(sub.wait(SHORT).unwrap(), None, "{wake:?}");
        assert_eq!(sub.wait(Duration::ZERO).unwrap(), None, "{wake:?}");
    }
}

#[test]
fn wait_returns_a_queued_sample_at_once_and_then_times_out() {
    for wake in [Wake::Event, Wake::Spin] {
        let bus = Bus::new(&unique_prefix("queued"), wake).unwrap();
        let sub = bus.subscriber::<State>(Topic::State).unwrap();
        let publisher = bus.publisher::<State>(Topic::State).unwrap();
        for seq in 1..=3 {
            publisher.send(State { seq, ..State::default() }).unwrap();
        }
        assert_eq!(sub.wait(LONG).unwrap().map(|s| s.seq), Some(3), "{wake:?}");
        // The notifications of the consumed samples must not make the next wait return a
        // phantom sample.
        assert_eq!(sub.wait(SHORT).unwrap(), None, "{wake:?}");
    }
}

#[test]
fn event_subscriber_wakes_on_a_spin_publisher_in_the_same_thread() {
    // A publisher notifies regardless of its own bus's wake mode.
    let prefix = unique_prefix("mixed");
    let producer = Bus::new(&prefix, Wake::Spin).unwrap();
    let consumer = Bus::new(&prefix, Wake::Event).unwrap();
    let sub = consumer.subscriber::<State>(Topic::State).unwrap();
    let publisher = producer.publisher::<State>(Topic::State).unwrap();
    publisher.send(State::default()).unwrap();
    let listener = sub.listener().expect("event subscribers have a listener");
    let mut notifications = 0;
    listener.try_wait(|_| notifications += 1).unwrap();
    assert!(notifications > 0);
    assert_eq!(sub.wait(LONG).unwrap(), Some(State::default()));
}
