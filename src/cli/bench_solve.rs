//! `sicnav bench-solve`: solve-time table over a fixed, seeded set of
//! situations, cold and warm-started, single thread; with `--ipopt N` the
//! first N situations are also solved by IPOPT on the same NLP, side by side.
use sicnav_core::nav::Observation;
use sicnav_runtime::mpc::{Mpc, MpcResult};
use sicnav_runtime::situations::{next_period, situation};
use sicnav_runtime::solver::Status;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Comma-separated generated models.
    #[arg(long, default_value = "sicnav_h2_k8,cvmm_k8")]
    pub models: String,
    /// Situations per model.
    #[arg(long, default_value_t = 200)]
    pub situations: u64,
    /// Seed of the situation set.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also solve the first N situations with IPOPT (needs `--features ipopt`).
    #[arg(long, default_value_t = 0)]
    pub ipopt: u64,
    /// Write the table as JSON lines here too.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the scaling plot (median / p90 solve time per model) here.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Statistics of one (model, mode) row.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Model.
    pub model: String,
    /// `cold`, `warm`, `ipopt`.
    pub mode: String,
    /// Solves.
    pub n: usize,
    /// Converged share.
    pub converged: f64,
    /// Median (ms).
    pub median_ms: f64,
    /// 90th percentile (ms).
    pub p90_ms: f64,
    /// 99th percentile (ms).
    pub p99_ms: f64,
    /// Maximum (ms).
    pub max_ms: f64,
    /// Median iterations.
    pub iters_median: usize,
    /// Maximum iterations.
    pub iters_max: usize,
}

fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i]
}

fn row(model: &str, mode: &str, rs: &[(f64, usize, bool)]) -> Row {
    let mut t: Vec<f64> = rs.iter().map(|r| r.0 * 1e3).collect();
    t.sort_by(f64::total_cmp);
    let mut it: Vec<usize> = rs.iter().map(|r| r.1).collect();
    it.sort_unstable();
    Row {
        model: model.into(),
        mode: mode.into(),
        n: rs.len(),
        converged: rs.iter().filter(|r| r.2).count() as f64 / rs.len().max(1) as f64,
        median_ms: quantile(&t, 0.5),
        p90_ms: quantile(&t, 0.9),
        p99_ms: quantile(&t, 0.99),
        max_ms: t.last().copied().unwrap_or(f64::NAN),
        iters_median: it.get(it.len() / 2).copied().unwrap_or(0),
        iters_max: it.last().copied().unwrap_or(0),
    }
}

/// Solves and records `(wall time of the whole MPC cycle, iterations,
/// converged)`: the time includes packing, the initial guess (the ORCA
/// rollouts) and everything between the pieces, not only the IPM.
fn timed(mpc: &mut Mpc, obs: &Observation, warm: bool) -> (MpcResult, (f64, usize, bool)) {
    let t0 = std::time::Instant::now();
    let r = mpc.solve(obs, warm);
    let t = t0.elapsed().as_secs_f64();
    let rec = (t, r.info.iterations, r.status == Status::Converged);
    (r, rec)
}

fn rec(r: &MpcResult) -> (f64, usize, bool) {
    (
        r.info.time_total.as_secs_f64(),
        r.info.iterations,
        r.status == Status::Converged,
    )
}

/// Runs the benchmark for one model; returns its rows.
pub fn bench_model(model: &str, n: u64, seed: u64, ipopt: u64) -> Result<Vec<Row>, String> {
    let mut mpc = Mpc::new(model).map_err(|e| e.to_string())?;
    let dt = mpc.config().sizes.dt;
    let (mut cold, mut warm, mut ip) = (vec![], vec![], vec![]);
    for i in 0..n {
        let obs = situation(seed, i);
        mpc.reset();
        let (r, rc) = timed(&mut mpc, &obs, false);
        cold.push(rc);
        let next = next_period(&obs, r.robot_inputs[0], dt);
        let (_, rw) = timed(&mut mpc, &next, true);
        warm.push(rw);
        if i < ipopt {
            match crate::cli::reference::solve_ipopt(&mut mpc, &obs) {
                Ok(ri) => ip.push(rec(&ri)),
                Err(e) => return Err(e),
            }
        }
        if (i + 1) % (n / 10).max(1) == 0 {
            eprintln!("  {model}: {}/{n}", i + 1);
        }
    }
    let mut rows = vec![row(model, "cold", &cold), row(model, "warm", &warm)];
    if !ip.is_empty() {
        rows.push(row(model, "ipopt (cold)", &ip));
        let ours = row(model, "cold (same instances)", &cold[..ip.len()]);
        rows.push(ours);
    }
    Ok(rows)
}

/// Prints the Markdown table.
pub fn print_table(rows: &[Row]) {
    println!("| model | mode | solves | converged | median ms | p90 ms | p99 ms | max ms | iters median | iters max |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!(
            "| {} | {} | {} | {:.1}% | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |",
            r.model,
            r.mode,
            r.n,
            100.0 * r.converged,
            r.median_ms,
            r.p90_ms,
            r.p99_ms,
            r.max_ms,
            r.iters_median,
            r.iters_max
        );
    }
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    let mut rows = Vec::new();
    for m in args
        .models
        .split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
    {
        match bench_model(m, args.situations, args.seed, args.ipopt) {
            Ok(r) => rows.extend(r),
            Err(e) => {
                eprintln!("sicnav bench-solve: {e}");
                return ExitCode::from(2);
            }
        }
    }
    print_table(&rows);
    if let Some(p) = &args.json {
        let text: String = rows
            .iter()
            .map(|r| serde_json::to_string(r).unwrap_or_default() + "\n")
            .collect();
        if let Err(e) = std::fs::write(p, text) {
            eprintln!("sicnav bench-solve: cannot write {}: {e}", p.display());
            return ExitCode::from(1);
        }
    }
    if let Some(p) = &args.plot {
        if let Err(e) = crate::cli::plot::scaling_plot(&rows, p) {
            eprintln!("sicnav bench-solve: plot: {e}");
            return ExitCode::from(1);
        }
        eprintln!("wrote {}", p.display());
    }
    ExitCode::SUCCESS
}
