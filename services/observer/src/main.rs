//! `proprio-observer`: the leg observers of all four legs and the detection rules on the bus
//! (see the library's [`app`](proprio_observer::app) docs). The same runs as `proprio observer`.

use clap::Parser;
use proprio_observer::app::{run, ObserverArgs};
use std::io::Write;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "proprio-observer",
    version,
    about = "Leg observers at 1 kHz: residuals, toe forces and stair/obstacle/touchdown detections"
)]
struct Cli {
    #[command(flatten)]
    args: ObserverArgs,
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
            let _ = writeln!(std::io::stderr().lock(), "proprio-observer: {e:#}");
            ExitCode::FAILURE
        }
    }
}
