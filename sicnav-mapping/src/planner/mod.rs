//! Hybrid A* global planner (Dolgov et al. 2008) on an inflated grid, for the
//! Jackal driven as a car-like robot with a turning-radius limit.
//!
//! # Search
//! Nodes are continuous poses `(x, y, theta)` binned into cells of
//! `resolution x resolution x 2 pi / heading_bins`; a bin keeps the pose of the
//! cheapest arrival. Successors are arcs of length `step` with curvature
//! `{-1/r, 0, +1/r}` (`r = min_turning_radius`), driven forward and, with
//! `allow_reverse`, backward. Costs: arc length, times `reverse_penalty` when
//! reversing, plus `switch_penalty` at every change of direction and
//! `steer_penalty * step` on a curved arc. An arc is collision-free when every
//! sample (spacing at most half a cell) lies in an unblocked cell of the
//! inflated grid.
//!
//! The heuristic is `max(h2d, h_nh)`: `h2d` the obstacle-aware Dijkstra
//! distance ([`heuristic::DistanceHeuristic`]) and `h_nh` the
//! non-holonomic distance ignoring obstacles (the Dubins length without
//! reverse; with reverse a Reeds–Shepp length over the `CSC` and `C|CC`
//! families, [`reeds_shepp`]). Every few expansions
//! (more often near the goal) an analytic expansion is tried: the forward
//! Dubins path to the goal and, with reversing allowed, the Reeds–Shepp path
//! ([`reeds_shepp::ReedsSheppPath`], when it reverses), cheaper first by the
//! search's cost model (reversed length times `reverse_penalty`,
//! `switch_penalty` per change of direction); a shot is taken when it is
//! collision-free and not a detour (at most `1.5 h + r` long).
//!
//! # Termination
//! The search is bounded by `max_expansions`; an unreachable goal is detected
//! before searching (`h2d = inf` at the start). Failures return
//! [`PlanError::NoPath`] with a [`NoPathReason`].
//!
//! # Post-processing
//! The dense path is smoothed per driving direction (gradient steps on
//! `w_smooth |x_{i-1} - 2 x_i + x_{i+1}|^2 + w_data |x_i - x_i^0|^2`); an
//! iteration is kept only if every point stays free and the discrete curvature
//! (circumscribed circle of consecutive points) stays within the turning
//! limit. The result is resampled every `spacing` metres (e.g. preferred speed
//! times the MPC step) with headings from the tangent (plus pi when reversing).

pub mod dubins;
pub mod heuristic;
pub mod reeds_shepp;
mod replan;

pub use replan::{ReplanEvent, Replanner};

use crate::inflate::InflatedGrid;
use dubins::{advance, DubinsPath};
use heuristic::DistanceHeuristic;
use reeds_shepp::ReedsSheppPath;
use rustc_hash::FxHashMap;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f64::consts::{PI, TAU};

/// Hybrid A* settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerParams {
    /// Smallest turning radius (m, default 0.5).
    pub min_turning_radius: f64,
    /// Heading bins of the closed set (default 72, 5 degrees).
    pub heading_bins: usize,
    /// Arc length of a motion primitive (m; default 0: `1.5 sqrt(2)` cells).
    pub step: f64,
    /// Allow reverse arcs (default true).
    pub allow_reverse: bool,
    /// Cost factor of reversing (default 2.0).
    pub reverse_penalty: f64,
    /// Cost of a change of driving direction (m, default 1.0).
    pub switch_penalty: f64,
    /// Extra cost per metre of a curved arc (default 0.05).
    pub steer_penalty: f64,
    /// Expansion budget (default 300 000).
    pub max_expansions: usize,
    /// Coarsening of the Dijkstra heuristic grid (default 2).
    pub heuristic_factor: usize,
    /// Weight of the heuristic (default 1.2; above 1 the search is greedier
    /// and faster, and the path at most that factor longer than the best one
    /// of the search graph).
    pub heuristic_weight: f64,
    /// Goal tolerance when the search ends without an analytic expansion (m, default: 1 cell).
    pub goal_tolerance: f64,
    /// Smoothing iterations (default 100; 0 disables smoothing).
    pub smoothing_iterations: usize,
    /// Output spacing (m, default 0.1).
    pub spacing: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            min_turning_radius: 0.5,
            heading_bins: 72,
            step: 0.0,
            allow_reverse: true,
            reverse_penalty: 2.0,
            switch_penalty: 1.0,
            steer_penalty: 0.05,
            max_expansions: 300_000,
            heuristic_factor: 2,
            heuristic_weight: 1.2,
            goal_tolerance: 0.0,
            smoothing_iterations: 100,
            spacing: 0.1,
        }
    }
}

impl PlannerParams {
    /// Output spacing for a reference followed at `speed` (m/s) by an MPC with
    /// step `dt` (s): one pose per step. Non-positive input keeps the spacing.
    pub fn with_preferred_speed(mut self, speed: f64, dt: f64) -> Self {
        let s = speed * dt;
        if s.is_finite() && s > 0.0 {
            self.spacing = s;
        }
        self
    }

    /// Checks ranges.
    ///
    /// # Errors
    /// [`PlanError::InvalidParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |m: &str| Err(PlanError::InvalidParameter(m.to_string()));
        if !(self.min_turning_radius.is_finite() && self.min_turning_radius > 0.0) {
            return bad("min_turning_radius must be positive");
        }
        if self.heading_bins < 4 || self.heading_bins > 3600 {
            return bad("heading_bins must lie in 4..=3600");
        }
        if !(self.step >= 0.0 && self.step.is_finite()) {
            return bad("step must be non-negative (0 = automatic)");
        }
        if !(self.reverse_penalty >= 1.0 && self.switch_penalty >= 0.0 && self.steer_penalty >= 0.0)
        {
            return bad("penalties must be non-negative, reverse_penalty >= 1");
        }
        if !(self.heuristic_weight >= 1.0 && self.heuristic_weight.is_finite()) {
            return bad("heuristic_weight must be at least 1");
        }
        if self.max_expansions == 0 || self.heuristic_factor == 0 {
            return bad("max_expansions and heuristic_factor must be positive");
        }
        if !(self.spacing.is_finite() && self.spacing > 0.0) {
            return bad("spacing must be positive");
        }
        if !(self.goal_tolerance >= 0.0) {
            return bad("goal_tolerance must be non-negative");
        }
        Ok(())
    }
}

/// Why no path was found.
#[derive(Clone, Debug, PartialEq)]
pub enum NoPathReason {
    /// The goal is not connected to the start in the inflated grid.
    Unreachable,
    /// Every reachable pose was expanded (the kinematics do not allow it).
    SearchExhausted {
        /// Expansions done.
        expansions: usize,
    },
    /// The expansion budget ran out.
    ExpansionLimit {
        /// The budget.
        expansions: usize,
    },
}

impl std::fmt::Display for NoPathReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoPathReason::Unreachable => write!(f, "the goal is not connected to the start in the inflated map"),
            NoPathReason::SearchExhausted { expansions } => write!(
                f,
                "search exhausted after {expansions} expansions: the turning-radius limit does not allow a path"
            ),
            NoPathReason::ExpansionLimit { expansions } => {
                write!(f, "expansion limit of {expansions} reached without reaching the goal")
            }
        }
    }
}

/// Planning errors.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Bad settings.
    #[error("invalid planner parameter: {0}")]
    InvalidParameter(String),
    /// The start is outside the map.
    #[error("start ({0:.3}, {1:.3}) is outside the map")]
    StartOutsideMap(f64, f64),
    /// The goal is outside the map.
    #[error("goal ({0:.3}, {1:.3}) is outside the map")]
    GoalOutsideMap(f64, f64),
    /// The start lies in an (inflated) obstacle.
    #[error("start ({0:.3}, {1:.3}) is inside an obstacle (inflated by the robot radius)")]
    StartInObstacle(f64, f64),
    /// The goal lies in an (inflated) obstacle.
    #[error("goal ({0:.3}, {1:.3}) is inside an obstacle (inflated by the robot radius)")]
    GoalInObstacle(f64, f64),
    /// A non-finite pose.
    #[error("{0} pose is not finite")]
    NonFinite(&'static str),
    /// Search failed.
    #[error("no path: {0}")]
    NoPath(NoPathReason),
}

/// A planned path.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// Poses `[x, y, theta]` every `spacing` metres (theta: robot heading).
    pub poses: Vec<[f64; 3]>,
    /// True where the robot drives backwards towards the next pose.
    pub reverse: Vec<bool>,
    /// Length (m).
    pub length: f64,
    /// Search statistics.
    pub stats: PlanStats,
}

/// Search statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanStats {
    /// Nodes expanded.
    pub expansions: usize,
    /// The path ended with an analytic (Dubins or Reeds–Shepp) expansion.
    pub analytic: bool,
    /// Smoothing iterations kept.
    pub smoothing_kept: usize,
}

impl Path {
    /// Positions only (the MPC's reference path).
    pub fn positions(&self) -> Vec<[f64; 2]> {
        self.poses.iter().map(|p| [p[0], p[1]]).collect()
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    pose: [f64; 3],
    g: f64,
    parent: u32,
    steer: i8,
    dir: i8,
}

/// A dense path sample: pose (heading of motion), driving direction.
#[derive(Clone, Copy, Debug)]
struct Sample {
    p: [f64; 2],
    reverse: bool,
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// Hybrid A* on an inflated grid.
pub fn plan(
    grid: &InflatedGrid,
    start: [f64; 3],
    goal: [f64; 3],
    params: &PlannerParams,
) -> Result<Path, PlanError> {
    params.validate()?;
    if !start.iter().all(|v| v.is_finite()) {
        return Err(PlanError::NonFinite("start"));
    }
    if !goal.iter().all(|v| v.is_finite()) {
        return Err(PlanError::NonFinite("goal"));
    }
    let info = *grid.info();
    if info.cell_in([start[0], start[1]]).is_none() {
        return Err(PlanError::StartOutsideMap(start[0], start[1]));
    }
    if info.cell_in([goal[0], goal[1]]).is_none() {
        return Err(PlanError::GoalOutsideMap(goal[0], goal[1]));
    }
    if !grid.is_free([start[0], start[1]]) {
        return Err(PlanError::StartInObstacle(start[0], start[1]));
    }
    if !grid.is_free([goal[0], goal[1]]) {
        return Err(PlanError::GoalInObstacle(goal[0], goal[1]));
    }
    let h2d = DistanceHeuristic::new(grid, [goal[0], goal[1]], params.heuristic_factor);
    if h2d.distance([start[0], start[1]]).is_infinite() {
        return Err(PlanError::NoPath(NoPathReason::Unreachable));
    }
    let search = Search::new(grid, &h2d, goal, params);
    let (samples, stats) = search.run(start)?;
    Ok(finish(grid, samples, start, goal, params, stats))
}

struct Search<'a> {
    grid: &'a InflatedGrid,
    h2d: &'a DistanceHeuristic,
    goal: [f64; 3],
    p: PlannerParams,
    step: f64,
    kappa: f64,
    check_ds: f64,
}

impl<'a> Search<'a> {
    fn new(
        grid: &'a InflatedGrid,
        h2d: &'a DistanceHeuristic,
        goal: [f64; 3],
        p: &PlannerParams,
    ) -> Self {
        let res = grid.info().resolution;
        let step = if p.step > 0.0 {
            p.step
        } else {
            1.5 * std::f64::consts::SQRT_2 * res
        };
        Self {
            grid,
            h2d,
            goal,
            p: *p,
            step,
            kappa: 1.0 / p.min_turning_radius,
            check_ds: (res / 2.0).min(p.spacing / 2.0),
        }
    }

    fn key(&self, q: [f64; 3]) -> u64 {
        let info = self.grid.info();
        let (i, j) = info.cell_of([q[0], q[1]]);
        let t = ((q[2].rem_euclid(TAU)) / TAU * self.p.heading_bins as f64).floor() as u64
            % self.p.heading_bins as u64;
        ((i as u64) << 40) | ((j as u64 & 0xFFFFF) << 20) | t
    }

    fn h(&self, q: [f64; 3]) -> f64 {
        let d2 = self.h2d.distance([q[0], q[1]]);
        if !d2.is_finite() {
            return f64::INFINITY;
        }
        let nh = if self.p.allow_reverse {
            reeds_shepp::length(q, self.goal, self.p.min_turning_radius)
        } else {
            DubinsPath::shortest(q, self.goal, self.p.min_turning_radius)
                .map_or(0.0, |d| d.length())
        };
        d2.max(nh)
    }

    /// Collision check of an arc from `q` (motion heading) with curvature `k`,
    /// length `s`: the chords between its samples (the dense path) must be free.
    fn arc_free(&self, q: [f64; 3], k: f64, s: f64) -> Option<[f64; 3]> {
        let n = (s.abs() / self.check_ds).ceil().max(1.0) as usize;
        let mut last = q;
        for i in 1..=n {
            let l = s.abs() * i as f64 / n as f64;
            let next = advance(q, k, l);
            if !self
                .grid
                .segment_free([last[0], last[1]], [next[0], next[1]])
            {
                return None;
            }
            last = next;
        }
        Some(last)
    }

    fn dubins_free(&self, d: &DubinsPath) -> bool {
        d.sample(self.check_ds).windows(2).all(|w| {
            self.grid
                .segment_free([w[0].0[0], w[0].0[1]], [w[1].0[0], w[1].0[1]])
        })
    }

    fn reeds_shepp_free(&self, p: &ReedsSheppPath) -> bool {
        let mut prev = [p.start[0], p.start[1]];
        p.sample(self.check_ds).iter().all(|(q, _)| {
            let f = self.grid.segment_free(prev, [q[0], q[1]]);
            prev = [q[0], q[1]];
            f
        })
    }

    /// Analytic expansion from pose `q` (reached driving in direction `dir`):
    /// the forward Dubins path and, with reversing allowed, the Reeds–Shepp
    /// path, tried in the order of the search's cost (reversed length times
    /// `reverse_penalty`, `switch_penalty` per change of direction, also at
    /// the junction); a shot is taken if collision-free and not a detour
    /// (length at most `1.5 h + r`, so no loop where reversing is shorter).
    fn analytic_shot(&self, q: [f64; 3], dir: i8) -> Option<Tail> {
        let r = self.p.min_turning_radius;
        let limit = 1.5 * self.h(q) + r;
        let junction = |first_back: bool| {
            if (dir < 0) != first_back {
                self.p.switch_penalty
            } else {
                0.0
            }
        };
        let dubins = DubinsPath::shortest(q, self.goal, r)
            .filter(|d| d.length() <= limit)
            .map(|d| (d.length() + junction(false), Tail::Dubins(d)));
        let rs = if self.p.allow_reverse {
            ReedsSheppPath::shortest(q, self.goal, r)
                .filter(|p| p.reverses() && p.length() <= limit)
                .map(|p| {
                    let first_back = p.segments.first().is_some_and(|s| s.1 < 0.0);
                    (
                        p.cost(self.p.reverse_penalty, self.p.switch_penalty)
                            + junction(first_back),
                        Tail::ReedsShepp(p),
                    )
                })
        } else {
            None
        };
        let mut shots: Vec<(f64, Tail)> = dubins.into_iter().chain(rs).collect();
        shots.sort_by(|a, b| a.0.total_cmp(&b.0));
        shots.into_iter().map(|(_, t)| t).find(|t| match t {
            Tail::Dubins(d) => self.dubins_free(d),
            Tail::ReedsShepp(p) => self.reeds_shepp_free(p),
        })
    }

    fn run(&self, start: [f64; 3]) -> Result<(Vec<Sample>, PlanStats), PlanError> {
        let mut nodes: Vec<Node> = vec![Node {
            pose: start,
            g: 0.0,
            parent: u32::MAX,
            steer: 0,
            dir: 1,
        }];
        let mut best: FxHashMap<u64, (f64, u32)> = FxHashMap::default();
        let mut closed: rustc_hash::FxHashSet<u64> = Default::default();
        let mut open = BinaryHeap::new();
        best.insert(self.key(start), (0.0, 0));
        open.push(Reverse((Ord64(self.h(start)), 0u32)));
        let mut expansions = 0usize;
        let mut since_analytic = usize::MAX / 2;
        let gtol = if self.p.goal_tolerance > 0.0 {
            self.p.goal_tolerance
        } else {
            self.grid.info().resolution
        };
        let htol = TAU / self.p.heading_bins as f64;
        let steers: [i8; 3] = [0, 1, -1];
        let dirs: &[i8] = if self.p.allow_reverse { &[1, -1] } else { &[1] };
        while let Some(Reverse((_, ni))) = open.pop() {
            let node = nodes[ni as usize];
            let key = self.key(node.pose);
            if !closed.insert(key) {
                continue;
            }
            if best.get(&key).is_some_and(|b| b.1 != ni) {
                continue;
            }
            expansions += 1;
            if expansions > self.p.max_expansions {
                return Err(PlanError::NoPath(NoPathReason::ExpansionLimit {
                    expansions: self.p.max_expansions,
                }));
            }
            let q = node.pose;
            let dgoal = (q[0] - self.goal[0]).hypot(q[1] - self.goal[1]);
            if dgoal <= gtol && wrap(q[2] - self.goal[2]).abs() <= htol {
                return Ok((
                    self.trace(&nodes, ni, None),
                    PlanStats {
                        expansions,
                        analytic: false,
                        smoothing_kept: 0,
                    },
                ));
            }
            // Analytic expansion, every N expansions with N shrinking near the goal.
            since_analytic += 1;
            let h2 = self.h2d.distance([q[0], q[1]]);
            let every = ((h2 / 2.0) as usize).clamp(1, 30);
            if since_analytic >= every && h2 <= dgoal * 1.3 + 1.0 {
                since_analytic = 0;
                if let Some(tail) = self.analytic_shot(q, node.dir) {
                    return Ok((
                        self.trace(&nodes, ni, Some(&tail)),
                        PlanStats {
                            expansions,
                            analytic: true,
                            smoothing_kept: 0,
                        },
                    ));
                }
            }
            for &dir in dirs {
                for &st in &steers {
                    let k = st as f64 * self.kappa;
                    // Reversing: move along the heading's opposite; the pose keeps the robot heading.
                    let motion = if dir > 0 { q } else { [q[0], q[1], q[2] + PI] };
                    let kk = if dir > 0 { k } else { -k };
                    let Some(end) = self.arc_free(motion, kk, self.step) else {
                        continue;
                    };
                    let pose = if dir > 0 {
                        [end[0], end[1], wrap(end[2])]
                    } else {
                        [end[0], end[1], wrap(end[2] - PI)]
                    };
                    let mut c = self.step;
                    if dir < 0 {
                        c *= self.p.reverse_penalty;
                    }
                    if st != 0 {
                        c += self.p.steer_penalty * self.step;
                    }
                    if node.parent != u32::MAX && dir != node.dir {
                        c += self.p.switch_penalty;
                    }
                    let g = node.g + c;
                    let nk = self.key(pose);
                    if closed.contains(&nk) {
                        continue;
                    }
                    if best.get(&nk).is_some_and(|b| b.0 <= g) {
                        continue;
                    }
                    let h = self.h(pose);
                    if !h.is_finite() {
                        continue;
                    }
                    let idx = nodes.len() as u32;
                    nodes.push(Node {
                        pose,
                        g,
                        parent: ni,
                        steer: st,
                        dir,
                    });
                    best.insert(nk, (g, idx));
                    open.push(Reverse((Ord64(g + self.p.heuristic_weight * h), idx)));
                }
            }
        }
        Err(PlanError::NoPath(NoPathReason::SearchExhausted {
            expansions,
        }))
    }

    /// Dense samples from the start to node `ni` (and along the Dubins tail).
    fn trace(&self, nodes: &[Node], ni: u32, tail: Option<&Tail>) -> Vec<Sample> {
        let mut chain = vec![ni];
        let mut c = ni;
        while nodes[c as usize].parent != u32::MAX {
            c = nodes[c as usize].parent;
            chain.push(c);
        }
        chain.reverse();
        // Fine samples (1/8 of the output spacing) keep the resampling error of
        // the curvature small; a piece whose fine chords would touch a blocked
        // cell (possible within the coarse check's sub-millimetre sagitta)
        // keeps its checked coarse samples instead.
        let fine = (self.p.spacing / 8.0).min(self.check_ds);
        let pick = |pts_fine: Vec<[f64; 2]>, pts_coarse: Vec<[f64; 2]>, from: [f64; 2]| {
            let mut prev = from;
            let ok = pts_fine.iter().all(|q| {
                let f = self.grid.segment_free(prev, *q);
                prev = *q;
                f
            });
            if ok {
                pts_fine
            } else {
                pts_coarse
            }
        };
        let first = nodes[chain[0] as usize].pose;
        let mut out = vec![Sample {
            p: [first[0], first[1]],
            reverse: chain.len() > 1 && nodes[chain[1] as usize].dir < 0,
        }];
        for w in chain.windows(2) {
            let (a, b) = (nodes[w[0] as usize], nodes[w[1] as usize]);
            let k = b.steer as f64 * self.kappa;
            let (motion, kk) = if b.dir > 0 {
                (a.pose, k)
            } else {
                ([a.pose[0], a.pose[1], a.pose[2] + PI], -k)
            };
            let along = |ds: f64| {
                let n = (self.step / ds).ceil().max(1.0) as usize;
                (1..=n)
                    .map(|i| {
                        let q = advance(motion, kk, self.step * i as f64 / n as f64);
                        [q[0], q[1]]
                    })
                    .collect::<Vec<_>>()
            };
            if let Some(last) = out.last_mut() {
                last.reverse = b.dir < 0;
            }
            for q in pick(along(fine), along(self.check_ds), [a.pose[0], a.pose[1]]) {
                out.push(Sample {
                    p: q,
                    reverse: b.dir < 0,
                });
            }
        }
        if let Some(t) = tail {
            // Points after the tail's start, each with whether it is reached backwards.
            let pts = |ds: f64| -> Vec<([f64; 2], bool)> {
                match t {
                    Tail::Dubins(d) => d
                        .sample(ds)
                        .into_iter()
                        .skip(1)
                        .map(|(q, _)| ([q[0], q[1]], false))
                        .collect(),
                    Tail::ReedsShepp(p) => p
                        .sample(ds)
                        .into_iter()
                        .map(|(q, back)| ([q[0], q[1]], back))
                        .collect(),
                }
            };
            let start = match t {
                Tail::Dubins(d) => d.start,
                Tail::ReedsShepp(p) => p.start,
            };
            let fine_pts = pts(fine);
            let mut prev = [start[0], start[1]];
            let chosen = if fine_pts.iter().all(|(q, _)| {
                let f = self.grid.segment_free(prev, *q);
                prev = *q;
                f
            }) {
                fine_pts
            } else {
                pts(self.check_ds)
            };
            // A sample's flag: the robot drives backwards to the next one.
            if let Some(last) = out.last_mut() {
                last.reverse = chosen.first().is_some_and(|x| x.1);
            }
            for (k, &(q, _)) in chosen.iter().enumerate() {
                out.push(Sample {
                    p: q,
                    reverse: chosen.get(k + 1).is_some_and(|n| n.1),
                });
            }
        }
        out
    }
}

/// The analytic tail of a path.
enum Tail {
    Dubins(DubinsPath),
    ReedsShepp(ReedsSheppPath),
}

/// Total order on f64 for the heap.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Ord64(f64);
impl Eq for Ord64 {}
impl PartialOrd for Ord64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Ord64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Discrete curvature at `b`: the turning angle between the chords `a -> b`
/// and `b -> c` over their mean length (for points on a circle of radius `r`
/// with chords `l`: `2 asin(l / 2r) / l`, within 0.2 % of `1 / r` for `l <= r / 5`).
pub fn curvature(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (l1, l2) = (
        (b[0] - a[0]).hypot(b[1] - a[1]),
        (c[0] - b[0]).hypot(c[1] - b[1]),
    );
    if l1 <= 1e-12 || l2 <= 1e-12 {
        return 0.0;
    }
    let t1 = (b[1] - a[1]).atan2(b[0] - a[0]);
    let t2 = (c[1] - b[1]).atan2(c[0] - b[0]);
    wrap(t2 - t1).abs() / (0.5 * (l1 + l2))
}

/// Largest mean curvature over any stretch of at least `window` metres of a
/// polyline: the summed turning angles between its chords over the stretch's
/// length. Unlike a three-point estimate this is not fooled by uneven spacing.
pub fn max_curvature(p: &[[f64; 2]], window: f64) -> f64 {
    if p.len() < 3 {
        return 0.0;
    }
    let len: Vec<f64> = p
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .collect();
    let head: Vec<f64> = p
        .windows(2)
        .map(|w| (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]))
        .collect();
    let mut worst: f64 = 0.0;
    for k in 0..len.len() {
        // Stretch from the middle of chord k to the middle of chord j.
        let (mut turn, mut s) = (0.0, 0.0);
        for j in k + 1..len.len() {
            if len[j] <= 1e-12 {
                continue;
            }
            turn += wrap(head[j] - head[j - 1]);
            s += 0.5 * (len[j - 1] + len[j]);
            if s >= window {
                worst = worst.max(turn.abs() / s);
                break;
            }
        }
    }
    worst
}

/// Splits into runs of one driving direction (cusps shared by neighbours).
fn runs(samples: &[Sample]) -> Vec<(bool, Vec<[f64; 2]>)> {
    let mut out: Vec<(bool, Vec<[f64; 2]>)> = Vec::new();
    for (k, s) in samples.iter().enumerate() {
        let dir = if k + 1 < samples.len() {
            s.reverse
        } else {
            out.last().is_some_and(|r| r.0)
        };
        match out.last_mut() {
            Some(r) if r.0 == dir => r.1.push(s.p),
            _ => {
                let mut pts = Vec::new();
                if let Some(r) = out.last_mut() {
                    r.1.push(s.p);
                    pts.push(s.p);
                } else {
                    pts.push(s.p);
                }
                out.push((dir, pts));
            }
        }
    }
    out.retain(|r| r.1.len() >= 2);
    out
}

fn smooth_run(grid: &InflatedGrid, pts: &mut [[f64; 2]], iters: usize, kmax: f64) -> usize {
    let n = pts.len();
    if n < 5 || iters == 0 {
        return 0;
    }
    let orig: Vec<[f64; 2]> = pts.to_vec();
    let window = 2.0
        * (pts[1][0] - pts[0][0])
            .hypot(pts[1][1] - pts[0][1])
            .max(1e-3);
    let limit = kmax.max(max_curvature(pts, window)) * (1.0 + 1e-6);
    let (ws, wd) = (0.3, 0.05);
    let mut kept = 0;
    let mut cand = pts.to_vec();
    for _ in 0..iters {
        // The two end points of each side stay: they fix the end tangents.
        for i in 2..n - 2 {
            for d in 0..2 {
                cand[i][d] = pts[i][d]
                    + ws * (pts[i - 1][d] + pts[i + 1][d] - 2.0 * pts[i][d])
                    + wd * (orig[i][d] - pts[i][d]);
            }
        }
        // Points whose chords would cross a blocked cell keep their place.
        let mut all_free = false;
        for _ in 0..4 {
            let mut moved_back = false;
            for i in 1..n {
                if !grid.segment_free(cand[i - 1], cand[i]) {
                    for k in [i - 1, i] {
                        if cand[k] != pts[k] {
                            cand[k] = pts[k];
                            moved_back = true;
                        }
                    }
                }
            }
            if !moved_back {
                all_free = cand.windows(2).all(|w| grid.segment_free(w[0], w[1]));
                break;
            }
        }
        if !all_free || max_curvature(&cand, window) > limit {
            break;
        }
        pts.copy_from_slice(&cand);
        kept += 1;
    }
    kept
}

fn resample(pts: &[[f64; 2]], spacing: f64) -> Vec<[f64; 2]> {
    let mut out = vec![pts[0]];
    let mut carry = 0.0;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let l = (b[0] - a[0]).hypot(b[1] - a[1]);
        let mut s = spacing - carry;
        while s < l - 1e-12 {
            let t = s / l;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            s += spacing;
        }
        carry = l - (s - spacing);
    }
    let last = *pts.last().unwrap_or(&pts[0]);
    let tail = out
        .last()
        .map_or(0.0, |p| (p[0] - last[0]).hypot(p[1] - last[1]));
    if tail > 1e-9 {
        if tail < spacing * 0.3 && out.len() > 1 {
            out.pop();
        }
        out.push(last);
    }
    out
}

/// Resamples, then re-inserts the dense points under any chord that would
/// cross a blocked cell (rare: the chord's sagitta is `spacing^2 / (8 r)`).
fn resample_free(grid: &InflatedGrid, dense: &[[f64; 2]], spacing: f64) -> Vec<[f64; 2]> {
    let rp = resample(dense, spacing);
    if rp.windows(2).all(|w| grid.segment_free(w[0], w[1])) {
        return rp;
    }
    // Arc-length positions of the dense points, to find those between two output points.
    let mut s_dense = vec![0.0];
    for w in dense.windows(2) {
        let l = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        s_dense.push(s_dense.last().unwrap_or(&0.0) + l);
    }
    // Output point k lies at dense arc length k * spacing (the last at the end).
    let total = *s_dense.last().unwrap_or(&0.0);
    let mut out = vec![rp[0]];
    let mut di = 0;
    for (k, w) in rp.windows(2).enumerate() {
        let (s0, s1) = (k as f64 * spacing, ((k + 1) as f64 * spacing).min(total));
        if !grid.segment_free(w[0], w[1]) {
            while di < dense.len() && s_dense[di] <= s0 + 1e-12 {
                di += 1;
            }
            // Dense points under the chord, skipping those within a quarter
            // spacing of its ends (tiny chords make curvature estimates spike);
            // all of them if the thinned chords still touch a blocked cell.
            let start_len = out.len();
            let mut j = di;
            while j < dense.len() && s_dense[j] < s1 - 1e-12 {
                if s_dense[j] - s0 >= spacing / 4.0 && s1 - s_dense[j] >= spacing / 4.0 {
                    out.push(dense[j]);
                }
                j += 1;
            }
            let mut prev = w[0];
            let thinned_ok = out[start_len..]
                .iter()
                .chain(std::iter::once(&w[1]))
                .all(|q| {
                    let f = grid.segment_free(prev, *q);
                    prev = *q;
                    f
                });
            if !thinned_ok {
                out.truncate(start_len);
                out.extend_from_slice(&dense[di..j]);
            }
            di = j;
        }
        out.push(w[1]);
    }
    out
}

fn finish(
    grid: &InflatedGrid,
    samples: Vec<Sample>,
    start: [f64; 3],
    goal: [f64; 3],
    p: &PlannerParams,
    mut stats: PlanStats,
) -> Path {
    let kmax = 1.0 / p.min_turning_radius;
    let mut poses = Vec::new();
    let mut reverse = Vec::new();
    let rs = runs(&samples);
    if rs.is_empty() {
        return Path {
            poses: vec![start],
            reverse: vec![false],
            length: 0.0,
            stats,
        };
    }
    let nruns = rs.len();
    for (ri, (rev, pts)) in rs.into_iter().enumerate() {
        let mut rp = resample_free(grid, &pts, p.spacing);
        stats.smoothing_kept += smooth_run(grid, &mut rp, p.smoothing_iterations, kmax);
        let n = rp.len();
        for k in 0..n {
            if ri > 0 && k == 0 {
                // The cusp is the previous run's last point; from it the robot drives this run's way.
                if let Some(r) = reverse.last_mut() {
                    *r = rev;
                }
                continue;
            }
            let (a, b) = if k + 1 < n {
                (rp[k], rp[k + 1])
            } else {
                (rp[k - 1], rp[k])
            };
            let mut th = (b[1] - a[1]).atan2(b[0] - a[0]);
            if rev {
                th = wrap(th + PI);
            }
            poses.push([rp[k][0], rp[k][1], th]);
            reverse.push(rev);
        }
        let _ = nruns;
    }
    // Exact end poses.
    poses[0][2] = start[2];
    if let Some(last) = poses.last_mut() {
        if (last[0] - goal[0]).hypot(last[1] - goal[1]) < 1e-6 {
            last[2] = goal[2];
        }
    }
    let length = poses
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum();
    Path {
        poses,
        reverse,
        length,
        stats,
    }
}

#[cfg(test)]
mod tests;
