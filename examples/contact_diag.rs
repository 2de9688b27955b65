//! Where do the corridor's robot-human contacts at control instants come from?
//!
//! Runs the corridor scenarios at noise 0 with a planner wrapped so that every
//! cycle's observation and answer are kept, and compares each cycle's one-step
//! prediction (robot plan and predicted humans at `t + dt`) with the next
//! observation (the truth at noise 0). Prints the prediction errors and, for
//! every instant that starts inside a human, what the previous cycle expected.
//!
//! It also attributes every control period in which the robot touches a
//! human (continuously, not only at the instants): over the period it
//! compares four pairs of motions, each sampled 50 times: the true robot (the
//! simulator's arc under the command) against the true human (linear between
//! the two observations), the plan's robot (its first chord) against the
//! plan's prediction of the human, and the two crossings. A period whose
//! *plan* already touches the human is a contact the MPC chose or could not
//! avoid (its clearance slack used); otherwise the crossings tell whether the
//! robot's model (arc vs chord) or the human's prediction made the contact.
//!
//! `cargo run --release --example contact_diag -- [model] [scenarios]`
#[path = "common/recorder.rs"]
mod recorder;
use recorder::Recorder;
use sicnav_core::nav::{Observation, PlanOutput, Planner};
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{run_episode, WorldConfig};

/// Keeps every cycle's observation and answer.
fn both(
    p: &mut sicnav_runtime::mpc::MpcPlanner,
    o: &Observation,
) -> (PlanOutput, (Observation, PlanOutput)) {
    let out = p.plan(o);
    (out.clone(), (o.clone(), out))
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The point a fraction `s` of the way from `a` to `b`.
fn lerp(a: [f64; 2], b: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

fn quantiles(mut v: Vec<f64>) -> String {
    if v.is_empty() {
        return "-".into();
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let q = |f: f64| v[((v.len() - 1) as f64 * f) as usize];
    format!(
        "median {:.4} p90 {:.4} p99 {:.4} max {:.4} (n {})",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0),
        v.len()
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let model = args.get(1).map(String::as_str).unwrap_or("sicnav_h2_k8");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    // `-- model N show`: print every cycle of scenario N-1 instead
    let show = args.get(3).is_some_and(|s| s == "show");
    let mut rec = Recorder::new(
        sicnav_runtime::mpc::MpcPlanner::new(model).expect("model"),
        true,
        Box::new(both),
    );
    let cfg = WorldConfig::default();
    let mut cold = sicnav_runtime::mpc::MpcPlanner::new(model).expect("model");
    let mut strict = sicnav_runtime::mpc::MpcPlanner::new(model).expect("model");
    {
        let w = &mut strict.mpc().config_mut().weights;
        w.slack_l1 *= 100.0;
        w.slack_l2 *= 100.0;
    }
    // (default cold, strict cold) plan clearances of the plan-entered contacts
    let mut onsets: Vec<(f64, f64)> = vec![];
    let (mut robot_err, mut human_err, mut human_err_near) = (vec![], vec![], vec![]);
    let mut contacts = 0;
    // contact periods: [planned, robot model only, human prediction only, both, neither]
    let mut periods = [0usize; 5];
    // freezing cycles (|v_cmd| < 0.04 m/s, more than r_r from the goal) by status
    let mut freeze: std::collections::BTreeMap<String, usize> = Default::default();
    let mut freeze_near = vec![];
    let mut freeze_t = vec![];
    let mut late = std::collections::BTreeSet::new();
    let mut cycles = 0usize;
    for i in 0..n {
        if show && i + 1 != n {
            continue;
        }
        let sc = ScenarioKind::Corridor.generate(0, i);
        rec.reset();
        let _ = run_episode(&sc, &mut rec, &cfg, 0.0, i as u64, false);
        cycles += rec.log.len();
        if show {
            println!("goal {:?}", sc.robot_goal);
            for (o, out) in &rec.log {
                let hs: Vec<String> = o
                    .humans
                    .iter()
                    .map(|h| {
                        format!(
                            "({:.2},{:.2} v {:.2},{:.2})",
                            h.position[0], h.position[1], h.velocity[0], h.velocity[1]
                        )
                    })
                    .collect();
                println!(
                    "t {:5.2} robot ({:.2},{:.2}) th {:.2} v {:.2} | cmd {:.2} {:.2} {:?} it {} | {}",
                    o.time, o.robot.x, o.robot.y, o.robot.theta, o.robot.v,
                    out.command.v, out.command.omega, out.status, out.iterations, hs.join(" ")
                );
            }
            return;
        }
        for (o, out) in &rec.log {
            let gd = (o.goal[0] - o.robot.x).hypot(o.goal[1] - o.robot.y);
            if out.command.v.abs() < 0.04 && gd > o.robot_radius {
                *freeze.entry(format!("{:?}", out.status)).or_default() += 1;
                let near = o
                    .humans
                    .iter()
                    .map(|h| {
                        (h.position[0] - o.robot.x).hypot(h.position[1] - o.robot.y)
                            - h.radius
                            - o.robot_radius
                    })
                    .fold(f64::INFINITY, f64::min);
                freeze_near.push(near);
                freeze_t.push(o.time);
                if o.time > 12.0 {
                    late.insert(i);
                }
            }
        }
        for w in rec.log.windows(2) {
            let ((o0, out), (o1, _)) = (&w[0], &w[1]);
            if let Some((k, id, onset)) = attribute_period(o0, out, o1, i) {
                periods[k] += 1;
                if k == 0 && onset {
                    // a contact the plan enters from clearance: re-plan the
                    // same observation from a cold start with the default
                    // and with 100x slack penalties
                    let d = sample_clearance(&mut cold, o0, id);
                    let st = sample_clearance(&mut strict, o0, id);
                    println!(
                        "  onset re-planned cold: default {d:.3}, 100x slack penalties {st:.3} (plan clearance to human {id}, steps 1-2)"
                    );
                    onsets.push((d, st));
                }
            }
            let r1 = [o1.robot.x, o1.robot.y];
            let plan1 = out.robot_plan.get(1).copied();
            if let Some(p) = plan1 {
                robot_err.push(dist(p, r1));
            }
            for h in &o1.humans {
                let pred = out
                    .human_predictions
                    .iter()
                    .find(|(id, _)| *id == h.id)
                    .and_then(|(_, ps)| ps.get(1).copied());
                let near = dist(h.position, r1) < 1.5;
                if let Some(ph) = pred {
                    let e = dist(ph, h.position);
                    human_err.push(e);
                    if near {
                        human_err_near.push(e);
                    }
                }
                let clear = dist(h.position, r1) - o1.robot_radius - h.radius;
                if clear < 0.0 {
                    contacts += 1;
                    let was = o0.humans.iter().find(|g| g.id == h.id);
                    println!(
                        "scenario {i} t {:.2}: clearance {clear:.3} | previous cycle {:?} it {} | robot step error {:.3} | human {} predicted {} error {:.3} | predicted clearance {:.3} | speeds robot {:.2} human {:.2}",
                        o1.time,
                        out.status,
                        out.iterations,
                        plan1.map(|p| dist(p, r1)).unwrap_or(f64::NAN),
                        h.id,
                        pred.is_some(),
                        pred.map(|p| dist(p, h.position)).unwrap_or(f64::NAN),
                        match (plan1, pred) {
                            (Some(p), Some(q)) => dist(p, q) - o1.robot_radius - h.radius,
                            _ => f64::NAN,
                        },
                        o0.robot.v,
                        was.map(|g| g.velocity[0].hypot(g.velocity[1])).unwrap_or(f64::NAN),
                    );
                }
            }
        }
    }
    println!("instants inside a human: {contacts}");
    println!(
        "periods with a robot-human contact: {} (plan touches the human: {}; plan clear, made by the robot model only: {}, by the human prediction only: {}, by both: {}, by neither alone: {})",
        periods.iter().sum::<usize>(),
        periods[0],
        periods[1],
        periods[2],
        periods[3],
        periods[4]
    );
    let touch = |f: &dyn Fn(&(f64, f64)) -> f64| onsets.iter().filter(|o| f(o) < 0.0).count();
    println!(
        "contacts the plan enters from clearance: {}; re-planned cold, the plan still touches: {} (default), {} (100x slack penalties)",
        onsets.len(),
        touch(&|o| o.0),
        touch(&|o| o.1)
    );
    let (tried, kept) = rec.inner.mpc().contact_restarts;
    println!(
        "contact restarts (solver.contact_restart_slack): {tried} cold pieces tried in {cycles} cycles, {kept} kept"
    );
    println!("freezing cycles by status: {freeze:?}");
    println!(
        "  clearance to the nearest human then: {}",
        quantiles(freeze_near)
    );
    println!("  at times (s): {}", quantiles(freeze_t));
    println!("  scenarios frozen after 12 s: {late:?}");
    println!("robot one-step error: {}", quantiles(robot_err));
    println!(
        "human one-step error (predicted humans): {}",
        quantiles(human_err)
    );
    println!("  of humans within 1.5 m: {}", quantiles(human_err_near));
}

/// The deepest contact of a period: its class, the four minimum clearances,
/// the human, the plan's clearance at s = 0, 1/2, 1 and where its minimum lies.
type Worst = (usize, [f64; 4], u64, [f64; 3], f64);

/// Classifies one control period `o0 -> o1` with a robot-human contact (see
/// the module documentation): index into the `periods` counters, or `None`
/// without a contact or a plan. Prints one line per contact period (its
/// deepest human).
fn attribute_period(
    o0: &Observation,
    out: &PlanOutput,
    o1: &Observation,
    scenario: usize,
) -> Option<(usize, u64, bool)> {
    let (a0, a1) = (*out.robot_plan.first()?, *out.robot_plan.get(1)?);
    let dt = o1.time - o0.time;
    let start = [o0.robot.x, o0.robot.y, o0.robot.theta];
    let mut worst: Option<Worst> = None;
    for h1 in &o1.humans {
        let Some(h0) = o0.humans.iter().find(|g| g.id == h1.id) else {
            continue;
        };
        let pred = out
            .human_predictions
            .iter()
            .find(|(id, _)| *id == h1.id)
            .and_then(|(_, ps)| Some((*ps.first()?, *ps.get(1)?)));
        let rs = o1.robot_radius + h1.radius;
        // min clearance: [true/true, plan/plan, plan robot/true human, true robot/plan human]
        let mut c = [f64::INFINITY; 4];
        // the plan's clearance at s = 0, 1/2, 1 (its rows' sample points) and where its minimum lies
        let mut at = [f64::NAN; 3];
        let mut s_min = f64::NAN;
        for k in 0..=50 {
            let s = k as f64 / 50.0;
            let ra = sicnav_sim::world::unicycle(start, out.command.v, out.command.omega, s * dt);
            let ra = [ra[0], ra[1]];
            let ha = lerp(h0.position, h1.position, s);
            let rp = lerp(a0, a1, s);
            c[0] = c[0].min(dist(ra, ha) - rs);
            c[2] = c[2].min(dist(rp, ha) - rs);
            if let Some((q0, q1)) = pred {
                let hp = lerp(q0, q1, s);
                let cp = dist(rp, hp) - rs;
                if cp < c[1] {
                    s_min = s;
                }
                c[1] = c[1].min(cp);
                match k {
                    0 => at[0] = cp,
                    25 => at[1] = cp,
                    50 => at[2] = cp,
                    _ => {}
                }
                c[3] = c[3].min(dist(ra, hp) - rs);
            }
        }
        if c[0] >= 0.0 || pred.is_none() {
            continue;
        }
        let k = if c[1] < 0.0 {
            0
        } else {
            match (c[3] < 0.0, c[2] < 0.0) {
                (true, false) => 1,
                (false, true) => 2,
                (true, true) => 3,
                (false, false) => 4,
            }
        };
        if worst.is_none_or(|w| c[0] < w.1[0]) {
            worst = Some((k, c, h1.id, at, s_min));
        }
    }
    let (k, c, id, at, s_min) = worst?;
    println!(
        "scenario {scenario} t {:.2} human {id}: contact period, min clearance true {:.3} | plan {:.3} at s {:.2} (s = 0, 1/2, 1: {:.3} {:.3} {:.3}) | plan robot vs true human {:.3} | true robot vs predicted human {:.3} | {:?} cmd {:.2} {:.2}",
        o0.time, c[0], c[1], s_min, at[0], at[1], at[2], c[2], c[3], out.status, out.command.v, out.command.omega
    );
    Some((k, id, at[0] >= 0.0))
}

/// Cold re-plan of `o` by `planner`: the plan's smallest clearance (m, radii
/// only) to human `id` at steps 1 and 2 (sampled at the ends and midpoints).
fn sample_clearance(
    planner: &mut sicnav_runtime::mpc::MpcPlanner,
    o: &Observation,
    id: u64,
) -> f64 {
    planner.reset();
    let out = planner.plan(o);
    let Some(h) = o.humans.iter().find(|h| h.id == id) else {
        return f64::NAN;
    };
    let Some((_, ps)) = out.human_predictions.iter().find(|(i, _)| *i == id) else {
        return f64::NAN;
    };
    let rs = o.robot_radius + h.radius;
    let mut c = f64::INFINITY;
    for t in 0..2 {
        let (Some(a0), Some(a1), Some(q0), Some(q1)) = (
            out.robot_plan.get(t),
            out.robot_plan.get(t + 1),
            ps.get(t),
            ps.get(t + 1),
        ) else {
            break;
        };
        for s in [0.5, 1.0] {
            c = c.min(dist(lerp(*a0, *a1, s), lerp(*q0, *q1, s)) - rs);
        }
    }
    c
}
