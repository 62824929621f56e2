//! One line of `results.jsonl`: a case, what happened and how it was scored; and the file's
//! reading, appending and merging.
//!
//! Rows are deterministic for a case except [`Timing::wall_s`]: the same case gives the same
//! row on any shard, thread or machine of the same build.

use crate::case::{Case, CaseParams};
use crate::score::{Contact, FallCause, Matched, Outcome};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;

/// Simulated and wall time of a case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Simulated time the case ran, s.
    pub sim_s: f64,
    /// Wall-clock time it took, s (the one field that differs between runs).
    pub wall_s: f64,
}

/// One step of the felt staircase against the true one: estimate − truth, m, `None` where
/// the behavior measured nothing of it (`proprio_terrain`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TerrainError {
    pub step: usize,
    pub rise: Option<f64>,
    pub run: Option<f64>,
}

/// One case's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Position of the case in the grid's order.
    pub index: usize,
    /// The case's name; its scenario is `cases/<id>.toml` beside `results.jsonl`.
    pub id: String,
    /// The cell's seed (1..=seeds) and the world's noise seed derived from it.
    pub seed: u64,
    pub world_seed: u64,
    pub params: CaseParams,
    pub outcome: Outcome,
    /// Why it fell and when (simulated s), if it did.
    pub fall_cause: Option<FallCause>,
    pub fall_t: Option<f64>,
    pub stairs_climbed: u32,
    pub stair_count: u32,
    /// The behavior's mode at the end (`trot`, `bound_front`, …, `done`).
    pub final_mode: String,
    /// Every stair and obstacle detection, matched to the contact it followed or false.
    pub detections: Vec<Matched>,
    /// Contacts with a stair or obstacle that no detection followed.
    pub missed: Vec<Contact>,
    pub timing: Timing,
    /// The staircase as the behavior felt it, against the case's: one entry per step it
    /// measured something of (empty on the flat floor).
    #[serde(default)]
    pub terrain: Vec<TerrainError>,
    /// The project's version and commit that produced the row.
    pub version: String,
    pub commit: String,
    /// Why the case could not run (outcome `error`).
    pub error: Option<String>,
}

impl Row {
    /// The row of a case that could not run.
    pub fn error(case: &Case, error: String, wall_s: f64) -> Self {
        Self {
            index: case.index,
            id: case.id.clone(),
            seed: case.seed,
            world_seed: case.world_seed(),
            params: case.params.clone(),
            outcome: Outcome::Error,
            fall_cause: None,
            fall_t: None,
            stairs_climbed: 0,
            stair_count: case.params.count,
            final_mode: String::new(),
            detections: Vec::new(),
            missed: Vec::new(),
            timing: Timing { sim_s: 0.0, wall_s },
            terrain: Vec::new(),
            version: env!("CARGO_PKG_VERSION").into(),
            commit: env!("PROPRIO_COMMIT").into(),
            error: Some(error),
        }
    }
}

/// Why a results file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    #[error("{file}: cannot read: {error}")]
    Io { file: String, error: std::io::Error },
    #[error("{file} line {line}: not a result row: {error}")]
    Parse { file: String, line: usize, error: serde_json::Error },
}

/// The rows of a `results.jsonl`, by case id (a later row of the same id replaces an earlier
/// one). A missing file has none. A last line cut short (the run was killed while writing it)
/// is skipped, as its case simply did not finish; any other bad line is an error.
pub fn read(file: &Path) -> Result<BTreeMap<String, Row>, RowsError> {
    let name = file.display().to_string();
    let f = match std::fs::File::open(file) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(error) => return Err(RowsError::Io { file: name, error }),
    };
    let lines: Vec<String> = BufReader::new(f)
        .lines()
        .collect::<Result<_, _>>()
        .map_err(|error| RowsError::Io { file: name.clone(), error })?;
    let mut rows = BTreeMap::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Row>(line) {
            Ok(row) => {
                rows.insert(row.id.clone(), row);
            }
            Err(e) if i + 1 == lines.len() && e.is_eof() => {}
            Err(error) => return Err(RowsError::Parse { file: name, line: i + 1, error }),
        }
    }
    Ok(rows)
}

/// Appends one row as a line and flushes it, so that a finished case survives a kill.
pub fn append(out: &mut impl Write, row: &Row) -> std::io::Result<()> {
    let line = serde_json::to_string(row).map_err(std::io::Error::other)?;
    out.write_all(line.as_bytes())?;
    out.write_all(b"\n")?;
    out.flush()
}

/// The rows in grid order.
pub fn ordered(rows: &BTreeMap<String, Row>) -> Vec<&Row> {
    let mut v: Vec<&Row> = rows.values().collect();
    v.sort_by_key(|r| r.index);
    v
}
