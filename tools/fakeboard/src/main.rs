//! `proprio-fakeboard`: the simulated motor board (see [`proprio_fakeboard::app`]); the same
//! runs as `proprio fakeboard`.

use clap::Parser;
use proprio_fakeboard::app::{run, Args};
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        // Output to a closed terminal is best effort: by default a failed write is reported with
        // `eprintln!`, which panics when stderr is the closed pipe of a killed supervisor.
        .log_internal_errors(false)
        .with_writer(std::io::stderr)
        // Colour only for a person at a terminal, not in a harness's captured log.
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(
            EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info")),
        )
        .init();
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}
