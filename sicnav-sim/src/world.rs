//! The simulated world: a unicycle robot, ORCA humans that see the robot as
//! an agent with its actual velocity, and walls as segments.
//!
//! One control cycle (period `control_dt`, 0.25 s by default):
//! 1. the planner gets an [`Observation`] of the true state, with zero-mean
//!    Gaussian noise of std `noise_std` on the robot position and speed, the
//!    human positions and velocities and the wall endpoints (never on the
//!    truth; [`WorldConfig::noise_targets`] can restrict it to some of these);
//! 2. its command is clipped to the robot limits of the MPC model
//!    ([`sicnav_core::config::Robot`]: speed, angular rate, acceleration,
//!    deceleration, angular acceleration);
//! 3. the humans take one RVO2 step of `control_dt` (the robot is a passive
//!    agent at its true position and velocity);
//! 4. the robot follows the command on exact unicycle arcs over `substeps`
//!    sub-steps, during which collisions, clearance and goal arrival are
//!    checked against the linearly moving humans.
//!
//! With a [`HumanObserver`] ([`run_episode_observed`]), step 1 takes the
//! humans from the observer instead of the noisy truth: the world shows it the
//! true humans and the robot position (the sensor) at `t = 0` and at
//! `samples_per_period` equally spaced instants of every period (the humans
//! move linearly within a period, so these are exact), and asks it for the
//! planner's view at each control instant. The robot state and the walls keep
//! the additive noise of `noise_std`.
//!
//! Every sub-step also feeds the continuous-time contact audit
//! ([`crate::contact`]). With `solid_walls`, a sub-step whose chord would take
//! the robot centre across a wall is refused and the robot stops for the rest
//! of the period (the observer's sensor positions, used for occlusion only, are
//! those of the commanded motion).
use crate::contact::{segments_cross, ContactAudit};
use crate::crowd::{Agent, Crowd};
use crate::metrics::EpisodeMetrics;
use crate::obstacles::dist_sq_point_segment;
use crate::scenario::Scenario;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use sicnav_core::config::Robot;
use sicnav_core::nav::{Command, HumanObs, Observation, Planner, RobotState, Segment};
use sicnav_core::real::v2;
use std::time::Instant;

/// Simulation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Control period (s).
    pub control_dt: f64,
    /// Robot integration sub-steps per control period.
    pub substeps: usize,
    /// Episode time limit (s).
    pub time_limit: f64,
    /// Robot model and limits (those of the MPC model).
    pub robot: Robot,
    /// Human ORCA time horizon (s).
    pub human_time_horizon: f64,
    /// Human ORCA obstacle time horizon (s).
    pub human_time_horizon_obst: f64,
    /// Human maximum speed (m/s).
    pub human_max_speed: f64,
    /// Human neighbour distance (m).
    pub human_neighbor_dist: f64,
    /// Human maximum neighbours.
    pub human_max_neighbors: usize,
    /// Commanded speed below which a cycle away from the goal counts as frozen (m/s).
    pub freeze_speed: f64,
    /// Walls the robot centre cannot cross: a sub-step whose chord would cross
    /// a wall segment is not taken and the robot stops (v = omega = 0) for the
    /// rest of the period (default false: walls are only counted, and a robot
    /// can drive through them).
    #[serde(default)]
    pub solid_walls: bool,
    /// What the additive observation noise applies to (default: all of it).
    #[serde(default)]
    pub noise_targets: NoiseTargets,
}

/// The parts of the observation that get the additive noise of `noise_std`.
/// Every draw is made whatever the targets, so a part gets the same noise
/// alone as with the others: a run restricted to some parts differs from
/// the full one in nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct NoiseTargets {
    /// The robot's position.
    pub robot_position: bool,
    /// The robot's speed.
    pub robot_speed: bool,
    /// The humans' positions.
    pub human_positions: bool,
    /// The humans' velocities.
    pub human_velocities: bool,
    /// The wall endpoints.
    pub walls: bool,
}

impl Default for NoiseTargets {
    fn default() -> Self {
        NoiseTargets::ALL
    }
}

impl NoiseTargets {
    /// Noise on everything (the paper's sweep).
    pub const ALL: NoiseTargets = NoiseTargets {
        robot_position: true,
        robot_speed: true,
        human_positions: true,
        human_velocities: true,
        walls: true,
    };
    /// The names of the parts, in [`Self::label`]'s order; `robot` names
    /// the first two together.
    pub const NAMES: [&'static str; 5] = [
        "robot-position",
        "robot-speed",
        "human-positions",
        "human-velocities",
        "walls",
    ];

    fn flags(&self) -> [bool; 5] {
        [
            self.robot_position,
            self.robot_speed,
            self.human_positions,
            self.human_velocities,
            self.walls,
        ]
    }

    /// Parses `all`, or parts of [`Self::NAMES`] (and `robot`: its position
    /// and speed) joined by `+`, in any order, each at most once.
    pub fn parse(s: &str) -> Result<NoiseTargets, String> {
        if s.trim() == "all" {
            return Ok(NoiseTargets::ALL);
        }
        let mut f = [false; 5];
        for part in s.split('+').map(str::trim) {
            let idx = match Self::NAMES.iter().position(|n| *n == part) {
                Some(i) => vec![i],
                None if part == "robot" => vec![0, 1],
                None => {
                    return Err(format!(
                        "unknown noise target `{part}` (known: all, robot, {})",
                        Self::NAMES.join(", ")
                    ))
                }
            };
            for i in idx {
                if f[i] {
                    return Err(format!("noise target `{part}` given twice"));
                }
                f[i] = true;
            }
        }
        Ok(NoiseTargets {
            robot_position: f[0],
            robot_speed: f[1],
            human_positions: f[2],
            human_velocities: f[3],
            walls: f[4],
        })
    }

    /// `all`, or the parts joined by `+` in the order of [`Self::NAMES`]
    /// (`robot` for the robot's position and speed together).
    pub fn label(&self) -> String {
        if *self == NoiseTargets::ALL {
            return "all".to_string();
        }
        let f = self.flags();
        // the robot's two parts together are named `robot`
        let robot = f[0] && f[1];
        let rest = Self::NAMES
            .iter()
            .zip(f)
            .enumerate()
            .filter(|&(k, (_, on))| on && !(robot && k < 2))
            .map(|(_, (n, _))| *n);
        robot
            .then_some("robot")
            .into_iter()
            .chain(rest)
            .collect::<Vec<_>>()
            .join("+")
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            control_dt: 0.25,
            substeps: 5,
            time_limit: 30.0,
            robot: Robot::default(),
            human_time_horizon: 2.0,
            human_time_horizon_obst: 0.5,
            human_max_speed: 1.5,
            human_neighbor_dist: 10.0,
            human_max_neighbors: 10,
            freeze_speed: 0.04,
            solid_walls: false,
            noise_targets: NoiseTargets::ALL,
        }
    }
}

/// What was recorded for trajectory pictures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// Robot `(x, y, heading)` at every control cycle.
    pub robot: Vec<[f64; 3]>,
    /// Human positions at every control cycle.
    pub humans: Vec<Vec<[f64; 2]>>,
    /// The applied (clipped) command `(v, omega)` at every control cycle.
    pub commands: Vec<[f64; 2]>,
    /// The planner's robot plan at every control cycle (may be empty).
    pub plans: Vec<Vec<[f64; 2]>>,
    /// The planner's human predictions at every control cycle.
    pub predictions: Vec<Vec<Vec<[f64; 2]>>>,
}

/// Clearance (m) between the robot's disc at `robot` and a human's at
/// `human`: negative in contact, as the benchmark counts contacts.
pub fn human_clearance(
    robot: [f64; 2],
    robot_radius: f64,
    human: [f64; 2],
    human_radius: f64,
) -> f64 {
    v2::norm_sq(v2::sub(robot, human)).sqrt() - robot_radius - human_radius
}

/// Clearance (m) between the robot's disc at `robot` and the wall `wall`.
pub fn wall_clearance(robot: [f64; 2], robot_radius: f64, wall: &Segment) -> f64 {
    dist_sq_point_segment(wall[0], wall[1], robot).sqrt() - robot_radius
}

/// Clips a command to the robot limits, given the current speed and rate.
pub fn clip_command(cmd: Command, v: f64, omega: f64, dt: f64, r: &Robot) -> Command {
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    let mut cv = finite(cmd.v).clamp(r.v_min, r.v_max);
    cv = cv.clamp(v - r.decel_max * dt, v + r.accel_max * dt);
    let mut co = finite(cmd.omega).clamp(-r.omega_max, r.omega_max);
    co = co.clamp(omega - r.omega_dot_max * dt, omega + r.omega_dot_max * dt);
    Command { v: cv, omega: co }
}

/// Exact unicycle motion over `dt` with constant `(v, omega)`.
pub fn unicycle(pose: [f64; 3], v: f64, omega: f64, dt: f64) -> [f64; 3] {
    let [x, y, th] = pose;
    let th1 = th + omega * dt;
    if omega.abs() < 1e-9 {
        let c = 0.5 * (th + th1);
        [x + v * dt * c.cos(), y + v * dt * c.sin(), th1]
    } else {
        let k = v / omega;
        [
            x + k * (th1.sin() - th.sin()),
            y - k * (th1.cos() - th.cos()),
            th1,
        ]
    }
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut a = a % t;
    if a > std::f64::consts::PI {
        a -= t;
    } else if a < -std::f64::consts::PI {
        a += t;
    }
    a
}

/// Preferred velocity of a human towards its goal: the preferred speed, slowed
/// to arrive within one step, zero at the goal.
pub fn human_pref(p: [f64; 2], goal: [f64; 2], speed: f64, dt: f64) -> [f64; 2] {
    let d = v2::sub(goal, p);
    let dist = v2::norm_sq(d).sqrt();
    if dist < 1e-6 {
        return [0.0, 0.0];
    }
    let s = speed.min(dist / dt);
    v2::scale(s / dist, d)
}

/// How the planner perceives the humans when it does not get their noisy
/// truth: a perception pipeline in the loop (for instance detections and a
/// tracker). The world calls, in increasing time, [`HumanObserver::sense`] with
/// the true humans (ids are the scenario indices; velocities the true ones)
/// and [`HumanObserver::humans_at`] at every control instant, after the
/// `sense` call of that instant.
pub trait HumanObserver: Send {
    /// Sensing instants per control period of length `control_dt` (at least 1):
    /// `sense` is called at `t_k + j control_dt / n`, `j = 1..=n`, and at `t = 0`.
    fn samples_per_period(&self, control_dt: f64) -> usize;
    /// The true humans at `t`, seen from `sensor` (the true robot position).
    fn sense(&mut self, t: f64, humans: &[HumanObs], sensor: [f64; 2]);
    /// What the planner is told about the humans at control instant `t`.
    fn humans_at(&mut self, t: f64) -> Vec<HumanObs>;
}

/// Estimates the robot's state for the planner from noisy measurements, as
/// a field system's state filter does, instead of the planner being handed
/// the noisy state itself ([`run_episode_with`]). The world calls `pose` at
/// every control instant (the true position plus noise of `noise_std`, the
/// true heading), `odometry` at the end of every robot sub-step (the true
/// speed plus noise of `noise_std`, the true angular rate), both before
/// `state_at` of the instant, whose state the planner gets. The noise comes
/// from a stream of its own, so the humans' and walls' noise is that of the
/// additive run.
pub trait RobotObserver: Send {
    /// A pose measurement `(x, y, theta)` taken at `t`.
    fn pose(&mut self, t: f64, pose: [f64; 3]);
    /// An odometry measurement `(v, omega)` taken at `t`.
    fn odometry(&mut self, t: f64, v: f64, omega: f64);
    /// The planner's robot state at control instant `t`.
    fn state_at(&mut self, t: f64) -> RobotState;
}

/// The observers of one episode (none: the noisy truth).
#[derive(Default)]
pub struct Observers<'a> {
    /// The humans' ([`HumanObserver`]).
    pub humans: Option<&'a mut dyn HumanObserver>,
    /// The robot's state ([`RobotObserver`]).
    pub robot: Option<&'a mut dyn RobotObserver>,
}

/// Seed of the robot observer's measurement noise, from the episode's.
fn robot_measurement_seed(noise_seed: u64) -> u64 {
    noise_seed ^ 0xbb67_ae85_84ca_a73b
}

/// Runs one episode of `scenario` with `planner`. `noise_std` is the std of
/// the observation noise, drawn from a stream seeded with `noise_seed`.
/// With `trace`, records the trajectories for pictures.
pub fn run_episode(
    scenario: &Scenario,
    planner: &mut dyn Planner,
    cfg: &WorldConfig,
    noise_std: f64,
    noise_seed: u64,
    trace: bool,
) -> (EpisodeMetrics, Option<Trace>) {
    run_episode_observed(scenario, planner, cfg, noise_std, noise_seed, None, trace)
}

/// The true humans at fraction `frac` of the step from `before` to the
/// agents' current positions (linear; the step's velocity).
fn humans_between(before: &[[f64; 2]], agents: &[Agent], frac: f64) -> Vec<HumanObs> {
    before
        .iter()
        .zip(agents)
        .enumerate()
        .map(|(i, (b, a))| HumanObs {
            id: i as u64,
            position: v2::add(*b, v2::scale(frac, v2::sub(a.position, *b))),
            velocity: a.velocity,
            radius: a.radius,
        })
        .collect()
}

/// The simulated world between two control instants: the humans (RVO2
/// agents, the robot the last, passive one) and the robot's true state.
/// [`World::step`] is steps 3 and 4 of the module's cycle for a command that
/// is already clipped; [`run_episode_observed`] adds the observation, the
/// planner and the bookkeeping. `Clone` for what-if searches from a state of
/// an episode ([`crate::oracle`]).
#[derive(Clone, Debug)]
pub struct World {
    /// The humans, then the robot as a passive agent.
    pub crowd: Crowd,
    /// The robot's true state.
    pub state: RobotState,
    /// Each human's goal and preferred speed.
    goals: Vec<([f64; 2], f64)>,
    walls: Vec<Segment>,
    dt: f64,
    substeps: usize,
    solid_walls: bool,
}

/// How the world moved through one control period.
#[derive(Clone, Debug, PartialEq)]
pub struct Period {
    /// The humans' positions at the period's start.
    pub humans_before: Vec<[f64; 2]>,
    /// The robot pose at the start and at the end of every sub-step
    /// (`substeps + 1` poses); a pose repeats where a solid wall blocked it.
    pub poses: Vec<[f64; 3]>,
    /// The sub-step (1-based) that a solid wall refused, if one did.
    pub blocked_at: Option<usize>,
}

impl World {
    /// The world at the start of `scenario`: humans at their starts at rest,
    /// the robot at its start at rest.
    pub fn new(scenario: &Scenario, cfg: &WorldConfig) -> Self {
        let mut agents = human_agents(scenario, cfg);
        let [rx, ry, rth] = scenario.robot_start;
        agents.push(Agent {
            position: [rx, ry],
            velocity: [0.0, 0.0],
            pref_velocity: [0.0, 0.0],
            radius: cfg.robot.radius,
            max_speed: cfg.robot.v_max,
            time_horizon: cfg.human_time_horizon,
            time_horizon_obst: cfg.human_time_horizon_obst,
            neighbor_dist: cfg.human_neighbor_dist,
            max_neighbors: cfg.human_max_neighbors,
            passive: true,
        });
        World {
            crowd: Crowd::new(cfg.control_dt, agents, &scenario.walls),
            state: RobotState {
                x: rx,
                y: ry,
                theta: rth,
                ..RobotState::default()
            },
            goals: scenario
                .humans
                .iter()
                .map(|h| (h.goal, h.pref_speed))
                .collect(),
            walls: scenario.walls.clone(),
            dt: cfg.control_dt,
            substeps: cfg.substeps.max(1),
            solid_walls: cfg.solid_walls,
        }
    }

    /// The number of humans.
    pub fn humans(&self) -> usize {
        self.goals.len()
    }

    /// The human agents (without the robot).
    pub fn human_agents(&self) -> &[Agent] {
        &self.crowd.agents[..self.goals.len()]
    }

    /// The humans' positions at fraction `frac` of the period that started
    /// at `before` (they move linearly within a period).
    pub fn humans_at(&self, before: &[[f64; 2]], frac: f64) -> Vec<[f64; 2]> {
        humans_between(before, self.human_agents(), frac)
            .iter()
            .map(|h| h.position)
            .collect()
    }

    /// The truth as the planner would see it without noise at time `t`: the
    /// robot state, the humans (ids their scenario indices), the walls.
    pub fn observe(&self, t: f64, goal: [f64; 2]) -> Observation {
        Observation {
            time: t,
            robot: self.state,
            robot_radius: self.crowd.agents[self.goals.len()].radius,
            humans: self
                .human_agents()
                .iter()
                .enumerate()
                .map(|(i, a)| HumanObs {
                    id: i as u64,
                    position: a.position,
                    velocity: a.velocity,
                    radius: a.radius,
                })
                .collect(),
            segments: self.walls.clone(),
            goal,
            reference_path: None,
        }
    }

    /// One control period with the (clipped) command `cmd`: the humans take
    /// one RVO2 step seeing the robot at its true position and velocity, then
    /// the robot drives exact unicycle arcs over the sub-steps (stopping for
    /// the rest of the period at a solid wall).
    pub fn step(&mut self, cmd: Command) -> Period {
        let nh = self.goals.len();
        let dt = self.dt;
        let humans_before: Vec<[f64; 2]> = self.human_agents().iter().map(|a| a.position).collect();
        for (a, &(goal, speed)) in self.crowd.agents.iter_mut().zip(&self.goals) {
            a.pref_velocity = human_pref(a.position, goal, speed, dt);
        }
        {
            let ra = &mut self.crowd.agents[nh];
            ra.position = [self.state.x, self.state.y];
            ra.velocity = self.state.velocity();
        }
        self.crowd.step();
        let sub_dt = dt / self.substeps as f64;
        let mut pose = [self.state.x, self.state.y, self.state.theta];
        let mut poses = Vec::with_capacity(self.substeps + 1);
        poses.push(pose);
        let mut blocked_at = None;
        for s in 1..=self.substeps {
            let prev = pose;
            if blocked_at.is_none() {
                pose = unicycle(pose, cmd.v, cmd.omega, sub_dt);
                if self.solid_walls
                    && self
                        .walls
                        .iter()
                        .any(|w| segments_cross([prev[0], prev[1]], [pose[0], pose[1]], w[0], w[1]))
                {
                    pose = prev;
                    blocked_at = Some(s);
                }
            }
            poses.push(pose);
        }
        let (v, omega) = if blocked_at.is_some() {
            (0.0, 0.0)
        } else {
            (cmd.v, cmd.omega)
        };
        self.state = RobotState {
            x: pose[0],
            y: pose[1],
            theta: wrap(pose[2]),
            v,
            omega,
            v_dot: (v - self.state.v) / dt,
            omega_dot: (omega - self.state.omega) / dt,
        };
        Period {
            humans_before,
            poses,
            blocked_at,
        }
    }
}

/// As [`run_episode`]; with `observer`, the planner's humans come from it
/// (see [`HumanObserver`]) and `noise_std` applies to the robot state and the
/// walls only.
pub fn run_episode_observed(
    scenario: &Scenario,
    planner: &mut dyn Planner,
    cfg: &WorldConfig,
    noise_std: f64,
    noise_seed: u64,
    observer: Option<&mut dyn HumanObserver>,
    trace: bool,
) -> (EpisodeMetrics, Option<Trace>) {
    let observers = Observers {
        humans: observer,
        robot: None,
    };
    run_episode_with(
        scenario, planner, cfg, noise_std, noise_seed, observers, trace,
    )
}

/// As [`run_episode_observed`], with a [`RobotObserver`] as well: the
/// planner's robot state then comes from it (and the additive noise applies
/// to the humans, unless they have an observer, and to the walls).
pub fn run_episode_with(
    scenario: &Scenario,
    planner: &mut dyn Planner,
    cfg: &WorldConfig,
    noise_std: f64,
    noise_seed: u64,
    observers: Observers<'_>,
    trace: bool,
) -> (EpisodeMetrics, Option<Trace>) {
    let Observers {
        humans: mut observer,
        robot: mut robot_observer,
    } = observers;
    let mut meas_rng = ChaCha8Rng::seed_from_u64(robot_measurement_seed(noise_seed));
    planner.reset();
    let dt = cfg.control_dt;
    let r = &cfg.robot;
    let mut noise_rng = ChaCha8Rng::seed_from_u64(noise_seed);
    // No noise for a zero, negative or non-finite std.
    let normal = (noise_std > 0.0 && noise_std.is_finite())
        .then(|| Normal::new(0.0, noise_std).ok())
        .flatten();
    let noise = |rng: &mut ChaCha8Rng| normal.as_ref().map_or(0.0, |d| d.sample(rng));
    // every draw is made, a part outside the targets takes 0 times it
    let nt = cfg.noise_targets;
    let part = |on: bool| if on { 1.0 } else { 0.0 };
    let own = robot_observer.is_none();
    let (n_rpos, n_rspeed, n_hpos, n_hvel, n_walls) = (
        part(nt.robot_position && own),
        part(nt.robot_speed && own),
        part(nt.human_positions),
        part(nt.human_velocities),
        part(nt.walls),
    );

    let mut world = World::new(scenario, cfg);
    let nh = world.humans();
    let [rx, ry, _] = scenario.robot_start;
    let mut state = world.state;
    let mut m = EpisodeMetrics::new(scenario, planner.name());
    m.noise_std = noise_std;
    let mut tr = trace.then(Trace::default);
    let mut in_contact_h = vec![false; nh];
    let mut in_contact_w = vec![false; scenario.walls.len()];
    let mut frozen = false;
    let goal = scenario.robot_goal;
    let steps = (cfg.time_limit / dt).round() as usize;
    let sub_dt = dt / cfg.substeps.max(1) as f64;
    let sense_n = observer
        .as_ref()
        .map_or(0, |o| o.samples_per_period(dt).max(1));
    let radii: Vec<f64> = world.human_agents().iter().map(|a| a.radius).collect();
    let mut audit = ContactAudit::new(nh, scenario.walls.len(), dt);
    {
        let now: Vec<[f64; 2]> = world.human_agents().iter().map(|a| a.position).collect();
        audit.start(r.radius, [rx, ry], &now, &radii);
    }
    let mut observed_sum = 0.0;
    let mut seen_ids = std::collections::BTreeSet::new();
    if let Some(o) = observer.as_mut() {
        let now: Vec<[f64; 2]> = world.human_agents().iter().map(|a| a.position).collect();
        o.sense(
            0.0,
            &humans_between(&now, world.human_agents(), 0.0),
            [rx, ry],
        );
    }

    'outer: for k in 0..steps {
        let t = k as f64 * dt;
        // 1. Observation (noisy copy of the truth, or the observers' view).
        let mut obs = world.observe(t, goal);
        if let Some(ro) = robot_observer.as_mut() {
            let s = world.state;
            let (nx, ny) = (noise(&mut meas_rng), noise(&mut meas_rng));
            if k == 0 {
                ro.odometry(t, s.v + noise(&mut meas_rng), s.omega);
            }
            ro.pose(t, [s.x + nx, s.y + ny, s.theta]);
            obs.robot = ro.state_at(t);
        }
        obs.robot.x += n_rpos * noise(&mut noise_rng);
        obs.robot.y += n_rpos * noise(&mut noise_rng);
        obs.robot.v += n_rspeed * noise(&mut noise_rng);
        for h in &mut obs.humans {
            let [px, py] = &mut h.position;
            let [vx, vy] = &mut h.velocity;
            for v in [px, py] {
                *v += n_hpos * noise(&mut noise_rng);
            }
            for v in [vx, vy] {
                *v += n_hvel * noise(&mut noise_rng);
            }
        }
        for p in obs.segments.iter_mut().flatten() {
            p[0] += n_walls * noise(&mut noise_rng);
            p[1] += n_walls * noise(&mut noise_rng);
        }
        if let Some(o) = observer.as_mut() {
            obs.humans = o.humans_at(t);
        }
        observed_sum += obs.humans.len() as f64;
        seen_ids.extend(obs.humans.iter().map(|h| h.id));
        // 2. Plan, clip to the limits.
        let t0 = Instant::now();
        let out = planner.plan(&obs);
        let wall = t0.elapsed().as_secs_f64();
        let solve_time = if out.solve_time_s.is_finite() && out.solve_time_s > 0.0 {
            out.solve_time_s
        } else {
            wall
        };
        m.record_solve(solve_time, out.status, out.iterations);
        let cmd = clip_command(out.command, state.v, state.omega, dt, r);
        let dist_goal = v2::norm_sq(v2::sub([state.x, state.y], goal)).sqrt();
        let now_frozen = cmd.v.abs() < cfg.freeze_speed && dist_goal > r.radius;
        if now_frozen && !frozen {
            m.freezing_instances += 1;
        }
        if now_frozen {
            m.frozen_time += dt;
        }
        frozen = now_frozen;
        if let Some(tr) = tr.as_mut() {
            tr.robot.push([state.x, state.y, state.theta]);
            tr.humans
                .push(world.human_agents().iter().map(|a| a.position).collect());
            tr.commands.push([cmd.v, cmd.omega]);
            tr.plans.push(out.robot_plan.clone());
            tr.predictions.push(
                out.human_predictions
                    .iter()
                    .map(|(_, p)| p.clone())
                    .collect(),
            );
        }

        // 3.-4. Humans, then the robot along exact arcs.
        let start = state;
        let period = world.step(cmd);
        if let Some(ro) = robot_observer.as_mut() {
            let n = cfg.substeps.max(1);
            for s in 1..=n {
                let moving = period.blocked_at.is_none_or(|b| s < b);
                let (v, w) = if moving {
                    (cmd.v, cmd.omega)
                } else {
                    (0.0, 0.0)
                };
                let ts = if s == n {
                    (k + 1) as f64 * dt
                } else {
                    t + s as f64 * sub_dt
                };
                ro.odometry(ts, v + noise(&mut meas_rng), w);
            }
        }
        let human_before = &period.humans_before;

        // The observer senses the period (robot and humans on their exact paths).
        if let Some(o) = observer.as_mut() {
            let start = [start.x, start.y, start.theta];
            for j in 1..=sense_n {
                let frac = j as f64 / sense_n as f64;
                let rp = unicycle(start, cmd.v, cmd.omega, frac * dt);
                let hs = humans_between(human_before, world.human_agents(), frac);
                // The instant t_(k+1) is (k+1) dt exactly, as the next observation's.
                let ts = if j == sense_n {
                    (k + 1) as f64 * dt
                } else {
                    t + frac * dt
                };
                o.sense(ts, &hs, [rp[0], rp[1]]);
            }
        }

        // Checks at every sub-step.
        let substeps = period.poses.len() - 1;
        let mut h_prev = human_before.clone();
        for s in 1..=substeps {
            let (prev, pose) = (period.poses[s - 1], period.poses[s]);
            if period.blocked_at == Some(s) {
                m.wall_blocks += 1;
            }
            m.path_length += v2::norm_sq(v2::sub([pose[0], pose[1]], [prev[0], prev[1]])).sqrt();
            let frac = s as f64 / substeps as f64;
            let p = [pose[0], pose[1]];
            let h_now = world.humans_at(human_before, frac);
            audit.substep(
                t + (s - 1) as f64 * sub_dt,
                sub_dt,
                r.radius,
                [prev[0], prev[1]],
                p,
                &h_prev,
                &h_now,
                &radii,
                &scenario.walls,
                s == substeps,
            );
            for i in 0..nh {
                let clear = human_clearance(p, r.radius, h_now[i], radii[i]);
                m.min_human_clearance = m.min_human_clearance.min(clear);
                let contact = clear < 0.0;
                if contact && !in_contact_h[i] {
                    m.human_collisions += 1;
                    if cmd.v.abs() < cfg.freeze_speed {
                        m.human_collisions_robot_stopped += 1;
                    }
                    if s < substeps {
                        m.human_collisions_between_steps += 1;
                    }
                }
                in_contact_h[i] = contact;
            }
            h_prev = h_now;
            for (w, seg) in scenario.walls.iter().enumerate() {
                let clear = wall_clearance(p, r.radius, seg);
                m.min_wall_clearance = m.min_wall_clearance.min(clear);
                let contact = clear < 0.0;
                if contact && !in_contact_w[w] {
                    m.wall_collisions += 1;
                }
                in_contact_w[w] = contact;
            }
            if v2::norm_sq(v2::sub(p, goal)).sqrt() <= r.radius {
                m.success = true;
                m.nav_time = Some(t + frac * dt);
                state = RobotState {
                    x: pose[0],
                    y: pose[1],
                    theta: wrap(pose[2]),
                    v: cmd.v,
                    omega: cmd.omega,
                    v_dot: (cmd.v - start.v) / dt,
                    omega_dot: (cmd.omega - start.omega) / dt,
                };
                break 'outer;
            }
        }
        state = world.state;
    }
    if let Some(tr) = tr.as_mut() {
        tr.robot.push([state.x, state.y, state.theta]);
        tr.humans
            .push(world.human_agents().iter().map(|a| a.position).collect());
    }
    m.final_goal_distance = v2::norm_sq(v2::sub([state.x, state.y], goal)).sqrt();
    m.observed_ids = seen_ids.len() as u32;
    m.contacts = audit.finish();
    m.finish();
    m.observed_humans_mean = if m.cycles > 0 {
        observed_sum / m.cycles as f64
    } else {
        0.0
    };
    (m, tr)
}

/// What a robot-free crowd episode did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CrowdStats {
    /// Largest agent-agent overlap `r_i + r_j - |p_i - p_j|` over the episode,
    /// including the closest approach within each step (m; negative: never touched).
    pub max_overlap: f64,
    /// Largest overlap created in a step where both agents of the pair found
    /// a feasible ORCA velocity (`linearProgram2` succeeded) and did not overlap
    /// at the start of the step: ORCA's guarantee says this is never positive.
    pub max_overlap_feasible: f64,
    /// Steps in which some pair overlapped by more than 1e-3 m.
    pub overlap_steps: usize,
    /// Largest agent-wall overlap `r - dist` at the step ends (m).
    pub max_wall_overlap: f64,
    /// Steps simulated.
    pub steps: usize,
    /// Agent solves that needed `linearProgram3`.
    pub infeasible_solves: usize,
    /// Agents within 0.1 m of their goal at the end.
    pub arrived: usize,
}

/// Smallest distance between two points moving linearly from `a0`/`b0` to
/// `a1`/`b1` over the same interval.
fn closest_approach(a0: [f64; 2], a1: [f64; 2], b0: [f64; 2], b1: [f64; 2]) -> f64 {
    let d0 = v2::sub(a0, b0);
    let dd = v2::sub(v2::sub(a1, b1), d0);
    let den = v2::norm_sq(dd);
    let t = if den > 0.0 {
        (-v2::dot(d0, dd) / den).clamp(0.0, 1.0)
    } else {
        0.0
    };
    v2::norm_sq(v2::add(d0, v2::scale(t, dd))).sqrt()
}

/// The scenario's humans as ORCA agents at their starts, at rest.
fn human_agents(scenario: &Scenario, cfg: &WorldConfig) -> Vec<Agent> {
    scenario
        .humans
        .iter()
        .map(|h| Agent {
            position: h.start,
            velocity: [0.0, 0.0],
            pref_velocity: [0.0, 0.0],
            radius: h.radius,
            max_speed: cfg.human_max_speed,
            time_horizon: cfg.human_time_horizon,
            time_horizon_obst: cfg.human_time_horizon_obst,
            neighbor_dist: cfg.human_neighbor_dist,
            max_neighbors: cfg.human_max_neighbors,
            passive: false,
        })
        .collect()
}

/// Simulates the humans of `scenario` alone (no robot) for `duration`
/// seconds with RVO2 steps of `cfg.control_dt`.
pub fn run_crowd_episode(scenario: &Scenario, cfg: &WorldConfig, duration: f64) -> CrowdStats {
    let dt = cfg.control_dt;
    let agents = human_agents(scenario, cfg);
    let n = agents.len();
    let mut crowd = Crowd::new(dt, agents, &scenario.walls);
    let mut st = CrowdStats {
        max_overlap: f64::NEG_INFINITY,
        max_overlap_feasible: f64::NEG_INFINITY,
        max_wall_overlap: f64::NEG_INFINITY,
        ..CrowdStats::default()
    };
    let steps = (duration / dt).round() as usize;
    for _ in 0..steps {
        for (a, h) in crowd.agents.iter_mut().zip(&scenario.humans) {
            a.pref_velocity = human_pref(a.position, h.goal, h.pref_speed, dt);
        }
        let before: Vec<[f64; 2]> = crowd.agents.iter().map(|a| a.position).collect();
        crowd.step();
        st.infeasible_solves += crowd.info.iter().filter(|i| i.infeasible).count();
        let mut overlapping = false;
        for i in 0..n {
            for j in i + 1..n {
                let d = closest_approach(
                    before[i],
                    crowd.agents[i].position,
                    before[j],
                    crowd.agents[j].position,
                );
                let rr = crowd.agents[i].radius + crowd.agents[j].radius;
                let ov = rr - d;
                st.max_overlap = st.max_overlap.max(ov);
                overlapping |= ov > 1e-3;
                let apart_before = v2::norm_sq(v2::sub(before[i], before[j])) > rr * rr;
                if apart_before && !crowd.info[i].infeasible && !crowd.info[j].infeasible {
                    st.max_overlap_feasible = st.max_overlap_feasible.max(ov);
                }
            }
            for w in &scenario.walls {
                let d = dist_sq_point_segment(w[0], w[1], crowd.agents[i].position).sqrt();
                st.max_wall_overlap = st.max_wall_overlap.max(crowd.agents[i].radius - d);
            }
        }
        st.overlap_steps += overlapping as usize;
        st.steps += 1;
    }
    st.arrived = crowd
        .agents
        .iter()
        .zip(&scenario.humans)
        .filter(|(a, h)| v2::norm_sq(v2::sub(a.position, h.goal)) < 0.01)
        .count();
    st
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unicycle_arc_is_exact() {
        // Quarter circle of radius 1.
        let p = unicycle(
            [1.0, 0.0, std::f64::consts::FRAC_PI_2],
            1.0,
            1.0,
            std::f64::consts::FRAC_PI_2,
        );
        assert!((p[0] - 0.0).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12);
        let q = unicycle([0.0, 0.0, 0.0], 2.0, 0.0, 0.5);
        assert!((q[0] - 1.0).abs() < 1e-12 && q[1].abs() < 1e-12);
        // Small-omega branch agrees with the arc.
        let a = unicycle([0.0, 0.0, 0.3], 1.0, 2e-9, 1.0);
        let b = unicycle([0.0, 0.0, 0.3], 1.0, 2e-6, 1.0);
        assert!((a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5);
    }

    #[test]
    fn commands_are_clipped_to_the_limits() {
        let r = Robot::default();
        let c = clip_command(
            Command {
                v: 5.0,
                omega: -9.0,
            },
            0.0,
            0.0,
            0.25,
            &r,
        );
        assert!((c.v - r.accel_max * 0.25).abs() < 1e-12);
        assert!((c.omega + r.omega_dot_max * 0.25).abs() < 1e-12);
        let c = clip_command(
            Command {
                v: f64::NAN,
                omega: f64::INFINITY,
            },
            0.9,
            1.0,
            0.25,
            &r,
        );
        assert!((c.v - (0.9 - r.decel_max * 0.25)).abs() < 1e-12);
        assert!(c.omega <= r.omega_max && c.omega.is_finite());
        let c = clip_command(Command { v: 2.0, omega: 0.0 }, 0.9, 0.0, 0.25, &r);
        assert_eq!(c.v, r.v_max);
    }

    /// Records what it is shown and tells the planner of one fixed human.
    struct Recorder {
        n: usize,
        sensed: Vec<(f64, Vec<HumanObs>, [f64; 2])>,
    }

    impl HumanObserver for Recorder {
        fn samples_per_period(&self, _dt: f64) -> usize {
            self.n
        }
        fn sense(&mut self, t: f64, humans: &[HumanObs], sensor: [f64; 2]) {
            self.sensed.push((t, humans.to_vec(), sensor));
        }
        fn humans_at(&mut self, t: f64) -> Vec<HumanObs> {
            vec![HumanObs {
                id: 99,
                position: [t, 100.0],
                velocity: [0.0, 0.0],
                radius: 0.3,
            }]
        }
    }

    /// Drives straight at 0.5 m/s and keeps the humans it was given.
    /// Keeps every observation; drives straight at 0.5 m/s whatever it sees,
    /// so the truth of an episode does not depend on the noise.
    struct Blind(std::sync::Arc<std::sync::Mutex<Vec<Observation>>>);

    impl Planner for Blind {
        fn name(&self) -> &str {
            "blind"
        }
        fn reset(&mut self) {}
        fn plan(&mut self, obs: &Observation) -> sicnav_core::nav::PlanOutput {
            self.0.lock().unwrap().push(obs.clone());
            sicnav_core::nav::PlanOutput {
                command: Command { v: 0.5, omega: 0.0 },
                status: sicnav_core::nav::PlanStatus::Converged,
                solve_time_s: 0.0,
                iterations: 0,
                robot_plan: Vec::new(),
                human_predictions: Vec::new(),
            }
        }
    }

    /// Records what the world feeds it; tells the planner a fixed marker state.
    #[derive(Default)]
    struct RobotRec {
        poses: Vec<(f64, [f64; 3])>,
        odom: Vec<(f64, f64, f64)>,
    }

    impl RobotObserver for RobotRec {
        fn pose(&mut self, t: f64, pose: [f64; 3]) {
            self.poses.push((t, pose));
        }
        fn odometry(&mut self, t: f64, v: f64, omega: f64) {
            self.odom.push((t, v, omega));
        }
        fn state_at(&mut self, t: f64) -> RobotState {
            RobotState {
                x: 100.0 + t,
                ..RobotState::default()
            }
        }
    }

    #[test]
    fn a_robot_observer_gets_poses_per_instant_and_odometry_per_substep() {
        let sc = crate::scenario::ScenarioKind::Corridor.generate(0, 3);
        let cfg = WorldConfig {
            time_limit: 1.0,
            ..WorldConfig::default()
        };
        for std in [0.0, 0.1] {
            let mut rec = RobotRec::default();
            let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            let observers = Observers {
                humans: None,
                robot: Some(&mut rec),
            };
            let mut blind = Blind(seen.clone());
            let (m, tr) = run_episode_with(&sc, &mut blind, &cfg, std, 5, observers, true);
            let tr = tr.unwrap();
            let cycles = m.cycles as usize;
            assert_eq!(cycles, 4);
            // the planner's robot is the observer's
            for (j, o) in seen.lock().unwrap().iter().enumerate() {
                assert_eq!(o.robot.x, 100.0 + 0.25 * j as f64);
            }
            assert_eq!(rec.poses.len(), cycles);
            for (j, (t, p)) in rec.poses.iter().enumerate() {
                assert_eq!(*t, 0.25 * j as f64);
                let truth = tr.robot[j];
                let err = ((p[0] - truth[0]).powi(2) + (p[1] - truth[1]).powi(2)).sqrt();
                assert_eq!(p[2], truth[2], "the heading is the true one");
                if std == 0.0 {
                    assert_eq!(err, 0.0);
                } else {
                    assert!(err > 0.0 && err < 0.6, "{err}");
                }
            }
            // one at t = 0, then one per sub-step, ending on the instants
            assert_eq!(rec.odom.len(), 1 + cycles * cfg.substeps);
            for (i, (t, v, w)) in rec.odom.iter().enumerate() {
                assert!((t - 0.05 * i as f64).abs() < 1e-12, "{i}: {t}");
                assert_eq!(*w, 0.0);
                // the applied (clipped) command of the sub-step's period
                let want = if i == 0 {
                    0.0
                } else {
                    tr.commands[(i - 1) / cfg.substeps][0]
                };
                if std == 0.0 {
                    assert_eq!(*v, want);
                } else {
                    assert!((v - want).abs() < 0.6);
                }
            }
        }
    }

    #[test]
    fn noise_targets_put_the_full_runs_draws_on_their_parts_only() {
        let sc = crate::scenario::ScenarioKind::Corridor.generate(0, 2);
        let run = |targets: NoiseTargets, std: f64| {
            let cfg = WorldConfig {
                time_limit: 2.0,
                noise_targets: targets,
                ..WorldConfig::default()
            };
            let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            run_episode_observed(&sc, &mut Blind(seen.clone()), &cfg, std, 7, None, false);
            let seen = seen.lock().unwrap().clone();
            seen
        };
        // the parts of one observation, in the order of NoiseTargets::NAMES
        let parts = |o: &Observation| -> [Vec<f64>; 5] {
            [
                vec![o.robot.x, o.robot.y],
                vec![o.robot.v],
                o.humans.iter().flat_map(|h| h.position).collect(),
                o.humans.iter().flat_map(|h| h.velocity).collect(),
                o.segments.iter().flatten().flatten().copied().collect(),
            ]
        };
        let exact = run(NoiseTargets::ALL, 0.0);
        let full = run(NoiseTargets::ALL, 0.1);
        assert_eq!(full.len(), exact.len());
        assert!(full.len() >= 8);
        for (i, name) in NoiseTargets::NAMES.iter().enumerate() {
            let t = NoiseTargets::parse(name).unwrap();
            assert_eq!(t.label(), *name);
            let only = run(t, 0.1);
            assert_eq!(only.len(), exact.len());
            for ((o, e), f) in only.iter().zip(&exact).zip(&full) {
                let (o, e, f) = (parts(o), parts(e), parts(f));
                for k in 0..5 {
                    let want = if k == i { &f[k] } else { &e[k] };
                    assert_eq!(&o[k], want, "{name}: part {k}");
                }
                assert_ne!(o[i], e[i], "{name}: no noise");
            }
        }
        // all parts named is all; the full run is the default's
        let every = NoiseTargets::NAMES.join("+");
        assert_eq!(NoiseTargets::parse(&every), Ok(NoiseTargets::ALL));
        assert_eq!(NoiseTargets::ALL.label(), "all");
        assert_eq!(WorldConfig::default().noise_targets, NoiseTargets::ALL);
        assert!(NoiseTargets::parse("robot+robot").is_err());
        assert!(NoiseTargets::parse("humans")
            .unwrap_err()
            .contains("human-positions"));
        let two = NoiseTargets::parse("walls+robot").unwrap();
        assert_eq!(two.label(), "robot+walls");
        assert!(two.robot_position && two.robot_speed && two.walls && !two.human_positions);
        assert!(NoiseTargets::parse("robot+robot-speed").is_err());
        let speed = NoiseTargets::parse("robot-speed+walls").unwrap();
        assert_eq!(speed.label(), "robot-speed+walls");
    }

    #[test]
    fn observer_senses_the_exact_truth_on_its_grid_and_replaces_the_humans() {
        let sc = crate::scenario::ScenarioKind::Corridor.generate(0, 1);
        let cfg = WorldConfig {
            time_limit: 3.0,
            ..WorldConfig::default()
        };
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let mut rec = Recorder {
            n: 5,
            sensed: Vec::new(),
        };
        let (m, tr) = run_episode_observed(
            &sc,
            &mut Blind(seen.clone()),
            &cfg,
            0.0,
            1,
            Some(&mut rec),
            true,
        );
        let tr = tr.unwrap();
        let cycles = m.cycles as usize;
        assert_eq!(cycles, 12);
        // t = 0 and five instants per period, increasing, on the 0.05 s grid.
        assert_eq!(rec.sensed.len(), 1 + 5 * cycles);
        for (j, (t, hs, _)) in rec.sensed.iter().enumerate() {
            assert!((t - 0.05 * j as f64).abs() < 1e-12, "{j}: {t}");
            assert_eq!(hs.len(), sc.humans.len());
        }
        // At the control instants: the simulated truth (humans and robot).
        for k in 0..=cycles {
            let (_, hs, sensor) = &rec.sensed[5 * k];
            for (h, p) in hs.iter().zip(&tr.humans[k]) {
                assert!(v2::norm_sq(v2::sub(h.position, *p)) < 1e-24);
            }
            let r = tr.robot[k];
            assert!(v2::norm_sq(v2::sub(*sensor, [r[0], r[1]])) < 1e-20);
        }
        // Between them: on the straight segment between the two instants.
        let (_, a, _) = &rec.sensed[5];
        let (_, b, _) = &rec.sensed[10];
        let (_, mid, _) = &rec.sensed[7];
        let want = v2::add(
            a[0].position,
            v2::scale(0.4, v2::sub(b[0].position, a[0].position)),
        );
        assert!(v2::norm_sq(v2::sub(mid[0].position, want)) < 1e-20);
        // The planner saw the observer's humans only.
        let seen = seen.lock().unwrap();
        assert_eq!(seen.len(), cycles);
        for (k, o) in seen.iter().enumerate() {
            let hs = &o.humans;
            assert_eq!(hs.len(), 1);
            assert_eq!(hs[0].id, 99);
            assert_eq!(hs[0].position, [k as f64 * 0.25, 100.0]);
        }
        assert_eq!(m.observed_ids, 1);
        assert!((m.observed_humans_mean - 1.0).abs() < 1e-12);
        // Without an observer: the scenario's humans, every cycle.
        let seen2 = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let (m2, _) = run_episode(&sc, &mut Blind(seen2.clone()), &cfg, 0.0, 1, false);
        assert!(seen2
            .lock()
            .unwrap()
            .iter()
            .all(|o| o.humans.len() == sc.humans.len()));
        assert_eq!(m2.observed_ids as usize, sc.humans.len());
    }

    /// The continuous audit sees every sampled contact: its events are at
    /// least the sub-step counter's, which are at least the control-instant
    /// counter's, and its clearance is at most the sampled one.
    #[test]
    fn contact_audit_bounds_the_sampled_counters() {
        let cfg = WorldConfig::default();
        let (mut events, mut sampled) = (0, 0);
        for name in ["dwa", "orca"] {
            let f = crate::planners::builtin(name).unwrap();
            for i in 0..12 {
                let sc = crate::scenario::ScenarioKind::Corridor.generate(0, i);
                let (m, _) = run_episode(&sc, f().unwrap().as_mut(), &cfg, 0.0, 1, false);
                let c = &m.contacts;
                assert!(c.human_events >= m.human_collisions, "{name} {i}: {c:?}");
                assert!(m.human_collisions >= c.human_events_at_instants);
                assert!(c.human_events_unseen_at_instants <= c.human_events);
                assert!(c.min_human_clearance <= m.min_human_clearance + 1e-12);
                assert!(c.wall_events >= m.wall_collisions);
                assert_eq!(c.human_onset_phases.len(), c.human_events as usize);
                assert!(c.human_contact_time >= 0.0);
                events += c.human_events;
                sampled += m.human_collisions;
            }
        }
        assert!(sampled > 0 && events >= sampled);
    }

    /// A robot driving at a wall goes through it unless the walls are solid;
    /// the audit counts the crossing.
    #[test]
    fn solid_walls_stop_the_robot_at_the_wall() {
        let mut sc = crate::scenario::ScenarioKind::Corridor.generate(0, 3);
        sc.robot_start[2] = std::f64::consts::PI; // facing the wall x = -0.875
        sc.humans.clear();
        let run = |solid: bool| {
            let cfg = WorldConfig {
                time_limit: 4.0,
                solid_walls: solid,
                ..WorldConfig::default()
            };
            let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            run_episode(&sc, &mut Blind(seen), &cfg, 0.0, 1, true)
        };
        let (m, tr) = run(false);
        assert!(tr.unwrap().robot.last().unwrap()[0] < -0.875);
        assert!(m.contacts.wall_crossings >= 1 && m.wall_blocks == 0);
        assert_eq!(m.wall_collisions, 1);
        let (m, tr) = run(true);
        let tr = tr.unwrap();
        assert!(
            tr.robot.iter().all(|p| p[0] > -0.875),
            "{:?}",
            tr.robot.last()
        );
        assert!(m.wall_blocks >= 1);
        assert_eq!(m.contacts.wall_crossings, 0);
        assert!(m.min_wall_clearance < 0.0);
    }

    /// The MPC's model (`sicnav_core::model::robot_step`: turn, then drive
    /// along the new heading) against the simulator's exact arc over one
    /// control period: the displacement differs by
    /// `|v dt e^(i w dt / 2) - L|`, `L = 2 (v / w) sin(w dt / 2)` the chord,
    /// at most 3.1 cm at the robot's limits (0.95 m/s, 1.047 rad/s, 0.25 s).
    #[test]
    fn mpc_model_step_against_the_exact_arc() {
        let r = Robot::default();
        let dt = 0.25;
        let mut worst: f64 = 0.0;
        for i in 0..=20 {
            for j in 0..=40 {
                let v = r.v_max * i as f64 / 20.0;
                let w = r.omega_max * (j as f64 / 20.0 - 1.0);
                let th = 0.3;
                let model =
                    sicnav_core::model::robot_step(&[0.0, 0.0, th, v, w, 0.0, 0.0], &[v, w], dt);
                let arc = unicycle([0.0, 0.0, th], v, w, dt);
                let err = (model[0] - arc[0]).hypot(model[1] - arc[1]);
                let half = w * dt / 2.0;
                let chord = if w.abs() > 1e-12 {
                    2.0 * v / w * half.sin()
                } else {
                    v * dt
                };
                let want = (v * dt * half.cos() - chord).hypot(v * dt * half.sin());
                assert!((err - want).abs() < 1e-12, "{v} {w}: {err} vs {want}");
                assert!((model[2] - arc[2]).abs() < 1e-12);
                worst = worst.max(err);
            }
        }
        assert!(worst > 0.030 && worst < 0.032, "{worst}");
    }

    #[test]
    fn human_pref_slows_at_goal() {
        assert_eq!(human_pref([0.0, 0.0], [0.0, 0.0], 1.0, 0.25), [0.0, 0.0]);
        let p = human_pref([0.0, 0.0], [0.1, 0.0], 1.0, 0.25);
        assert!((p[0] - 0.4).abs() < 1e-12);
        let p = human_pref([0.0, 0.0], [3.0, 4.0], 1.0, 0.25);
        assert!((p[0] - 0.6).abs() < 1e-12 && (p[1] - 0.8).abs() < 1e-12);
    }
}
