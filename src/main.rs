//! The `sicnav` command-line tool.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// Safe and interactive crowd navigation (SICNav): bilevel MPC with generated solvers.
#[derive(Parser, Debug)]
#[command(name = "sicnav", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One synchronous RVO2 ORCA step of a crowd (JSON on stdin, JSON on stdout).
    OrcaStep(cli::orca_step::Args),
    /// The corridor simulation benchmark: SICNav vs. baselines over a noise sweep.
    Corridor(cli::corridor::Args),
    /// Synthetic evaluation of the human tracker.
    EvalTracking(cli::eval_tracking::Args),
    /// Hybrid A* global plan on a map_server map.
    Plan(cli::plan::Args),
    /// Solve one MPC situation and print the solution document.
    Solve(cli::solve::Args),
    /// Solve-time benchmark table: ours vs. IPOPT over seeded situations.
    BenchSolve(cli::bench_solve::Args),
    /// Our solutions checked against IPOPT and the independently recomputed ORCA QPs.
    Verify(cli::verify::Args),
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::OrcaStep(a) => cli::orca_step::run(a),
        Command::Corridor(a) => cli::corridor::run(a),
        Command::EvalTracking(a) => cli::eval_tracking::run(a),
        Command::Plan(a) => cli::plan::run(a),
        Command::Solve(a) => cli::solve::run(a),
        Command::BenchSolve(a) => cli::bench_solve::run(a),
        Command::Verify(a) => cli::verify::run(a),
    }
}
