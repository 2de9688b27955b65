//! Continuous-time contact accounting: an audit of the sampled collision
//! counter of [`crate::world`].
//!
//! The world checks contacts at the ends of its integration sub-steps (5 per
//! 0.25 s control period by default). Between two checks the humans move on
//! straight lines (one RVO2 step has a constant velocity) and the robot on an
//! arc, which is replaced here by its chord: the chord is within the sagitta
//! `|v omega| h^2 / 8` of the arc (h the sub-step, 3.1e-4 m at the robot's
//! limits and `h = 0.05 s`). Over one sub-step the relative position
//! `d(s) = d0 + s dd`, `s in [0, 1]`, is affine, so
//!
//! * robot-human: `|d(s)|^2 < R^2` (R the sum of the radii) is a quadratic
//!   inequality in `s`; its solution is one interval `[s1, s2]` (the roots of
//!   `|dd|^2 s^2 + 2 d0.dd s + |d0|^2 - R^2`), clipped to `[0, 1]`;
//! * robot-wall: the distance from an affinely moving point to a segment is
//!   convex in `s`, so the contact set `{s : dist(s) < r}` is also an
//!   interval; whether it is empty follows from the segment-segment distance
//!   between the chord and the wall, and whether it touches `s = 0` / `s = 1`
//!   from the end points.
//!
//! A contact *event* is a maximal time interval of contact; it is counted
//! once, when it begins, however many sub-steps and control periods it lasts.
//! Besides the events the audit counts the rising edges seen at the control
//! instants only (what a planner constraining the sampled instants looks at),
//! the events that contain no control instant, re-contacts (an event that
//! begins within one control period after the previous event with the same
//! human ended), and the time in contact.
use crate::obstacles::dist_sq_point_segment;
use serde::{Deserialize, Serialize};
use sicnav_core::real::v2;

/// What the continuous-time audit measured in one episode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ContactStats {
    /// Robot-human contact events (maximal intervals of contact).
    pub human_events: u32,
    /// Of those, events that contain no control instant.
    pub human_events_unseen_at_instants: u32,
    /// Rising edges of robot-human contact sampled at the control instants only.
    pub human_events_at_instants: u32,
    /// Events that began within one control period after the end of the
    /// previous event with the same human.
    pub human_recontacts: u32,
    /// Total time in contact with some human, summed over humans (s).
    pub human_contact_time: f64,
    /// Smallest robot-human clearance over continuous time (m; chord of the arc).
    pub min_human_clearance: f64,
    /// Where in the control period each event began (fraction in `[0, 1)`).
    pub human_onset_phases: Vec<f64>,
    /// Robot-wall contact events.
    pub wall_events: u32,
    /// Rising edges of robot-wall contact sampled at the control instants only.
    pub wall_events_at_instants: u32,
    /// Smallest robot-wall clearance over continuous time (m).
    pub min_wall_clearance: f64,
    /// Sub-steps in which the robot centre crossed a wall segment (drove
    /// through the wall, which the sampled contacts count as one contact).
    pub wall_crossings: u32,
}

/// Whether the segments `p0 p1` and `q0 q1` cross properly (each one's end
/// points strictly on both sides of the other's line).
pub fn segments_cross(p0: [f64; 2], p1: [f64; 2], q0: [f64; 2], q1: [f64; 2]) -> bool {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        let (u, w) = (v2::sub(a, o), v2::sub(b, o));
        u[0] * w[1] - u[1] * w[0]
    };
    let (d1, d2) = (cross(q0, q1, p0), cross(q0, q1, p1));
    let (d3, d4) = (cross(p0, p1, q0), cross(p0, p1, q1));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Sub-interval of `[0, 1]` where `|d0 + s dd| < rr` (`None`: never).
pub fn contact_interval(d0: [f64; 2], dd: [f64; 2], rr: f64) -> Option<(f64, f64)> {
    let a = v2::norm_sq(dd);
    let b = 2.0 * v2::dot(d0, dd);
    let c = v2::norm_sq(d0) - rr * rr;
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    if a <= 1e-18 {
        return (c < 0.0).then_some((0.0, 1.0));
    }
    let disc = b * b - 4.0 * a * c;
    if disc <= 0.0 {
        return None;
    }
    let q = disc.sqrt();
    // Numerically stable roots (q > 0, so t != 0).
    let t = -0.5 * (b + b.signum() * q);
    let (mut s1, mut s2) = (t / a, c / t);
    if s1 > s2 {
        std::mem::swap(&mut s1, &mut s2);
    }
    let (lo, hi) = (s1.max(0.0), s2.min(1.0));
    (lo < hi).then_some((lo, hi))
}

/// Smallest distance between the segments `p0 p1` and `q0 q1`.
pub fn segment_distance(p0: [f64; 2], p1: [f64; 2], q0: [f64; 2], q1: [f64; 2]) -> f64 {
    if segments_cross(p0, p1, q0, q1) {
        return 0.0;
    }
    dist_sq_point_segment(q0, q1, p0)
        .min(dist_sq_point_segment(q0, q1, p1))
        .min(dist_sq_point_segment(p0, p1, q0))
        .min(dist_sq_point_segment(p0, p1, q1))
        .sqrt()
}

/// The running audit of one episode.
#[derive(Clone, Debug)]
pub struct ContactAudit {
    control_dt: f64,
    stats: ContactStats,
    /// Per human: in contact at the end of the last sub-step.
    h_in: Vec<bool>,
    /// Per human: the current event contains a control instant.
    h_seen: Vec<bool>,
    /// Per human: end time of the last event.
    h_last_end: Vec<f64>,
    /// Per human: in contact at the last control instant.
    h_at_instant: Vec<bool>,
    w_in: Vec<bool>,
    w_at_instant: Vec<bool>,
}

impl ContactAudit {
    /// An audit of `humans` humans and `walls` walls, control period `control_dt`.
    pub fn new(humans: usize, walls: usize, control_dt: f64) -> Self {
        ContactAudit {
            control_dt,
            stats: ContactStats {
                min_human_clearance: f64::INFINITY,
                min_wall_clearance: f64::INFINITY,
                ..ContactStats::default()
            },
            h_in: vec![false; humans],
            h_seen: vec![false; humans],
            h_last_end: vec![f64::NEG_INFINITY; humans],
            h_at_instant: vec![false; humans],
            w_in: vec![false; walls],
            w_at_instant: vec![false; walls],
        }
    }

    /// One sub-step from time `t0` to `t0 + h`: the robot (radius `r`) from
    /// `ra` to `rb`, human `i` (radius `radii[i]`) from `ha[i]` to `hb[i]`.
    /// `ends_at_instant`: `t0 + h` is a control instant.
    #[allow(clippy::too_many_arguments)]
    pub fn substep(
        &mut self,
        t0: f64,
        h: f64,
        r: f64,
        ra: [f64; 2],
        rb: [f64; 2],
        ha: &[[f64; 2]],
        hb: &[[f64; 2]],
        radii: &[f64],
        walls: &[[[f64; 2]; 2]],
        ends_at_instant: bool,
    ) {
        let n = self.h_in.len().min(ha.len()).min(hb.len()).min(radii.len());
        for i in 0..n {
            let rr = r + radii[i];
            let d0 = v2::sub(ra, ha[i]);
            let dd = v2::sub(v2::sub(rb, hb[i]), d0);
            // Closest approach over the sub-step.
            let a = v2::norm_sq(dd);
            let s = if a > 0.0 {
                (-v2::dot(d0, dd) / a).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let clear = v2::norm_sq(v2::add(d0, v2::scale(s, dd))).sqrt() - rr;
            if clear.is_finite() {
                self.stats.min_human_clearance = self.stats.min_human_clearance.min(clear);
            }
            match contact_interval(d0, dd, rr) {
                Some((lo, hi)) => {
                    let continues = self.h_in[i] && lo <= 1e-9;
                    if !continues {
                        let onset = t0 + lo * h;
                        self.stats.human_events += 1;
                        if onset - self.h_last_end[i] <= self.control_dt + 1e-9 {
                            self.stats.human_recontacts += 1;
                        }
                        let phase = (onset / self.control_dt).fract();
                        self.stats.human_onset_phases.push(phase);
                        self.h_seen[i] = false;
                    }
                    self.stats.human_contact_time += (hi - lo) * h;
                    let ends_in = hi >= 1.0 - 1e-9;
                    if ends_at_instant && ends_in {
                        self.h_seen[i] = true;
                    }
                    if !ends_in {
                        self.close_human(i, t0 + hi * h);
                    }
                    self.h_in[i] = ends_in;
                }
                None => {
                    if self.h_in[i] {
                        self.close_human(i, t0);
                    }
                    self.h_in[i] = false;
                }
            }
            if ends_at_instant {
                let inside = v2::norm_sq(v2::sub(rb, hb[i])) < rr * rr;
                if inside && !self.h_at_instant[i] {
                    self.stats.human_events_at_instants += 1;
                }
                self.h_at_instant[i] = inside;
            }
        }
        for (w, seg) in walls.iter().enumerate().take(self.w_in.len()) {
            if segments_cross(ra, rb, seg[0], seg[1]) {
                self.stats.wall_crossings += 1;
            }
            let dmin = segment_distance(ra, rb, seg[0], seg[1]);
            if dmin.is_finite() {
                self.stats.min_wall_clearance = self.stats.min_wall_clearance.min(dmin - r);
            }
            let d_start = dist_sq_point_segment(seg[0], seg[1], ra).sqrt();
            let d_end = dist_sq_point_segment(seg[0], seg[1], rb).sqrt();
            if dmin < r {
                let continues = self.w_in[w] && d_start < r;
                if !continues {
                    self.stats.wall_events += 1;
                }
            }
            self.w_in[w] = d_end < r;
            if ends_at_instant {
                if self.w_in[w] && !self.w_at_instant[w] {
                    self.stats.wall_events_at_instants += 1;
                }
                self.w_at_instant[w] = self.w_in[w];
            }
        }
    }

    /// Marks the start state at the first control instant (t = 0): contacts
    /// present then count as events seen at an instant.
    pub fn start(&mut self, r: f64, robot: [f64; 2], humans: &[[f64; 2]], radii: &[f64]) {
        for (i, (p, rad)) in humans.iter().zip(radii).enumerate().take(self.h_in.len()) {
            let inside = v2::norm_sq(v2::sub(robot, *p)) < (r + rad).powi(2);
            if inside {
                self.stats.human_events += 1;
                self.stats.human_events_at_instants += 1;
                self.stats.human_onset_phases.push(0.0);
                self.h_seen[i] = true;
            }
            self.h_in[i] = inside;
            self.h_at_instant[i] = inside;
        }
    }

    fn close_human(&mut self, i: usize, t_end: f64) {
        if !self.h_seen[i] {
            self.stats.human_events_unseen_at_instants += 1;
        }
        self.h_seen[i] = true;
        self.h_last_end[i] = t_end;
    }

    /// The statistics (events still open at the end are closed; an open event
    /// that has not met a control instant counts as unseen).
    pub fn finish(mut self) -> ContactStats {
        for i in 0..self.h_in.len() {
            if self.h_in[i] {
                self.close_human(i, f64::INFINITY);
            }
        }
        for c in [
            &mut self.stats.min_human_clearance,
            &mut self.stats.min_wall_clearance,
        ] {
            if !c.is_finite() {
                *c = 1e3;
            }
        }
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn interval_of_a_head_on_pass() {
        // From x = -1 to x = 1 past a disc of radius 0.5 at the origin.
        let (lo, hi) = contact_interval([-1.0, 0.0], [2.0, 0.0], 0.5).unwrap();
        assert!((lo - 0.25).abs() < 1e-12 && (hi - 0.75).abs() < 1e-12);
        assert!(contact_interval([-1.0, 0.6], [2.0, 0.0], 0.5).is_none());
        assert_eq!(
            contact_interval([0.1, 0.0], [0.0, 0.0], 0.5),
            Some((0.0, 1.0))
        );
        assert!(contact_interval([f64::NAN, 0.0], [1.0, 0.0], 0.5).is_none());
    }

    proptest! {
        #[test]
        fn interval_matches_dense_sampling(
            x0 in -2.0f64..2.0, y0 in -2.0f64..2.0, dx in -3.0f64..3.0, dy in -3.0f64..3.0,
            rr in 0.1f64..1.0,
        ) {
            let iv = contact_interval([x0, y0], [dx, dy], rr);
            for k in 0..=1000 {
                let s = k as f64 / 1000.0;
                let d = (x0 + s * dx).hypot(y0 + s * dy);
                let inside = iv.is_some_and(|(lo, hi)| s >= lo && s <= hi);
                if d < rr - 1e-9 {
                    prop_assert!(inside, "s = {s}, d = {d}, {iv:?}");
                }
                if d > rr + 1e-9 {
                    prop_assert!(!inside, "s = {s}, d = {d}, {iv:?}");
                }
            }
        }

        #[test]
        fn segment_distance_matches_sampling(
            a in prop::array::uniform4(-2.0f64..2.0), b in prop::array::uniform4(-2.0f64..2.0),
        ) {
            let (p0, p1, q0, q1) = ([a[0], a[1]], [a[2], a[3]], [b[0], b[1]], [b[2], b[3]]);
            let d = segment_distance(p0, p1, q0, q1);
            let mut best = f64::INFINITY;
            for k in 0..=400 {
                let p = v2::add(p0, v2::scale(k as f64 / 400.0, v2::sub(p1, p0)));
                best = best.min(dist_sq_point_segment(q0, q1, p).sqrt());
            }
            prop_assert!(d <= best + 1e-9 && d >= best - 0.01, "{d} vs {best}");
        }
    }

    /// A robot that stays in contact for many sub-steps and control periods
    /// makes one event; a pass within one sub-step, invisible to the sampled
    /// checks, makes one event too; a touch that ends and starts again soon
    /// is a re-contact.
    #[test]
    fn events_are_counted_once_and_passes_between_checks_are_seen() {
        let h = 0.05;
        let mut a = ContactAudit::new(1, 0, 0.25);
        a.start(0.25, [0.0, 0.0], &[[2.0, 0.0]], &[0.3]);
        let mut t = 0.0;
        // The robot drives into the human and stays for 1 s (20 sub-steps).
        let mut x = 0.0;
        for k in 0..40 {
            let nx = if k < 20 { x + 0.08 } else { x };
            a.substep(
                t,
                h,
                0.25,
                [x, 0.0],
                [nx, 0.0],
                &[[2.0, 0.0]],
                &[[2.0, 0.0]],
                &[0.3],
                &[],
                (k + 1) % 5 == 0,
            );
            x = nx;
            t += h;
        }
        let s = a.clone().finish();
        assert_eq!(s.human_events, 1);
        assert_eq!(s.human_events_at_instants, 1);
        assert_eq!(s.human_events_unseen_at_instants, 0);
        assert!(s.min_human_clearance < -0.1);
        // Back off, then a second touch right away: a re-contact.
        a.substep(
            t,
            h,
            0.25,
            [x, 0.0],
            [0.0, 0.0],
            &[[2.0, 0.0]],
            &[[2.0, 0.0]],
            &[0.3],
            &[],
            false,
        );
        t += h;
        a.substep(
            t,
            h,
            0.25,
            [0.0, 0.0],
            [1.5, 0.0],
            &[[2.0, 0.0]],
            &[[2.0, 0.0]],
            &[0.3],
            &[],
            false,
        );
        t += h;
        // A human crossing the robot's path within one sub-step: both ends clear.
        let mut b = ContactAudit::new(1, 0, 0.25);
        b.substep(
            0.0,
            h,
            0.25,
            [0.0, 0.0],
            [0.0, 0.0],
            &[[-0.6, 0.0]],
            &[[0.6, 0.0]],
            &[0.3],
            &[],
            true,
        );
        let sb = b.finish();
        assert_eq!(sb.human_events, 1);
        assert_eq!(sb.human_events_at_instants, 0);
        assert_eq!(sb.human_events_unseen_at_instants, 1);
        assert!((sb.human_contact_time - h * 1.1 / 1.2).abs() < 1e-12);
        let s = a.finish();
        assert_eq!(s.human_events, 2);
        assert_eq!(s.human_recontacts, 1);
        assert!(t > 0.0);
    }

    #[test]
    fn wall_events_span_sub_steps() {
        let wall = [[[-5.0, 0.0], [5.0, 0.0]]];
        let mut a = ContactAudit::new(0, 1, 0.25);
        // Towards the wall, along it inside the radius, away: one event.
        let path = [
            [0.0, 1.0],
            [0.0, 0.3],
            [0.0, 0.2],
            [0.5, 0.2],
            [1.0, 0.2],
            [1.0, 1.0],
        ];
        for (k, w) in path.windows(2).enumerate() {
            a.substep(
                0.05 * k as f64,
                0.05,
                0.25,
                w[0],
                w[1],
                &[],
                &[],
                &[],
                &wall,
                true,
            );
        }
        let s = a.finish();
        assert_eq!(s.wall_events, 1);
        assert_eq!(s.wall_events_at_instants, 1);
        assert_eq!(s.wall_crossings, 0);
        assert!((s.min_wall_clearance + 0.05).abs() < 1e-12);
        // Through the wall: one event, one crossing.
        let mut b = ContactAudit::new(0, 1, 0.25);
        b.substep(
            0.0,
            0.05,
            0.25,
            [0.0, 0.1],
            [0.0, -0.1],
            &[],
            &[],
            &[],
            &wall,
            true,
        );
        let s = b.finish();
        assert_eq!((s.wall_events, s.wall_crossings), (1, 1));
        assert!(!segments_cross(
            [0.0, 0.1],
            [0.0, 0.2],
            wall[0][0],
            wall[0][1]
        ));
    }
}
