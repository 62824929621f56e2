//! The whole identification (paper II.B): the linear stage (beyond the paper, [`crate::linear`])
//! seeds the first of N bounded Nelder–Mead starts ([`crate::nm`]) on the paper's cost
//! ([`crate::cost`]); the other starts are drawn uniformly within the bounds (seeded), and
//! every start's result is reported with the spread of the starts (the paper: "We ran the
//! method with different initial values within the bounds. The results were consistent").

use crate::config::SysidConfig;
use crate::cost::{Cost, CostOptions, DT};
use crate::data::Dataset;
use crate::linear::{fit_linear, LinearEstimate};
use crate::nm::{minimize_bounded, NmOptions};
use crate::params::{Coord, Layout, Param, Values};
use crate::SysidError;
use proprio_model::LegParams;
use proprio_sim::rng::Rng;
use serde::Serialize;

/// What a fit is asked to do.
#[derive(Debug, Clone)]
pub struct FitRequest<'a> {
    pub data: &'a Dataset,
    /// Nominal leg (robot.toml): every parameter not fitted keeps its value here.
    pub nominal: LegParams,
    /// Nominal board delay, ms (robot.toml's `actuation.delay_ms`).
    pub nominal_delay_ms: f64,
    /// The parameters to fit.
    pub params: Vec<Param>,
    pub config: SysidConfig,
}

/// Where the fit is, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// The linear stage is running.
    Linear,
    /// Nelder–Mead start `start` (0-based) of `starts` has used `evaluations` of at most
    /// `max_evaluations`, best cost so far `best` rad.
    Start { start: usize, starts: usize, evaluations: usize, max_evaluations: usize, best: f64 },
}

/// How a start was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The linear stage's estimate.
    Linear,
    /// Drawn uniformly within the bounds.
    Random,
}

/// One Nelder–Mead start and where it ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartResult {
    pub origin: Origin,
    /// The start, one value per fit coordinate.
    pub initial: Vec<f64>,
    /// The result, one value per fit coordinate.
    pub result: Vec<f64>,
    /// All values at the result (unfitted ones nominal).
    pub values: Values,
    /// Cost at the result, rad per update.
    pub cost: f64,
    pub evaluations: usize,
    pub converged: bool,
}

/// The spread of the starts for one coordinate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spread {
    pub coord: String,
    pub min: f64,
    pub max: f64,
    /// `(max − min)/|best|`.
    pub relative: f64,
}

/// Everything `proprio sysid` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Fit coordinates, in order (`I1+Jr` when both were asked for).
    pub coords: Vec<String>,
    pub units: Vec<String>,
    /// Bounds per coordinate.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub nominal: Values,
    /// Cost at the nominal values, rad per update.
    pub nominal_cost: f64,
    pub linear: LinearEstimate,
    pub starts: Vec<StartResult>,
    /// Index into `starts` of the lowest cost.
    pub best: usize,
    /// The estimate: the best start's values.
    pub estimate: Values,
    pub spread: Vec<Spread>,
    /// Samples, gap-free segments, missing states and commands of the data.
    pub samples: usize,
    pub segments: usize,
    pub missing_states: u64,
    pub missing_commands: u64,
    /// Prediction windows and updates of the cost.
    pub windows: usize,
    pub updates: usize,
    pub horizon_ms: usize,
    /// True if I1 and Jr were fitted as their sum (they are not separately identifiable).
    pub i1_jr_merged: bool,
    pub notes: Vec<String>,
}

impl Report {
    pub fn best_start(&self) -> &StartResult {
        &self.starts[self.best]
    }
}

/// Runs the identification.
pub fn identify(
    req: &FitRequest<'_>,
    mut progress: impl FnMut(Progress),
) -> Result<Report, SysidError> {
    let cfg = &req.config;
    let fit = &cfg.fit;
    let nominal = Values::of(&req.nominal, req.nominal_delay_ms);
    let layout = Layout::new(&req.params, nominal);
    if layout.is_empty() {
        return Err(SysidError::Settings("no parameter to fit".into()));
    }
    let lower: Vec<f64> = layout.coords().iter().map(|&c| cfg.bounds.of_coord(c)[0]).collect();
    let upper: Vec<f64> = layout.coords().iter().map(|&c| cfg.bounds.of_coord(c)[1]).collect();
    let delay_fitted = req.params.contains(&Param::Delay);
    let delay_hi = if delay_fitted { cfg.bounds.delay_ms[1] } else { nominal.delay_ms };
    let skip = (fit.skip_s / DT).round() as usize;

    let cost = Cost::new(
        req.data,
        req.nominal,
        &CostOptions {
            horizon: fit.horizon_ms,
            max_windows: fit.max_windows,
            skip,
            substeps: fit.substeps,
            threads: fit.threads,
            max_delay_ms: delay_hi.max(nominal.delay_ms),
        },
    )?;

    progress(Progress::Linear);
    let (d_lo, d_hi) = if delay_fitted {
        (cfg.bounds.delay_ms[0], cfg.bounds.delay_ms[1])
    } else {
        (nominal.delay_ms, nominal.delay_ms)
    };
    let linear = fit_linear(req.data, &req.nominal, d_lo, d_hi, fit.linear_delay_step_ms, skip)?;

    let mut notes = Vec::new();
    if layout.merges_i1_jr() {
        notes.push(
            "I1 and Jr enter the model only as I1 + m1·(l1/2)² + Jr (the upper link and its rotor \
             turn together): their sum is fitted; the split written is the nominal ratio's"
                .to_string(),
        );
    }
    let seed = linear_seed(&layout, &linear, &req.params, &lower, &upper);
    let mut rng = Rng::new(fit.seed, 0x5157_5344);
    let mut starts = Vec::with_capacity(fit.starts);
    let opts = NmOptions {
        max_evaluations: fit.max_evaluations,
        tol_z: fit.tol_z,
        tol_f: fit.tol_f,
        initial_step: 0.25,
    };
    for s in 0..fit.starts {
        let (origin, x0) = if s == 0 {
            (Origin::Linear, seed.clone())
        } else {
            let x = lower.iter().zip(&upper).map(|(l, u)| l + (u - l) * rng.uniform()).collect();
            (Origin::Random, x)
        };
        let f = |x: &[f64]| cost.eval(&layout.values(x));
        let mut report = |evaluations: usize, best: f64| {
            progress(Progress::Start {
                start: s,
                starts: fit.starts,
                evaluations,
                max_evaluations: fit.max_evaluations,
                best,
            })
        };
        let mut r = minimize_bounded(f, &x0, &lower, &upper, &opts, &mut report)
            .map_err(SysidError::Settings)?;
        // One restart from the result with a fresh, smaller simplex (a collapsed simplex can
        // stall short of the minimum; Lagarias et al. §1), while the budget lasts.
        let left = fit.max_evaluations.saturating_sub(r.evaluations);
        if left > 4 * (layout.len() + 1) {
            let used = r.evaluations;
            let mut report2 = |evaluations: usize, best: f64| {
                progress(Progress::Start {
                    start: s,
                    starts: fit.starts,
                    evaluations: used + evaluations,
                    max_evaluations: fit.max_evaluations,
                    best: best.min(r.f),
                })
            };
            let o2 = NmOptions { max_evaluations: left, initial_step: 0.05, ..opts };
            let again = minimize_bounded(f, &r.x, &lower, &upper, &o2, &mut report2)
                .map_err(SysidError::Settings)?;
            let evaluations = used + again.evaluations;
            if again.f <= r.f {
                r = again;
            }
            r.evaluations = evaluations;
        }
        starts.push(StartResult {
            origin,
            initial: x0,
            values: layout.values(&r.x),
            result: r.x,
            cost: r.f,
            evaluations: r.evaluations,
            converged: r.converged,
        });
    }
    let best =
        (0..starts.len()).min_by(|&a, &b| starts[a].cost.total_cmp(&starts[b].cost)).unwrap_or(0);
    let spread = layout
        .coords()
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let min = starts.iter().map(|s| s.result[i]).fold(f64::INFINITY, f64::min);
            let max = starts.iter().map(|s| s.result[i]).fold(f64::NEG_INFINITY, f64::max);
            let b = starts[best].result[i].abs().max(1e-300);
            Spread { coord: c.name().to_string(), min, max, relative: (max - min) / b }
        })
        .collect();
    Ok(Report {
        coords: layout.coords().iter().map(|c| c.name().to_string()).collect(),
        units: layout.coords().iter().map(|c| c.unit().to_string()).collect(),
        lower,
        upper,
        nominal,
        nominal_cost: cost.eval(&nominal),
        linear,
        estimate: starts[best].values,
        best,
        starts,
        spread,
        samples: req.data.samples(),
        segments: req.data.segments.len(),
        missing_states: req.data.missing_states,
        missing_commands: req.data.missing_commands,
        windows: cost.windows().len(),
        updates: cost.updates(),
        horizon_ms: fit.horizon_ms,
        i1_jr_merged: layout.merges_i1_jr(),
        notes,
    })
}

/// The linear stage's estimate as a start, each coordinate pulled 1 % of its range inside the
/// bounds (a non-finite one falls back to the nominal value).
fn linear_seed(
    layout: &Layout,
    lin: &LinearEstimate,
    params: &[Param],
    lower: &[f64],
    upper: &[f64],
) -> Vec<f64> {
    let n = layout.nominal();
    let has = |p| params.contains(&p);
    layout
        .coords()
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let v = match c {
                Coord::I1PlusJr => lin.i1_plus_jr,
                Coord::One(Param::I1) => lin.i1_plus_jr - n.jr,
                Coord::One(Param::Jr) => lin.i1_plus_jr - n.i1,
                Coord::One(Param::I2) => lin.i2,
                Coord::One(Param::Kt) if has(Param::R) => lin.kt,
                Coord::One(Param::Kt) => lin.kt_over_r * n.r,
                Coord::One(Param::R) if has(Param::Kt) => lin.r,
                Coord::One(Param::R) => n.kt / lin.kt_over_r,
                Coord::One(Param::Delay) => lin.delay_ms,
            };
            let v = if v.is_finite() { v } else { Layout::coord_value(c, n) };
            let margin = 0.01 * (upper[i] - lower[i]);
            v.clamp(lower[i] + margin, upper[i] - margin)
        })
        .collect()
}
