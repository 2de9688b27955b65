//! `sicnav orca-step`: one synchronous RVO2 2.0 ORCA step of a crowd, JSON on
//! stdin, JSON on stdout (the contract is in `shared/design/interfaces.md`).
//!
//! A malformed document gives a one-line error on stderr naming the field,
//! exit status 2, and nothing on stdout.
use std::io::Read;
use std::process::ExitCode;

/// Arguments (none: the crowd comes on stdin).
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs the command.
pub fn run(_args: Args) -> ExitCode {
    let mut text = String::new();
    if let Err(e) = std::io::stdin().read_to_string(&mut text) {
        eprintln!("sicnav orca-step: document: cannot read stdin: {e}");
        return ExitCode::from(2);
    }
    let input = match sicnav_sim::step_io::parse_step_input(&text) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("sicnav orca-step: {}", e.to_string().replace('\n', " "));
            return ExitCode::from(2);
        }
    };
    let out = sicnav_sim::step_io::run_step(&input);
    match serde_json::to_string(&out) {
        Ok(s) => {
            println!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("sicnav orca-step: cannot write the result: {e}");
            ExitCode::from(1)
        }
    }
}
