//! `proprio-behavior`: the state machine of paper section III on the bus (see the library's
//! [`app`](proprio_behavior::app) docs). The same runs as `proprio behavior`.

use clap::Parser;
use proprio_behavior::app::{run, BehaviorArgs};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "proprio-behavior",
    version,
    about = "The gait state machine and PD at 1 kHz: trot, detect the stair, bound, recover, exit"
)]
struct Cli {
    #[command(flatten)]
    args: BehaviorArgs,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(&Cli::parse().args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("proprio-behavior: {e:#}");
            ExitCode::FAILURE
        }
    }
}
