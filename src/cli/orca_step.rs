//! `sicnav orca-step`.
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("sicnav orca-step: not built yet");
    ExitCode::from(1)
}
