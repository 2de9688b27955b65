//! RVO2 2.0's incremental 2-D linear programs over ORCA lines, in `f64`.
//!
//! The problem of one agent is
//!
//! ```text
//! min |v - v_pref|^2   s.t.   det(d_i, v - p_i) >= 0  (every ORCA line i),   |v| <= v_max,
//! ```
//!
//! solved by Seidel-style incremental linear programming (`linearProgram1/2`):
//! the lines are added one by one and, whenever the current optimum violates
//! the new line, the optimum is recomputed on that line (a 1-D problem over
//! the interval left by the earlier lines and the speed circle). When the
//! lines are infeasible, `linearProgram3` minimises the largest violation of
//! the agent lines while keeping the obstacle lines hard (a 3-D LP solved by
//! projecting onto each violated line in turn).
use sicnav_core::orca::Line;
use sicnav_core::real::v2;

/// RVO2's `RVO_EPSILON`.
pub const RVO_EPSILON: f64 = 0.00001;

fn normalize(a: [f64; 2]) -> [f64; 2] {
    let l = v2::norm_sq(a).sqrt();
    if l > 0.0 {
        let inv = 1.0 / l;
        [a[0] * inv, a[1] * inv]
    } else {
        a
    }
}

/// `linearProgram1`: optimum on line `line_no` subject to lines `0..line_no`
/// and the speed circle. Returns `None` when infeasible.
fn linear_program1(
    lines: &[Line<f64>],
    line_no: usize,
    radius: f64,
    opt_velocity: [f64; 2],
    direction_opt: bool,
) -> Option<[f64; 2]> {
    let l = &lines[line_no];
    let dot_product = v2::dot(l.point, l.direction);
    let discriminant = dot_product * dot_product + radius * radius - v2::norm_sq(l.point);
    if discriminant < 0.0 {
        return None;
    }
    let sqrt_disc = discriminant.sqrt();
    let mut t_left = -dot_product - sqrt_disc;
    let mut t_right = -dot_product + sqrt_disc;
    for li in &lines[..line_no] {
        let denominator = v2::det(l.direction, li.direction);
        let numerator = v2::det(li.direction, v2::sub(l.point, li.point));
        if denominator.abs() <= RVO_EPSILON {
            if numerator < 0.0 {
                return None;
            }
            continue;
        }
        let t = numerator / denominator;
        if denominator >= 0.0 {
            t_right = t_right.min(t);
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let at = |t: f64| v2::add(l.point, v2::scale(t, l.direction));
    Some(if direction_opt {
        if v2::dot(opt_velocity, l.direction) > 0.0 {
            at(t_right)
        } else {
            at(t_left)
        }
    } else {
        let t = v2::dot(l.direction, v2::sub(opt_velocity, l.point));
        if t < t_left {
            at(t_left)
        } else if t > t_right {
            at(t_right)
        } else {
            at(t)
        }
    })
}

/// `linearProgram2`: the velocity closest to `opt_velocity` (or, with
/// `direction_opt`, furthest along the unit vector `opt_velocity`) within the
/// speed circle and all lines. Returns the number of lines processed
/// successfully (`lines.len()` on success, else the index of the failing
/// line) and writes the optimum so far into `result`.
pub fn linear_program2(
    lines: &[Line<f64>],
    radius: f64,
    opt_velocity: [f64; 2],
    direction_opt: bool,
    result: &mut [f64; 2],
) -> usize {
    *result = if direction_opt {
        v2::scale(radius, opt_velocity)
    } else if v2::norm_sq(opt_velocity) > radius * radius {
        v2::scale(radius, normalize(opt_velocity))
    } else {
        opt_velocity
    };
    for i in 0..lines.len() {
        if v2::det(lines[i].direction, v2::sub(lines[i].point, *result)) > 0.0 {
            match linear_program1(lines, i, radius, opt_velocity, direction_opt) {
                Some(r) => *result = r,
                None => return i,
            }
        }
    }
    lines.len()
}

/// `linearProgram3`: when line `begin_line` made [`linear_program2`] fail,
/// minimise the largest violation of the agent lines (`num_obst_lines..`),
/// the obstacle lines (`..num_obst_lines`) staying hard.
pub fn linear_program3(
    lines: &[Line<f64>],
    num_obst_lines: usize,
    begin_line: usize,
    radius: f64,
    result: &mut [f64; 2],
) {
    let mut distance = 0.0;
    let mut proj_lines: Vec<Line<f64>> = Vec::with_capacity(lines.len());
    for i in begin_line..lines.len() {
        if v2::det(lines[i].direction, v2::sub(lines[i].point, *result)) > distance {
            proj_lines.clear();
            proj_lines.extend_from_slice(&lines[..num_obst_lines]);
            for j in num_obst_lines..i {
                let determinant = v2::det(lines[i].direction, lines[j].direction);
                let point = if determinant.abs() <= RVO_EPSILON {
                    if v2::dot(lines[i].direction, lines[j].direction) > 0.0 {
                        continue;
                    }
                    v2::scale(0.5, v2::add(lines[i].point, lines[j].point))
                } else {
                    let t = v2::det(lines[j].direction, v2::sub(lines[i].point, lines[j].point))
                        / determinant;
                    v2::add(lines[i].point, v2::scale(t, lines[i].direction))
                };
                let direction = normalize(v2::sub(lines[j].direction, lines[i].direction));
                proj_lines.push(Line { point, direction });
            }
            let temp = *result;
            let opt = [-lines[i].direction[1], lines[i].direction[0]];
            if linear_program2(&proj_lines, radius, opt, true, result) < proj_lines.len() {
                *result = temp;
            }
            distance = v2::det(lines[i].direction, v2::sub(lines[i].point, *result));
        }
    }
}

/// The full RVO2 solve of one agent: [`linear_program2`] from the preferred
/// velocity, then [`linear_program3`] on failure. Returns the new velocity
/// and whether the fallback was needed.
pub fn solve(
    lines: &[Line<f64>],
    num_obst_lines: usize,
    max_speed: f64,
    pref_velocity: [f64; 2],
) -> ([f64; 2], bool) {
    let mut result = [0.0, 0.0];
    let fail = linear_program2(lines, max_speed, pref_velocity, false, &mut result);
    let infeasible = fail < lines.len();
    if infeasible {
        linear_program3(lines, num_obst_lines, fail, max_speed, &mut result);
    }
    (result, infeasible)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(point: [f64; 2], direction: [f64; 2]) -> Line<f64> {
        Line {
            point,
            direction: normalize(direction),
        }
    }

    #[test]
    fn unconstrained_returns_pref_or_clamped() {
        assert_eq!(solve(&[], 0, 2.0, [1.0, 0.5]), ([1.0, 0.5], false));
        let (v, _) = solve(&[], 0, 1.0, [3.0, 4.0]);
        assert!((v[0] - 0.6).abs() < 1e-12 && (v[1] - 0.8).abs() < 1e-12);
    }

    #[test]
    fn one_line_projects() {
        // Permitted: y <= 0.5 (direction -x: left of it is -y ... check).
        let l = line([0.0, 0.5], [1.0, 0.0]); // permitted: det((1,0), v - p) >= 0 <=> v.y >= 0.5
        let (v, inf) = solve(&[l], 0, 2.0, [1.0, 0.0]);
        assert!(!inf);
        assert!((v[0] - 1.0).abs() < 1e-12 && (v[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn infeasible_uses_lp3_and_minimises_max_violation() {
        // v.y >= 0.5 and v.y <= -0.5 (both agent lines): best is v.y = 0 (violation 0.5 each).
        let a = line([0.0, 0.5], [1.0, 0.0]);
        let b = line([0.0, -0.5], [-1.0, 0.0]);
        let (v, inf) = solve(&[a, b], 0, 2.0, [1.0, 0.0]);
        assert!(inf);
        assert!(v[1].abs() < 1e-9, "{v:?}");
        // With `a` an obstacle line it stays hard: v.y >= 0.5.
        let (v, inf) = solve(&[a, b], 1, 2.0, [1.0, 0.0]);
        assert!(inf);
        assert!(v[1] >= 0.5 - 1e-9, "{v:?}");
    }

    #[test]
    fn speed_circle_excludes_line() {
        // v.x >= 3 with max speed 1: infeasible, LP3 picks the speed-circle point (1, 0).
        let a = line([3.0, 0.0], [0.0, -1.0]);
        let (v, inf) = solve(&[a], 0, 1.0, [0.0, 1.0]);
        assert!(inf);
        assert!((v[0] - 1.0).abs() < 1e-9 && v[1].abs() < 1e-6, "{v:?}");
    }
}
