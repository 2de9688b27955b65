//! Where do the closed loop's long cycles come from?
//!
//! Runs corridor scenarios (seed 0) with the SICNav planner and no solver
//! deadline (so the counts do not depend on the machine), records every
//! cycle's iterations, status and what the planner did in it, and prints the
//! iteration quantiles, the cycles at or above the 95th percentile by kind,
//! and every kind's count and mean iterations. A kind is the status followed
//! by letters: `R` the contact restart ran, `K` it was kept, `r` the ladder's
//! cold retry, `b` the backup MPC, `s` the shifted previous plan, `x` braking.
//!
//! `cargo run --release --example cycle_tail -- [noise] [scenarios] [model]`;
//! `ONLY=i` runs scenario `i` alone and lists its cycles, `TRACE_CYCLE=k`
//! prints the solver trace of its cycle `k` (stderr), `DUMP=1` lists every
//! cycle as `DUMP <scenario> <cycle> <iterations> <kind>`.
#[path = "common/recorder.rs"]
mod recorder;
use recorder::{Record, Recorder};
use sicnav_core::nav::Planner;
use sicnav_sim::metrics::nearest_rank;
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{run_episode, WorldConfig};
use std::collections::BTreeMap;

/// Records `(iterations, kind)` per cycle; traces cycle `trace_cycle`.
fn iterations_and_kind(trace_cycle: Option<usize>) -> Record<(usize, String)> {
    let mut k = 0;
    Box::new(move |p, obs| {
        let trace = trace_cycle == Some(k);
        k += 1;
        p.mpc().settings.trace = trace;
        p.mpc().warm_settings.trace = trace;
        let restarts = p.mpc().contact_restarts;
        let ladder = p.stats.clone();
        let out = p.plan(obs);
        let (r, l) = (p.mpc().contact_restarts, &p.stats);
        let mut kind = format!("{:?}", out.status);
        for (did, c) in [
            (r.0 > restarts.0, 'R'),
            (r.1 > restarts.1, 'K'),
            (l.retries > ladder.retries, 'r'),
            (l.backup > ladder.backup, 'b'),
            (l.shifted > ladder.shifted, 's'),
            (l.braked > ladder.braked, 'x'),
        ] {
            if did {
                kind.push(c);
            }
        }
        let it = out.iterations;
        (out, (it, kind))
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let noise: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let model = args.get(3).map_or("sicnav_h2_k8", String::as_str);
    let only: Option<usize> = std::env::var("ONLY").ok().and_then(|v| v.parse().ok());
    let trace_cycle = std::env::var("TRACE_CYCLE")
        .ok()
        .and_then(|v| v.parse().ok());
    let mut rec = Recorder::new(
        sicnav_runtime::mpc::MpcPlanner::new(model).expect("model"),
        false,
        iterations_and_kind(trace_cycle),
    );
    rec.inner.set_deadline(None);
    let cfg = WorldConfig::default();
    for i in (0..n).filter(|i| only.is_none_or(|o| o == *i)) {
        let sc = ScenarioKind::Corridor.generate(0, i);
        let before = rec.log.len();
        let _ = run_episode(&sc, &mut rec, &cfg, noise, i as u64, false);
        if std::env::var_os("DUMP").is_some() {
            for (k, (it, kind)) in rec.log[before..].iter().enumerate() {
                println!("DUMP {i} {k} {it} {kind}");
            }
        }
    }
    if only.is_some() {
        for (k, (it, kind)) in rec.log.iter().enumerate() {
            println!("cycle {k}: {it} iterations, {kind}");
        }
    }
    let mut its: Vec<usize> = rec.log.iter().map(|l| l.0).collect();
    its.sort_unstable();
    if its.is_empty() {
        println!("no cycles");
        return;
    }
    let q = |f: f64| nearest_rank(&its, f).unwrap_or(0);
    println!(
        "{model}, noise {noise}, {} cycles: iterations median {} p90 {} p99 {} max {}",
        its.len(),
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
    let p95 = q(0.95);
    let mut tail: BTreeMap<&str, usize> = BTreeMap::new();
    let mut all: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for (it, kind) in &rec.log {
        let e = all.entry(kind).or_default();
        e.0 += 1;
        e.1 += it;
        if *it >= p95 {
            *tail.entry(kind).or_default() += 1;
        }
    }
    println!("cycles with at least {p95} iterations (the 95th percentile), by kind:");
    for (kind, c) in &tail {
        println!("  {kind}: {c}");
    }
    println!("all cycles by kind (count, mean iterations):");
    for (kind, (c, s)) in &all {
        println!("  {kind}: {c}, {:.1}", *s as f64 / *c as f64);
    }
}
