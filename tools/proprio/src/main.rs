//! `proprio`: the one command-line tool users run.
//!
//! Subcommands (each with `--help`):
//! - `proprio model eval`: the leg model at one state (M, C, G, J, toe, energy).

mod model_eval;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "proprio",
    version,
    about = "Proprioceptive stair climbing runtime for a Minitaur-class quadruped"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The leg model of MODEL.md.
    Model {
        #[command(subcommand)]
        command: ModelCommand,
    },
}

#[derive(Subcommand)]
enum ModelCommand {
    /// Evaluate the leg model at one state: M, C, G, J, toe position and energy.
    Eval(model_eval::EvalArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model {
            command: ModelCommand::Eval(args),
        } => model_eval::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("proprio: {e:#}");
            ExitCode::FAILURE
        }
    }
}
