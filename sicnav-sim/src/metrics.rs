//! Episode metrics and their aggregation with 95% confidence intervals.
//!
//! * success: the robot centre within the robot radius of the goal before the
//!   time limit; navigation time is over successful episodes only;
//! * freezing instances: maximal runs of control cycles whose (clipped)
//!   commanded speed is below 0.04 m/s while the robot is not at its goal;
//! * collisions: the number of contacts (a contact is counted when it starts:
//!   the robot disc entering a human disc, or a wall within the robot radius),
//!   checked at every integration sub-step;
//! * clearance: the smallest distance between the robot disc and a human disc
//!   or a wall (negative in contact).
//!
//! Means come with a normal-approximation 95% interval `mean +- 1.96 s/sqrt(n)`;
//! the success rate with the Wilson score interval.
use crate::contact::ContactStats;
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use sicnav_core::nav::PlanStatus;

/// The `q`-quantile of ascending `sorted` by nearest rank (index
/// `round((n - 1) q)`); `None` if empty.
pub fn nearest_rank<T: Copy>(sorted: &[T], q: f64) -> Option<T> {
    let i = (sorted.len().checked_sub(1)? as f64 * q).round() as usize;
    sorted.get(i).copied()
}

/// JSON has no NaN: serde_json writes it as `null`; read `null` back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Metrics of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Scenario family.
    pub scenario: String,
    /// Scenario index.
    pub index: usize,
    /// Method name.
    pub method: String,
    /// Observation noise std (m, m/s).
    pub noise_std: f64,
    /// How the humans were observed: `additive` (the truth plus noise of
    /// `noise_std`) or the name of a [`crate::world::HumanObserver`] mode
    /// (`tracker`: detections and a tracker; `noise_std` then applies to the
    /// robot state and the walls only).
    #[serde(default = "additive")]
    pub observation: String,
    /// Mean number of humans in the planner's observation per cycle (the
    /// scenario's count with `additive`; confirmed tracks with `tracker`).
    #[serde(default)]
    pub observed_humans_mean: f64,
    /// Distinct human ids the planner was shown over the episode (more than
    /// the scenario's humans: id changes or false tracks).
    #[serde(default)]
    pub observed_ids: u32,
    /// Sub-steps refused because the robot centre would have crossed a wall
    /// (only with `WorldConfig::solid_walls`).
    #[serde(default)]
    pub wall_blocks: u32,
    /// The continuous-time contact audit ([`crate::contact`]).
    #[serde(default)]
    pub contacts: ContactStats,
    /// Reached the goal in time.
    pub success: bool,
    /// Time to reach the goal (s), if it did.
    pub nav_time: Option<f64>,
    /// Distance driven (m).
    pub path_length: f64,
    /// Freezing instances.
    pub freezing_instances: u32,
    /// Time spent frozen (s).
    pub frozen_time: f64,
    /// Robot-human contacts.
    pub human_collisions: u32,
    /// Robot-human contacts that began while the robot was stopped
    /// (commanded speed below the freezing threshold): a human walked into it.
    pub human_collisions_robot_stopped: u32,
    /// Robot-human contacts that began strictly between two control instants
    /// (where a planner constraining only the sampled instants does not look).
    pub human_collisions_between_steps: u32,
    /// Robot-wall contacts.
    pub wall_collisions: u32,
    /// Smallest robot-human clearance (m).
    pub min_human_clearance: f64,
    /// Smallest robot-wall clearance (m).
    pub min_wall_clearance: f64,
    /// Distance to the goal at the end (m; NaN, written as JSON `null`, until
    /// an episode run sets it).
    #[serde(deserialize_with = "nan_if_null")]
    pub final_goal_distance: f64,
    /// Planning cycles.
    pub cycles: u32,
    /// Mean solve time (s).
    pub solve_time_mean: f64,
    /// Largest solve time (s).
    pub solve_time_max: f64,
    /// Every cycle's solve time (ms), in order (for the quantiles of the
    /// aggregate; `[]` in episode files written before it existed).
    #[serde(default)]
    pub solve_times_ms: Vec<f32>,
    /// Every cycle's solver iterations as the planner reports them (the solve
    /// whose plan was used, all its pieces; 0 for planners without
    /// iterations), in order.
    #[serde(default)]
    pub solve_iterations: Vec<u32>,
    /// Cycles whose status was not `converged`.
    pub unconverged_cycles: u32,
    /// Cycles answered by the fallback.
    pub fallback_cycles: u32,
    /// Of the unconverged cycles: those that ended at the iteration cap.
    #[serde(default)]
    pub max_iterations_cycles: u32,
    /// Of the unconverged cycles: those that ended at the deadline.
    #[serde(default)]
    pub deadline_cycles: u32,
    /// Of the unconverged cycles: numerical failures.
    #[serde(default)]
    pub numerical_failure_cycles: u32,
    #[serde(skip)]
    solve_time_sum: f64,
}

impl EpisodeMetrics {
    /// Empty metrics for an episode of `scenario` with `method`.
    pub fn new(scenario: &Scenario, method: &str) -> Self {
        EpisodeMetrics {
            scenario: scenario.kind.clone(),
            index: scenario.index,
            method: method.to_string(),
            noise_std: 0.0,
            observation: additive(),
            observed_humans_mean: 0.0,
            observed_ids: 0,
            wall_blocks: 0,
            contacts: ContactStats::default(),
            success: false,
            nav_time: None,
            path_length: 0.0,
            freezing_instances: 0,
            frozen_time: 0.0,
            human_collisions: 0,
            human_collisions_robot_stopped: 0,
            human_collisions_between_steps: 0,
            wall_collisions: 0,
            min_human_clearance: f64::INFINITY,
            min_wall_clearance: f64::INFINITY,
            final_goal_distance: f64::NAN,
            cycles: 0,
            solve_time_mean: 0.0,
            solve_time_max: 0.0,
            solve_times_ms: Vec::new(),
            solve_iterations: Vec::new(),
            unconverged_cycles: 0,
            fallback_cycles: 0,
            max_iterations_cycles: 0,
            deadline_cycles: 0,
            numerical_failure_cycles: 0,
            solve_time_sum: 0.0,
        }
    }

    /// Records one planning cycle: its solve time (s), status and solver
    /// iterations.
    pub fn record_solve(&mut self, solve_time: f64, status: PlanStatus, iterations: usize) {
        self.cycles += 1;
        self.solve_time_sum += solve_time;
        self.solve_time_max = self.solve_time_max.max(solve_time);
        self.solve_times_ms.push((solve_time * 1e3) as f32);
        self.solve_iterations
            .push(u32::try_from(iterations).unwrap_or(u32::MAX));
        match status {
            PlanStatus::Converged => return,
            PlanStatus::Fallback => self.fallback_cycles += 1,
            PlanStatus::MaxIterations => self.max_iterations_cycles += 1,
            PlanStatus::Deadline => self.deadline_cycles += 1,
            PlanStatus::NumericalFailure => self.numerical_failure_cycles += 1,
        }
        self.unconverged_cycles += 1;
    }

    /// Finalises the derived fields.
    pub fn finish(&mut self) {
        self.solve_time_mean = if self.cycles > 0 {
            self.solve_time_sum / self.cycles as f64
        } else {
            0.0
        };
        // JSON has no infinity: no walls / no humans gives a large clearance marker.
        for c in [&mut self.min_human_clearance, &mut self.min_wall_clearance] {
            if !c.is_finite() {
                *c = 1e3;
            }
        }
    }
}

/// The name of the default observation mode.
pub fn additive() -> String {
    "additive".to_string()
}

/// Mean with a 95% confidence half-width.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Sample mean (NaN for no samples).
    pub mean: f64,
    /// Half-width of the 95% interval (NaN for fewer than 2 samples).
    pub ci95: f64,
    /// Number of samples.
    pub n: usize,
}

impl Stat {
    /// Mean and normal-approximation 95% half-width of `xs`.
    pub fn of(xs: &[f64]) -> Stat {
        let n = xs.len();
        if n == 0 {
            return Stat {
                mean: f64::NAN,
                ci95: f64::NAN,
                n,
            };
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        let ci95 = if n > 1 {
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            1.96 * (var / n as f64).sqrt()
        } else {
            f64::NAN
        };
        Stat { mean, ci95, n }
    }
}

/// Wilson score 95% interval `(low, high)` of `k` successes in `n` trials.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = 1.96f64;
    let nf = n as f64;
    let p = k as f64 / nf;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The aggregate of one method at one noise level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// Method name.
    pub method: String,
    /// Noise std.
    pub noise_std: f64,
    /// Observation mode (`additive`, `tracker`).
    pub observation: String,
    /// Episodes.
    pub episodes: usize,
    /// Success rate.
    pub success_rate: f64,
    /// Wilson 95% interval of the success rate.
    pub success_ci: (f64, f64),
    /// Navigation time over successful episodes (s).
    pub nav_time: Stat,
    /// Path length over successful episodes (m).
    pub path_length: Stat,
    /// Freezing instances per episode.
    pub freezing: Stat,
    /// Robot-human collisions per episode.
    pub human_collisions: Stat,
    /// Robot-human collisions per episode that began with the robot stopped.
    pub human_collisions_robot_stopped: Stat,
    /// Robot-human collisions per episode that began between control instants.
    pub human_collisions_between_steps: Stat,
    /// Robot-wall collisions per episode.
    pub wall_collisions: Stat,
    /// Episodes with at least one robot-human collision.
    pub episodes_with_human_collision: usize,
    /// Episodes with at least one wall collision.
    pub episodes_with_wall_collision: usize,
    /// Smallest clearance to humans per episode (m).
    pub min_human_clearance: Stat,
    /// Smallest clearance to walls per episode (m).
    pub min_wall_clearance: Stat,
    /// Mean solve time over all cycles (s).
    pub solve_time_mean: f64,
    /// Largest solve time (s).
    pub solve_time_max: f64,
    /// Median solve time over all cycles of all episodes (s; NaN without
    /// per-cycle times).
    pub solve_time_p50: f64,
    /// 99th percentile of the solve time over all cycles (s).
    pub solve_time_p99: f64,
    /// Median solver iterations over all cycles (NaN without per-cycle
    /// records).
    pub iterations_p50: f64,
    /// 99th percentile of the solver iterations over all cycles.
    pub iterations_p99: f64,
    /// Share of cycles not converged.
    pub unconverged_share: f64,
    /// Mean humans in the planner's observation per cycle, per episode.
    pub observed_humans: Stat,
    /// Distinct human ids shown to the planner per episode.
    pub observed_ids: Stat,
    /// Continuous-time robot-human contact events per episode.
    pub contact_events: Stat,
    /// Robot-human contact onsets seen at the control instants only, per episode.
    pub contact_events_at_instants: Stat,
    /// Continuous-time events containing no control instant, per episode.
    pub contact_events_unseen: Stat,
    /// Re-contacts (within one period of the previous event's end), per episode.
    pub recontacts: Stat,
    /// Time in contact with humans per episode (s).
    pub contact_time: Stat,
    /// Continuous-time robot-wall contact events per episode.
    pub wall_contact_events: Stat,
    /// Episodes in which the robot centre crossed a wall.
    pub episodes_with_wall_crossing: usize,
    /// Wall crossings refused (solid walls) per episode.
    pub wall_blocks: Stat,
}

impl Aggregate {
    /// The name of its line in figures: the method, followed by the
    /// observation mode in brackets unless it is `additive`.
    pub fn series(&self) -> String {
        if self.observation == "additive" {
            self.method.clone()
        } else {
            format!("{} [{}]", self.method, self.observation)
        }
    }

    /// Aggregates `eps` (all of one method, observation mode and noise
    /// level); the mode is that of the first episode (`additive` for none).
    pub fn of(method: &str, noise_std: f64, eps: &[&EpisodeMetrics]) -> Aggregate {
        let f = |g: &dyn Fn(&EpisodeMetrics) -> f64| eps.iter().map(|e| g(e)).collect::<Vec<_>>();
        let succ: Vec<&&EpisodeMetrics> = eps.iter().filter(|e| e.success).collect();
        let k = succ.len();
        let cycles: u64 = eps.iter().map(|e| e.cycles as u64).sum();
        let solve_sum: f64 = eps
            .iter()
            .map(|e| e.solve_time_mean * e.cycles as f64)
            .sum();
        let unconv: u64 = eps.iter().map(|e| e.unconverged_cycles as u64).sum();
        let pooled = |g: &dyn Fn(&EpisodeMetrics) -> Vec<f64>| {
            let mut v: Vec<f64> = eps.iter().flat_map(|e| g(e)).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let quantile = |v: &[f64], q: f64| nearest_rank(v, q).unwrap_or(f64::NAN);
        let times = pooled(&|e| {
            e.solve_times_ms
                .iter()
                .map(|&t| f64::from(t) * 1e-3)
                .collect()
        });
        let iters = pooled(&|e| e.solve_iterations.iter().map(|&i| f64::from(i)).collect());
        Aggregate {
            method: method.to_string(),
            noise_std,
            observation: eps.first().map_or_else(additive, |e| e.observation.clone()),
            episodes: eps.len(),
            success_rate: if eps.is_empty() {
                f64::NAN
            } else {
                k as f64 / eps.len() as f64
            },
            success_ci: wilson(k, eps.len()),
            nav_time: Stat::of(&succ.iter().filter_map(|e| e.nav_time).collect::<Vec<_>>()),
            path_length: Stat::of(&succ.iter().map(|e| e.path_length).collect::<Vec<_>>()),
            freezing: Stat::of(&f(&|e| e.freezing_instances as f64)),
            human_collisions: Stat::of(&f(&|e| e.human_collisions as f64)),
            human_collisions_robot_stopped: Stat::of(&f(&|e| {
                e.human_collisions_robot_stopped as f64
            })),
            human_collisions_between_steps: Stat::of(&f(&|e| {
                e.human_collisions_between_steps as f64
            })),
            wall_collisions: Stat::of(&f(&|e| e.wall_collisions as f64)),
            episodes_with_human_collision: eps.iter().filter(|e| e.human_collisions > 0).count(),
            episodes_with_wall_collision: eps.iter().filter(|e| e.wall_collisions > 0).count(),
            min_human_clearance: Stat::of(&f(&|e| e.min_human_clearance)),
            min_wall_clearance: Stat::of(&f(&|e| e.min_wall_clearance)),
            solve_time_mean: if cycles > 0 {
                solve_sum / cycles as f64
            } else {
                f64::NAN
            },
            solve_time_max: eps.iter().map(|e| e.solve_time_max).fold(0.0, f64::max),
            solve_time_p50: quantile(&times, 0.5),
            solve_time_p99: quantile(&times, 0.99),
            iterations_p50: quantile(&iters, 0.5),
            iterations_p99: quantile(&iters, 0.99),
            unconverged_share: if cycles > 0 {
                unconv as f64 / cycles as f64
            } else {
                f64::NAN
            },
            observed_humans: Stat::of(&f(&|e| e.observed_humans_mean)),
            observed_ids: Stat::of(&f(&|e| e.observed_ids as f64)),
            contact_events: Stat::of(&f(&|e| e.contacts.human_events as f64)),
            contact_events_at_instants: Stat::of(&f(&|e| {
                e.contacts.human_events_at_instants as f64
            })),
            contact_events_unseen: Stat::of(&f(&|e| {
                e.contacts.human_events_unseen_at_instants as f64
            })),
            recontacts: Stat::of(&f(&|e| e.contacts.human_recontacts as f64)),
            contact_time: Stat::of(&f(&|e| e.contacts.human_contact_time)),
            wall_contact_events: Stat::of(&f(&|e| e.contacts.wall_events as f64)),
            episodes_with_wall_crossing: eps
                .iter()
                .filter(|e| e.contacts.wall_crossings > 0)
                .count(),
            wall_blocks: Stat::of(&f(&|e| e.wall_blocks as f64)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioKind;

    #[test]
    fn stat_mean_and_interval() {
        let s = Stat::of(&[1.0, 2.0, 3.0, 4.0]);
        assert!((s.mean - 2.5).abs() < 1e-12);
        // sample std = sqrt(5/3)
        assert!((s.ci95 - 1.96 * (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
        assert!(Stat::of(&[]).mean.is_nan());
        assert!(Stat::of(&[3.0]).ci95.is_nan());
    }

    #[test]
    fn wilson_interval_known_values() {
        let (lo, hi) = wilson(0, 10);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.2775).abs() < 1e-3);
        let (lo, hi) = wilson(195, 200);
        assert!(lo < 0.975 && hi > 0.975 && lo > 0.94 && hi <= 1.0);
        let (lo, hi) = wilson(10, 10);
        assert!((lo - 0.7225).abs() < 1e-3 && hi == 1.0);
    }

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<u32> = (1..=100).collect();
        assert_eq!(nearest_rank(&v, 0.5), Some(51));
        assert_eq!(nearest_rank(&v, 0.99), Some(99));
        assert_eq!(nearest_rank(&v, 1.0), Some(100));
        assert_eq!(nearest_rank(&[7.0], 0.5), Some(7.0));
        assert_eq!(nearest_rank::<f64>(&[], 0.5), None);
    }

    #[test]
    fn aggregate_counts() {
        let s = ScenarioKind::Corridor.generate(0, 0);
        let mut a = EpisodeMetrics::new(&s, "x");
        a.success = true;
        a.nav_time = Some(10.0);
        a.freezing_instances = 2;
        a.human_collisions = 1;
        a.record_solve(0.01, PlanStatus::Converged, 12);
        a.record_solve(0.03, PlanStatus::Fallback, 80);
        a.finish();
        let mut c = EpisodeMetrics::new(&s, "x");
        for st in [
            PlanStatus::MaxIterations,
            PlanStatus::MaxIterations,
            PlanStatus::Deadline,
            PlanStatus::NumericalFailure,
            PlanStatus::Converged,
        ] {
            c.record_solve(0.01, st, 7);
        }
        assert_eq!(
            (
                c.unconverged_cycles,
                c.max_iterations_cycles,
                c.deadline_cycles,
                c.numerical_failure_cycles,
                c.fallback_cycles
            ),
            (4, 2, 1, 1, 0)
        );
        assert!((a.solve_time_mean - 0.02).abs() < 1e-12);
        let mut b = EpisodeMetrics::new(&s, "x");
        b.wall_collisions = 3;
        b.finish();
        let g = Aggregate::of("x", 0.0, &[&a, &b]);
        assert_eq!(g.episodes, 2);
        assert_eq!(g.success_rate, 0.5);
        assert_eq!(g.nav_time.n, 1);
        assert_eq!(g.nav_time.mean, 10.0);
        assert_eq!(g.freezing.mean, 1.0);
        assert_eq!(g.human_collisions.mean, 0.5);
        assert_eq!(g.wall_collisions.mean, 1.5);
        assert_eq!(g.episodes_with_human_collision, 1);
        assert_eq!(g.episodes_with_wall_collision, 1);
        assert!((g.unconverged_share - 0.5).abs() < 1e-12);
        // Robot-free metrics stay JSON-safe.
        assert!(b.min_human_clearance.is_finite());
        // quantiles pooled over the cycles of all episodes: 10, 30 and 10 ms
        let g = Aggregate::of("x", 0.0, &[&a, &b, &c]);
        assert!(
            (g.solve_time_p50 - 0.01).abs() < 1e-9,
            "{}",
            g.solve_time_p50
        );
        assert!(
            (g.solve_time_p99 - 0.03).abs() < 1e-9,
            "{}",
            g.solve_time_p99
        );
        assert!(Aggregate::of("x", 0.0, &[&b]).solve_time_p50.is_nan());
        // iterations 12, 80 and five times 7
        assert_eq!((g.iterations_p50, g.iterations_p99), (7.0, 80.0));
        assert!(Aggregate::of("x", 0.0, &[&b]).iterations_p99.is_nan());
        // metrics without an episode's end (NaN -> null) read back, and so
        // does an episode line written before the per-cycle records existed
        assert!(a.final_goal_distance.is_nan());
        let mut v = serde_json::to_value(&a).unwrap();
        assert!(v["final_goal_distance"].is_null());
        v.as_object_mut().unwrap().remove("solve_times_ms");
        v.as_object_mut().unwrap().remove("solve_iterations");
        let back: EpisodeMetrics = serde_json::from_value(v).unwrap();
        assert!(back.solve_times_ms.is_empty() && back.solve_iterations.is_empty());
        assert!(back.final_goal_distance.is_nan());
        assert_eq!(a.solve_times_ms, vec![10.0, 30.0]);
    }
}
