//! Publish/subscribe round trips of every payload type, latest-value semantics, draining and
//! type checking between peers.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::unique_prefix;
use proprio_bus::iceoryx2::prelude::ZeroCopySend;
use proprio_bus::{
    motor_index, Bus, BusError, Command, CommandLag, IceoryxError, LatencyStats, LinkHealth, State,
    Topic, Wake, LEG_RR,
};

fn sample_state(seq: u64) -> State {
    let mut s = State {
        seq,
        board_time_us: 1_000 * seq,
        supply_v: 16.2,
        imu_orientation: [0.01, -0.02, 0.3],
        imu_rate: [0.1, 0.2, 0.3],
        imu_accel: [0.0, 0.0, 9.81],
        board_status: 0b101,
        last_command_seq: seq as u32 - 1,
        received_ns: common::now_ns(),
        ..State::default()
    };
    for i in 0..8 {
        s.theta[i] = 0.1 * i as f64;
        s.dtheta[i] = -0.5 * i as f64;
    }
    s
}

#[test]
fn state_round_trip() {
    for wake in [Wake::Event, Wake::Spin] {
        let bus = Bus::named(&unique_prefix("state"), "test", wake).unwrap();
        let sub = bus.subscriber::<State>(Topic::State).unwrap();
        let publisher = bus.publisher::<State>(Topic::State).unwrap();
        assert_eq!(sub.latest().unwrap(), None);

        let sent = sample_state(42);
        publisher.send(sent).unwrap();
        assert_eq!(sub.latest().unwrap(), Some(sent));
        // Nothing new since.
        assert_eq!(sub.latest().unwrap(), None);
    }
}

#[test]
fn command_round_trip() {
    let bus = Bus::new(&unique_prefix("command"), Wake::Event).unwrap();
    let sub = bus.subscriber::<Command>(Topic::Command).unwrap();
    let publisher = bus.publisher::<Command>(Topic::Command).unwrap();

    let mut sent = Command {
        seq: 7,
        arm: 1,
        state_seq: 41,
        computed_ns: common::now_ns(),
        ..Command::default()
    };
    sent.pwm[motor_index(LEG_RR, 1)] = -0.75;
    publisher.send(sent).unwrap();

    let got = sub.latest().unwrap().expect("command arrives");
    assert_eq!(got, sent);
    assert!(got.is_armed());
    assert_eq!(got.pwm[7], -0.75);
}

#[test]
fn link_health_round_trip() {
    let bus = Bus::new(&unique_prefix("link"), Wake::Event).unwrap();
    let sub = bus.subscriber::<LinkHealth>(Topic::Link).unwrap();
    let publisher = bus.publisher::<LinkHealth>(Topic::Link).unwrap();

    let sent = LinkHealth {
        frames_ok: 10_000,
        crc_errors: 3,
        malformed: 2,
        oversize: 1,
        unknown_kind: 4,
        resyncs: 5,
        seq_gaps: 6,
        duplicates: 2,
        commands_sent: 9_990,
        commands_zeroed_by_timeout: 12,
        board_status: 0x80,
        port_open: 1,
        round_trip_us: LatencyStats {
            p50: 1_100.0,
            p99: 1_900.0,
            p999: 2_500.0,
            max: 3_000.0,
            count: 9_990,
        },
        frame_in_to_out_us: LatencyStats {
            p50: 40.0,
            p99: 90.0,
            p999: 150.0,
            max: 400.0,
            count: 10_000,
        },
        answers_waited_out: 7,
        command_lag: CommandLag { ticks: [0, 9_960, 20, 5, 0, 0, 0, 1], beyond: 2, none: 12 },
    };
    publisher.send(sent).unwrap();
    assert_eq!(sub.latest().unwrap(), Some(sent));
}

#[test]
fn latest_returns_the_newest_of_several() {
    let bus = Bus::new(&unique_prefix("newest"), Wake::Event).unwrap();
    let sub = bus.subscriber::<State>(Topic::State).unwrap();
    let publisher = bus.publisher::<State>(Topic::State).unwrap();

    for seq in 1..=10 {
        publisher.send(sample_state(seq)).unwrap();
    }
    assert_eq!(sub.latest().unwrap().map(|s| s.seq), Some(10));
    assert_eq!(sub.latest().unwrap(), None);
}

#[test]
fn buffered_subscriber_drains_every_sample_in_order() {
    let bus = Bus::new(&unique_prefix("drain"), Wake::Spin).unwrap();
    let recorder = bus.subscriber_with_buffer::<State>(Topic::State, 8).unwrap();
    let latest = bus.subscriber::<State>(Topic::State).unwrap();
    let publisher = bus.publisher::<State>(Topic::State).unwrap();

    for seq in 1..=5 {
        publisher.send(sample_state(seq)).unwrap();
    }
    let mut seen = Vec::new();
    assert_eq!(recorder.drain(|s| seen.push(s.seq)).unwrap(), 5);
    assert_eq!(seen, [1, 2, 3, 4, 5]);
    // The latest-value subscriber kept only the newest ones and reports the last.
    assert_eq!(latest.latest().unwrap().map(|s| s.seq), Some(5));
}

#[test]
fn publishers_and_subscribers_in_different_nodes_connect() {
    let prefix = unique_prefix("two-nodes");
    let gateway = Bus::named(&prefix, "gateway", Wake::Spin).unwrap();
    let behavior = Bus::named(&prefix, "behavior", Wake::Event).unwrap();

    let states = behavior.subscriber::<State>(Topic::State).unwrap();
    let commands = gateway.subscriber::<Command>(Topic::Command).unwrap();
    let state_pub = gateway.publisher::<State>(Topic::State).unwrap();
    let command_pub = behavior.publisher::<Command>(Topic::Command).unwrap();

    state_pub.send(sample_state(3)).unwrap();
    let state = states.latest().unwrap().expect("state arrives");
    command_pub.send(Command { seq: 1, state_seq: state.seq, ..Command::default() }).unwrap();
    assert_eq!(commands.latest().unwrap().map(|c| c.state_seq), Some(3));
}

#[test]
fn payload_type_names_are_explicit() {
    // SAFETY: `type_name` is unsafe only because implementors must keep names and layouts
    // consistent; reading it is harmless.
    let names = unsafe {
        [
            <State as ZeroCopySend>::type_name(),
            <Command as ZeroCopySend>::type_name(),
            <LinkHealth as ZeroCopySend>::type_name(),
            <LatencyStats as ZeroCopySend>::type_name(),
            <CommandLag as ZeroCopySend>::type_name(),
        ]
    };
    assert_eq!(
        names,
        [
            "proprio::State",
            "proprio::Command",
            "proprio::LinkHealth",
            "proprio::LatencyStats",
            "proprio::CommandLag"
        ]
    );
}

#[test]
fn opening_a_topic_with_another_payload_type_fails_with_the_service_name() {
    let bus = Bus::new(&unique_prefix("mismatch"), Wake::Event).unwrap();
    let _states = bus.publisher::<State>(Topic::State).unwrap();

    let err = bus.subscriber::<Command>(Topic::State).unwrap_err();
    match &err {
        BusError::Service { service, error, .. } => {
            assert_eq!(&**service, bus.service_name(Topic::State));
            assert!(matches!(error, IceoryxError::OpenPubSub(_)), "{error:?}");
        }
        other => panic!("unexpected error {other:?}"),
    }
    assert!(err.to_string().contains(bus.service_name(Topic::State)));
}

#[test]
fn ports_outlive_their_bus_handle() {
    // Ports keep the node alive, so dropping the `Bus` first is fine.
    let bus = Bus::new(&unique_prefix("outlive"), Wake::Event).unwrap();
    let sub = bus.subscriber::<Command>(Topic::Command).unwrap();
    let publisher = bus.publisher::<Command>(Topic::Command).unwrap();
    drop(bus);
    publisher.send(Command::default()).unwrap();
    assert_eq!(sub.latest().unwrap(), Some(Command::default()));
}
