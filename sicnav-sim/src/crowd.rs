//! A crowd of ORCA agents with the exact one-step semantics of RVO2 2.0
//! (`RVOSimulator::doStep`), in double precision.
//!
//! One step: build the agent kd-tree; for every agent, find its obstacle
//! neighbours (edges within `(tau_obst * v_max + r)^2`, agent on their right,
//! sorted by distance) and agent neighbours (the `max_neighbors` nearest
//! within `neighbor_dist`, in RVO2's order); make the obstacle lines (skipping
//! those "already covered" by earlier ones) and the agent lines with the
//! geometry of [`sicnav_core::orca`]; solve with `linearProgram2` from the
//! preferred velocity and the `linearProgram3` fallback. Then, for every
//! agent, `velocity = new_velocity; position += velocity * time_step`.
use crate::lp;
use crate::obstacles::{Neighbor, ObstacleSet};
use serde::{Deserialize, Serialize};
use sicnav_core::orca::{agent_line, edge_line, segment_line, AgentPair, Line};
use sicnav_core::real::v2;

/// RVO2's `KdTree::MAX_LEAF_SIZE`.
const MAX_LEAF_SIZE: usize = 10;

/// One ORCA agent (RVO2's `Agent` parameters and state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Agent {
    /// Position (m).
    pub position: [f64; 2],
    /// Current velocity (m/s).
    pub velocity: [f64; 2],
    /// Preferred velocity (m/s).
    pub pref_velocity: [f64; 2],
    /// Radius (m).
    pub radius: f64,
    /// Maximum speed (m/s).
    pub max_speed: f64,
    /// Time horizon against agents (s).
    pub time_horizon: f64,
    /// Time horizon against obstacles (s).
    pub time_horizon_obst: f64,
    /// Neighbour search distance (m).
    pub neighbor_dist: f64,
    /// Maximum number of agent neighbours.
    pub max_neighbors: usize,
    /// A passive agent (the robot) is seen by the others but its velocity is
    /// set from outside and [`Crowd::step`] does not move it.
    #[serde(default)]
    pub passive: bool,
}

#[derive(Clone, Copy, Debug, Default)]
struct TreeNode {
    begin: usize,
    end: usize,
    left: usize,
    right: usize,
    min_x: f64,
    max_x: f64,
    min_y: f64,
    max_y: f64,
}

/// What one agent's ORCA solve did in the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveInfo {
    /// Obstacle lines used.
    pub obstacle_lines: usize,
    /// Agent lines used.
    pub agent_lines: usize,
    /// `linearProgram2` failed and `linearProgram3` was used.
    pub infeasible: bool,
}

/// A crowd: agents, segment obstacles and RVO2's kd-trees.
#[derive(Clone, Debug)]
pub struct Crowd {
    /// Simulation time step (s).
    pub time_step: f64,
    /// The agents, in input order.
    pub agents: Vec<Agent>,
    obstacles: ObstacleSet,
    /// RVO2's `KdTree::agents_` (kept across steps, reordered by each build).
    order: Vec<usize>,
    tree: Vec<TreeNode>,
    lines: Vec<Line<f64>>,
    obst_nb: Vec<(f64, Neighbor)>,
    agent_nb: Vec<(f64, usize)>,
    /// Per-agent information about the last step.
    pub info: Vec<SolveInfo>,
    last_agent: usize,
}

impl Crowd {
    /// A crowd with `agents` and the segment obstacles `segments`
    /// (RVO2's `addObstacle` per segment, then `processObstacles`).
    pub fn new(time_step: f64, agents: Vec<Agent>, segments: &[[[f64; 2]; 2]]) -> Self {
        let n = agents.len();
        Crowd {
            time_step,
            agents,
            obstacles: ObstacleSet::new(segments),
            order: (0..n).collect(),
            tree: Vec::new(),
            lines: Vec::new(),
            obst_nb: Vec::new(),
            agent_nb: Vec::new(),
            info: vec![SolveInfo::default(); n],
            last_agent: 0,
        }
    }

    /// The obstacle graph (after RVO2's splits).
    pub fn obstacles(&self) -> &ObstacleSet {
        &self.obstacles
    }

    fn build_tree(&mut self) {
        let n = self.agents.len();
        if self.order.len() != n {
            self.order = (0..n).collect();
        }
        if n == 0 {
            return;
        }
        self.tree.resize(2 * n - 1, TreeNode::default());
        self.build_rec(0, n, 0);
    }

    fn build_rec(&mut self, begin: usize, end: usize, node: usize) {
        let pos = |s: &Self, k: usize| s.agents[s.order[k]].position;
        let p0 = pos(self, begin);
        let mut nd = TreeNode {
            begin,
            end,
            min_x: p0[0],
            max_x: p0[0],
            min_y: p0[1],
            max_y: p0[1],
            ..TreeNode::default()
        };
        for i in begin + 1..end {
            let p = pos(self, i);
            nd.max_x = nd.max_x.max(p[0]);
            nd.min_x = nd.min_x.min(p[0]);
            nd.max_y = nd.max_y.max(p[1]);
            nd.min_y = nd.min_y.min(p[1]);
        }
        self.tree[node] = nd;
        if end - begin > MAX_LEAF_SIZE {
            let vertical = nd.max_x - nd.min_x > nd.max_y - nd.min_y;
            let split = if vertical {
                0.5 * (nd.max_x + nd.min_x)
            } else {
                0.5 * (nd.max_y + nd.min_y)
            };
            let coord = |s: &Self, k: usize| {
                let p = pos(s, k);
                if vertical {
                    p[0]
                } else {
                    p[1]
                }
            };
            let mut left = begin;
            let mut right = end;
            while left < right {
                while left < right && coord(self, left) < split {
                    left += 1;
                }
                while right > left && coord(self, right - 1) >= split {
                    right -= 1;
                }
                if left < right {
                    self.order.swap(left, right - 1);
                    left += 1;
                    right -= 1;
                }
            }
            if left == begin {
                left += 1;
            }
            let l = node + 1;
            let r = node + 2 * (left - begin);
            self.tree[node].left = l;
            self.tree[node].right = r;
            self.build_rec(begin, left, l);
            self.build_rec(left, end, r);
        }
    }

    fn box_dist_sq(&self, node: usize, p: [f64; 2]) -> f64 {
        let n = &self.tree[node];
        let sq = |x: f64| x * x;
        sq(0f64.max(n.min_x - p[0]))
            + sq(0f64.max(p[0] - n.max_x))
            + sq(0f64.max(n.min_y - p[1]))
            + sq(0f64.max(p[1] - n.max_y))
    }

    fn query_agents(
        &self,
        me: usize,
        range_sq: &mut f64,
        node: usize,
        out: &mut Vec<(f64, usize)>,
    ) {
        let nd = self.tree[node];
        if nd.end - nd.begin <= MAX_LEAF_SIZE {
            for k in nd.begin..nd.end {
                self.insert_agent_neighbor(me, self.order[k], range_sq, out);
            }
        } else {
            let p = self.agents[me].position;
            let dl = self.box_dist_sq(nd.left, p);
            let dr = self.box_dist_sq(nd.right, p);
            let (first, d1, second, d2) = if dl < dr {
                (nd.left, dl, nd.right, dr)
            } else {
                (nd.right, dr, nd.left, dl)
            };
            if d1 < *range_sq {
                self.query_agents(me, range_sq, first, out);
                if d2 < *range_sq {
                    self.query_agents(me, range_sq, second, out);
                }
            }
        }
    }

    fn insert_agent_neighbor(
        &self,
        me: usize,
        other: usize,
        range_sq: &mut f64,
        out: &mut Vec<(f64, usize)>,
    ) {
        if me == other {
            return;
        }
        let max = self.agents[me].max_neighbors;
        let d = v2::norm_sq(v2::sub(
            self.agents[me].position,
            self.agents[other].position,
        ));
        if d < *range_sq {
            if out.len() < max {
                out.push((d, other));
            }
            let mut i = out.len() - 1;
            while i != 0 && d < out[i - 1].0 {
                out[i] = out[i - 1];
                i -= 1;
            }
            out[i] = (d, other);
            if out.len() == max {
                *range_sq = out[out.len() - 1].0;
            }
        }
    }

    /// RVO2's `computeNeighbors` + `computeNewVelocity` for agent `i`.
    fn new_velocity(&mut self, i: usize) -> ([f64; 2], SolveInfo) {
        let a = self.agents[i].clone();
        let mut obst_nb = std::mem::take(&mut self.obst_nb);
        let mut agent_nb = std::mem::take(&mut self.agent_nb);
        let mut lines = std::mem::take(&mut self.lines);
        let range = a.time_horizon_obst * a.max_speed + a.radius;
        self.obstacles
            .neighbors(a.position, range * range, &mut obst_nb);
        agent_nb.clear();
        if a.max_neighbors > 0 && !self.agents.is_empty() {
            let mut range_sq = a.neighbor_dist * a.neighbor_dist;
            self.query_agents(i, &mut range_sq, 0, &mut agent_nb);
        }

        lines.clear();
        let inv_tho = 1.0 / a.time_horizon_obst;
        for &(_, nb) in &obst_nb {
            let (p1, p2) = match nb {
                Neighbor::Edge(v) => {
                    let e = self.obstacles.edge(v);
                    (e.p1, e.p2)
                }
                Neighbor::Point(k) => (self.obstacles.points[k], self.obstacles.points[k]),
            };
            let rel1 = v2::sub(p1, a.position);
            let rel2 = v2::sub(p2, a.position);
            let covered = lines.iter().any(|l| {
                v2::det(v2::sub(v2::scale(inv_tho, rel1), l.point), l.direction)
                    - inv_tho * a.radius
                    >= -lp::RVO_EPSILON
                    && v2::det(v2::sub(v2::scale(inv_tho, rel2), l.point), l.direction)
                        - inv_tho * a.radius
                        >= -lp::RVO_EPSILON
            });
            if covered {
                continue;
            }
            let (line, active) = match nb {
                Neighbor::Edge(v) => edge_line(
                    a.position,
                    a.velocity,
                    a.radius,
                    inv_tho,
                    &self.obstacles.edge(v),
                ),
                Neighbor::Point(_) => {
                    segment_line(a.position, a.velocity, a.radius, inv_tho, p1, p2)
                }
            };
            if active != 0.0 {
                lines.push(line);
            }
        }
        let num_obst = lines.len();
        let inv_th = 1.0 / a.time_horizon;
        let inv_ts = 1.0 / self.time_step;
        for &(_, j) in &agent_nb {
            let o = &self.agents[j];
            lines.push(agent_line(
                &AgentPair::new(
                    a.position, a.velocity, a.radius, o.position, o.velocity, o.radius, inv_th,
                ),
                inv_ts,
                0.5,
            ));
        }
        let (v, infeasible) = lp::solve(&lines, num_obst, a.max_speed, a.pref_velocity);
        let info = SolveInfo {
            obstacle_lines: num_obst,
            agent_lines: lines.len() - num_obst,
            infeasible,
        };
        self.obst_nb = obst_nb;
        self.agent_nb = agent_nb;
        self.lines = lines;
        self.last_agent = i;
        (v, info)
    }

    /// The new velocity of every agent (RVO2's `computeNewVelocity` for all,
    /// from the current state), without moving anyone. Passive agents get
    /// their current velocity.
    pub fn compute_new_velocities(&mut self) -> Vec<[f64; 2]> {
        self.build_tree();
        let n = self.agents.len();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            if self.agents[i].passive {
                out.push(self.agents[i].velocity);
                self.info[i] = SolveInfo::default();
                continue;
            }
            let (v, info) = self.new_velocity(i);
            self.info[i] = info;
            out.push(v);
        }
        out
    }

    /// The new velocity of agent `i` alone (RVO2's `computeNeighbors` +
    /// `computeNewVelocity` from the current state), without moving anyone.
    pub fn compute_new_velocity(&mut self, i: usize) -> [f64; 2] {
        self.build_tree();
        let (v, info) = self.new_velocity(i);
        self.info[i] = info;
        v
    }

    /// The ORCA lines of the last agent whose velocity was computed, and how
    /// many of them (the first ones) are obstacle lines.
    pub fn last_lines(&self) -> (&[Line<f64>], usize) {
        let n_obst = self
            .info
            .iter()
            .zip(0..)
            .find(|(_, k)| *k == self.last_agent)
            .map(|(i, _)| i.obstacle_lines)
            .unwrap_or(0);
        (&self.lines, n_obst.min(self.lines.len()))
    }

    /// One RVO2 `doStep`: new velocities for all, then
    /// `velocity = new_velocity; position += velocity * time_step` for every
    /// non-passive agent.
    pub fn step(&mut self) {
        let vs = self.compute_new_velocities();
        let dt = self.time_step;
        for (a, v) in self.agents.iter_mut().zip(vs) {
            if a.passive {
                continue;
            }
            a.velocity = v;
            a.position = v2::add(a.position, v2::scale(dt, v));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn agent(p: [f64; 2], v: [f64; 2], pref: [f64; 2]) -> Agent {
        Agent {
            position: p,
            velocity: v,
            pref_velocity: pref,
            radius: 0.3,
            max_speed: 1.5,
            time_horizon: 2.0,
            time_horizon_obst: 0.5,
            neighbor_dist: 15.0,
            max_neighbors: 10,
            passive: false,
        }
    }

    #[test]
    fn lone_agent_follows_preference() {
        let mut c = Crowd::new(0.25, vec![agent([0.0, 0.0], [0.0, 0.0], [1.0, 0.0])], &[]);
        c.step();
        assert_eq!(c.agents[0].velocity, [1.0, 0.0]);
        assert_eq!(c.agents[0].position, [0.25, 0.0]);
    }

    #[test]
    fn neighbors_are_the_nearest_in_order() {
        // 30 agents on a line (exercises the tree with inner nodes); max 3 neighbours.
        let agents: Vec<Agent> = (0..30)
            .map(|k| {
                let mut a = agent([k as f64, 0.0], [0.0, 0.0], [0.0, 0.0]);
                a.max_neighbors = 3;
                a
            })
            .collect();
        let mut c = Crowd::new(0.25, agents, &[]);
        c.build_tree();
        let mut out = Vec::new();
        let mut r = 15.0 * 15.0;
        c.query_agents(10, &mut r, 0, &mut out);
        let ids: Vec<usize> = out.iter().map(|x| x.1).collect();
        assert_eq!(out.len(), 3);
        assert!(ids.contains(&9) && ids.contains(&11));
        assert!(ids.contains(&8) || ids.contains(&12));
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn passive_agent_is_avoided_but_not_moved() {
        let mut robot = agent([1.0, 0.0], [0.0, 0.0], [0.0, 0.0]);
        robot.passive = true;
        let mut c = Crowd::new(
            0.25,
            vec![agent([0.0, 0.0], [1.0, 0.0], [1.0, 0.0]), robot],
            &[],
        );
        c.step();
        assert_eq!(c.agents[1].position, [1.0, 0.0]);
        assert!(c.agents[0].velocity[0] < 1.0);
    }
}
