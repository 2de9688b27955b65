//! `sicnav corridor`: the paper's corridor benchmark (Sec. IV-C, Fig. 8):
//! scenarios x methods x noise levels in parallel, with a progress bar;
//! writes `summary.md`, `summary.csv`, `episodes.jsonl`, `figure.png` and
//! trajectory pictures into the output folder.
//!
//! Methods are registered in [`factory`]: the cheap references of
//! `sicnav-sim` (`orca`, `dwa`) and the MPC methods of `sicnav-runtime`
//! (`sicnav`, `cvmm`).
//!
//! Observation modes (`--observation`): `additive` (the default: the true
//! humans plus Gaussian noise of each `--noise` std) and `tracker`: the humans
//! are seen only through `sicnav-perception`'s synthetic detector and tracker
//! ([`TrackerObserver`]): 10 Hz frames of the true positions with
//! `N(0, 0.05^2)` noise, 10 % misses, 5 % false positives, 80 ± 30 ms latency
//! (5 % of the frames 0.1-0.3 s later), fed to the tracker, whose confirmed
//! tracks, projected to the control instant, are the planner's humans (their
//! ids, positions and velocities: no ground-truth velocity, no track before
//! three detections). `--noise` then applies to the robot state and the walls only
//! (default 0: exact). `additive:<parts>` puts the noise on some parts of the
//! observation only (`robot-position`, `robot-speed`, `robot` for both,
//! `human-positions`, `human-velocities`, `walls`,
//! joined by `+`), with the same draws as the full `additive` run, e.g.
//! `--observation additive,additive:human-velocities` to see how much of a
//! method's loss under noise comes from the humans' velocities. `ekf`: the
//! robot's state from `sicnav-perception`'s EKF ([`EkfRobotObserver`]) fed
//! with poses at every control instant and odometry at every robot sub-step
//! (20 Hz), both with noise of each `--noise` std, instead of the noisy state
//! itself; the humans and walls as in `additive`. `tracker+ekf`: both, the
//! field system's pipeline (`--noise` on the robot's measurements and the
//! walls).
use super::Deadline;
use sicnav_core::nav::{HumanObs, RobotState};
use sicnav_perception::robot_ekf::{EkfConfig, RobotEkf};
use sicnav_perception::synthetic::{DetectorConfig, GroundTruthHuman, TrackedCrowd};
use sicnav_perception::TrackerConfig;
use sicnav_sim::bench::{
    run_bench_observed, write_outputs, BenchConfig, Method, ObservationMode, PAPER_NOISE,
};
use sicnav_sim::planners::PlannerFactory;
use sicnav_sim::scenario::ScenarioKind;
use sicnav_sim::world::{HumanObserver, NoiseTargets, RobotObserver};
use std::path::PathBuf;
use std::process::ExitCode;

/// The perception pipeline in the loop: simulated detections of the true
/// humans into `sicnav-perception`'s tracker; the planner gets the tracks.
pub struct TrackerObserver {
    crowd: TrackedCrowd,
    rate: f64,
}

impl TrackerObserver {
    /// A detector (seeded with `seed`) and a tracker.
    pub fn new(det: DetectorConfig, trk: TrackerConfig, seed: u64) -> Result<Self, String> {
        let rate = det.rate;
        let crowd = TrackedCrowd::new(det, trk, seed).map_err(|e| e.to_string())?;
        Ok(TrackerObserver { crowd, rate })
    }

    /// The default pipeline (perception's synthetic defaults).
    pub fn with_defaults(seed: u64) -> Result<Self, String> {
        Self::new(DetectorConfig::default(), TrackerConfig::default(), seed)
    }
}

impl HumanObserver for TrackerObserver {
    /// The fewest instants per period whose spacing divides the frame
    /// period (5 for 0.25 s and 10 Hz: frames exactly every 0.1 s); if none up
    /// to 1,000, four per frame period (frames at the first instant after
    /// each due time).
    fn samples_per_period(&self, control_dt: f64) -> usize {
        let frames = control_dt * self.rate;
        if !(frames.is_finite() && frames > 0.0) {
            return 1;
        }
        (1..=1000usize)
            .find(|&n| {
                let k = n as f64 / frames;
                (k - k.round()).abs() < 1e-6 && k.round() >= 1.0
            })
            .unwrap_or_else(|| (4.0 * frames).ceil().clamp(1.0, 1000.0) as usize)
    }

    fn sense(&mut self, t: f64, humans: &[HumanObs], sensor: [f64; 2]) {
        let truth: Vec<GroundTruthHuman> = humans
            .iter()
            .map(|h| GroundTruthHuman {
                id: h.id,
                position: h.position,
                velocity: h.velocity,
                radius: h.radius,
            })
            .collect();
        self.crowd.step(t, &truth, sensor);
    }

    fn humans_at(&mut self, t: f64) -> Vec<HumanObs> {
        self.crowd.tracker().human_obs_at(t)
    }
}

/// The robot's state from `sicnav-perception`'s EKF: the world's noisy poses
/// (every control instant) and odometry (every robot sub-step) in, the
/// estimate at the control instant out. The filter is told the measurement
/// noise: `noise_std` on the position and the speed; the heading and the
/// angular rate it is given are the true ones, which it is told to 1e-3.
pub struct EkfRobotObserver {
    ekf: RobotEkf,
}

impl EkfRobotObserver {
    /// A filter for measurement noise of `noise_std` (m, m/s).
    pub fn new(noise_std: f64) -> Result<Self, String> {
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(format!("noise std {noise_std}: not finite and >= 0"));
        }
        let sigma = noise_std.max(1e-3);
        let cfg = EkfConfig {
            pose_sigma_xy: sigma,
            pose_sigma_theta: 1e-3,
            odom_sigma_v: sigma,
            odom_sigma_omega: 1e-3,
            ..EkfConfig::default()
        };
        let ekf = RobotEkf::new(cfg).map_err(|e| e.to_string())?;
        Ok(EkfRobotObserver { ekf })
    }
}

impl RobotObserver for EkfRobotObserver {
    fn pose(&mut self, t: f64, pose: [f64; 3]) {
        // a refused message is counted and logged by the filter
        let _ = self.ekf.push_pose(t, pose);
    }
    fn odometry(&mut self, t: f64, v: f64, omega: f64) {
        let _ = self.ekf.push_odom(t, v, omega);
    }
    fn state_at(&mut self, t: f64) -> RobotState {
        self.ekf.state_at(t)
    }
}

/// An observation mode by name.
fn observation_mode(name: &str) -> Result<ObservationMode, String> {
    let tracker = || -> sicnav_sim::bench::ObserverFactory {
        std::sync::Arc::new(|seed| {
            TrackerObserver::with_defaults(seed).map(|o| Box::new(o) as Box<dyn HumanObserver>)
        })
    };
    let ekf = || -> sicnav_sim::bench::RobotObserverFactory {
        std::sync::Arc::new(|noise, _seed| {
            EkfRobotObserver::new(noise).map(|o| Box::new(o) as Box<dyn RobotObserver>)
        })
    };
    let mode = |observer, robot| ObservationMode {
        name: name.to_string(),
        observer,
        targets: NoiseTargets::ALL,
        robot,
    };
    match name {
        "additive" => Ok(ObservationMode::additive()),
        "tracker" => Ok(mode(Some(tracker()), None)),
        "ekf" => Ok(mode(None, Some(ekf()))),
        // the field's pipeline: both estimators in the loop
        "tracker+ekf" => Ok(mode(Some(tracker()), Some(ekf()))),
        other => match other.strip_prefix("additive:") {
            Some(t) => NoiseTargets::parse(t)
                .map(ObservationMode::additive_on)
                .map_err(|e| format!("`{other}`: {e}")),
            None => Err(format!(
                "unknown observation `{other}` (known: additive, additive:<parts>, tracker, ekf, tracker+ekf)"
            )),
        },
    }
}

/// Every method, in the order of the tables.
const ALL_METHODS: &[&str] = &["sicnav", "cvmm", "orca", "dwa", "sicnav+cvmm"];
/// The methods of the default run (the paper's comparison plus the references).
const DEFAULT_METHODS: &[&str] = &["sicnav", "cvmm", "orca", "dwa"];

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of scenarios (default 200; 6 with --quick).
    #[arg(long)]
    pub scenarios: Option<usize>,
    /// Comma-separated methods (sicnav, cvmm, orca, dwa, sicnav+cvmm, or a generated model by name, e.g.
    /// sicnav_h3_k8); default: the first four.
    #[arg(long, value_delimiter = ',')]
    pub methods: Option<Vec<String>>,
    /// Comma-separated noise standard deviations (m, m/s); default 0,0.01,0.02,0.03,0.05,0.1,0.2 (0,0.05 with --quick;
    /// 0 with --observation tracker alone).
    #[arg(long, value_delimiter = ',')]
    pub noise: Option<Vec<f64>>,
    /// Comma-separated observation modes: additive (truth + noise), additive:<parts> (the noise on some parts
    /// only: robot-position, robot-speed, robot for both, human-positions, human-velocities, walls, joined by
    /// +), tracker (the humans through simulated detections and the tracker; --noise then applies to the robot
    /// state and walls only), ekf (the robot state from the EKF fed with noisy poses and odometry; the humans
    /// and walls as additive), tracker+ekf (both: the field's pipeline; --noise on the robot's measurements and
    /// the walls).
    #[arg(long, value_delimiter = ',', default_value = "additive")]
    pub observation: Vec<String>,
    /// Seed of the scenarios and of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/corridor")]
    pub out: PathBuf,
    /// A smoke run: a few scenarios, two noise levels (under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Scenario family: corridor (the paper's), circle, doorway.
    #[arg(long, default_value = "corridor")]
    pub scenario: String,
    /// How many scenarios get trajectory pictures (at the first noise level).
    #[arg(long, default_value_t = 3)]
    pub traced: usize,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Walls the robot centre cannot cross (it stops at them); by default walls only count contacts.
    #[arg(long)]
    pub solid_walls: bool,
    /// The MPC methods' solver deadline per control cycle: seconds, or `off` for none (the iteration caps
    /// still hold), which makes their results independent of the machine's speed. Default: the model's
    /// (`solver.deadline_s`, 0.1 s).
    #[arg(long, value_parser = super::parse_deadline)]
    pub deadline: Option<Deadline>,
}

/// The factory of a method by name; `deadline` replaces the MPC methods'
/// solver deadline where given.
fn factory(name: &str, deadline: Option<Deadline>) -> Result<PlannerFactory, String> {
    match name {
        "sicnav" => Ok(mpc_factory("sicnav_h2_k8", None, deadline)),
        "cvmm" => Ok(mpc_factory("cvmm_k8", None, deadline)),
        // SICNav with the constant-velocity MPC as a rung of its fallback ladder
        "sicnav+cvmm" => Ok(mpc_factory("sicnav_h2_k8", Some("cvmm_k8"), deadline)),
        // any generated model by its name, e.g. `sicnav_h3_k8`
        other => match sicnav_sim::planners::builtin(other) {
            Some(f) => Ok(f),
            None => match sicnav_runtime::mpc::find_model(other) {
                Ok(nlp) => Ok(mpc_factory(nlp.model, None, deadline)),
                Err(_) => Err(format!(
                    "unknown method `{other}` (known: {}, or a generated model: {})",
                    ALL_METHODS.join(", "),
                    sicnav_generated::MODELS
                        .iter()
                        .map(|m| m.model)
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            },
        },
    }
}

/// A factory of the generated MPC on `model` (one planner per episode), with
/// the MPC on `backup` as a rung of its fallback ladder.
fn mpc_factory(
    model: &'static str,
    backup: Option<&'static str>,
    deadline: Option<Deadline>,
) -> PlannerFactory {
    std::sync::Arc::new(move || {
        let mut p = sicnav_runtime::mpc::MpcPlanner::new(model);
        if let Some(b) = backup {
            p = p.and_then(|p| p.with_backup(b));
        }
        let mut p = p.map_err(|e| format!("model `{model}`: {e}"))?;
        if let Some(d) = deadline {
            p.set_deadline(d.duration());
        }
        Ok(Box::new(p) as Box<dyn sicnav_core::nav::Planner>)
    })
}

fn fail(msg: &str) -> ExitCode {
    eprintln!("sicnav corridor: {msg}");
    ExitCode::from(2)
}

/// Runs the command.
pub fn run(args: Args) -> ExitCode {
    let Some(kind) = ScenarioKind::parse(&args.scenario) else {
        return fail(&format!(
            "--scenario: unknown family `{}` (corridor, circle, doorway)",
            args.scenario
        ));
    };
    let scenarios = args.scenarios.unwrap_or(if args.quick { 6 } else { 200 });
    if scenarios == 0 {
        return fail("--scenarios: must be at least 1");
    }
    let mut modes = Vec::new();
    for o in &args.observation {
        match observation_mode(o.trim()) {
            Ok(m) if modes.iter().any(|x: &ObservationMode| x.name == m.name) => {}
            Ok(m) => modes.push(m),
            Err(e) => return fail(&format!("--observation: {e}")),
        }
    }
    if modes.is_empty() {
        return fail("--observation: no mode");
    }
    let tracker_only = modes.iter().all(|m| m.observer.is_some());
    let noise = args.noise.clone().unwrap_or_else(|| {
        if tracker_only {
            vec![0.0]
        } else if args.quick {
            vec![0.0, 0.05]
        } else {
            PAPER_NOISE.to_vec()
        }
    });
    if noise.is_empty() || noise.iter().any(|s| !s.is_finite() || *s < 0.0) {
        return fail("--noise: expected non-negative numbers");
    }
    let mut methods = Vec::new();
    match &args.methods {
        Some(names) => {
            for n in names {
                match factory(n.trim(), args.deadline) {
                    Ok(f) => methods.push(Method {
                        name: n.trim().to_string(),
                        factory: f,
                    }),
                    Err(e) => return fail(&format!("--methods: {e}")),
                }
            }
        }
        None => {
            for n in DEFAULT_METHODS {
                match factory(n, args.deadline) {
                    Ok(f) => methods.push(Method {
                        name: n.to_string(),
                        factory: f,
                    }),
                    Err(e) => eprintln!("sicnav corridor: skipping {n}: {e}"),
                }
            }
        }
    }
    if methods.is_empty() {
        return fail("--methods: no method to run");
    }
    let cfg = BenchConfig {
        kind,
        scenarios,
        noise,
        seed: args.seed,
        traced: args.traced.min(scenarios),
        world: sicnav_sim::world::WorldConfig {
            solid_walls: args.solid_walls,
            ..Default::default()
        },
    };
    eprintln!(
        "sicnav corridor: {} {} scenarios x {} methods ({}) x {} observation modes ({}) x {} noise levels",
        scenarios,
        kind.name(),
        methods.len(),
        methods
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        modes.len(),
        modes
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        cfg.noise.len()
    );
    match args.deadline {
        Some(Deadline::Off) => eprintln!(
            "sicnav corridor: MPC solver deadline off (results independent of the machine's speed)"
        ),
        Some(Deadline::Seconds(s)) => eprintln!("sicnav corridor: MPC solver deadline {s} s"),
        None => {}
    }
    let res = match run_bench_observed(&cfg, &methods, &modes, !args.no_progress) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    match write_outputs(&cfg, &res, &args.out) {
        Ok(files) => {
            print!("{}", sicnav_sim::bench::summary_markdown(&cfg, &res));
            eprintln!(
                "sicnav corridor: {} episodes in {:.1} s; wrote {} files into {}",
                res.episodes.len(),
                res.wall_time_s,
                files.len(),
                args.out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("sicnav corridor: {e}");
            ExitCode::from(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sicnav_core::nav::{Command, Observation, PlanOutput, PlanStatus, Planner};
    use sicnav_sim::world::{run_episode_observed, WorldConfig};
    use std::sync::{Arc, Mutex};

    /// On a robot driving an arc, the EKF's position and speed are closer to
    /// the truth than the measurements it is fed (noise 0.1 m, 0.1 m/s): the
    /// position error at most half the measurements', the speed's at most
    /// 0.6 times (about 0.55 here).
    #[test]
    fn ekf_observer_filters_the_noisy_measurements() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = Normal::new(0.0, 0.1).unwrap();
        let mut o = EkfRobotObserver::new(0.1).unwrap();
        let (v, w) = (0.8, 0.3);
        let (mut meas, mut est) = (0.0, 0.0);
        let (mut meas_v, mut est_v) = (0.0, 0.0);
        let mut count = 0.0;
        for k in 0..120 {
            let t = 0.25 * k as f64;
            // the arc of radius v / w from (0, 0) heading +x
            let (x, y, th) = (
                (v / w) * (w * t).sin(),
                (v / w) * (1.0 - (w * t).cos()),
                w * t,
            );
            for s in 1..=5 {
                let ts = t - 0.25 + 0.05 * s as f64;
                if ts > 0.0 {
                    o.odometry(ts, v + n.sample(&mut rng), w);
                }
            }
            let (zx, zy) = (x + n.sample(&mut rng), y + n.sample(&mut rng));
            o.pose(t, [zx, zy, th]);
            let s = o.state_at(t);
            if k >= 20 {
                meas += (zx - x).powi(2) + (zy - y).powi(2);
                est += (s.x - x).powi(2) + (s.y - y).powi(2);
                meas_v += 0.1f64.powi(2); // the odometry's noise variance
                est_v += (s.v - v).powi(2);
                count += 1.0;
            }
        }
        let rms = |a: f64| (a / count).sqrt();
        assert!(rms(est) < 0.5 * rms(meas), "{} vs {}", rms(est), rms(meas));
        assert!(
            rms(est_v) < 0.6 * rms(meas_v),
            "{} vs {}",
            rms(est_v),
            rms(meas_v)
        );
        assert!(EkfRobotObserver::new(f64::NAN).is_err());
        assert!(EkfRobotObserver::new(-0.1).is_err());
    }

    fn truth(id: u64, position: [f64; 2], velocity: [f64; 2]) -> HumanObs {
        HumanObs {
            id,
            position,
            velocity,
            radius: 0.3,
        }
    }

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    #[test]
    fn sensing_grid_puts_frames_on_the_frame_period() {
        let o = TrackerObserver::with_defaults(0).unwrap();
        assert_eq!(o.samples_per_period(0.25), 5);
        assert_eq!(o.samples_per_period(0.1), 1);
        assert_eq!(o.samples_per_period(0.5), 5);
        assert_eq!(o.samples_per_period(f64::NAN), 1);
        assert!(TrackerObserver::new(
            DetectorConfig {
                rate: 0.0,
                ..DetectorConfig::default()
            },
            TrackerConfig::default(),
            0
        )
        .is_err());
    }

    /// A human the detector never sees (hidden behind another one, seen from
    /// the robot) never reaches the planner; the velocities are the tracker's
    /// estimates, not the ground truth handed to the detector; ids are the
    /// tracker's.
    #[test]
    fn tracker_observation_does_not_leak_the_ground_truth() {
        let det = DetectorConfig {
            occlusion: true,
            miss_prob: 0.0,
            fp_rate: 0.0,
            ..DetectorConfig::default()
        };
        let mut o = TrackerObserver::new(det, TrackerConfig::default(), 7).unwrap();
        // Standing still, with a wrong velocity in the truth records.
        let bogus = [5.0, -5.0];
        let front = [2.0, 0.0];
        let hidden = [4.0, 0.05];
        let side = [0.0, 3.0];
        let hs = [
            truth(10, front, bogus),
            truth(11, hidden, bogus),
            truth(12, side, bogus),
        ];
        let mut shown = 0;
        for k in 0..=120 {
            let t = 0.05 * k as f64;
            o.sense(t, &hs, [0.0, 0.0]);
            if k % 5 == 0 {
                let obs = o.humans_at(t);
                assert!(
                    obs.iter().all(|h| dist(h.position, hidden) > 0.5),
                    "t = {t}: {obs:?}"
                );
                if t == 0.0 {
                    assert!(obs.is_empty(), "a track before any detection: {obs:?}");
                }
                if t >= 1.0 {
                    assert_eq!(obs.len(), 2, "t = {t}: {obs:?}");
                    assert!(obs.iter().any(|h| dist(h.position, front) < 0.3));
                    assert!(obs.iter().any(|h| dist(h.position, side) < 0.3), "{obs:?}");
                    for h in &obs {
                        assert!(h.velocity[0].hypot(h.velocity[1]) < 1.0, "{h:?}");
                    }
                    shown += obs.len();
                }
            }
        }
        assert!(shown > 0);
    }

    /// Keeps what it was shown; drives towards the goal.
    struct Keep(Arc<Mutex<Vec<Observation>>>);

    impl Planner for Keep {
        fn name(&self) -> &str {
            "keep"
        }
        fn reset(&mut self) {}
        fn plan(&mut self, obs: &Observation) -> PlanOutput {
            self.0.lock().unwrap().push(obs.clone());
            PlanOutput {
                command: Command { v: 0.6, omega: 0.0 },
                status: PlanStatus::Converged,
                solve_time_s: 0.0,
                iterations: 0,
                robot_plan: Vec::new(),
                human_predictions: Vec::new(),
            }
        }
    }

    fn corridor_observations(det: DetectorConfig, seed: u64) -> Vec<Observation> {
        let sc = ScenarioKind::Corridor.generate(0, 2);
        let kept = Arc::new(Mutex::new(Vec::new()));
        let mut o = TrackerObserver::new(det, TrackerConfig::default(), seed).unwrap();
        let cfg = WorldConfig {
            time_limit: 8.0,
            ..WorldConfig::default()
        };
        let _ = run_episode_observed(
            &sc,
            &mut Keep(kept.clone()),
            &cfg,
            0.0,
            3,
            Some(&mut o),
            false,
        );
        let v = kept.lock().unwrap().clone();
        v
    }

    #[test]
    fn undetected_humans_are_not_observed_in_an_episode() {
        // A detector that misses everyone: the planner never sees a human.
        let blind = DetectorConfig {
            miss_prob: 1.0,
            fp_rate: 0.0,
            ..DetectorConfig::default()
        };
        let obs = corridor_observations(blind, 1);
        assert_eq!(obs.len(), 32);
        assert!(obs.iter().all(|o| o.humans.is_empty()));
        // The default pipeline: nothing before three detections (t = 0.2 s at
        // the earliest, plus latency), tracks later, never the truth's ids 0..3
        // with its exact velocities.
        let obs = corridor_observations(DetectorConfig::default(), 1);
        assert!(obs[0].humans.is_empty() && obs[1].humans.is_empty());
        assert!(obs.iter().any(|o| !o.humans.is_empty()));
        assert!(obs.iter().all(|o| o.humans.len() <= 6));
    }
}
