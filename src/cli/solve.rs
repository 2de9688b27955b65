//! `sicnav solve --model NAME --scenario FILE [--solver ipopt]`: one MPC
//! situation, the solution document of interfaces.md on stdout.
use serde_json::{json, Value};
use sicnav_runtime::mpc::{Mpc, MpcResult, Role};
use sicnav_runtime::scenario::parse_scenario;
use std::path::PathBuf;
use std::process::ExitCode;

/// Which solver.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverChoice {
    /// The generated interior-point solver.
    Sicnav,
    /// IPOPT (MUMPS) on exactly the same NLP (needs the `ipopt` feature).
    Ipopt,
}

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Generated model name (see `models/`).
    #[arg(long, default_value = "sicnav_h2_k8")]
    pub model: String,
    /// Scenario JSON file (`-` for stdin).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Solver.
    #[arg(long, value_enum, default_value_t = SolverChoice::Sicnav)]
    pub solver: SolverChoice,
}

fn status_name(r: &MpcResult) -> &'static str {
    use sicnav_runtime::solver::Status::*;
    match r.status {
        Converged => "converged",
        MaxIterations => "max_iterations",
        Deadline => "deadline",
        NumericalFailure => "numerical_failure",
    }
}

/// The interfaces.md solution document.
pub fn document(mpc: &Mpc, r: &MpcResult, solver: &str) -> Value {
    let cfg = mpc.config();
    let humans: Vec<Value> = r
        .humans
        .iter()
        .map(|h| {
            let mut o = json!({
                "id": h.id,
                "role": h.role.as_str(),
                "radius": h.radius,
                "states": h.states,
            });
            if let Role::Orca(_) = h.role {
                o["max_speed"] = json!(cfg.orca.human_max_speed);
                o["pref_velocities"] = json!(h.pref_velocities);
                o["multipliers"] = json!(h.multipliers);
            }
            o
        })
        .collect();
    let u0 = r.robot_inputs[0];
    json!({
        "status": status_name(r),
        "solver": solver,
        "model": cfg.name,
        "iterations": r.info.iterations,
        "solve_time_s": r.info.time_total.as_secs_f64(),
        "objective": r.info.objective,
        "residuals": {
            "primal": r.info.primal,
            "dual": r.info.dual,
            "complementarity": r.complementarity,
            "barrier_complementarity": r.info.complementarity,
        },
        "command": [u0[0], u0[1]],
        "dt": cfg.sizes.dt,
        "robot_plan": r.robot_plan,
        "robot_inputs": r.robot_inputs,
        "orca": {
            "time_horizon": cfg.orca.time_horizon,
            "time_horizon_obst": cfg.orca.time_horizon_obst,
            "responsibility": cfg.orca.responsibility,
            "slack_weight": cfg.orca.slack_weight,
            "robot_radius": mpc.params()[mpc.layout().common.robot_radius] + cfg.orca.radius_margin,
        },
        "segments_used": r.segments_used,
        "soft_violation": r.soft_violation.max(0.0).sqrt(),
        "clearance_violation": r.clearance_violation.max(0.0),
        "warm_start": r.warm,
        "humans": humans,
    })
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    let text = if args.scenario.as_os_str() == "-" {
        let mut s = String::new();
        if let Err(e) = std::io::Read::read_to_string(&mut std::io::stdin(), &mut s) {
            eprintln!("sicnav solve: cannot read stdin: {e}");
            return ExitCode::from(2);
        }
        s
    } else {
        match std::fs::read_to_string(&args.scenario) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("sicnav solve: cannot read {}: {e}", args.scenario.display());
                return ExitCode::from(2);
            }
        }
    };
    let obs = match parse_scenario(&text) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("sicnav solve: scenario: {e}");
            return ExitCode::from(2);
        }
    };
    let Some(desc) = sicnav::find_model(&args.model) else {
        let known: Vec<&str> = sicnav_generated::MODELS.iter().map(|m| m.model).collect();
        eprintln!(
            "sicnav solve: unknown model `{}` (known: {})",
            args.model,
            known.join(", ")
        );
        return ExitCode::from(2);
    };
    let mut mpc = match Mpc::from_descriptor(desc) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("sicnav solve: {e}");
            return ExitCode::from(2);
        }
    };
    let (r, solver) = match args.solver {
        SolverChoice::Sicnav => (mpc.solve(&obs, false), "sicnav"),
        SolverChoice::Ipopt => match crate::cli::reference::solve_ipopt(&mut mpc, &obs) {
            Ok(r) => (r, "ipopt"),
            Err(e) => {
                eprintln!("sicnav solve: {e}");
                return ExitCode::from(2);
            }
        },
    };
    println!("{}", document(&mpc, &r, solver));
    ExitCode::SUCCESS
}
