//! The benchmark runner: scenarios x methods x noise levels in parallel
//! (rayon), with a progress bar, aggregated per method and noise level, and
//! the output files (`summary.md`, `summary.csv`, `episodes.jsonl`, the
//! four-panel figure and trajectory pictures).
use crate::metrics::{Aggregate, EpisodeMetrics};
use crate::planners::PlannerFactory;
use crate::plot;
use crate::scenario::{Scenario, ScenarioKind};
use crate::world::{
    run_episode_with, HumanObserver, NoiseTargets, Observers, RobotObserver, Trace, WorldConfig,
};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The paper's noise levels (std, m and m/s).
pub const PAPER_NOISE: &[f64] = &[0.0, 0.01, 0.02, 0.03, 0.05, 0.1, 0.2];

/// A method: a name and a factory building a fresh planner per episode.
#[derive(Clone)]
pub struct Method {
    /// Name (a column of the outputs).
    pub name: String,
    /// Factory.
    pub factory: PlannerFactory,
}

/// A factory of the observer of one episode, given that episode's seed.
pub type ObserverFactory =
    std::sync::Arc<dyn Fn(u64) -> Result<Box<dyn HumanObserver>, String> + Send + Sync>;

/// A factory of the robot observer of one episode, given the run's noise std
/// and that episode's seed.
pub type RobotObserverFactory =
    std::sync::Arc<dyn Fn(f64, u64) -> Result<Box<dyn RobotObserver>, String> + Send + Sync>;

/// How the planner observes the humans (and the robot) in a run.
#[derive(Clone)]
pub struct ObservationMode {
    /// Name (the `observation` column): `additive`, `additive:<targets>`
    /// ([`Self::additive_on`]) or the observer's.
    pub name: String,
    /// `None`: the truth plus the additive noise; otherwise a fresh
    /// observer per episode (the additive noise then applies to the robot
    /// state and the walls only).
    pub observer: Option<ObserverFactory>,
    /// What the additive noise applies to (with an observer, only its
    /// robot and walls parts matter).
    pub targets: NoiseTargets,
    /// `None`: the robot state is the truth plus the additive noise;
    /// otherwise a fresh estimator per episode fed with noisy measurements
    /// ([`RobotObserver`]).
    pub robot: Option<RobotObserverFactory>,
}

impl ObservationMode {
    /// The default: the humans' truth plus additive Gaussian noise on
    /// everything.
    pub fn additive() -> Self {
        Self::additive_on(NoiseTargets::ALL)
    }

    /// The truth plus additive noise on `targets` only, named
    /// `additive:<targets>` (`additive` for all of them): a sweep over such
    /// modes shows which part's noise a method suffers from.
    pub fn additive_on(targets: NoiseTargets) -> Self {
        let name = if targets == NoiseTargets::ALL {
            crate::metrics::additive()
        } else {
            format!("{}:{}", crate::metrics::additive(), targets.label())
        };
        ObservationMode {
            name,
            observer: None,
            targets,
            robot: None,
        }
    }
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    /// Scenario family.
    pub kind: ScenarioKind,
    /// Number of scenarios.
    pub scenarios: usize,
    /// Noise levels.
    pub noise: Vec<f64>,
    /// Seed of the scenarios and the noise.
    pub seed: u64,
    /// Simulation settings.
    pub world: WorldConfig,
    /// Scenarios (the first ones) whose episodes at the first noise level are traced for pictures.
    pub traced: usize,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            kind: ScenarioKind::Corridor,
            scenarios: 200,
            noise: PAPER_NOISE.to_vec(),
            seed: 0,
            world: WorldConfig::default(),
            traced: 3,
        }
    }
}

/// One traced episode.
#[derive(Clone, Debug)]
pub struct TracedEpisode {
    /// Its metrics.
    pub metrics: EpisodeMetrics,
    /// Its scenario.
    pub scenario: Scenario,
    /// Its trajectories.
    pub trace: Trace,
}

/// Everything a run produced.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Per-episode metrics (method-major, then noise, then scenario).
    pub episodes: Vec<EpisodeMetrics>,
    /// Per method and noise level.
    pub aggregates: Vec<Aggregate>,
    /// Traced episodes.
    pub traces: Vec<TracedEpisode>,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
    /// Worker threads used.
    pub threads: usize,
}

/// Noise stream seed of one episode: a function of the seed, the scenario
/// and the noise level's value only, so every method faces the same draws at
/// the same noise level, in whatever run and list of levels.
fn noise_seed(seed: u64, noise_std: f64, scenario: usize) -> u64 {
    let mut z = seed
        .wrapping_add(0x9e37_79b9_7f4a_7c15u64.wrapping_mul(1 + scenario as u64))
        .wrapping_add(noise_std.to_bits().rotate_left(17));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Seed of an episode's observer: derived from its noise stream's seed, so
/// every method faces the same detections' randomness.
fn observer_seed(noise_seed: u64) -> u64 {
    noise_seed ^ 0x6a09_e667_f3bc_c909
}

/// Runs the benchmark with the additive observation noise (see
/// [`run_bench_observed`]).
pub fn run_bench(
    cfg: &BenchConfig,
    methods: &[Method],
    progress: bool,
) -> Result<BenchResult, String> {
    run_bench_observed(cfg, methods, &[ObservationMode::additive()], progress)
}

/// Runs methods x observation modes x noise levels x scenarios. Every
/// factory is tried once first, so a method or observer that cannot be built
/// fails the run before anything starts.
pub fn run_bench_observed(
    cfg: &BenchConfig,
    methods: &[Method],
    modes: &[ObservationMode],
    progress: bool,
) -> Result<BenchResult, String> {
    for m in methods {
        (m.factory)().map_err(|e| format!("method `{}`: {e}", m.name))?;
    }
    for o in modes {
        if let Some(f) = &o.observer {
            f(0).map_err(|e| format!("observation `{}`: {e}", o.name))?;
        }
        if let Some(f) = &o.robot {
            for &noise in &cfg.noise {
                f(noise, 0).map_err(|e| format!("observation `{}`: {e}", o.name))?;
            }
        }
    }
    let scenarios: Vec<Scenario> = (0..cfg.scenarios)
        .map(|i| cfg.kind.generate(cfg.seed, i))
        .collect();
    let jobs: Vec<(usize, usize, usize, usize)> = (0..methods.len())
        .flat_map(|m| {
            (0..modes.len()).flat_map(move |o| {
                (0..cfg.noise.len())
                    .flat_map(move |n| (0..cfg.scenarios).map(move |s| (m, o, n, s)))
            })
        })
        .collect();
    let pb = if progress {
        let pb = ProgressBar::new(jobs.len() as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} episodes (eta {eta})",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        pb
    } else {
        ProgressBar::hidden()
    };
    let worlds: Vec<WorldConfig> = modes
        .iter()
        .map(|o| WorldConfig {
            noise_targets: o.targets,
            ..cfg.world.clone()
        })
        .collect();
    let t0 = Instant::now();
    let results: Vec<Result<(EpisodeMetrics, Option<Trace>), String>> = jobs
        .par_iter()
        .map(|&(m, o, n, s)| {
            let mut planner =
                (methods[m].factory)().map_err(|e| format!("method `{}`: {e}", methods[m].name))?;
            let trace = n == 0 && s < cfg.traced;
            let seed = noise_seed(cfg.seed, cfg.noise[n], s);
            let mut observer = match &modes[o].observer {
                Some(f) => Some(
                    f(observer_seed(seed))
                        .map_err(|e| format!("observation `{}`: {e}", modes[o].name))?,
                ),
                None => None,
            };
            let mut robot = match &modes[o].robot {
                Some(f) => Some(
                    f(cfg.noise[n], observer_seed(seed))
                        .map_err(|e| format!("observation `{}`: {e}", modes[o].name))?,
                ),
                None => None,
            };
            let observers = Observers {
                humans: observer
                    .as_mut()
                    .map(|b| b.as_mut() as &mut dyn HumanObserver),
                robot: robot.as_mut().map(|b| b.as_mut() as &mut dyn RobotObserver),
            };
            let (mut metrics, tr) = run_episode_with(
                &scenarios[s],
                planner.as_mut(),
                &worlds[o],
                cfg.noise[n],
                seed,
                observers,
                trace,
            );
            metrics.method = methods[m].name.clone();
            metrics.observation = modes[o].name.clone();
            pb.inc(1);
            Ok((metrics, tr))
        })
        .collect();
    pb.finish_and_clear();
    let wall_time_s = t0.elapsed().as_secs_f64();
    let mut episodes = Vec::with_capacity(results.len());
    let mut traces = Vec::new();
    for (r, &(_, _, _, s)) in results.into_iter().zip(&jobs) {
        let (metrics, tr) = r?;
        if let Some(trace) = tr {
            traces.push(TracedEpisode {
                metrics: metrics.clone(),
                scenario: scenarios[s].clone(),
                trace,
            });
        }
        episodes.push(metrics);
    }
    let mut aggregates = Vec::new();
    for m in methods {
        for o in modes {
            for &noise in &cfg.noise {
                let eps: Vec<&EpisodeMetrics> = episodes
                    .iter()
                    .filter(|e| {
                        e.method == m.name && e.observation == o.name && e.noise_std == noise
                    })
                    .collect();
                let mut a = Aggregate::of(&m.name, noise, &eps);
                a.observation = o.name.clone();
                aggregates.push(a);
            }
        }
    }
    Ok(BenchResult {
        episodes,
        aggregates,
        traces,
        wall_time_s,
        threads: rayon::current_num_threads(),
    })
}

fn fmt(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".to_string()
    }
}

fn pm(s: &crate::metrics::Stat, digits: usize) -> String {
    if s.ci95.is_finite() {
        format!("{} ± {}", fmt(s.mean, digits), fmt(s.ci95, digits))
    } else {
        fmt(s.mean, digits)
    }
}

/// The summary as CSV: one row per method and noise level.
pub fn summary_csv(aggs: &[Aggregate]) -> String {
    let mut s = String::from(
        "method,noise_std,observation,episodes,success_rate,success_ci_low,success_ci_high,nav_time_mean,nav_time_ci95,\
         path_length_mean,freezing_mean,freezing_ci95,human_collisions_mean,human_collisions_ci95,\
         human_collisions_robot_stopped_mean,human_collisions_between_steps_mean,wall_collisions_mean,wall_collisions_ci95,episodes_with_human_collision,episodes_with_wall_collision,\
         min_human_clearance_mean,min_wall_clearance_mean,solve_time_mean_s,solve_time_max_s,unconverged_share,\
         observed_humans_mean,observed_ids_mean,contact_events_mean,contact_events_at_instants_mean,\
         contact_events_unseen_mean,recontacts_mean,contact_time_mean,wall_contact_events_mean,\
         episodes_with_wall_crossing,wall_blocks_mean,solve_time_p50_s,solve_time_p99_s,\
         iterations_p50,iterations_p99\n",
    );
    let c = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    for a in aggs {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            a.method,
            a.noise_std,
            a.observation,
            a.episodes,
            c(a.success_rate),
            c(a.success_ci.0),
            c(a.success_ci.1),
            c(a.nav_time.mean),
            c(a.nav_time.ci95),
            c(a.path_length.mean),
            c(a.freezing.mean),
            c(a.freezing.ci95),
            c(a.human_collisions.mean),
            c(a.human_collisions.ci95),
            c(a.human_collisions_robot_stopped.mean),
            c(a.human_collisions_between_steps.mean),
            c(a.wall_collisions.mean),
            c(a.wall_collisions.ci95),
            a.episodes_with_human_collision,
            a.episodes_with_wall_collision,
            c(a.min_human_clearance.mean),
            c(a.min_wall_clearance.mean),
            c(a.solve_time_mean),
            c(a.solve_time_max),
            c(a.unconverged_share),
            c(a.observed_humans.mean),
            c(a.observed_ids.mean),
            c(a.contact_events.mean),
            c(a.contact_events_at_instants.mean),
            c(a.contact_events_unseen.mean),
            c(a.recontacts.mean),
            c(a.contact_time.mean),
            c(a.wall_contact_events.mean),
            a.episodes_with_wall_crossing,
            c(a.wall_blocks.mean),
            c(a.solve_time_p50),
            c(a.solve_time_p99),
            c(a.iterations_p50),
            c(a.iterations_p99),
        );
    }
    s
}

/// The summary as a Markdown table (means ± 95% half-widths).
pub fn summary_markdown(cfg: &BenchConfig, res: &BenchResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {} benchmark\n\n{} scenarios (seed {}), noise std {:?}, {} episodes in {:.1} s on {} threads.\n\
         Means ± 95% half-widths; success rate with its Wilson 95% interval; navigation time and path \
         length over successful episodes; collisions are contacts per episode.\n",
        cfg.kind.name(),
        cfg.scenarios,
        cfg.seed,
        cfg.noise,
        res.episodes.len(),
        res.wall_time_s,
        res.threads
    );
    s.push_str(
        "| method | noise std | observation | episodes | success | nav time (s) | path (m) | freezing | human coll. | of which robot stopped | wall coll. | min clear. humans (m) | solve mean (ms) | solve p50 / p99 (ms) | solve max (ms) |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for a in &res.aggregates {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} [{}, {}] | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} |",
            a.method,
            a.noise_std,
            a.observation,
            a.episodes,
            fmt(a.success_rate, 3),
            fmt(a.success_ci.0, 3),
            fmt(a.success_ci.1, 3),
            pm(&a.nav_time, 2),
            pm(&a.path_length, 2),
            pm(&a.freezing, 2),
            pm(&a.human_collisions, 3),
            fmt(a.human_collisions_robot_stopped.mean, 3),
            pm(&a.wall_collisions, 3),
            pm(&a.min_human_clearance, 3),
            fmt(a.solve_time_mean * 1e3, 3),
            fmt(a.solve_time_p50 * 1e3, 3),
            fmt(a.solve_time_p99 * 1e3, 2),
            fmt(a.solve_time_max * 1e3, 2),
        );
    }
    s
}

/// Writes every output into `dir` (created if needed); returns the files written.
pub fn write_outputs(
    cfg: &BenchConfig,
    res: &BenchResult,
    dir: &Path,
) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut written = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<(), String> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        written.push(p.display().to_string());
        Ok(())
    };
    put("summary.md", &summary_markdown(cfg, res))?;
    put("summary.csv", &summary_csv(&res.aggregates))?;
    let mut jsonl = String::new();
    for e in &res.episodes {
        jsonl.push_str(&serde_json::to_string(e).map_err(|e| e.to_string())?);
        jsonl.push('\n');
    }
    put("episodes.jsonl", &jsonl)?;
    let fig = dir.join("figure.png");
    plot::four_panel(&res.aggregates, &fig)?;
    written.push(fig.display().to_string());
    for t in &res.traces {
        let mode = if t.metrics.observation == "additive" {
            String::new()
        } else {
            // `additive:human-positions+walls` -> `_additive-human-positions-walls`
            format!("_{}", t.metrics.observation.replace([':', '+'], "-"))
        };
        let p = dir.join(format!(
            "trajectory_{}{}_{}_{}.png",
            t.metrics.method, mode, t.scenario.kind, t.scenario.index
        ));
        plot::trajectory(t, &p)?;
        written.push(p.display().to_string());
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planners::builtin;

    #[test]
    fn noise_streams_depend_on_the_level_not_its_position() {
        assert_eq!(noise_seed(3, 0.05, 7), noise_seed(3, 0.05, 7));
        assert_ne!(noise_seed(3, 0.05, 7), noise_seed(3, 0.1, 7));
        assert_ne!(noise_seed(3, 0.05, 7), noise_seed(3, 0.05, 8));
        assert_ne!(noise_seed(3, 0.05, 7), noise_seed(4, 0.05, 7));
        // A level gives the same episodes alone or within a sweep.
        let m = vec![Method {
            name: "orca".into(),
            factory: builtin("orca").unwrap(),
        }];
        let cfg = |noise: Vec<f64>| BenchConfig {
            scenarios: 2,
            noise,
            traced: 0,
            ..BenchConfig::default()
        };
        let alone = run_bench(&cfg(vec![0.05]), &m, false).unwrap();
        let sweep = run_bench(&cfg(vec![0.0, 0.05]), &m, false).unwrap();
        let at = |r: &BenchResult| -> Vec<f64> {
            r.episodes
                .iter()
                .filter(|e| e.noise_std == 0.05)
                .map(|e| e.path_length)
                .collect()
        };
        assert_eq!(at(&alone), at(&sweep));
    }

    #[test]
    fn csv_has_one_row_per_method_and_level() {
        let m: Vec<Method> = ["orca", "dwa"]
            .iter()
            .map(|n| Method {
                name: n.to_string(),
                factory: builtin(n).unwrap(),
            })
            .collect();
        let cfg = BenchConfig {
            scenarios: 2,
            noise: vec![0.0, 0.1],
            traced: 1,
            ..BenchConfig::default()
        };
        let res = run_bench(&cfg, &m, false).unwrap();
        assert_eq!(res.episodes.len(), 8);
        assert_eq!(res.traces.len(), 2);
        let csv = summary_csv(&res.aggregates);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 5);
        let ncol = lines[0].split(',').count();
        assert!(lines.iter().all(|l| l.split(',').count() == ncol));
        assert!(lines[1].starts_with("orca,0,additive,2,"));
        let md = summary_markdown(&cfg, &res);
        assert_eq!(
            md.lines()
                .filter(|l| l.starts_with("| orca") || l.starts_with("| dwa"))
                .count(),
            4
        );
        // A failing factory stops the run before it starts.
        let bad = vec![Method {
            name: "broken".into(),
            factory: std::sync::Arc::new(|| Err("no model".to_string())),
        }];
        assert!(run_bench(&cfg, &bad, false).unwrap_err().contains("broken"));
    }
}
