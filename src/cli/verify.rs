//! `sicnav verify`: our solutions checked against IPOPT on the same NLP and
//! against the ORCA QP recomputed independently, over seeded situations
//! (issue 3, acceptance 1). Per situation, both solvers start cold from the
//! same guess, without a deadline (the IPOPT side is capped at 10 s of CPU
//! time), so everything but the times is independent of the machine.
//!
//! Checked where IPOPT converges: ours converges too, with an objective
//! within `1e-4` relative of IPOPT's or lower, and where IPOPT's plan keeps
//! every clearance, ours does. Checked at every solution of ours: primal
//! infeasibility and lower-level complementarity `<= 1e-6`, every predicted
//! ORCA velocity within `1e-4` m/s of the Clarabel optimum of that human's
//! ORCA QP at the predicted states.
use super::SolverOverrides;
use sicnav_runtime::mpc::{Mpc, MpcResult};
use sicnav_runtime::situations::situation;
use sicnav_runtime::solver::Status;
use sicnav_runtime::verify::lower_level_error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Relative objective tolerance (issue 3).
pub const OBJECTIVE_RTOL: f64 = 1e-4;
/// Primal infeasibility and complementarity bound.
pub const RESIDUAL_TOL: f64 = 1e-6;
/// Bound on a predicted velocity's distance to the ORCA optimum (m/s).
pub const VELOCITY_TOL: f64 = 1e-4;
/// A plan "keeps the clearance" when no clearance is violated by more (m).
pub const CLEARANCE_TOL: f64 = 1e-6;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Comma-separated generated models.
    #[arg(long, default_value = "cvmm_k8,sicnav_h1_k8,sicnav_h2_k8")]
    pub models: String,
    /// Situations per model.
    #[arg(long, default_value_t = 100)]
    pub situations: u64,
    /// Seed of the situation set (`sicnav_runtime::situations`).
    #[arg(long, default_value_t = 11)]
    pub seed: u64,
    /// Override the models' `solver.neighbour_pieces` (0 in the shipped
    /// models: a piece's solution is final).
    #[arg(long)]
    pub neighbour_pieces: Option<usize>,
    /// Override the models' `solver.cold_live_iter` (200 in the shipped
    /// models: a cold solve first tries the whole NLP; 0: frozen pieces
    /// only).
    #[arg(long)]
    pub cold_live_iter: Option<usize>,
    /// Write one JSON line per situation here too.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One situation, both solvers.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Case {
    /// Model.
    pub model: String,
    /// Situation index.
    pub situation: u64,
    /// Our status.
    pub ours_status: String,
    /// IPOPT's status.
    pub ipopt_status: String,
    /// Our objective.
    pub ours_objective: f64,
    /// IPOPT's objective.
    pub ipopt_objective: f64,
    /// `(ours - IPOPT) / max(1, |IPOPT|)`.
    pub objective_rel: f64,
    /// Our primal infeasibility.
    pub ours_primal: f64,
    /// IPOPT's primal infeasibility.
    pub ipopt_primal: f64,
    /// Our largest `|lambda_i g_i|`.
    pub ours_complementarity: f64,
    /// Our largest distance to the ORCA optimum (m/s).
    pub ours_orca_error: f64,
    /// IPOPT's largest distance to the ORCA optimum (m/s).
    pub ipopt_orca_error: f64,
    /// ORCA QPs recomputed for our solution.
    pub orca_qps: usize,
    /// Our largest clearance violation (m).
    pub ours_clearance: f64,
    /// IPOPT's largest clearance violation (m).
    pub ipopt_clearance: f64,
    /// Our iterations.
    pub ours_iterations: usize,
    /// IPOPT's iterations.
    pub ipopt_iterations: usize,
    /// Our time (ms).
    pub ours_ms: f64,
    /// IPOPT's time (ms).
    pub ipopt_ms: f64,
    /// The checks this situation fails (empty: all hold).
    pub failures: Vec<String>,
}

fn status_name(s: Status) -> String {
    format!("{s:?}")
}

/// The checks of one situation.
pub fn judge(c: &mut Case, ours_ok: bool, ipopt_ok: bool) {
    let mut f = Vec::new();
    if ipopt_ok {
        if !ours_ok {
            f.push("IPOPT converged, ours did not".to_string());
        } else if c.objective_rel > OBJECTIVE_RTOL {
            f.push(format!(
                "objective {:.6e} above IPOPT's {:.6e} (rel {:.2e})",
                c.ours_objective, c.ipopt_objective, c.objective_rel
            ));
        }
        if ours_ok && c.ipopt_clearance <= CLEARANCE_TOL && c.ours_clearance > CLEARANCE_TOL {
            f.push(format!(
                "clearance violated by {:.3e} m where IPOPT's plan keeps it",
                c.ours_clearance
            ));
        }
    }
    if ours_ok {
        if c.ours_primal > RESIDUAL_TOL {
            f.push(format!("primal infeasibility {:.2e}", c.ours_primal));
        }
        if c.ours_complementarity > RESIDUAL_TOL {
            f.push(format!("complementarity {:.2e}", c.ours_complementarity));
        }
        if c.ours_orca_error.is_nan() || c.ours_orca_error > VELOCITY_TOL {
            f.push(format!(
                "predicted velocity {:.2e} m/s from the ORCA optimum",
                c.ours_orca_error
            ));
        }
    }
    c.failures = f;
}

/// Solves situation `i` of the set `seed` with `mpc` (cold, from a reset)
/// and with IPOPT, and judges the pair.
pub fn check_one(mpc: &mut Mpc, model: &str, seed: u64, i: u64) -> Result<Case, String> {
    let obs = situation(seed, i);
    mpc.reset();
    let t0 = Instant::now();
    let ours: MpcResult = mpc.solve(&obs, false);
    let ours_ms = t0.elapsed().as_secs_f64() * 1e3;
    let ours_ll = lower_level_error(mpc, &obs, &ours);
    mpc.reset();
    let t1 = Instant::now();
    let ip = crate::cli::reference::solve_ipopt(mpc, &obs)?;
    let ipopt_ms = t1.elapsed().as_secs_f64() * 1e3;
    let ip_ll = lower_level_error(mpc, &obs, &ip);
    mpc.reset();
    let ours_ok = ours.status == Status::Converged;
    let ipopt_ok = ip.status == Status::Converged;
    let mut c = Case {
        model: model.to_string(),
        situation: i,
        ours_status: status_name(ours.status),
        ipopt_status: status_name(ip.status),
        ours_objective: ours.info.objective,
        ipopt_objective: ip.info.objective,
        objective_rel: (ours.info.objective - ip.info.objective) / ip.info.objective.abs().max(1.0),
        ours_primal: ours.info.primal,
        ipopt_primal: ip.info.primal,
        ours_complementarity: ours.complementarity,
        ours_orca_error: ours_ll.velocity_error.max(ours_ll.pref_velocity_error),
        ipopt_orca_error: ip_ll.velocity_error.max(ip_ll.pref_velocity_error),
        orca_qps: ours_ll.qps,
        ours_clearance: ours.clearance_violation,
        ipopt_clearance: ip.clearance_violation,
        ours_iterations: ours.info.iterations,
        ipopt_iterations: ip.info.iterations,
        ours_ms,
        ipopt_ms,
        failures: Vec::new(),
    };
    judge(&mut c, ours_ok, ipopt_ok);
    Ok(c)
}

/// Checks `n` situations of `model` (progress on stderr), with the
/// solver settings `over` overridden where given.
pub fn verify_model(
    model: &str,
    n: u64,
    seed: u64,
    over: SolverOverrides,
) -> Result<Vec<Case>, String> {
    let mut mpc = Mpc::new(model).map_err(|e| e.to_string())?;
    mpc.settings.deadline = None;
    mpc.warm_settings.deadline = None;
    over.apply(&mut mpc);
    let started = Instant::now();
    let mut out = Vec::with_capacity(n as usize);
    for i in 0..n {
        out.push(check_one(&mut mpc, model, seed, i)?);
        if (i + 1) % (n / 10).max(1) == 0 || i + 1 == n {
            let failing = out.iter().filter(|c| !c.failures.is_empty()).count();
            eprintln!(
                "  {model}: {}/{n} situations, {failing} failing, {:.0} s",
                i + 1,
                started.elapsed().as_secs_f64()
            );
        }
    }
    Ok(out)
}

/// One model's summary row.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Model.
    pub model: String,
    /// Situations.
    pub n: usize,
    /// IPOPT converged.
    pub ipopt_converged: usize,
    /// Ours converged.
    pub ours_converged: usize,
    /// Ours converged where IPOPT did.
    pub ours_where_ipopt: usize,
    /// Where both converged: ours lower than IPOPT's by more than the
    /// tolerance, within it, higher.
    pub lower: usize,
    /// See `lower`.
    pub within: usize,
    /// See `lower`.
    pub higher: usize,
    /// Where IPOPT's plan keeps every clearance and both converged: ours too.
    pub clearance_kept: usize,
    /// See `clearance_kept`: IPOPT's keeps it.
    pub clearance_ipopt: usize,
    /// Over our converged solutions: worst primal infeasibility.
    pub worst_primal: f64,
    /// Worst complementarity.
    pub worst_complementarity: f64,
    /// Worst distance to the ORCA optimum (m/s).
    pub worst_orca: f64,
    /// Over IPOPT's converged solutions: worst distance to the ORCA optimum.
    pub ipopt_worst_orca: f64,
    /// Median times (ms): ours, IPOPT.
    pub ours_median_ms: f64,
    /// See `ours_median_ms`.
    pub ipopt_median_ms: f64,
    /// Situations failing a check.
    pub failing: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    sicnav_sim::metrics::nearest_rank(&v, 0.5).unwrap_or(f64::NAN)
}

/// Summarises one model's cases.
pub fn summarise(model: &str, cases: &[Case]) -> Summary {
    let conv = |s: &str| s == status_name(Status::Converged);
    let both: Vec<&Case> = cases
        .iter()
        .filter(|c| conv(&c.ours_status) && conv(&c.ipopt_status))
        .collect();
    let ours: Vec<&Case> = cases.iter().filter(|c| conv(&c.ours_status)).collect();
    let worst =
        |f: &dyn Fn(&Case) -> f64, cs: &[&Case]| cs.iter().map(|c| f(c)).fold(0.0f64, f64::max);
    let ipopt_conv: Vec<&Case> = cases.iter().filter(|c| conv(&c.ipopt_status)).collect();
    let clearance_ipopt: Vec<&&Case> = both
        .iter()
        .filter(|c| c.ipopt_clearance <= CLEARANCE_TOL)
        .collect();
    Summary {
        model: model.to_string(),
        n: cases.len(),
        ipopt_converged: ipopt_conv.len(),
        ours_converged: ours.len(),
        ours_where_ipopt: both.len(),
        lower: both
            .iter()
            .filter(|c| c.objective_rel < -OBJECTIVE_RTOL)
            .count(),
        within: both
            .iter()
            .filter(|c| c.objective_rel.abs() <= OBJECTIVE_RTOL)
            .count(),
        higher: both
            .iter()
            .filter(|c| c.objective_rel > OBJECTIVE_RTOL)
            .count(),
        clearance_kept: clearance_ipopt
            .iter()
            .filter(|c| c.ours_clearance <= CLEARANCE_TOL)
            .count(),
        clearance_ipopt: clearance_ipopt.len(),
        worst_primal: worst(&|c| c.ours_primal, &ours),
        worst_complementarity: worst(&|c| c.ours_complementarity, &ours),
        worst_orca: worst(&|c| c.ours_orca_error, &ours),
        ipopt_worst_orca: worst(&|c| c.ipopt_orca_error, &ipopt_conv),
        ours_median_ms: median(cases.iter().map(|c| c.ours_ms).collect()),
        ipopt_median_ms: median(cases.iter().map(|c| c.ipopt_ms).collect()),
        failing: cases.iter().filter(|c| !c.failures.is_empty()).count(),
    }
}

/// Prints the Markdown table.
pub fn print_table(rows: &[Summary]) {
    println!("| model | situations | IPOPT converged | ours converged | ours where IPOPT converged | objective vs IPOPT: lower / within 1e-4 / higher | clearance kept where IPOPT's is | worst primal | worst complementarity | worst ORCA velocity error (m/s) | IPOPT's worst ORCA error | median ms ours / IPOPT | failing |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!(
            "| {} | {} | {} | {} | {} / {} | {} / {} / {} | {} / {} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.2} / {:.1} | {} |",
            r.model,
            r.n,
            r.ipopt_converged,
            r.ours_converged,
            r.ours_where_ipopt,
            r.ipopt_converged,
            r.lower,
            r.within,
            r.higher,
            r.clearance_kept,
            r.clearance_ipopt,
            r.worst_primal,
            r.worst_complementarity,
            r.worst_orca,
            r.ipopt_worst_orca,
            r.ours_median_ms,
            r.ipopt_median_ms,
            r.failing
        );
    }
}

/// Runs the command: exit 0 when every check holds, 1 when one fails, 2 on
/// bad arguments or a build without IPOPT.
pub fn run(args: Args) -> ExitCode {
    if !cfg!(feature = "ipopt") {
        eprintln!(
            "sicnav verify: this build has no IPOPT: install coinor-libipopt-dev and build with `--features ipopt`"
        );
        return ExitCode::from(2);
    }
    if args.situations == 0 {
        eprintln!("sicnav verify: --situations must be at least 1");
        return ExitCode::from(2);
    }
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for m in args
        .models
        .split(',')
        .map(str::trim)
        .filter(|m| !m.is_empty())
    {
        let over = SolverOverrides {
            neighbour_pieces: args.neighbour_pieces,
            cold_live_iter: args.cold_live_iter,
        };
        match verify_model(m, args.situations, args.seed, over) {
            Ok(cases) => {
                rows.push(summarise(m, &cases));
                all.extend(cases);
            }
            Err(e) => {
                eprintln!("sicnav verify: {e}");
                return ExitCode::from(2);
            }
        }
    }
    print_table(&rows);
    let failing: Vec<&Case> = all.iter().filter(|c| !c.failures.is_empty()).collect();
    for c in &failing {
        println!(
            "- {} situation {}: {}",
            c.model,
            c.situation,
            c.failures.join("; ")
        );
    }
    if let Some(p) = &args.json {
        let text: String = all
            .iter()
            .map(|c| serde_json::to_string(c).unwrap_or_default() + "\n")
            .collect();
        if let Err(e) = std::fs::write(p, text) {
            eprintln!("sicnav verify: cannot write {}: {e}", p.display());
            return ExitCode::from(1);
        }
    }
    if failing.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(ours: Status, ipopt: Status) -> Case {
        Case {
            model: "m".into(),
            situation: 0,
            ours_status: status_name(ours),
            ipopt_status: status_name(ipopt),
            ours_objective: 10.0,
            ipopt_objective: 10.0,
            objective_rel: 0.0,
            ours_primal: 1e-9,
            ipopt_primal: 1e-9,
            ours_complementarity: 1e-10,
            ours_orca_error: 1e-7,
            ipopt_orca_error: 1e-7,
            orca_qps: 8,
            ours_clearance: 0.0,
            ipopt_clearance: 0.0,
            ours_iterations: 10,
            ipopt_iterations: 30,
            ours_ms: 1.0,
            ipopt_ms: 100.0,
            failures: vec![],
        }
    }

    fn judged(mut c: Case) -> Vec<String> {
        let ok = |s: &str| s == status_name(Status::Converged);
        let (a, b) = (ok(&c.ours_status), ok(&c.ipopt_status));
        judge(&mut c, a, b);
        c.failures
    }

    #[test]
    fn every_check_can_fail() {
        use Status::{Converged, MaxIterations};
        assert!(judged(case(Converged, Converged)).is_empty());
        // IPOPT failing leaves only our own residual checks
        assert!(judged(case(MaxIterations, MaxIterations)).is_empty());
        assert!(judged(case(Converged, MaxIterations)).is_empty());
        let f = judged(case(MaxIterations, Converged));
        assert_eq!(f.len(), 1);
        assert!(f[0].contains("ours did not"));
        let mut c = case(Converged, Converged);
        c.objective_rel = 2e-4;
        assert!(judged(c.clone())[0].contains("objective"));
        c.objective_rel = -0.5; // lower than IPOPT's: fine
        assert!(judged(c).is_empty());
        let mut c = case(Converged, Converged);
        c.ours_clearance = 0.01;
        assert!(judged(c.clone())[0].contains("clearance"));
        c.ipopt_clearance = 0.02; // IPOPT's plan does not keep it either
        assert!(judged(c).is_empty());
        let mut c = case(Converged, MaxIterations);
        c.ours_primal = 1e-5;
        c.ours_complementarity = 1e-5;
        c.ours_orca_error = f64::NAN;
        let f = judged(c);
        assert_eq!(f.len(), 3, "{f:?}");
    }

    #[test]
    fn summary_counts() {
        use Status::{Converged, MaxIterations};
        let mut cs = vec![case(Converged, Converged); 4];
        cs[1].objective_rel = -1e-3;
        cs[2].objective_rel = 1e-3;
        cs[3].ipopt_status = status_name(MaxIterations);
        cs[0].ours_clearance = 0.5;
        cs.push(case(MaxIterations, Converged));
        for c in &mut cs {
            let ok = |s: &str| s == status_name(Status::Converged);
            let (a, b) = (ok(&c.ours_status), ok(&c.ipopt_status));
            judge(c, a, b);
        }
        let s = summarise("m", &cs);
        assert_eq!((s.n, s.ipopt_converged, s.ours_converged), (5, 4, 4));
        assert_eq!(s.ours_where_ipopt, 3);
        assert_eq!((s.lower, s.within, s.higher), (1, 1, 1));
        assert_eq!((s.clearance_kept, s.clearance_ipopt), (2, 3));
        // situations 0 (clearance), 2 (objective), 4 (not converged)
        assert_eq!(s.failing, 3);
    }

    /// Bench situations of seed 11 whose first piece's solution is held at
    /// the boundary of its piece, well above IPOPT's objective:
    /// `sicnav_h1_k8` 5 and 6 and `sicnav_h2_k8` 6 by cut-off-circle case
    /// regions, `sicnav_h2_k8` 68 by those and a biactive active set. With
    /// pieces alone (`cold_live_iter` 0) the neighbouring pieces reach
    /// IPOPT's objective; the shipped cold solve (the whole NLP first)
    /// reaches it (68: a lower one) without them. (Situations where IPOPT
    /// converges in well under a second: its cap is CPU time, which the
    /// other tests' threads share.)
    #[cfg(feature = "ipopt")]
    #[test]
    fn neighbour_pieces_and_the_whole_nlp_reach_ipopts_objective() {
        for (model, i) in [
            ("sicnav_h1_k8", 5),
            ("sicnav_h1_k8", 6),
            ("sicnav_h2_k8", 6),
            ("sicnav_h2_k8", 68),
        ] {
            let pieces = |k| SolverOverrides {
                neighbour_pieces: Some(k),
                cold_live_iter: Some(0),
            };
            for (over, above) in [
                (pieces(0), true),
                (pieces(3), false),
                (SolverOverrides::default(), false),
            ] {
                let mut mpc = Mpc::new(model).unwrap();
                mpc.settings.deadline = None;
                mpc.warm_settings.deadline = None;
                over.apply(&mut mpc);
                let c = check_one(&mut mpc, model, 11, i).unwrap();
                assert_eq!(c.ipopt_status, status_name(Status::Converged));
                if above {
                    assert!(c.objective_rel > 0.1, "{c:?}");
                } else {
                    // within, or lower (the whole NLP finds a lower local
                    // solution than IPOPT's in `sicnav_h2_k8` 68)
                    assert!(c.objective_rel <= OBJECTIVE_RTOL, "{c:?}");
                    assert!(c.failures.is_empty(), "{c:?}");
                }
            }
        }
    }
}
