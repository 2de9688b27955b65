//! Replanning: keeps a global path and replans it when the goal changes, the
//! map changes so that the remaining path is blocked (or, with
//! `replan_on_map_change`, on every map change), or the robot has left the
//! path by more than `deviation_tolerance`.

use super::{plan, Path, PlanError, PlannerParams};
use crate::inflate::InflatedGrid;

/// What [`Replanner::update`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplanEvent {
    /// The current path is still valid.
    Kept,
    /// A first path was planned.
    Initial,
    /// The goal changed.
    NewGoal,
    /// The remaining path crossed a blocked cell of the new map.
    Blocked,
    /// The map changed (with `replan_on_map_change`).
    MapChanged,
    /// The robot left the path.
    Deviated,
}

/// A global planner that keeps its path between cycles.
#[derive(Clone, Debug)]
pub struct Replanner {
    /// Hybrid A* settings.
    pub params: PlannerParams,
    /// Replan when the robot is farther than this from the path (m, default 1.0).
    pub deviation_tolerance: f64,
    /// Replan on every map change, not only when the path is blocked (default false).
    pub replan_on_map_change: bool,
    path: Option<Path>,
    goal: Option<[f64; 3]>,
    map_version: Option<u64>,
}

impl Replanner {
    /// A replanner without a path.
    pub fn new(params: PlannerParams) -> Self {
        Self {
            params,
            deviation_tolerance: 1.0,
            replan_on_map_change: false,
            path: None,
            goal: None,
            map_version: None,
        }
    }

    /// The current path.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_ref()
    }

    /// Index of the path pose nearest to `p`.
    fn nearest(path: &Path, p: [f64; 2]) -> (usize, f64) {
        path.poses
            .iter()
            .enumerate()
            .map(|(k, q)| (k, (q[0] - p[0]).hypot(q[1] - p[1])))
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
    }

    /// True if the path from the pose nearest to `p` on crosses a blocked cell.
    pub fn remaining_blocked(grid: &InflatedGrid, path: &Path, p: [f64; 2]) -> bool {
        let (k0, _) = Self::nearest(path, p);
        let res = grid.info().resolution;
        path.poses[k0..].windows(2).any(|w| {
            let (a, b) = (w[0], w[1]);
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            let n = (l / (res / 2.0)).ceil().max(1.0) as usize;
            (0..=n).any(|i| {
                let t = i as f64 / n as f64;
                !grid.is_free([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
            })
        })
    }

    /// Checks the path against the current map and pose and replans if needed.
    /// On a planning failure the old path is dropped and the error returned.
    ///
    /// # Errors
    /// The [`PlanError`] of the replanning.
    pub fn update(
        &mut self,
        grid: &InflatedGrid,
        map_version: u64,
        pose: [f64; 3],
        goal: [f64; 3],
    ) -> Result<ReplanEvent, PlanError> {
        let event = match (&self.path, self.goal) {
            (None, _) => Some(ReplanEvent::Initial),
            (Some(_), Some(g)) if g != goal => Some(ReplanEvent::NewGoal),
            (Some(path), _) => {
                let changed = self.map_version != Some(map_version);
                if changed && Self::remaining_blocked(grid, path, [pose[0], pose[1]]) {
                    Some(ReplanEvent::Blocked)
                } else if changed && self.replan_on_map_change {
                    Some(ReplanEvent::MapChanged)
                } else if Self::nearest(path, [pose[0], pose[1]]).1 > self.deviation_tolerance {
                    Some(ReplanEvent::Deviated)
                } else {
                    None
                }
            }
        };
        self.map_version = Some(map_version);
        let Some(ev) = event else {
            return Ok(ReplanEvent::Kept);
        };
        self.goal = Some(goal);
        match plan(grid, pose, goal, &self.params) {
            Ok(p) => {
                self.path = Some(p);
                Ok(ev)
            }
            Err(e) => {
                self.path = None;
                Err(e)
            }
        }
    }
}
