//! `proprio survey`: the experiment survey over stair sizes, obstacles and conditions
//! (`tools/survey`), on every core of this machine or on one shard of a cluster, and
//! `proprio survey merge` to join the shards.
//!
//! Files in `--out DIR`: `grid.toml` (the grid used), `cases/<id>.toml` (every case's
//! scenario, for `proprio sim --in-process --scenario`), `results.jsonl` (a row per finished
//! case, appended and flushed as each finishes), `report.md` and the figures.

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use proprio_config::RobotConfig;
use proprio_gateway::config::GatewayConfig;
use proprio_gateway::Limits;
use proprio_lockstep::Answering;
use proprio_survey::report::{figures, markdown};
use proprio_survey::row::{self, Row};
use proprio_survey::score::Outcome;
use proprio_survey::{cases, run_all, shard, Case, Grid, Setup, Shard, Totals};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;
use tracing::{info, warn};

/// `proprio survey` arguments.
#[derive(clap::Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SurveyArgs {
    #[command(subcommand)]
    pub command: Option<SurveyCommand>,
    /// The grid (every key commented in the default).
    #[arg(long, default_value = "config/survey/default.toml")]
    pub grid: PathBuf,
    /// Seeds per cell (overrides the grid's survey.seeds), 1 to 1000.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub seeds: Option<u32>,
    /// Cases run at once (default: the machine's cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Run only shard I of N (1-based; cases I−1, I−1+N, …), for a cluster.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Output directory (default survey/<UTC timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the survey in --out: skip the cases already in its results.jsonl.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// Print the totals as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// `proprio survey merge`.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum SurveyCommand {
    /// Join the results of shards (or of any surveys of the same grid) into one directory,
    /// with its report.
    Merge {
        /// Where to write the joined results.
        #[arg(long)]
        out: PathBuf,
        /// Print the totals as JSON on stdout.
        #[arg(long)]
        json: bool,
        /// The survey directories to join.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
}

/// The configuration the cases run with.
#[derive(clap::Args, Debug, Clone)]
pub struct ConfigArgs {
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gaits and the climb's numbers.
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Observer settings.
    #[arg(long, default_value = "config/observer.toml")]
    pub observer_config: PathBuf,
    /// Gateway settings (command timeout, PWM limits, answer wait).
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
}

impl ConfigArgs {
    fn setup(&self) -> anyhow::Result<Setup> {
        let robot: RobotConfig = proprio_config::load(&self.robot)?;
        let gateway: GatewayConfig = proprio_config::load(&self.gateway_config)?;
        Ok(Setup {
            limits: Limits::from_config(&gateway, &robot),
            answering: Answering::for_wait_us(gateway.bus.answer_wait_us),
            gait: proprio_config::load(&self.gait)?,
            observer: proprio_config::load(&self.observer_config)?,
            robot,
        })
    }
}

const RESULTS: &str = "results.jsonl";

pub fn run(args: &SurveyArgs) -> anyhow::Result<()> {
    if let Some(SurveyCommand::Merge { out, json, dirs }) = &args.command {
        return merge(out, dirs, *json);
    }
    let grid = Grid::load(&args.grid)?;
    let seeds = args.seeds.unwrap_or(grid.survey.seeds);
    let setup = args.config.setup()?;
    let all = shard(cases(&grid, seeds), args.shard);
    let out = match &args.out {
        Some(o) => o.clone(),
        None => PathBuf::from("survey").join(crate::sim::utc_stamp(std::time::SystemTime::now())),
    };
    let results = out.join(RESULTS);
    if results.exists() && !args.resume {
        bail!(
            "{} already holds a survey: --resume to continue it, or another --out",
            out.display()
        );
    }
    std::fs::create_dir_all(out.join("cases"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::copy(&args.grid, out.join("grid.toml"))
        .with_context(|| format!("cannot copy {} into {}", args.grid.display(), out.display()))?;
    let done = row::read(&results)?;
    let pending: Vec<Case> = all.iter().filter(|c| !done.contains_key(&c.id)).cloned().collect();
    for case in &all {
        write_case(&out, case, &setup.robot)?;
    }
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |j| j as usize,
    );
    info!(
        cases = all.len(),
        already_done = all.len() - pending.len(),
        to_run = pending.len(),
        jobs,
        out = %out.display(),
        "survey starting"
    );

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("cannot install signal handler")?;
    }
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&results)
        .with_context(|| format!("cannot open {}", results.display()))?;
    let bar = ProgressBar::new(pending.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} cases, ETA {eta} · {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (mut finished, mut top, mut stairs) = (0u32, 0u32, 0u32);
    let mut write_error = None;
    let start = Instant::now();
    let interrupted = run_all(&setup, &pending, jobs, &stop, |row: Row| {
        if let Err(e) = row::append(&mut file, &row) {
            write_error.get_or_insert(e);
        }
        finished += 1;
        if row.params.kind == proprio_survey::CaseKind::Stairs && row.outcome != Outcome::Error {
            stairs += 1;
            top += u32::from(row.outcome == Outcome::ReachedTop);
        }
        bar.set_message(format!("{top}/{stairs} stair cases to the top"));
        bar.inc(1);
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        bail!("cannot write {}: {e}", results.display());
    }
    info!(finished, wall_s = start.elapsed().as_secs_f64(), "survey cases finished");
    let rows = row::read(&results)?;
    let command = command_line();
    let totals = report(&out, &rows, &command, args.json)?;
    if interrupted > 0 || pending.len() > finished as usize {
        bail!(
            "interrupted: {} of {} cases finished; `--resume --out {}` runs the rest",
            rows.len(),
            all.len(),
            out.display()
        );
    }
    if totals.errors > 0 {
        bail!("{} cases could not run (outcome \"error\" in {})", totals.errors, results.display());
    }
    Ok(())
}

/// The command line, for the report's header.
fn command_line() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("proprio {}", args.join(" "))
}

/// A case's scenario file, with how to re-run it.
fn write_case(out: &Path, case: &Case, robot: &RobotConfig) -> anyhow::Result<()> {
    let path = out.join("cases").join(format!("{}.toml", case.id));
    let text = toml::to_string(&case.scenario(robot))
        .with_context(|| format!("cannot write case {} as TOML", case.id))?;
    let header = format!(
        "# proprio survey case {} (grid index {}). Re-run it alone, deterministically, with\n\
         #   proprio sim --in-process --scenario {}\n\n",
        case.id,
        case.index,
        path.display()
    );
    std::fs::write(&path, header + &text)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Writes report.md and the figures, prints the summary; returns the totals.
fn report(
    out: &Path,
    rows: &BTreeMap<String, Row>,
    command: &str,
    json: bool,
) -> anyhow::Result<Totals> {
    let ordered = row::ordered(rows);
    let totals = Totals::of(&ordered);
    let md = markdown(&totals, command);
    std::fs::write(out.join("report.md"), &md)
        .with_context(|| format!("cannot write {}", out.join("report.md").display()))?;
    if let Err(e) = figures(&totals, &ordered, out) {
        warn!(error = %e, "cannot draw the survey's figures");
    }
    if json {
        let mut stdout = std::io::stdout().lock();
        let _ = writeln!(stdout, "{}", serde_json::to_string_pretty(&totals)?);
    } else {
        eprintln!("{md}");
    }
    info!(report = %out.join("report.md").display(), "survey report written");
    Ok(totals)
}

/// `proprio survey merge`: the union of the directories' rows (by case id), in grid order.
fn merge(out: &Path, dirs: &[PathBuf], json: bool) -> anyhow::Result<()> {
    let mut rows: BTreeMap<String, Row> = BTreeMap::new();
    std::fs::create_dir_all(out.join("cases"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    for dir in dirs {
        let file = dir.join(RESULTS);
        if !file.exists() {
            bail!("{} has no {RESULTS}: not a survey directory", dir.display());
        }
        for (id, row) in row::read(&file)? {
            let case = dir.join("cases").join(format!("{id}.toml"));
            if case.exists() {
                std::fs::copy(&case, out.join("cases").join(format!("{id}.toml")))
                    .with_context(|| format!("cannot copy {}", case.display()))?;
            }
            if let Some(old) = rows.get(&id) {
                if old.params != row.params {
                    bail!("case {id} differs between the directories: not the same grid");
                }
            }
            rows.insert(id, row);
        }
        let grid = dir.join("grid.toml");
        if grid.exists() && !out.join("grid.toml").exists() {
            std::fs::copy(&grid, out.join("grid.toml"))?;
        }
    }
    let mut file = std::fs::File::create(out.join(RESULTS))
        .with_context(|| format!("cannot create {}", out.join(RESULTS).display()))?;
    for r in row::ordered(&rows) {
        row::append(&mut file, r)?;
    }
    let totals = report(out, &rows, &command_line(), json)?;
    if totals.errors > 0 {
        bail!("{} cases could not run (outcome \"error\")", totals.errors);
    }
    Ok(())
}
