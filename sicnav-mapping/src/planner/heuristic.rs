//! The obstacle-aware 2-D heuristic of hybrid A*, and a plain 2-D grid A*
//! (the reference that hybrid A* is tested against).
//!
//! # Dijkstra heuristic
//! The inflated grid is coarsened by an integer `factor`: a coarse cell is
//! free when **any** of its fine cells is free (optimistic, so narrow passages
//! stay open). Dijkstra from the goal's coarse cell over the 8-connected coarse
//! grid (step costs `c` and `sqrt(2) c`, `c` the coarse cell size) gives
//! `h2d(x, y)`, the obstacle-aware distance to the goal; unreachable cells
//! keep `+inf`, which proves that no path exists.

use crate::inflate::InflatedGrid;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Dijkstra distances to the goal on a coarsened copy of an inflated grid.
#[derive(Clone, Debug)]
pub struct DistanceHeuristic {
    factor: usize,
    cw: usize,
    ch: usize,
    cell: f64,
    origin: [f64; 2],
    dist: Vec<f32>,
}

/// Orders positive `f32` by their bit patterns.
#[inline]
fn key(d: f32) -> u32 {
    d.to_bits()
}

impl DistanceHeuristic {
    /// Runs Dijkstra from `goal` (map frame) with coarsening `factor >= 1`.
    pub fn new(grid: &InflatedGrid, goal: [f64; 2], factor: usize) -> Self {
        let info = grid.info();
        let f = factor.max(1);
        let (cw, ch) = (info.width.div_ceil(f), info.height.div_ceil(f));
        let mut free = vec![false; cw * ch];
        let blocked = grid.blocked_mask();
        for j in 0..info.height {
            let row = &blocked[j * info.width..(j + 1) * info.width];
            let cj = j / f;
            for (i, &b) in row.iter().enumerate() {
                if !b {
                    free[cj * cw + i / f] = true;
                }
            }
        }
        let cell = info.resolution * f as f64;
        let mut h = Self {
            factor: f,
            cw,
            ch,
            cell,
            origin: info.origin,
            dist: vec![f32::INFINITY; cw * ch],
        };
        let Some(g) = h.coarse(goal) else {
            return h;
        };
        if !free[g] {
            return h;
        }
        let diag = (cell * std::f64::consts::SQRT_2) as f32;
        let straight = cell as f32;
        let mut heap = BinaryHeap::with_capacity(4 * (cw + ch));
        h.dist[g] = 0.0;
        heap.push(Reverse((key(0.0), g as u32)));
        while let Some(Reverse((kd, k))) = heap.pop() {
            let k = k as usize;
            let d = f32::from_bits(kd);
            if d > h.dist[k] {
                continue;
            }
            let (i, j) = ((k % cw) as i64, (k / cw) as i64);
            for (di, dj, c) in [
                (1i64, 0i64, straight),
                (-1, 0, straight),
                (0, 1, straight),
                (0, -1, straight),
                (1, 1, diag),
                (1, -1, diag),
                (-1, 1, diag),
                (-1, -1, diag),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= cw as i64 || nj >= ch as i64 {
                    continue;
                }
                let n = nj as usize * cw + ni as usize;
                if !free[n] {
                    continue;
                }
                let nd = d + c;
                if nd < h.dist[n] {
                    h.dist[n] = nd;
                    heap.push(Reverse((key(nd), n as u32)));
                }
            }
        }
        h
    }

    fn coarse(&self, p: [f64; 2]) -> Option<usize> {
        let i = ((p[0] - self.origin[0]) / self.cell).floor();
        let j = ((p[1] - self.origin[1]) / self.cell).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.cw && (j as usize) < self.ch)
            .then(|| j as usize * self.cw + i as usize)
    }

    /// Obstacle-aware distance to the goal (m), `+inf` if unreachable or off the map.
    /// Reduced by one coarse diagonal so that it stays below the true distance
    /// despite the coarse cell's size.
    #[inline]
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        match self.coarse(p) {
            Some(k) => {
                let d = self.dist[k] as f64;
                (d - self.cell * std::f64::consts::SQRT_2).max(0.0)
                    + if d.is_finite() { 0.0 } else { f64::INFINITY }
            }
            None => f64::INFINITY,
        }
    }

    /// Coarsening factor.
    pub fn factor(&self) -> usize {
        self.factor
    }
}

/// A 2-D 8-connected grid A* on the inflated grid (no corner cutting):
/// the cells from start to goal and the path length (m), or `None`.
pub fn grid_astar(
    grid: &InflatedGrid,
    start: [f64; 2],
    goal: [f64; 2],
) -> Option<(Vec<(usize, usize)>, f64)> {
    let info = *grid.info();
    let s = info.cell_in(start)?;
    let g = info.cell_in(goal)?;
    if grid.blocked(s.0, s.1) || grid.blocked(g.0, g.1) {
        return None;
    }
    let w = info.width;
    let idx = |c: (usize, usize)| c.1 * w + c.0;
    let hfun = |k: usize| {
        let (dx, dy) = ((k % w) as f64 - g.0 as f64, (k / w) as f64 - g.1 as f64);
        let (a, b) = (dx.abs().max(dy.abs()), dx.abs().min(dy.abs()));
        ((a - b) + b * std::f64::consts::SQRT_2) as f32
    };
    let mut gcost = vec![f32::INFINITY; info.len()];
    let mut parent = vec![u32::MAX; info.len()];
    let mut heap = BinaryHeap::new();
    let (sk, gk) = (idx(s), idx(g));
    gcost[sk] = 0.0;
    heap.push(Reverse((key(hfun(sk)), sk as u32)));
    let blocked = grid.blocked_mask();
    while let Some(Reverse((_, k))) = heap.pop() {
        let k = k as usize;
        if k == gk {
            let mut cells = vec![(k % w, k / w)];
            let mut c = k;
            while parent[c] != u32::MAX {
                c = parent[c] as usize;
                cells.push((c % w, c / w));
            }
            cells.reverse();
            return Some((cells, gcost[gk] as f64 * info.resolution));
        }
        let (i, j) = ((k % w) as i64, (k / w) as i64);
        for (di, dj) in [
            (1i64, 0i64),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let (ni, nj) = (i + di, j + dj);
            if !info.contains_cell(ni, nj) {
                continue;
            }
            let n = nj as usize * w + ni as usize;
            if blocked[n] {
                continue;
            }
            if di != 0
                && dj != 0
                && (blocked[j as usize * w + ni as usize] || blocked[nj as usize * w + i as usize])
            {
                continue;
            }
            let c = if di != 0 && dj != 0 {
                std::f32::consts::SQRT_2
            } else {
                1.0
            };
            let ng = gcost[k] + c;
            if ng < gcost[n] {
                gcost[n] = ng;
                parent[n] = k as u32;
                heap.push(Reverse((key(ng + hfun(n)), n as u32)));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testmaps::MapBuilder;

    #[test]
    fn heuristic_detours_around_wall_and_detects_islands() {
        let mut b = MapBuilder::new(10.0, 10.0, 0.1);
        b.border(0.2).rect(5.0, 0.0, 5.2, 8.0);
        let g = crate::inflate::InflatedGrid::from_mask(b.info, &b.occ, None, 0.25);
        let h = DistanceHeuristic::new(&g, [8.0, 2.0], 2);
        let d = h.distance([2.0, 2.0]);
        // Must go over the wall's end at y = 8 + 0.25.
        let around = (3.1f64.hypot(6.3)) + (2.9f64.hypot(6.3));
        assert!(d > 8.0 && d < around * 1.1, "{d} vs {around}");
        let (_, l) = grid_astar(&g, [2.0, 2.0], [8.0, 2.0]).unwrap();
        assert!(l >= d, "grid A* {l} below heuristic {d}");
        // An enclosed goal.
        b.rect(7.0, 1.0, 9.0, 1.1)
            .rect(7.0, 3.0, 9.0, 3.1)
            .rect(7.0, 1.0, 7.1, 3.1)
            .rect(8.9, 1.0, 9.0, 3.1);
        let g = crate::inflate::InflatedGrid::from_mask(b.info, &b.occ, None, 0.25);
        let h = DistanceHeuristic::new(&g, [8.0, 2.0], 2);
        assert!(h.distance([2.0, 2.0]).is_infinite());
        assert!(grid_astar(&g, [2.0, 2.0], [8.0, 2.0]).is_none());
    }
}
