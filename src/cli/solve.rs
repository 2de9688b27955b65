//! `sicnav solve`.
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> ExitCode {
    eprintln!("sicnav solve: not built yet");
    ExitCode::from(1)
}
