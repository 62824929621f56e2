//! `proprio loopback`: a user's first self-test of the link. Starts the simulated board on a
//! pseudo-terminal, the gateway on it and a PD holder as processes under a unique prefix,
//! holds every leg for `--seconds`, then stops them and prints the board's and the gateway's
//! counters and timing (frame-in → frame-out, round trip) and how well the legs were held.

use crate::supervise::{expect_line, Service};
use anyhow::{bail, Context};
use clap::Args;
use proprio_config::cli;
use serde_json::{json, Value};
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

fn read_json(path: &Path, who: &str) -> anyhow::Result<Value> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("the {who} wrote no report"))?;
    serde_json::from_str(&text).with_context(|| format!("the {who}'s report is not JSON"))
}

fn s(p: &Path) -> String {
    p.display().to_string()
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
    let mut board = Service::start(
        "simulated board",
        &[
            "fakeboard".into(),
            "--robot".into(),
            s(&args.robot),
            "--seed".into(),
            args.seed.to_string(),
            "--corrupt-rate".into(),
            args.corrupt_rate.to_string(),
            "--drop-rate".into(),
            args.drop_rate.to_string(),
            "--report".into(),
            s(&board_report),
        ],
    )?;
    let stdout = board.take_stdout().context("board stdout")?;
    let (pty, _lines) = expect_line(stdout, "PTY ", Duration::from_secs(10))
        .context("the simulated board did not start")?;
    info!(%pty, %prefix, "simulated board up");
    let mut gateway = Service::start(
        "gateway",
        &[
            "gateway".into(),
            "--port".into(),
            pty,
            "--prefix".into(),
            prefix.into(),
            "--config".into(),
            s(&args.gateway_config),
            "--robot".into(),
            s(&args.robot),
            "--report".into(),
            s(&gateway_report),
        ],
    )?;
    let mut holder = Service::start(
        "holder",
        &[
            "hold".into(),
            "--prefix".into(),
            prefix.into(),
            "--robot".into(),
            s(&args.robot),
            "--seconds".into(),
            args.seconds.to_string(),
            "--json".into(),
        ],
    )?;
    let holder_out = holder.take_stdout().context("holder stdout")?;
    let (holder_json, _) = std::thread::scope(|scope| {
        // `--seconds` is at most `cli::MAX_SECONDS`: this is a `Duration`.
        let reader = scope.spawn(move || {
            expect_line(holder_out, "", Duration::from_secs_f64(args.seconds + 30.0))
        });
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
        reader.join().map_err(|_| anyhow::anyhow!("holder output reader panicked"))?
    })?;
    let holder_summary: Value =
        serde_json::from_str(&holder_json).context("the holder's summary is not JSON")?;
    let gw_status = gateway.stop(Duration::from_secs(5))?;
    let board_status = board.stop(Duration::from_secs(5))?;
    if !gw_status.success() {
        bail!("the gateway failed ({gw_status})");
    }
    if !board_status.success() {
        bail!("the simulated board failed ({board_status})");
    }
    let out = json!({
        "seconds": args.seconds,
        "corrupt_rate": args.corrupt_rate,
        "drop_rate": args.drop_rate,
        "holder": holder_summary,
        "gateway": read_json(&gateway_report, "gateway")?,
        "board": read_json(&board_report, "simulated board")?,
    });
    if args.json {
        println!("{out}");
    } else {
        print_table(&out);
    }
    Ok(())
}

fn print_table(v: &Value) {
    let g = &v["gateway"];
    let b = &v["board"];
    let h = &v["holder"];
    println!(
        "link self-test: {} s, byte corruption {}, frame drops {}",
        v["seconds"], v["corrupt_rate"], v["drop_rate"]
    );
    println!("board    {b}");
    println!(
        "gateway  frames ok {}  crc errors {}  malformed {}  resyncs {}  seq gaps {}  commands sent {}  zeroed by timeout {}",
        g["frames_ok"], g["crc_errors"], g["malformed"], g["resyncs"], g["seq_gaps"], g["commands_sent"], g["commands_zeroed_by_timeout"]
    );
    for (name, key) in
        [("frame-in → frame-out", "frame_in_to_out_us"), ("round trip", "round_trip_us")]
    {
        let l = &g[key];
        println!(
            "{name:<22} p50 {} µs  p99 {} µs  p99.9 {} µs  max {:.1} µs  ({} samples)",
            l["p50"],
            l["p99"],
            l["p999"],
            l["max"].as_f64().unwrap_or(0.0),
            l["count"]
        );
    }
    println!(
        "holder   {} states, final error {:.4} rad, max error after settling {:.4} rad",
        h["states"],
        h["final_error_rad"].as_f64().unwrap_or(f64::NAN),
        h["max_error_after_settle_rad"].as_f64().unwrap_or(f64::NAN)
    );
}
