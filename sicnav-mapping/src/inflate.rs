//! Obstacle inflation by the robot radius, via an exact Euclidean distance
//! transform.
//!
//! # Maths
//! For every cell `c`, `d(c) = min over occupied cells o of |c - o|` (distance
//! between cell centres), computed exactly in `O(n)` by the separable
//! lower-envelope-of-parabolas algorithm of Felzenszwalb and Huttenlocher
//! (squared distances along columns, then along rows). A cell is *blocked* for a
//! circular robot of radius `r` when `d(c) <= r` (its centre is within the
//! robot's radius of an obstacle cell's centre), or, optionally, when it is
//! unknown. A robot whose centre lies in an unblocked cell keeps at least
//! `r - resolution / sqrt(2)` from every obstacle cell centre.

use crate::grid::{GridInfo, OccupancyGrid};

/// An inflated grid: which cells the robot's centre may occupy, and the
/// distance of every cell to the nearest obstacle.
#[derive(Clone, Debug)]
pub struct InflatedGrid {
    info: GridInfo,
    radius: f64,
    blocked: Vec<bool>,
    dist: Vec<f32>,
}

impl InflatedGrid {
    /// Inflates an occupied mask (row-major) by `radius` (m). `unknown` cells,
    /// if given, are blocked too (not inflated).
    pub fn from_mask(
        info: GridInfo,
        occupied: &[bool],
        unknown: Option<&[bool]>,
        radius: f64,
    ) -> Self {
        let res = info.resolution;
        let d2 = distance_transform_sq(info.width, info.height, occupied);
        let dist: Vec<f32> = d2.iter().map(|&v| (v.sqrt() * res) as f32).collect();
        let r = radius.max(0.0);
        // Compare squared cell distances to avoid rounding at the boundary.
        let rc2 = (r / res) * (r / res) + 1e-9;
        let blocked = d2
            .iter()
            .enumerate()
            .map(|(k, &v)| v <= rc2 || unknown.is_some_and(|u| u[k]))
            .collect();
        Self {
            info,
            radius: r,
            blocked,
            dist,
        }
    }

    /// Inflates an occupancy grid; unknown cells are blocked iff `unknown_is_obstacle`.
    pub fn from_grid(grid: &OccupancyGrid, radius: f64, unknown_is_obstacle: bool) -> Self {
        let occ = grid.occupied_mask();
        let unk = unknown_is_obstacle.then(|| grid.unknown_mask());
        Self::from_mask(*grid.info(), &occ, unk.as_deref(), radius)
    }

    /// Grid geometry.
    pub fn info(&self) -> &GridInfo {
        &self.info
    }

    /// Inflation radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Blocked mask (row-major).
    pub fn blocked_mask(&self) -> &[bool] {
        &self.blocked
    }

    /// True if cell `(i, j)` is blocked.
    #[inline]
    pub fn blocked(&self, i: usize, j: usize) -> bool {
        self.blocked[self.info.index(i, j)]
    }

    /// True if the robot centre may be at map point `p`: inside the grid and in an unblocked cell.
    #[inline]
    pub fn is_free(&self, p: [f64; 2]) -> bool {
        match self.info.cell_in(p) {
            Some((i, j)) => !self.blocked[self.info.index(i, j)],
            None => false,
        }
    }

    /// True if every cell the segment `a -> b` passes through is unblocked
    /// (exact grid traversal of Amanatides and Woo; at a cell corner both side
    /// cells are checked).
    pub fn segment_free(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let info = &self.info;
        let Some((mut i, mut j)) = info.cell_in(a) else {
            return false;
        };
        let Some((ie, je)) = info.cell_in(b) else {
            return false;
        };
        if self.blocked[info.index(i, j)] {
            return false;
        }
        let res = info.resolution;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let (si, sj) = (
            if dx > 0.0 { 1i64 } else { -1 },
            if dy > 0.0 { 1i64 } else { -1 },
        );
        let next_x = info.origin[0] + (i as f64 + if dx > 0.0 { 1.0 } else { 0.0 }) * res;
        let next_y = info.origin[1] + (j as f64 + if dy > 0.0 { 1.0 } else { 0.0 }) * res;
        let mut tx = if dx.abs() > 1e-15 {
            (next_x - a[0]) / dx
        } else {
            f64::INFINITY
        };
        let mut ty = if dy.abs() > 1e-15 {
            (next_y - a[1]) / dy
        } else {
            f64::INFINITY
        };
        let dtx = if dx.abs() > 1e-15 {
            res / dx.abs()
        } else {
            f64::INFINITY
        };
        let dty = if dy.abs() > 1e-15 {
            res / dy.abs()
        } else {
            f64::INFINITY
        };
        let free = |i: i64, j: i64| {
            info.contains_cell(i, j) && !self.blocked[info.index(i as usize, j as usize)]
        };
        let max_steps = info.width + info.height + 4;
        for _ in 0..max_steps {
            if i == ie && j == je {
                return true;
            }
            let (ci, cj) = (i as i64, j as i64);
            if (tx - ty).abs() < 1e-12 {
                // Through a corner: both side cells must be free.
                if !free(ci + si, cj) || !free(ci, cj + sj) {
                    return false;
                }
                tx += dtx;
                ty += dty;
                (i, j) = ((ci + si) as usize, (cj + sj) as usize);
            } else if tx < ty {
                tx += dtx;
                if !free(ci + si, cj) {
                    return false;
                }
                i = (ci + si) as usize;
            } else {
                ty += dty;
                if !free(ci, cj + sj) {
                    return false;
                }
                j = (cj + sj) as usize;
            }
            if tx.min(ty) > 1.0 + 1e-9 && !(i == ie && j == je) {
                // Numerical drift: finish on the end cell check.
                return free(ie as i64, je as i64);
            }
        }
        true
    }

    /// Distance (m) from the cell containing `p` to the nearest obstacle cell
    /// (0 outside the grid; `f32::INFINITY`-like large values without obstacles).
    #[inline]
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        match self.info.cell_in(p) {
            Some((i, j)) => self.dist[self.info.index(i, j)] as f64,
            None => 0.0,
        }
    }

    /// Distance field (m, row-major).
    pub fn distances(&self) -> &[f32] {
        &self.dist
    }

    /// Blocks one extra cell (e.g. a dynamic blockage found while following a path).
    pub fn block_cell(&mut self, i: usize, j: usize) {
        let k = self.info.index(i, j);
        self.blocked[k] = true;
    }
}

const INF: f64 = 1e20;

/// 1-D squared distance transform of `f` into `d` (Felzenszwalb–Huttenlocher).
fn dt1(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = -INF;
    z[1] = INF;
    for q in 1..n {
        if f[q] >= INF {
            continue;
        }
        loop {
            let p = v[k];
            if f[p] >= INF {
                // The envelope only holds an infinite parabola: replace it.
                v[k] = q;
                z[k] = -INF;
                z[k + 1] = INF;
                break;
            }
            let s =
                ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] {
                if k == 0 {
                    v[0] = q;
                    z[0] = -INF;
                    z[1] = INF;
                    break;
                }
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = INF;
                break;
            }
        }
    }
    let mut k = 0usize;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *dq = if f[p] >= INF {
            INF
        } else {
            let dd = q as f64 - p as f64;
            dd * dd + f[p]
        };
    }
}

/// Squared Euclidean distance (in cells) of every cell to the nearest `true` cell.
pub fn distance_transform_sq(width: usize, height: usize, occupied: &[bool]) -> Vec<f64> {
    let n = width.max(height);
    let mut f = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    let mut out: Vec<f64> = occupied
        .iter()
        .map(|&o| if o { 0.0 } else { INF })
        .collect();
    // Columns.
    for i in 0..width {
        for j in 0..height {
            f[j] = out[j * width + i];
        }
        dt1(&f[..height], &mut d[..height], &mut v, &mut z);
        for j in 0..height {
            out[j * width + i] = d[j];
        }
    }
    // Rows.
    for j in 0..height {
        let row = &mut out[j * width..(j + 1) * width];
        f[..width].copy_from_slice(row);
        dt1(&f[..width], &mut d[..width], &mut v, &mut z);
        row.copy_from_slice(&d[..width]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(width: usize, height: usize, occ: &[bool]) -> Vec<f64> {
        let mut out = vec![INF; occ.len()];
        for j in 0..height {
            for i in 0..width {
                for jj in 0..height {
                    for ii in 0..width {
                        if occ[jj * width + ii] {
                            let d = (i as f64 - ii as f64).powi(2) + (j as f64 - jj as f64).powi(2);
                            out[j * width + i] = out[j * width + i].min(d);
                        }
                    }
                }
            }
        }
        out
    }

    proptest! {
        #[test]
        fn edt_matches_brute_force(w in 1usize..12, h in 1usize..12, bits in proptest::collection::vec(0u8..10, 144)) {
            let occ: Vec<bool> = (0..w * h).map(|k| bits[k] == 0).collect();
            let a = distance_transform_sq(w, h, &occ);
            let b = brute(w, h, &occ);
            for (x, y) in a.iter().zip(&b) {
                if *y >= INF { prop_assert!(*x >= INF); } else { prop_assert!((x - y).abs() < 1e-9); }
            }
        }
    }

    #[test]
    fn inflation_blocks_within_radius() {
        let info = GridInfo::new(21, 21, 0.1, [0.0, 0.0]).unwrap();
        let mut occ = vec![false; info.len()];
        occ[info.index(10, 10)] = true;
        let g = InflatedGrid::from_mask(info, &occ, None, 0.25);
        assert!(g.blocked(10, 12)); // 0.2 m away
        assert!(!g.blocked(10, 13)); // 0.3 m away
        assert!(g.blocked(12, 11)); // sqrt(0.05) = 0.224 m
        assert!(!g.blocked(12, 12)); // 0.283 m
        assert!((g.clearance(info.center(10, 13)) - 0.3).abs() < 1e-6);
        assert!(!g.is_free([-1.0, 0.0]));
        assert!(g.segment_free(info.center(10, 14), info.center(15, 14)));
        assert!(!g.segment_free(info.center(5, 10), info.center(15, 10)));
        // Diagonal past the blocked disc's edge.
        assert!(!g.segment_free(info.center(8, 14), info.center(14, 8)));
        assert!(g.segment_free(info.center(3, 3), info.center(3, 3)));
    }
}
