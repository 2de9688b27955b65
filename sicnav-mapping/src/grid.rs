//! Occupancy grids: geometry of a grid ([`GridInfo`]), a log-odds occupancy
//! grid updated by ray casting ([`OccupancyGrid`]), and a rolling local window
//! that follows the robot ([`RollingWindow`]).
//!
//! # Log-odds update
//! Every cell holds `l = ln(p / (1 - p))` of its occupancy probability `p`
//! (0 = unknown, p = 0.5). A beam from the sensor at `s` to a hit at `h` adds
//! `l_free < 0` to every cell the beam crosses before `h` (Bresenham traversal)
//! and `l_occ > 0` to the cell of `h`; values are clamped to
//! `[l_min, l_max]` so that the map can change again. A beam longer than
//! `max_range` clears up to `max_range` and marks nothing.
//!
//! # Tracked humans
//! Points within `human_radius` of a tracked human are *not* obstacles: their
//! beams clear the cells along the ray **including** the end cell, so a person
//! who was mapped before being tracked fades out of the map, and a person who
//! is tracked never appears. Once the track is dropped, the same points are
//! ordinary hits again and the person appears (a parked bicycle, never
//! tracked, stays).

use crate::MappingError;

/// The geometry of a grid: size, resolution and the map-frame pose of cell
/// `(0, 0)`'s lower-left corner (`origin = [x, y, yaw]`, as in ROS
/// `map_server`; `yaw` must be 0 here, rotated maps are rejected).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridInfo {
    /// Number of columns (x).
    pub width: usize,
    /// Number of rows (y).
    pub height: usize,
    /// Cell size (m).
    pub resolution: f64,
    /// Map-frame position of the lower-left corner of cell (0, 0).
    pub origin: [f64; 2],
}

impl GridInfo {
    /// A grid of `width x height` cells.
    ///
    /// # Errors
    /// A non-positive or non-finite resolution, a zero size or a non-finite origin.
    pub fn new(
        width: usize,
        height: usize,
        resolution: f64,
        origin: [f64; 2],
    ) -> Result<Self, MappingError> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(MappingError::InvalidParameter(format!(
                "grid resolution must be a positive number, got {resolution}"
            )));
        }
        if width == 0 || height == 0 {
            return Err(MappingError::InvalidParameter(format!(
                "grid size must be positive, got {width} x {height}"
            )));
        }
        if !(origin[0].is_finite() && origin[1].is_finite()) {
            return Err(MappingError::InvalidParameter(
                "grid origin must be finite".into(),
            ));
        }
        Ok(Self {
            width,
            height,
            resolution,
            origin,
        })
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True for a grid without cells (never, for a validated grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of cell `(i, j)` (column, row).
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.width + i
    }

    /// Signed cell coordinates of a map point (may lie outside the grid).
    #[inline]
    pub fn cell_of(&self, p: [f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.resolution).floor() as i64,
            ((p[1] - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// The cell containing a map point, if it lies inside the grid.
    #[inline]
    pub fn cell_in(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (i, j) = self.cell_of(p);
        self.contains_cell(i, j).then_some((i as usize, j as usize))
    }

    /// True if signed cell coordinates lie inside the grid.
    #[inline]
    pub fn contains_cell(&self, i: i64, j: i64) -> bool {
        i >= 0 && j >= 0 && (i as usize) < self.width && (j as usize) < self.height
    }

    /// Map-frame centre of cell `(i, j)`.
    #[inline]
    pub fn center(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + (i as f64 + 0.5) * self.resolution,
            self.origin[1] + (j as f64 + 0.5) * self.resolution,
        ]
    }

    /// Map-frame extent `[x_min, y_min, x_max, y_max]`.
    pub fn bounds(&self) -> [f64; 4] {
        [
            self.origin[0],
            self.origin[1],
            self.origin[0] + self.width as f64 * self.resolution,
            self.origin[1] + self.height as f64 * self.resolution,
        ]
    }
}

/// The three-valued state of a cell, as used by planners and `map_server`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// Known free.
    Free,
    /// Known occupied.
    Occupied,
    /// Never observed (or undecided).
    Unknown,
}

/// Parameters of the log-odds update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogOddsParams {
    /// Added to a hit cell (default 0.85, p = 0.7).
    pub l_occ: f32,
    /// Added to a traversed cell (default -0.4, p = 0.4).
    pub l_free: f32,
    /// Lower clamp (default -2.0).
    pub l_min: f32,
    /// Upper clamp (default 3.5).
    pub l_max: f32,
    /// Probability at or above which a cell is occupied (default 0.65).
    pub occupied_thresh: f64,
    /// Probability at or below which a cell is free (default 0.196).
    pub free_thresh: f64,
    /// Beams are cut at this range (m, default 30).
    pub max_range: f64,
    /// Points within this distance of a tracked human are not obstacles (m, default 0.4).
    pub human_radius: f64,
}

impl Default for LogOddsParams {
    fn default() -> Self {
        Self {
            l_occ: 0.85,
            l_free: -0.4,
            l_min: -2.0,
            l_max: 3.5,
            occupied_thresh: 0.65,
            free_thresh: 0.196,
            max_range: 30.0,
            human_radius: 0.4,
        }
    }
}

impl LogOddsParams {
    /// Checks signs, clamps and thresholds.
    ///
    /// # Errors
    /// [`MappingError::InvalidParameter`] naming the parameter.
    pub fn validate(&self) -> Result<(), MappingError> {
        let bad = |m: &str| Err(MappingError::InvalidParameter(m.to_string()));
        if !(self.l_occ > 0.0) {
            return bad("l_occ must be positive");
        }
        if !(self.l_free < 0.0) {
            return bad("l_free must be negative");
        }
        if !(self.l_min < 0.0 && self.l_max > 0.0) {
            return bad("l_min must be negative and l_max positive");
        }
        if !(0.0 < self.free_thresh
            && self.free_thresh < self.occupied_thresh
            && self.occupied_thresh < 1.0)
        {
            return bad("thresholds must satisfy 0 < free_thresh < occupied_thresh < 1");
        }
        if !(self.max_range > 0.0) || !(self.human_radius >= 0.0) {
            return bad("max_range must be positive and human_radius non-negative");
        }
        Ok(())
    }
}

#[inline]
fn logit(p: f64) -> f32 {
    (p / (1.0 - p)).ln() as f32
}

/// A log-odds occupancy grid.
#[derive(Clone, Debug)]
pub struct OccupancyGrid {
    info: GridInfo,
    params: LogOddsParams,
    log_odds: Vec<f32>,
    occ_l: f32,
    free_l: f32,
    version: u64,
}

impl OccupancyGrid {
    /// An all-unknown grid.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn new(info: GridInfo, params: LogOddsParams) -> Result<Self, MappingError> {
        params.validate()?;
        Ok(Self {
            info,
            params,
            log_odds: vec![0.0; info.len()],
            occ_l: logit(params.occupied_thresh),
            free_l: logit(params.free_thresh),
            version: 0,
        })
    }

    /// A grid from three-valued cells (row-major, row 0 at the bottom): occupied
    /// cells get `l_max`, free cells `l_min`, unknown 0.
    ///
    /// # Errors
    /// Invalid parameters or a cell count that does not match `info`.
    pub fn from_states(
        info: GridInfo,
        params: LogOddsParams,
        states: &[CellState],
    ) -> Result<Self, MappingError> {
        if states.len() != info.len() {
            return Err(MappingError::InvalidParameter(format!(
                "{} cells given for a {} x {} grid",
                states.len(),
                info.width,
                info.height
            )));
        }
        let mut g = Self::new(info, params)?;
        for (l, s) in g.log_odds.iter_mut().zip(states) {
            *l = match s {
                CellState::Occupied => params.l_max,
                CellState::Free => params.l_min,
                CellState::Unknown => 0.0,
            };
        }
        Ok(g)
    }

    /// Grid geometry.
    pub fn info(&self) -> &GridInfo {
        &self.info
    }

    /// Update parameters.
    pub fn params(&self) -> &LogOddsParams {
        &self.params
    }

    /// Incremented by every change; planners compare it to decide on replanning.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Raw log-odds values (row-major).
    pub fn log_odds(&self) -> &[f32] {
        &self.log_odds
    }

    /// Occupancy probability of cell `(i, j)`.
    pub fn probability(&self, i: usize, j: usize) -> f64 {
        let l = self.log_odds[self.info.index(i, j)] as f64;
        1.0 - 1.0 / (1.0 + l.exp())
    }

    /// Three-valued state of linear cell `k`.
    #[inline]
    pub fn state_at(&self, k: usize) -> CellState {
        let l = self.log_odds[k];
        if l >= self.occ_l {
            CellState::Occupied
        } else if l <= self.free_l {
            CellState::Free
        } else {
            CellState::Unknown
        }
    }

    /// Three-valued state of cell `(i, j)`.
    pub fn state(&self, i: usize, j: usize) -> CellState {
        self.state_at(self.info.index(i, j))
    }

    /// All three-valued states (row-major).
    pub fn states(&self) -> Vec<CellState> {
        (0..self.info.len()).map(|k| self.state_at(k)).collect()
    }

    /// Occupied mask (row-major), the input of inflation and segment extraction.
    pub fn occupied_mask(&self) -> Vec<bool> {
        self.log_odds.iter().map(|&l| l >= self.occ_l).collect()
    }

    /// Unknown mask (row-major).
    pub fn unknown_mask(&self) -> Vec<bool> {
        self.log_odds
            .iter()
            .map(|&l| l < self.occ_l && l > self.free_l)
            .collect()
    }

    /// Sets cell `(i, j)` to a definite state (used by map loading and tests).
    pub fn set_state(&mut self, i: usize, j: usize, s: CellState) {
        let k = self.info.index(i, j);
        self.log_odds[k] = match s {
            CellState::Occupied => self.params.l_max,
            CellState::Free => self.params.l_min,
            CellState::Unknown => 0.0,
        };
        self.version += 1;
    }

    #[inline]
    fn add(&mut self, k: usize, dl: f32) {
        let l = &mut self.log_odds[k];
        *l = (*l + dl).clamp(self.params.l_min, self.params.l_max);
    }

    /// Integrates one beam from `sensor` to `end` (map frame). With `hit`,
    /// the end cell is marked occupied, otherwise it is cleared too.
    /// Beams are clipped to `max_range` (then nothing is marked) and to the grid.
    pub fn integrate_beam(&mut self, sensor: [f64; 2], end: [f64; 2], hit: bool) {
        if !(sensor.iter().chain(end.iter()).all(|v| v.is_finite())) {
            return;
        }
        let (dx, dy) = (end[0] - sensor[0], end[1] - sensor[1]);
        let range = dx.hypot(dy);
        let (end, hit) = if range > self.params.max_range {
            let s = self.params.max_range / range;
            ([sensor[0] + dx * s, sensor[1] + dy * s], false)
        } else {
            (end, hit)
        };
        let (i0, j0) = self.info.cell_of(sensor);
        let (i1, j1) = self.info.cell_of(end);
        let (l_free, l_occ) = (self.params.l_free, self.params.l_occ);
        let info = self.info;
        // Bresenham traversal of the cells from (i0, j0) to (i1, j1).
        let (di, dj) = ((i1 - i0).abs(), -(j1 - j0).abs());
        let (si, sj) = (if i0 < i1 { 1 } else { -1 }, if j0 < j1 { 1 } else { -1 });
        let (mut i, mut j, mut err) = (i0, j0, di + dj);
        loop {
            let last = i == i1 && j == j1;
            if info.contains_cell(i, j) {
                let k = info.index(i as usize, j as usize);
                if last && hit {
                    self.add(k, l_occ);
                } else {
                    self.add(k, l_free);
                }
            }
            if last {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dj {
                err += dj;
                i += si;
            }
            if e2 <= di {
                err += di;
                j += sj;
            }
        }
        self.version += 1;
    }

    /// Integrates a scan: `points` are beam end points in the map frame
    /// (a 2-D scan projected with the sensor pose, or a ground-removed cloud
    /// flattened to x, y), `sensor` the sensor position. Points within
    /// `human_radius` of a `tracked_humans` position clear their ray and end
    /// cell instead of marking it. Non-finite points are skipped.
    pub fn integrate_scan(
        &mut self,
        sensor: [f64; 2],
        points: &[[f64; 2]],
        tracked_humans: &[[f64; 2]],
    ) {
        let r2 = self.params.human_radius * self.params.human_radius;
        for &p in points {
            if !(p[0].is_finite() && p[1].is_finite()) {
                continue;
            }
            let on_human = tracked_humans.iter().any(|h| {
                let (dx, dy) = (p[0] - h[0], p[1] - h[1]);
                dx * dx + dy * dy <= r2
            });
            self.integrate_beam(sensor, p, !on_human);
        }
    }

    /// Integrates a 2-D laser scan given in the sensor frame: ranges at
    /// `angle_min + k * angle_increment`, sensor at map pose `[x, y, yaw]`.
    /// Non-finite or non-positive ranges are skipped; ranges beyond `max_range`
    /// clear up to `max_range`.
    pub fn integrate_laser(
        &mut self,
        pose: [f64; 3],
        angle_min: f64,
        angle_increment: f64,
        ranges: &[f64],
        tracked_humans: &[[f64; 2]],
    ) {
        let pts: Vec<[f64; 2]> = ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| r.is_finite() && **r > 0.0)
            .map(|(k, &r)| {
                let a = pose[2] + angle_min + k as f64 * angle_increment;
                [pose[0] + r * a.cos(), pose[1] + r * a.sin()]
            })
            .collect();
        self.integrate_scan([pose[0], pose[1]], &pts, tracked_humans);
    }

    /// Copies the overlapping cells of `other` (another grid with the same
    /// resolution and a cell-aligned origin) into this grid.
    pub fn copy_overlap_from(&mut self, other: &OccupancyGrid) {
        let res = self.info.resolution;
        let oi = ((other.info.origin[0] - self.info.origin[0]) / res).round() as i64;
        let oj = ((other.info.origin[1] - self.info.origin[1]) / res).round() as i64;
        for j in 0..other.info.height as i64 {
            for i in 0..other.info.width as i64 {
                let (ti, tj) = (i + oi, j + oj);
                if self.info.contains_cell(ti, tj) {
                    let k = self.info.index(ti as usize, tj as usize);
                    self.log_odds[k] = other.log_odds[other.info.index(i as usize, j as usize)];
                }
            }
        }
        self.version += 1;
    }
}

/// A local occupancy window of fixed size centred (to the cell) on the robot:
/// when the robot moves, the window shifts and keeps the overlapping cells;
/// cells entering the window start unknown.
#[derive(Clone, Debug)]
pub struct RollingWindow {
    grid: OccupancyGrid,
}

impl RollingWindow {
    /// A `size_m x size_m` window at `resolution`, centred on `center`.
    ///
    /// # Errors
    /// Invalid sizes or parameters.
    pub fn new(
        size_m: f64,
        resolution: f64,
        center: [f64; 2],
        params: LogOddsParams,
    ) -> Result<Self, MappingError> {
        if !(size_m.is_finite() && size_m > 0.0 && resolution > 0.0) {
            return Err(MappingError::InvalidParameter(
                "window size and resolution must be positive".into(),
            ));
        }
        let n = (size_m / resolution).round().max(1.0) as usize;
        let info = GridInfo::new(n, n, resolution, Self::origin_for(center, n, resolution))?;
        Ok(Self {
            grid: OccupancyGrid::new(info, params)?,
        })
    }

    fn origin_for(center: [f64; 2], n: usize, res: f64) -> [f64; 2] {
        let half = n as f64 * res / 2.0;
        [
            ((center[0] - half) / res).round() * res,
            ((center[1] - half) / res).round() * res,
        ]
    }

    /// Recentres the window on `center`, keeping the overlapping cells.
    pub fn recenter(&mut self, center: [f64; 2]) {
        let info = *self.grid.info();
        let origin = Self::origin_for(center, info.width, info.resolution);
        if origin == info.origin {
            return;
        }
        let mut fresh = OccupancyGrid {
            info: GridInfo { origin, ..info },
            params: self.grid.params,
            log_odds: vec![0.0; info.len()],
            occ_l: self.grid.occ_l,
            free_l: self.grid.free_l,
            version: self.grid.version,
        };
        fresh.copy_overlap_from(&self.grid);
        self.grid = fresh;
    }

    /// The window's grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Mutable access to the window's grid (for scan integration).
    pub fn grid_mut(&mut self) -> &mut OccupancyGrid {
        &mut self.grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> OccupancyGrid {
        let info = GridInfo::new(n, n, 0.1, [0.0, 0.0]).unwrap();
        OccupancyGrid::new(info, LogOddsParams::default()).unwrap()
    }

    #[test]
    fn beam_clears_ray_and_marks_hit() {
        let mut g = grid(50);
        for _ in 0..5 {
            g.integrate_beam([0.05, 0.05], [3.05, 1.05], true);
        }
        let (hi, hj) = g.info().cell_in([3.05, 1.05]).unwrap();
        assert_eq!(g.state(hi, hj), CellState::Occupied);
        let (mi, mj) = g.info().cell_in([1.55, 0.55]).unwrap();
        assert_eq!(g.state(mi, mj), CellState::Free);
        // A cell off the ray stays unknown.
        assert_eq!(g.state(10, 40), CellState::Unknown);
    }

    #[test]
    fn max_range_clears_without_hit() {
        let mut g = grid(100);
        let mut p = *g.params();
        p.max_range = 2.0;
        g.params = p;
        for _ in 0..5 {
            g.integrate_beam([0.05, 0.05], [9.05, 0.05], true);
        }
        let (i, j) = g.info().cell_in([9.05, 0.05]).unwrap();
        assert_eq!(g.state(i, j), CellState::Unknown);
        assert!(g.occupied_mask().iter().all(|o| !o));
    }

    #[test]
    fn log_odds_are_clamped_and_map_can_change() {
        let mut g = grid(20);
        for _ in 0..100 {
            g.integrate_beam([0.05, 0.05], [1.05, 0.05], true);
        }
        let k = g.info().index(10, 0);
        assert_eq!(g.log_odds()[k], g.params().l_max);
        // Beams now pass through: the cell becomes free after a few updates.
        for _ in 0..20 {
            g.integrate_beam([0.05, 0.05], [1.85, 0.05], true);
        }
        assert_eq!(g.state(10, 0), CellState::Free);
    }

    #[test]
    fn rolling_window_keeps_overlap() {
        let mut w = RollingWindow::new(4.0, 0.1, [0.0, 0.0], LogOddsParams::default()).unwrap();
        for _ in 0..5 {
            w.grid_mut().integrate_beam([0.0, 0.0], [1.0, 0.5], true);
        }
        w.recenter([1.0, 0.0]);
        let (i, j) = w.grid().info().cell_in([1.0, 0.5]).unwrap();
        assert_eq!(w.grid().state(i, j), CellState::Occupied);
        // A far recentre loses it.
        w.recenter([50.0, 0.0]);
        assert!(w.grid().occupied_mask().iter().all(|o| !o));
    }

    /// Ranges of a 360-beam laser at `pose` in a 10 m square room with a person
    /// (disc r = 0.25 at `person`) and a parked bicycle (segment) in it.
    fn laser(pose: [f64; 2], person: [f64; 2]) -> Vec<f64> {
        let segs: Vec<[[f64; 2]; 2]> = vec![
            [[-5.0, -5.0], [5.0, -5.0]],
            [[5.0, -5.0], [5.0, 5.0]],
            [[5.0, 5.0], [-5.0, 5.0]],
            [[-5.0, 5.0], [-5.0, -5.0]],
            [[-3.0, 2.0], [-1.2, 2.0]], // the bicycle
        ];
        (0..360)
            .map(|k| {
                let a = (k as f64).to_radians();
                let d = [a.cos(), a.sin()];
                let mut best = f64::INFINITY;
                for s in &segs {
                    let e = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
                    let den = d[0] * e[1] - d[1] * e[0];
                    if den.abs() < 1e-12 {
                        continue;
                    }
                    let w = [s[0][0] - pose[0], s[0][1] - pose[1]];
                    let t = (w[0] * e[1] - w[1] * e[0]) / den;
                    let u = (w[0] * d[1] - w[1] * d[0]) / den;
                    if t > 0.0 && (0.0..=1.0).contains(&u) {
                        best = best.min(t);
                    }
                }
                // Person disc.
                let w = [pose[0] - person[0], pose[1] - person[1]];
                let b = w[0] * d[0] + w[1] * d[1];
                let c = w[0] * w[0] + w[1] * w[1] - 0.25 * 0.25;
                let disc = b * b - c;
                if disc >= 0.0 {
                    let t = -b - disc.sqrt();
                    if t > 0.0 {
                        best = best.min(t);
                    }
                }
                best
            })
            .collect()
    }

    fn occupied_near(g: &OccupancyGrid, c: [f64; 2], r: f64) -> usize {
        let info = *g.info();
        (0..info.len())
            .filter(|&k| {
                let p = info.center(k % info.width, k / info.width);
                (p[0] - c[0]).hypot(p[1] - c[1]) <= r && g.state_at(k) == CellState::Occupied
            })
            .count()
    }

    #[test]
    fn tracked_person_is_filtered_bicycle_stays() {
        let info = GridInfo::new(120, 120, 0.1, [-6.0, -6.0]).unwrap();
        let mut g = OccupancyGrid::new(info, LogOddsParams::default()).unwrap();
        let person = [3.0, 0.0];
        let scan = laser([0.0, 0.0], person);
        let inc = 1f64.to_radians();
        for _ in 0..5 {
            g.integrate_laser([0.0, 0.0, 0.0], 0.0, inc, &scan, &[person]);
        }
        assert_eq!(
            occupied_near(&g, person, 0.4),
            0,
            "tracked person in the grid"
        );
        assert!(occupied_near(&g, [-2.0, 2.0], 0.3) > 0, "bicycle missing");
        assert!(occupied_near(&g, [5.0, -3.0], 0.2) > 0, "wall missing");
        // The track is dropped: the person becomes an obstacle.
        for _ in 0..5 {
            g.integrate_laser([0.0, 0.0, 0.0], 0.0, inc, &scan, &[]);
        }
        assert!(
            occupied_near(&g, person, 0.4) > 0,
            "untracked person not in the grid"
        );
        // Tracked again (e.g. starts walking): it fades out of the grid.
        for _ in 0..10 {
            g.integrate_laser([0.0, 0.0, 0.0], 0.0, inc, &scan, &[person]);
        }
        assert_eq!(
            occupied_near(&g, person, 0.4),
            0,
            "re-tracked person still in the grid"
        );
        assert!(occupied_near(&g, [-2.0, 2.0], 0.3) > 0, "bicycle lost");
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(GridInfo::new(10, 10, 0.0, [0.0, 0.0]).is_err());
        assert!(GridInfo::new(0, 10, 0.1, [0.0, 0.0]).is_err());
        let p = LogOddsParams {
            free_thresh: 0.7,
            ..Default::default()
        };
        assert!(p.validate().is_err());
    }
}
