//! `proprio-gateway`: the serial link to the motor board (see the library's [`app`] docs).
//! The same runs as `proprio gateway`.

use clap::Parser;
use proprio_gateway::app::{run, GatewayArgs};
use std::io::Write;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "proprio-gateway",
    version,
    about = "Serial link to the motor board: state in, commands out"
)]
struct Cli {
    #[command(flatten)]
    args: GatewayArgs,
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
            let _ = writeln!(std::io::stderr().lock(), "proprio-gateway: {e:#}");
            ExitCode::FAILURE
        }
    }
}
