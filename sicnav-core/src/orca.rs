//! ORCA half-plane geometry with the semantics of RVO2 2.0
//! (van den Berg, Guy, Lin, Manocha 2011; `Agent::computeNewVelocity`).
//!
//! Every function is generic over [`Real`], so the same code computes numbers
//! (`f64`, the crowd simulator) and is traced symbolically by the code
//! generator, whose derivative follows the branch active at the evaluation
//! point. Therefore:
//!
//! * every case split is a [`Real::if_else`] / [`v2::select`], never a Rust `if`
//!   on a value, and all branches are evaluated;
//! * every square root and division is guarded (`sqrt(max(x, 0))`,
//!   `x / max(d, eps)`) so that no branch yields NaN or infinity for finite
//!   inputs, including the branches that are not selected.
//!
//! # Conventions
//!
//! An ORCA [`Line`] has a `point` and a unit `direction`; the permitted
//! velocities lie on its left:
//!
//! ```text
//! det(direction, v - point) >= 0   <=>   n . v >= b,
//! n = (-direction.y, direction.x),   b = n . point.
//! ```
//!
//! # Agents
//!
//! For agent `A` against `B` with `p = p_B - p_A`, `v_rel = v_A - v_B`,
//! `R = r_A + r_B` and time horizon `tau`, the truncated velocity obstacle is
//! `VO = { w : exists t in (0, tau], |w t - p| < R }`, a cone with apex at the
//! origin cut off by the disc of centre `p / tau` and radius `R / tau`. `u` is
//! the smallest change of `v_rel` that takes it to the boundary of `VO`
//! (cut-off circle when `w = v_rel - p/tau` points away from `p` and
//! `(w . p)^2 > R^2 |w|^2`, otherwise the left or right leg, chosen by the sign
//! of `det(p, w)`). When the agents already overlap (`|p| <= R`), the cut-off
//! disc of the time step (`p / dt`, `R / dt`) is used instead. The line is
//! `point = v_A + responsibility * u` with direction perpendicular to `u`
//! (`responsibility = 1/2` in RVO2).
//!
//! # Obstacles
//!
//! An obstacle edge goes from vertex `p1` to vertex `p2` (unit direction `d`),
//! the agent being on its right. The velocity obstacle of the edge with time
//! horizon `tau_o` is the Minkowski sum of the edge seen from the agent, scaled
//! by `1/t`, with the disc `r/t`, for `t in (0, tau_o]`. The cases, in RVO2's
//! order: collision with the left vertex, the right vertex, or the segment (a
//! line through the origin pushing the agent out); oblique views where one
//! vertex defines both legs; "foreign" legs that would point into the
//! neighbouring edge (replaced by that edge; no line when the velocity
//! projects on them); then the nearest of the left/right cut-off circles, the
//! cut-off line, and the two legs. Obstacles take full responsibility.
use crate::real::{v2, Real};

/// Lower bound used to guard divisions by lengths (m or m/s).
const EPS_LEN: f64 = 1e-12;
/// Lower bound used to guard divisions by squared lengths.
const EPS_SQ: f64 = 1e-20;
/// Floor under every square root's argument: `sqrt(max(x, SQRT_FLOOR))` has a
/// finite derivative everywhere, so a reverse-mode adjoint of zero from an
/// unselected branch never meets an infinite partial (0 * inf = NaN).
const SQRT_FLOOR: f64 = 1e-24;
/// A segment whose squared length is below this is treated as a point.
const POINT_SQ: f64 = 1e-20;
/// Stand-in for RVO2's `+infinity` in the "closest feature" comparison
/// (finite so the symbolic trace never sees a non-finite constant).
const BIG: f64 = 1e300;

/// An ORCA line; the permitted velocities are on its left:
/// `det(direction, v - point) >= 0`.
#[derive(Clone, Copy, Debug)]
pub struct Line<S> {
    /// A point of the line (a velocity, m/s).
    pub point: [S; 2],
    /// Unit direction of the line.
    pub direction: [S; 2],
}

impl<S: Real> Line<S> {
    /// `(n, b)` with `n = (-direction.y, direction.x)`: a velocity `v` is
    /// permitted iff `n . v >= b` (with `b = n . point`).
    pub fn halfplane(&self) -> ([S; 2], S) {
        let n = [-self.direction[1], self.direction[0]];
        (n, v2::dot(n, self.point))
    }

    /// Component-wise selection of two lines: `a` where `cond != 0`, else `b`.
    pub fn select(cond: S, a: Line<S>, b: Line<S>) -> Line<S> {
        Line {
            point: v2::select(cond, a.point, b.point),
            direction: v2::select(cond, a.direction, b.direction),
        }
    }
}

/// One directed obstacle edge of RVO2's obstacle graph, as the agent sees it:
/// the edge `p1 -> p2` (`obstacle1` -> `obstacle1->nextObstacle_`), its unit
/// direction (`obstacle1->unitDir_`), the unit direction of the edge before it
/// (`obstacle1->prevObstacle_->unitDir_`) and of the edge after it
/// (`obstacle2->unitDir_`). All vertices are convex (true for 2-vertex
/// obstacles and for the vertices RVO2 inserts when it splits edges).
#[derive(Clone, Copy, Debug)]
pub struct Edge<S> {
    /// First vertex (m).
    pub p1: [S; 2],
    /// Second vertex (m).
    pub p2: [S; 2],
    /// Unit direction of this edge.
    pub dir: [S; 2],
    /// Unit direction of the previous edge (the left neighbour).
    pub prev_dir: [S; 2],
    /// Unit direction of the next edge (starting at `p2`).
    pub next_dir: [S; 2],
}

fn neg<S: Real>(a: [S; 2]) -> [S; 2] {
    [-a[0], -a[1]]
}

/// `(-a.y, a.x)`: `a` rotated by +90 degrees.
fn perp<S: Real>(a: [S; 2]) -> [S; 2] {
    [-a[1], a[0]]
}

/// Guarded Euclidean norm.
fn norm<S: Real>(a: [S; 2]) -> S {
    v2::norm_sq(a).max(S::cst(SQRT_FLOOR)).sqrt()
}

/// `a / |a|`, with the fallback where `|a|` is (nearly) zero.
fn normalize_or<S: Real>(a: [S; 2], fallback: [S; 2]) -> [S; 2] {
    let l = norm(a);
    let ok = l.gt(S::cst(EPS_LEN));
    let inv = S::cst(1.0) / l.max(S::cst(EPS_LEN));
    v2::select(ok, v2::scale(inv, a), fallback)
}

/// Agent `A` (at `pos` with `vel` and `radius`) and the other agent `B` as
/// RVO2's agent branch sees them, with the time horizon (`1 / tau`): the
/// arguments of every agent test and line below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentPair<S> {
    /// Position of `A` (m).
    pub pos: [S; 2],
    /// Velocity of `A` (m/s).
    pub vel: [S; 2],
    /// Radius of `A` (m).
    pub radius: S,
    /// Position of `B` (m).
    pub other_pos: [S; 2],
    /// Velocity of `B` (m/s).
    pub other_vel: [S; 2],
    /// Radius of `B` (m).
    pub other_radius: S,
    /// `1 / tau` (1/s).
    pub inv_time_horizon: S,
}

impl<S: Real> AgentPair<S> {
    /// The pair from its fields, in their order.
    pub fn new(
        pos: [S; 2],
        vel: [S; 2],
        radius: S,
        other_pos: [S; 2],
        other_vel: [S; 2],
        other_radius: S,
        inv_time_horizon: S,
    ) -> Self {
        AgentPair {
            pos,
            vel,
            radius,
            other_pos,
            other_vel,
            other_radius,
            inv_time_horizon,
        }
    }

    /// The relative quantities every agent test and line is built from:
    /// `(p = p_B - p_A, v_rel = v_A - v_B, R = r_A + r_B, w = v_rel - p / tau)`.
    fn relative(&self) -> ([S; 2], [S; 2], S, [S; 2]) {
        let rel_pos = v2::sub(self.other_pos, self.pos);
        let rel_vel = v2::sub(self.vel, self.other_vel);
        let comb = self.radius + self.other_radius;
        let w = v2::sub(rel_vel, v2::scale(self.inv_time_horizon, rel_pos));
        (rel_pos, rel_vel, comb, w)
    }
}

/// RVO2 `Agent::computeNewVelocity`, agent part, for agent `A` of `pair`
/// against the other one: cut-off circle, left leg, right leg, or the
/// collision branch with `inv_time_step` when the discs already overlap.
/// `responsibility` is `0.5` in RVO2 (`point = vel + responsibility * u`).
///
/// Degenerate collision input where RVO2 divides by zero (`v_rel = p / dt`
/// exactly, e.g. two coincident agents with the same velocity) yields a finite
/// line pushing `A` away from the other agent along `-p` (or along `-x` when
/// `p = 0`).
pub fn agent_line<S: Real>(pair: &AgentPair<S>, inv_time_step: S, responsibility: S) -> Line<S> {
    agent_line_in_case(pair, inv_time_step, responsibility, &agent_case(pair))
}

/// Which branch of [`agent_line`] applies: each flag is `1` or `0` (a
/// [`Real`] condition).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentCase<S> {
    /// The discs do not overlap (`|p| > R`); else the collision branch.
    pub no_collision: S,
    /// Projection on the cut-off circle (given no collision); else a leg.
    pub on_circle: S,
    /// The left leg (given a leg); else the right leg.
    pub is_left: S,
}

impl AgentCase<f64> {
    /// The case as a small integer: 0 collision, 1 cut-off circle, 2 left
    /// leg, 3 right leg.
    pub fn code(&self) -> u8 {
        if self.no_collision == 0.0 {
            0
        } else if self.on_circle != 0.0 {
            1
        } else if self.is_left != 0.0 {
            2
        } else {
            3
        }
    }
}

/// The branch of [`agent_line`] for `pair` (RVO2's tests).
pub fn agent_case<S: Real>(pair: &AgentPair<S>) -> AgentCase<S> {
    let zero = S::cst(0.0);
    let (rel_pos, _, comb, w) = pair.relative();
    let dist_sq = v2::norm_sq(rel_pos);
    let comb_sq = comb * comb;
    let dot1 = v2::dot(w, rel_pos);
    AgentCase {
        no_collision: dist_sq.gt(comb_sq),
        on_circle: dot1
            .lt(zero)
            .and((dot1 * dot1).gt(comb_sq * v2::norm_sq(w))),
        is_left: v2::det(rel_pos, w).gt(zero),
    }
}

/// Signed margins of the tests of [`agent_case`]: `(|p|^2 - R^2,
/// -(w . p + R |w|), det(p, w))`, positive where `no_collision`, `on_circle`
/// and `is_left` hold (`w . p < -R |w|` is RVO2's `w . p < 0` and
/// `(w . p)^2 > R^2 |w|^2` in one smooth function). The predictor keeps a
/// frozen case's margins on their side as constraints.
pub fn agent_case_margins<S: Real>(pair: &AgentPair<S>) -> [S; 3] {
    let (rel_pos, _, comb, w) = pair.relative();
    [
        v2::norm_sq(rel_pos) - comb * comb,
        -(v2::dot(w, rel_pos) + comb * norm(w)),
        v2::det(rel_pos, w),
    ]
}

/// Distance kept from the boundary of a frozen ORCA case where the
/// half-plane jumps (collision test in m^2, leg side in m^2/s).
pub const REGION_EPS: f64 = 1e-6;

/// The rows that keep a frozen case, each `>= 0` inside its region: the
/// collision test's margin (`REGION_EPS` off its boundary), given no
/// collision the cut-off-circle test's, given a leg the leg side's
/// (`REGION_EPS` off), from the margins `m` of [`agent_case_margins`] and the
/// case flags `[no_collision, on_circle, is_left]`. A row that does not
/// apply, and every row where `on` is 0, is 1. The predictor's region
/// constraints (symbolic `S`) and the runtime's check of a case at the data
/// (`f64`, [`case_region_slack`]) both use it.
pub fn case_region_rows<S: Real>(on: S, flags: [S; 3], m: [S; 3]) -> [S; 3] {
    let (one, zero) = (S::cst(1.0), S::cst(0.0));
    let eps = S::cst(REGION_EPS);
    let side = |flag: S, m: S, e: S| S::if_else(flag, m - e, -m - e);
    let [nc, circ, left] = flags;
    [
        S::if_else(on, side(nc, m[0], eps), one),
        S::if_else(on * nc, side(circ, m[1], zero), one),
        S::if_else(on * nc * (one - circ), side(left, m[2], eps), one),
    ]
}

/// The smallest of the rows of [`case_region_rows`] that keep a frozen
/// `case` at the margins `m` (at most 1); negative where the state lies
/// outside the region the piece would require (on a boundary, to rounding).
pub fn case_region_slack(case: &AgentCase<f64>, m: [f64; 3]) -> f64 {
    let flags = [case.no_collision, case.on_circle, case.is_left];
    let [a, b, c] = case_region_rows(1.0, flags, m);
    a.min(b).min(c)
}

/// [`agent_line`] in a given branch: the formulas of `case`, whether or not
/// `pair` lies in that branch's region (every branch is finite everywhere).
/// With `case = agent_case(pair)` it is [`agent_line`]; the predictor freezes
/// the case during a solve so that its constraints are smooth.
pub fn agent_line_in_case<S: Real>(
    pair: &AgentPair<S>,
    inv_time_step: S,
    responsibility: S,
    case: &AgentCase<S>,
) -> Line<S> {
    let (rel_pos, rel_vel, comb, w) = pair.relative();
    let (vel, inv_time_horizon) = (pair.vel, pair.inv_time_horizon);
    let dist_sq = v2::norm_sq(rel_pos);
    let comb_sq = comb * comb;

    // --- no collision: w, from the cut-off centre to the relative velocity.
    let w_len_sq = v2::norm_sq(w);

    // Cut-off circle.
    let w_len = w_len_sq.max(S::cst(SQRT_FLOOR)).sqrt();
    let unit_w = v2::scale(S::cst(1.0) / w_len.max(S::cst(EPS_LEN)), w);
    let dir_circle = [unit_w[1], -unit_w[0]];
    let u_circle = v2::scale(comb * inv_time_horizon - w_len, unit_w);

    // Legs.
    let leg = (dist_sq - comb_sq).max(S::cst(SQRT_FLOOR)).sqrt();
    let inv_d = S::cst(1.0) / dist_sq.max(S::cst(EPS_SQ));
    let (px, py) = (rel_pos[0], rel_pos[1]);
    let dir_left = v2::scale(inv_d, [px * leg - py * comb, px * comb + py * leg]);
    let dir_right = v2::scale(inv_d, [-(px * leg + py * comb), -(-px * comb + py * leg)]);
    let dir_leg = v2::select(case.is_left, dir_left, dir_right);
    let u_leg = v2::sub(v2::scale(v2::dot(rel_vel, dir_leg), dir_leg), rel_vel);

    // --- collision: cut-off circle of the time step.
    let w_c = v2::sub(rel_vel, v2::scale(inv_time_step, rel_pos));
    let w_c_len = norm(w_c);
    let fallback = normalize_or(neg(rel_pos), [S::cst(-1.0), S::cst(0.0)]);
    let unit_w_c = normalize_or(w_c, fallback);
    let dir_coll = [unit_w_c[1], -unit_w_c[0]];
    let u_coll = v2::scale(comb * inv_time_step - w_c_len, unit_w_c);

    let dir = v2::select(
        case.no_collision,
        v2::select(case.on_circle, dir_circle, dir_leg),
        dir_coll,
    );
    let u = v2::select(
        case.no_collision,
        v2::select(case.on_circle, u_circle, u_leg),
        u_coll,
    );
    Line {
        point: v2::add(vel, v2::scale(responsibility, u)),
        direction: dir,
    }
}

/// Left leg direction from a vertex at relative position `rel`
/// (RVO2's `leftLegDirection`), guarded.
fn left_leg<S: Real>(rel: [S; 2], radius: S, r_sq: S) -> [S; 2] {
    let d_sq = v2::norm_sq(rel);
    let leg = (d_sq - r_sq).max(S::cst(SQRT_FLOOR)).sqrt();
    let inv = S::cst(1.0) / d_sq.max(S::cst(EPS_SQ));
    v2::scale(
        inv,
        [
            rel[0] * leg - rel[1] * radius,
            rel[0] * radius + rel[1] * leg,
        ],
    )
}

/// Right leg direction from a vertex at relative position `rel`
/// (RVO2's `rightLegDirection`), guarded.
fn right_leg<S: Real>(rel: [S; 2], radius: S, r_sq: S) -> [S; 2] {
    let d_sq = v2::norm_sq(rel);
    let leg = (d_sq - r_sq).max(S::cst(SQRT_FLOOR)).sqrt();
    let inv = S::cst(1.0) / d_sq.max(S::cst(EPS_SQ));
    v2::scale(
        inv,
        [
            rel[0] * leg + rel[1] * radius,
            -rel[0] * radius + rel[1] * leg,
        ],
    )
}

/// The ORCA line of one directed obstacle edge (RVO2's obstacle loop body for
/// one obstacle neighbour, without the "already covered" test), for an agent
/// at `pos` with velocity `vel` and `radius`, `inv_time_horizon_obst =
/// 1 / tau_obst`. The agent is assumed to be on the right of the edge (RVO2's
/// kd-tree query guarantees it; [`segment_line`] makes that choice).
///
/// Returns `(line, active)`: `active` is 1 where RVO2 adds the line, 0 where
/// it adds none (right-vertex collision handled by the next edge, velocity
/// projected on a foreign leg). A (nearly) zero-length edge is treated as a
/// point obstacle: both legs come from the one vertex, as in RVO2's oblique
/// view.
pub fn edge_line<S: Real>(
    pos: [S; 2],
    vel: [S; 2],
    radius: S,
    inv_time_horizon_obst: S,
    e: &Edge<S>,
) -> (Line<S>, S) {
    let zero = S::cst(0.0);
    let one = S::cst(1.0);
    let origin = [zero, zero];
    let rel1 = v2::sub(e.p1, pos);
    let rel2 = v2::sub(e.p2, pos);
    let dist_sq1 = v2::norm_sq(rel1);
    let dist_sq2 = v2::norm_sq(rel2);
    let r_sq = radius * radius;
    let ov = v2::sub(e.p2, e.p1);
    let ov_sq = v2::norm_sq(ov);
    let is_point = ov_sq.lt(S::cst(POINT_SQ));
    let s = S::if_else(
        is_point,
        zero,
        -v2::dot(rel1, ov) / ov_sq.max(S::cst(EPS_SQ)),
    );
    let dist_sq_line = v2::norm_sq(v2::sub(neg(rel1), v2::scale(s, ov)));

    // Collisions.
    let coll_left = s.lt(zero).and(dist_sq1.le(r_sq));
    let coll_right = s.gt(one).and(dist_sq2.le(r_sq));
    let coll_seg = s.ge(zero).and(s.lt(one)).and(dist_sq_line.le(r_sq));
    let line_coll_left = Line {
        point: origin,
        direction: normalize_or(perp(rel1), neg(e.dir)),
    };
    let line_coll_right = Line {
        point: origin,
        direction: normalize_or(perp(rel2), neg(e.dir)),
    };
    let active_coll_right = v2::det(rel2, e.next_dir).ge(zero);
    let line_coll_seg = Line {
        point: origin,
        direction: neg(e.dir),
    };

    // No collision. Oblique views: one vertex defines both legs.
    let obl_left = s.lt(zero).and(dist_sq_line.le(r_sq));
    let obl_right = s.gt(one).and(dist_sq_line.le(r_sq)).and(obl_left.not());
    let same = obl_left.or(obl_right).or(is_point);
    // RVO2 re-points obstacle1 / obstacle2 in the oblique cases.
    let q1 = v2::select(obl_right, e.p2, e.p1);
    let q2 = v2::select(obl_left, e.p1, e.p2);
    let relq1 = v2::sub(q1, pos);
    let relq2 = v2::sub(q2, pos);
    let left_neighbor_dir = v2::select(obl_right, e.dir, e.prev_dir);
    let o2_dir = v2::select(obl_left, e.dir, e.next_dir);
    let ll0 = left_leg(relq1, radius, r_sq);
    let rl0 = right_leg(relq2, radius, r_sq);

    // Foreign legs: a leg pointing into the neighbouring edge is replaced by it.
    let left_foreign = v2::det(ll0, neg(left_neighbor_dir)).ge(zero);
    let ll = v2::select(left_foreign, neg(left_neighbor_dir), ll0);
    let right_foreign = v2::det(rl0, o2_dir).le(zero);
    let rl = v2::select(right_foreign, o2_dir, rl0);

    // Cut-off centres and the projection of the velocity.
    let lc = v2::scale(inv_time_horizon_obst, relq1);
    let rc = v2::scale(inv_time_horizon_obst, relq2);
    let cv = v2::sub(rc, lc);
    let vl = v2::sub(vel, lc);
    let vr = v2::sub(vel, rc);
    let t = S::if_else(
        same,
        S::cst(0.5),
        v2::dot(vl, cv) / v2::norm_sq(cv).max(S::cst(EPS_SQ)),
    );
    let t_left = v2::dot(vl, ll);
    let t_right = v2::dot(vr, rl);
    let rad_o = radius * inv_time_horizon_obst;

    let circle_line = |center: [S; 2], w: [S; 2]| {
        let unit_w = normalize_or(w, perp(e.dir));
        Line {
            direction: [unit_w[1], -unit_w[0]],
            point: v2::add(center, v2::scale(rad_o, unit_w)),
        }
    };
    let on_left_circle = t
        .lt(zero)
        .and(t_left.lt(zero))
        .or(same.and(t_left.lt(zero)).and(t_right.lt(zero)));
    let on_right_circle = t.gt(one).and(t_right.lt(zero));
    let line_left_circle = circle_line(lc, vl);
    let line_right_circle = circle_line(rc, vr);

    // Nearest of cut-off line, left leg, right leg.
    let big = S::cst(BIG);
    let dist_cut = S::if_else(
        t.lt(zero).or(t.gt(one)).or(same),
        big,
        v2::norm_sq(v2::sub(vel, v2::add(lc, v2::scale(t, cv)))),
    );
    let dist_left = S::if_else(
        t_left.lt(zero),
        big,
        v2::norm_sq(v2::sub(vel, v2::add(lc, v2::scale(t_left, ll)))),
    );
    let dist_right = S::if_else(
        t_right.lt(zero),
        big,
        v2::norm_sq(v2::sub(vel, v2::add(rc, v2::scale(t_right, rl)))),
    );
    let pick_cut = dist_cut.le(dist_left).and(dist_cut.le(dist_right));
    let pick_left = dist_left.le(dist_right);
    let cut_dir = neg(e.dir);
    let line_cut = Line {
        direction: cut_dir,
        point: v2::add(lc, v2::scale(rad_o, perp(cut_dir))),
    };
    let line_left = Line {
        direction: ll,
        point: v2::add(lc, v2::scale(rad_o, perp(ll))),
    };
    let rl_dir = neg(rl);
    let line_right = Line {
        direction: rl_dir,
        point: v2::add(rc, v2::scale(rad_o, perp(rl_dir))),
    };

    // Assemble in RVO2's order of precedence.
    let sel = Line::select;
    let line = sel(
        coll_left,
        line_coll_left,
        sel(
            coll_right,
            line_coll_right,
            sel(
                coll_seg,
                line_coll_seg,
                sel(
                    on_left_circle,
                    line_left_circle,
                    sel(
                        on_right_circle,
                        line_right_circle,
                        sel(pick_cut, line_cut, sel(pick_left, line_left, line_right)),
                    ),
                ),
            ),
        ),
    );
    let active_free = S::if_else(
        on_left_circle.or(on_right_circle).or(pick_cut),
        one,
        S::if_else(pick_left, left_foreign.not(), right_foreign.not()),
    );
    let active = S::if_else(
        coll_left,
        one,
        S::if_else(
            coll_right,
            active_coll_right,
            S::if_else(coll_seg, one, active_free),
        ),
    );
    (line, active)
}

/// RVO2's obstacle part for ONE 2-vertex obstacle (segment `a`-`b`, both
/// vertices convex), including the choice of the directed edge RVO2's
/// obstacle kd-tree would hand the agent: `a -> b` when the agent is strictly
/// on its right (`det(a - pos, b - a) < 0`), else `b -> a` when strictly on
/// that one's right, else none (collinear agent, `active = 0`). For a 2-vertex
/// obstacle the neighbouring edges of `a -> b` are both `b -> a`.
///
/// Returns `(line, active)`; see [`edge_line`]. It does not apply the range
/// filter nor the "already covered" test (the simulator does those).
///
/// A zero-length segment (`a == b`) is a point obstacle: it is given the
/// direction perpendicular to `a - pos` that puts the agent on its right,
/// so the line is finite and the point is avoided like a convex vertex.
pub fn segment_line<S: Real>(
    pos: [S; 2],
    vel: [S; 2],
    radius: S,
    inv_time_horizon_obst: S,
    a: [S; 2],
    b: [S; 2],
) -> (Line<S>, S) {
    let zero = S::cst(0.0);
    let one = S::cst(1.0);
    let ov = v2::sub(b, a);
    let rel_a = v2::sub(a, pos);
    let rel_b = v2::sub(b, pos);
    let is_point = v2::norm_sq(ov).lt(S::cst(POINT_SQ));
    // leftOf(a, b, pos) = det(a - pos, b - a); leftOf(b, a, pos) = det(b - pos, a - b).
    let use_ab = v2::det(rel_a, ov).lt(zero);
    let use_ba = v2::det(rel_b, neg(ov)).lt(zero).and(use_ab.not());
    let d = normalize_or(ov, [one, zero]);
    let d_point = normalize_or([rel_a[1], -rel_a[0]], [zero, -one]);
    let dir_seg = v2::select(use_ab, d, neg(d));
    let dir = v2::select(is_point, d_point, dir_seg);
    let edge = Edge {
        p1: v2::select(is_point.or(use_ab), a, b),
        p2: v2::select(is_point.or(use_ab), b, a),
        dir,
        prev_dir: neg(dir),
        next_dir: neg(dir),
    };
    let (line, active) = edge_line(pos, vel, radius, inv_time_horizon_obst, &edge);
    let seen = is_point.or(use_ab).or(use_ba);
    (line, S::if_else(seen, active, zero))
}

#[cfg(test)]
mod tests {
    #[test]
    fn case_region_slack_is_the_smallest_kept_margin() {
        let case = |nc: f64, circ: f64, left: f64| AgentCase {
            no_collision: nc,
            on_circle: circ,
            is_left: left,
        };
        // a collision: only the collision margin counts, with REGION_EPS
        assert_eq!(
            case_region_slack(&case(0.0, 1.0, 1.0), [-0.5, 9.0, 9.0]),
            0.5 - REGION_EPS
        );
        // cut-off circle: the circle margin has no eps
        assert_eq!(
            case_region_slack(&case(1.0, 1.0, 0.0), [2.0, 0.25, -9.0]),
            0.25
        );
        // a left leg: collision, circle (on the leg side) and leg margins
        assert_eq!(
            case_region_slack(&case(1.0, 0.0, 1.0), [2.0, -0.5, 0.1]),
            0.1 - REGION_EPS
        );
        // exactly on the collision boundary: outside the frozen region
        assert!(case_region_slack(&case(1.0, 1.0, 0.0), [0.0, 1.0, 0.0]) < 0.0);
        // agrees in sign with the case of the state wherever it is clear
        let (p, v, r, q, w) = ([0.0, 0.0], [1.0, 0.0], 0.3, [3.0, 0.2], [-1.0, 0.0]);
        let m = agent_case_margins(&AgentPair::new(p, v, r, q, w, r, 0.5));
        let c = agent_case(&AgentPair::new(p, v, r, q, w, r, 0.5));
        assert!(case_region_slack(&c, m) > 0.0);
    }

    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }
    fn assert_vec(a: [f64; 2], b: [f64; 2], tol: f64) {
        assert!(
            close(a[0], b[0], tol) && close(a[1], b[1], tol),
            "{a:?} != {b:?}"
        );
    }
    fn unit(l: &Line<f64>) {
        assert!(close(v2::norm_sq(l.direction), 1.0, 1e-12), "{l:?}");
        assert!(l.point[0].is_finite() && l.point[1].is_finite());
    }
    fn permitted(l: &Line<f64>, v: [f64; 2]) -> f64 {
        v2::det(l.direction, v2::sub(v, l.point))
    }

    /// Is `w` (relative velocity) inside the truncated VO of a disc at `p`
    /// with combined radius `r` and horizon `tau`?
    fn in_agent_vo(w: [f64; 2], p: [f64; 2], r: f64, tau: f64) -> bool {
        // min over t in (0, tau] of |w t - p| - r t < 0  (a convex function of t).
        let ww = v2::norm_sq(w);
        let t_star = if ww > 0.0 {
            (v2::dot(w, p) / ww).clamp(1e-9, tau)
        } else {
            tau
        };
        (0..=2000)
            .map(|k| 1e-9 + (tau - 1e-9) * k as f64 / 2000.0)
            .chain(std::iter::once(t_star))
            .any(|t| v2::norm_sq(v2::sub(v2::scale(t, w), p)).sqrt() < r)
    }

    /// The agent line with full responsibility touches the VO boundary and
    /// excludes its interior (samples on a grid of relative velocities).
    fn check_agent_separates(pos: [f64; 2], vel: [f64; 2], op: [f64; 2], ov: [f64; 2], r: f64) {
        let tau = 2.0;
        let l = agent_line(&AgentPair::new(pos, vel, r, op, ov, r, 1.0 / tau), 4.0, 1.0);
        unit(&l);
        let p = v2::sub(op, pos);
        for i in -40..=40 {
            for j in -40..=40 {
                let w = [i as f64 * 0.1, j as f64 * 0.1];
                if in_agent_vo(w, p, 2.0 * r, tau) {
                    let v = v2::add(w, ov);
                    assert!(
                        permitted(&l, v) <= 1e-9,
                        "VO point {v:?} permitted by {l:?}"
                    );
                }
            }
        }
        // point - other_vel lies on the VO boundary.
        let b = v2::sub(l.point, ov);
        let n = [-l.direction[1], l.direction[0]];
        assert!(in_agent_vo(v2::sub(b, v2::scale(1e-6, n)), p, 2.0 * r, tau));
        assert!(!in_agent_vo(
            v2::add(b, v2::scale(1e-6, n)),
            p,
            2.0 * r,
            tau
        ));
    }

    #[test]
    fn agent_cutoff_circle() {
        // Other agent 3 m ahead, slow approach: w points back from the cut-off disc.
        let l = agent_line(
            &AgentPair::new(
                [0.0, 0.0],
                [0.1, 0.0],
                0.3,
                [3.0, 0.0],
                [0.0, 0.0],
                0.3,
                0.5,
            ),
            4.0,
            0.5,
        );
        // w = (0.1 - 1.5, 0) = (-1.4, 0): unit_w = (-1, 0), direction (0, 1),
        // u = (0.6*0.5 - 1.4) * (-1, 0) = (1.1, 0); point = (0.1 + 0.55, 0).
        assert_vec(l.direction, [0.0, 1.0], 1e-12);
        assert_vec(l.point, [0.65, 0.0], 1e-12);
        check_agent_separates([0.0, 0.0], [0.1, 0.0], [3.0, 0.0], [0.0, 0.0], 0.3);
    }

    #[test]
    fn agent_left_and_right_legs() {
        // Fast approach slightly off-axis: the legs are active.
        for (vy, left) in [(0.2, true), (-0.2, false)] {
            let vel = [2.0, vy];
            let l = agent_line(
                &AgentPair::new([0.0, 0.0], vel, 0.3, [3.0, 0.0], [0.0, 0.0], 0.3, 0.5),
                4.0,
                0.5,
            );
            let p = [3.0_f64, 0.0];
            let w = v2::sub(vel, v2::scale(0.5, p));
            assert_eq!(v2::det(p, w) > 0.0, left);
            // The leg direction makes the angle asin(R/|p|) with p.
            let ang = (0.6_f64 / 3.0).asin();
            let expect = if left {
                [ang.cos(), ang.sin()]
            } else {
                [-ang.cos(), ang.sin()]
            };
            assert_vec(l.direction, expect, 1e-12);
            check_agent_separates([0.0, 0.0], vel, p, [0.0, 0.0], 0.3);
        }
    }

    #[test]
    fn agent_collision_branch() {
        // Overlapping agents (0.4 m apart, radii 0.3): cut-off circle of the time step.
        let l = agent_line(
            &AgentPair::new(
                [0.0, 0.0],
                [0.0, 0.0],
                0.3,
                [0.4, 0.0],
                [0.0, 0.0],
                0.3,
                0.5,
            ),
            4.0,
            0.5,
        );
        // w = -(4 * 0.4, 0) = (-1.6, 0); u = (0.6*4 - 1.6) * (-1, 0) = (-0.8, 0).
        assert_vec(l.direction, [0.0, 1.0], 1e-12);
        assert_vec(l.point, [-0.4, 0.0], 1e-12);
        // Coincident agents with equal velocities: finite, pushes along -x.
        let l = agent_line(
            &AgentPair::new(
                [1.0, 1.0],
                [0.5, 0.0],
                0.3,
                [1.0, 1.0],
                [0.5, 0.0],
                0.3,
                0.5,
            ),
            4.0,
            0.5,
        );
        unit(&l);
        assert_vec(l.direction, [0.0, 1.0], 1e-12);
        assert_vec(l.point, [0.5 - 0.5 * 2.4, 0.0], 1e-12);
    }

    #[test]
    fn agent_line_random_cases_separate() {
        // Deterministic pseudo-random sweep (splitmix64) over non-colliding pairs.
        let mut state = 0x1234_5678_9abc_def0_u64;
        let mut rnd = move || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut done = 0;
        while done < 40 {
            let op = [3.0 * rnd(), 3.0 * rnd()];
            if v2::norm_sq(op) <= 0.7 * 0.7 {
                continue;
            }
            let vel = [1.5 * rnd(), 1.5 * rnd()];
            let ov = [1.5 * rnd(), 1.5 * rnd()];
            check_agent_separates([0.0, 0.0], vel, op, ov, 0.3);
            done += 1;
        }
    }

    #[test]
    fn halfplane_matches_det() {
        let l = Line {
            point: [0.3, -0.2],
            direction: [0.6, 0.8],
        };
        let (n, b) = l.halfplane();
        for v in [[1.0, 0.0], [-1.0, 2.0], [0.3, -0.2], [0.0, -3.0]] {
            assert!(close(v2::dot(n, v) - b, permitted(&l, v), 1e-12));
        }
    }

    const TAU_O: f64 = 0.5;

    fn seg(pos: [f64; 2], vel: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (Line<f64>, f64) {
        let (l, act) = segment_line(pos, vel, 0.3, 1.0 / TAU_O, a, b);
        unit(&l);
        (l, act)
    }

    #[test]
    fn segment_collision_cases() {
        let (a, b) = ([-1.0, 1.0], [1.0, 1.0]);
        // Agent under the segment, touching it: segment collision, the line
        // through the origin forbids moving up.
        let (l, act) = seg([0.0, 0.8], [0.0, 0.0], a, b);
        assert_eq!(act, 1.0);
        assert_vec(l.point, [0.0, 0.0], 1e-12);
        assert!(permitted(&l, [0.0, -0.1]) > 0.0 && permitted(&l, [0.0, 0.1]) < 0.0);
        // Edge a->b: agent below is on its right.
        assert_vec(l.direction, [-1.0, 0.0], 1e-12);
        // Agent above the segment: edge b->a is chosen.
        let (l, act) = seg([0.0, 1.2], [0.0, 0.0], a, b);
        assert_eq!(act, 1.0);
        assert_vec(l.direction, [1.0, 0.0], 1e-12);
        assert!(permitted(&l, [0.0, 0.1]) > 0.0);
        // Touching the left vertex (s < 0): line perpendicular to the vertex direction.
        let (l, act) = seg([-1.2, 0.9], [0.0, 0.0], a, b);
        assert_eq!(act, 1.0);
        let rel = v2::sub(a, [-1.2, 0.9]);
        assert!(close(v2::dot(l.direction, rel), 0.0, 1e-12));
        assert!(permitted(&l, v2::scale(-1.0, rel)) > 0.0);
        assert!(permitted(&l, rel) < 0.0);
        // Touching the right vertex (s > 1): added (the neighbour b->a does not see the agent).
        let (l, act) = seg([1.2, 0.9], [0.0, 0.0], a, b);
        assert_eq!(act, 1.0);
        let rel = v2::sub(b, [1.2, 0.9]);
        assert!(close(v2::dot(l.direction, rel), 0.0, 1e-12));
        assert!(permitted(&l, rel) < 0.0);
    }

    #[test]
    fn right_vertex_collision_left_to_next_edge() {
        // A chain bending back: the right-vertex collision is left to the next edge.
        let e = Edge {
            p1: [-1.0, 1.0],
            p2: [1.0, 1.0],
            dir: [1.0, 0.0],
            prev_dir: [-1.0, 0.0],
            next_dir: [0.0, 1.0],
        };
        let (_, act) = edge_line([1.2, 0.9], [0.0, 0.0], 0.3, 2.0, &e);
        assert_eq!(act, 0.0);
    }

    #[test]
    fn segment_cutoff_line_and_circles() {
        let (a, b) = ([-1.0, 1.0], [1.0, 1.0]);
        // Far below, slow, heading up: projects on the cut-off line.
        let (l, act) = seg([0.0, 0.0], [0.0, 0.1], a, b);
        assert_eq!(act, 1.0);
        assert_vec(l.direction, [-1.0, 0.0], 1e-12);
        // point = leftCutoff + r/tau * perp(dir): y = 2*1 - 0.6 = 1.4.
        assert!(close(l.point[1], 1.4, 1e-12));
        // Below and left of the left vertex, moving left-down: left cut-off circle.
        let pos = [-1.5, 0.0];
        let vel = [-0.5, -0.5];
        let (l, act) = seg(pos, vel, a, b);
        assert_eq!(act, 1.0);
        let lc = v2::scale(2.0, v2::sub(a, pos));
        assert!(close(v2::norm_sq(v2::sub(l.point, lc)).sqrt(), 0.6, 1e-12));
        // Mirror: right cut-off circle.
        let pos = [1.5, 0.0];
        let vel = [0.5, -0.5];
        let (l, act) = seg(pos, vel, a, b);
        assert_eq!(act, 1.0);
        let rc = v2::scale(2.0, v2::sub(b, pos));
        assert!(close(v2::norm_sq(v2::sub(l.point, rc)).sqrt(), 0.6, 1e-12));
    }

    #[test]
    fn segment_legs_and_foreign_legs() {
        let (a, b) = ([-1.0, 1.0], [1.0, 1.0]);
        // Fast towards the left of the segment: left leg (from vertex a).
        let pos = [0.0, 0.0];
        let vel = [-3.0, 2.5];
        let (l, act) = seg(pos, vel, a, b);
        assert_eq!(act, 1.0);
        let ll = left_leg(v2::sub(a, pos), 0.3, 0.09);
        assert_vec(l.direction, ll, 1e-12);
        // Mirror: right leg (from vertex b), direction = -rightLeg.
        let vel = [3.0, 2.5];
        let (l, act) = seg(pos, vel, a, b);
        assert_eq!(act, 1.0);
        let rl = right_leg(v2::sub(b, pos), 0.3, 0.09);
        assert_vec(l.direction, v2::scale(-1.0, rl), 1e-12);
    }

    #[test]
    fn foreign_leg_adds_no_line() {
        // An edge split by RVO2's kd-tree: the next edge continues straight on, so
        // the right leg of p2 points into it and is replaced by the edge itself;
        // a velocity projecting on that foreign leg adds no line.
        let e = Edge {
            p1: [-1.0, 1.0],
            p2: [0.0, 1.0],
            dir: [1.0, 0.0],
            prev_dir: [-1.0, 0.0],
            next_dir: [1.0, 0.0],
        };
        let (_, act) = edge_line([-3.0, 0.5], [7.0, 0.5], 0.3, 2.0, &e);
        assert_eq!(act, 0.0);
        // Projecting on the (own) left leg instead: added.
        let ll = left_leg([2.0, 0.5], 0.3, 0.09);
        let vel = v2::add([4.0, 1.0], v2::scale(2.0, ll));
        let (l, act) = edge_line([-3.0, 0.5], vel, 0.3, 2.0, &e);
        assert_eq!(act, 1.0);
        assert_vec(l.direction, ll, 1e-12);
    }

    #[test]
    fn segment_oblique_views() {
        let (a, b) = ([-1.0, 1.0], [1.0, 1.0]);
        // Beyond the left end, within radius of the supporting line: oblique, vertex a.
        let pos = [-2.0, 0.8];
        let (l, act) = seg(pos, [-0.5, 0.0], a, b);
        assert_eq!(act, 1.0);
        assert!(l.point[0].is_finite());
        // Moving away from a: left cut-off circle around 2*(a - pos).
        let lc = v2::scale(2.0, v2::sub(a, pos));
        assert!(close(v2::norm_sq(v2::sub(l.point, lc)).sqrt(), 0.6, 1e-12));
        // Beyond the right end: oblique, vertex b.
        let pos = [2.0, 0.8];
        let (l, act) = seg(pos, [0.5, 0.0], a, b);
        assert_eq!(act, 1.0);
        let rc = v2::scale(2.0, v2::sub(b, pos));
        assert!(close(v2::norm_sq(v2::sub(l.point, rc)).sqrt(), 0.6, 1e-12));
    }

    #[test]
    fn collinear_agent_gets_no_line() {
        let (_, act) = seg([-3.0, 1.0], [1.0, 0.0], [-1.0, 1.0], [1.0, 1.0]);
        assert_eq!(act, 0.0);
    }

    #[test]
    fn point_obstacle_is_finite_and_sensible() {
        let p = [1.0, 0.0];
        // Fast at the point (inside its VO): the line forbids going straight on.
        let (l, act) = seg([0.0, 0.0], [3.0, 0.1], p, p);
        assert_eq!(act, 1.0);
        assert!(permitted(&l, [3.0, 0.0]) < 0.0);
        assert!(permitted(&l, [-1.0, 0.0]) > 0.0);
        // Touching: the line through the origin forbids approaching.
        let (l, act) = seg([0.8, 0.0], [0.0, 0.0], p, p);
        assert_eq!(act, 1.0);
        assert_vec(l.point, [0.0, 0.0], 1e-12);
        assert!(permitted(&l, [0.1, 0.0]) < 0.0 && permitted(&l, [-0.1, 0.0]) > 0.0);
        // The agent exactly on the point: still finite.
        let (l, _) = seg(p, [0.0, 0.0], p, p);
        unit(&l);
        // Slow and far: moving away, the cut-off circle (never NaN).
        let (l, act) = seg([0.0, 0.0], [-0.2, 0.1], p, p);
        assert_eq!(act, 1.0);
        let c = v2::scale(2.0, p);
        assert!(close(v2::norm_sq(v2::sub(l.point, c)).sqrt(), 0.6, 1e-12));
    }

    #[test]
    fn everything_finite_on_a_grid() {
        let (a, b) = ([-1.0, 1.0], [1.0, 1.0]);
        for i in -12..=12 {
            for j in -12..=12 {
                let pos = [i as f64 * 0.25, j as f64 * 0.25];
                for vel in [[0.0, 0.0], [1.0, 0.5], [-0.3, -1.2]] {
                    for (pa, pb) in [(a, b), (a, a)] {
                        let (l, act) = segment_line(pos, vel, 0.3, 2.0, pa, pb);
                        assert!(act == 0.0 || act == 1.0);
                        unit(&l);
                    }
                    let l = agent_line(
                        &AgentPair::new(pos, vel, 0.3, [0.0, 1.0], [0.2, 0.0], 0.3, 0.5),
                        4.0,
                        0.5,
                    );
                    unit(&l);
                }
            }
        }
    }
}
