//! `proprio-survey`: the paper's experiment survey (Ren & Johnson, IV: "an experiment survey on
//! stairs of various dimensions and surface conditions" with random obstacles) on the
//! simulated robot, in lockstep.
//!
//! - [`grid`] — the grid file: rises × runs × obstacle conditions, what is drawn per case.
//! - [`case`] — the grid's cases, each with its parameters drawn from a stream of its own and
//!   its scenario, which `proprio sim --in-process --scenario` re-runs alone.
//! - [`run`] — one case in lockstep (board, gateway core, behavior and observer on the
//!   simulated clock), a panic caught at the case boundary.
//! - [`score`] — detections matched to the world's first contacts; outcome and fall cause.
//! - [`row`] — a case's result row and the `results.jsonl` file.
//! - [`pool`] — cases on every core, a deterministic shard of them for a cluster.
//! - [`report`] — totals, `report.md` and the figures.

pub mod case;
pub mod grid;
pub mod pool;
pub mod report;
pub mod row;
pub mod run;
pub mod score;

pub use case::{cases, Case, CaseKind, CaseParams};
pub use grid::Grid;
pub use pool::{run_all, shard, Shard, ShardError};
pub use report::Totals;
pub use row::Row;
pub use run::{run_case, Setup};
