//! The observer's exit report (`--report FILE`, `observer.json`): cycles, pairing counters,
//! detections and compute times. One type, written by the observer and read back by the
//! supervisor (`proprio sim`, `proprio run`); a key renamed or missing is an error when it is
//! read, not a zero.

use proprio_bus::{Detection, DetectionKind, LatencyStats};
use serde::{Deserialize, Serialize};

/// The whole of the observer's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverReport {
    /// State samples stepped.
    pub cycles: u64,
    /// The observer's sample period, s.
    pub sample_period_s: f64,
    /// Missing state sequence numbers (sum of the gaps).
    pub seq_gaps: u64,
    /// Cycles whose command was the one computed from their state.
    pub commands_matched: u64,
    /// Cycles that used the newest command instead (none matched in time).
    pub commands_newest: u64,
    /// Cycles with no command yet (zero PWM assumed).
    pub commands_none: u64,
    /// Cycles with no behavior status yet (standing assumed).
    pub status_none: u64,
    /// Cycles whose status was not the one published with their command.
    pub status_unpaired: u64,
    /// Cycles in which the board reported its motors off.
    pub board_off: u64,
    pub offline_valid_cycles: u64,
    pub online_valid_cycles: u64,
    /// Rebuilds of the offline reference.
    pub offline_rebuilds: u64,
    /// The link's lag the observer used at the end, ticks (observer.toml's `online.link_lag_ticks`
    /// until the gateway's link health measured one), and how often a measured one was taken.
    pub link_lag_ticks: u32,
    pub link_lag_changes: u64,
    /// Detections made; the first [`crate::app::REPORT_DETECTIONS`] are listed.
    pub detections_total: u64,
    /// Detections the detector's own queue dropped.
    pub detections_dropped: u64,
    pub detections: Vec<DetectionEntry>,
    /// Time of one observer step, µs.
    pub compute_us: LatencyStats,
    /// The gateway received a state → its residuals published, µs.
    pub state_to_residuals_us: LatencyStats,
}

/// One detection, as the report lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionEntry {
    /// Board time of the state sample that triggered it, s.
    #[serde(with = "proprio_bus::finite")]
    pub t_s: f64,
    /// `State::seq` of that sample.
    pub seq: u64,
    /// The leg, 0 FL, 1 FR, 2 RL, 3 RR.
    pub leg: u8,
    pub kind: DetectionKind,
    /// The residuals that triggered it: offline for a stair, online otherwise; rad, rad/s.
    #[serde(with = "proprio_bus::finite")]
    pub r_pos: f64,
    #[serde(with = "proprio_bus::finite")]
    pub r_vel: f64,
}

impl From<&Detection> for DetectionEntry {
    /// The observer only publishes detections of a known kind; a code it does not know reads
    /// as [`DetectionKind::None`].
    fn from(d: &Detection) -> Self {
        Self {
            t_s: d.t_s,
            seq: d.seq,
            leg: d.leg,
            kind: d.kind().unwrap_or(DetectionKind::None),
            r_pos: d.r_pos,
            r_vel: d.r_vel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detections_read_back_with_their_kind_by_name() {
        let d = Detection {
            t_s: 1.5,
            r_pos: 0.25,
            r_vel: f64::NAN,
            seq: 9,
            leg: 2,
            kind: DetectionKind::Obstacle.code(),
        };
        let r = DetectionEntry::from(&d);
        let text = serde_json::to_string(&r).unwrap();
        assert!(
            text.contains(r#""kind":"obstacle""#) && text.contains(r#""r_vel":null"#),
            "{text}"
        );
        let back: DetectionEntry = serde_json::from_str(&text).unwrap();
        assert_eq!((back.t_s, back.seq, back.leg, back.kind), (1.5, 9, 2, DetectionKind::Obstacle));
        assert!(back.r_vel.is_nan());
        assert!(serde_json::from_str::<DetectionEntry>(&text.replace("obstacle", "wall")).is_err());
    }
}
