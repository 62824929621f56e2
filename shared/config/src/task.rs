//! A scenario's `[task]` (docs/scenarios.md): what the command source is asked to do. The type
//! lives here, below both of its readers: the simulator's `Scenario`, which owns the whole
//! scenario file, and the behavior, which reads only what it needs of it ([`ScenarioTask`])
//! and so does not link the simulator.

use crate::{Check, Validate};
use serde::{Deserialize, Serialize};

/// Fastest ramp speed a scenario may ask for, strides/s.
pub const MAX_STRIDES_PER_S: f64 = 20.0;
/// A run's length when a scenario's `[run]` does not say, s.
pub const DEFAULT_DURATION_S: f64 = 10.0;

/// What the robot is asked to do in a `[task]` section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// Walk to the stairs and climb them (the behavior's job); the default.
    #[default]
    Climb,
    /// Trace the ground trot's triangle in free air while the speed ramps (paper II.B: the
    /// identification data), see `proprio_gait::SpeedRamp`.
    FreeSwingRamp,
}

/// `[task]`: what the command source does in this scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSpec {
    /// `"climb"` (default) or `"free_swing_ramp"`.
    pub kind: TaskKind,
    /// Ramp start speed, strides/s; default 1.0 (free_swing_ramp only).
    pub from_strides_per_s: f64,
    /// Ramp end speed, strides/s; default 2.5 (free_swing_ramp only).
    pub to_strides_per_s: f64,
    /// Ramp duration, s; default the run's `duration_s` (free_swing_ramp only).
    pub ramp_s: Option<f64>,
}

impl Default for TaskSpec {
    fn default() -> Self {
        Self { kind: TaskKind::Climb, from_strides_per_s: 1.0, to_strides_per_s: 2.5, ramp_s: None }
    }
}

impl TaskSpec {
    /// The ramp duration, s: `ramp_s`, else the whole run of `duration_s` s.
    pub fn ramp_s(&self, duration_s: f64) -> f64 {
        self.ramp_s.unwrap_or(duration_s)
    }

    /// Range checks of the `task.*` keys.
    pub fn check(&self, c: &mut Check) {
        for (key, v) in [
            ("task.from_strides_per_s", self.from_strides_per_s),
            ("task.to_strides_per_s", self.to_strides_per_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= MAX_STRIDES_PER_S) {
                c.fail(key, v, format!("> 0 and <= {MAX_STRIDES_PER_S}"));
            }
        }
        if let Some(r) = self.ramp_s {
            c.within("task.ramp_s", r, 0.0, 86_400.0);
        }
    }
}

/// The range check of `run.duration_s`, s.
pub fn check_duration(c: &mut Check, duration_s: f64) {
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 86_400.0) {
        c.fail("run.duration_s", duration_s, "> 0 and <= 86400 s");
    }
}

/// What the behavior reads of a scenario file: its `[task]`, and its run's length (the ramp's
/// default duration), checked as the simulator checks them. The other sections (and `[run]`'s
/// other keys) are the simulator's: ignored here, and checked by the board, which reads the
/// file whole.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(default)]
pub struct ScenarioTask {
    pub task: TaskSpec,
    pub run: RunLength,
}

/// `[run] duration_s` alone.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default)]
pub struct RunLength {
    /// Simulated seconds to run; default [`DEFAULT_DURATION_S`].
    pub duration_s: f64,
}

impl Default for RunLength {
    fn default() -> Self {
        Self { duration_s: DEFAULT_DURATION_S }
    }
}

impl ScenarioTask {
    /// The ramp duration, s: `[task] ramp_s`, else the run's `duration_s`.
    pub fn ramp_s(&self) -> f64 {
        self.task.ramp_s(self.run.duration_s)
    }
}

impl Validate for ScenarioTask {
    fn validate(&self, c: &mut Check) {
        check_duration(c, self.run.duration_s);
        self.task.check(c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn parse(text: &str) -> Result<ScenarioTask, crate::ConfigError> {
        crate::parse(Path::new("t.toml"), text)
    }

    #[test]
    fn the_task_of_a_scenario_is_read_and_its_other_sections_ignored() {
        let s = parse("").unwrap();
        assert_eq!((s.task, s.ramp_s()), (TaskSpec::default(), DEFAULT_DURATION_S));
        let s = parse(
            "[world]\nfriction = 0.8\n[task]\nkind = \"free_swing_ramp\"\n\
             from_strides_per_s = 1.5\n[run]\nduration_s = 8.0\nseed = 3\n",
        )
        .unwrap();
        assert_eq!(s.task.kind, TaskKind::FreeSwingRamp);
        assert_eq!((s.task.from_strides_per_s, s.task.to_strides_per_s), (1.5, 2.5));
        assert_eq!(s.ramp_s(), 8.0);
    }

    #[test]
    fn task_and_duration_errors_name_the_key() {
        let e = parse("[task]\nspeed = 2.0\n").unwrap_err().to_string();
        assert!(e.contains("speed"), "{e}");
        let e = parse("[task]\nto_strides_per_s = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("task.to_strides_per_s") && e.contains("> 0 and <= 20"), "{e}");
        let e = parse("[run]\nduration_s = -1.0\n").unwrap_err().to_string();
        assert!(e.contains("run.duration_s"), "{e}");
    }
}
