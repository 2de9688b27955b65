//! Could the robot have avoided a contact at all? A what-if search with
//! perfect foresight.
//!
//! From a [`World`] state of an episode, [`search`] looks for a sequence of
//! robot commands over the next periods under which the *true* simulator (the
//! humans' RVO2 steps reacting to the robot's actual motion, their true
//! goals) keeps the robot clear of every human and every wall at every
//! sub-step end, which is where the benchmark counts contacts. Commands are
//! searched within the robot's limits (speed, angular rate, acceleration,
//! deceleration, angular acceleration: every candidate is feasible by
//! construction) by the cross-entropy method, seeded with constant
//! manoeuvres (brake, reverse, turn, hold). A sequence found proves the
//! contact avoidable from that state by some planner with perfect knowledge
//! of the crowd; none found is evidence, not proof, that it was not.
//!
//! Used by `cargo run --release --example avoidability` (the corridor's
//! contacts of a method, searched from several look-back instants).
use crate::scenario::Scenario;
use crate::world::{clip_command, human_clearance, wall_clearance, World, WorldConfig};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sicnav_core::nav::{Command, Segment};

/// Search settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchConfig {
    /// Control periods searched.
    pub periods: usize,
    /// Candidates per cross-entropy round.
    pub population: usize,
    /// Candidates that set the next round's distribution.
    pub elites: usize,
    /// Cross-entropy rounds (the search stops at the first sequence that
    /// keeps `margin`).
    pub rounds: usize,
    /// Random stream.
    pub seed: u64,
    /// Clearance a sequence must keep to count as found (m; 0: no contact).
    pub margin: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            periods: 16,
            population: 200,
            elites: 20,
            rounds: 25,
            seed: 0,
            margin: 0.0,
        }
    }
}

/// What a search found.
#[derive(Clone, Debug, PartialEq)]
pub struct Found {
    /// The best sequence's smallest clearance (m) to any human or wall over
    /// the searched periods; `>= 0`: contact-free.
    pub min_clearance: f64,
    /// Its commands, one per period (clipped as the world applies them).
    pub commands: Vec<Command>,
    /// Candidate sequences simulated.
    pub rollouts: usize,
}

/// The smallest clearance over one period's sub-step ends: to each human
/// (`|p_r - p_h| - r_r - r_h`) and each wall (`dist - r_r`).
pub fn period_clearance(
    world: &World,
    period: &crate::world::Period,
    robot_radius: f64,
    walls: &[Segment],
) -> f64 {
    let n = period.poses.len() - 1;
    let mut c = f64::INFINITY;
    for s in 1..=n {
        let p = [period.poses[s][0], period.poses[s][1]];
        let hs = world.humans_at(&period.humans_before, s as f64 / n as f64);
        for (h, a) in hs.iter().zip(world.human_agents()) {
            c = c.min(human_clearance(p, robot_radius, *h, a.radius));
        }
        for w in walls {
            c = c.min(wall_clearance(p, robot_radius, w));
        }
    }
    c
}

/// Decodes `u` (two values in [-1, 1] per period: the position of the speed
/// and of the angular rate within what the limits allow from the current
/// ones) and simulates it from `world`; returns the smallest clearance and
/// the commands applied.
fn rollout(world: &World, u: &[f64], cfg: &WorldConfig, walls: &[Segment]) -> (f64, Vec<Command>) {
    let r = &cfg.robot;
    let dt = cfg.control_dt;
    let mut w = world.clone();
    let mut c = f64::INFINITY;
    let mut cmds = Vec::with_capacity(u.len() / 2);
    for k in 0..u.len() / 2 {
        let (v, om) = (w.state.v, w.state.omega);
        // the range the world's clipping allows from here
        let extreme = |x: f64| clip_command(Command { v: x, omega: x }, v, om, dt, r);
        let (lo, hi) = (extreme(f64::MIN), extreme(f64::MAX));
        let at = |lo: f64, hi: f64, s: f64| lo + 0.5 * (s.clamp(-1.0, 1.0) + 1.0) * (hi - lo);
        let want = Command {
            v: at(lo.v, hi.v, u[2 * k]),
            omega: at(lo.omega, hi.omega, u[2 * k + 1]),
        };
        let cmd = clip_command(want, v, om, dt, r);
        let period = w.step(cmd);
        c = c.min(period_clearance(&w, &period, r.radius, walls));
        cmds.push(cmd);
    }
    (c, cmds)
}

/// Searches `sc.periods` periods of commands from `world` for the largest
/// smallest clearance; stops at the first sequence that keeps `sc.margin`.
/// `walls`: the scenario's walls.
pub fn search(world: &World, cfg: &WorldConfig, walls: &[Segment], sc: &SearchConfig) -> Found {
    let dim = 2 * sc.periods;
    let mut best = Found {
        min_clearance: f64::NEG_INFINITY,
        commands: vec![],
        rollouts: 0,
    };
    let consider = |u: &[f64], best: &mut Found| -> f64 {
        let (c, cmds) = rollout(world, u, cfg, walls);
        best.rollouts += 1;
        if c > best.min_clearance {
            best.min_clearance = c;
            best.commands = cmds;
        }
        c
    };
    // constant manoeuvres: speed full down / hold / full up x turn right / straight / left
    for sv in [-1.0, 0.0, 1.0] {
        for so in [-1.0, 0.0, 1.0] {
            let u: Vec<f64> = (0..dim).map(|i| if i % 2 == 0 { sv } else { so }).collect();
            if consider(&u, &mut best) >= sc.margin {
                return best;
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(sc.seed);
    let std_normal = Normal::<f64>::new(0.0, 1.0).expect("unit normal");
    let mut mean = vec![0.0f64; dim];
    let mut std = vec![0.8f64; dim];
    let elites = sc.elites.clamp(1, sc.population.max(1));
    for _ in 0..sc.rounds {
        let mut pop: Vec<(f64, Vec<f64>)> = Vec::with_capacity(sc.population);
        for _ in 0..sc.population {
            let u: Vec<f64> = (0..dim)
                .map(|i| (mean[i] + std[i] * std_normal.sample(&mut rng)).clamp(-1.0, 1.0))
                .collect();
            let c = consider(&u, &mut best);
            if c >= sc.margin {
                return best;
            }
            pop.push((c, u));
        }
        pop.sort_by(|a, b| b.0.total_cmp(&a.0));
        for i in 0..dim {
            let m = pop[..elites].iter().map(|e| e.1[i]).sum::<f64>() / elites as f64;
            let var = pop[..elites]
                .iter()
                .map(|e| (e.1[i] - m).powi(2))
                .sum::<f64>()
                / elites as f64;
            mean[i] = m;
            std[i] = var.sqrt().max(0.05);
        }
    }
    best
}

/// An episode replayed from its applied commands.
#[derive(Clone, Debug)]
pub struct Replay {
    /// The world before every period (one per command).
    pub worlds: Vec<World>,
    /// The world after the last command.
    pub end: World,
    /// Robot-human contact onsets `(period, human)`, counted as the
    /// benchmark counts them (at sub-step ends, once per contact).
    pub onsets: Vec<(usize, usize)>,
}

/// Replays `commands` (`(v, omega)` per period, as applied: an episode's
/// [`crate::world::Trace::commands`]) in `scenario`'s world.
pub fn replay(scenario: &Scenario, cfg: &WorldConfig, commands: &[[f64; 2]]) -> Replay {
    let mut w = World::new(scenario, cfg);
    let mut worlds = Vec::with_capacity(commands.len());
    let mut onsets = vec![];
    let mut inside = vec![false; w.humans()];
    let r = cfg.robot.radius;
    for (k, c) in commands.iter().enumerate() {
        worlds.push(w.clone());
        let p = w.step(Command {
            v: c[0],
            omega: c[1],
        });
        let n = p.poses.len() - 1;
        for s in 1..=n {
            let hs = w.humans_at(&p.humans_before, s as f64 / n as f64);
            let at = [p.poses[s][0], p.poses[s][1]];
            for (i, (h, a)) in hs.iter().zip(w.human_agents()).enumerate() {
                let contact = human_clearance(at, r, *h, a.radius) < 0.0;
                if contact && !inside[i] {
                    onsets.push((k, i));
                }
                inside[i] = contact;
            }
        }
    }
    Replay {
        worlds,
        end: w,
        onsets,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::HumanSpec;

    fn head_on(human_speed: f64, gap: f64) -> Scenario {
        Scenario {
            kind: "test".into(),
            index: 0,
            robot_start: [0.0, 0.0, 0.0],
            robot_goal: [10.0, 0.0],
            humans: vec![HumanSpec {
                start: [gap, 0.0],
                goal: [-10.0, 0.0],
                pref_speed: human_speed,
                radius: 0.3,
            }],
            walls: vec![
                [[-20.0, 0.875], [20.0, 0.875]],
                [[-20.0, -0.875], [20.0, -0.875]],
            ],
        }
    }

    #[test]
    fn a_robot_driving_at_a_human_in_the_open_can_step_aside() {
        // no walls: the robot can always leave the human's way
        let mut s = head_on(1.0, 3.0);
        s.walls.clear();
        let cfg = WorldConfig::default();
        let w = World::new(&s, &cfg);
        let f = search(&w, &cfg, &s.walls, &SearchConfig::default());
        assert!(f.min_clearance >= 0.0, "{f:?}");
        assert_eq!(f.commands.len(), 16);
    }

    #[test]
    fn a_human_already_touching_is_not_avoidable() {
        // the human starts 0.4 m from the robot's centre: radii 0.55
        let s = head_on(1.0, 0.4);
        let cfg = WorldConfig::default();
        let w = World::new(&s, &cfg);
        let f = search(
            &w,
            &cfg,
            &s.walls,
            &SearchConfig {
                rounds: 3,
                ..SearchConfig::default()
            },
        );
        assert!(f.min_clearance < 0.0, "{f:?}");
        assert!(f.rollouts > 9);
    }

    #[test]
    fn the_commands_found_reproduce_the_clearance() {
        let mut s = head_on(1.2, 2.5);
        s.walls.clear();
        let cfg = WorldConfig::default();
        let w = World::new(&s, &cfg);
        let f = search(&w, &cfg, &s.walls, &SearchConfig::default());
        let mut w2 = w.clone();
        let mut c = f64::INFINITY;
        for cmd in &f.commands {
            let p = w2.step(*cmd);
            c = c.min(period_clearance(&w2, &p, cfg.robot.radius, &s.walls));
        }
        assert_eq!(c, f.min_clearance);
    }
}
