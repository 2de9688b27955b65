//! `sicnav bench-solve`: solve-time table over a fixed, seeded set of
//! situations, cold and warm-started, single thread; with `--ipopt N` the
//! first N situations are also solved by IPOPT on the same NLP, side by side.
//! Times depend on the machine (and on its load), and through the deadline
//! so can the other columns; with `--deadline off` nothing but the times
//! does.
use super::Deadline;
use sicnav_core::nav::Observation;
use sicnav_runtime::mpc::{Mpc, MpcResult};
use sicnav_runtime::situations::{next_period, situation};
use sicnav_runtime::solver::Status;
use sicnav_sim::metrics::nearest_rank as quantile;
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
    /// Solver deadline per solve: seconds, or `off` for none (the iteration
    /// caps still hold), which makes every column but the times independent
    /// of the machine's speed. Default: the model's (`solver.deadline_s`).
    #[arg(long, value_parser = super::parse_deadline)]
    pub deadline: Option<Deadline>,
    /// Override the models' `solver.cold_live_iter` (200 in the shipped
    /// models: a cold solve first tries the whole NLP; 0: frozen pieces
    /// only).
    #[arg(long)]
    pub cold_live_iter: Option<usize>,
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
    /// 90th percentile of the iterations.
    pub iters_p90: usize,
    /// 99th percentile of the iterations.
    pub iters_p99: usize,
    /// Maximum iterations.
    pub iters_max: usize,
    /// Time per iteration over all solves (ms): the total time over the total
    /// iterations.
    pub ms_per_iter: f64,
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
        median_ms: quantile(&t, 0.5).unwrap_or(f64::NAN),
        p90_ms: quantile(&t, 0.9).unwrap_or(f64::NAN),
        p99_ms: quantile(&t, 0.99).unwrap_or(f64::NAN),
        max_ms: t.last().copied().unwrap_or(f64::NAN),
        iters_median: quantile(&it, 0.5).unwrap_or(0),
        iters_p90: quantile(&it, 0.9).unwrap_or(0),
        iters_p99: quantile(&it, 0.99).unwrap_or(0),
        iters_max: it.last().copied().unwrap_or(0),
        ms_per_iter: t.iter().sum::<f64>() / it.iter().sum::<usize>().max(1) as f64,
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

/// Runs the benchmark for one model (with `deadline`, else the model's,
/// and the solver settings `over` overridden where given); returns its
/// rows.
pub fn bench_model(
    model: &str,
    n: u64,
    seed: u64,
    ipopt: u64,
    deadline: Option<Deadline>,
    over: super::SolverOverrides,
) -> Result<Vec<Row>, String> {
    let mut mpc = Mpc::new(model).map_err(|e| e.to_string())?;
    over.apply(&mut mpc);
    if let Some(d) = deadline {
        mpc.settings.deadline = d.duration();
        mpc.warm_settings.deadline = d.duration();
    }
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
    println!("| model | mode | solves | converged | median ms | p90 ms | p99 ms | max ms | iters median | iters p90 | iters p99 | iters max | ms / iter |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!(
            "| {} | {} | {} | {:.1}% | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {:.3} |",
            r.model,
            r.mode,
            r.n,
            100.0 * r.converged,
            r.median_ms,
            r.p90_ms,
            r.p99_ms,
            r.max_ms,
            r.iters_median,
            r.iters_p90,
            r.iters_p99,
            r.iters_max,
            r.ms_per_iter
        );
    }
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    match args.deadline {
        Some(Deadline::Off) => eprintln!(
            "sicnav bench-solve: solver deadline off (all but the times independent of the machine's speed)"
        ),
        Some(Deadline::Seconds(s)) => eprintln!("sicnav bench-solve: solver deadline {s} s"),
        None => {}
    }
    let mut rows = Vec::new();
    for m in args
        .models
        .split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
    {
        let over = super::SolverOverrides {
            cold_live_iter: args.cold_live_iter,
            ..Default::default()
        };
        match bench_model(
            m,
            args.situations,
            args.seed,
            args.ipopt,
            args.deadline,
            over,
        ) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iteration_quantiles_are_nearest_rank() {
        // (time s, iterations, converged): 100 solves of 1..=100 iterations
        let rs: Vec<(f64, usize, bool)> = (1..=100)
            .rev()
            .map(|i| (i as f64 * 1e-3, i, i % 10 != 0))
            .collect();
        let r = row("m", "warm", &rs);
        assert_eq!(
            (r.iters_median, r.iters_p90, r.iters_p99, r.iters_max),
            (51, 90, 99, 100)
        );
        assert_eq!(r.n, 100);
        assert!((r.converged - 0.9).abs() < 1e-12);
        assert!((r.p90_ms - 90.0).abs() < 1e-9);
        // 5050 ms over 5050 iterations
        assert!((r.ms_per_iter - 1.0).abs() < 1e-12);
        let empty = row("m", "cold", &[]);
        assert_eq!((empty.n, empty.iters_p99), (0, 0));
        assert!(empty.median_ms.is_nan());
    }

    /// Without a deadline nothing but the times depends on the machine: two
    /// runs agree in every other column.
    #[test]
    fn without_a_deadline_only_the_times_differ_between_runs() {
        let a = bench_model(
            "sicnav_h1_k8",
            6,
            3,
            0,
            Some(Deadline::Off),
            Default::default(),
        )
        .unwrap();
        let b = bench_model(
            "sicnav_h1_k8",
            6,
            3,
            0,
            Some(Deadline::Off),
            Default::default(),
        )
        .unwrap();
        assert_eq!(a.len(), 2);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (
                    &x.mode,
                    x.n,
                    x.converged,
                    x.iters_median,
                    x.iters_p90,
                    x.iters_p99,
                    x.iters_max
                ),
                (
                    &y.mode,
                    y.n,
                    y.converged,
                    y.iters_median,
                    y.iters_p90,
                    y.iters_p99,
                    y.iters_max
                )
            );
        }
        assert!(bench_model("no_such_model", 1, 1, 0, None, Default::default()).is_err());
    }
}
