//! `proprio hold`: the simplest command source — PD (paper eq. 5) holding every leg's toe at
//! one point of the leg frame. It is the link self-test's load, and what the integration tests
//! kill, stop and restart.
//!
//! It re-arms the board (clears a latched watchdog timeout) only until the board first reports
//! itself armed: a timeout latched later stays latched, as a board fault should, until a
//! command source is started again.

use anyhow::Context;
use clap::Args;
use proprio_bus::{set_leg_pair, Bus, Command, State, Topic, Wake, NUM_LEGS};
use proprio_config::{cli, RobotConfig};
use proprio_model::motor::{pd, PdGains};
use proprio_model::{inverse_kinematics, Vec2};
use proprio_rt::monotonic_ns;
use proprio_wire::Status;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{info, warn};

#[derive(Args, Debug, Clone)]
pub struct HoldArgs {
    /// iceoryx2 service prefix of the gateway to command.
    #[arg(long, default_value = "proprio")]
    pub prefix: String,
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Toe point to hold, x,z in m in each leg's frame (each -0.3 to 0.3, as a scenario's
    /// robot.toe_x and toe_z).
    #[arg(long, value_name = "X,Z", value_parser = cli::pair(-0.3, 0.3), allow_hyphen_values = true, default_value = "0.0,-0.2")]
    pub toe: [f64; 2],
    /// Proportional gain, PWM per rad (0 to 100, as gait.toml's pd.kp).
    #[arg(long, default_value_t = 0.9, value_parser = cli::within(0.0, 100.0))]
    pub kp: f64,
    /// Derivative gain, PWM per rad/s (0 to 10, as gait.toml's pd.kd).
    #[arg(long, default_value_t = 0.01, value_parser = cli::within(0.0, 10.0))]
    pub kd: f64,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = cli::seconds)]
    pub seconds: Option<f64>,
    /// Board time (s) after the first state from which the holding error counts as settled.
    #[arg(long, default_value_t = 1.0, value_parser = cli::within(0.0, cli::MAX_SECONDS))]
    pub settle_s: f64,
    /// Print a JSON summary on stdout at exit.
    #[arg(long)]
    pub json: bool,
    /// Command every motor with a small duty stamping the state's sequence number instead of
    /// the PD's (computed all the same), so that a board with `--loop-timing` can tell which
    /// state each command answers (`proprio bench loop`; `proprio_fakeboard::looptime`).
    #[arg(long)]
    pub stamp_state: bool,
    /// How it waits for each state: `event` (sleep until woken) or `spin` (busy-poll a core).
    #[arg(long, default_value = "event", value_parser = ["event", "spin"])]
    pub wake: String,
    /// Real-time setup of this process: --cpu N, --lock-memory.
    #[command(flatten)]
    pub rt: proprio_rt::RtArgs,
}

/// What the holder saw: its `--json` line, read back by the loopback.
#[derive(Debug, Default, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoldSummary {
    pub states: u64,
    pub commands: u64,
    pub final_error_rad: f64,
    pub max_error_after_settle_rad: f64,
    pub board_status: u32,
    pub latched_after_armed: bool,
}

pub fn run(args: &HoldArgs) -> anyhow::Result<()> {
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let p = robot.leg_params();
    let target =
        inverse_kinematics(&p, Vec2::from(args.toe)).context("cannot hold that toe point")?;
    let gains = PdGains { kp: args.kp, kd: args.kd };
    let wake = if args.wake == "spin" { Wake::Spin } else { Wake::Event };
    let bus = Bus::named(&args.prefix, "hold", wake)?;
    let states = bus.subscriber::<State>(Topic::State)?;
    let commands = bus.publisher::<Command>(Topic::Command)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let until = args.seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    info!(prefix = %args.prefix, toe = ?args.toe, "holding every leg");

    let mut sum = HoldSummary::default();
    let mut first_us = None;
    let mut armed_seen = false;
    while !stop.load(Ordering::Relaxed) && until.is_none_or(|t| Instant::now() < t) {
        let Some(s) = states.wait(Duration::from_millis(20))? else { continue };
        let status = Status(s.board_status);
        let latched = status.contains(Status::WATCHDOG_TIMEOUT);
        if status.driving() {
            armed_seen = true;
        }
        if armed_seen && latched && !sum.latched_after_armed {
            warn!("board watchdog latched: its motors are off until a command source re-arms it");
            sum.latched_after_armed = true;
        }
        let mut pwm = [0.0; 8];
        let mut err = 0.0f64;
        for leg in 0..NUM_LEGS {
            let th = Vec2::from(s.leg(leg).theta);
            let dth = Vec2::from(s.leg(leg).dtheta);
            let out = pd(gains, target, th, dth);
            set_leg_pair(&mut pwm, leg, out.into());
            err = err.max((th - target).abs().max());
        }
        if args.stamp_state {
            pwm = [proprio_fakeboard::looptime::stamp_duty(s.seq); 8];
        }
        sum.commands += 1;
        commands.send(Command {
            seq: sum.commands,
            pwm,
            arm: 1,
            rearm: u8::from(!armed_seen),
            state_seq: s.seq,
            computed_ns: monotonic_ns(),
        })?;
        sum.states += 1;
        sum.final_error_rad = err;
        sum.board_status = s.board_status;
        let t0 = *first_us.get_or_insert(s.board_time_us);
        if s.board_time_us.saturating_sub(t0) as f64 * 1e-6 >= args.settle_s {
            sum.max_error_after_settle_rad = sum.max_error_after_settle_rad.max(err);
        }
    }
    info!(states = sum.states, final_error_rad = sum.final_error_rad, "holder stopped");
    if args.json {
        // Returned, not `println!`'s panic, when stdout is gone.
        writeln!(std::io::stdout().lock(), "{}", serde_json::to_string(&sum)?)
            .map_err(|e| anyhow::anyhow!("cannot write the summary: {e}"))?;
    }
    Ok(())
}
