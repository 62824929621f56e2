//! `proprio`: the one command-line tool users run.
//!
//! Subcommands (each with `--help`):
//! - `proprio model eval`: the leg model at one state (M, C, G, J, toe, energy).
//! - `proprio gateway`: the serial link service (the same as `proprio-gateway`).
//! - `proprio hold`: a PD command source holding every leg at one pose.
//! - `proprio fakeboard`: the simulated motor board (the same as `proprio-fakeboard`).
//! - `proprio loopback`: the link self-test — board, gateway and holder as processes.
//! - `proprio observer`: the observer service (the same as `proprio-observer`).
//! - `proprio trot`: a command source trotting in place, publishing the behavior's status.
//! - `proprio behavior`: the behavior service (the same as `proprio-behavior`).
//! - `proprio sim`: a scenario end to end — board, gateway, observer, behavior — with its
//!   summary and recording (`--in-process`: the same in lockstep).
//! - `proprio run --port P`: the same services against a real board, with the recorder.
//! - `proprio experiment table2`: the paper's Table II and Figs. 3–4 on the simulated robot.
//! - `proprio plot`: residuals, PD tracking error and toe force per leg from a recording.
//! - `proprio sysid`: the leg parameters and delay identified from a free-swing recording.
//! - `proprio bench loop`: the runtime's loop against raw iceoryx2 and pseudo-terminal round
//!   trips, measured in one run (`--realtime`: again with SCHED_FIFO, locked memory, pinning).
//! - `proprio doctor`: whether this computer can hold 1 kHz, each verdict with its fix.
//! - `proprio stop`: the emergency stop — every running gateway disarms the board.
//! - `proprio calibrate --port P`: motor bring-up — with the robot held in the air, a small
//!   pulse per motor checks robot.toml's motor map (direction, which motor, zero offset).
//! - `proprio config`: the configuration directory in use, and the defaults to edit.
//!
//! `--config-dir DIR` (before or after the subcommand) chooses where the default paths
//! (`config/…`) are read from; without it `$PROPRIO_CONFIG_DIR`, `./config`, `/etc/proprio`,
//! else the copies built in (`proprio_config::dir`).
//!
//! The services run as subcommands of this one binary too, so that `cargo run -p proprio`
//! alone builds everything a run starts: the supervisor starts `proprio <service>` children
//! from its own executable.

mod bench;
mod calibrate;
mod config_dir;
mod doctor;
mod experiment;
mod hold;
mod loopback;
mod model_eval;
mod plot_cmd;
mod plot_terrain;
mod realtime;
mod sim;
mod stop;
mod summary;
mod supervise;
mod survey_cmd;
mod sysid_cmd;
mod trot;

use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "proprio",
    version,
    about = "Proprioceptive stair climbing runtime for a Minitaur-class quadruped"
)]
struct Cli {
    /// Read the default configuration (every `config/...` path) from DIR. Without it:
    /// $PROPRIO_CONFIG_DIR, ./config, /etc/proprio, else the copies built into proprio.
    #[arg(long, global = true, value_name = "DIR")]
    config_dir: Option<std::path::PathBuf>,
    #[command(subcommand)]
    command: Command,
}

// Parsed once at start-up; the size of the largest argument set does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// The leg model (docs/model.md).
    Model {
        #[command(subcommand)]
        command: ModelCommand,
    },
    /// Run the gateway service: the serial link to the motor board.
    Gateway(proprio_gateway::app::GatewayArgs),
    /// Hold every leg at one pose with PD (a command source for link tests).
    Hold(hold::HoldArgs),
    /// Run the simulated motor board on a pseudo-terminal (or a given serial device).
    Fakeboard(proprio_fakeboard::app::Args),
    /// Self-test of the link: simulated board, gateway and a PD holder, with counters and timing.
    Loopback(loopback::LoopbackArgs),
    /// Run the observer service: residuals, toe forces and detections at 1 kHz.
    Observer(proprio_observer::app::ObserverArgs),
    /// Trot in place with PD and publish the behavior's status (a command source for tests).
    Trot(trot::TrotArgs),
    /// Run the behavior service: the gait state machine and PD at 1 kHz.
    Behavior(proprio_behavior::app::BehaviorArgs),
    /// Run a scenario end to end (board, gateway, observer, behavior) and summarise it.
    Sim(sim::SimArgs),
    /// The services against a real motor board: gateway on --port, observer, behavior and the
    /// recorder, supervised as by `sim`.
    Run(sim::RunArgs),
    /// The paper's experiments on the simulated robot (Table II, Figs. 3–4).
    Experiment(experiment::ExperimentArgs),
    /// Plot a recording: residuals, PD tracking error, toe force per leg (PNG and SVG).
    Plot(plot_cmd::PlotArgs),
    /// The experiment survey: many stairs, obstacles and conditions in lockstep, on every core
    /// or one shard of a cluster; results.jsonl, report.md and figures.
    Survey(survey_cmd::SurveyArgs),
    /// Identify the leg parameters and the board delay from a free-swing recording (paper II.B).
    Sysid(sysid_cmd::SysidArgs),
    /// Benchmarks: `bench loop`, the runtime's loop against the raw iceoryx2 and
    /// pseudo-terminal round trips, in one run.
    Bench(bench::BenchArgs),
    /// Check this computer for the 1 kHz loop: kernel, real-time limits, CPU governor and
    /// isolation, /dev/shm, the serial port and a timer measurement, each with its fix.
    Doctor(doctor::DoctorArgs),
    /// Emergency stop: disarm the board now (SIGUSR1 to every running gateway, or the one of
    /// --prefix), whatever the command source does, and wait for the board to confirm.
    Stop(stop::StopArgs),
    /// Motor bring-up, robot HELD IN THE AIR: a small PWM pulse per motor checks that each
    /// turns the way robot.toml's motor map says, that it is the motor that moves, and
    /// measures the zero offsets; refuses on a wrong motor, writes the measured map.
    Calibrate(calibrate::CalibrateArgs),
    /// Where the configuration is read from (`show`), and the defaults to edit (`dump DIR`).
    Config {
        #[command(subcommand)]
        command: config_dir::ConfigCommand,
    },
}

#[derive(Subcommand)]
enum ModelCommand {
    /// Evaluate the leg model at one state: M, C, G, J, toe position and energy.
    Eval(model_eval::EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        // Output to a closed terminal is best effort: by default a failed write is reported with
        // `eprintln!`, which panics when stderr is the closed pipe of a killed supervisor.
        .log_internal_errors(false)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let chosen = match config_dir::choose(cli.config_dir.as_deref()) {
        Ok(chosen) => chosen,
        Err(e) => {
            let _ = writeln!(std::io::stderr().lock(), "proprio: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    if matches!(cli.command, Command::Sim(_) | Command::Run(_) | Command::Survey(_)) {
        tracing::info!("configuration: {chosen}");
    }
    let result = match cli.command {
        Command::Model { command: ModelCommand::Eval(args) } => model_eval::run(&args),
        Command::Gateway(args) => proprio_gateway::app::run(&args),
        Command::Hold(args) => hold::run(&args),
        Command::Fakeboard(args) => proprio_fakeboard::app::run(args),
        Command::Loopback(args) => loopback::run(&args),
        Command::Observer(args) => proprio_observer::app::run(&args),
        Command::Trot(args) => trot::run(&args),
        Command::Behavior(args) => proprio_behavior::app::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Run(args) => sim::run_robot(&args),
        Command::Experiment(args) => experiment::run(&args),
        Command::Plot(args) => plot_cmd::run(&args),
        Command::Sysid(args) => sysid_cmd::run(&args),
        Command::Survey(args) => survey_cmd::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Doctor(args) => doctor::run(&args),
        Command::Stop(args) => stop::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Config { command } => config_dir::run(&command, chosen),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Best effort: not `eprintln!`, which panics when stderr is a closed pipe.
            let _ = writeln!(std::io::stderr().lock(), "proprio: {e:#}");
            ExitCode::FAILURE
        }
    }
}
