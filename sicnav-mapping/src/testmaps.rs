//! Seeded synthetic maps for tests and benchmarks: a corridor with a bend,
//! rooms with doors, a cluttered campus-like plaza and a maze. Every map is
//! fully known (free or occupied), surrounded by a wall, and deterministic
//! for a given seed (a SplitMix64 generator, so the library needs no RNG crate).

use crate::grid::{CellState, GridInfo, LogOddsParams, OccupancyGrid};

/// A tiny deterministic generator (SplitMix64).
#[derive(Clone, Debug)]
pub struct SplitMix(u64);

impl SplitMix {
    /// Seeds the generator.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Uniform integer in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Draws obstacles into an occupied mask.
#[derive(Clone, Debug)]
pub struct MapBuilder {
    /// Geometry.
    pub info: GridInfo,
    /// Occupied mask (row-major).
    pub occ: Vec<bool>,
}

impl MapBuilder {
    /// An empty `w_m x h_m` map at `res`, origin (0, 0).
    pub fn new(w_m: f64, h_m: f64, res: f64) -> Self {
        let info = GridInfo::new(
            (w_m / res).round().max(1.0) as usize,
            (h_m / res).round().max(1.0) as usize,
            res,
            [0.0, 0.0],
        )
        .expect("valid test map geometry");
        Self {
            occ: vec![false; info.len()],
            info,
        }
    }

    /// Fills the axis-aligned box `[x0, x1] x [y0, y1]` (cells whose centre lies inside).
    pub fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) -> &mut Self {
        let (xa, xb) = (x0.min(x1), x0.max(x1));
        let (ya, yb) = (y0.min(y1), y0.max(y1));
        let r = self.info.resolution;
        let i0 = ((xa - self.info.origin[0]) / r - 0.5).ceil().max(0.0) as usize;
        let j0 = ((ya - self.info.origin[1]) / r - 0.5).ceil().max(0.0) as usize;
        let i1 = (((xb - self.info.origin[0]) / r - 0.5).floor()).min(self.info.width as f64 - 1.0);
        let j1 =
            (((yb - self.info.origin[1]) / r - 0.5).floor()).min(self.info.height as f64 - 1.0);
        if i1 < 0.0 || j1 < 0.0 {
            return self;
        }
        for j in j0..=j1 as usize {
            for i in i0..=i1 as usize {
                let k = self.info.index(i, j);
                self.occ[k] = true;
            }
        }
        self
    }

    /// Fills a disc.
    pub fn disc(&mut self, c: [f64; 2], radius: f64) -> &mut Self {
        let (ia, ja) = self.info.cell_of([c[0] - radius, c[1] - radius]);
        let (ib, jb) = self.info.cell_of([c[0] + radius, c[1] + radius]);
        let (w, h) = (self.info.width as i64 - 1, self.info.height as i64 - 1);
        if ib < 0 || jb < 0 || ia > w || ja > h {
            return self;
        }
        for j in ja.max(0) as usize..=jb.min(h) as usize {
            for i in ia.max(0) as usize..=ib.min(w) as usize {
                let p = self.info.center(i, j);
                if (p[0] - c[0]).hypot(p[1] - c[1]) <= radius {
                    let k = self.info.index(i, j);
                    self.occ[k] = true;
                }
            }
        }
        self
    }

    /// A wall of thickness `t` around the map's border.
    pub fn border(&mut self, t: f64) -> &mut Self {
        let [x0, y0, x1, y1] = self.info.bounds();
        self.rect(x0, y0, x1, y0 + t)
            .rect(x0, y1 - t, x1, y1)
            .rect(x0, y0, x0 + t, y1)
            .rect(x1 - t, y0, x1, y1)
    }

    /// Clears the box (doors).
    pub fn clear(&mut self, x0: f64, y0: f64, x1: f64, y1: f64) -> &mut Self {
        let mut tmp = MapBuilder {
            info: self.info,
            occ: vec![false; self.occ.len()],
        };
        tmp.rect(x0, y0, x1, y1);
        for (o, t) in self.occ.iter_mut().zip(&tmp.occ) {
            if *t {
                *o = false;
            }
        }
        self
    }

    /// The finished grid (occupied or free cells).
    pub fn build(&self) -> OccupancyGrid {
        let states: Vec<CellState> = self
            .occ
            .iter()
            .map(|&o| {
                if o {
                    CellState::Occupied
                } else {
                    CellState::Free
                }
            })
            .collect();
        OccupancyGrid::from_states(self.info, LogOddsParams::default(), &states)
            .expect("consistent test map")
    }
}

/// A `length`-long corridor of free width `width` along x, bending up at
/// 2/3 of its length, in a map of `length x length` metres.
pub fn corridor(length: f64, width: f64, res: f64) -> OccupancyGrid {
    let h = length;
    let mut b = MapBuilder::new(length, h, res);
    b.rect(0.0, 0.0, length, h);
    let t = 0.3;
    let xb = length * 2.0 / 3.0;
    // Horizontal leg at y in [1, 1 + width], vertical leg at x in [xb, xb + width].
    b.clear(t, 1.0, xb + width, 1.0 + width);
    b.clear(xb, 1.0, xb + width, h - t);
    b.build()
}

/// An `nx x ny` block of square rooms of side `room` (m), walls 0.2 m thick,
/// each inner wall with a door of width `door` at a seeded position.
pub fn rooms_with_doors(
    nx: usize,
    ny: usize,
    room: f64,
    door: f64,
    res: f64,
    seed: u64,
) -> OccupancyGrid {
    let t = 0.2;
    let (w, h) = (nx as f64 * room + t, ny as f64 * room + t);
    let mut b = MapBuilder::new(w, h, res);
    b.border(t);
    let mut rng = SplitMix::new(seed);
    for ix in 1..nx {
        let x = ix as f64 * room;
        b.rect(x, 0.0, x + t, h);
    }
    for iy in 1..ny {
        let y = iy as f64 * room;
        b.rect(0.0, y, w, y + t);
    }
    // Doors: each room opens to its right and upper neighbour.
    for ix in 0..nx {
        for iy in 0..ny {
            let (x0, y0) = (ix as f64 * room, iy as f64 * room);
            if ix + 1 < nx {
                let d = rng.uniform(t + 0.3, room - door - 0.3);
                b.clear(
                    x0 + room - 0.01,
                    y0 + d,
                    x0 + room + t + 0.01,
                    y0 + d + door,
                );
            }
            if iy + 1 < ny {
                let d = rng.uniform(t + 0.3, room - door - 0.3);
                b.clear(
                    x0 + d,
                    y0 + room - 0.01,
                    x0 + d + door,
                    y0 + room + t + 0.01,
                );
            }
        }
    }
    b.build()
}

/// A `size x size` campus-like plaza: a boundary wall, seeded round pillars,
/// benches (2 x 0.5 m), parked bicycles (1.8 x 0.1 m) and planters, keeping
/// 1.6 m between obstacles' centre boxes.
pub fn plaza(size: f64, res: f64, seed: u64, n_obstacles: usize) -> OccupancyGrid {
    let mut b = MapBuilder::new(size, size, res);
    b.border(0.3);
    let mut rng = SplitMix::new(seed);
    let mut placed: Vec<[f64; 3]> = Vec::new(); // x, y, extent
    let mut tries = 0;
    while placed.len() < n_obstacles && tries < n_obstacles * 50 {
        tries += 1;
        let kind = rng.below(4);
        let ext: f64 = match kind {
            0 => 0.4,
            1 => 1.0,
            2 => 0.9,
            _ => 1.2,
        };
        let x = rng.uniform(2.0, size - 2.0);
        let y = rng.uniform(2.0, size - 2.0);
        if placed
            .iter()
            .any(|p| (p[0] - x).abs().max((p[1] - y).abs()) < p[2] + ext + 1.6)
        {
            continue;
        }
        placed.push([x, y, ext]);
        match kind {
            0 => {
                b.disc([x, y], 0.4);
            }
            1 => {
                b.rect(x - 1.0, y - 0.25, x + 1.0, y + 0.25);
            }
            2 => {
                b.rect(x - 0.9, y - 0.05, x + 0.9, y + 0.05);
            }
            _ => {
                b.rect(x - 1.2, y - 1.2, x + 1.2, y + 1.2);
            }
        }
    }
    b.build()
}

/// A perfect maze (seeded depth-first search) of `n x n` passages of width
/// `passage` (m) with walls `wall` thick.
pub fn maze(n: usize, passage: f64, wall: f64, res: f64, seed: u64) -> OccupancyGrid {
    let pitch = passage + wall;
    let size = n as f64 * pitch + wall;
    let mut b = MapBuilder::new(size, size, res);
    b.rect(0.0, 0.0, size, size);
    let mut rng = SplitMix::new(seed);
    let mut visited = vec![false; n * n];
    let mut stack = vec![(0usize, 0usize)];
    visited[0] = true;
    let open_cell = |b: &mut MapBuilder, cx: usize, cy: usize| {
        let (x, y) = (wall + cx as f64 * pitch, wall + cy as f64 * pitch);
        b.clear(x, y, x + passage, y + passage);
    };
    open_cell(&mut b, 0, 0);
    while let Some(&(cx, cy)) = stack.last() {
        let mut nbrs = Vec::with_capacity(4);
        if cx > 0 && !visited[cy * n + cx - 1] {
            nbrs.push((cx - 1, cy));
        }
        if cx + 1 < n && !visited[cy * n + cx + 1] {
            nbrs.push((cx + 1, cy));
        }
        if cy > 0 && !visited[(cy - 1) * n + cx] {
            nbrs.push((cx, cy - 1));
        }
        if cy + 1 < n && !visited[(cy + 1) * n + cx] {
            nbrs.push((cx, cy + 1));
        }
        if nbrs.is_empty() {
            stack.pop();
            continue;
        }
        let (nx_, ny_) = nbrs[rng.below(nbrs.len())];
        visited[ny_ * n + nx_] = true;
        open_cell(&mut b, nx_, ny_);
        // Knock down the wall between the two cells.
        let (ax, ay) = (
            wall + cx.min(nx_) as f64 * pitch,
            wall + cy.min(ny_) as f64 * pitch,
        );
        if nx_ != cx {
            b.clear(ax, ay, ax + pitch + passage, ay + passage);
        } else {
            b.clear(ax, ay, ax + passage, ay + pitch + passage);
        }
        stack.push((nx_, ny_));
    }
    b.build()
}

/// Centre of maze passage cell `(cx, cy)` for [`maze`] with the same `passage` and `wall`.
pub fn maze_cell_center(cx: usize, cy: usize, passage: f64, wall: f64) -> [f64; 2] {
    let pitch = passage + wall;
    [
        wall + cx as f64 * pitch + passage / 2.0,
        wall + cy as f64 * pitch + passage / 2.0,
    ]
}

/// The four named test maps at a given size class: `(name, grid)`.
/// `large` selects the 100 m x 100 m versions used by the planner benchmark.
pub fn suite(res: f64, large: bool) -> Vec<(&'static str, OccupancyGrid)> {
    if large {
        vec![
            ("corridor", corridor(100.0, 2.0, res)),
            ("rooms", rooms_with_doors(10, 10, 10.0, 1.2, res, 7)),
            ("plaza", plaza(100.0, res, 11, 400)),
            ("maze", maze(20, 3.0, 2.0, res, 5)),
        ]
    } else {
        vec![
            ("corridor", corridor(24.0, 2.0, res)),
            ("rooms", rooms_with_doors(3, 3, 6.0, 1.2, res, 7)),
            ("plaza", plaza(24.0, res, 11, 25)),
            ("maze", maze(6, 2.5, 0.4, res, 5)),
        ]
    }
}

/// A benchmark case: a named map with a start and a goal pose far apart.
pub struct PlanCase {
    /// Map name.
    pub name: &'static str,
    /// The map.
    pub grid: OccupancyGrid,
    /// Start pose.
    pub start: [f64; 3],
    /// Goal pose.
    pub goal: [f64; 3],
}

/// The planner benchmark: the four maps at 100 m x 100 m (the maze 102 m),
/// start and goal in opposite corners.
pub fn plan_cases(res: f64) -> Vec<PlanCase> {
    use std::f64::consts::FRAC_PI_2;
    let (p, w) = (3.0, 2.0);
    let m0 = maze_cell_center(0, 0, p, w);
    let m1 = maze_cell_center(19, 19, p, w);
    let mut plaza_map = plaza(100.0, res, 11, 400);
    // Keep the corners clear for start and goal.
    for c in [[3.0, 3.0], [97.0, 97.0]] {
        let (i0, j0) = plaza_map.info().cell_of([c[0] - 1.5, c[1] - 1.5]);
        let n = (3.0 / res) as i64;
        for j in j0..j0 + n {
            for i in i0..i0 + n {
                plaza_map.set_state(i as usize, j as usize, CellState::Free);
            }
        }
    }
    vec![
        PlanCase {
            name: "corridor",
            grid: corridor(100.0, 2.0, res),
            start: [2.0, 2.0, 0.0],
            goal: [67.67, 97.0, FRAC_PI_2],
        },
        PlanCase {
            name: "rooms",
            grid: rooms_with_doors(10, 10, 10.0, 1.2, res, 7),
            start: [5.0, 5.0, 0.0],
            goal: [95.0, 95.0, FRAC_PI_2],
        },
        PlanCase {
            name: "plaza",
            grid: plaza_map,
            start: [3.0, 3.0, 0.0],
            goal: [97.0, 97.0, FRAC_PI_2],
        },
        PlanCase {
            name: "maze",
            grid: maze(20, p, w, res, 5),
            start: [m0[0], m0[1], 0.0],
            goal: [m1[0], m1[1], 0.0],
        },
    ]
}

/// A `size x size` window of an occupied mask with its lower-left corner at `corner`.
pub fn window(grid: &OccupancyGrid, corner: [f64; 2], size: f64) -> (GridInfo, Vec<bool>) {
    let info = grid.info();
    let n = (size / info.resolution).round() as usize;
    let (i0, j0) = info.cell_of(corner);
    let win = GridInfo::new(
        n,
        n,
        info.resolution,
        [
            info.origin[0] + i0 as f64 * info.resolution,
            info.origin[1] + j0 as f64 * info.resolution,
        ],
    )
    .expect("valid window");
    let occ = grid.occupied_mask();
    let mut out = vec![false; n * n];
    for j in 0..n as i64 {
        for i in 0..n as i64 {
            let (gi, gj) = (i0 + i, j0 + j);
            if info.contains_cell(gi, gj) {
                out[j as usize * n + i as usize] = occ[info.index(gi as usize, gj as usize)];
            }
        }
    }
    (win, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_are_deterministic_and_have_free_space() {
        for ((n, a), (_, b)) in suite(0.1, false).iter().zip(suite(0.1, false).iter()) {
            assert_eq!(a.states(), b.states(), "{n}");
            let occ = a.occupied_mask();
            let frac = occ.iter().filter(|&&o| o).count() as f64 / occ.len() as f64;
            assert!(frac > 0.02 && frac < 0.9, "{n}: occupied fraction {frac}");
        }
    }

    #[test]
    fn maze_cells_are_free() {
        let g = maze(5, 2.0, 0.4, 0.1, 3);
        for cx in 0..5 {
            for cy in 0..5 {
                let (i, j) = g
                    .info()
                    .cell_in(maze_cell_center(cx, cy, 2.0, 0.4))
                    .unwrap();
                assert_eq!(g.state(i, j), CellState::Free);
            }
        }
    }
}
