//! The gateway's functional core: board frames in, bus states and command frames out.
//!
//! One command frame answers each state frame, so the board's 1 kHz clock drives the link:
//! the shell feeds the bytes it read ([`Link::feed`]) and, for each state it is handed, asks
//! [`Link::answer`] for the bytes to write back — one call, which also counts the frame as
//! sent (the gateway's shell and the lockstep harness, `tools/lockstep/src/harness.rs`, do
//! exactly this and nothing more).
//! The command comes from the latest bus command if it is fresh — PWM clamped to `min(max_pwm, I_max·R/V)` at the measured supply,
//! NaN → 0, mapped to raw channels — and is zero PWM otherwise. The board's watchdog latch is
//! cleared only when the command source asks for it (`Command::rearm`).
//!
//! A command is fresh if it was computed no more than `command_timeout` ago on the host's
//! clock, or if the state it was computed from (`Command::state_seq`) is no more than
//! `command_timeout` older, on the board's clock, than the state being answered — and, either
//! way, no more than `command_hold_max` ago on the host's clock. On a real board the two clocks
//! run together and so do the two tests. When the host stalls as a whole (a virtual machine
//! descheduled for 10 ms), the simulated board stalls with it: by the board's clock the newest
//! command is then one tick old, and the motors are not dropped for a pause that the robot
//! never saw. A command source that is itself stuck fails both tests. The board's clock is
//! data from outside, though: a board whose time field froze or runs slow would keep a dead
//! source's last PWM alive without end, so the board-clock excuse never reaches past
//! `command_hold_max` of host time, which is set below the board's own watchdog.
//!
//! Times are passed in as `CLOCK_MONOTONIC` nanoseconds; nothing here reads a clock, does I/O
//! or allocates after [`Link::new`].

use proprio_bus::{Command as BusCommand, CommandLag, LinkHealth, State as BusState};
use proprio_config::{HardwareMap, RobotConfig};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_rt::Histogram;
use proprio_wire::{
    encode, CommandFlags, Decoder, EncodeError, Frame, Hello, HelloMismatch, Role, MOTORS,
};

/// States remembered for the board-clock freshness: more than the longest allowed timeout
/// (1 s, `config/gateway.toml`) at 1 kHz.
const STATE_RING: usize = 1024;

/// What limits the commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// A command older than this is stale, ns.
    pub command_timeout_ns: u64,
    /// Hard cap on a command's life in host time, ns, whatever the board's clock says
    /// (at least `command_timeout_ns`).
    pub command_hold_max_ns: u64,
    /// Hard cap on |PWM|.
    pub max_pwm: f64,
    /// Driver current limit, A, and armature resistance, Ω: |PWM| ≤ I_max·R/V.
    pub i_max: f64,
    pub r: f64,
}

impl Limits {
    /// The limits `gateway.toml` and `robot.toml` set.
    pub fn from_config(gateway: &crate::GatewayConfig, robot: &RobotConfig) -> Self {
        Self {
            command_timeout_ns: ms_to_ns(gateway.safety.command_timeout_ms),
            command_hold_max_ns: ms_to_ns(gateway.safety.command_hold_max_ms),
            max_pwm: gateway.safety.max_pwm,
            i_max: robot.motor.i_max,
            r: robot.motor.r,
        }
    }

    /// No PWM cap beyond the drivers' current limit, and the given timeouts, ms.
    pub fn for_robot(
        robot: &RobotConfig,
        command_timeout_ms: f64,
        command_hold_max_ms: f64,
    ) -> Self {
        Self {
            command_timeout_ns: ms_to_ns(command_timeout_ms),
            command_hold_max_ns: ms_to_ns(command_hold_max_ms.max(command_timeout_ms)),
            max_pwm: 1.0,
            i_max: robot.motor.i_max,
            r: robot.motor.r,
        }
    }
}

/// Milliseconds (validated, finite and positive) to nanoseconds.
fn ms_to_ns(ms: f64) -> u64 {
    (ms * 1e6) as u64
}

/// A decoded frame from the board, as the shell needs to act on it.
// Moved once per frame; boxing the state would allocate on the 1 kHz path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Inbound {
    /// A new state sample: publish it and send what [`Link::answer`] returns.
    State(BusState),
    /// The board's hello, checked against this gateway's protocol version.
    Hello { hello: Hello, verdict: Result<(), HelloMismatch> },
    /// A state frame repeating the last sequence number (a duplicated frame): not republished.
    Duplicate { seq: u32 },
    /// A state frame from before the board's hello was accepted: dropped.
    BeforeHello,
    /// A frame kind the board never sends (a command echoed back, a host hello).
    Unexpected,
}

/// The lag, in board ticks, of a command computed from state `command_state_seq` when it
/// answers state `answered_seq`: the board applies the answer at its next tick,
/// `answered_seq + 1`, so the lag is `answered_seq + 1 − command_state_seq` — 1 for the command
/// computed from the state it answers, 2 for one computed from the state before (the newest
/// command when the gateway answers at once). A command claiming a later state than the one
/// answered (only across a board's restart of its numbering) gives 0.
pub fn lag_ticks(answered_seq: u64, command_state_seq: u64) -> u64 {
    answered_seq.saturating_add(1).saturating_sub(command_state_seq)
}

/// Why a reply carries zero PWM, if it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// The fresh command's PWM, clamped.
    Command,
    /// The fresh command asked for the drivers off.
    Disarmed,
    /// No command, or the newest one is older than the timeout.
    Stale,
}

/// The link's state and counters.
pub struct Link {
    map: HardwareMap,
    limits: Limits,
    decoder: Decoder,
    hello_ok: bool,
    last_seq: Option<u32>,
    seq_gaps: u64,
    duplicates: u64,
    unexpected: u64,
    before_hello: u64,
    commands_sent: u64,
    zeroed_by_timeout: u64,
    next_command_seq: u32,
    /// Send times of recent command sequence numbers, for the round trip.
    sent_ns: [(u32, u64); 256],
    /// Board times of recent state sequence numbers, µs, for the board-clock freshness.
    state_us: [(u64, u64); STATE_RING],
    /// Board time of the newest state, µs.
    board_us: u64,
    last_echo: u32,
    board_status: u32,
    supply_v: f64,
    round_trip: Histogram,
    in_to_out: Histogram,
    /// The lag of every state's answer ([`lag_ticks`]).
    lag: CommandLag,
    /// States the shell's answer wait ran out for ([`Link::answer_waited_out`]).
    answers_waited_out: u64,
}

impl Link {
    pub fn new(map: HardwareMap, limits: Limits) -> Self {
        Self {
            map,
            limits,
            decoder: Decoder::new(),
            hello_ok: false,
            last_seq: None,
            seq_gaps: 0,
            duplicates: 0,
            unexpected: 0,
            before_hello: 0,
            commands_sent: 0,
            zeroed_by_timeout: 0,
            next_command_seq: 1,
            sent_ns: [(0, 0); 256],
            state_us: [(0, 0); STATE_RING],
            board_us: 0,
            last_echo: 0,
            board_status: 0,
            supply_v: 0.0,
            round_trip: Histogram::new(),
            in_to_out: Histogram::new(),
            lag: CommandLag::default(),
            answers_waited_out: 0,
        }
    }

    /// The port was (re)opened: the byte stream restarts, and so does the handshake.
    pub fn restart(&mut self) {
        self.decoder.reset();
        self.hello_ok = false;
        self.last_seq = None;
        // A restarted board numbers its states afresh.
        self.state_us = [(0, 0); STATE_RING];
    }

    /// Whether the board's hello has been accepted since the port opened.
    pub fn hello_ok(&self) -> bool {
        self.hello_ok
    }

    /// This gateway's hello, as a frame into `out`.
    pub fn hello_frame(&mut self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let seq = self.next_command_seq;
        encode(&Frame::Hello(Hello::new(Role::Host, 0)), seq, out)
    }

    /// Feeds bytes read from the port at `now_ns`; `on` gets every decoded frame.
    pub fn feed(&mut self, bytes: &[u8], now_ns: u64, mut on: impl FnMut(&mut Self, Inbound)) {
        // The decoder is taken out so that `on` can borrow the link mutably.
        let mut decoder = core::mem::take(&mut self.decoder);
        decoder.feed(bytes, |frame, seq| {
            let inbound = self.accept(frame, seq, now_ns);
            on(self, inbound);
        });
        self.decoder = decoder;
    }

    fn accept(&mut self, frame: Frame, seq: u32, now_ns: u64) -> Inbound {
        match frame {
            Frame::Hello(hello) => {
                let verdict = hello.check_peer(Role::Board);
                self.hello_ok = verdict.is_ok();
                // Hellos and states share the board's frame counter: a hello is no gap.
                self.last_seq = Some(seq);
                Inbound::Hello { hello, verdict }
            }
            Frame::State(_) if !self.hello_ok => {
                self.before_hello += 1;
                Inbound::BeforeHello
            }
            Frame::State(s) => {
                if let Some(last) = self.last_seq {
                    if seq == last {
                        self.duplicates += 1;
                        return Inbound::Duplicate { seq };
                    }
                    // Wrapping distance; a board restart (seq jumps back) counts as no gap.
                    let ahead = seq.wrapping_sub(last);
                    if ahead < u32::MAX / 2 {
                        self.seq_gaps += u64::from(ahead - 1);
                    }
                }
                self.last_seq = Some(seq);
                self.board_us = s.board_time_us;
                self.state_us[seq as usize % STATE_RING] = (u64::from(seq), s.board_time_us);
                self.board_status = s.status.0;
                self.supply_v = s.supply_v();
                if s.last_command_seq != self.last_echo {
                    self.last_echo = s.last_command_seq;
                    let (sent_seq, sent_at) = self.sent_ns[s.last_command_seq as usize % 256];
                    if sent_seq == s.last_command_seq && sent_at <= now_ns {
                        self.round_trip.record_ns(now_ns - sent_at);
                    }
                }
                let (theta, dtheta) = self.map.to_model(&s.position_rad(), &s.velocity_rad_s());
                Inbound::State(BusState {
                    seq: u64::from(seq),
                    board_time_us: s.board_time_us,
                    theta,
                    dtheta,
                    supply_v: self.supply_v,
                    imu_orientation: s.imu_orientation_rad(),
                    imu_rate: s.imu_rate_rad_s(),
                    imu_accel: s.imu_accel_m_s2(),
                    board_status: s.status.0,
                    last_command_seq: s.last_command_seq,
                    received_ns: now_ns,
                })
            }
            Frame::Command(_) => {
                self.unexpected += 1;
                Inbound::Unexpected
            }
        }
    }

    /// What to send the board in answer to `state` (just received from [`Link::feed`]): the
    /// command frame, written into `out`, its length and why it carries what it does.
    /// `latest` is the newest bus command, if any; `now_ns` the time the frame goes out.
    ///
    /// The frame counts as sent from here: it uses up a command sequence number, records
    /// the frame-in → frame-out latency (`state.received_ns` to `now_ns`) and the answer's lag
    /// in board ticks ([`lag_ticks`] of `state.seq` and the command's `state_seq`; no fresh
    /// command counts as `none`). A shell whose write then fails has lost its port, and the
    /// link restarts with it ([`Link::restart`]).
    pub fn answer(
        &mut self,
        state: &BusState,
        latest: Option<&BusCommand>,
        now_ns: u64,
        out: &mut [u8],
    ) -> Result<(usize, Reply), EncodeError> {
        let (n, why) = self.encode_reply(latest, now_ns, out)?;
        self.sent(Some(state.received_ns), now_ns);
        let lag = match (why, latest) {
            (Reply::Command | Reply::Disarmed, Some(c)) => Some(lag_ticks(state.seq, c.state_seq)),
            _ => None,
        };
        self.lag.count(lag);
        Ok((n, why))
    }

    /// The command frame for `latest` at `now_ns` (not yet counted as sent).
    fn encode_reply(
        &mut self,
        latest: Option<&BusCommand>,
        now_ns: u64,
        out: &mut [u8],
    ) -> Result<(usize, Reply), EncodeError> {
        let fresh = latest.filter(|c| self.is_fresh(c, now_ns));
        let limit =
            pwm_limit(self.limits.i_max, self.limits.r, self.supply_v).min(self.limits.max_pwm);
        let (pwm, flags, why) = match fresh {
            Some(c) if c.is_armed() => {
                let pwm = c.pwm.map(|x| clamp_pwm(x, limit));
                let flags = CommandFlags::ARM.with(CommandFlags::CLEAR_TIMEOUT, c.is_rearm());
                (pwm, flags, Reply::Command)
            }
            Some(_) => ([0.0; MOTORS], CommandFlags::NONE, Reply::Disarmed),
            None => {
                self.zeroed_by_timeout += 1;
                // Stay armed if the last command was: zero PWM holds nothing, but the drivers
                // resume at once when commands come back.
                let armed = latest.is_some_and(|c| c.is_armed());
                (
                    [0.0; MOTORS],
                    if armed { CommandFlags::ARM } else { CommandFlags::NONE },
                    Reply::Stale,
                )
            }
        };
        let raw = self.map.pwm_to_raw(&pwm);
        let seq = self.next_command_seq;
        let n = encode(&Frame::Command(proprio_wire::Command::from_duty(&raw, flags)), seq, out)?;
        Ok((n, why))
    }

    /// Whether `c` may still drive the motors at `now_ns` (the module docs give the rule).
    fn is_fresh(&self, c: &BusCommand, now_ns: u64) -> bool {
        // A command stamped in the future has no age we can trust: stale.
        let Some(host_age) = now_ns.checked_sub(c.computed_ns) else { return false };
        if host_age > self.limits.command_hold_max_ns {
            return false;
        }
        let timeout = self.limits.command_timeout_ns;
        if host_age <= timeout {
            return true;
        }
        let (seq, t_us) = self.state_us[c.state_seq as usize % STATE_RING];
        c.state_seq != 0
            && seq == c.state_seq
            && t_us <= self.board_us
            && (self.board_us - t_us).saturating_mul(1000) <= timeout
    }

    /// The last frame before the gateway lets go of the board, sent at `now_ns`: zero PWM,
    /// drivers off. Counted as sent (as [`Link::answer`]'s frames are), not as a timeout.
    pub fn disarm_frame(&mut self, now_ns: u64, out: &mut [u8]) -> Result<usize, EncodeError> {
        let cmd = proprio_wire::Command::from_duty(&[0.0; MOTORS], CommandFlags::NONE);
        let n = encode(&Frame::Command(cmd), self.next_command_seq, out)?;
        self.sent(None, now_ns);
        Ok(n)
    }

    /// A command frame goes out at `now_ns`; `state_received_ns` is the arrival of the state
    /// it answers, if it answers one, for the frame-in → frame-out latency.
    fn sent(&mut self, state_received_ns: Option<u64>, now_ns: u64) {
        let seq = self.next_command_seq;
        self.sent_ns[seq as usize % 256] = (seq, now_ns);
        self.next_command_seq = seq.wrapping_add(1).max(1);
        self.commands_sent += 1;
        if let Some(rx) = state_received_ns {
            self.in_to_out.record_ns(now_ns.saturating_sub(rx));
        }
    }

    /// The shell waited for the command computed from the state it answers next and the wait
    /// ran out (`--answer-wait-us`): counted in `LinkHealth::answers_waited_out`.
    pub fn answer_waited_out(&mut self) {
        self.answers_waited_out += 1;
    }

    /// The link's counters and latencies.
    pub fn health(&self, port_open: bool) -> LinkHealth {
        let d = self.decoder.stats();
        LinkHealth {
            frames_ok: d.frames_ok,
            crc_errors: d.crc_errors,
            malformed: d.malformed,
            oversize: d.oversize,
            unknown_kind: d.unknown_kind,
            resyncs: d.resyncs,
            seq_gaps: self.seq_gaps,
            duplicates: self.duplicates,
            commands_sent: self.commands_sent,
            commands_zeroed_by_timeout: self.zeroed_by_timeout,
            board_status: self.board_status,
            port_open: u8::from(port_open),
            round_trip_us: self.round_trip.stats(),
            frame_in_to_out_us: self.in_to_out.stats(),
            answers_waited_out: self.answers_waited_out,
            command_lag: self.lag,
        }
    }

    /// Frames dropped for arriving before the handshake, and frames of a kind the board never
    /// sends.
    pub fn dropped(&self) -> (u64, u64) {
        (self.before_hello, self.unexpected)
    }

    /// Bytes the decoder discarded.
    pub fn bytes_discarded(&self) -> u64 {
        self.decoder.stats().bytes_discarded
    }
}
