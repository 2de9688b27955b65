//! Property tests of the ORCA geometry of `sicnav_core::orca` (the code the
//! generator traces): finite everywhere, unit directions, and RVO2's meaning
//! of the agent line (it touches the truncated velocity obstacle and keeps it
//! on its forbidden side).
use proptest::prelude::*;
use sicnav_core::orca::{agent_line, segment_line, AgentPair, Line};
use sicnav_core::real::v2;

fn finite(l: &Line<f64>) -> bool {
    l.point
        .iter()
        .chain(l.direction.iter())
        .all(|x| x.is_finite())
}

/// Is relative velocity `w` in the truncated VO of a disc at `p`, radius `r`, horizon `tau`?
fn in_vo(w: [f64; 2], p: [f64; 2], r: f64, tau: f64) -> bool {
    // |w t - p| < r for some t in (0, tau]: min over t of the convex |w t - p| - r t... use
    // the closest t of |w t - p| (a quadratic) clamped to the interval, and the ends.
    let ww = v2::norm_sq(w);
    let mut ts = vec![tau];
    if ww > 0.0 {
        ts.push((v2::dot(w, p) / ww).clamp(1e-12, tau));
    }
    ts.iter()
        .any(|&t| v2::norm_sq(v2::sub(v2::scale(t, w), p)).sqrt() < r)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn agent_line_is_finite_and_unit(
        px in -5.0..5.0f64, py in -5.0..5.0f64, vx in -2.0..2.0f64, vy in -2.0..2.0f64,
        ox in -5.0..5.0f64, oy in -5.0..5.0f64, wx in -2.0..2.0f64, wy in -2.0..2.0f64,
        r in 0.1..0.5f64, ro in 0.1..0.5f64, same in proptest::bool::ANY,
    ) {
        let other = if same { [px, py] } else { [ox, oy] };
        let l = agent_line(&AgentPair::new([px, py], [vx, vy], r, other, [wx, wy], ro, 0.5), 4.0, 0.5);
        prop_assert!(finite(&l));
        prop_assert!((v2::norm_sq(l.direction) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn agent_line_separates_the_velocity_obstacle(
        ox in -4.0..4.0f64, oy in -4.0..4.0f64, vx in -2.0..2.0f64, vy in -2.0..2.0f64,
        wx in -2.0..2.0f64, wy in -2.0..2.0f64, ax in -3.0..3.0f64, ay in -3.0..3.0f64,
        t in 0.05..2.0f64,
    ) {
        let r = 0.3;
        prop_assume!(ox * ox + oy * oy > (2.0 * r + 0.01f64).powi(2));
        let tau = 2.0;
        let l = agent_line(&AgentPair::new([0.0, 0.0], [vx, vy], r, [ox, oy], [wx, wy], r, 1.0 / tau), 4.0, 1.0);
        // A point of the VO: inside the disc of centre p/t, radius R/t, t in (0, tau].
        let p = [ox, oy];
        let c = v2::scale(1.0 / t, p);
        let rad = 2.0 * r / t;
        let q = [ax, ay];
        let nq = v2::norm_sq(q).sqrt();
        prop_assume!(nq > 1e-9);
        let w = v2::add(c, v2::scale(0.999 * rad * (nq / 4.3).min(1.0) / nq, q));
        prop_assert!(in_vo(w, p, 2.0 * r, tau));
        // In the agent's own velocity space the VO is shifted by the other's velocity.
        let v = v2::add(w, [wx, wy]);
        prop_assert!(v2::det(l.direction, v2::sub(v, l.point)) <= 1e-9,
            "VO velocity {:?} permitted by {:?}", v, l);
        // The line's point is on the VO boundary (responsibility 1).
        let b = v2::sub(l.point, [wx, wy]);
        let n = [-l.direction[1], l.direction[0]];
        prop_assert!(in_vo(v2::sub(b, v2::scale(1e-6, n)), p, 2.0 * r, tau));
        prop_assert!(!in_vo(v2::add(b, v2::scale(1e-6, n)), p, 2.0 * r, tau));
    }

    #[test]
    fn segment_line_is_finite_and_binary(
        px in -3.0..3.0f64, py in -3.0..3.0f64, vx in -2.0..2.0f64, vy in -2.0..2.0f64,
        ax in -3.0..3.0f64, ay in -3.0..3.0f64, bx in -3.0..3.0f64, by in -3.0..3.0f64,
        point in proptest::bool::ANY, on_vertex in proptest::bool::ANY,
    ) {
        let a = [ax, ay];
        let b = if point { a } else { [bx, by] };
        let pos = if on_vertex { a } else { [px, py] };
        let (l, act) = segment_line(pos, [vx, vy], 0.3, 2.0, a, b);
        prop_assert!(finite(&l));
        prop_assert!(act == 0.0 || act == 1.0);
        prop_assert!((v2::norm_sq(l.direction) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn segment_line_forbids_heading_into_a_touched_segment(
        s in 0.05..0.95f64, h in 0.01..0.29f64, ang in 0.0..std::f64::consts::TAU, speed in 0.1..2.0f64,
    ) {
        // Agent within its radius of the segment's interior, on either side:
        // the collision line forbids every velocity towards the segment.
        let (a, b) = ([-1.0, 0.0], [1.0, 0.0]);
        for side in [-1.0, 1.0] {
            let pos = [-1.0 + 2.0 * s, side * h];
            let (l, act) = segment_line(pos, [speed * ang.cos(), speed * ang.sin()], 0.3, 2.0, a, b);
            prop_assert_eq!(act, 1.0);
            let towards = [0.0, -side * 0.5];
            prop_assert!(v2::det(l.direction, v2::sub(towards, l.point)) < 0.0);
            let away = [0.0, side * 0.5];
            prop_assert!(v2::det(l.direction, v2::sub(away, l.point)) > 0.0);
        }
    }
}
