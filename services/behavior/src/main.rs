//! `proprio-behavior`: the state machine of paper section III on the bus (see the library's
//! [`app`](proprio_behavior::app) docs). The same runs as `proprio behavior`.

use clap::Parser;
use proprio_behavior::app::{run, BehaviorArgs};
use std::io::Write;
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
        // Output to a closed terminal is best effort: by default a failed write is reported with
        // `eprintln!`, which panics when stderr is the closed pipe of a killed supervisor.
        .log_internal_errors(false)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(&Cli::parse().args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Best effort: not `eprintln!`, which panics when stderr is a closed pipe.
            let _ = writeln!(std::io::stderr().lock(), "proprio-behavior: {e:#}");
            ExitCode::FAILURE
        }
    }
}
