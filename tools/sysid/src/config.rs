//! `config/sysid.toml`: the bounds of every parameter (paper II.B: "the constrained
//! Nelder-Mead method, which uses variable transformation to set the upper and lower bounds")
//! and the settings of the fit. Parsed with unknown keys refused and range-checked through
//! `proprio_config`, like every other config file.

use crate::params::{Coord, Param};
use proprio_config::{Check, Validate};
use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;

/// The allowed `fit.starts` (and `proprio sysid --starts`).
pub const STARTS: RangeInclusive<usize> = 1..=64;
/// The allowed `fit.link_lag_ticks` (and `proprio sysid --link-lag-ticks`).
pub const LINK_LAG_TICKS: RangeInclusive<usize> = 0..=8;

/// The whole of `config/sysid.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SysidConfig {
    pub bounds: Bounds,
    pub fit: FitSettings,
}

/// `[bounds]`: `[lower, upper]` per parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    #[serde(rename = "I1")]
    pub i1: [f64; 2],
    #[serde(rename = "I2")]
    pub i2: [f64; 2],
    #[serde(rename = "Kt")]
    pub kt: [f64; 2],
    #[serde(rename = "Jr")]
    pub jr: [f64; 2],
    #[serde(rename = "R")]
    pub r: [f64; 2],
    pub delay_ms: [f64; 2],
}

impl Bounds {
    pub fn of(&self, p: Param) -> [f64; 2] {
        match p {
            Param::I1 => self.i1,
            Param::I2 => self.i2,
            Param::Kt => self.kt,
            Param::Jr => self.jr,
            Param::R => self.r,
            Param::Delay => self.delay_ms,
        }
    }

    /// Bounds of a fit coordinate (`I1+Jr`: the sums of the bounds).
    pub fn of_coord(&self, c: Coord) -> [f64; 2] {
        match c {
            Coord::One(p) => self.of(p),
            Coord::I1PlusJr => [self.i1[0] + self.jr[0], self.i1[1] + self.jr[1]],
        }
    }
}

/// `[fit]`: how the fit runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSettings {
    /// Nelder-Mead starts; the first from the linear stage's estimate, the others drawn
    /// uniformly within the bounds.
    pub starts: usize,
    /// Seed of the start draws.
    pub seed: u64,
    /// Prediction horizon of the cost, ms (see the `cost` module).
    pub horizon_ms: usize,
    /// Most prediction windows used by the cost (spread evenly over the usable samples).
    pub max_windows: usize,
    /// Samples skipped at the start of each gap-free segment, s (the legs settling).
    pub skip_s: f64,
    /// Integration substeps per 1 ms sample in the cost's prediction (RK4).
    pub substeps: u32,
    /// Most cost evaluations per start.
    pub max_evaluations: usize,
    /// Convergence: simplex size in the transformed coordinates, rad.
    pub tol_z: f64,
    /// Convergence: spread of the simplex's costs relative to the best.
    pub tol_f: f64,
    /// Ticks from the state a command was computed from to the tick the board's delay line
    /// takes it in (1 in the runtime: the gateway answers state k with it, the board applies it
    /// at its next tick; 2 when the gateway answers at once). A recording's measured lag
    /// (its link health's `command_lag`) is used instead where there is one.
    pub link_lag_ticks: usize,
    /// Delay grid step of the linear stage, ms.
    pub linear_delay_step_ms: f64,
    /// Threads evaluating the cost (0: as many as the machine has, at most 8).
    pub threads: usize,
}

impl Validate for SysidConfig {
    fn validate(&self, c: &mut Check) {
        let b = &self.bounds;
        for p in Param::ALL {
            let [lo, hi] = b.of(p);
            let key = format!("bounds.{}", if p == Param::Delay { "delay_ms" } else { p.name() });
            let min = if p == Param::Delay { 0.0 } else { f64::MIN_POSITIVE };
            if !(lo.is_finite() && lo >= min) {
                c.fail(&key, lo, if p == Param::Delay { "lower >= 0" } else { "lower > 0" });
            }
            if !(hi.is_finite() && hi > lo) {
                c.fail(&key, hi, format!("upper > lower ({lo})"));
            }
        }
        if b.delay_ms[1] > crate::cost::MAX_DELAY_MS {
            c.fail(
                "bounds.delay_ms",
                b.delay_ms[1],
                format!("upper <= {}", crate::cost::MAX_DELAY_MS),
            );
        }
        let f = &self.fit;
        if !STARTS.contains(&f.starts) {
            c.fail("fit.starts", f.starts, format!("{} to {}", STARTS.start(), STARTS.end()));
        }
        if !(1..=200).contains(&f.horizon_ms) {
            c.fail("fit.horizon_ms", f.horizon_ms, "1 to 200");
        }
        if !(1..=1_000_000).contains(&f.max_windows) {
            c.fail("fit.max_windows", f.max_windows, "1 to 1000000");
        }
        c.within("fit.skip_s", f.skip_s, 0.0, 3600.0);
        if !(1..=100).contains(&f.substeps) {
            c.fail("fit.substeps", f.substeps, "1 to 100");
        }
        if !(10..=1_000_000).contains(&f.max_evaluations) {
            c.fail("fit.max_evaluations", f.max_evaluations, "10 to 1000000");
        }
        c.within("fit.tol_z", f.tol_z, 1e-12, 1.0);
        c.within("fit.tol_f", f.tol_f, 0.0, 1.0);
        if !LINK_LAG_TICKS.contains(&f.link_lag_ticks) {
            let allowed = format!("{} to {}", LINK_LAG_TICKS.start(), LINK_LAG_TICKS.end());
            c.fail("fit.link_lag_ticks", f.link_lag_ticks, allowed);
        }
        c.within("fit.linear_delay_step_ms", f.linear_delay_step_ms, 0.01, 10.0);
        if f.threads > 64 {
            c.fail("fit.threads", f.threads, "0 (all) to 64");
        }
    }
}
