//! Cases on every core, and the deterministic slice of them one machine of a cluster runs.
//!
//! Workers take the next case from a shared counter (so a slow case does not hold up the
//! others) and hand each finished row to the caller's thread, which writes it at once.

use crate::case::Case;
use crate::row::Row;
use crate::run::{run_case, Setup};
use std::str::FromStr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

/// Shard `index` (1-based) of `count`: the cases whose grid index is `index − 1` modulo
/// `count`. Interleaved rather than in blocks, so that every shard gets a mix of cells and
/// the shards take about as long.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// A `--shard` that is not `I/N` with 1 ≤ I ≤ N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard {0:?}: expected I/N with 1 <= I <= N (e.g. 3/8)")]
pub struct ShardError(String);

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, ShardError> {
        let bad = || ShardError(s.to_owned());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// The cases of `shard` (all without one).
pub fn shard(cases: Vec<Case>, shard: Option<Shard>) -> Vec<Case> {
    match shard {
        None => cases,
        Some(s) => cases.into_iter().filter(|c| c.index % s.count == s.index - 1).collect(),
    }
}

/// Runs `cases` on `jobs` threads; `on_row` gets every finished row on the calling thread, in
/// the order they finish. After `stop` is set, no new case starts and running ones end
/// without a row. Returns how many cases were interrupted.
pub fn run_all(
    setup: &Setup,
    cases: &[Case],
    jobs: usize,
    stop: &AtomicBool,
    mut on_row: impl FnMut(Row),
) -> usize {
    let next = AtomicUsize::new(0);
    let interrupted = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Row>();
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            let tx = tx.clone();
            let (next, interrupted) = (&next, &interrupted);
            scope.spawn(move || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else { break };
                match run_case(setup, case, stop) {
                    Ok(row) => {
                        if tx.send(row).is_err() {
                            break;
                        }
                    }
                    Err(_) => {
                        interrupted.fetch_add(1, Ordering::Relaxed);
                    }
                }
            });
        }
        drop(tx);
        for row in rx {
            on_row(row);
        }
    });
    interrupted.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_bad_ones_are_named() {
        assert_eq!("2/5".parse(), Ok(Shard { index: 2, count: 5 }));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains("I/N"), "{e}");
        }
    }
}
