//! The messages exchanged over shared memory, defined once for every process.
//!
//! Each type is `#[repr(C)]`, plain old data (no pointers, no heap) and carries an explicit
//! iceoryx2 type name, so a publisher and a subscriber built from different crates still agree on
//! the service's payload type. iceoryx2 compares type name, size and alignment when a service
//! is opened: changing a payload's layout makes a stale peer fail to connect instead of reading
//! garbage (a layout change that keeps the size, e.g. reordering fields, is *not* detected — keep
//! all processes built from the same commit).
//!
//! Flags are `u8` rather than `bool`: a `bool` holding anything but 0 or 1 is undefined behaviour,
//! and the bytes come from another process.
//!
//! Motor arrays are indexed `2 * leg + j` ([`motor_index`]), legs 0 FL, 1 FR, 2 RL, 3 RR, and
//! `j = 0` for θ0, `j = 1` for θ1, in the model frame of docs/model.md §Frames and angles. Read
//! and write one leg's pair with [`State::leg`], [`leg_pair`] and [`set_leg_pair`] rather than
//! by hand-written indexes.

use iceoryx2::prelude::ZeroCopySend;

/// Number of legs.
pub const NUM_LEGS: usize = 4;
/// Number of motors (two per leg).
pub const NUM_MOTORS: usize = 2 * NUM_LEGS;

/// Leg index of the front-left leg.
pub const LEG_FL: usize = 0;
/// Leg index of the front-right leg.
pub const LEG_FR: usize = 1;
/// Leg index of the rear-left leg.
pub const LEG_RL: usize = 2;
/// Leg index of the rear-right leg.
pub const LEG_RR: usize = 3;

/// Index into the 8-motor arrays of motor `joint` (0 for θ0, 1 for θ1) of `leg` (0..4).
pub const fn motor_index(leg: usize, joint: usize) -> usize {
    2 * leg + joint
}

/// The `[θ0, θ1]` entries of `leg` (0..4) in an 8-motor array (angles, rates, PWM, forces).
pub const fn leg_pair(motors: &[f64; NUM_MOTORS], leg: usize) -> [f64; 2] {
    [motors[motor_index(leg, 0)], motors[motor_index(leg, 1)]]
}

/// Sets the `[θ0, θ1]` entries of `leg` (0..4) in an 8-motor array.
pub fn set_leg_pair(motors: &mut [f64; NUM_MOTORS], leg: usize, pair: [f64; 2]) {
    motors[motor_index(leg, 0)] = pair[0];
    motors[motor_index(leg, 1)] = pair[1];
}

/// One leg's two motors in a [`State`]: a copy, so the payload's `#[repr(C)]` layout stays the
/// flat 8-motor arrays the peers share.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegMotors {
    /// Model angles `[θ0, θ1]`, rad.
    pub theta: [f64; 2],
    /// Model angular rates `[θ̇0, θ̇1]`, rad/s.
    pub dtheta: [f64; 2],
}

/// One decoded board frame, published by the gateway at the board's rate (1 kHz).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("proprio::State")]
pub struct State {
    /// Board frame sequence number.
    pub seq: u64,
    /// Board clock when the frame was sampled, µs.
    pub board_time_us: u64,
    /// Model angles of the 8 motors, rad, index [`motor_index`].
    pub theta: [f64; NUM_MOTORS],
    /// Model angular rates of the 8 motors, rad/s, index [`motor_index`].
    pub dtheta: [f64; NUM_MOTORS],
    /// Motor supply voltage, V.
    pub supply_v: f64,
    /// IMU orientation (roll, pitch, yaw), rad.
    pub imu_orientation: [f64; 3],
    /// IMU angular rates (roll, pitch, yaw), rad/s.
    pub imu_rate: [f64; 3],
    /// IMU acceleration in the body frame (x, y, z), m/s².
    pub imu_accel: [f64; 3],
    /// The board's status bits, as sent by the board (meaning owned by the wire crate).
    pub board_status: u32,
    /// Sequence of the last command the board applied (for round-trip time).
    pub last_command_seq: u32,
    /// Host `CLOCK_MONOTONIC` when the frame was decoded, ns (`proprio_rt::monotonic_ns`).
    pub received_ns: u64,
}

impl Default for State {
    fn default() -> Self {
        Self {
            seq: 0,
            board_time_us: 0,
            theta: [0.0; NUM_MOTORS],
            dtheta: [0.0; NUM_MOTORS],
            supply_v: 0.0,
            imu_orientation: [0.0; 3],
            imu_rate: [0.0; 3],
            imu_accel: [0.0; 3],
            board_status: 0,
            last_command_seq: 0,
            received_ns: 0,
        }
    }
}

impl State {
    /// The angles and rates of `leg` (0..4).
    pub const fn leg(&self, leg: usize) -> LegMotors {
        LegMotors { theta: leg_pair(&self.theta, leg), dtheta: leg_pair(&self.dtheta, leg) }
    }

    /// Sets the angles and rates of `leg` (0..4).
    pub fn set_leg(&mut self, leg: usize, motors: LegMotors) {
        set_leg_pair(&mut self.theta, leg, motors.theta);
        set_leg_pair(&mut self.dtheta, leg, motors.dtheta);
    }
}

/// A motor command, from behavior (or any command source) to the gateway.
///
/// The default is the safe command: zero PWM, drivers disarmed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("proprio::Command")]
pub struct Command {
    /// Sequence number chosen by the command source.
    pub seq: u64,
    /// PWM duty per motor in [-1, 1], model frame, index [`motor_index`].
    pub pwm: [f64; NUM_MOTORS],
    /// 1 = motor drivers enabled, 0 = disabled. Any other value is treated as disabled.
    pub arm: u8,
    /// 1 = also clear the board's latched watchdog timeout (re-arm after a link loss). Set
    /// deliberately by the command source: the gateway never re-arms the board on its own.
    pub rearm: u8,
    /// `State::seq` of the state this command was computed from.
    pub state_seq: u64,
    /// Host `CLOCK_MONOTONIC` when the command was computed, ns (`proprio_rt::monotonic_ns`).
    pub computed_ns: u64,
}

impl Command {
    /// True if the command asks for the drivers to be enabled (`arm == 1`).
    pub fn is_armed(&self) -> bool {
        self.arm == 1
    }

    /// True if the command asks to clear a latched board timeout (`rearm == 1`).
    pub fn is_rearm(&self) -> bool {
        self.rearm == 1
    }
}

impl Default for Command {
    fn default() -> Self {
        Self { seq: 0, pwm: [0.0; NUM_MOTORS], arm: 0, rearm: 0, state_seq: 0, computed_ns: 0 }
    }
}

/// Summary of a latency distribution, µs: the one latency type of the link health, the
/// services' reports, the recordings and `summary.json`. Its JSON form is
/// `{p50, p99, p999, max, count}` (unknown keys refused); a non-finite quantile, which JSON
/// cannot carry, is written as `null` and read back as NaN.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize, serde::Deserialize,
)]
#[serde(deny_unknown_fields)]
#[type_name("proprio::LatencyStats")]
pub struct LatencyStats {
    /// Median, µs.
    #[serde(with = "crate::finite")]
    pub p50: f64,
    /// 99th percentile, µs.
    #[serde(with = "crate::finite")]
    pub p99: f64,
    /// 99.9th percentile, µs.
    #[serde(with = "crate::finite")]
    pub p999: f64,
    /// Maximum, µs.
    #[serde(with = "crate::finite")]
    pub max: f64,
    /// Number of samples the statistics are computed from.
    pub count: u64,
}

/// Lags of 0 to `LAG_TICKS - 1` board ticks are counted one by one in [`CommandLag::ticks`];
/// longer ones together in [`CommandLag::beyond`].
pub const LAG_TICKS: usize = 8;

/// How late the gateway's answers act, in board ticks: a histogram over the states it answered
/// (issue 14). One type for the link health, the gateway's report, the recording and
/// `summary.json`; its JSON form is `{ticks, beyond, none}` (unknown keys refused).
///
/// The board samples state `k` at its tick `k` and applies the command frame that answers it at
/// its next tick, `k + 1`. A state answered with a fresh command computed from state `j`
/// (`Command::state_seq`) therefore has the lag `k + 1 − j` ticks: **1** when the command was
/// computed from the very state it answers (same cycle — what `--answer-wait-us` waits for),
/// **2** when it is the newest command, computed from the state before (the default, answering
/// at once). A disarming fresh command counts like any other; a state answered with zero PWM
/// because no command was fresh counts in `none`. So the counts add up to the states the
/// gateway answered (`ticks` + `beyond` + `none`; the disarm at exit and an e-stop's replies
/// answer no command and are not counted).
#[repr(C)]
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, serde::Serialize, serde::Deserialize,
)]
#[serde(deny_unknown_fields)]
#[type_name("proprio::CommandLag")]
pub struct CommandLag {
    /// `ticks[n]`: states answered with a fresh command acting `n` ticks after the state it was
    /// computed from. `ticks[0]` counts commands claiming a state after the one answered, which
    /// one board's numbering cannot give (only a board that restarted its sequence numbers).
    pub ticks: [u64; LAG_TICKS],
    /// States answered with a fresh command `LAG_TICKS` or more ticks late (also a source that
    /// leaves `state_seq` 0).
    pub beyond: u64,
    /// States answered with zero PWM because no command was fresh (no command at all, or a
    /// stale one): the same count as `LinkHealth::commands_zeroed_by_timeout`.
    pub none: u64,
}

impl CommandLag {
    /// Counts one state answered: `lag` ticks late (see the type), or `None` without a fresh
    /// command. A lag of 0 or less is passed as 0.
    pub fn count(&mut self, lag: Option<u64>) {
        match lag {
            None => self.none += 1,
            Some(n) => match usize::try_from(n).ok().and_then(|i| self.ticks.get_mut(i)) {
                Some(bucket) => *bucket += 1,
                None => self.beyond += 1,
            },
        }
    }

    /// States answered with a fresh command.
    pub fn with_command(&self) -> u64 {
        self.ticks.iter().sum::<u64>() + self.beyond
    }

    /// All the states counted.
    pub fn answered(&self) -> u64 {
        self.with_command() + self.none
    }

    /// The share of the states answered with a fresh command whose command was computed from
    /// the state answered (lag 1); NaN without any.
    pub fn same_cycle_fraction(&self) -> f64 {
        self.ticks[1] as f64 / self.with_command() as f64
    }

    /// The counts added since `earlier`, an older reading of the same cumulative counters; all
    /// of `self` when any counter went down (the gateway restarted and counts from zero).
    pub fn since(&self, earlier: &CommandLag) -> CommandLag {
        let pairs = self.ticks.iter().zip(&earlier.ticks);
        let restarted = pairs.clone().any(|(now, then)| now < then)
            || self.beyond < earlier.beyond
            || self.none < earlier.none;
        if restarted {
            return *self;
        }
        let mut ticks = [0; LAG_TICKS];
        for (d, (now, then)) in ticks.iter_mut().zip(pairs) {
            *d = now - then;
        }
        CommandLag { ticks, beyond: self.beyond - earlier.beyond, none: self.none - earlier.none }
    }

    /// The lag most answers with a fresh command had, and their share of those answers; `None`
    /// without any, or when the most were `beyond`. Ties go to the shorter lag.
    pub fn most_common(&self) -> Option<(usize, f64)> {
        let (lag, &n) = self.ticks.iter().enumerate().rev().max_by_key(|&(_, n)| *n)?;
        (n > 0 && n >= self.beyond).then(|| (lag, n as f64 / self.with_command() as f64))
    }
}

/// Serial link statistics, published by the gateway periodically (e.g. every 100 ms).
///
/// Counters are cumulative since the gateway started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("proprio::LinkHealth")]
pub struct LinkHealth {
    /// Frames decoded and accepted.
    pub frames_ok: u64,
    /// Frames dropped for a CRC mismatch.
    pub crc_errors: u64,
    /// Frames dropped because they did not decode (bad COBS, wrong length for their kind).
    pub malformed: u64,
    /// Frames dropped for exceeding the maximum frame size.
    pub oversize: u64,
    /// Frames dropped for an unknown kind byte.
    pub unknown_kind: u64,
    /// Times the decoder had to skip bytes to find the next frame start.
    pub resyncs: u64,
    /// Missing board sequence numbers (sum of all gaps).
    pub seq_gaps: u64,
    /// State frames repeating the previous sequence number (not republished).
    pub duplicates: u64,
    /// Command frames written to the board.
    pub commands_sent: u64,
    /// Command frames sent as zero PWM because no fresh command arrived in time.
    pub commands_zeroed_by_timeout: u64,
    /// The board's last reported status bits.
    pub board_status: u32,
    /// 1 while the serial port is open, 0 otherwise.
    pub port_open: u8,
    /// Command sent → board reports it applied (via `last_command_seq`), µs.
    pub round_trip_us: LatencyStats,
    /// State frame received → next command frame written, µs.
    pub frame_in_to_out_us: LatencyStats,
    /// With an answer wait (`bus.answer_wait_us`, `--answer-wait-us`): states whose command,
    /// computed from them, did not come within the wait and were answered with the newest one.
    pub answers_waited_out: u64,
    /// How late the answers act, in board ticks ([`CommandLag`]).
    pub command_lag: CommandLag,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_leg_is_its_two_motors_of_the_flat_arrays() {
        let mut s = State::default();
        for m in 0..NUM_MOTORS {
            s.theta[m] = m as f64;
            s.dtheta[m] = -(m as f64);
        }
        assert_eq!(s.leg(2), LegMotors { theta: [4.0, 5.0], dtheta: [-4.0, -5.0] });
        s.set_leg(3, LegMotors { theta: [10.0, 11.0], dtheta: [12.0, 13.0] });
        assert_eq!((s.theta[6], s.theta[7], s.dtheta[6], s.dtheta[7]), (10.0, 11.0, 12.0, 13.0));
        let mut pwm = [0.0; NUM_MOTORS];
        set_leg_pair(&mut pwm, 1, [0.5, -0.5]);
        assert_eq!(pwm, [0.0, 0.0, 0.5, -0.5, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(leg_pair(&pwm, 1), [0.5, -0.5]);
    }

    #[test]
    fn the_most_common_lag_is_the_fullest_bucket() {
        let mut lag = CommandLag::default();
        assert_eq!(lag.most_common(), None);
        for n in [Some(2), Some(2), Some(2), Some(1), None, None, None, None] {
            lag.count(n);
        }
        assert_eq!(lag.most_common(), Some((2, 0.75)));
        lag.count(Some(1));
        lag.count(Some(1));
        assert_eq!(lag.most_common(), Some((1, 0.5)), "a tie goes to the shorter lag");
        let beyond = CommandLag { beyond: 9, ..lag };
        assert_eq!(beyond.most_common(), None);
    }

    #[test]
    fn command_lag_since_an_earlier_reading_is_the_counts_added_or_all_after_a_restart() {
        let earlier = CommandLag { ticks: [0, 5, 100, 3, 0, 0, 0, 0], beyond: 1, none: 2 };
        let now = CommandLag { ticks: [0, 95, 102, 3, 1, 0, 0, 0], beyond: 1, none: 4 };
        let d = now.since(&earlier);
        assert_eq!((d.ticks, d.beyond, d.none), ([0, 90, 2, 0, 1, 0, 0, 0], 0, 2));
        assert_eq!(d.most_common().map(|(lag, _)| lag), Some(1));
        let restarted = CommandLag { ticks: [0, 7, 0, 0, 0, 0, 0, 0], beyond: 0, none: 1 };
        assert_eq!(restarted.since(&now), restarted);
    }

    #[test]
    fn command_lag_counts_each_lag_its_bucket_and_reads_back_from_its_json() {
        let mut lag = CommandLag::default();
        for n in [Some(1), Some(1), Some(2), Some(0), Some(7), Some(8), Some(u64::MAX), None] {
            lag.count(n);
        }
        assert_eq!(lag.ticks, [1, 2, 1, 0, 0, 0, 0, 1]);
        assert_eq!((lag.beyond, lag.none, lag.with_command(), lag.answered()), (2, 1, 7, 8));
        assert_eq!(lag.same_cycle_fraction(), 2.0 / 7.0);
        assert!(CommandLag::default().same_cycle_fraction().is_nan());
        let text = serde_json::to_string(&lag).unwrap();
        assert_eq!(text, r#"{"ticks":[1,2,1,0,0,0,0,1],"beyond":2,"none":1}"#);
        assert_eq!(serde_json::from_str::<CommandLag>(&text).unwrap(), lag);
        let renamed = text.replace("\"none\"", "\"stale\"");
        assert!(serde_json::from_str::<CommandLag>(&renamed).is_err());
    }

    #[test]
    fn latency_stats_json_is_the_five_numbers_with_null_for_non_finite() {
        let s = LatencyStats { p50: 1.5, p99: 2.0, p999: f64::INFINITY, max: 3.25, count: 7 };
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(text, r#"{"p50":1.5,"p99":2.0,"p999":null,"max":3.25,"count":7}"#);
        let back: LatencyStats = serde_json::from_str(&text).unwrap();
        assert!(back.p999.is_nan());
        assert_eq!((back.p50, back.p99, back.max, back.count), (1.5, 2.0, 3.25, 7));
        // A renamed or missing key is an error, not a zero.
        let e = serde_json::from_str::<LatencyStats>(r#"{"p50":1,"p99":2,"p999":3,"max":4}"#);
        assert!(e.unwrap_err().to_string().contains("missing field `count`"));
        let e = serde_json::from_str::<LatencyStats>(
            r#"{"p50":1,"p99":2,"p999":3,"maximum":4,"count":1}"#,
        );
        assert!(e.is_err());
    }
}
