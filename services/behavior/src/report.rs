//! The behavior's exit report (`--report FILE`, `behavior.json`): cycles, the final mode, the
//! mode changes, the compute time and the staircase as felt. One type, written by the behavior and read back by the
//! supervisor (`proprio sim`, `proprio run`), whose `summary.json` lists the same
//! [`ModeChangeRecord`]s; a key renamed or missing is an error when it is read, not a zero.

use crate::{ChangeReason, ModeChange};
use proprio_bus::{LatencyStats, Mode};
use proprio_terrain::StepEstimate;
use serde::{Deserialize, Serialize};

/// The whole of the behavior's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BehaviorReport {
    /// States a command was computed from.
    pub cycles: u64,
    /// The mode at the end.
    pub mode: Mode,
    /// Bound cycles (front and rear) completed.
    pub bounds_done: u32,
    /// Mode changes made; the first [`crate::app::REPORT_MODE_CHANGES`] are listed.
    pub mode_changes_total: u64,
    pub mode_changes: Vec<ModeChangeRecord>,
    /// Time of one behavior step, µs.
    pub compute_us: LatencyStats,
    /// The staircase as the legs felt it, step by step ([`proprio_terrain`]).
    pub terrain: Vec<StepEstimate>,
}

/// One mode change: `{t, from, to, reason, leg}`, in the behavior's report and in
/// `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeChangeRecord {
    /// Behavior time, s since its first state sample.
    pub t: f64,
    pub from: Mode,
    pub to: Mode,
    /// Why, in words.
    pub reason: ChangeReason,
    /// The leg whose detection caused it (0 FL, 1 FR, 2 RL, 3 RR), `null` if none did.
    pub leg: Option<u8>,
}

impl From<&ModeChange> for ModeChangeRecord {
    fn from(c: &ModeChange) -> Self {
        Self { t: c.t_s, from: c.from, to: c.to, reason: c.reason, leg: c.leg.map(|l| l as u8) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_gait::Leg;

    #[test]
    fn mode_changes_serialise_with_names() {
        let c = ModeChange {
            t_s: 1.5,
            from: Mode::Trot,
            to: Mode::BoundFront,
            reason: ChangeReason::StairContact,
            leg: Some(Leg::FrontRight),
        };
        let r = ModeChangeRecord::from(&c);
        let v = serde_json::to_value(r).unwrap();
        assert_eq!(v["t"], 1.5);
        assert_eq!(v["from"], "trot");
        assert_eq!(v["to"], "bound_front");
        assert_eq!(v["leg"], 1);
        assert_eq!(v["reason"], "stair contact");
        assert_eq!(serde_json::from_value::<ModeChangeRecord>(v).unwrap(), r);
        for reason in ChangeReason::ALL {
            assert_eq!(serde_json::to_value(reason).unwrap(), reason.text());
            assert_eq!(reason.to_string(), reason.text());
        }
        let none = ModeChangeRecord { leg: None, reason: ChangeReason::Stood, ..r };
        assert_eq!(serde_json::to_value(none).unwrap()["leg"], serde_json::Value::Null);
    }
}
