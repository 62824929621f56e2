//! `proprio loopback`: a user's first self-test of the link. Starts the simulated board on a
//! pseudo-terminal, the gateway on it and a PD holder as processes under a unique prefix,
//! holds every leg for `--seconds`, then stops them and prints the board's and the gateway's
//! counters and timing (frame-in → frame-out, round trip) and how well the legs were held.

use crate::hold::HoldSummary;
use crate::supervise::{read_report, start_all, stop_all, Arg, ChildSpec, Output, Readiness};
use anyhow::{bail, Context};
use clap::Args;
use proprio_config::cli;
use proprio_fakeboard::Report as BoardReport;
use proprio_gateway::GatewayReport;
use serde::Serialize;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tracing::info;

#[derive(Args, Debug)]
pub struct LoopbackArgs {
    /// How long to hold the legs, s.
    #[arg(long, default_value_t = 10.0, value_parser = cli::seconds)]
    pub seconds: f64,
    /// Probability that the board corrupts each byte it sends (0 to 1).
    #[arg(long, default_value_t = 0.0, value_parser = cli::within(0.0, 1.0))]
    pub corrupt_rate: f64,
    /// Probability that the board drops each frame it sends (0 to 1).
    #[arg(long, default_value_t = 0.0, value_parser = cli::within(0.0, 1.0))]
    pub drop_rate: f64,
    /// Seed of the board's noise and faults.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gateway settings.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The `--json` output: the run's settings and what the holder, the gateway and the board
/// reported.
#[derive(Serialize)]
struct LoopbackOutput {
    seconds: f64,
    corrupt_rate: f64,
    drop_rate: f64,
    holder: HoldSummary,
    gateway: GatewayReport,
    board: BoardReport,
}

pub fn run(args: &LoopbackArgs) -> anyhow::Result<()> {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.subsec_nanos();
    let prefix = format!("proprio-loopback-{}-{nanos}", std::process::id());
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir)?;
    let result = run_in(args, &prefix, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn run_in(args: &LoopbackArgs, prefix: &str, dir: &Path) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let (board_report, gateway_report) = (dir.join("board.json"), dir.join("gateway.json"));
    let board = ChildSpec {
        ready: Readiness::Pty(Duration::from_secs(10)),
        ..ChildSpec::new(
            "simulated board",
            vec![
                "fakeboard".into(),
                "--robot".into(),
                (&args.robot).into(),
                "--seed".into(),
                args.seed.to_string().into(),
                "--corrupt-rate".into(),
                args.corrupt_rate.to_string().into(),
                "--drop-rate".into(),
                args.drop_rate.to_string().into(),
                "--report".into(),
                (&board_report).into(),
            ],
        )
    };
    let gateway = ChildSpec::new(
        "gateway",
        vec![
            "gateway".into(),
            "--port".into(),
            Arg::BoardPty,
            "--prefix".into(),
            prefix.into(),
            "--config".into(),
            (&args.gateway_config).into(),
            "--robot".into(),
            (&args.robot).into(),
            "--report".into(),
            (&gateway_report).into(),
        ],
    );
    let holder = ChildSpec {
        output: Output::CaptureStdout,
        ..ChildSpec::new(
            "holder",
            vec![
                "hold".into(),
                "--prefix".into(),
                prefix.into(),
                "--robot".into(),
                (&args.robot).into(),
                "--seconds".into(),
                args.seconds.to_string().into(),
                "--json".into(),
            ],
        )
    };
    let mut kids = start_all(&[board, gateway, holder], &stop, |pty| {
        info!(%pty, %prefix, "simulated board up");
    })?;
    let [board, gateway, holder] = kids.as_mut_slice() else { unreachable!("three children") };
    let mut holder_out = holder.take_stdout().context("holder stdout")?;
    loop {
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        board.ensure_running()?;
        gateway.ensure_running()?;
        if let Some(status) = holder.exited()? {
            if !status.success() {
                bail!("the holder failed ({status})");
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Its one line, written at exit, waits in the pipe.
    let mut text = String::new();
    holder_out.read_to_string(&mut text).context("cannot read the holder's summary")?;
    let holder: HoldSummary = serde_json::from_str(text.lines().next().unwrap_or_default())
        .context("the holder's summary does not read")?;
    if let Some(e) = stop_all(&mut kids) {
        return Err(e);
    }
    let out = LoopbackOutput {
        seconds: args.seconds,
        corrupt_rate: args.corrupt_rate,
        drop_rate: args.drop_rate,
        holder,
        gateway: read_report(&gateway_report, "gateway")?,
        board: read_report(&board_report, "simulated board")?,
    };
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        print_table(&out)?;
    }
    Ok(())
}

fn print_table(v: &LoopbackOutput) -> anyhow::Result<()> {
    let (g, h) = (&v.gateway, &v.holder);
    println!(
        "link self-test: {} s, byte corruption {}, frame drops {}",
        v.seconds, v.corrupt_rate, v.drop_rate
    );
    println!("board    {}", serde_json::to_string(&v.board)?);
    println!(
        "gateway  frames ok {}  crc errors {}  malformed {}  resyncs {}  seq gaps {}  commands sent {}  zeroed by timeout {}",
        g.frames_ok, g.crc_errors, g.malformed, g.resyncs, g.seq_gaps, g.commands_sent, g.commands_zeroed_by_timeout
    );
    for (name, l) in
        [("frame-in → frame-out", &g.frame_in_to_out_us), ("round trip", &g.round_trip_us)]
    {
        println!(
            "{name:<22} p50 {} µs  p99 {} µs  p99.9 {} µs  max {:.1} µs  ({} samples)",
            json_number(l.p50),
            json_number(l.p99),
            json_number(l.p999),
            l.max,
            l.count
        );
    }
    println!(
        "holder   {} states, final error {:.4} rad, max error after settling {:.4} rad",
        h.states, h.final_error_rad, h.max_error_after_settle_rad
    );
    Ok(())
}

/// A number as JSON writes it (`12.0`, `null` for non-finite), as the table always showed it.
fn json_number(x: f64) -> String {
    serde_json::to_string(&serde_json::Number::from_f64(x)).unwrap_or_else(|_| "null".into())
}
