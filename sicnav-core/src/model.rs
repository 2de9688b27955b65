//! Small pieces of the MPC model shared by the code generator (traced),
//! the runtime (initial guesses, post-processing) and the simulator.
use crate::real::{v2, Real};

/// One step of the kinematic unicycle of problem.md: state
/// `(x, y, theta, v, omega, v_dot, omega_dot)`, input `(v_cmd, omega_cmd)`:
/// `theta+ = theta + dt w`, `x+ = x + dt v cos(theta+)`, `y+ = y + dt v sin(theta+)`,
/// `v+ = v_cmd`, `omega+ = w_cmd`, `v_dot+ = (v_cmd - v)/dt`, `omega_dot+ = (w_cmd - omega)/dt`.
pub fn robot_step<S: Real>(x: &[S], u: &[S], dt: f64) -> [S; 7] {
    let dts = S::cst(dt);
    let inv_dt = S::cst(1.0 / dt);
    let th = x[2] + dts * u[1];
    [
        x[0] + dts * u[0] * th.cos(),
        x[1] + dts * u[0] * th.sin(),
        th,
        u[0],
        u[1],
        (u[0] - x[3]) * inv_dt,
        (u[1] - x[4]) * inv_dt,
    ]
}

/// Squared distance from `p` to the segment `a-b` (a point when `a = b`).
pub fn dist_sq_point_segment<S: Real>(p: [S; 2], a: [S; 2], b: [S; 2]) -> S {
    let ab = v2::sub(b, a);
    let len_sq = v2::norm_sq(ab).max(S::cst(1e-12));
    let s = (v2::dot(v2::sub(p, a), ab) / len_sq)
        .max(S::cst(0.0))
        .min(S::cst(1.0));
    let c = v2::add(a, v2::scale(s, ab));
    v2::norm_sq(v2::sub(p, c))
}

/// Squared clearance of `p` to segment `a`-`b` kept on one side:
/// `e^2 + s |s|`, with `s` the distance to the segment's line signed towards
/// `side` (`+1`: left of `a -> b`, `-1`: right) and `e` the distance along the
/// line beyond the nearer end (0 where `p` projects inside the segment). On
/// the robot's side it is the squared distance to the segment; across the
/// line it is negative within the span and within 45 degrees past the ends,
/// so a plan cannot jump over a wall between two steps, and it is
/// continuous everywhere (a wall can still be walked around). `side = 0`:
/// the squared distance.
pub fn sided_dist_sq_point_segment<S: Real>(p: [S; 2], a: [S; 2], b: [S; 2], side: S) -> S {
    let zero = S::cst(0.0);
    let ab = v2::sub(b, a);
    let len_sq = v2::norm_sq(ab).max(S::cst(1e-12));
    let len = len_sq.sqrt();
    let t = v2::dot(v2::sub(p, a), ab) / len_sq;
    let beyond = (-t).max(t - S::cst(1.0)).max(zero) * len;
    let s = v2::det(ab, v2::sub(p, a)) / len;
    let sided = S::if_else(side.sq().gt(zero), side * s * (side * s).abs(), s.sq());
    beyond.sq() + sided
}

/// The robot's and a human's positions at the middle of the step that ends at
/// `t+1`, in the MPC model: the unicycle moves on the chord from `p_t` to
/// `p_{t+1}` (its heading and speed are constant over the step), a human at its
/// step velocity `v_{t+1}` (`p_{t+1} = p_t + dt v_{t+1}`), so the midpoint is
/// `p_{t+1} - dt/2 v_{t+1}`; returns `(robot, human)`.
pub fn step_midpoints<S: Real>(
    robot_prev: [S; 2],
    robot_next: [S; 2],
    human_next: [S; 2],
    human_vel: [S; 2],
    dt: f64,
) -> ([S; 2], [S; 2]) {
    let half = S::cst(0.5);
    let hdt = S::cst(0.5 * dt);
    (
        [
            half * (robot_prev[0] + robot_next[0]),
            half * (robot_prev[1] + robot_next[1]),
        ],
        [
            human_next[0] - hdt * human_vel[0],
            human_next[1] - hdt * human_vel[1],
        ],
    )
}

/// The side (`+1` left of `a -> b`, `-1` right, `0` on its line within
/// `1e-6` m or degenerate) of `p` for [`sided_dist_sq_point_segment`].
pub fn segment_side(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len = (ab[0] * ab[0] + ab[1] * ab[1]).sqrt();
    if len.is_nan() || len <= 1e-9 {
        return 0.0;
    }
    let d = (ab[0] * (p[1] - a[1]) - ab[1] * (p[0] - a[0])) / len;
    if d > 1e-6 {
        1.0
    } else if d < -1e-6 {
        -1.0
    } else {
        0.0
    }
}

/// Preferred velocity of a human at `pos` heading to its intended `goal` at
/// `speed`, capped by `v_max` and, near the goal, by
/// `ARRIVAL_CAP * dist / dt` (it slows down instead of walking past).
pub fn pref_velocity<S: Real>(pos: [S; 2], goal: [S; 2], speed: S, v_max: S, dt: f64) -> [S; 2] {
    let d = v2::sub(goal, pos);
    let dist = (v2::norm_sq(d) + S::cst(1e-12)).sqrt();
    let s = speed.min(v_max).min(S::cst(ARRIVAL_CAP / dt) * dist);
    v2::scale(s / dist, d)
}

/// Factor of the arrival cap `ARRIVAL_CAP * dist / dt` of [`pref_velocity`].
///
/// Not 1: the intended goal is `p + T_intent v` with `T_intent` (2 s) equal to
/// the MPC horizon, so a human walking unobstructed at its speed is exactly
/// `speed * dt` from its goal at the last step, where a cap `dist / dt` ties
/// with `speed`. The optimum of most problems then sat on the kink of the
/// `min` (its derivative jumps from ~0 to `-1/dt`), and Newton's method could
/// alternate between the two branches without converging. With 1.25 the cap
/// binds only for a human more than a fifth of a step ahead of its schedule
/// (ORCA slows humans down, it rarely speeds them up), and the values are
/// those of a cap at 1 wherever neither binds; a human the cap does catch
/// steps a quarter of the remaining distance past its goal and comes back.
pub const ARRIVAL_CAP: f64 = 1.25;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn midpoints_catch_a_pass_between_two_instants() {
        // A human walks at 1.5 m/s past a robot driving at 0.95 m/s the other
        // way, 0.4 m apart laterally: clear at both instants, in contact midway.
        let dt = 0.25;
        let x0 = [0.0, 0.0, 0.0, 0.95, 0.0, 0.0, 0.0];
        let x1 = robot_step(&x0, &[0.95, 0.0], dt);
        let vh = [-1.5, 0.0];
        let h0 = [0.30625, 0.4];
        let h1 = [h0[0] + dt * vh[0], h0[1] + dt * vh[1]];
        let r = 0.25 + 0.25;
        let d = |a: [f64; 2], b: [f64; 2]| v2::norm_sq(v2::sub(a, b)).sqrt();
        assert!(d([x0[0], x0[1]], h0) > r && d([x1[0], x1[1]], h1) > r);
        let (mr, mh) = step_midpoints([x0[0], x0[1]], [x1[0], x1[1]], h1, vh, dt);
        assert!(d(mr, mh) < r, "{}", d(mr, mh));
        // the midpoints are the positions at t + dt/2 of both linear motions
        assert!((mr[0] - 0.5 * dt * 0.95).abs() < 1e-12 && mr[1].abs() < 1e-12);
        assert!((mh[0] - (h0[0] + 0.5 * dt * vh[0])).abs() < 1e-12);
    }

    #[test]
    fn sided_clearance_keeps_the_robot_on_its_side() {
        let (a, b) = ([0.0, 0.0], [4.0, 0.0]);
        let start = [1.0, 0.5];
        let side = segment_side(start, a, b);
        assert_eq!(side, 1.0);
        assert_eq!(segment_side([1.0, -0.5], a, b), -1.0);
        assert_eq!(segment_side([1.0, 0.0], a, b), 0.0);
        // on the robot's side: the squared distance
        for p in [[1.0, 0.5], [3.9, 2.0], [0.1, 0.01]] {
            let d = sided_dist_sq_point_segment(p, a, b, side);
            assert!((d - dist_sq_point_segment(p, a, b)).abs() < 1e-12, "{p:?}");
        }
        // across the wall within its span: negative, deeper is worse
        let d1 = sided_dist_sq_point_segment([1.0, -0.1], a, b, side);
        let d2 = sided_dist_sq_point_segment([1.0, -0.5], a, b, side);
        assert!(d1 < 0.0 && d2 < d1, "{d1} {d2}");
        // beyond the ends on the robot's side, and with side 0: the plain
        // squared distance; across the line beyond an end: e^2 - s^2
        for p in [[-1.0, 0.5], [5.0, 1.0]] {
            let d = sided_dist_sq_point_segment(p, a, b, side);
            assert!((d - dist_sq_point_segment(p, a, b)).abs() < 1e-12);
        }
        let d = sided_dist_sq_point_segment([5.0, -0.5], a, b, side);
        assert!((d - (1.0 - 0.25)).abs() < 1e-12, "{d}");
        for p in [[-1.0, -0.5], [5.0, -1.0], [1.0, -0.5]] {
            let d = sided_dist_sq_point_segment(p, a, b, 0.0);
            assert!((d - dist_sq_point_segment(p, a, b)).abs() < 1e-12);
        }
        let d0 = sided_dist_sq_point_segment([1.0, -0.5], a, b, 0.0);
        assert!((d0 - 0.25).abs() < 1e-12);
        // continuous across the span's ends on both sides, and across the line
        let e = 1e-9;
        for (p, q) in [
            ([4.0 - e, 0.7], [4.0 + e, 0.7]),
            ([4.0 - e, -0.7], [4.0 + e, -0.7]),
            ([-e, -0.3], [e, -0.3]),
            ([2.0, e], [2.0, -e]),
            ([6.0, e], [6.0, -e]),
        ] {
            let (dp, dq) = (
                sided_dist_sq_point_segment(p, a, b, side),
                sided_dist_sq_point_segment(q, a, b, side),
            );
            assert!((dp - dq).abs() < 1e-6, "{p:?} {dp} {q:?} {dq}");
        }
    }

    #[test]
    fn unicycle_step_matches_the_definition() {
        let x = [1.0, 2.0, 0.5, 0.4, 0.1, 0.0, 0.0];
        let n = robot_step(&x, &[0.6, -0.2], 0.25);
        let th = 0.5 - 0.05;
        assert!((n[0] - (1.0 + 0.25 * 0.6 * f64::cos(th))).abs() < 1e-15);
        assert!((n[5] - 0.8).abs() < 1e-12 && (n[6] + 1.2).abs() < 1e-12);
    }

    #[test]
    fn segment_distance_cases() {
        let (a, b) = ([0.0, 0.0], [2.0, 0.0]);
        assert!((dist_sq_point_segment([1.0, 1.0], a, b) - 1.0).abs() < 1e-15);
        assert!((dist_sq_point_segment([-1.0, 0.0], a, b) - 1.0).abs() < 1e-15);
        assert!((dist_sq_point_segment([3.0, 1.0], a, b) - 2.0).abs() < 1e-15);
        assert!((dist_sq_point_segment([1.0, 1.0], a, a) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn preferred_velocity_is_capped() {
        let v = pref_velocity([0.0, 0.0], [10.0, 0.0], 2.0, 1.5, 0.25);
        assert!((v[0] - 1.5).abs() < 1e-9 && v[1].abs() < 1e-12);
        let v = pref_velocity([0.0, 0.0], [0.1, 0.0], 1.0, 1.5, 0.25);
        assert!((v[0] - 0.4 * ARRIVAL_CAP).abs() < 1e-6);
        // a human exactly one step of its speed away is not capped (no tie)
        let v = pref_velocity([0.0, 0.0], [0.25, 0.0], 1.0, 1.5, 0.25);
        assert!((v[0] - 1.0).abs() < 1e-9);
        let v = pref_velocity([1.0, 1.0], [1.0, 1.0], 1.0, 1.5, 0.25);
        assert!(v[0].is_finite() && v[0].abs() < 1e-5);
    }
}
