//! Prefixes keep runs apart, and bad names are refused with a clear error.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::time::Duration;

use common::unique_prefix;
use proprio_bus::{Bus, BusError, Command, State, Topic, Wake, MAX_PREFIX_LEN};

#[test]
fn two_prefixes_do_not_see_each_other() {
    let a = Bus::new(&unique_prefix("a"), Wake::Event).unwrap();
    let b = Bus::new(&unique_prefix("b"), Wake::Event).unwrap();
    assert_ne!(a.service_name(Topic::State), b.service_name(Topic::State));

    let sub_a = a.subscriber::<State>(Topic::State).unwrap();
    let sub_b = b.subscriber::<State>(Topic::State).unwrap();
    let pub_a = a.publisher::<State>(Topic::State).unwrap();

    pub_a.send(State { seq: 1, ..State::default() }).unwrap();
    assert_eq!(sub_a.latest().unwrap().map(|s| s.seq), Some(1));
    assert_eq!(sub_b.wait(Duration::from_millis(30)).unwrap(), None);
}

#[test]
fn the_same_topic_name_under_two_prefixes_may_carry_different_types() {
    let a = Bus::new(&unique_prefix("type-a"), Wake::Spin).unwrap();
    let b = Bus::new(&unique_prefix("type-b"), Wake::Spin).unwrap();
    let _state_pub = a.publisher::<State>(Topic::State).unwrap();
    b.publisher::<Command>(Topic::State).unwrap();
}

#[test]
fn invalid_prefixes_are_rejected() {
    let too_long = "p".repeat(MAX_PREFIX_LEN + 1);
    for bad in ["", "/abs", "trailing/", "a//b", "with space", "semi;colon", &too_long] {
        let err = Bus::new(bad, Wake::Event).unwrap_err();
        match &err {
            BusError::InvalidPrefix { prefix, reason } => {
                assert_eq!(prefix, bad);
                assert!(!reason.is_empty());
            }
            other => panic!("{bad:?}: unexpected error {other:?}"),
        }
        assert!(err.to_string().contains("invalid bus prefix"), "{err}");
    }
}

#[test]
fn an_overlong_node_name_is_rejected() {
    let err = Bus::named(&unique_prefix("node-name"), &"n".repeat(200), Wake::Event).unwrap_err();
    assert!(matches!(err, BusError::InvalidNodeName { .. }), "{err:?}");
}
