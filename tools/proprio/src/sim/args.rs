//! The command lines of `proprio sim` and `proprio run`. Each numeric flag is range-checked
//! by its parser (`proprio_config::cli`); `--seconds` of `proprio sim` by the scenario key it
//! overrides, in [`super::run`].

use super::policy::{self, Policy, RestartSet, RESTART_BACKOFF_MS, RESTART_MAX};
use clap::Args;
use proprio_config::cli;
use std::path::PathBuf;

/// The services' configuration and bus prefix, shared by `proprio sim` and `proprio run`.
#[derive(clap::Args, Debug, Clone)]
pub struct ServiceArgs {
    /// iceoryx2 service prefix of the processes (default: a unique one).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gaits and the climb's numbers.
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Observer settings.
    #[arg(long, default_value = "config/observer.toml")]
    pub observer_config: PathBuf,
    /// Gateway settings.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Do not ask for real-time (SCHED_FIFO) priority for the board, gateway, behavior and
    /// observer (see docs/design.md §Lifecycle: without it a busy machine stalls the 1 kHz loop).
    #[arg(long)]
    pub no_realtime: bool,
    #[command(flatten)]
    pub supervision: SupervisionArgs,
}

/// What the supervisor does when a child dies (`super::policy`), shared by `proprio sim` and
/// `proprio run`, whose defaults differ.
#[derive(clap::Args, Debug, Clone)]
pub struct SupervisionArgs {
    /// Services restarted when they die: `none`, or `observer`, `behavior`, comma-separated
    /// (default: none for `proprio sim`, observer,behavior for `proprio run`). Any other
    /// child's death stops the run (stop-all). Multi-process runs only.
    #[arg(long, value_name = "SERVICES", value_parser = policy::parse_restart)]
    pub restart: Option<RestartSet>,
    /// Restarts of one service a run allows; its next death fails the run. 1 to 100.
    #[arg(long, default_value_t = RESTART_MAX, value_parser = cli::count(1u32..=100))]
    pub restart_max: u32,
    /// Wait before a service's first restart, ms; doubled at each of its next ones, at most
    /// 30 s. 10 to 10000.
    #[arg(long, default_value_t = RESTART_BACKOFF_MS, value_parser = cli::count(10u64..=10_000))]
    pub restart_backoff_ms: u64,
}

impl SupervisionArgs {
    /// The policy these flags give, `default` where `--restart` is not given.
    pub(super) fn policy(&self, default: RestartSet) -> Policy {
        Policy {
            restart: self.restart.clone().unwrap_or(default).0,
            restart_max: self.restart_max,
            backoff: std::time::Duration::from_millis(self.restart_backoff_ms),
        }
    }
}

/// `--host-stall-max-ms` unless given, ms.
pub(super) const HOST_STALL_MAX_MS: u64 = 8;

/// `proprio sim` arguments.
#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// The scenario to run.
    #[arg(long, default_value = "config/scenarios/stairs.toml")]
    pub scenario: PathBuf,
    /// Where to write summary.json, recording.mcap and the services' reports (default a new
    /// runs/<UTC timestamp>). A directory holding another run is refused without --force.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the run that --out holds (its outputs are removed first).
    #[arg(long)]
    pub force: bool,
    /// Run everything in one thread on the simulated clock (deterministic, faster than real
    /// time) instead of as processes.
    #[arg(long)]
    pub in_process: bool,
    /// Seed of the world's noise and faults (default: the scenario's [run] seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated seconds to run (default: the scenario's [run] duration_s, whose range it has).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// With --in-process: the probability per ms that the host stalls the controller (it is
    /// not stepped, and the gateway answers with its last command until that is stale), as a
    /// busy machine does to the processes. 0 to 0.5.
    #[arg(long, default_value_t = 0.0, value_parser = cli::within(0.0, 0.5))]
    pub host_stall_rate: f64,
    /// With --in-process: the longest such stall, ms (each lasts 2 to this, uniformly). 2 to
    /// 1000.
    #[arg(long, default_value_t = HOST_STALL_MAX_MS, value_parser = cli::count(2u64..=1000))]
    pub host_stall_max_ms: u64,
    /// Multi-process: let the simulated world run on whatever the host's lag. By default the
    /// simulated board holds its next tick while the host's newest command is more than
    /// 5 ms behind (up to 1 s), so that a stall of this machine's processes — not the robot's —
    /// does not topple the robot; `link.board.host_pacing` counts the holds.
    #[arg(long, conflicts_with = "in_process")]
    pub no_host_pacing: bool,
    #[command(flatten)]
    pub services: ServiceArgs,
}

/// `proprio run` arguments: the services against a real board.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// The motor board's serial port.
    #[arg(long)]
    pub port: PathBuf,
    /// Where to write summary.json, recording.mcap and the services' reports (default a new
    /// runs/<UTC timestamp>). A directory holding another run is refused without --force.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace the run that --out holds (its outputs are removed first).
    #[arg(long)]
    pub force: bool,
    /// Stop after this many seconds (default: until Ctrl-C or the behavior is done).
    #[arg(long, value_parser = cli::seconds)]
    pub seconds: Option<f64>,
    /// Seconds the gateway has to exchange a hello with the board. Past it a run with
    /// --seconds fails, saying so; one without warns and goes on trying.
    #[arg(long, default_value_t = 10.0, value_parser = cli::seconds)]
    pub link_timeout: f64,
    #[command(flatten)]
    pub services: ServiceArgs,
}
