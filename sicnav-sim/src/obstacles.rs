//! RVO2's obstacle graph and obstacle kd-tree for line-segment obstacles.
//!
//! Each segment `a-b` becomes a 2-vertex RVO2 obstacle: two directed edges
//! `a -> b` and `b -> a` (both vertices convex). Building the kd-tree splits
//! every edge that straddles the supporting line of the edge chosen as a
//! node's splitter, inserting a new convex vertex, exactly as RVO2's
//! `KdTree::buildObstacleTreeRecursive` does; a split changes the neighbours
//! of the edges and so the geometry the agents see. The query returns the
//! edges that have the agent strictly on their right, within range, sorted by
//! distance (stable for ties, in the tree's traversal order).
use crate::lp::RVO_EPSILON;
use sicnav_core::orca::Edge;
use sicnav_core::real::v2;

/// One obstacle vertex: RVO2's `Obstacle` (an edge from `point` to
/// `vertices[next].point`).
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    /// Position (m).
    pub point: [f64; 2],
    /// Index of the next vertex.
    pub next: usize,
    /// Index of the previous vertex.
    pub prev: usize,
    /// Unit direction of the edge starting here.
    pub unit_dir: [f64; 2],
}

#[derive(Clone, Copy, Debug)]
struct Node {
    vertex: usize,
    left: Option<usize>,
    right: Option<usize>,
}

/// Segment obstacles with RVO2's kd-tree.
#[derive(Clone, Debug, Default)]
pub struct ObstacleSet {
    /// All vertices (the original ones first, then those added by splits).
    pub vertices: Vec<Vertex>,
    nodes: Vec<Node>,
    root: Option<usize>,
    /// Number of (non-degenerate) segments.
    pub num_segments: usize,
    /// Zero-length segments, kept as point obstacles.
    pub points: Vec<[f64; 2]>,
}

/// One obstacle neighbour of an agent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Neighbor {
    /// The directed edge starting at this vertex.
    Edge(usize),
    /// The point obstacle with this index in [`ObstacleSet::points`].
    Point(usize),
}

/// RVO2's `leftOf(a, b, c) = det(a - c, b - a)`: positive when `c` is on the
/// left of the line `a -> b`.
pub fn left_of(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    v2::det(v2::sub(a, c), v2::sub(b, a))
}

fn normalize(a: [f64; 2]) -> [f64; 2] {
    let l = v2::norm_sq(a).sqrt();
    let inv = 1.0 / l;
    [a[0] * inv, a[1] * inv]
}

/// RVO2's `distSqPointLineSegment(a, b, c)`.
pub fn dist_sq_point_segment(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let ab = v2::sub(b, a);
    let len_sq = v2::norm_sq(ab);
    let r = if len_sq > 0.0 {
        v2::dot(v2::sub(c, a), ab) / len_sq
    } else {
        0.0
    };
    if r < 0.0 {
        v2::norm_sq(v2::sub(c, a))
    } else if r > 1.0 {
        v2::norm_sq(v2::sub(c, b))
    } else {
        v2::norm_sq(v2::sub(c, v2::add(a, v2::scale(r, ab))))
    }
}

/// RVO2's insertion step: append, then move before every strictly larger distance.
fn insert_sorted(out: &mut Vec<(f64, Neighbor)>, d: f64, n: Neighbor) {
    out.push((d, n));
    let mut i = out.len() - 1;
    while i != 0 && d < out[i - 1].0 {
        out[i] = out[i - 1];
        i -= 1;
    }
    out[i] = (d, n);
}

impl ObstacleSet {
    /// Builds the obstacle graph and the kd-tree of `segments`, in order
    /// (`addObstacle` for each, then `processObstacles`). Zero-length
    /// segments are skipped (RVO2 cannot represent them: its edge direction
    /// would be NaN).
    pub fn new(segments: &[[[f64; 2]; 2]]) -> Self {
        let mut vertices = Vec::with_capacity(2 * segments.len());
        let mut num_segments = 0;
        let mut points = Vec::new();
        for s in segments {
            if v2::norm_sq(v2::sub(s[1], s[0])) <= 0.0 {
                points.push(s[0]);
                continue;
            }
            let i = vertices.len();
            vertices.push(Vertex {
                point: s[0],
                next: i + 1,
                prev: i + 1,
                unit_dir: normalize(v2::sub(s[1], s[0])),
            });
            vertices.push(Vertex {
                point: s[1],
                next: i,
                prev: i,
                unit_dir: normalize(v2::sub(s[0], s[1])),
            });
            num_segments += 1;
        }
        let mut set = ObstacleSet {
            vertices,
            nodes: Vec::new(),
            root: None,
            num_segments,
            points,
        };
        let all: Vec<usize> = (0..set.vertices.len()).collect();
        set.root = set.build(&all);
        set
    }

    fn classify(&self, i: usize, j: usize) -> (f64, f64) {
        let i1 = self.vertices[i].point;
        let i2 = self.vertices[self.vertices[i].next].point;
        let j1 = self.vertices[j].point;
        let j2 = self.vertices[self.vertices[j].next].point;
        (left_of(i1, i2, j1), left_of(i1, i2, j2))
    }

    fn build(&mut self, obstacles: &[usize]) -> Option<usize> {
        if obstacles.is_empty() {
            return None;
        }
        let n = obstacles.len();
        let mut optimal_split = 0;
        let (mut min_left, mut min_right) = (n, n);
        let key = |l: usize, r: usize| (l.max(r), l.min(r));
        for i in 0..n {
            let (mut left_size, mut right_size) = (0usize, 0usize);
            for j in 0..n {
                if i == j {
                    continue;
                }
                let (j1, j2) = self.classify(obstacles[i], obstacles[j]);
                if j1 >= -RVO_EPSILON && j2 >= -RVO_EPSILON {
                    left_size += 1;
                } else if j1 <= RVO_EPSILON && j2 <= RVO_EPSILON {
                    right_size += 1;
                } else {
                    left_size += 1;
                    right_size += 1;
                }
                if key(left_size, right_size) >= key(min_left, min_right) {
                    break;
                }
            }
            if key(left_size, right_size) < key(min_left, min_right) {
                min_left = left_size;
                min_right = right_size;
                optimal_split = i;
            }
        }
        let mut left_obst = Vec::with_capacity(min_left);
        let mut right_obst = Vec::with_capacity(min_right);
        let oi = obstacles[optimal_split];
        for (j, &oj) in obstacles.iter().enumerate() {
            if j == optimal_split {
                continue;
            }
            let (j1, j2) = self.classify(oi, oj);
            if j1 >= -RVO_EPSILON && j2 >= -RVO_EPSILON {
                left_obst.push(oj);
            } else if j1 <= RVO_EPSILON && j2 <= RVO_EPSILON {
                right_obst.push(oj);
            } else {
                // Split edge j at the supporting line of edge i.
                let i1 = self.vertices[oi].point;
                let i2 = self.vertices[self.vertices[oi].next].point;
                let oj2 = self.vertices[oj].next;
                let pj1 = self.vertices[oj].point;
                let pj2 = self.vertices[oj2].point;
                let di = v2::sub(i2, i1);
                let t = v2::det(di, v2::sub(pj1, i1)) / v2::det(di, v2::sub(pj1, pj2));
                let split = v2::add(pj1, v2::scale(t, v2::sub(pj2, pj1)));
                let new = self.vertices.len();
                self.vertices.push(Vertex {
                    point: split,
                    prev: oj,
                    next: oj2,
                    unit_dir: self.vertices[oj].unit_dir,
                });
                self.vertices[oj].next = new;
                self.vertices[oj2].prev = new;
                if j1 > 0.0 {
                    left_obst.push(oj);
                    right_obst.push(new);
                } else {
                    right_obst.push(oj);
                    left_obst.push(new);
                }
            }
        }
        let node = self.nodes.len();
        self.nodes.push(Node {
            vertex: oi,
            left: None,
            right: None,
        });
        let left = self.build(&left_obst);
        let right = self.build(&right_obst);
        self.nodes[node].left = left;
        self.nodes[node].right = right;
        Some(node)
    }

    /// The directed edge starting at vertex `v`, with its neighbours'
    /// directions, for [`sicnav_core::orca::edge_line`].
    pub fn edge(&self, v: usize) -> Edge<f64> {
        let o1 = &self.vertices[v];
        let o2 = &self.vertices[o1.next];
        Edge {
            p1: o1.point,
            p2: o2.point,
            dir: o1.unit_dir,
            prev_dir: self.vertices[o1.prev].unit_dir,
            next_dir: o2.unit_dir,
        }
    }

    /// RVO2's `computeObstacleNeighbors`: `(distSq, vertex)` of the edges with
    /// `position` strictly on their right and within `range_sq`, sorted by
    /// distance (insertion order kept for ties), then the point obstacles
    /// within range merged in by distance. Fills `out` (cleared first).
    pub fn neighbors(&self, position: [f64; 2], range_sq: f64, out: &mut Vec<(f64, Neighbor)>) {
        out.clear();
        self.query(position, range_sq, self.root, out);
        for (k, &q) in self.points.iter().enumerate() {
            let d = v2::norm_sq(v2::sub(q, position));
            if d < range_sq {
                insert_sorted(out, d, Neighbor::Point(k));
            }
        }
    }

    fn query(
        &self,
        p: [f64; 2],
        range_sq: f64,
        node: Option<usize>,
        out: &mut Vec<(f64, Neighbor)>,
    ) {
        let Some(node) = node else { return };
        let n = self.nodes[node];
        let o1 = &self.vertices[n.vertex];
        let o2 = &self.vertices[o1.next];
        let agent_left = left_of(o1.point, o2.point, p);
        let (near, far) = if agent_left >= 0.0 {
            (n.left, n.right)
        } else {
            (n.right, n.left)
        };
        self.query(p, range_sq, near, out);
        let dist_sq_line = agent_left * agent_left / v2::norm_sq(v2::sub(o2.point, o1.point));
        if dist_sq_line < range_sq {
            if agent_left < 0.0 {
                let d = dist_sq_point_segment(o1.point, o2.point, p);
                if d < range_sq {
                    insert_sorted(out, d, Neighbor::Edge(n.vertex));
                }
            }
            self.query(p, range_sq, far, out);
        }
    }

    /// Every directed edge after splitting, as segments `[p1, p2]` (for plots
    /// and checks).
    pub fn edges(&self) -> Vec<[[f64; 2]; 2]> {
        self.vertices
            .iter()
            .map(|v| [v.point, self.vertices[v.next].point])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_parallel_walls_are_not_split() {
        let set = ObstacleSet::new(&[[[-5.0, -1.0], [5.0, -1.0]], [[-5.0, 1.0], [5.0, 1.0]]]);
        assert_eq!(set.vertices.len(), 4);
        let mut out = Vec::new();
        set.neighbors([0.0, 0.0], 4.0, &mut out);
        // Only the edges with the agent on their right: b->a of the bottom wall
        // (direction -x, right side = +y) and a->b of the top wall.
        assert_eq!(out.len(), 2);
        for (d, v) in &out {
            assert!((d - 1.0).abs() < 1e-12);
            let Neighbor::Edge(v) = *v else { panic!() };
            let e = set.edge(v);
            assert!(left_of(e.p1, e.p2, [0.0, 0.0]) < 0.0);
        }
    }

    #[test]
    fn crossing_segments_are_split() {
        let set = ObstacleSet::new(&[[[-1.0, 0.0], [1.0, 0.0]], [[0.0, -1.0], [0.0, 1.0]]]);
        // Each edge of one segment straddles the other's line at least once.
        assert!(set.vertices.len() > 4);
        for e in set.edges() {
            // Split points lie on the original segments' lines.
            assert!(e[0][0].abs() < 1e-12 || e[0][1].abs() < 1e-12);
        }
        // The chain of each edge still covers the whole segment.
        let mut out = Vec::new();
        set.neighbors([0.5, 0.5], 100.0, &mut out);
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn zero_length_segment_is_a_point() {
        let set = ObstacleSet::new(&[[[1.0, 1.0], [1.0, 1.0]]]);
        assert_eq!(set.num_segments, 0);
        let mut out = Vec::new();
        set.neighbors([0.0, 0.0], 100.0, &mut out);
        assert_eq!(out, vec![(2.0, Neighbor::Point(0))]);
        set.neighbors([0.0, 0.0], 1.0, &mut out);
        assert!(out.is_empty());
    }
}
