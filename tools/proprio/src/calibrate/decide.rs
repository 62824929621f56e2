//! The functional core of `proprio calibrate`: the pulse sequence, and the verdicts drawn from
//! the encoders. No I/O, no clock: the shell hands in every state the board sends (its raw
//! encoder readings, its own clock and its status) and sends back the [`Drive`] it is given.
//!
//! **Sequence** (all times are the board's clock, so a stalled host does not stretch a pulse):
//! 1. *Initial rest*, [`Settings::initial_rest_ms`], drivers off: the raw readings averaged over
//!    its second half are the rest pose, from which the zero offsets are measured.
//! 2. Per channel 0 to 7 in turn: *rest* ([`Settings::rest_ms`], drivers off; its second half
//!    averaged is the baseline of this pulse), *push* (armed, `+pwm` on this channel only, for
//!    `pulse_ms`), *coast* ([`COAST_MS`], armed, zero PWM: the actuation delay and the rotor's
//!    momentum carry the motion on), *return* (`−pwm` for `pulse_ms`, bringing the leg back
//!    near where it was), then drivers off again. The largest excursion of every channel from
//!    its baseline over push and coast is the pulse's response, judged by [`judge`].
//! 3. The first motor that turns the wrong way, not at all or moves another channel's encoder
//!    ends the sequence there (after its return): nothing more is driven.
//!
//! **Direction.** robot.toml maps `raw_pwm = direction·pwm` and `raw = direction·θ + offset`
//! (docs/model.md §Frames and angles), so on a board wired as the map says a positive raw PWM
//! turns the motor toward positive model angle and its raw encoder *up*, whatever the
//! direction: a raw reading that goes down under a positive raw PWM means the motor's leads
//! (or its encoder) are reversed relative to the map. A map whose `direction` is wrong for a
//! motor wired consistently shows instead as a zero offset off by `2·θ_ref` (at a rest pose
//! away from zero) and as a leg that moves the wrong way under the PD loop.
//!
//! **Zero offset.** robot.toml's `offset` is the raw reading at model angle zero
//! (`θ = direction·(raw − offset)`). With the legs at rest in a known pose `θ_ref` (by default
//! model zero itself: each leg hanging straight down, fully extended, both upper links along
//! the downward vertical), the measured offset is `raw_rest − direction·θ_ref`, and it is
//! compared with the map's modulo 2π (an encoder that counts whole turns differently is the
//! same zero).

use serde::Serialize;
use std::f64::consts::{PI, TAU};

/// Board channels (and motors).
pub const CHANNELS: usize = 8;

/// Largest `--pwm` allowed: at 16 V and robot.toml's 0.18 Ω that is 18 A, 1.7 N·m at the
/// motor at stall — enough to swing a free leg through a large angle in 50 ms, and so the most
/// a bring-up test should ever need (the default, [`DEFAULT_PWM`], turns a free simulated leg
/// about 0.2 rad).
pub const MAX_PULSE_PWM: f64 = 0.2;
/// Smallest `--pwm`: below this a motor's static friction (robot.toml's tau_s, 0.056 N·m, is
/// reached at about 0.007 PWM at 16 V) may hold it, and the verdict would be "not moving".
pub const MIN_PULSE_PWM: f64 = 0.01;
/// Default `--pwm`.
pub const DEFAULT_PWM: f64 = 0.05;
/// Allowed `--pulse-ms`, ms.
pub const PULSE_MS: std::ops::RangeInclusive<u32> = 10..=200;
/// Default `--pulse-ms`.
pub const DEFAULT_PULSE_MS: u32 = 50;
/// Armed with zero PWM after the push, ms: the actuation delay (robot.toml's 3 ms) and the
/// rotor's momentum carry the motion on after the PWM stops, and the peak is read then.
pub const COAST_MS: u32 = 20;

/// A channel whose encoder moved less than this during a pulse did not turn, rad. 0.02 rad is
/// about 50 counts of a 14-bit encoder and 200 times the simulated encoder noise, yet a tenth
/// of what the default pulse turns a free simulated leg (0.2 rad): a leg that moves less is stuck, loose or
/// unpowered, not merely slow.
pub const MIN_MOTION_RAD: f64 = 0.02;
/// A measured zero offset within this of robot.toml's is the map's, rad. 0.05 rad (3°) is
/// within what a leg hung or set by hand reaches reliably, and moves the toe 1.5 cm at full
/// reach; the encoders resolve it 100 times over.
pub const OFFSET_TOLERANCE_RAD: f64 = 0.05;

/// What robot.toml says about one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Expected {
    pub channel: usize,
    pub leg: usize,
    /// `"theta0"` or `"theta1"`.
    pub joint: &'static str,
    /// +1 or −1.
    pub direction: i8,
    /// Raw reading at model angle zero, rad.
    pub offset: f64,
    /// Model angle of this joint at the rest pose, rad.
    pub rest_theta: f64,
}

/// The pulse sequence's settings (flags, range-checked by the shell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Pulse PWM, raw, [`MIN_PULSE_PWM`] to [`MAX_PULSE_PWM`].
    pub pwm: f64,
    pub pulse_ms: u32,
    /// The first rest, ms.
    pub initial_rest_ms: u32,
    /// The rest before each pulse, ms.
    pub rest_ms: u32,
}

impl Settings {
    pub fn new(pwm: f64, pulse_ms: u32) -> Self {
        Self { pwm, pulse_ms, initial_rest_ms: 500, rest_ms: 300 }
    }

    /// Board time the whole sequence takes when every motor passes, ms.
    pub fn total_ms(&self) -> u32 {
        self.initial_rest_ms + CHANNELS as u32 * (self.rest_ms + 2 * self.pulse_ms + COAST_MS)
    }
}

/// One state from the board.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub board_time_us: u64,
    /// Raw encoder readings by channel, rad.
    pub raw: [f64; CHANNELS],
    /// The drivers are on.
    pub armed: bool,
    /// The board's watchdog timeout is latched.
    pub latched: bool,
}

/// What to send in answer to a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Raw PWM by channel.
    pub pwm: [f64; CHANNELS],
    pub arm: bool,
    /// Clear a latched watchdog timeout (with `arm`).
    pub rearm: bool,
}

impl Drive {
    /// Zero PWM, drivers off.
    pub const OFF: Drive = Drive { pwm: [0.0; CHANNELS], arm: false, rearm: false };
}

/// How one motor answered its pulse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Verdict {
    /// Its own encoder moved most, the way the map says.
    Ok,
    /// No encoder moved [`MIN_MOTION_RAD`]; `moved_rad` is its own encoder's excursion.
    NotMoving { moved_rad: f64 },
    /// Its own encoder moved most, against the PWM.
    WrongDirection { moved_rad: f64 },
    /// Another channel's encoder moved most: the two motors' leads are swapped (or the
    /// encoders are).
    WrongMotor { moved_channel: usize, moved_rad: f64, own_rad: f64 },
}

impl Verdict {
    pub fn passed(&self) -> bool {
        matches!(self, Verdict::Ok)
    }
}

/// The verdict on the pulse of `channel` with raw PWM `pwm` (non-zero), from the largest
/// signed excursion of every channel's encoder during it.
pub fn judge(channel: usize, pwm: f64, excursion: &[f64; CHANNELS]) -> Verdict {
    // The channel that moved most; a NaN (not from a decoded frame, but data from outside all
    // the same) never wins.
    let mut most = channel;
    for (j, x) in excursion.iter().enumerate() {
        if x.abs() > excursion[most].abs() || excursion[most].is_nan() {
            most = j;
        }
    }
    let own = excursion[channel];
    let top = excursion[most];
    if top.is_nan() || top.abs() < MIN_MOTION_RAD {
        return Verdict::NotMoving { moved_rad: own };
    }
    if most != channel {
        return Verdict::WrongMotor { moved_channel: most, moved_rad: top, own_rad: own };
    }
    if own.signum() != pwm.signum() {
        return Verdict::WrongDirection { moved_rad: own };
    }
    Verdict::Ok
}

/// `x` wrapped into (−π, π].
pub fn wrap(x: f64) -> f64 {
    let y = x.rem_euclid(TAU);
    if y > PI {
        y - TAU
    } else {
        y
    }
}

/// One channel's zero offset, measured at the rest pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OffsetCheck {
    /// Mean raw reading at rest, rad.
    pub rest_raw: f64,
    /// `rest_raw − direction·rest_theta`, taken to the turn nearest robot.toml's offset, rad.
    pub measured: f64,
    /// robot.toml's offset, rad.
    pub map: f64,
    /// `measured − map`, rad, in (−π, π].
    pub error: f64,
    /// `|error| <= OFFSET_TOLERANCE_RAD`.
    pub ok: bool,
}

/// The zero offset of `e`'s channel from its mean raw reading at rest.
pub fn offset(e: &Expected, rest_raw: f64) -> OffsetCheck {
    let raw_zero = rest_raw - f64::from(e.direction) * e.rest_theta;
    let error = wrap(raw_zero - e.offset);
    OffsetCheck {
        rest_raw,
        measured: e.offset + error,
        map: e.offset,
        error,
        ok: error.abs() <= OFFSET_TOLERANCE_RAD,
    }
}

/// One motor's result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotorResult {
    pub expected: Expected,
    pub offset: OffsetCheck,
    /// `None`: not pulsed (the sequence stopped at an earlier motor).
    pub pulse: Option<PulseResult>,
}

/// One pulse's response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PulseResult {
    pub pwm: f64,
    /// Largest signed excursion of each channel's encoder from its baseline, rad.
    pub excursion: [f64; CHANNELS],
    #[serde(flatten)]
    pub verdict: Verdict,
}

/// Why the sequence could not judge the motors.
#[derive(Debug, Clone, PartialEq)]
pub enum Abort {
    /// The board's watchdog latched during a pulse (the host stopped answering for longer
    /// than the board's timeout): the pulse was cut short.
    WatchdogTripped { channel: usize },
    /// The board never reported its drivers on during a pulse.
    NeverArmed { channel: usize },
    /// A reading that is not a finite number.
    BadReading { channel: usize },
}

/// The end of the sequence.
#[derive(Debug, Clone, PartialEq)]
pub enum Finished {
    /// Every motor pulsed, or the sequence stopped at the first that failed
    /// ([`Outcome::first_failure`]).
    Judged(Outcome),
    Aborted(Abort),
}

/// Every motor's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    pub motors: Vec<MotorResult>,
}

impl Outcome {
    /// The first motor whose pulse failed: the sequence stopped there.
    pub fn first_failure(&self) -> Option<&MotorResult> {
        self.motors.iter().find(|m| m.pulse.is_some_and(|p| !p.verdict.passed()))
    }

    /// Motors whose zero offset is not robot.toml's.
    pub fn offset_failures(&self) -> impl Iterator<Item = &MotorResult> {
        self.motors.iter().filter(|m| !m.offset.ok)
    }

    /// Every motor pulsed and passed, every offset is the map's.
    pub fn passed(&self) -> bool {
        self.motors.iter().all(|m| m.offset.ok && m.pulse.is_some_and(|p| p.verdict.passed()))
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    InitialRest,
    Rest,
    Push,
    Coast,
    Return,
}

/// Mean of samples.
#[derive(Debug, Clone, Copy, Default)]
struct Mean {
    sum: [f64; CHANNELS],
    n: u32,
}

impl Mean {
    fn add(&mut self, x: &[f64; CHANNELS]) {
        for (s, v) in self.sum.iter_mut().zip(x) {
            *s += v;
        }
        self.n += 1;
    }

    fn get(&self) -> Option<[f64; CHANNELS]> {
        (self.n > 0).then(|| self.sum.map(|s| s / f64::from(self.n)))
    }
}

/// The pulse sequence as a state machine: [`Sequencer::step`] once per board state.
#[derive(Debug, Clone)]
pub struct Sequencer {
    settings: Settings,
    expected: [Expected; CHANNELS],
    phase: Phase,
    channel: usize,
    /// Board time the phase began, µs (`None` until its first sample).
    phase_start_us: Option<u64>,
    rest_mean: Mean,
    /// The rest pose (initial rest), raw.
    rest_pose: Option<[f64; CHANNELS]>,
    /// This pulse's baseline, raw.
    baseline: [f64; CHANNELS],
    excursion: [f64; CHANNELS],
    armed_seen: bool,
    results: Vec<Option<PulseResult>>,
}

impl Sequencer {
    pub fn new(settings: Settings, expected: [Expected; CHANNELS]) -> Self {
        Self {
            settings,
            expected,
            phase: Phase::InitialRest,
            channel: 0,
            phase_start_us: None,
            rest_mean: Mean::default(),
            rest_pose: None,
            baseline: [0.0; CHANNELS],
            excursion: [0.0; CHANNELS],
            armed_seen: false,
            results: vec![None; CHANNELS],
        }
    }

    /// The channel being pulsed (or about to be).
    pub fn channel(&self) -> usize {
        self.channel
    }

    /// The channel being driven, from the start of its push to the end of its return pulse.
    pub fn pulsing(&self) -> Option<usize> {
        matches!(self.phase, Phase::Push | Phase::Coast | Phase::Return).then_some(self.channel)
    }

    /// Takes the next board state; returns what to send, or the end of the sequence (after
    /// which the shell sends only [`Drive::OFF`]).
    pub fn step(&mut self, s: &Sample) -> Result<Drive, Finished> {
        if let Some(bad) = s.raw.iter().position(|x| !x.is_finite()) {
            return Err(Finished::Aborted(Abort::BadReading { channel: bad }));
        }
        let start = *self.phase_start_us.get_or_insert(s.board_time_us);
        let elapsed_ms = s.board_time_us.saturating_sub(start) / 1000;
        let st = self.settings;
        match self.phase {
            Phase::InitialRest | Phase::Rest => {
                let len =
                    if self.phase == Phase::InitialRest { st.initial_rest_ms } else { st.rest_ms };
                // The first half lets the last pulse's leg come to rest; the second is averaged.
                if elapsed_ms >= u64::from(len / 2) {
                    self.rest_mean.add(&s.raw);
                }
                if elapsed_ms < u64::from(len) {
                    return Ok(Drive::OFF);
                }
                let mean = self.rest_mean.get().unwrap_or(s.raw);
                self.rest_mean = Mean::default();
                if self.phase == Phase::InitialRest {
                    self.rest_pose = Some(mean);
                }
                self.baseline = mean;
                self.excursion = [0.0; CHANNELS];
                self.armed_seen = false;
                self.enter(Phase::Push, s);
                Ok(self.push(st.pwm))
            }
            Phase::Push | Phase::Coast => {
                self.track(s)?;
                let end = if self.phase == Phase::Push { st.pulse_ms } else { COAST_MS };
                if elapsed_ms < u64::from(end) {
                    return Ok(self.push(if self.phase == Phase::Push { st.pwm } else { 0.0 }));
                }
                if self.phase == Phase::Push {
                    self.enter(Phase::Coast, s);
                    return Ok(self.push(0.0));
                }
                if !self.armed_seen {
                    return Err(Finished::Aborted(Abort::NeverArmed { channel: self.channel }));
                }
                self.enter(Phase::Return, s);
                Ok(self.push(-st.pwm))
            }
            Phase::Return => {
                if elapsed_ms < u64::from(st.pulse_ms) {
                    return Ok(self.push(-st.pwm));
                }
                let verdict = judge(self.channel, st.pwm, &self.excursion);
                self.results[self.channel] =
                    Some(PulseResult { pwm: st.pwm, excursion: self.excursion, verdict });
                if !verdict.passed() || self.channel + 1 == CHANNELS {
                    return Err(Finished::Judged(self.outcome()));
                }
                self.channel += 1;
                self.enter(Phase::Rest, s);
                Ok(Drive::OFF)
            }
        }
    }

    fn enter(&mut self, phase: Phase, s: &Sample) {
        self.phase = phase;
        self.phase_start_us = Some(s.board_time_us);
    }

    /// Armed, `pwm` on the current channel; the watchdog latch is cleared until the board
    /// first reports the drivers on in this pulse (a latch after that is a fault, see
    /// [`Self::track`]).
    fn push(&self, pwm: f64) -> Drive {
        let mut d = Drive { pwm: [0.0; CHANNELS], arm: true, rearm: !self.armed_seen };
        d.pwm[self.channel] = pwm;
        d
    }

    /// Records the excursions of a push or coast sample.
    fn track(&mut self, s: &Sample) -> Result<(), Finished> {
        if s.armed {
            self.armed_seen = true;
        } else if self.armed_seen && s.latched {
            return Err(Finished::Aborted(Abort::WatchdogTripped { channel: self.channel }));
        }
        for j in 0..CHANNELS {
            let d = wrap(s.raw[j] - self.baseline[j]);
            if d.abs() > self.excursion[j].abs() {
                self.excursion[j] = d;
            }
        }
        Ok(())
    }

    fn outcome(&self) -> Outcome {
        let rest = self.rest_pose.unwrap_or(self.baseline);
        Outcome {
            motors: self
                .expected
                .iter()
                .map(|e| MotorResult {
                    expected: *e,
                    offset: offset(e, rest[e.channel]),
                    pulse: self.results[e.channel],
                })
                .collect(),
        }
    }
}

/// The `[[motor_map]]` entries of robot.toml as measured: channel, leg, joint and direction
/// as verified, and the measured offsets.
pub fn fragment(outcome: &Outcome) -> String {
    let mut s = String::from(
        "# [[motor_map]] as measured by `proprio calibrate`: replace robot.toml's entries with\n\
         # these. channel, leg, joint and direction are robot.toml's, checked by the pulses;\n\
         # offset is the raw reading at model angle zero, measured at the rest pose.\n",
    );
    for m in &outcome.motors {
        let e = &m.expected;
        let verified = match m.pulse {
            Some(PulseResult { verdict: Verdict::Ok, excursion, .. }) => {
                format!("pulse moved it {:+.3} rad", excursion[e.channel])
            }
            Some(_) => "pulse FAILED: fix the wiring first".into(),
            None => "not pulsed".into(),
        };
        s.push_str(&format!(
            "\n[[motor_map]]  # {verified}; offset {:+.4} rad from robot.toml's\n\
             channel = {}\nleg = {}\njoint = \"{}\"\ndirection = {}\noffset = {:.4}\n",
            m.offset.error, e.channel, e.leg, e.joint, e.direction, m.offset.measured
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn expected() -> [Expected; CHANNELS] {
        std::array::from_fn(|c| Expected {
            channel: c,
            leg: c / 2,
            joint: if c % 2 == 0 { "theta0" } else { "theta1" },
            direction: if (c / 2) % 2 == 0 { 1 } else { -1 },
            offset: 0.0,
            rest_theta: 0.0,
        })
    }

    fn moved(pairs: &[(usize, f64)]) -> [f64; CHANNELS] {
        let mut x = [0.0; CHANNELS];
        for &(j, v) in pairs {
            x[j] = v;
        }
        x
    }

    #[test]
    fn own_encoder_up_under_positive_pwm_passes() {
        assert_eq!(judge(3, 0.05, &moved(&[(3, 0.1), (2, -0.03)])), Verdict::Ok);
        // A negative pulse turns it down.
        assert_eq!(judge(3, -0.05, &moved(&[(3, -0.1)])), Verdict::Ok);
    }

    #[test]
    fn against_the_pwm_is_the_wrong_direction() {
        assert_eq!(
            judge(2, 0.05, &moved(&[(2, -0.08), (3, 0.01)])),
            Verdict::WrongDirection { moved_rad: -0.08 }
        );
    }

    #[test]
    fn below_the_threshold_everywhere_is_not_moving() {
        let v = judge(5, 0.05, &moved(&[(5, 0.019), (4, -0.01)]));
        assert_eq!(v, Verdict::NotMoving { moved_rad: 0.019 });
        assert_eq!(judge(0, 0.05, &[0.0; CHANNELS]), Verdict::NotMoving { moved_rad: 0.0 });
        let nan = judge(0, 0.05, &[f64::NAN; CHANNELS]);
        assert!(matches!(nan, Verdict::NotMoving { .. }), "{nan:?}");
    }

    #[test]
    fn another_encoder_moving_most_is_the_wrong_motor() {
        // Channel 4's PWM drives channel 5's motor; 4 moves a little through the linkage.
        assert_eq!(
            judge(4, 0.05, &moved(&[(4, -0.03), (5, 0.1)])),
            Verdict::WrongMotor { moved_channel: 5, moved_rad: 0.1, own_rad: -0.03 }
        );
        // Also when its own encoder is still and the other moved backwards.
        let v = judge(0, 0.05, &moved(&[(6, -0.2)]));
        assert_eq!(v, Verdict::WrongMotor { moved_channel: 6, moved_rad: -0.2, own_rad: 0.0 });
    }

    #[test]
    fn offsets_are_the_rest_reading_less_the_rest_angle() {
        let mut e = expected()[2];
        e.offset = 0.5;
        e.rest_theta = 0.2;
        // direction −1: raw = −θ + offset = 0.3 at the rest pose.
        let c = offset(&e, 0.3);
        assert!((c.measured - 0.5).abs() < 1e-12 && c.error.abs() < 1e-12 && c.ok, "{c:?}");
        let c = offset(&e, 0.6);
        assert!((c.error - 0.3).abs() < 1e-12 && !c.ok, "{c:?}");
        // A whole turn away is the same zero.
        let c = offset(&e, 0.3 + TAU);
        assert!(c.error.abs() < 1e-9 && c.ok && (c.measured - 0.5).abs() < 1e-9, "{c:?}");
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-12);
    }

    /// A plant for the sequencer: channel `c`'s encoder follows the PWM of `wired[c]`, times
    /// `gain[c]`, integrated (20 rad/s per unit PWM), plus `offset[c]`.
    fn run(wired: [usize; CHANNELS], gain: [f64; CHANNELS], offset: [f64; CHANNELS]) -> Finished {
        let mut seq = Sequencer::new(Settings::new(DEFAULT_PWM, DEFAULT_PULSE_MS), expected());
        let mut angle = [0.0; CHANNELS];
        let mut armed = false;
        for k in 0..100_000u64 {
            let raw = std::array::from_fn(|c| angle[c] + offset[c]);
            let s = Sample { board_time_us: k * 1000, raw, armed, latched: false };
            match seq.step(&s) {
                Ok(d) => {
                    armed = d.arm;
                    for c in 0..CHANNELS {
                        angle[c] += 20.0 * gain[c] * d.pwm[wired[c]] * 1e-3;
                    }
                }
                Err(f) => return f,
            }
        }
        panic!("the sequence did not end");
    }

    const NOMINAL: [usize; CHANNELS] = [0, 1, 2, 3, 4, 5, 6, 7];

    #[test]
    fn a_correct_board_passes_every_motor() {
        let Finished::Judged(o) = run(NOMINAL, [1.0; CHANNELS], [0.0; CHANNELS]) else { panic!() };
        assert!(o.passed(), "{o:?}");
        assert_eq!(o.motors.len(), CHANNELS);
        let f = fragment(&o);
        assert_eq!(f.matches("[[motor_map]]").count(), CHANNELS + 1, "{f}");
        assert!(f.contains("channel = 7\nleg = 3\njoint = \"theta1\"\ndirection = -1\n"), "{f}");
    }

    #[test]
    fn the_sequence_stops_at_the_first_bad_motor() {
        let mut gain = [1.0; CHANNELS];
        gain[2] = -1.0;
        let Finished::Judged(o) = run(NOMINAL, gain, [0.0; CHANNELS]) else { panic!() };
        let bad = o.first_failure().unwrap();
        assert_eq!(bad.expected.channel, 2);
        assert!(matches!(bad.pulse.unwrap().verdict, Verdict::WrongDirection { .. }));
        assert!(o.motors[3..].iter().all(|m| m.pulse.is_none()));

        let mut wired = NOMINAL;
        wired.swap(4, 5);
        let Finished::Judged(o) = run(wired, [1.0; CHANNELS], [0.0; CHANNELS]) else { panic!() };
        let bad = o.first_failure().unwrap();
        assert_eq!(bad.expected.channel, 4);
        assert!(matches!(bad.pulse.unwrap().verdict, Verdict::WrongMotor { moved_channel: 5, .. }));

        let mut gain = [1.0; CHANNELS];
        gain[6] = 0.0;
        let Finished::Judged(o) = run(NOMINAL, gain, [0.0; CHANNELS]) else { panic!() };
        assert!(matches!(
            o.first_failure().unwrap().pulse.unwrap().verdict,
            Verdict::NotMoving { .. }
        ));
    }

    #[test]
    fn an_offset_encoder_is_named_and_measured() {
        let mut offset = [0.0; CHANNELS];
        offset[3] = 0.3;
        let Finished::Judged(o) = run(NOMINAL, [1.0; CHANNELS], offset) else { panic!() };
        assert!(o.first_failure().is_none());
        let bad: Vec<usize> = o.offset_failures().map(|m| m.expected.channel).collect();
        assert_eq!(bad, vec![3]);
        assert!((o.motors[3].offset.measured - 0.3).abs() < 1e-9);
        assert!(fragment(&o).contains("offset = 0.3000"));
    }

    #[test]
    fn a_latch_during_the_pulse_aborts() {
        let mut seq = Sequencer::new(Settings::new(DEFAULT_PWM, DEFAULT_PULSE_MS), expected());
        let mut k = 0u64;
        let mut sample = |armed, latched| {
            k += 1;
            Sample { board_time_us: k * 1000, raw: [0.0; CHANNELS], armed, latched }
        };
        assert_eq!(seq.pulsing(), None);
        while seq.step(&sample(false, true)) == Ok(Drive::OFF) {}
        assert_eq!(seq.pulsing(), Some(0));
        assert!(seq.step(&sample(true, false)).is_ok());
        assert_eq!(
            seq.step(&sample(false, true)),
            Err(Finished::Aborted(Abort::WatchdogTripped { channel: 0 }))
        );
        let bad =
            Sample { board_time_us: 0, raw: [f64::NAN; CHANNELS], armed: false, latched: false };
        assert_eq!(seq.step(&bad), Err(Finished::Aborted(Abort::BadReading { channel: 0 })));
    }
}
