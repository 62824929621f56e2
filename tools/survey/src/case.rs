//! The cases of a grid: every cell (obstacle condition × rise × run) times its seeds, then the
//! flat-floor cases, each with its parameters drawn from its own random stream, so that a case
//! is the same whichever shard, order or machine runs it.

use crate::grid::{Grid, ObstacleCondition, Range, BRICK_MARGIN_M};
use proprio_config::RobotConfig;
use proprio_sim::rng::Rng;
use proprio_sim::{ObstacleSpec, Scenario, Side, StairsSpec};
use serde::{Deserialize, Serialize};

/// The random stream of a case's parameter draws (the world's own noise uses others).
const STREAM: u64 = 0x5355_5256; // "SURV"

/// What a case runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// A staircase to climb.
    Stairs,
    /// A flat floor to trot on: every stair detection is false.
    Flat,
}

/// One brick of a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Brick {
    /// The tread it stands on (1-based).
    pub tread: u32,
    /// Its near face behind the tread's start (the riser below it), m.
    pub offset: f64,
    pub height: f64,
    pub length: f64,
    pub side: Side,
}

/// The simulated robot's truth factors drawn for a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mismatch {
    pub i1: f64,
    pub i2: f64,
    pub jr: f64,
    pub kt: f64,
    pub r: f64,
}

/// Everything that makes a case, as its result row reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseParams {
    pub kind: CaseKind,
    /// Obstacle condition of the cell (`none` on flat cases).
    pub obstacles: ObstacleCondition,
    /// Rise and run of the cell, m (0 on flat cases).
    pub rise: f64,
    pub run: f64,
    /// Steps (0 on flat cases).
    pub count: u32,
    /// Front toes at start to the first riser, m (0 on flat cases).
    pub start_distance: f64,
    pub friction: f64,
    pub sag_v_per_s: f64,
    pub truth: Mismatch,
    pub bricks: Vec<Brick>,
    /// Simulated duration, s.
    pub duration_s: f64,
}

/// One case: its place in the grid's order, its name, seed and parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Position in the grid's order (what `--shard` slices).
    pub index: usize,
    /// Unique and stable name, also the file name of its scenario.
    pub id: String,
    /// The seed of the cell (1..=seeds); the world's noise seed is derived from it and the
    /// cell, see [`Case::world_seed`].
    pub seed: u64,
    pub params: CaseParams,
}

fn draw(rng: &mut Rng, r: Range) -> f64 {
    r.min + (r.max - r.min) * rng.uniform()
}

fn draw_int(rng: &mut Rng, r: Range) -> u32 {
    let (lo, hi) = (r.min.ceil() as u64, r.max.floor() as u64);
    (lo + rng.below(hi.saturating_sub(lo) + 1)) as u32
}

/// Every case of `grid` with `seeds` seeds per cell, in order.
pub fn cases(grid: &Grid, seeds: u32) -> Vec<Case> {
    let mut out = Vec::new();
    let st = &grid.stairs;
    for &condition in &st.obstacles {
        for &rise in &st.rise {
            for &run in &st.run {
                for seed in 1..=u64::from(seeds) {
                    let id = format!(
                        "{}-rise{:03.0}-run{:03.0}-s{seed}",
                        condition.name(),
                        rise * 1000.0,
                        run * 1000.0
                    );
                    let mut rng = Rng::new(seed, STREAM ^ hash(&id));
                    let params = stair_params(grid, condition, rise, run, &mut rng);
                    out.push(Case { index: out.len(), id, seed, params });
                }
            }
        }
    }
    for seed in 1..=u64::from(grid.flat.cases) {
        let id = format!("flat-s{seed}");
        let mut rng = Rng::new(seed, STREAM ^ hash(&id));
        let (friction, sag_v_per_s, truth) = conditions(grid, &mut rng);
        let params = CaseParams {
            kind: CaseKind::Flat,
            obstacles: ObstacleCondition::None,
            rise: 0.0,
            run: 0.0,
            count: 0,
            start_distance: 0.0,
            friction,
            sag_v_per_s,
            truth,
            bricks: Vec::new(),
            duration_s: grid.flat.duration_s,
        };
        out.push(Case { index: out.len(), id, seed, params });
    }
    out
}

/// FNV-1a of a case id: its random stream, independent of its position in the grid.
fn hash(id: &str) -> u64 {
    id.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

fn conditions(grid: &Grid, rng: &mut Rng) -> (f64, f64, Mismatch) {
    let k = &grid.conditions;
    let friction = draw(rng, k.friction);
    let sag = draw(rng, k.sag_v_per_s);
    let m = k.truth_mismatch;
    let mut f = || 1.0 + m * (2.0 * rng.uniform() - 1.0);
    let truth = Mismatch { i1: f(), i2: f(), jr: f(), kt: f(), r: f() };
    (friction, sag, truth)
}

fn stair_params(
    grid: &Grid,
    condition: ObstacleCondition,
    rise: f64,
    run: f64,
    rng: &mut Rng,
) -> CaseParams {
    let st = &grid.stairs;
    let count = draw_int(rng, st.count);
    let start_distance = draw(rng, st.start_distance);
    let (friction, sag_v_per_s, truth) = conditions(grid, rng);
    let mut bricks = Vec::new();
    if condition == ObstacleCondition::Bricks {
        let b = &grid.bricks;
        // Treads 1..count-1 (the top of the last step is the landing); distinct, in order.
        let treads = count.saturating_sub(1);
        let n = draw_int(rng, b.count).min(treads);
        let mut free: Vec<u32> = (1..=treads).collect();
        for _ in 0..n {
            let k = rng.below(free.len() as u64) as usize;
            let tread = free.swap_remove(k);
            let room = (run - b.length - 2.0 * BRICK_MARGIN_M).max(0.0);
            let offset = BRICK_MARGIN_M + room * rng.uniform();
            let height = draw(rng, b.height);
            let side = b.sides[rng.below(b.sides.len() as u64) as usize];
            bricks.push(Brick { tread, offset, height, length: b.length, side });
        }
        bricks.sort_by_key(|b| b.tread);
    }
    CaseParams {
        kind: CaseKind::Stairs,
        obstacles: condition,
        rise,
        run,
        count,
        start_distance,
        friction,
        sag_v_per_s,
        truth,
        bricks,
        duration_s: grid.survey.duration_s,
    }
}

impl Case {
    /// The world's noise seed: the cell's seed, spread over cells so that no two cases share
    /// their sensor noise.
    pub fn world_seed(&self) -> u64 {
        hash(&self.id)
    }

    /// The scenario of this case, for `robot` (whose hips set where the first riser is).
    /// Everything not drawn keeps the scenario defaults (docs/scenarios.md).
    pub fn scenario(&self, robot: &RobotConfig) -> Scenario {
        let p = &self.params;
        let mut s = Scenario::default();
        s.world.friction = p.friction;
        s.power.sag_v_per_s = p.sag_v_per_s;
        s.truth.i1 = p.truth.i1;
        s.truth.i2 = p.truth.i2;
        s.truth.jr = p.truth.jr;
        s.truth.kt = p.truth.kt;
        s.truth.r = p.truth.r;
        s.run.duration_s = p.duration_s;
        s.run.seed = self.world_seed();
        if p.kind == CaseKind::Stairs {
            let front_toe_x = s.robot.start_x + robot.body.hip_x + s.robot.toe_x;
            let start_x = front_toe_x + p.start_distance;
            s.world.stairs = Some(StairsSpec { start_x, rise: p.rise, run: p.run, count: p.count });
            s.world.obstacles = p
                .bricks
                .iter()
                .map(|b| ObstacleSpec {
                    // Tread n spans [start_x + (n−1)·run, start_x + n·run].
                    x: start_x + f64::from(b.tread - 1) * p.run + b.offset,
                    height: b.height,
                    length: b.length,
                    side: b.side,
                })
                .collect();
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_config::Validate;
    use std::path::Path;

    fn grid() -> Grid {
        let text = include_str!("../../../config/survey/default.toml");
        Grid::parse(Path::new("default.toml"), text).expect("the default grid parses")
    }

    fn robot() -> RobotConfig {
        let text = include_str!("../../../config/robot.toml");
        proprio_config::parse(Path::new("robot.toml"), text).expect("robot.toml parses")
    }

    #[test]
    fn the_default_grid_gives_every_cell_its_seeds_and_valid_scenarios() {
        let g = grid();
        let all = cases(&g, 3);
        let cells = g.stairs.rise.len() * g.stairs.run.len() * g.stairs.obstacles.len();
        assert_eq!(all.len(), cells * 3 + g.flat.cases as usize);
        let robot = robot();
        let mut ids = std::collections::BTreeSet::new();
        for (i, c) in all.iter().enumerate() {
            assert_eq!(c.index, i);
            assert!(ids.insert(c.id.clone()), "{} twice", c.id);
            let s = c.scenario(&robot);
            let mut check = proprio_config::Check::new(Path::new(&c.id));
            s.validate(&mut check);
            check.finish().unwrap_or_else(|e| panic!("{}: {e}", c.id));
            let p = &c.params;
            if let Some(st) = s.world.stairs {
                let toes = robot.body.hip_x + s.robot.toe_x;
                assert!((st.start_x - toes - p.start_distance).abs() < 1e-12);
                assert!((6..=12).contains(&p.count));
                for (b, o) in p.bricks.iter().zip(&s.world.obstacles) {
                    // On its tread, clear of both ends.
                    let tread_start = st.start_x + f64::from(b.tread - 1) * st.run;
                    assert!(b.tread >= 1 && b.tread < st.count);
                    assert!(o.x >= tread_start + BRICK_MARGIN_M - 1e-12);
                    assert!(o.x + o.length <= tread_start + st.run - BRICK_MARGIN_M + 1e-12);
                }
                let mut treads: Vec<u32> = p.bricks.iter().map(|b| b.tread).collect();
                treads.dedup();
                assert_eq!(treads.len(), p.bricks.len(), "two bricks on one tread");
            }
            for f in [p.truth.i1, p.truth.i2, p.truth.jr, p.truth.kt, p.truth.r] {
                assert!((f - 1.0).abs() <= g.conditions.truth_mismatch + 1e-12);
            }
        }
    }

    #[test]
    fn a_case_is_the_same_whatever_else_the_grid_holds() {
        let g = grid();
        let mut fewer = g.clone();
        fewer.stairs.rise.retain(|&r| r == 0.15);
        let a = cases(&g, 2);
        let b = cases(&fewer, 2);
        let find = |v: &[Case], id: &str| v.iter().find(|c| c.id == id).cloned().unwrap();
        let id = &b[0].id;
        assert_eq!(find(&a, id).params, find(&b, id).params);
        assert_eq!(find(&a, id).world_seed(), find(&b, id).world_seed());
    }
}
