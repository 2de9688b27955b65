//! `sicnav eval-tracking`.
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("sicnav eval-tracking: not built yet");
    ExitCode::from(1)
}
