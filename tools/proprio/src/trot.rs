//! `proprio trot`: a command source that trots in place — the gait crate's ground trot with PD
//! (paper eq. 5) at 1 kHz on each state — and publishes, with every command, the behavior
//! status that goes with it, so that the observer has its schedule before the behavior exists.
//! The command and the status come from `proprio_lockstep::TrotSchedule`, the same code the
//! lockstep harness's scheduled trot runs.
//!
//! Every state gets its command and status, in order, also states that queued up while the
//! process was not scheduled. The status goes out before the command and carries the command's
//! seq: the observer waits for the command computed from its state (`state_seq`) and takes the
//! status with that command's seq.
//! Gait time is board time since the first state seen. It re-arms the board until the board
//! first reports itself armed (as `proprio hold`).

use anyhow::Context;
use clap::Args;
use proprio_bus::{qos, BehaviorStatus, Bus, Command, State, Topic, Wake};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_lockstep::TrotSchedule;
use proprio_rt::monotonic_ns;
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::info;

#[derive(Args, Debug, Clone)]
pub struct TrotArgs {
    /// iceoryx2 service prefix of the gateway to command.
    #[arg(long, default_value = "proprio")]
    pub prefix: String,
    /// Robot description (the leg's inverse kinematics).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gaits: the ground trot and its PD gains.
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = proprio_config::cli::seconds)]
    pub seconds: Option<f64>,
    /// Print a JSON summary on stdout at exit.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &TrotArgs) -> anyhow::Result<()> {
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let gait: GaitConfig = proprio_config::load(&args.gait)?;
    let mut schedule =
        TrotSchedule::ground(&robot, &gait).context("the ground trot cannot be run")?;
    let bus = Bus::named(&args.prefix, "trot", Wake::Event)?;
    // Every state in order, and a wait for the next.
    let states = bus.queue::<State>(Topic::State)?;
    let commands = bus.publisher::<Command>(Topic::Command)?;
    let behavior = bus.publisher::<BehaviorStatus>(Topic::Behavior)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let until = args.seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    let trot = schedule.trot();
    info!(
        prefix = %args.prefix,
        period_ms = trot.period_s() * 1e3,
        kp = trot.gains().kp,
        kd = trot.gains().kd,
        "trotting in place"
    );

    let mut sent = 0u64;
    let mut last_gait_time = 0.0;
    let mut queued = [State::default(); qos::MAX_SUBSCRIBER_BUFFER];
    while !stop.load(Ordering::Relaxed) && until.is_none_or(|t| Instant::now() < t) {
        let count = states.drain_into(&mut queued)?;
        if count == 0 {
            states.wait(Duration::from_millis(20))?;
            continue;
        }
        for s in &queued[..count] {
            let (command, status) = schedule.step(s, monotonic_ns());
            behavior.send(status)?;
            commands.send(command)?;
            sent += 1;
            last_gait_time = status.gait_time_s;
        }
    }
    info!(commands = sent, gait_time_s = last_gait_time, "trot stopped");
    if args.json {
        // Returned, not `println!`'s panic, when stdout is gone.
        writeln!(
            std::io::stdout().lock(),
            "{}",
            json!({ "commands": sent, "gait_time_s": last_gait_time })
        )
        .map_err(|e| anyhow::anyhow!("cannot write the summary: {e}"))?;
    }
    Ok(())
}
