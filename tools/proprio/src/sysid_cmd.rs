//! `proprio sysid RECORDING [--params I1,I2,Kt,Jr,R,delay] [--starts N] [--json]`: the paper's
//! system identification (II.B) on a recording — the legs' inertias, torque constant, armature
//! resistance, rotor inertia and board delay, from legs swinging in free air (record
//! `config/scenarios/free-swing-ramp.toml` with `proprio sim`).
//!
//! The fit is `proprio-sysid`'s: a linear least-squares stage seeds N bounded Nelder–Mead
//! starts on the paper's cost (mean position error per update of short predictions from the
//! recorded PWM and supply); bounds and settings are in `config/sysid.toml`. The board's
//! input is rebuilt from the recorded commands paired by `Command::state_seq`, shifted by
//! `--link-lag-ticks` (default from sysid.toml: 2, the runtime's — the gateway answers the
//! next state with a command, the board applies it at its next tick), so the delay found is
//! the board's own actuation delay, the value robot.toml's `actuation.delay_ms` means.
//!
//! Prints a progress bar (stderr), each start's result, their spread and the estimate against
//! the nominal values (`--json`: one JSON document instead), and writes the estimate as a
//! robot.toml fragment next to the recording (`sysid-robot.toml`, or `--out`).
//!
//! A recording whose recorder dropped messages is refused unless `--allow-gaps`; with it, the
//! fit uses only the gap-free segments (a missing state splits the data, a missing command
//! leaves its ticks out), and says how much was missing.
//!
//! Data it cannot use is refused unless `--force`: a recording whose world's truth has a toe or
//! the body touching the terrain (the legs were not swinging free: a free-swing run holds the
//! body up, `[world] fixed_body = true`), and an estimate that is not physical (an inertia,
//! the torque constant or the resistance not positive, a negative delay) — then no fragment is
//! written.

use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use proprio_bus::LinkHealth;
use proprio_config::{cli, RobotConfig};
use proprio_recording::Recording;
use proprio_sim::Event;
use proprio_sysid::{
    identify, recording_gaps, robot_toml_fragment, DataOptions, Dataset, FitRequest, Param,
    Progress, Report, SysidConfig, Values,
};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct SysidArgs {
    /// The recording (a `recording.mcap` of legs swinging in free air, e.g. `proprio sim` on
    /// `config/scenarios/free-swing-ramp.toml`).
    pub recording: PathBuf,
    /// Parameters to fit, comma-separated, from I1, I2, Kt, Jr, R, delay (the others keep
    /// robot.toml's values). I1 and Jr together are fitted as their sum: the model cannot
    /// tell them apart.
    #[arg(long, default_value = "I1,I2,Kt,Jr,R,delay")]
    pub params: String,
    /// Nelder–Mead starts, 1 to 64 [default: sysid.toml's `fit.starts`].
    #[arg(long, value_parser = cli::count(proprio_sysid::config::STARTS))]
    pub starts: Option<usize>,
    /// Seed of the random starts [default: sysid.toml's `fit.seed`].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Ticks from a command's state to the board's delay line, 0 to 8 [default: the lag most
    /// of the recording's answers had, as its gateway measured it (`/link` `command_lag`), else
    /// sysid.toml's `fit.link_lag_ticks`].
    #[arg(long, value_parser = cli::count(proprio_sysid::config::LINK_LAG_TICKS))]
    pub link_lag_ticks: Option<usize>,
    /// Fit a recording whose recorder dropped messages, using only its gap-free segments.
    #[arg(long)]
    pub allow_gaps: bool,
    /// The nominal robot (unfitted parameters, masses, friction, the gateway's PWM limit).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Bounds and fit settings.
    #[arg(long, default_value = "config/sysid.toml")]
    pub sysid_config: PathBuf,
    /// Where to write the robot.toml fragment [default: sysid-robot.toml next to the recording].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the result as one JSON object (no table, no progress bar).
    #[arg(long)]
    pub json: bool,
    /// Fit a recording that is not a free-swing run (its truth has contacts with the
    /// terrain), and write an estimate that is not physical.
    #[arg(long)]
    pub force: bool,
}

/// Why a recording is not a free-swing identification run: the first contact with the
/// terrain in its truth, if any (a recording without truth — a real robot's — passes).
fn not_free_swing(rec: &Recording) -> Option<String> {
    rec.truth.iter().find_map(|(_, e)| match e.event {
        Event::ToeFirstContact { leg, kind } => {
            Some(format!("toe {leg} touched the {kind} at {:.3} s", e.time_s))
        }
        Event::BodyContact { kind } => {
            Some(format!("the body touched the {kind} at {:.3} s", e.time_s))
        }
        _ => None,
    })
}

/// The parameters of an estimate that are not physical, in words (none: it is).
fn unphysical(v: &Values) -> Vec<String> {
    let mut bad = Vec::new();
    for (name, value) in [("I1", v.i1), ("I2", v.i2), ("Jr", v.jr), ("Kt", v.kt), ("R", v.r)] {
        if !(value.is_finite() && value > 0.0) {
            bad.push(format!("{name} = {value:.4e}"));
        }
    }
    if !(v.delay_ms.is_finite() && v.delay_ms >= 0.0) {
        bad.push(format!("delay = {:.3} ms", v.delay_ms));
    }
    bad
}

pub fn run(a: &SysidArgs) -> anyhow::Result<()> {
    let params = Param::parse_list(&a.params).map_err(anyhow::Error::msg)?;
    let robot: RobotConfig = proprio_config::load(&a.robot)
        .context("cannot load the robot description (pass --robot FILE)")?;
    let mut config: SysidConfig = proprio_config::load(&a.sysid_config)
        .context("cannot load the sysid settings (pass --sysid-config FILE)")?;
    if let Some(n) = a.starts {
        config.fit.starts = n;
    }
    if let Some(s) = a.seed {
        config.fit.seed = s;
    }
    if let Some(l) = a.link_lag_ticks {
        config.fit.link_lag_ticks = l;
    }
    proprio_config::check_overrides(
        &config,
        &a.sysid_config,
        &[
            ("fit.starts", "--starts", a.starts.is_some()),
            ("fit.link_lag_ticks", "--link-lag-ticks", a.link_lag_ticks.is_some()),
        ],
    )?;

    let rec = Recording::open(&a.recording)
        .with_context(|| format!("cannot read the recording {}", a.recording.display()))?;
    let dropped = rec.dropped();
    let source = a.recording.display().to_string();
    if let Some(warning) =
        recording_gaps(&source, dropped.total(), dropped.state, dropped.command, a.allow_gaps)?
    {
        eprintln!("proprio sysid: {warning}");
    }
    if let Some(contact) = not_free_swing(&rec) {
        if !a.force {
            bail!(
                "{}: not a free-swing identification run ({contact}): sysid needs legs \
                 swinging in free air (e.g. `proprio sim --in-process --scenario \
                 config/scenarios/free-swing-ramp.toml`); --force to fit it anyway",
                a.recording.display()
            );
        }
        warn(&format!("not a free-swing run ({contact}); fitting it anyway (--force)"));
    }
    let lag_from = match (a.link_lag_ticks, measured_lag(&rec.link)) {
        (Some(_), _) => "--link-lag-ticks",
        (None, None) => "sysid.toml",
        (None, Some((lag, share))) => {
            if lag != config.fit.link_lag_ticks && !a.json {
                eprintln!(
                    "proprio sysid: the recording's gateway measured a link lag of {lag} ticks \
                     ({:.1} % of its answers); fitting with it, not sysid.toml's {}",
                    share * 100.0,
                    config.fit.link_lag_ticks
                );
            }
            config.fit.link_lag_ticks = lag;
            "recording"
        }
    };
    let states: Vec<_> = rec.states.iter().map(|(_, s)| *s).collect();
    let commands: Vec<_> = rec.commands.iter().map(|(_, c)| *c).collect();
    if states.is_empty() || commands.is_empty() {
        bail!(
            "{}: {} states and {} commands: sysid needs both",
            a.recording.display(),
            states.len(),
            commands.len()
        );
    }
    let data = Dataset::from_bus(
        &states,
        &commands,
        &DataOptions::runtime(&robot, config.fit.link_lag_ticks),
    );
    if data.missing_states > 0 && !a.json {
        eprintln!(
            "proprio sysid: note: {} states missing (link losses); the fit uses the {} gap-free \
             segments",
            data.missing_states,
            data.segments.len()
        );
    }

    let req = FitRequest {
        data: &data,
        nominal: robot.leg_params(),
        nominal_delay_ms: robot.actuation.delay_ms,
        params,
        config: config.clone(),
    };
    let bar = if a.json { ProgressBar::hidden() } else { ProgressBar::new(0) };
    bar.set_style(
        ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} evaluations ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let report = identify(&req, |p| match p {
        Progress::Linear => bar.set_message("linear stage"),
        Progress::Start { start, starts, evaluations, max_evaluations, best } => {
            bar.set_length(max_evaluations as u64);
            bar.set_position(evaluations as u64);
            bar.set_message(format!("start {}/{starts}, cost {best:.3e}", start + 1));
        }
    })?;
    bar.finish_and_clear();

    let bad = unphysical(&report.estimate);
    if !bad.is_empty() {
        if !a.force {
            bail!(
                "{}: the estimate is not physical ({}): no fragment written; the data cannot \
                 identify these parameters (--force to write it anyway)",
                a.recording.display(),
                bad.join(", ")
            );
        }
        warn(&format!("the estimate is not physical ({}); writing it (--force)", bad.join(", ")));
    }
    let out = a.out.clone().unwrap_or_else(|| {
        a.recording.parent().unwrap_or_else(|| std::path::Path::new(".")).join("sysid-robot.toml")
    });
    let fragment = robot_toml_fragment(&report, &a.recording.display().to_string());
    std::fs::write(&out, &fragment)
        .with_context(|| format!("cannot write the robot.toml fragment {}", out.display()))?;

    if a.json {
        let mut v = serde_json::to_value(&report)?;
        v["fragment"] = serde_json::Value::String(out.display().to_string());
        v["recording"] = serde_json::Value::String(a.recording.display().to_string());
        v["recorder_dropped"] = serde_json::json!(dropped.total());
        v["link_lag_ticks"] = serde_json::json!(config.fit.link_lag_ticks);
        v["link_lag_from"] = serde_json::json!(lag_from);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&report);
        println!("\nrobot.toml fragment: {}", out.display());
    }
    Ok(())
}

/// The link lag the recording's gateway measured: the most common lag of its last link health
/// (`command_lag` is cumulative), if it counted any answer and the lag is one sysid fits with.
fn measured_lag(link: &[(u64, LinkHealth)]) -> Option<(usize, f64)> {
    let (_, health) = link.last()?;
    let (lag, share) = health.command_lag.most_common()?;
    proprio_sysid::config::LINK_LAG_TICKS.contains(&lag).then_some((lag, share))
}

/// A warning on stderr, best effort (also with `--json`, whose document is on stdout).
fn warn(message: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "proprio sysid: warning: {message}");
}

fn print_table(r: &Report) {
    println!(
        "data: {} samples in {} gap-free segments ({} states missing, {} without command); \
         cost: {} windows of {} ms",
        r.samples, r.segments, r.missing_states, r.missing_commands, r.windows, r.horizon_ms
    );
    let l = &r.linear;
    println!(
        "linear stage: I1+Jr {:.4e}, I2 {:.4e}, Kt {:.4}, R {:.4}, delay {:.1} ms ({} equations)",
        l.i1_plus_jr, l.i2, l.kt, l.r, l.delay_ms, l.rows
    );
    let w = 12;
    print!("\n{:<16}", "start");
    for c in &r.coords {
        print!("{c:>w$}");
    }
    println!("{:>12}{:>7}{:>10}", "cost (rad)", "evals", "converged");
    for (i, s) in r.starts.iter().enumerate() {
        let mark = if i == r.best { "*" } else { " " };
        print!("{:<16}", format!("{mark}{} {:?}", i + 1, s.origin).to_lowercase());
        for v in &s.result {
            print!("{:>w$}", fmt(*v));
        }
        println!("{:>12.4e}{:>7}{:>10}", s.cost, s.evaluations, s.converged);
    }
    print!("{:<16}", "spread (rel.)");
    for s in &r.spread {
        print!("{:>w$}", format!("{:.2e}", s.relative));
    }
    println!();
    print!("{:<16}", "nominal");
    for c in &r.coords {
        let v = match c.as_str() {
            "I1+Jr" => r.nominal.i1 + r.nominal.jr,
            name => Param::parse(name).map_or(f64::NAN, |p| r.nominal.get(p)),
        };
        print!("{:>w$}", fmt(v));
    }
    println!("{:>12.4e}", r.nominal_cost);
    print!("{:<16}", "unit");
    for u in &r.units {
        print!("{u:>w$}");
    }
    println!();
    for n in &r.notes {
        println!("note: {n}");
    }
}

fn fmt(v: f64) -> String {
    if v.abs() < 0.01 {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_is_the_one_most_answers_of_the_last_link_health_had() {
        assert_eq!(measured_lag(&[]), None, "no link health: sysid.toml's lag");
        let mut early = LinkHealth::default();
        early.command_lag.ticks[1] = 10;
        let mut last = early;
        last.command_lag.ticks[2] = 30;
        assert_eq!(measured_lag(&[(1, early), (2, last)]), Some((2, 0.75)));
        let none = LinkHealth::default();
        assert_eq!(measured_lag(&[(1, early), (2, none)]), None, "no answer counted");
    }

    #[test]
    fn an_estimate_with_a_negative_inertia_is_not_physical() {
        let good = Values { i1: 1e-4, i2: 2e-4, kt: 0.1, jr: 3e-5, r: 0.2, delay_ms: 1.0 };
        assert!(unphysical(&good).is_empty());
        let bad = Values { i2: -2e-4, delay_ms: -0.5, ..good };
        let words = unphysical(&bad);
        assert_eq!(words.len(), 2, "{words:?}");
        assert!(words[0].starts_with("I2 = -2"), "{words:?}");
        assert!(words[1].starts_with("delay = -0.5"), "{words:?}");
        assert_eq!(unphysical(&Values { kt: f64::NAN, ..good }).len(), 1);
    }
}
