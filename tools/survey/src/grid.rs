//! The survey grid (`config/survey/default.toml`): which staircases, obstacle conditions and
//! conditions to draw the cases from, and how many seeds per cell.
//!
//! Parsed with unknown keys refused and every value range-checked through `proprio_config`,
//! so a bad grid names the key, the value and the allowed range, like every config file.

use proprio_config::{Check, ConfigError, Validate};
use proprio_sim::scenario::MAX_STAIRS;
use proprio_sim::Side;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A closed interval `[min, max]` a value is drawn from, uniformly, per case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

impl Range {
    /// Checks `min ≤ max`, both within `[lo, hi]`.
    fn check(&self, c: &mut Check, key: &str, lo: f64, hi: f64) {
        c.within(&format!("{key}.min"), self.min, lo, hi);
        c.within(&format!("{key}.max"), self.max, lo, hi);
        if self.max < self.min {
            c.fail(&format!("{key}.max"), self.max, format!(">= {key}.min ({})", self.min));
        }
    }
}

/// An obstacle condition of the grid: a column of its own in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleCondition {
    /// Bare stairs.
    None,
    /// `[bricks]`: bricks on random treads.
    Bricks,
}

impl ObstacleCondition {
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Bricks => "bricks",
        }
    }
}

/// The whole grid file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    pub survey: SurveySpec,
    pub stairs: StairsGrid,
    pub conditions: ConditionsSpec,
    pub bricks: BricksSpec,
    pub flat: FlatSpec,
}

/// `[survey]`: how many cases per cell and how long each runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveySpec {
    /// Seeds per cell (`--seeds` overrides).
    pub seeds: u32,
    /// Simulated time of a stair case, s: one not at the top by then is "stuck".
    pub duration_s: f64,
}

/// `[stairs]`: the staircases, a cell per rise × run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StairsGrid {
    /// Rises of the grid, m.
    pub rise: Vec<f64>,
    /// Runs (tread depths) of the grid, m.
    pub run: Vec<f64>,
    /// Step count, drawn per case (integers).
    pub count: Range,
    /// Distance from the front toes at start to the first riser, m, drawn per case.
    pub start_distance: Range,
    /// Obstacle conditions, each a set of cells of its own.
    pub obstacles: Vec<ObstacleCondition>,
}

/// `[conditions]`: what else is drawn per case (stairs and flat alike).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionsSpec {
    /// Friction coefficient of every surface.
    pub friction: Range,
    /// Battery sag, V/s.
    pub sag_v_per_s: Range,
    /// The simulated robot's I1, I2, Jr, Kt and R each drawn within ±this fraction of
    /// robot.toml's nominal value (the observer keeps the nominal model).
    pub truth_mismatch: f64,
}

/// `[bricks]`: the obstacle condition `bricks`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BricksSpec {
    /// Bricks per case (integers), each on a different tread.
    pub count: Range,
    /// Brick height, m.
    pub height: Range,
    /// Brick depth along x, m.
    pub length: f64,
    /// Sides a brick may be on, drawn per brick.
    pub sides: Vec<Side>,
}

/// `[flat]`: flat-floor cases, for false stair detections.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlatSpec {
    /// Flat cases (each with its own seed).
    pub cases: u32,
    /// Simulated trot per flat case, s.
    pub duration_s: f64,
}

/// Least gap between a brick and either end of its tread, m: a brick is on the tread, not on
/// its nosing.
pub const BRICK_MARGIN_M: f64 = 0.02;

impl Validate for Grid {
    fn validate(&self, c: &mut Check) {
        let s = &self.survey;
        if !(1..=1000).contains(&s.seeds) {
            c.fail("survey.seeds", s.seeds, "1 to 1000");
        }
        c.within("survey.duration_s", s.duration_s, 0.1, 3600.0);
        let st = &self.stairs;
        if st.rise.is_empty() || st.rise.len() > 50 {
            c.fail("stairs.rise", format!("{} values", st.rise.len()), "1 to 50 values");
        }
        for (i, r) in st.rise.iter().enumerate() {
            c.within(&format!("stairs.rise[{i}]"), *r, 0.01, 0.5);
        }
        if st.run.is_empty() || st.run.len() > 50 {
            c.fail("stairs.run", format!("{} values", st.run.len()), "1 to 50 values");
        }
        for (i, r) in st.run.iter().enumerate() {
            c.within(&format!("stairs.run[{i}]"), *r, 0.05, 2.0);
        }
        st.count.check(c, "stairs.count", 1.0, f64::from(MAX_STAIRS));
        st.start_distance.check(c, "stairs.start_distance", 0.0, 50.0);
        if st.obstacles.is_empty() {
            c.fail("stairs.obstacles", "[]", "at least one of \"none\", \"bricks\"");
        }
        let k = &self.conditions;
        k.friction.check(c, "conditions.friction", 0.0, 2.0);
        k.sag_v_per_s.check(c, "conditions.sag_v_per_s", 0.0, 1.0);
        c.within("conditions.truth_mismatch", k.truth_mismatch, 0.0, 0.5);
        let b = &self.bricks;
        // One brick per tread at most; a staircase has at least count.min − 1 treads.
        b.count.check(c, "bricks.count", 1.0, 32.0);
        b.height.check(c, "bricks.height", 0.001, 0.5);
        c.within("bricks.length", b.length, 0.005, 2.0);
        let shortest = st.run.iter().copied().fold(f64::INFINITY, f64::min);
        if self.stairs.obstacles.contains(&ObstacleCondition::Bricks) {
            if b.length + 2.0 * BRICK_MARGIN_M > shortest {
                c.fail(
                    "bricks.length",
                    b.length,
                    format!("<= the shortest run ({shortest}) − 2 × {BRICK_MARGIN_M}"),
                );
            }
            if b.count.max > st.count.min - 1.0 {
                c.fail(
                    "bricks.count.max",
                    b.count.max,
                    format!(
                        "<= stairs.count.min − 1 ({}): one brick per tread",
                        st.count.min - 1.0
                    ),
                );
            }
        }
        if b.sides.is_empty() {
            c.fail("bricks.sides", "[]", "at least one of \"left\", \"right\", \"both\"");
        }
        let f = &self.flat;
        if f.cases > 1000 {
            c.fail("flat.cases", f.cases, "0 to 1000");
        }
        c.within("flat.duration_s", f.duration_s, 0.1, 3600.0);
    }
}

impl Grid {
    /// Reads, parses and validates a grid file.
    pub fn load(file: impl AsRef<Path>) -> Result<Self, ConfigError> {
        proprio_config::load(file)
    }

    /// Parses and validates grid text; `file` names it in errors.
    pub fn parse(file: &Path, text: &str) -> Result<Self, ConfigError> {
        proprio_config::parse(file, text)
    }
}
