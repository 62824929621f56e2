//! What a survey found: totals over its rows ([`Totals`], what `--json` prints), `report.md`
//! and the figures (success over rise × run per obstacle condition, the detection latency
//! CDF, failures by cause).

use crate::case::CaseKind;
use crate::grid::ObstacleCondition;
use crate::row::Row;
use crate::score::{DetectedAs, Feature, Outcome};
use proprio_plot::{cdf, Bars, Color, HeatMap, PlotError, Series, TimeSeries};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// Success of one cell (obstacle condition × rise × run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    pub obstacles: ObstacleCondition,
    pub rise: f64,
    pub run: f64,
    pub cases: u32,
    pub reached_top: u32,
    pub fell: u32,
    pub refused: u32,
    pub stuck: u32,
}

/// Median and 95th percentile of a set of latencies, ms (`None` without any).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub count: usize,
    pub median_ms: Option<f64>,
    pub p95_ms: Option<f64>,
}

/// How far estimates are off, m: median and 95th percentile of |estimate − truth|, and the
/// share within 1 cm (the goal for the first two steps).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorSpread {
    pub count: usize,
    pub median_abs_m: Option<f64>,
    pub p95_abs_m: Option<f64>,
    pub within_1cm: Ratio,
}

impl ErrorSpread {
    fn of(errors: impl Iterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = errors.map(f64::abs).collect();
        v.sort_by(f64::total_cmp);
        let within = v.iter().filter(|e| **e <= 0.01).count() as u32;
        Self {
            count: v.len(),
            median_abs_m: percentile(&v, 0.5),
            p95_abs_m: percentile(&v, 0.95),
            within_1cm: Ratio::new(within, v.len() as u32),
        }
    }

    fn text(&self) -> String {
        let cm = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.1} cm", 100.0 * v));
        format!(
            "{} | {} | {} | {}",
            self.count,
            cm(self.median_abs_m),
            cm(self.p95_abs_m),
            self.within_1cm.text()
        )
    }
}

/// Fraction `hits / of` with both counts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ratio {
    pub hits: u32,
    pub of: u32,
    /// `hits / of`; `None` when `of` is 0.
    pub rate: Option<f64>,
}

impl Ratio {
    fn new(hits: u32, of: u32) -> Self {
        Self { hits, of, rate: (of > 0).then(|| f64::from(hits) / f64::from(of)) }
    }

    fn text(&self) -> String {
        match self.rate {
            Some(r) => format!("{}/{} ({:.0} %)", self.hits, self.of, 100.0 * r),
            None => "–".into(),
        }
    }
}

/// The survey's totals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Rows in all, and those that could not run.
    pub cases: u32,
    pub errors: u32,
    /// Stair cases that reached the top, per obstacle condition.
    pub reached_top: BTreeMap<String, Ratio>,
    pub cells: Vec<Cell>,
    /// Stair-case falls by cause, the stair cases that refused a step, and those stuck at the
    /// end of their duration.
    pub falls: BTreeMap<String, u32>,
    pub refused: u32,
    pub stuck: u32,
    /// Flat cases, their false stair detections and falls.
    pub flat_cases: u32,
    pub flat_false_stairs: u32,
    pub flat_fell: u32,
    /// Latency from a contact to its detection.
    pub stair_latency: Spread,
    pub obstacle_latency: Spread,
    /// Detections of each kind that followed a contact (precision) and contacts of each
    /// feature that a detection followed (recall), over every case.
    pub stair_precision: Ratio,
    pub obstacle_precision: Ratio,
    pub stair_recall: Ratio,
    pub obstacle_recall: Ratio,
    /// The felt staircase's error on the first two steps of every stair case that measured
    /// them, m: rise and run.
    pub rise_error: ErrorSpread,
    pub run_error: ErrorSpread,
    /// Simulated and wall time summed over the cases, s, and the throughput per core they
    /// give (each case runs on one core).
    pub sim_s: f64,
    pub wall_s: f64,
    pub cases_per_min_per_core: f64,
    pub sim_s_per_wall_s: f64,
    /// The commits the rows were made on.
    pub commits: Vec<String>,
}

fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted.get(i).copied()
}

fn spread(mut v: Vec<f64>) -> Spread {
    v.sort_by(f64::total_cmp);
    Spread { count: v.len(), median_ms: percentile(&v, 0.5), p95_ms: percentile(&v, 0.95) }
}

fn latencies(rows: &[&Row], feature: fn(&Feature) -> bool) -> Vec<f64> {
    rows.iter()
        .flat_map(|r| &r.detections)
        .filter(|d| d.contact.is_some_and(|c| feature(&c.feature)))
        .filter_map(|d| d.latency_ms)
        .collect()
}

fn is_stair(f: &Feature) -> bool {
    matches!(f, Feature::Stair(_))
}

fn is_obstacle(f: &Feature) -> bool {
    matches!(f, Feature::Obstacle(_))
}

impl Totals {
    pub fn of(rows: &[&Row]) -> Self {
        let ran: Vec<&Row> = rows.iter().copied().filter(|r| r.outcome != Outcome::Error).collect();
        let stairs: Vec<&Row> =
            ran.iter().copied().filter(|r| r.params.kind == CaseKind::Stairs).collect();
        let flat: Vec<&Row> =
            ran.iter().copied().filter(|r| r.params.kind == CaseKind::Flat).collect();
        // Keyed by the bits of rise and run: for the positive values a grid holds, their order
        // is the numbers' order, so the map's order is the tables' order.
        let mut cells: BTreeMap<(ObstacleCondition, u64, u64), Cell> = BTreeMap::new();
        let mut falls = BTreeMap::new();
        for r in &stairs {
            let p = &r.params;
            let key = (p.obstacles, p.rise.to_bits(), p.run.to_bits());
            let c = cells.entry(key).or_insert(Cell {
                obstacles: p.obstacles,
                rise: p.rise,
                run: p.run,
                cases: 0,
                reached_top: 0,
                fell: 0,
                refused: 0,
                stuck: 0,
            });
            c.cases += 1;
            match r.outcome {
                Outcome::ReachedTop => c.reached_top += 1,
                Outcome::Fell => c.fell += 1,
                Outcome::Refused => c.refused += 1,
                _ => c.stuck += 1,
            }
            if let Some(cause) = r.fall_cause {
                *falls.entry(cause.name().to_owned()).or_insert(0) += 1;
            }
        }
        let cells: Vec<Cell> = cells.into_values().collect();
        let mut reached_top = BTreeMap::new();
        for cond in [ObstacleCondition::None, ObstacleCondition::Bricks] {
            let of: Vec<&Cell> = cells.iter().filter(|c| c.obstacles == cond).collect();
            if !of.is_empty() {
                let hits = of.iter().map(|c| c.reached_top).sum();
                let n = of.iter().map(|c| c.cases).sum();
                reached_top.insert(cond.name().to_owned(), Ratio::new(hits, n));
            }
        }
        let count = |rows: &[&Row], kind: DetectedAs, matched: bool| -> u32 {
            rows.iter()
                .flat_map(|r| &r.detections)
                .filter(|d| d.kind == kind && d.contact.is_some() == matched)
                .count() as u32
        };
        let precision = |kind| {
            let hits = count(&ran, kind, true);
            Ratio::new(hits, hits + count(&ran, kind, false))
        };
        let recall = |feature: fn(&Feature) -> bool| {
            let hit: u32 = ran
                .iter()
                .map(|r| {
                    // Each contact counts once, however many detections followed it.
                    let mut seen: Vec<(u8, Feature)> = r
                        .detections
                        .iter()
                        .filter_map(|d| d.contact)
                        .filter(|c| feature(&c.feature))
                        .map(|c| (c.leg, c.feature))
                        .collect();
                    seen.sort();
                    seen.dedup();
                    seen.len() as u32
                })
                .sum();
            let missed =
                ran.iter().flat_map(|r| &r.missed).filter(|c| feature(&c.feature)).count() as u32;
            Ratio::new(hit, hit + missed)
        };
        let first_two = || stairs.iter().flat_map(|r| &r.terrain).filter(|e| e.step <= 2);
        let sim_s: f64 = ran.iter().map(|r| r.timing.sim_s).sum();
        let wall_s: f64 = rows.iter().map(|r| r.timing.wall_s).sum();
        let mut commits: Vec<String> = rows.iter().map(|r| r.commit.clone()).collect();
        commits.sort();
        commits.dedup();
        Self {
            cases: rows.len() as u32,
            errors: (rows.len() - ran.len()) as u32,
            reached_top,
            cells,
            falls,
            refused: stairs.iter().filter(|r| r.outcome == Outcome::Refused).count() as u32,
            stuck: stairs.iter().filter(|r| r.outcome == Outcome::Stuck).count() as u32,
            flat_cases: flat.len() as u32,
            flat_false_stairs: count(&flat, DetectedAs::Stair, false),
            flat_fell: flat.iter().filter(|r| r.outcome == Outcome::Fell).count() as u32,
            stair_latency: spread(latencies(&ran, is_stair)),
            obstacle_latency: spread(latencies(&ran, is_obstacle)),
            stair_precision: precision(DetectedAs::Stair),
            obstacle_precision: precision(DetectedAs::Obstacle),
            stair_recall: recall(is_stair),
            obstacle_recall: recall(is_obstacle),
            rise_error: ErrorSpread::of(first_two().filter_map(|e| e.rise)),
            run_error: ErrorSpread::of(first_two().filter_map(|e| e.run)),
            sim_s,
            wall_s,
            cases_per_min_per_core: if wall_s > 0.0 {
                rows.len() as f64 * 60.0 / wall_s
            } else {
                0.0
            },
            sim_s_per_wall_s: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
            commits,
        }
    }
}

fn ms(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{v:.1} ms"))
}

fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The cells of one obstacle condition on their grid: the rises, the runs, and the cell at each.
struct Layout<'a> {
    rises: Vec<f64>,
    runs: Vec<f64>,
    cells: Vec<&'a Cell>,
}

impl<'a> Layout<'a> {
    fn of(t: &'a Totals, cond: ObstacleCondition) -> Option<Self> {
        let cells: Vec<&Cell> = t.cells.iter().filter(|c| c.obstacles == cond).collect();
        if cells.is_empty() {
            return None;
        }
        let rises = distinct(cells.iter().map(|c| c.rise));
        let runs = distinct(cells.iter().map(|c| c.run));
        Some(Self { rises, runs, cells })
    }

    fn at(&self, rise: f64, run: f64) -> Option<&'a Cell> {
        self.cells.iter().copied().find(|c| c.rise == rise && c.run == run)
    }

    /// `f` of every cell, rises as rows and runs as columns.
    fn map<T>(&self, f: impl Fn(Option<&Cell>) -> T) -> Vec<Vec<T>> {
        self.rises.iter().map(|&r| self.runs.iter().map(|&u| f(self.at(r, u))).collect()).collect()
    }
}

/// `top/cases` of a cell, "–" without one.
fn score(c: Option<&Cell>) -> String {
    c.map_or("–".into(), |c| format!("{}/{}", c.reached_top, c.cases))
}

/// The success table of one obstacle condition: rise down, run across, `top/cases` in each.
pub fn success_table(t: &Totals, cond: ObstacleCondition) -> Option<String> {
    let grid = Layout::of(t, cond)?;
    let mut s = String::from("| rise \\ run |");
    for run in &grid.runs {
        let _ = write!(s, " {run:.2} m |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(grid.runs.len()));
    s.push('\n');
    for (rise, row) in grid.rises.iter().zip(grid.map(score)) {
        let _ = write!(s, "| {rise:.2} m |");
        for cell in row {
            let _ = write!(s, " {cell} |");
        }
        s.push('\n');
    }
    Some(s)
}

/// `report.md`: the totals as tables.
pub fn markdown(t: &Totals, command: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Survey report\n");
    let _ = writeln!(
        s,
        "Made by `{command}` on commit {}: {} cases ({} could not run).\n",
        t.commits.join(", "),
        t.cases,
        t.errors
    );
    let _ = writeln!(s, "## Reached the top, by rise × run\n");
    for cond in [ObstacleCondition::None, ObstacleCondition::Bricks] {
        if let (Some(table), Some(r)) = (success_table(t, cond), t.reached_top.get(cond.name())) {
            let _ = writeln!(s, "Obstacles: {} — {} to the top.\n", cond.name(), r.text());
            let _ = writeln!(s, "{table}");
        }
    }
    let _ = writeln!(s, "## Failures\n");
    let _ = writeln!(s, "| cause | stair cases |\n|---|---|");
    for (cause, n) in &t.falls {
        let _ = writeln!(s, "| fell: {cause} | {n} |");
    }
    let _ = writeln!(s, "| refused a step (stood in front of it) | {} |", t.refused);
    let _ = writeln!(s, "| stuck (time ran out) | {} |\n", t.stuck);
    let _ = writeln!(s, "## Detection\n");
    let _ = writeln!(s, "| | stairs | obstacles |\n|---|---|---|");
    let _ = writeln!(
        s,
        "| latency, median | {} | {} |",
        ms(t.stair_latency.median_ms),
        ms(t.obstacle_latency.median_ms)
    );
    let _ = writeln!(
        s,
        "| latency, p95 | {} | {} |",
        ms(t.stair_latency.p95_ms),
        ms(t.obstacle_latency.p95_ms)
    );
    let _ = writeln!(
        s,
        "| precision (detections after a contact) | {} | {} |",
        t.stair_precision.text(),
        t.obstacle_precision.text()
    );
    let _ = writeln!(
        s,
        "| recall (contacts detected) | {} | {} |\n",
        t.stair_recall.text(),
        t.obstacle_recall.text()
    );
    let _ = writeln!(
        s,
        "Flat floor: {} cases, {} false stair detections, {} falls.\n",
        t.flat_cases, t.flat_false_stairs, t.flat_fell
    );
    let _ = writeln!(s, "## The staircase as felt (first two steps)\n");
    let _ = writeln!(
        s,
        "| | estimates | median error | p95 error | within 1 cm |\n|---|---|---|---|---|"
    );
    let _ = writeln!(s, "| rise | {} |", t.rise_error.text());
    let _ = writeln!(s, "| run | {} |\n", t.run_error.text());
    let _ = writeln!(s, "## Throughput\n");
    let _ = writeln!(
        s,
        "{:.0} s simulated in {:.0} s of case wall time: {:.1} cases per minute per core, {:.1} \
         simulated seconds per wall second per core.",
        t.sim_s, t.wall_s, t.cases_per_min_per_core, t.sim_s_per_wall_s
    );
    let _ = writeln!(
        s,
        "\nFigures: `success-none`, `success-bricks`, `latency-cdf`, `failures` (PNG and SVG)."
    );
    s
}

/// Writes the figures into `dir`.
pub fn figures(t: &Totals, rows: &[&Row], dir: &Path) -> Result<(), PlotError> {
    for cond in [ObstacleCondition::None, ObstacleCondition::Bricks] {
        let Some(grid) = Layout::of(t, cond) else { continue };
        let values = grid.map(|c| c.map(|c| f64::from(c.reached_top) / f64::from(c.cases)));
        let labels = grid.map(score);
        HeatMap::new(
            format!("Reached the top (obstacles: {})", cond.name()),
            "run (m)",
            "rise (m)",
        )
        .columns(grid.runs.iter().map(|r| format!("{r:.2}")).collect())
        .rows(grid.rises.iter().map(|r| format!("{r:.2}")).collect())
        .values(values)
        .labels(labels)
        .write(dir, &format!("success-{}", cond.name()))?;
    }
    let (sx, sy) = cdf(&latencies(rows, is_stair));
    let (ox, oy) = cdf(&latencies(rows, is_obstacle));
    let mut fig = TimeSeries::new(
        "Detection latency after the contact",
        "latency (ms)",
        "fraction detected within",
    )
    .y_range(0.0, 1.0);
    if !sx.is_empty() {
        fig = fig.series(Series::new("stairs", &sx, &sy).color(Color::BLUE));
    }
    if !ox.is_empty() {
        fig = fig.series(Series::new("obstacles", &ox, &oy).color(Color::RED));
    }
    if !sx.is_empty() || !ox.is_empty() {
        fig.write(dir, "latency-cdf")?;
    }
    let mut bars = Bars::new("Stair cases that did not reach the top, by cause", "cases");
    for (cause, n) in &t.falls {
        bars = bars.bar(format!("fell: {cause}"), f64::from(*n));
    }
    bars = bars.bar("refused", f64::from(t.refused));
    bars = bars.bar("stuck", f64::from(t.stuck));
    bars.write(dir, "failures")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_spread_takes_magnitudes_and_counts_the_centimetre() {
        let e = ErrorSpread::of([0.004, -0.02, -0.009, 0.0101].into_iter());
        assert_eq!(e.count, 4);
        assert_eq!(e.within_1cm, Ratio::new(2, 4));
        assert_eq!(e.p95_abs_m, Some(0.02));
        assert!(e.median_abs_m.is_some_and(|m| (0.009..=0.0101).contains(&m)));
        let none = ErrorSpread::of(std::iter::empty());
        assert_eq!((none.count, none.median_abs_m), (0, None));
    }
}
