//! Obstacles as line segments: what ROS `costmap_converter` does for SICNav's
//! static-obstacle constraints.
//!
//! # Pipeline
//! 1. **Clusters**: 8-connected components of the occupied cells
//!    (breadth-first search, `O(cells)`); components smaller than
//!    `min_cluster_cells` are dropped as noise.
//! 2. **Thick parts** ([`crate::outline`]): the square opening of the occupied
//!    mask by [`thick_square_cells`] (`floor(2 tol / res) + 1` cells) marks the
//!    parts thicker than `2 line_tolerance`, too thick for one centre line with
//!    slack. A non-solid cluster's thick cells
//!    become a [`Shape::Region`]: crack contours (outer boundary and holes)
//!    simplified by Douglas–Peucker with `line_tolerance`. A thick straight wall
//!    is a quadrilateral (two faces, two end caps), a block with a corridor cut
//!    out its outer boundary plus the corridor's outline.
//! 3. **Thin parts**: the remaining surface cells (and cells on the grid's
//!    edge), grouped by chains at most `2 tol + res` apart, are shaped by a
//!    consensus line search and split-and-merge, the region form of
//!    Douglas–Peucker:
//!    - *consensus*: lines through pairs of sampled cells, scored by the most
//!      cells in a band of width `2 line_tolerance` anywhere within `2 tol +
//!      res` of the line (so a line along one face also counts the other face);
//!      the best is centred on the band and refitted, and its longest
//!      contiguous run of inliers becomes **one segment** (a thin straight wall,
//!      both faces, is one centre line);
//!    - *line test*: with mean `m` and principal direction `u` (largest
//!      eigenvector of the 2 x 2 covariance of `P`), if every point is within
//!      `line_tolerance` of the line `m + t u`, the piece becomes one segment
//!      from the smallest to the largest `t`, extended by half a cell at both ends;
//!    - *blob test*: otherwise, if the piece fills its convex hull (cell area
//!      `|P| r^2` over the hull area grown by half a cell, at least `fill_ratio`),
//!      the piece becomes its **convex hull** (`geo`), simplified by
//!      Douglas–Peucker on the closed ring (epsilon `line_tolerance`);
//!    - *split*: otherwise the piece is cut in two where it deviates most (or
//!      at the median of `t`) and both halves are processed again;
//!    - *merge*: collinear pieces whose joint points pass the line test are
//!      merged up to `2 (tol + res)` apart when the gap lies on occupied cells
//!      (a wall is cut by a crossing wall); *corner joins* extend non-parallel
//!      lines to their intersection over occupied cells (an L-shaped wall is two
//!      segments meeting at the corner); lines all of whose cells are within
//!      the tolerance of other shapes are dropped.
//! 4. **Coverage**: interior cells of thin parts are checked; any cell farther
//!    than `line_tolerance + res / 2` gets a closed patch (its crack contour).
//!    Compact convex blobs (solid clusters) are their hull polygon.
//! 5. **Selection** ([`select_segments`]): the `n_seg` segments nearest to the
//!    robot's planned corridor (a polyline), nearest first; unused slots are
//!    padded with a zero-length segment far from the corridor, and the active
//!    count is returned.
//!
//! # Guarantee
//! A cluster's shapes form a closed region: lines (degenerate polygons), hull
//! polygons and regions with their interiors. Every cell centre of the cluster,
//! surface and interior, lies within `line_tolerance + resolution / 2` of it
//! (0 inside), hence within `resolution + line_tolerance`: by construction
//! (lines cover their cells within the tolerance, hulls and regions contain
//! theirs, every other cell is checked or patched), and checked by the tests
//! with [`hausdorff`]'s `cells_to_shapes`. A hull is used only if its boundary
//! stays within `tol + res` of occupied cells.
//!
//! # Segment counts for the MPC
//! A thin straight wall is one segment, an L of thin walls two; a thick wall
//! four (two faces and two short end caps, so the region is closed; the far
//! face ranks behind the near one in [`select_segments`]); a region cut by the
//! grid's edge is closed along the edge (segments on the window's border, never
//! nearer to the robot than the obstacle's faces in front of them).

use crate::grid::GridInfo;
use crate::outline;
use crate::{MappingError, Segment};
use geo::{Area, ConvexHull, Coord, MultiPoint, Point, Polygon};
use rstar::RTree;

/// Parameters of segment extraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentParams {
    /// Largest distance of a cell centre from its segment (m, default 0.1).
    pub line_tolerance: f64,
    /// Smallest convex-hull fill ratio of a piece drawn as a polygon (default 0.6).
    pub fill_ratio: f64,
    /// Clusters with fewer cells are dropped (default 1: keep all).
    pub min_cluster_cells: usize,
    /// Non-solid clusters with more surface cells are cut into tiles (default 4000).
    pub max_piece_cells: usize,
    /// Side of those tiles (m, default 6).
    pub tile_size: f64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            line_tolerance: 0.1,
            fill_ratio: 0.6,
            min_cluster_cells: 1,
            max_piece_cells: 4000,
            tile_size: 6.0,
        }
    }
}

impl SegmentParams {
    /// Checks ranges.
    ///
    /// # Errors
    /// [`MappingError::InvalidParameter`].
    pub fn validate(&self) -> Result<(), MappingError> {
        if !(self.line_tolerance.is_finite() && self.line_tolerance > 0.0) {
            return Err(MappingError::InvalidParameter(
                "line_tolerance must be positive".into(),
            ));
        }
        if !(self.tile_size > 0.0 && self.tile_size.is_finite()) || self.max_piece_cells == 0 {
            return Err(MappingError::InvalidParameter(
                "tile_size and max_piece_cells must be positive".into(),
            ));
        }
        if !(self.fill_ratio > 0.0 && self.fill_ratio <= 1.0) {
            return Err(MappingError::InvalidParameter(
                "fill_ratio must lie in (0, 1]".into(),
            ));
        }
        Ok(())
    }
}

/// One shape of a cluster.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A line piece (a wall or a thin object).
    Line(Segment),
    /// A filled convex polygon (closed ring without the repeated first vertex).
    Polygon(Vec<[f64; 2]>),
    /// A closed region, the even-odd union of closed rings (no repeated first
    /// vertex; outer boundaries counter-clockwise, holes clockwise): the
    /// outline of a thick part (a thick wall becomes a thin quadrilateral, a
    /// block with a corridor cut out its outer boundary and the corridor's).
    /// A ring of two vertices is a single segment.
    Region(Vec<Vec<[f64; 2]>>),
}

impl Shape {
    /// The segments of this shape (one, or the polygon's edges).
    pub fn segments(&self) -> Vec<Segment> {
        match self {
            Shape::Line(s) => vec![*s],
            Shape::Polygon(v) => (0..v.len()).map(|k| [v[k], v[(k + 1) % v.len()]]).collect(),
            Shape::Region(rings) => rings
                .iter()
                .flat_map(|v| {
                    let n = if v.len() == 2 { 1 } else { v.len() };
                    (0..n).map(move |k| [v[k], v[(k + 1) % v.len()]])
                })
                .collect(),
        }
    }

    /// Distance from `p` to the shape (0 inside a polygon).
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        match self {
            Shape::Line(s) => point_segment_distance(p, *s),
            Shape::Polygon(v) => convex_distance(p, v),
            Shape::Region(rings) => region_distance(p, rings),
        }
    }
}

/// A cluster of occupied cells and its shapes.
#[derive(Clone, Debug)]
pub struct Cluster {
    /// Cell centres (map frame).
    pub cells: Vec<[f64; 2]>,
    /// Centres of the surface cells: occupied cells with a 4-neighbour that is
    /// not occupied (what a lidar sees). Non-solid clusters are shaped from these.
    pub surface: Vec<[f64; 2]>,
    /// Its shapes.
    pub shapes: Vec<Shape>,
}

impl Cluster {
    /// All segments of this cluster.
    pub fn segments(&self) -> Vec<Segment> {
        self.shapes.iter().flat_map(|s| s.segments()).collect()
    }
}

/// The obstacles of a grid.
#[derive(Clone, Debug, Default)]
pub struct Obstacles {
    /// Clusters with their shapes.
    pub clusters: Vec<Cluster>,
}

impl Obstacles {
    /// All segments, cluster by cluster.
    pub fn segments(&self) -> Vec<Segment> {
        self.clusters.iter().flat_map(|c| c.segments()).collect()
    }
}

/// Distance from a point to a segment.
pub fn point_segment_distance(p: [f64; 2], s: Segment) -> f64 {
    let [a, b] = s;
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
    (ex * ex + ey * ey).sqrt()
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Distance between two segments (0 if they cross).
pub fn segment_segment_distance(s: Segment, t: Segment) -> f64 {
    let d1 = cross(s[0], s[1], t[0]);
    let d2 = cross(s[0], s[1], t[1]);
    let d3 = cross(t[0], t[1], s[0]);
    let d4 = cross(t[0], t[1], s[1]);
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return 0.0;
    }
    point_segment_distance(s[0], t)
        .min(point_segment_distance(s[1], t))
        .min(point_segment_distance(t[0], s))
        .min(point_segment_distance(t[1], s))
}

fn point_in_convex(p: [f64; 2], v: &[[f64; 2]]) -> bool {
    if v.len() < 3 {
        return false;
    }
    let mut sign = 0.0;
    for k in 0..v.len() {
        let c = cross(v[k], v[(k + 1) % v.len()], p);
        if c.abs() < 1e-12 {
            continue;
        }
        if sign == 0.0 {
            sign = c.signum();
        } else if c.signum() != sign {
            return false;
        }
    }
    true
}

/// 8-connected components of the occupied cells, as lists of linear indices.
pub fn clusters(info: &GridInfo, occupied: &[bool]) -> Vec<Vec<usize>> {
    let (w, h) = (info.width, info.height);
    let mut label = vec![false; occupied.len()];
    let mut out = Vec::new();
    let wi = w as isize;
    let offs = [-wi - 1, -wi, -wi + 1, -1, 1, wi - 1, wi, wi + 1];
    for start in 0..occupied.len() {
        if !occupied[start] || label[start] {
            continue;
        }
        label[start] = true;
        let mut queue = vec![start];
        let mut head = 0;
        while head < queue.len() {
            let k = queue[head];
            head += 1;
            let (i, j) = (k % w, k / w);
            if i > 0 && j > 0 && i + 1 < w && j + 1 < h {
                for o in offs {
                    let n = (k as isize + o) as usize;
                    if occupied[n] && !label[n] {
                        label[n] = true;
                        queue.push(n);
                    }
                }
            } else {
                for dj in -1..=1i64 {
                    for di in -1..=1i64 {
                        let (ni, nj) = (i as i64 + di, j as i64 + dj);
                        if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                            continue;
                        }
                        let n = nj as usize * w + ni as usize;
                        if occupied[n] && !label[n] {
                            label[n] = true;
                            queue.push(n);
                        }
                    }
                }
            }
        }
        out.push(queue);
    }
    out
}

/// Principal axis of a point set: mean, unit direction, projections range, max perpendicular distance.
struct Axis {
    mean: [f64; 2],
    dir: [f64; 2],
    tmin: f64,
    tmax: f64,
    max_perp: f64,
}

fn principal_axis(pts: &[[f64; 2]]) -> Axis {
    let n = pts.len() as f64;
    let mut m = [0.0, 0.0];
    for p in pts {
        m[0] += p[0];
        m[1] += p[1];
    }
    m = [m[0] / n, m[1] / n];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Largest eigenvector of [[sxx, sxy], [sxy, syy]]: angle 0.5 atan2(2 sxy, sxx - syy).
    let a = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let dir = [a.cos(), a.sin()];
    let (mut tmin, mut tmax, mut max_perp) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for p in pts {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        let t = dx * dir[0] + dy * dir[1];
        tmin = tmin.min(t);
        tmax = tmax.max(t);
        max_perp = max_perp.max((dx * dir[1] - dy * dir[0]).abs());
    }
    Axis {
        mean: m,
        dir,
        tmin,
        tmax,
        max_perp,
    }
}

fn axis_segment(ax: &Axis, ext: f64) -> Segment {
    let p = |t: f64| [ax.mean[0] + t * ax.dir[0], ax.mean[1] + t * ax.dir[1]];
    [p(ax.tmin - ext), p(ax.tmax + ext)]
}

enum Piece {
    Line {
        seg: Segment,
        pts: Vec<[f64; 2]>,
    },
    Poly {
        ring: Vec<[f64; 2]>,
        pts: Vec<[f64; 2]>,
    },
    Region(Vec<Vec<[f64; 2]>>),
}

impl Piece {
    fn distance(&self, q: [f64; 2]) -> f64 {
        match self {
            Piece::Line { seg, .. } => point_segment_distance(q, *seg),
            Piece::Poly { ring, .. } => convex_distance(q, ring),
            Piece::Region(rings) => region_distance(q, rings),
        }
    }
}

fn convex_distance(q: [f64; 2], ring: &[[f64; 2]]) -> f64 {
    if point_in_convex(q, ring) {
        return 0.0;
    }
    let n = ring.len();
    (0..n)
        .map(|k| point_segment_distance(q, [ring[k], ring[(k + 1) % n]]))
        .fold(f64::INFINITY, f64::min)
}

fn region_distance(q: [f64; 2], rings: &[Vec<[f64; 2]>]) -> f64 {
    if outline::inside_rings(q, rings) {
        0.0
    } else {
        outline::rings_boundary_distance(q, rings)
    }
}

fn shape_pieces(pts: Vec<[f64; 2]>, res: f64, p: &SegmentParams, out: &mut Vec<Piece>) {
    let ax = principal_axis(&pts);
    if ax.max_perp <= p.line_tolerance + 1e-9 || pts.len() <= 1 {
        out.push(Piece::Line {
            seg: axis_segment(&ax, res / 2.0),
            pts,
        });
        return;
    }
    if pts.len() >= 3 {
        let (fill, hull) = fill_ratio(&pts, res);
        if fill >= p.fill_ratio {
            let mut full: Vec<[f64; 2]> = hull
                .exterior()
                .coords()
                .map(|c: &Coord| [c.x, c.y])
                .collect();
            if full.len() > 1 && full.first() == full.last() {
                full.pop();
            }
            // Douglas–Peucker on the closed hull keeps a subsequence of its
            // vertices (still convex) but may cut a corner: keep the hull if
            // the simplified ring would leave a cell farther than the tolerance outside.
            let ring = outline::simplify_ring(&full, p.line_tolerance);
            let ring = if ring.len() >= 3
                && pts
                    .iter()
                    .all(|q| convex_distance(*q, &ring) <= p.line_tolerance)
            {
                ring
            } else {
                full
            };
            out.push(Piece::Poly { ring, pts });
            return;
        }
    }
    // Split where the piece deviates most from its axis (the Douglas–Peucker
    // choice: an L splits at its corner), or at the median projection when that
    // point projects near an end (a U splits in the middle of its base).
    let perp =
        |q: &[f64; 2]| ((q[0] - ax.mean[0]) * ax.dir[1] - (q[1] - ax.mean[1]) * ax.dir[0]).abs();
    let far = pts
        .iter()
        .copied()
        .max_by(|a, b| perp(a).total_cmp(&perp(b)))
        .unwrap_or(pts[0]);
    let t_far = (far[0] - ax.mean[0]) * ax.dir[0] + (far[1] - ax.mean[1]) * ax.dir[1];
    let mut keyed: Vec<(f64, [f64; 2])> = pts
        .into_iter()
        .map(|q| {
            (
                (q[0] - ax.mean[0]) * ax.dir[0] + (q[1] - ax.mean[1]) * ax.dir[1],
                q,
            )
        })
        .collect();
    keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let span = ax.tmax - ax.tmin;
    let at_far = keyed.partition_point(|x| x.0 < t_far);
    let half = if t_far > ax.tmin + 0.15 * span
        && t_far < ax.tmax - 0.15 * span
        && at_far > 0
        && at_far < keyed.len()
    {
        at_far
    } else {
        keyed.len() / 2
    };
    let right: Vec<[f64; 2]> = keyed.split_off(half).into_iter().map(|x| x.1).collect();
    let left: Vec<[f64; 2]> = keyed.into_iter().map(|x| x.1).collect();
    // A half may fall apart into pieces (a U cut across): shape each connected part.
    let gap = 2.0 * res * std::f64::consts::SQRT_2 + 1e-9;
    for half in [left, right] {
        for group in point_groups(&half, gap) {
            shape_pieces(group, res, p, out);
        }
    }
}

/// Score of the line through `a` with unit direction `u`: the most points of
/// `pts` in a band of width `2 tol` parallel to the line, placed anywhere
/// within `2 tol + res` of it (a histogram of the offsets in half-cell bins
/// and a sliding window), so that a line along one face of a wall scores
/// both faces, as its centred band will hold them.
fn band_score(pts: &[[f64; 2]], a: [f64; 2], u: [f64; 2], tol: f64, res: f64) -> usize {
    const MAX_BINS: usize = 64;
    let reach = 2.0 * tol + res;
    let bw = (res / 2.0).max(2.0 * reach / MAX_BINS as f64);
    let nb = ((2.0 * reach / bw).ceil() as usize).clamp(1, MAX_BINS);
    let wb = ((2.0 * tol / bw + 1e-9).floor() as usize + 1).clamp(1, nb);
    let mut hist = [0usize; MAX_BINS];
    let inv = 1.0 / bw;
    let (top, c0) = (nb as f64, (reach - a[0] * u[1] + a[1] * u[0]) * inv);
    let (cx, cy) = (u[1] * inv, -u[0] * inv);
    for q in pts {
        // Bin coordinate of the offset shifted by `reach`.
        let b = q[0] * cx + q[1] * cy + c0;
        if b >= 0.0 && b < top {
            hist[b as usize] += 1;
        }
    }
    let mut win: usize = hist[..wb].iter().sum();
    let mut best = win;
    for k in wb..nb {
        win = win + hist[k] - hist[k - wb];
        best = best.max(win);
    }
    best
}

fn fill_ratio(pts: &[[f64; 2]], res: f64) -> (f64, Polygon<f64>) {
    let mp = MultiPoint::from(
        pts.iter()
            .map(|q| Point::new(q[0], q[1]))
            .collect::<Vec<_>>(),
    );
    let hull: Polygon<f64> = mp.convex_hull();
    let area = hull.unsigned_area();
    let perim: f64 = hull
        .exterior()
        .lines()
        .map(|l| (l.end.x - l.start.x).hypot(l.end.y - l.start.y))
        .sum();
    (
        pts.len() as f64 * res * res / (area + perim * res / 2.0 + res * res),
        hull,
    )
}

/// Shapes of one cluster: a single line or hull if it is one, else wall lines
/// found by a seeded consensus search (best band of half-width
/// `line_tolerance` among `HYPOTHESES` lines through two sampled cells, refined
/// by a principal-axis fit of its inliers, cut into contiguous runs), and the
/// remainder by split-and-merge.
fn shape_cluster(pts: Vec<[f64; 2]>, res: f64, p: &SegmentParams, out: &mut Vec<Piece>) {
    const HYPOTHESES: usize = 48;
    const SAMPLE: usize = 128;
    let min_run = 4usize;
    if pts.len() < 3 * min_run || principal_axis(&pts).max_perp <= p.line_tolerance + 1e-9 {
        shape_pieces(pts, res, p, out);
        return;
    }
    if fill_ratio(&pts, res).0 >= p.fill_ratio {
        shape_pieces(pts, res, p, out);
        return;
    }
    let mut rng = crate::testmaps::SplitMix::new(pts.len() as u64);
    let mut rest = pts;
    let gap = 2.0 * res * std::f64::consts::SQRT_2 + 1e-9;
    while rest.len() >= min_run {
        let stride = (rest.len() / SAMPLE).max(1);
        let sample: Vec<[f64; 2]> = rest.iter().step_by(stride).copied().collect();
        // Hypotheses scored on a quarter of the sample; the best few rescored on all of it.
        let coarse: Vec<[f64; 2]> = sample.iter().step_by(4).copied().collect();
        let mut scored: Vec<(usize, [f64; 2], [f64; 2])> = Vec::with_capacity(HYPOTHESES);
        for h in 0..HYPOTHESES {
            let a = rest[rng.below(rest.len())];
            // Half of the hypotheses pair `a` with a sampled cell at most 1.5 m
            // away (likely on the same wall, found by rejection sampling); the
            // others with any cell.
            let mut b = rest[rng.below(rest.len())];
            if h % 2 == 0 {
                let (lo, hi) = (16.0 * res * res, 1.5 * 1.5);
                for _ in 0..8 {
                    let q = sample[rng.below(sample.len())];
                    let d2 = (q[0] - a[0]) * (q[0] - a[0]) + (q[1] - a[1]) * (q[1] - a[1]);
                    if d2 >= lo && d2 <= hi {
                        b = q;
                        break;
                    }
                }
            }
            let d = (b[0] - a[0]).hypot(b[1] - a[1]);
            if d < 4.0 * res {
                continue;
            }
            let u = [(b[0] - a[0]) / d, (b[1] - a[1]) / d];
            scored.push((band_score(&coarse, a, u, p.line_tolerance, res), a, u));
        }
        scored.sort_by_key(|x| std::cmp::Reverse(x.0));
        let mut best: Option<([f64; 2], [f64; 2], usize)> = None;
        for &(_, a, u) in scored.iter().take(6) {
            let c = band_score(&sample, a, u, p.line_tolerance, res);
            if best.is_none_or(|bb| c > bb.2) {
                best = Some((a, u, c));
            }
        }
        let Some((mut a, mut u, _)) = best else { break };
        // Refine on the cells near the hypothesis: centre the band on the wall
        // (the window of width `2 tol` holding the most cells within `2 tol +
        // res` of the line, so that both faces of a wall up to `2 tol` thick
        // are inliers of one centre line; crossing walls add only a few cells
        // to every window), refit the direction to the band's cells by their
        // principal axis, three times.
        let reach = 2.0 * p.line_tolerance + res;
        let cand: Vec<[f64; 2]> = rest
            .iter()
            .copied()
            .filter(|q| ((q[0] - a[0]) * u[1] - (q[1] - a[1]) * u[0]).abs() <= 3.0 * reach)
            .collect();
        let mut offs: Vec<f64> = Vec::with_capacity(cand.len());
        let mut inl: Vec<[f64; 2]> = Vec::with_capacity(cand.len());
        for round in 0..3 {
            let offset = |q: &[f64; 2]| (q[0] - a[0]) * u[1] - (q[1] - a[1]) * u[0];
            offs.clear();
            offs.extend(cand.iter().map(offset).filter(|o| o.abs() <= reach));
            offs.sort_unstable_by(f64::total_cmp);
            let (mut best_n, mut centre, mut e) = (0usize, 0.0, 0usize);
            for s0 in 0..offs.len() {
                e = e.max(s0);
                while e + 1 < offs.len() && offs[e + 1] - offs[s0] <= 2.0 * p.line_tolerance + 1e-9
                {
                    e += 1;
                }
                if e + 1 - s0 > best_n {
                    best_n = e + 1 - s0;
                    centre = 0.5 * (offs[s0] + offs[e]);
                }
            }
            a = [a[0] + centre * u[1], a[1] - centre * u[0]];
            if round == 2 {
                break;
            }
            let offset = |q: &[f64; 2]| (q[0] - a[0]) * u[1] - (q[1] - a[1]) * u[0];
            inl.clear();
            inl.extend(
                cand.iter()
                    .copied()
                    .filter(|q| offset(q).abs() <= p.line_tolerance + 1e-9),
            );
            if inl.len() >= 2 {
                let ax = principal_axis(&inl);
                a = ax.mean;
                u = ax.dir;
            }
        }
        // Longest contiguous run of inliers (indices into `rest`) along the line.
        let mut keyed: Vec<(f64, u32)> = rest
            .iter()
            .enumerate()
            .filter(|(_, q)| {
                ((q[0] - a[0]) * u[1] - (q[1] - a[1]) * u[0]).abs() <= p.line_tolerance + 1e-9
            })
            .map(|(k, q)| ((q[0] - a[0]) * u[0] + (q[1] - a[1]) * u[1], k as u32))
            .collect();
        keyed.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
        let (mut bs, mut be, mut s0) = (0usize, 0usize, 0usize);
        for k in 1..=keyed.len() {
            if k == keyed.len() || keyed[k].0 - keyed[k - 1].0 > gap {
                if k - s0 > be - bs {
                    (bs, be) = (s0, k);
                }
                s0 = k;
            }
        }
        if be - bs < min_run {
            break;
        }
        let run: Vec<[f64; 2]> = keyed[bs..be].iter().map(|x| rest[x.1 as usize]).collect();
        // Every run cell is within `tol` of the line: one segment over the run.
        let at = |t: f64| [a[0] + t * u[0], a[1] + t * u[1]];
        let seg = [at(keyed[bs].0 - res / 2.0), at(keyed[be - 1].0 + res / 2.0)];
        // Remove the run's cells from the rest.
        let mut taken = vec![false; rest.len()];
        for x in &keyed[bs..be] {
            taken[x.1 as usize] = true;
        }
        let mut k = 0;
        rest.retain(|_| {
            k += 1;
            !taken[k - 1]
        });
        out.push(Piece::Line { seg, pts: run });
    }
    if !rest.is_empty() {
        // Leftovers: small fragments near junctions; split-and-merge them,
        // grouped by connectivity so that distant crumbs do not form one piece.
        for group in point_groups(&rest, gap) {
            shape_pieces(group, res, p, out);
        }
    }
}

/// Groups points whose chains of neighbours are within `gap` (points are
/// cell centres: a hash of their cells, neighbours searched in the cells
/// within `gap`).
fn point_groups(pts: &[[f64; 2]], gap: f64) -> Vec<Vec<[f64; 2]>> {
    if pts.is_empty() {
        return Vec::new();
    }
    let cell = gap;
    let key = |q: &[f64; 2]| ((q[0] / cell).floor() as i64, (q[1] / cell).floor() as i64);
    let mut map: rustc_hash::FxHashMap<(i64, i64), Vec<u32>> = Default::default();
    for (k, q) in pts.iter().enumerate() {
        map.entry(key(q)).or_default().push(k as u32);
    }
    let g2 = gap * gap;
    let mut seen = vec![false; pts.len()];
    let mut groups = Vec::new();
    let mut stack = Vec::new();
    for s in 0..pts.len() {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        stack.push(s);
        let mut g = Vec::new();
        while let Some(k) = stack.pop() {
            let q = pts[k];
            g.push(q);
            let (ci, cj) = key(&q);
            for dj in -1..=1 {
                for di in -1..=1 {
                    if let Some(v) = map.get(&(ci + di, cj + dj)) {
                        for &n in v {
                            let n = n as usize;
                            if !seen[n] {
                                let (dx, dy) = (pts[n][0] - q[0], pts[n][1] - q[1]);
                                if dx * dx + dy * dy <= g2 {
                                    seen[n] = true;
                                    stack.push(n);
                                }
                            }
                        }
                    }
                }
            }
        }
        groups.push(g);
    }
    groups
}

/// Merges collinear line pieces of a cluster up to a junction's width apart (a
/// wall crossing a wall cuts its faces); beyond two diagonal cells the gap
/// between their nearest ends must lie on occupied cells (`on_cells`), so no
/// merged line bridges free space.
fn merge_lines(
    pieces: &mut Vec<Piece>,
    res: f64,
    p: &SegmentParams,
    on_cells: &dyn Fn([f64; 2], [f64; 2]) -> bool,
) {
    let near = 2.0 * res * std::f64::consts::SQRT_2 + 1e-9;
    let gap = 2.0 * (p.line_tolerance + res) + 1e-9;
    let bridged = |sa: &Segment, sb: &Segment| {
        let d = segment_segment_distance(*sa, *sb);
        if d <= near {
            return true;
        }
        if d > gap {
            return false;
        }
        let mut best = (f64::INFINITY, sa[0], sb[0]);
        for ea in sa {
            for eb in sb {
                let l = (ea[0] - eb[0]).hypot(ea[1] - eb[1]);
                if l < best.0 {
                    best = (l, *ea, *eb);
                }
            }
        }
        on_cells(best.1, best.2)
    };
    let mut a = 0;
    while a < pieces.len() {
        let mut b = a + 1;
        while b < pieces.len() {
            let merged = match (&pieces[a], &pieces[b]) {
                (Piece::Line { seg: sa, pts: pa }, Piece::Line { seg: sb, pts: pb })
                    if bridged(sa, sb) =>
                {
                    let mut joint = pa.clone();
                    joint.extend_from_slice(pb);
                    let ax = principal_axis(&joint);
                    let tol = p.line_tolerance + 1e-9;
                    if ax.max_perp <= tol {
                        Some(Piece::Line {
                            seg: axis_segment(&ax, res / 2.0),
                            pts: joint,
                        })
                    } else if parallel(sa, sb, 5f64.to_radians()) {
                        // The halves of a wall cut by a crossing wall also hold some of
                        // its cells: fit without the cells within the tolerance of
                        // another line (they stay covered by it; the coverage check
                        // of every thin cell confirms).
                        let others: Vec<Segment> = pieces
                            .iter()
                            .enumerate()
                            .filter(|&(k, _)| k != a && k != b)
                            .filter_map(|(_, pc)| match pc {
                                Piece::Line { seg, .. } => Some(*seg),
                                _ => None,
                            })
                            .collect();
                        joint.retain(|q| {
                            !others
                                .iter()
                                .any(|o| point_segment_distance(*q, *o) <= p.line_tolerance)
                        });
                        (joint.len() >= 2)
                            .then(|| principal_axis(&joint))
                            .filter(|ax| {
                                ax.max_perp <= tol
                                    && parallel(sa, &axis_segment(ax, 0.0), 5f64.to_radians())
                            })
                            .map(|ax| Piece::Line {
                                seg: axis_segment(&ax, res / 2.0),
                                pts: joint,
                            })
                    } else {
                        None
                    }
                }
                _ => None,
            };
            if let Some(m) = merged {
                pieces[a] = m;
                pieces.swap_remove(b);
                b = a + 1; // the grown piece may now join earlier candidates
            } else {
                b += 1;
            }
        }
        a += 1;
    }
}

/// Whether two segments' directions are within `angle` (rad) of each other.
fn parallel(a: &Segment, b: &Segment, angle: f64) -> bool {
    let (ux, uy) = (a[1][0] - a[0][0], a[1][1] - a[0][1]);
    let (vx, vy) = (b[1][0] - b[0][0], b[1][1] - b[0][1]);
    let (la, lb) = (ux.hypot(uy), vx.hypot(vy));
    la > 0.0 && lb > 0.0 && (ux * vy - uy * vx).abs() <= angle.sin() * la * lb
}

/// Splits a large point set into square tiles of side `tile` (m), each
/// regrouped by connectivity, so that the line search stays local.
fn tiles(pts: Vec<[f64; 2]>, tile: f64, gap: f64) -> Vec<Vec<[f64; 2]>> {
    let mut map: rustc_hash::FxHashMap<(i64, i64), Vec<[f64; 2]>> = Default::default();
    for q in pts {
        map.entry(((q[0] / tile).floor() as i64, (q[1] / tile).floor() as i64))
            .or_default()
            .push(q);
    }
    let mut keys: Vec<(i64, i64)> = map.keys().copied().collect();
    keys.sort_unstable();
    keys.into_iter()
        .flat_map(|k| point_groups(&map[&k], gap))
        .collect()
}

/// Side (cells) of the square whose opening marks the thick parts: the
/// smallest axis-aligned wall thickness `n res` above `2 line_tolerance`.
/// Thinner walls have their cell centres within `tol - res / 2` of the centre
/// line (half a cell of slack for the fit); at exactly `2 tol + res` the
/// outer rows would sit on the band's edge, where any tilt of the fitted line
/// splits the wall into face lines.
pub fn thick_square_cells(res: f64, line_tolerance: f64) -> usize {
    (2.0 * line_tolerance / res + 1e-9).floor().max(0.0) as usize + 1
}

/// Extracts the obstacles of an occupied mask (row-major, `info`'s geometry).
///
/// Every cluster's shapes form a closed region (lines count as degenerate
/// polygons, hull polygons and [`Shape::Region`]s as their interiors) that
/// holds every cell centre of the cluster within `line_tolerance +
/// resolution / 2` (0 inside). Per cluster:
/// 1. a *solid* blob (fills its convex hull, no surface cell deep inside the
///    hull) is its hull polygon;
/// 2. otherwise its *thick* cells (the square opening by
///    [`thick_square_cells`], see [`outline`]) become a [`Shape::Region`]: their
///    crack contours simplified by Douglas–Peucker with `line_tolerance`
///    (outer boundary plus holes; a thick straight wall is a quadrilateral,
///    its two faces and two end caps);
/// 3. the remaining cells not already within the bound of that region are thin
///    parts: their surface cells become lines (consensus line search and
///    split-and-merge, collinear pieces merged across junctions, corners
///    joined, redundant crumbs dropped); a thin straight wall is one segment;
/// 4. the interior cells of the thin parts are checked (neighbour's shape
///    first, then all shapes); any cell still outside the bound gets a small
///    closed patch (the crack contour of the uncovered cells), so the bound
///    holds by construction.
///
/// # Errors
/// Invalid parameters or a mask of the wrong size.
pub fn extract(
    info: &GridInfo,
    occupied: &[bool],
    params: &SegmentParams,
) -> Result<Obstacles, MappingError> {
    params.validate()?;
    if occupied.len() != info.len() {
        return Err(MappingError::InvalidParameter(format!(
            "mask has {} cells, grid {}",
            occupied.len(),
            info.len()
        )));
    }
    let res = info.resolution;
    let tol = params.line_tolerance;
    let bound = tol + res / 2.0;
    let (w, h) = (info.width, info.height);
    let comps = clusters(info, occupied);
    // Thick parts and their outlines, by cluster.
    let thick = outline::square_opening(w, h, occupied, thick_square_cells(res, tol));
    let any_thick = thick.iter().any(|&t| t);
    let mut thick_rings: Vec<Vec<Vec<[f64; 2]>>> = vec![Vec::new(); comps.len()];
    if any_thick {
        let mut label = vec![u32::MAX; occupied.len()];
        for (ci, comp) in comps.iter().enumerate() {
            for &k in comp {
                label[k] = ci as u32;
            }
        }
        for r in outline::trace_rings(w, h, &thick) {
            let ring = lattice_to_map(info, &r.corners, [0, 0]);
            thick_rings[label[r.cell] as usize].push(outline::simplify_ring(&ring, tol));
        }
    }
    // A cell within `bound` of the thick region lies within `2 tol + res` of a
    // thick cell (the simplified rings are within `tol` of the thick cells).
    let reach = ((2.0 * tol + res) / res).ceil() as usize;
    let near_thick = |k: usize| {
        let (i, j) = (k % w, k / w);
        let (i0, i1) = (i.saturating_sub(reach), (i + reach).min(w - 1));
        (j.saturating_sub(reach)..=(j + reach).min(h - 1))
            .any(|y| thick[y * w + i0..=y * w + i1].iter().any(|&t| t))
    };
    let mut owner: Vec<u32> = Vec::new(); // allocated when first needed
    let on_cells = |a: [f64; 2], b: [f64; 2]| hull_on_cells(info, occupied, &[a, b], tol);
    let mut out = Obstacles::default();
    for (ci, comp) in comps.into_iter().enumerate() {
        if comp.len() < params.min_cluster_cells {
            continue;
        }
        // Surface: a 4-neighbour is free. Beyond the grid's edge counts as
        // occupied, so a window cutting through a solid block creates no
        // surface there; the outline (also cells on the grid's edge) bounds
        // the cluster's convex hull.
        let is_surface = |k: usize| {
            let (i, j) = (k % w, k / w);
            (i > 0 && !occupied[k - 1])
                || (i + 1 < w && !occupied[k + 1])
                || (j > 0 && !occupied[k - w])
                || (j + 1 < h && !occupied[k + w])
        };
        let on_edge = |k: usize| {
            let (i, j) = (k % w, k / w);
            i == 0 || j == 0 || i + 1 == w || j + 1 == h
        };
        let cells: Vec<[f64; 2]> = comp.iter().map(|&k| info.center(k % w, k / w)).collect();
        let surface: Vec<[f64; 2]> = comp
            .iter()
            .filter(|&&k| is_surface(k))
            .map(|&k| info.center(k % w, k / w))
            .collect();
        let mut pieces = Vec::new();
        // Solid: a compact blob that fills its convex hull, with every surface
        // cell near the hull's boundary (no holes, no deep bays). Large clusters
        // are never solid: their walls become lines.
        let solid = cells.len() >= 3 && cells.len() <= 4 * params.max_piece_cells && {
            // The hull of the outline cells is the hull of all cells.
            let outline: Vec<[f64; 2]> = comp
                .iter()
                .filter(|&&k| is_surface(k) || on_edge(k))
                .map(|&k| info.center(k % w, k / w))
                .collect();
            let (hull_fill, hull) = fill_ratio(&outline, res);
            let fill = hull_fill * cells.len() as f64 / outline.len().max(1) as f64;
            let ring: Vec<[f64; 2]> = hull.exterior().coords().map(|c| [c.x, c.y]).collect();
            fill >= params.fill_ratio
                && surface.iter().all(|q| {
                    ring.windows(2)
                        .map(|w| point_segment_distance(*q, [w[0], w[1]]))
                        .fold(f64::INFINITY, f64::min)
                        <= params.line_tolerance + res
                })
                && hull_on_cells(info, occupied, &ring, params.line_tolerance + res)
        };
        if solid {
            // The hull holds every cell.
            shape_cluster(cells.clone(), res, params, &mut pieces);
            merge_lines(&mut pieces, res, params, &on_cells);
        } else {
            // The thin rest: cells neither thick nor within the bound of the thick region.
            // Its lines are fitted to its surface cells and its cells on the grid's
            // edge (a thin wall along the edge is one line, not its inner face).
            let rings = std::mem::take(&mut thick_rings[ci]);
            let mut thin: Vec<usize> = Vec::with_capacity(comp.len());
            if rings.is_empty() {
                thin.extend_from_slice(&comp);
            } else {
                for &k in &comp {
                    if thick[k] {
                        continue;
                    }
                    if near_thick(k) && region_distance(info.center(k % w, k / w), &rings) <= bound
                    {
                        continue;
                    }
                    thin.push(k);
                }
                pieces.push(Piece::Region(rings));
            }
            let (src, inner): (Vec<usize>, Vec<usize>) =
                thin.iter().partition(|&&k| is_surface(k) || on_edge(k));
            let (source, inner) = if src.is_empty() {
                (inner, Vec::new())
            } else {
                (src, inner)
            };
            let source_cells = source;
            let source: Vec<[f64; 2]> = source_cells
                .iter()
                .map(|&k| info.center(k % w, k / w))
                .collect();
            let first_line = pieces.len();
            // Source cells in groups (chains of cells at most `2 tol + res` apart:
            // the two faces of a thin wall stay together, parts of the thin rest
            // separated by a thick part do not form one line).
            let group_gap = 2.0 * params.line_tolerance + res + 1e-9;
            if source.is_empty() {
                // Nothing thin: the thick region is the whole cluster.
            } else if source.len() <= params.max_piece_cells {
                for group in point_groups(&source, group_gap) {
                    shape_cluster(group, res, params, &mut pieces);
                }
            } else {
                // Large clusters (a building's walls): tiles, then merging across tiles.
                for part in tiles(source, params.tile_size, group_gap) {
                    shape_cluster(part, res, params, &mut pieces);
                }
            }
            merge_lines(&mut pieces, res, params, &on_cells);
            join_corners(&mut pieces[first_line..], res, params, &on_cells);
            drop_redundant(&mut pieces, first_line, params);
            cover_thin(
                info,
                &comp,
                &thick,
                (&source_cells, &inner),
                bound,
                &mut owner,
                &mut pieces,
            );
        }
        let shapes = pieces
            .into_iter()
            .map(|pc| match pc {
                Piece::Line { seg, .. } => Shape::Line(seg),
                Piece::Poly { ring, .. } => Shape::Polygon(ring),
                Piece::Region(rings) => Shape::Region(rings),
            })
            .collect();
        out.clusters.push(Cluster {
            cells,
            surface,
            shapes,
        });
    }
    Ok(out)
}

/// Whether every point of the polyline `ring` (sampled every half cell)
/// lies within `reach` of an occupied cell centre: a hull that bridges a bay
/// of free space (a blob cut by the grid's edge) fails.
fn hull_on_cells(info: &GridInfo, occupied: &[bool], ring: &[[f64; 2]], reach: f64) -> bool {
    let res = info.resolution;
    let r = (reach / res).ceil() as i64;
    let near = |q: [f64; 2]| {
        let (ci, cj) = info.cell_of(q);
        for j in cj - r..=cj + r {
            for i in ci - r..=ci + r {
                if info.contains_cell(i, j) && occupied[info.index(i as usize, j as usize)] {
                    let c = info.center(i as usize, j as usize);
                    if (c[0] - q[0]).hypot(c[1] - q[1]) <= reach {
                        return true;
                    }
                }
            }
        }
        false
    };
    ring.windows(2).all(|w| {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        let n = (len / (res / 2.0)).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            near([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ])
        })
    })
}

/// Map coordinates of cell-corner lattice points (offset by `off` cells).
fn lattice_to_map(info: &GridInfo, corners: &[(i32, i32)], off: [usize; 2]) -> Vec<[f64; 2]> {
    corners
        .iter()
        .map(|&(i, j)| {
            [
                info.origin[0] + (i as f64 + off[0] as f64) * info.resolution,
                info.origin[1] + (j as f64 + off[1] as f64) * info.resolution,
            ]
        })
        .collect()
}

/// Checks that the cells of a cluster's thin parts (the interior cells `inner`
/// and the `source` cells the lines were fitted to) are within `bound` of its
/// pieces (a source cell: the piece that took it; else the piece owning a
/// neighbour cell, in up to four sweeps inward, then all pieces), and closes
/// any cell still outside in a patch: the crack contours of the uncovered cells, simplified with the
/// line tolerance (so the patch holds them within `bound`).
fn cover_thin(
    info: &GridInfo,
    comp: &[usize],
    thick: &[bool],
    (source, inner): (&[usize], &[usize]),
    bound: f64,
    owner: &mut Vec<u32>,
    pieces: &mut Vec<Piece>,
) {
    if inner.is_empty() && source.is_empty() {
        return;
    }
    if owner.is_empty() {
        owner.resize(info.len(), u32::MAX);
    }
    let (w, h) = (info.width, info.height);
    let cell = |q: &[f64; 2]| {
        let (i, j) = info.cell_of(*q);
        j as usize * w + i as usize
    };
    let region = pieces.iter().position(|p| matches!(p, Piece::Region(_)));
    if let Some(r) = region {
        for &k in comp {
            owner[k] = if thick[k] { r as u32 } else { u32::MAX };
        }
    } else {
        for &k in comp {
            owner[k] = u32::MAX;
        }
    }
    for (pi, pc) in pieces.iter().enumerate() {
        if let Piece::Line { pts, .. } | Piece::Poly { pts, .. } = pc {
            for q in pts {
                owner[cell(q)] = pi as u32;
            }
        }
    }
    // Source cells: normally within the tolerance of the piece that took them
    // (a merge may hand a crossing wall's cells to that wall's line, a dropped
    // crumb's cells to its neighbours); any other goes through the search below.
    let mut pending: Vec<usize> = inner.to_vec();
    pending.extend(source.iter().copied().filter(|&k| {
        let o = owner[k];
        o == u32::MAX || pieces[o as usize].distance(info.center(k % w, k / w)) > bound
    }));
    for _ in 0..4 {
        let before = pending.len();
        pending.retain(|&k| {
            let (i, j) = ((k % w) as i64, (k / w) as i64);
            let c = info.center(k % w, k / w);
            for (di, dj) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
                (-1, -1),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= w as i64 || nj >= h as i64 {
                    continue;
                }
                let o = owner[nj as usize * w + ni as usize];
                if o != u32::MAX && pieces[o as usize].distance(c) <= bound {
                    owner[k] = o;
                    return false;
                }
            }
            true
        });
        if pending.is_empty() || pending.len() == before {
            break;
        }
    }
    pending.retain(|&k| {
        let c = info.center(k % w, k / w);
        match pieces.iter().position(|pc| pc.distance(c) <= bound) {
            Some(o) => {
                owner[k] = o as u32;
                false
            }
            None => true,
        }
    });
    if pending.is_empty() {
        return;
    }
    // Patch: crack contours of the uncovered cells in their bounding box.
    let (mut i0, mut j0, mut i1, mut j1) = (usize::MAX, usize::MAX, 0usize, 0usize);
    for &k in &pending {
        let (i, j) = (k % w, k / w);
        (i0, j0, i1, j1) = (i0.min(i), j0.min(j), i1.max(i), j1.max(j));
    }
    let (bw, bh) = (i1 - i0 + 1, j1 - j0 + 1);
    let mut mask = vec![false; bw * bh];
    for &k in &pending {
        mask[(k / w - j0) * bw + (k % w - i0)] = true;
    }
    let tol = bound - info.resolution / 2.0;
    let rings: Vec<Vec<[f64; 2]>> = outline::trace_rings(bw, bh, &mask)
        .into_iter()
        .map(|r| outline::simplify_ring(&lattice_to_map(info, &r.corners, [i0, j0]), tol))
        .collect();
    pieces.push(Piece::Region(rings));
}

/// Joins the ends of non-parallel lines (more than 30 degrees apart) to their
/// intersection when it lies within `2 (line_tolerance + resolution)` beyond
/// an end: an L-shaped wall becomes two segments meeting at the corner, a
/// T-junction's stem reaches the through wall's line. Ends only move outward
/// (a line never gets shorter), so its cells stay within the tolerance, and
/// only over occupied cells (`on_cells`).
fn join_corners(
    pieces: &mut [Piece],
    res: f64,
    p: &SegmentParams,
    on_cells: &dyn Fn([f64; 2], [f64; 2]) -> bool,
) {
    let reach = 2.0 * (p.line_tolerance + res);
    let lines: Vec<usize> = (0..pieces.len())
        .filter(|&k| matches!(pieces[k], Piece::Line { .. }))
        .collect();
    let seg = |pcs: &[Piece], k: usize| match &pcs[k] {
        Piece::Line { seg, .. } => *seg,
        _ => unreachable!("only lines are indexed"),
    };
    for &a in &lines {
        for e in 0..2 {
            let sa = seg(pieces, a);
            let (pa, qa) = (sa[e], sa[1 - e]);
            let la = (pa[0] - qa[0]).hypot(pa[1] - qa[1]);
            if la <= 0.0 {
                continue;
            }
            let ua = [(pa[0] - qa[0]) / la, (pa[1] - qa[1]) / la]; // outward at end e
            let mut best: Option<(f64, [f64; 2], usize, Option<usize>)> = None;
            for &b in &lines {
                if b == a {
                    continue;
                }
                let sb = seg(pieces, b);
                let lb = (sb[1][0] - sb[0][0]).hypot(sb[1][1] - sb[0][1]);
                if lb <= 0.0 {
                    continue;
                }
                let ub = [(sb[1][0] - sb[0][0]) / lb, (sb[1][1] - sb[0][1]) / lb];
                let sin = ua[0] * ub[1] - ua[1] * ub[0];
                if sin.abs() < 0.5 {
                    continue;
                }
                // pa + s ua = sb0 + t ub.
                let (dx, dy) = (sb[0][0] - pa[0], sb[0][1] - pa[1]);
                let s = (dx * ub[1] - dy * ub[0]) / sin;
                let t = (dx * ua[1] - dy * ua[0]) / sin;
                if !(0.0..=reach).contains(&s) || t < -reach || t > lb + reach {
                    continue;
                }
                let end_b = if t < 0.0 {
                    Some(0)
                } else if t > lb {
                    Some(1)
                } else {
                    None
                };
                let x = [pa[0] + s * ua[0], pa[1] + s * ua[1]];
                // The extensions must lie on the cells (not in the free space of an obtuse corner).
                if !on_cells(pa, x) || (end_b.is_some_and(|eb| !on_cells(sb[eb], x))) {
                    continue;
                }
                if best.is_none_or(|bb| s < bb.0) {
                    best = Some((s, x, b, end_b));
                }
            }
            if let Some((_, x, b, end_b)) = best {
                if let Piece::Line { seg, .. } = &mut pieces[a] {
                    seg[e] = x;
                }
                if let (Some(eb), Piece::Line { seg, .. }) = (end_b, &mut pieces[b]) {
                    seg[eb] = x;
                }
            }
        }
    }
}

/// Drops short lines (at most 2 m) all of whose cells are within the line
/// tolerance of other pieces (crumbs left at junctions), shortest first.
fn drop_redundant(pieces: &mut Vec<Piece>, first_line: usize, p: &SegmentParams) {
    let tol = p.line_tolerance;
    let len = |pc: &Piece| match pc {
        Piece::Line { seg, .. } => (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1]),
        _ => f64::INFINITY,
    };
    let mut order: Vec<usize> = (first_line..pieces.len())
        .filter(|&k| len(&pieces[k]) <= 2.0)
        .collect();
    order.sort_by(|&a, &b| len(&pieces[a]).total_cmp(&len(&pieces[b])));
    let mut gone = vec![false; pieces.len()];
    for a in order {
        let Piece::Line { seg: sa, pts } = &pieces[a] else {
            continue;
        };
        let near: Vec<usize> = (0..pieces.len())
            .filter(|&b| {
                b != a
                    && !gone[b]
                    && match &pieces[b] {
                        Piece::Line { seg, .. } => segment_segment_distance(*sa, *seg) <= tol,
                        _ => true,
                    }
            })
            .collect();
        if !near.is_empty()
            && pts
                .iter()
                .all(|q| near.iter().any(|&b| pieces[b].distance(*q) <= tol))
        {
            gone[a] = true;
        }
    }
    let mut k = 0;
    pieces.retain(|_| {
        k += 1;
        !gone[k - 1]
    });
}

/// Hausdorff errors of a cluster's shapes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeError {
    /// Largest distance from a surface cell centre to the shapes (0 inside a polygon).
    pub surface_to_shapes: f64,
    /// Largest distance from any cell centre to the shapes (interior cells of
    /// walls thicker than `2 line_tolerance` lie between their two face lines).
    pub cells_to_shapes: f64,
    /// Largest distance from a point of the shapes' boundaries (sampled every
    /// quarter cell) to the nearest cell centre of the cluster (`rstar` R-tree).
    pub shapes_to_cells: f64,
}

impl ShapeError {
    /// The (symmetric) Hausdorff distance: surface cells to shapes and shapes to cells.
    pub fn hausdorff(&self) -> f64 {
        self.surface_to_shapes.max(self.shapes_to_cells)
    }
}

/// Measures how well a cluster's shapes fit its cells.
pub fn hausdorff(cluster: &Cluster, res: f64) -> ShapeError {
    let dist = |c: &[f64; 2]| {
        cluster
            .shapes
            .iter()
            .map(|s| s.distance(*c))
            .fold(f64::INFINITY, f64::min)
    };
    let surface_to_shapes = cluster.surface.iter().map(dist).fold(0.0, f64::max);
    let cells_to_shapes = cluster.cells.iter().map(dist).fold(0.0, f64::max);
    let tree = RTree::bulk_load(cluster.cells.clone());
    let mut to_cells: f64 = 0.0;
    for s in cluster.segments() {
        let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
        let n = (len / (res / 4.0)).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let q = [
                s[0][0] + t * (s[1][0] - s[0][0]),
                s[0][1] + t * (s[1][1] - s[0][1]),
            ];
            if let Some(c) = tree.nearest_neighbor(&q) {
                to_cells = to_cells.max((c[0] - q[0]).hypot(c[1] - q[1]));
            }
        }
    }
    ShapeError {
        surface_to_shapes,
        cells_to_shapes,
        shapes_to_cells: to_cells,
    }
}

/// The segments chosen for the MPC.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentSelection {
    /// Exactly `n_seg` segments: the active ones first (nearest first), then padding.
    pub segments: Vec<Segment>,
    /// Number of real (non-padding) segments.
    pub active: usize,
    /// Distance of each active segment to the corridor.
    pub distances: Vec<f64>,
}

/// Distance (m) at which padding segments are placed from the corridor's first point.
pub const PAD_OFFSET: f64 = 1000.0;

/// Selects the `n_seg` segments nearest to the corridor polyline (a single
/// point is a valid corridor), optionally only those within `max_distance`.
/// Unused slots hold a zero-length segment [`PAD_OFFSET`] metres away in x and y
/// from the corridor's first point (far enough that no constraint is active).
/// An empty corridor selects by distance to the origin.
pub fn select_segments(
    segments: &[Segment],
    corridor: &[[f64; 2]],
    n_seg: usize,
    max_distance: f64,
) -> SegmentSelection {
    let path: Vec<Segment> = match corridor.len() {
        0 => vec![[[0.0, 0.0], [0.0, 0.0]]],
        1 => vec![[corridor[0], corridor[0]]],
        _ => corridor.windows(2).map(|w| [w[0], w[1]]).collect(),
    };
    let mut scored: Vec<(f64, usize)> = segments
        .iter()
        .enumerate()
        .filter(|(_, s)| s.iter().flatten().all(|v| v.is_finite()))
        .map(|(k, s)| {
            let d = path
                .iter()
                .map(|p| segment_segment_distance(*s, *p))
                .fold(f64::INFINITY, f64::min);
            (d, k)
        })
        .filter(|(d, _)| *d <= max_distance)
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    scored.truncate(n_seg);
    let anchor = corridor.first().copied().unwrap_or([0.0, 0.0]);
    let pad_pt = [anchor[0] + PAD_OFFSET, anchor[1] + PAD_OFFSET];
    let mut out: Vec<Segment> = scored.iter().map(|&(_, k)| segments[k]).collect();
    let active = out.len();
    out.resize(n_seg, [pad_pt, pad_pt]);
    SegmentSelection {
        segments: out,
        active,
        distances: scored.iter().map(|x| x.0).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testmaps::{self, MapBuilder};

    fn extract_b(b: &MapBuilder, p: &SegmentParams) -> Obstacles {
        extract(&b.info, &b.occ, p).unwrap()
    }

    #[test]
    fn straight_wall_is_one_segment() {
        for (res, thick) in [(0.05, 0.2), (0.05, 0.05), (0.1, 0.2), (0.05, 0.15)] {
            let mut b = MapBuilder::new(10.0, 10.0, res);
            b.rect(1.0, 5.0, 9.0, 5.0 + thick);
            let o = extract_b(&b, &SegmentParams::default());
            assert_eq!(o.clusters.len(), 1);
            let segs = o.segments();
            assert_eq!(segs.len(), 1, "res {res} thick {thick}: {segs:?}");
            let s = segs[0];
            let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
            assert!((len - 8.0).abs() <= 2.0 * res, "length {len}");
        }
        // A diagonal wall, drawn as a thick line of discs.
        let mut b = MapBuilder::new(10.0, 10.0, 0.05);
        for k in 0..=100 {
            let t = k as f64 / 100.0;
            b.disc([1.0 + 7.0 * t, 1.0 + 6.0 * t], 0.08);
        }
        assert_eq!(extract_b(&b, &SegmentParams::default()).segments().len(), 1);
    }

    #[test]
    fn l_wall_and_pillar() {
        for res in [0.05, 0.1] {
            let mut b = MapBuilder::new(10.0, 10.0, res);
            b.rect(1.0, 1.0, 6.0, 1.2).rect(1.0, 1.0, 1.2, 7.0);
            b.disc([7.0, 7.0], 0.5);
            let o = extract_b(&b, &SegmentParams::default());
            assert_eq!(o.clusters.len(), 2);
            for c in &o.clusters {
                let segs = c.segments();
                if c.cells.len() * 400 > (0.05 / res * 0.05 / res * 400.0 * 400.0) as usize {
                    // The L: two legs meeting at the corner.
                    assert_eq!(segs.len(), 2, "res {res}: L wall gave {:?}", c.shapes);
                    let joined = segs[0].iter().any(|p| {
                        segs[1]
                            .iter()
                            .any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-9)
                    });
                    let crossing = segment_segment_distance(segs[0], segs[1]) < 1e-9;
                    assert!(joined || crossing, "legs do not meet: {segs:?}");
                } else {
                    assert!(matches!(c.shapes[0], Shape::Polygon(_)));
                    assert!((4..=16).contains(&segs.len()), "pillar gave {}", segs.len());
                }
            }
        }
    }

    #[test]
    fn thick_walls_are_closed_outlines() {
        let p = SegmentParams::default();
        // A straight wall 0.4 m thick: its two faces and two end caps.
        for res in [0.05, 0.1] {
            let mut b = MapBuilder::new(10.0, 10.0, res);
            b.rect(1.0, 5.0, 9.0, 5.4);
            let o = extract_b(&b, &p);
            assert_eq!(o.clusters.len(), 1);
            let c = &o.clusters[0];
            // A convex block: its hull (a closed quadrilateral).
            assert_eq!(c.shapes.len(), 1, "{:?}", c.shapes);
            assert!(matches!(&c.shapes[0], Shape::Polygon(v) if v.len() == 4));
            assert_eq!(c.segments().len(), 4);
            assert_eq!(hausdorff(c, res).cells_to_shapes, 0.0);
            // A thick T (not convex): its outline, 8 edges on the cells' outer edges.
            b.rect(4.8, 5.0, 5.2, 9.0);
            let o = extract_b(&b, &p);
            let c = &o.clusters[0];
            assert_eq!(c.shapes.len(), 1, "{:?}", c.shapes);
            let Shape::Region(rings) = &c.shapes[0] else {
                panic!("thick T not a region: {:?}", c.shapes)
            };
            assert_eq!(rings.len(), 1);
            assert_eq!(rings[0].len(), 8, "{rings:?}");
            assert_eq!(hausdorff(c, res).cells_to_shapes, 0.0);
            for v in &rings[0] {
                let on_edge = |z: f64| {
                    [1.0, 5.0, 5.4, 9.0, 4.8, 5.2]
                        .iter()
                        .any(|e| (z - e).abs() < 1e-9)
                };
                assert!(on_edge(v[0]) && on_edge(v[1]), "{v:?}");
            }
        }
        // A thick L: a hexagon.
        let mut b = MapBuilder::new(10.0, 10.0, 0.05);
        b.rect(1.0, 1.0, 6.0, 1.5).rect(1.0, 1.0, 1.5, 7.0);
        let o = extract_b(&b, &p);
        assert_eq!(o.segments().len(), 6, "{:?}", o.clusters[0].shapes);
        assert!(matches!(&o.clusters[0].shapes[0], Shape::Region(_)));
        // A thin wall crossing a thin wall (a junction of 0.2 m walls): two segments.
        let mut b = MapBuilder::new(10.0, 10.0, 0.05);
        b.rect(1.0, 4.9, 9.0, 5.1).rect(4.9, 1.0, 5.1, 9.0);
        let o = extract_b(&b, &p);
        assert_eq!(o.segments().len(), 2, "{:?}", o.clusters[0].shapes);
        // A thin wall attached to a thick block: the block's outline and one line.
        let mut b = MapBuilder::new(10.0, 10.0, 0.05);
        b.rect(1.0, 1.0, 4.0, 4.0).rect(4.0, 2.4, 8.0, 2.6);
        let o = extract_b(&b, &p);
        let c = &o.clusters[0];
        let lines = c
            .shapes
            .iter()
            .filter(|s| matches!(s, Shape::Line(_)))
            .count();
        assert!(lines == 1 && c.segments().len() <= 6, "{:?}", c.shapes);
        assert!(hausdorff(c, 0.05).cells_to_shapes <= 0.05 / 2.0 + p.line_tolerance);
    }

    /// Every occupied cell, surface and interior, lies within the resolution plus
    /// the tolerance of its cluster's closed region (0 inside); by construction
    /// even within half a cell plus the tolerance.
    #[test]
    fn every_cell_is_covered_on_the_test_maps() {
        for res in [0.05, 0.1] {
            let p = SegmentParams::default();
            for (name, g) in testmaps::suite(res, false) {
                let o = extract(g.info(), &g.occupied_mask(), &p).unwrap();
                let cells: usize = o.clusters.iter().map(|c| c.cells.len()).sum();
                assert_eq!(cells, g.occupied_mask().iter().filter(|&&x| x).count());
                for c in &o.clusters {
                    let e = hausdorff(c, res);
                    assert!(
                        e.cells_to_shapes <= res + p.line_tolerance,
                        "{name} ({res}): a cell {} from its cluster's region",
                        e.cells_to_shapes
                    );
                    assert!(
                        e.cells_to_shapes <= res / 2.0 + p.line_tolerance + 1e-9,
                        "{name} ({res}): a cell {} from its cluster's region",
                        e.cells_to_shapes
                    );
                    assert!(e.surface_to_shapes <= e.cells_to_shapes);
                    assert!(
                        e.shapes_to_cells <= 2.0 * res + p.line_tolerance,
                        "{name}: shape {} from its cells",
                        e.shapes_to_cells
                    );
                }
            }
        }
    }

    /// The coverage measure sees interior cells: the same outlines taken as open
    /// segments (no interior), or a cluster missing one of its shapes, fail it.
    #[test]
    fn coverage_measure_fails_without_closed_regions() {
        let res = 0.05;
        let p = SegmentParams::default();
        let bound = res + p.line_tolerance;
        for (name, g) in testmaps::suite(res, false) {
            let o = extract(g.info(), &g.occupied_mask(), &p).unwrap();
            let mut failed_open = false;
            let mut failed_drop = false;
            for c in &o.clusters {
                if c.shapes.iter().any(|s| matches!(s, Shape::Region(_))) {
                    let open = Cluster {
                        shapes: c.segments().into_iter().map(Shape::Line).collect(),
                        ..c.clone()
                    };
                    let e = hausdorff(&open, res);
                    assert!(e.surface_to_shapes <= bound, "{name}: {e:?}");
                    failed_open |= e.cells_to_shapes > bound;
                }
                if c.shapes.len() > 1 {
                    let mut fewer = c.clone();
                    fewer.shapes.remove(0);
                    failed_drop |= hausdorff(&fewer, res).cells_to_shapes > bound;
                }
            }
            // Corridor, plaza border and maze walls are thick; rooms' walls are lines.
            if name != "rooms" {
                assert!(failed_open, "{name}: open outlines passed the measure");
            } else {
                assert!(failed_drop, "{name}: a missing shape passed the measure");
            }
        }
    }

    #[test]
    fn selection_pads_and_orders() {
        let segs = vec![
            [[0.0, 5.0], [1.0, 5.0]],
            [[0.0, 1.0], [1.0, 1.0]],
            [[0.0, 3.0], [1.0, 3.0]],
        ];
        let sel = select_segments(&segs, &[[0.0, 0.0], [1.0, 0.0]], 5, f64::INFINITY);
        assert_eq!(sel.active, 3);
        assert_eq!(sel.segments.len(), 5);
        assert_eq!(sel.segments[0], segs[1]);
        assert_eq!(sel.segments[1], segs[2]);
        assert_eq!(sel.segments[3][0], sel.segments[3][1]);
        assert!(sel.segments[4][0][0] >= PAD_OFFSET);
        let sel = select_segments(&segs, &[[0.0, 0.0]], 2, 4.0);
        assert_eq!(sel.active, 2);
        let sel = select_segments(&segs, &[[0.0, 0.0]], 5, 2.0);
        assert_eq!(sel.active, 1);
        assert_eq!(sel.segments.len(), 5);
    }

    proptest::proptest! {
        #[test]
        fn selection_is_sorted_padded_and_complete(
            raw in proptest::collection::vec((-20.0..20.0f64, -20.0..20.0f64, -20.0..20.0f64, -20.0..20.0f64), 0..40),
            n_seg in 0usize..12,
            px in -5.0..5.0f64,
        ) {
            let segs: Vec<Segment> = raw.iter().map(|r| [[r.0, r.1], [r.2, r.3]]).collect();
            let corridor = [[px, 0.0], [px + 3.0, 1.0]];
            let sel = select_segments(&segs, &corridor, n_seg, f64::INFINITY);
            proptest::prop_assert_eq!(sel.segments.len(), n_seg);
            proptest::prop_assert_eq!(sel.active, segs.len().min(n_seg));
            proptest::prop_assert!(sel.distances.windows(2).all(|w| w[0] <= w[1]));
            // No unselected segment is nearer than the farthest selected one.
            if let Some(&worst) = sel.distances.last() {
                let chosen = &sel.segments[..sel.active];
                for s in &segs {
                    if !chosen.contains(s) {
                        let d = segment_segment_distance(*s, corridor_seg(&corridor));
                        proptest::prop_assert!(d >= worst - 1e-12);
                    }
                }
            }
        }

        #[test]
        fn random_blobs_are_covered(seed in 0u64..500) {
            let mut rng = crate::testmaps::SplitMix::new(seed);
            let mut b = MapBuilder::new(6.0, 6.0, 0.05);
            for _ in 0..1 + rng.below(4) {
                let (x, y) = (rng.uniform(0.5, 5.5), rng.uniform(0.5, 5.5));
                match rng.below(3) {
                    0 => { b.disc([x, y], rng.uniform(0.05, 0.6)); }
                    1 => { b.rect(x, y, x + rng.uniform(0.05, 2.0), y + rng.uniform(0.05, 0.3)); }
                    _ => { b.rect(x, y, x + rng.uniform(0.05, 0.3), y + rng.uniform(0.05, 2.0)); }
                }
            }
            let p = SegmentParams::default();
            let o = extract(&b.info, &b.occ, &p).unwrap();
            for c in &o.clusters {
                let e = hausdorff(c, 0.05);
                proptest::prop_assert!(e.cells_to_shapes <= 0.05 / 2.0 + p.line_tolerance + 1e-9, "{e:?}");
                proptest::prop_assert!(e.shapes_to_cells <= 2.0 * 0.05 + p.line_tolerance, "{e:?}");
            }
        }

        /// Random scenes of thin and thick walls at any angle, blocks and discs,
        /// overlapping, cut by the grid's edge, at 5 or 10 cm: every cell within
        /// half a cell plus the tolerance of its cluster's region.
        #[test]
        fn random_scenes_are_covered(seed in 0u64..10_000) {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let res = if rng.random_bool(0.5) { 0.05 } else { 0.1 };
            let mut b = MapBuilder::new(8.0, 8.0, res);
            for _ in 0..rng.random_range(1..6) {
                let (x, y) = (rng.random_range(-0.5..8.5), rng.random_range(-0.5..8.5));
                match rng.random_range(0..3) {
                    0 => { b.disc([x, y], rng.random_range(0.05..1.5)); }
                    1 => {
                        b.rect(x, y, x + rng.random_range(0.05..4.0), y + rng.random_range(0.05..1.0));
                    }
                    _ => {
                        // A straight wall at any angle, 0.05-0.8 m thick.
                        let (len, th, ang) = (
                            rng.random_range(0.5..6.0),
                            rng.random_range(0.05..0.8),
                            rng.random_range(0.0..std::f64::consts::PI),
                        );
                        let n = (len / (res / 2.0)).ceil() as usize;
                        for k in 0..=n {
                            let t = len * k as f64 / n as f64;
                            b.disc([x + t * ang.cos(), y + t * ang.sin()], th / 2.0);
                        }
                    }
                }
            }
            let p = SegmentParams::default();
            let o = extract(&b.info, &b.occ, &p).unwrap();
            for c in &o.clusters {
                let e = hausdorff(c, res);
                proptest::prop_assert!(e.cells_to_shapes <= res / 2.0 + p.line_tolerance + 1e-9, "seed {seed}: {e:?}");
                proptest::prop_assert!(e.shapes_to_cells <= 2.0 * res + p.line_tolerance, "seed {seed}: {e:?}");
            }
        }
    }

    fn corridor_seg(c: &[[f64; 2]; 2]) -> Segment {
        [c[0], c[1]]
    }

    #[test]
    fn segment_distance_basics() {
        let a = [[0.0, 0.0], [2.0, 0.0]];
        assert_eq!(segment_segment_distance(a, [[1.0, -1.0], [1.0, 1.0]]), 0.0);
        assert!(
            (segment_segment_distance(a, [[3.0, 1.0], [3.0, 2.0]]) - 2f64.sqrt()).abs() < 1e-12
        );
        assert!((point_segment_distance([1.0, 2.0], a) - 2.0).abs() < 1e-12);
    }
}
