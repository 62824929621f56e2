//! The identification data: per leg, at the board's 1 kHz, the PWM that entered the board's
//! delay line, the supply voltage and the measured θ, θ̇ — rebuilt from the bus payloads a
//! recording holds (`State` and `Command`).
//!
//! **Which PWM.** A `Command` records the state it was computed from (`state_seq`). In the
//! runtime the command computed from state k reaches the board's delay line at the tick of
//! state k + 1: the gateway answers state k with it (it waits for it, `bus.answer_wait_us`),
//! and the board applies what arrived at its next tick. Answering at once instead, with the
//! newest command on the bus, the gateway sends it with state k + 1 and it arrives at k + 2.
//! So the input at the tick of state j is the command of state `j − link_lag_ticks`
//! ([`DataOptions::link_lag_ticks`]: the lag the recording's gateway measured, its link
//! health's `command_lag`) — and the delay a fit then finds is the board's own actuation
//! delay, not the whole loop's. On its
//! way the gateway clamps the PWM to `min(max_pwm, I_max·R/V)` (R nominal, V of the newest
//! state, j − 1) and the wire quantises it to 1/32767; a board that is not armed (status bit)
//! applies zero. All three are replayed here, so the input is what the board really took in.
//!
//! **Gaps.** The data fall into gap-free segments: a missing state sequence number starts a
//! new segment, and a tick whose command is missing (or whose state's status is unknown) has
//! no input, so no prediction window of the cost or sample of the linear stage uses it.

use proprio_bus::{leg_pair, Command, State};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_model::Vec2;
use proprio_wire::fixed::{duty_to_pwm, pwm_to_duty};
use proprio_wire::Status;
use std::collections::HashMap;

/// What the gateway did to a command on its way to the board.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GatewayClamp {
    /// Hard cap on |PWM|.
    pub max_pwm: f64,
    /// Driver current limit, A, and the nominal armature resistance, Ω: |PWM| ≤ I_max·R/V.
    pub i_max: f64,
    pub r: f64,
}

/// How to rebuild the board's input from the recorded commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataOptions {
    /// Ticks from the state a command was computed from to the tick the board's delay line
    /// takes it in: 1 in the runtime, 2 with a gateway that answers at once (see the module
    /// docs).
    pub link_lag_ticks: usize,
    pub clamp: GatewayClamp,
}

/// One leg over one gap-free segment, a sample per board tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LegSeries {
    /// Measured motor angles at each tick's state, rad.
    pub theta: Vec<Vec2>,
    /// Measured motor rates, rad/s.
    pub dtheta: Vec<Vec2>,
    /// PWM that entered the board's delay line at each tick (before the board's delay), or
    /// `None` where it is not known.
    pub pwm_in: Vec<Option<Vec2>>,
}

/// A gap-free run of consecutive states.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Segment {
    /// Sequence number of the first state.
    pub first_seq: u64,
    /// Supply voltage at each tick, V.
    pub voltage: Vec<f64>,
    /// Body pitch at each tick from the IMU, rad (nose-up positive): gravity's direction in
    /// the leg frame.
    pub pitch: Vec<f64>,
    pub legs: [LegSeries; 4],
}

impl Segment {
    pub fn len(&self) -> usize {
        self.voltage.len()
    }

    pub fn is_empty(&self) -> bool {
        self.voltage.is_empty()
    }
}

/// Everything a fit uses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    pub segments: Vec<Segment>,
    /// States missing between the first and the last (sequence gaps).
    pub missing_states: u64,
    /// States for which the input command was missing.
    pub missing_commands: u64,
}

impl Dataset {
    /// Rebuilds the board's input from `states` and `commands` (each in any order; duplicates
    /// ignored).
    pub fn from_bus(states: &[State], commands: &[Command], opts: &DataOptions) -> Self {
        let mut states: Vec<&State> = states.iter().collect();
        states.sort_by_key(|s| s.seq);
        states.dedup_by_key(|s| s.seq);
        let by_state: HashMap<u64, &Command> = commands.iter().map(|c| (c.state_seq, c)).collect();
        let volt: HashMap<u64, f64> = states.iter().map(|s| (s.seq, s.supply_v)).collect();

        let mut out = Dataset::default();
        let mut seg: Option<Segment> = None;
        let mut last_seq: Option<u64> = None;
        for s in states {
            if let Some(prev) = last_seq {
                if s.seq != prev + 1 {
                    out.missing_states += s.seq - prev - 1;
                    out.segments.extend(seg.take());
                }
            }
            last_seq = Some(s.seq);
            let seg = seg.get_or_insert_with(|| Segment { first_seq: s.seq, ..Segment::default() });
            let input = input_at(s, &by_state, &volt, opts);
            if input.is_none() {
                out.missing_commands += 1;
            }
            seg.voltage.push(s.supply_v);
            seg.pitch.push(s.imu_orientation[1]);
            for (leg, series) in seg.legs.iter_mut().enumerate() {
                series.theta.push(Vec2::from(s.leg(leg).theta));
                series.dtheta.push(Vec2::from(s.leg(leg).dtheta));
                series.pwm_in.push(input.map(|u| Vec2::from(leg_pair(&u, leg))));
            }
        }
        out.segments.extend(seg);
        out
    }

    /// Samples in all segments.
    pub fn samples(&self) -> usize {
        self.segments.iter().map(Segment::len).sum()
    }
}

/// The PWM (model order) that entered the board's delay line at the tick of state `s`.
fn input_at(
    s: &State,
    by_state: &HashMap<u64, &Command>,
    volt: &HashMap<u64, f64>,
    opts: &DataOptions,
) -> Option<[f64; 8]> {
    let status = Status(s.board_status);
    if !status.driving() {
        return Some([0.0; 8]);
    }
    let lag = opts.link_lag_ticks as u64;
    let cmd = by_state.get(&s.seq.checked_sub(lag)?)?;
    if !cmd.is_armed() {
        return Some([0.0; 8]);
    }
    // The gateway clamps with the supply of the state it answers, the one before this tick.
    let v = s.seq.checked_sub(1).and_then(|k| volt.get(&k)).copied().unwrap_or(s.supply_v);
    let c = opts.clamp;
    let limit = pwm_limit(c.i_max, c.r, v).min(c.max_pwm);
    Some(cmd.pwm.map(|x| pwm_to_duty(duty_to_pwm(clamp_pwm(x, limit)))))
}

/// What to do with a recording whose recorder dropped `dropped` messages (`states` of them
/// states, `commands` commands): nothing if none; refuse unless `allow_gaps`; with it, a loud
/// warning — the fit then uses only the gap-free segments ([`Dataset::from_bus`] splits at
/// every missing state and leaves out ticks without their command).
pub fn recording_gaps(
    source: &str,
    dropped: u64,
    states: u64,
    commands: u64,
    allow_gaps: bool,
) -> Result<Option<String>, crate::SysidError> {
    if dropped == 0 {
        return Ok(None);
    }
    let what = format!(
        "{source}: the recorder dropped {dropped} messages ({states} states, {commands} commands)"
    );
    if allow_gaps {
        Ok(Some(format!("WARNING: {what}; fitting only the gap-free segments")))
    } else {
        Err(crate::SysidError::Incomplete(format!(
            "{what}; refusing to fit an incomplete recording (--allow-gaps fits only its \
             gap-free segments)"
        )))
    }
}
