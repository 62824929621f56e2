//! The messages the behavior and the observer exchange (docs/design.md §Processes): what the
//! behavior is doing, so that the observer knows what to expect ([`BehaviorStatus`], topic
//! `behavior`), and what the observer saw ([`Residuals`] with the latest [`Detection`], topic
//! `residuals`). Same rules as [`crate::payload`]: `#[repr(C)]`, plain data, explicit type names,
//! `u8` codes and flags.
//!
//! Per-leg arrays are indexed by leg (0 FL, 1 FR, 2 RL, 3 RR), per-motor arrays by
//! [`crate::motor_index`], model frame.

use crate::payload::{NUM_LEGS, NUM_MOTORS};
use iceoryx2::prelude::ZeroCopySend;

/// The behavior's state machine (paper III), as carried in [`BehaviorStatus::mode`]. Its JSON
/// form (reports, `summary.json`) is the snake-case name: `"stand"`, `"trot"`,
/// `"bound_front"`, `"bound_rear"`, `"recover"`, `"tread_trot"`, `"exit"`, `"done"`, `"refused"`.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Standing, PD hold.
    Stand = 0,
    /// Trotting on the floor towards the stairs (III.A).
    Trot = 1,
    /// Front pair bounding up (III.B).
    BoundFront = 2,
    /// Rear pair bounding up (III.B).
    BoundRear = 3,
    /// Stepping over an obstacle (III.C).
    Recover = 4,
    /// Trotting on a tread to line up with the next riser (III.D).
    TreadTrot = 5,
    /// Leaving the stairs: level pitch after a bound (III.E).
    Exit = 6,
    /// Finished, standing at the top.
    Done = 7,
    /// Standing in front of a step it cannot climb (a riser the front bound could not get
    /// onto, or one felt higher than the legs reach), not trying again.
    Refused = 8,
}

impl Mode {
    /// The mode of code `code`, if it is one.
    pub const fn from_code(code: u8) -> Option<Mode> {
        Some(match code {
            0 => Mode::Stand,
            1 => Mode::Trot,
            2 => Mode::BoundFront,
            3 => Mode::BoundRear,
            4 => Mode::Recover,
            5 => Mode::TreadTrot,
            6 => Mode::Exit,
            7 => Mode::Done,
            8 => Mode::Refused,
            _ => return None,
        })
    }

    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The snake-case name, as reports and `summary.json` write it.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Stand => "stand",
            Mode::Trot => "trot",
            Mode::BoundFront => "bound_front",
            Mode::BoundRear => "bound_rear",
            Mode::Recover => "recover",
            Mode::TreadTrot => "tread_trot",
            Mode::Exit => "exit",
            Mode::Done => "done",
            Mode::Refused => "refused",
        }
    }

    /// A mode the behavior never leaves: a run or a case ends when it reports one.
    pub const fn is_final(self) -> bool {
        matches!(self, Mode::Done | Mode::Refused)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// The gait whose targets the legs follow, as carried in [`BehaviorStatus::gait`].
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GaitId {
    /// No gait (standing, open-loop pushes).
    None = 0,
    /// The ground trot of `config/gait.toml` `[trot]`: the observer's offline reference.
    GroundTrot = 1,
    /// The tread trot, `[tread_trot]`.
    TreadTrot = 2,
    /// A bound of the front or rear pair: the observer relies on its online prediction.
    Bound = 3,
}

impl GaitId {
    pub const fn from_code(code: u8) -> Option<GaitId> {
        Some(match code {
            0 => GaitId::None,
            1 => GaitId::GroundTrot,
            2 => GaitId::TreadTrot,
            3 => GaitId::Bound,
            _ => return None,
        })
    }

    pub const fn code(self) -> u8 {
        self as u8
    }
}

/// Marks "no touchdown expected" in [`BehaviorStatus::expect_touchdown_s`]; any negative or
/// non-finite value means the same.
pub const NO_TOUCHDOWN: f64 = -1.0;

/// What the behavior is doing, published each control cycle (1 ms), behavior → observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("proprio::BehaviorStatus")]
pub struct BehaviorStatus {
    /// Sequence number chosen by the behavior.
    pub seq: u64,
    /// Host `CLOCK_MONOTONIC` when the status was computed, ns.
    pub time_ns: u64,
    /// Time within the current gait since it started, s: the observer indexes the offline
    /// reference and compares expected touchdowns on this clock.
    pub gait_time_s: f64,
    /// Each leg's phase in its gait cycle, `[0, 1)`.
    pub phase: [f64; NUM_LEGS],
    /// Gait time at which the leg's current or most recent swing is expected to touch down, s;
    /// kept after touchdown until the next swing replaces it (the observer looks for the
    /// touchdown around this time), [`NO_TOUCHDOWN`] when no swing is expected.
    pub expect_touchdown_s: [f64; NUM_LEGS],
    /// The PD targets `θd`, rad.
    pub target_theta: [f64; NUM_MOTORS],
    /// PD gains in use, PWM per rad and PWM per rad/s.
    pub kp: f64,
    pub kd: f64,
    /// Supply voltage the behavior saw, V.
    pub supply_v: f64,
    /// [`Mode`] code.
    pub mode: u8,
    /// [`GaitId`] code.
    pub gait: u8,
    /// 1 while the leg is expected in the air (the gait's flight window), 0 otherwise.
    pub in_expected_flight: [u8; NUM_LEGS],
}

impl BehaviorStatus {
    /// The mode, if the code is known.
    pub fn mode(&self) -> Option<Mode> {
        Mode::from_code(self.mode)
    }

    /// The gait, if the code is known.
    pub fn gait(&self) -> Option<GaitId> {
        GaitId::from_code(self.gait)
    }

    /// True if `leg` is expected in the air (`in_expected_flight[leg] == 1`).
    pub fn is_in_expected_flight(&self, leg: usize) -> bool {
        self.in_expected_flight.get(leg) == Some(&1)
    }

    /// The gait time of `leg`'s expected touchdown, if one is expected.
    pub fn expected_touchdown(&self, leg: usize) -> Option<f64> {
        self.expect_touchdown_s.get(leg).copied().filter(|t| t.is_finite() && *t >= 0.0)
    }
}

impl Default for BehaviorStatus {
    fn default() -> Self {
        Self {
            seq: 0,
            time_ns: 0,
            gait_time_s: 0.0,
            phase: [0.0; NUM_LEGS],
            expect_touchdown_s: [NO_TOUCHDOWN; NUM_LEGS],
            target_theta: [0.0; NUM_MOTORS],
            kp: 0.0,
            kd: 0.0,
            supply_v: 0.0,
            mode: Mode::Stand.code(),
            gait: GaitId::None.code(),
            in_expected_flight: [0; NUM_LEGS],
        }
    }
}

/// What a detection is, as carried in [`Detection::kind`]. Its JSON form (reports,
/// `summary.json`) is the snake-case name: `"none"`, `"stair"`, `"obstacle"`, `"touchdown"`.
#[repr(u8)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectionKind {
    /// No detection yet (the default [`Detection`]).
    None = 0,
    /// A toe met a stair during the ground trot's stair window (paper III.A).
    Stair = 1,
    /// A swinging leg hit something before its expected touchdown (paper III.B).
    Obstacle = 2,
    /// A swinging leg met the ground at or after its expected touchdown.
    Touchdown = 3,
}

impl DetectionKind {
    pub const fn from_code(code: u8) -> Option<DetectionKind> {
        Some(match code {
            0 => DetectionKind::None,
            1 => DetectionKind::Stair,
            2 => DetectionKind::Obstacle,
            3 => DetectionKind::Touchdown,
            _ => return None,
        })
    }

    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The snake-case name, as reports and `summary.json` write it.
    pub const fn name(self) -> &'static str {
        match self {
            DetectionKind::None => "none",
            DetectionKind::Stair => "stair",
            DetectionKind::Obstacle => "obstacle",
            DetectionKind::Touchdown => "touchdown",
        }
    }
}

impl std::fmt::Display for DetectionKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// One detection event.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("proprio::Detection")]
pub struct Detection {
    /// Board time of the state sample that triggered it, s.
    pub t_s: f64,
    /// The residuals that triggered it: offline for a stair, online otherwise; rad, rad/s.
    pub r_pos: f64,
    pub r_vel: f64,
    /// `State::seq` of the triggering sample.
    pub seq: u64,
    /// The leg, 0..4.
    pub leg: u8,
    /// [`DetectionKind`] code; 0 while there has been none.
    pub kind: u8,
}

impl Detection {
    pub fn kind(&self) -> Option<DetectionKind> {
        DetectionKind::from_code(self.kind)
    }
}

/// The observer's output for one state sample, observer → all (1 kHz).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("proprio::Residuals")]
pub struct Residuals {
    /// `State::seq` of the sample these residuals are for.
    pub seq: u64,
    /// `State::received_ns` of that sample (host `CLOCK_MONOTONIC`), ns.
    pub time_ns: u64,
    /// Offline residuals against the scheduled trot (eqs. 6–7), rad and rad/s; 0 when
    /// `offline_valid` is 0.
    pub offline_r_pos: [f64; NUM_LEGS],
    pub offline_r_vel: [f64; NUM_LEGS],
    /// Online residuals (paper II.D), rad and rad/s; 0 when `online_valid` is 0.
    pub online_r_pos: [f64; NUM_LEGS],
    pub online_r_vel: [f64; NUM_LEGS],
    /// The online prediction of the state now, rad and rad/s.
    pub prediction_theta: [f64; NUM_MOTORS],
    pub prediction_dtheta: [f64; NUM_MOTORS],
    /// Estimated external toe force per leg `(Fx, Fz)` in the leg frame, N, index
    /// `2·leg + axis`.
    pub toe_force: [f64; NUM_MOTORS],
    /// The most recent detection (kind 0 while there has been none).
    pub detection: Detection,
    /// Detections published so far, the one in `detection` included: a subscriber that sees
    /// this grow by more than one has missed some.
    pub detections_total: u64,
    /// 1 when the offline residuals are meaningful (a trot with a built reference).
    pub offline_valid: u8,
    /// 1 when the online residuals are meaningful (enough history since start or a gap).
    pub online_valid: u8,
}

impl Default for Residuals {
    fn default() -> Self {
        Self {
            seq: 0,
            time_ns: 0,
            offline_r_pos: [0.0; NUM_LEGS],
            offline_r_vel: [0.0; NUM_LEGS],
            online_r_pos: [0.0; NUM_LEGS],
            online_r_vel: [0.0; NUM_LEGS],
            prediction_theta: [0.0; NUM_MOTORS],
            prediction_dtheta: [0.0; NUM_MOTORS],
            toe_force: [0.0; NUM_MOTORS],
            detection: Detection::default(),
            detections_total: 0,
            offline_valid: 0,
            online_valid: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip() {
        for code in 0..=8 {
            assert_eq!(Mode::from_code(code).map(Mode::code), Some(code));
        }
        assert_eq!(Mode::from_code(9), None);
        assert!(Mode::Done.is_final() && Mode::Refused.is_final() && !Mode::Exit.is_final());
        for code in 0..=3 {
            assert_eq!(GaitId::from_code(code).map(GaitId::code), Some(code));
            assert_eq!(DetectionKind::from_code(code).map(DetectionKind::code), Some(code));
        }
        assert_eq!(GaitId::from_code(4), None);
        assert_eq!(DetectionKind::from_code(4), None);
    }

    #[test]
    fn json_names_are_the_snake_case_names() {
        for code in 0..=7 {
            let m = Mode::from_code(code).unwrap();
            assert_eq!(serde_json::to_value(m).unwrap(), m.name());
            assert_eq!(serde_json::from_value::<Mode>(m.name().into()).unwrap(), m);
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!(Mode::BoundFront.name(), "bound_front");
        assert_eq!(Mode::TreadTrot.name(), "tread_trot");
        for code in 0..=3 {
            let k = DetectionKind::from_code(code).unwrap();
            assert_eq!(serde_json::to_value(k).unwrap(), k.name());
            assert_eq!(serde_json::from_value::<DetectionKind>(k.name().into()).unwrap(), k);
        }
        assert!(serde_json::from_value::<Mode>("Trot".into()).is_err());
    }

    #[test]
    fn defaults_and_accessors() {
        let mut s = BehaviorStatus::default();
        assert_eq!((s.mode(), s.gait()), (Some(Mode::Stand), Some(GaitId::None)));
        assert_eq!(s.expected_touchdown(0), None);
        s.expect_touchdown_s[2] = 1.25;
        s.expect_touchdown_s[3] = f64::NAN;
        s.in_expected_flight[2] = 1;
        s.in_expected_flight[1] = 2;
        assert_eq!(s.expected_touchdown(2), Some(1.25));
        assert_eq!(s.expected_touchdown(3), None);
        assert_eq!(s.expected_touchdown(9), None);
        assert!(s.is_in_expected_flight(2));
        // Only exactly 1 counts.
        assert!(!s.is_in_expected_flight(1));
        let r = Residuals::default();
        assert_eq!((r.detection.kind(), r.detections_total), (Some(DetectionKind::None), 0));
    }
}
