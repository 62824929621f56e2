//! `proprio bench loop`: in one run on one machine, (a) a raw iceoryx2 round trip between two
//! processes, event-woken and busy-polled, (b) a raw pseudo-terminal round trip with the real
//! frames' sizes, and (c) the runtime's loop — board state out → gateway → command source →
//! gateway → that state's command in at the board — with the services event-woken and
//! busy-polling, each as p50/p99/p99.9/max over the cycles; then the loop's p99 over the raw
//! paths' p99s summed, against issue 14's goal (≤ 1.5). `--realtime` runs everything again
//! with `SCHED_FIFO`, locked memory and pinned CPUs, and shows both.
//!
//! Modules: [`report`] (the pure core: rows, ratio, table, the `--json` type), [`raw`] (the
//! raw round trips and their echoes, `proprio bench echo-iox` / `echo-pty`, hidden), [`runtime`]
//! (the loop, with the supervisor's machinery).

pub mod raw;
pub mod report;
pub mod runtime;

use crate::realtime::priority_of;
use crate::supervise::{ChildSpec, Readiness, Service};
use anyhow::Context;
use clap::{Args, Subcommand};
use proprio_config::cli;
use proprio_rt::RtArgs;
use proprio_wire::Kind;
use raw::Side;
use report::{BenchReport, Path, Process, Row, Run, WakeMode};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tracing::info;

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// The loop against the raw iceoryx2 and pseudo-terminal round trips, in one run.
    Loop(LoopArgs),
    /// The echo of the iceoryx2 round trip (started by `bench loop`).
    #[command(hide = true)]
    EchoIox(raw::EchoIoxArgs),
    /// The echo of the pseudo-terminal round trip (started by `bench loop`).
    #[command(hide = true)]
    EchoPty(raw::EchoPtyArgs),
}

#[derive(Args, Debug)]
pub struct LoopArgs {
    /// Cycles answered per row, 1000 to 10000000 (after 200 of warm-up; the cycles that got no
    /// answer are counted besides, as missing).
    #[arg(long, default_value_t = 10_000, allow_hyphen_values = true,
          value_parser = cli::count(1000u64..=10_000_000))]
    pub cycles: u64,
    /// Pace of the raw round trips, Hz (10 to 10000); the loop runs at the board's 1 kHz.
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true,
          value_parser = cli::within(10.0, 10_000.0))]
    pub rate_hz: f64,
    /// Run everything a second time with SCHED_FIFO, locked memory and pinned CPUs, and show
    /// both runs.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: the CPU of the board side (the simulated board, the command source,
    /// the raw round trips' initiator); default 0.
    #[arg(long, requires = "realtime", value_parser = clap::value_parser!(u16).range(0..1024))]
    pub cpu_board: Option<u16>,
    /// With --realtime: the CPU of the host side (the gateway, the raw round trips' echo);
    /// default 1 (0 on a one-CPU machine).
    #[arg(long, requires = "realtime", value_parser = clap::value_parser!(u16).range(0..1024))]
    pub cpu_host: Option<u16>,
    /// The gateway's wait for each state's command in the (c) rows, µs (1 to 900).
    #[arg(long, default_value_t = 700, allow_hyphen_values = true,
          value_parser = cli::count(1u64..=900))]
    pub answer_wait_us: u64,
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gateway settings.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    match &args.command {
        BenchCommand::Loop(a) => run_loop(a),
        BenchCommand::EchoIox(a) => raw::echo_iox(a),
        BenchCommand::EchoPty(a) => raw::echo_pty(a),
    }
}

/// The board's and the host's setup of a realtime run.
#[derive(Debug, Clone, Copy)]
struct Plan {
    board: RtArgs,
    host: RtArgs,
}

fn run_loop(args: &LoopArgs) -> anyhow::Result<()> {
    let stop = proprio_rt::stop_on_signals()?;
    let tag = format!(
        "{}-{}",
        std::process::id(),
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.subsec_nanos()
    );
    let dir = std::env::temp_dir().join(format!("proprio-bench-{tag}"));
    std::fs::create_dir_all(&dir)?;
    let result = (|| {
        let mut runs = vec![measure_run(args, None, &tag, &dir, &stop)?];
        if args.realtime {
            let cpus = proprio_rt::setup::cpus_of(0).unwrap_or_default();
            let board = args.cpu_board.unwrap_or(0);
            let host = args.cpu_host.unwrap_or(if cpus.len() > 1 { 1 } else { 0 });
            let plan = Plan {
                board: RtArgs { cpu: Some(board), lock_memory: true },
                host: RtArgs { cpu: Some(host), lock_memory: true },
            };
            let measured = measure_run(args, Some(plan), &tag, &dir, &stop);
            proprio_rt::setup::unlock_memory();
            runs.push(measured?);
        }
        Ok::<_, anyhow::Error>(runs)
    })();
    let _ = std::fs::remove_dir_all(&dir);
    let report = BenchReport {
        cycles: args.cycles,
        rate_hz: args.rate_hz,
        pty_bytes: PTY_BYTES,
        answer_wait_us: args.answer_wait_us,
        runs: result?,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", report::table(&report));
    }
    Ok(())
}

/// (b)'s bytes: a state frame out, a command frame back, as on the wire.
const PTY_BYTES: [usize; 2] = [Kind::State.wire_len(), Kind::Command.wire_len()];

fn measure_run(
    args: &LoopArgs,
    plan: Option<Plan>,
    tag: &str,
    dir: &std::path::Path,
    stop: &AtomicBool,
) -> anyhow::Result<Run> {
    let realtime = plan.is_some();
    let mode = if realtime { "rt" } else { "plain" };
    let period_ns = (1e9 / args.rate_hz).round() as u64;
    let initiator = Side {
        priority: plan.map(|_| priority_of("board")),
        rt: plan.map(|p| p.board).unwrap_or_default(),
    };
    let echo_rt = plan.map(|p| p.host);
    let echo_priority = plan.map(|_| priority_of("gateway"));
    let mut rows = Vec::new();
    let mut notes = Notes::default();
    let mut waited_out = Vec::new();

    for wake in [WakeMode::Event, WakeMode::Spin] {
        info!(wake = wake.name(), mode, "(a) iceoryx2 round trip");
        let prefix = format!("bench-{tag}-{mode}-iox-{}", wake.name());
        let mut echo_args = vec![
            "bench".into(),
            "echo-iox".into(),
            "--prefix".into(),
            prefix.clone().into(),
            "--wake".into(),
            wake.name().into(),
        ];
        echo_args.extend(echo_rt.iter().flat_map(RtArgs::to_args).map(Into::into));
        let mut echo = start_echo("iceoryx2 echo", echo_args, echo_priority, stop)?;
        let m = raw::on_thread(initiator, || {
            raw::iceoryx2(&prefix, raw::wake_of(wake), args.cycles, period_ns, stop)
        })?;
        notes.note(
            format!("(a) {} echo", wake.name()),
            &proprio_rt::setup::inspect(echo.pid()),
            realtime,
        );
        stop_echo(&mut echo)?;
        notes.note(format!("(a) {} initiator", wake.name()), &m.got, realtime);
        notes.refused.extend(m.refused);
        rows.push(Row {
            path: Path::Iceoryx2,
            wake: Some(wake),
            latency_us: m.latency,
            missing: m.missing,
        });
    }

    info!(mode, "(b) pseudo-terminal round trip");
    let (mut master, _slave, path) = raw::pty_pair()?;
    let mut echo_args = vec![
        "bench".into(),
        "echo-pty".into(),
        "--path".into(),
        path.into(),
        "--bytes".into(),
        PTY_BYTES[0].to_string().into(),
        PTY_BYTES[1].to_string().into(),
    ];
    echo_args.extend(echo_rt.iter().flat_map(RtArgs::to_args).map(Into::into));
    let mut echo = start_echo("pty echo", echo_args, echo_priority, stop)?;
    let m = raw::on_thread(initiator, || {
        raw::pty(&mut master, PTY_BYTES, args.cycles, period_ns, stop)
    })?;
    notes.note("(b) echo".into(), &proprio_rt::setup::inspect(echo.pid()), realtime);
    stop_echo(&mut echo)?;
    notes.note("(b) initiator".into(), &m.got, realtime);
    notes.refused.extend(m.refused);
    rows.push(Row { path: Path::Pty, wake: None, latency_us: m.latency, missing: m.missing });

    let loops = [
        (Path::Loop, WakeMode::Event, args.answer_wait_us),
        (Path::Loop, WakeMode::Spin, args.answer_wait_us),
        (Path::LoopPipelined, WakeMode::Event, 0),
    ];
    for (i, (path, wake, answer_wait_us)) in loops.into_iter().enumerate() {
        info!(wake = wake.name(), answer_wait_us, mode, "(c) the runtime's loop");
        let prefix = format!("bench-{tag}-{mode}-loop{i}");
        let row_dir = dir.join(&prefix);
        std::fs::create_dir_all(&row_dir)?;
        let m = runtime::measure(
            &runtime::LoopPlan {
                prefix: &prefix,
                dir: &row_dir,
                robot: &args.robot,
                gateway_config: &args.gateway_config,
                wake,
                answer_wait_us,
                cycles: args.cycles,
                realtime: plan.map(|p| (p.board, p.host)),
            },
            stop,
        )?;
        let label = Row { path, wake: Some(wake), latency_us: m.latency, missing: m.missing };
        for (name, got) in &m.processes {
            notes.note(format!("{} {name}", label.label()), got, realtime);
        }
        if path == Path::Loop {
            waited_out.push(m.answers_waited_out);
        }
        rows.push(label);
    }
    let mut run = Run::new(realtime, rows);
    run.processes = notes.processes;
    run.refused = notes.refused;
    run.answers_waited_out = waited_out;
    Ok(run)
}

/// Starts an echo (`proprio bench echo-…`) and waits until it is ready.
fn start_echo(
    name: &'static str,
    args: Vec<crate::supervise::Arg>,
    priority: Option<i32>,
    stop: &AtomicBool,
) -> anyhow::Result<Service> {
    let spec = ChildSpec {
        ready: Readiness::Ready(Duration::from_secs(10)),
        realtime: priority,
        ..ChildSpec::new(name, args)
    };
    let mut echo = Service::start(&spec, None)?;
    echo.wait_ready(stop).with_context(|| format!("the {name} did not start"))?;
    Ok(echo)
}

/// Stops an echo; one that did not exit cleanly is an error naming it.
fn stop_echo(echo: &mut Service) -> anyhow::Result<()> {
    let status = echo.stop(crate::supervise::GRACE)?;
    if !status.success() {
        anyhow::bail!("the {} failed ({status})", echo.name());
    }
    Ok(())
}

/// What each process of a run got, and what was refused.
#[derive(Default)]
struct Notes {
    processes: Vec<Process>,
    refused: Vec<String>,
}

impl Notes {
    /// Process `name` got `got`; with `want_fifo`, no `SCHED_FIFO` is a refusal.
    fn note(&mut self, name: String, got: &proprio_rt::setup::ProcessRt, want_fifo: bool) {
        if want_fifo && !got.fifo {
            self.refused.push(format!("{name}: no SCHED_FIFO (needs CAP_SYS_NICE or `ulimit -r`)"));
        }
        if want_fifo && got.locked_kib == Some(0) {
            self.refused.push(format!("{name}: memory not locked"));
        }
        self.processes.push(Process { name, got: got.describe() });
    }
}
