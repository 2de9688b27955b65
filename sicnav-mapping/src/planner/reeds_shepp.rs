//! Reeds–Shepp path lengths (forward and reverse arcs of radius `rho`) for
//! the heuristic of hybrid A* with reversing, over a subset of the
//! Reeds–Shepp words: the families `C S C` (`L+S+L+`, `L+S+R+`) and `C|C C`
//! (`L+R-L+`), each under the time-flip, reflection and time-flip+reflection
//! symmetries (12 candidates, formulas of Reeds and Shepp 1990, section 8).
//!
//! Every candidate is integrated and kept only if it really ends at the goal
//! (within 1e-6), so a candidate is always a feasible path: the result is an
//! upper bound of the true Reeds–Shepp distance and, as the forward `C S C`
//! words are included, never above the Dubins length of those words. Without
//! a valid candidate the Dubins length is returned.

use super::dubins::{advance, DubinsPath};
use std::f64::consts::PI;

fn m(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(2.0 * PI) - PI;
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

fn polar(x: f64, y: f64) -> (f64, f64) {
    (x.hypot(y), y.atan2(x))
}

/// A word: `(steer, signed normalised length)` per segment.
type Word = Vec<(i8, f64)>;

fn lsl(x: f64, y: f64, phi: f64) -> Option<Word> {
    let (u, t) = polar(x - phi.sin(), y - 1.0 + phi.cos());
    let v = m(phi - t);
    (t >= 0.0 && v >= 0.0).then(|| vec![(1, t), (0, u), (1, v)])
}

fn lsr(x: f64, y: f64, phi: f64) -> Option<Word> {
    let (rho, t1) = polar(x + phi.sin(), y - 1.0 - phi.cos());
    if rho * rho < 4.0 {
        return None;
    }
    let u = (rho * rho - 4.0).sqrt();
    let t = m(t1 + 2.0f64.atan2(u));
    let v = m(t - phi);
    (t >= 0.0 && v >= 0.0).then(|| vec![(1, t), (0, u), (-1, v)])
}

fn lrl(x: f64, y: f64, phi: f64) -> Option<Word> {
    let (rho, theta) = polar(x - phi.sin(), y - 1.0 + phi.cos());
    if rho > 4.0 {
        return None;
    }
    let a = (rho / 4.0).acos();
    let t = m(theta + PI / 2.0 + a);
    let u = m(PI - 2.0 * a);
    let v = m(phi - t - u);
    (t >= 0.0 && u >= 0.0 && v >= 0.0).then(|| vec![(1, t), (-1, -u), (1, v)])
}

fn end_of(word: &Word, rho: f64) -> [f64; 3] {
    let mut q = [0.0, 0.0, 0.0];
    for &(k, l) in word {
        q = advance(q, k as f64 / rho, l * rho);
    }
    q
}

/// A Reeds–Shepp path: from `start`, segments `(steer, signed arc length in
/// m)` with steer `+1` left, `-1` right, `0` straight; a negative length is
/// driven backwards (the heading is the robot's, so reversing along a left
/// arc turns the heading clockwise).
#[derive(Clone, Debug, PartialEq)]
pub struct ReedsSheppPath {
    /// Start pose.
    pub start: [f64; 3],
    /// Turning radius (m).
    pub rho: f64,
    /// Segments `(steer, signed length)`.
    pub segments: Vec<(i8, f64)>,
}

impl ReedsSheppPath {
    /// The shortest of the 12 candidate words that really ends at `q1`
    /// (`None` if none does or the input is not finite / `rho <= 0`).
    pub fn shortest(q0: [f64; 3], q1: [f64; 3], rho: f64) -> Option<Self> {
        if !(rho > 0.0) || q0.iter().chain(q1.iter()).any(|v| !v.is_finite()) {
            return None;
        }
        let (dx, dy) = (q1[0] - q0[0], q1[1] - q0[1]);
        let (c, s) = (q0[2].cos(), q0[2].sin());
        // Goal in the start frame, scaled by 1 / rho.
        let (x, y, phi) = (
            (c * dx + s * dy) / rho,
            (-s * dx + c * dy) / rho,
            m(q1[2] - q0[2]),
        );
        let goal = [x * rho, y * rho, phi];
        let mut best: Option<(f64, Word)> = None;
        for f in [lsl, lsr, lrl] {
            for (flip, refl) in [(false, false), (true, false), (false, true), (true, true)] {
                let (xx, yy, pp) = (
                    if flip { -x } else { x },
                    if refl { -y } else { y },
                    if flip != refl { -phi } else { phi },
                );
                let Some(w) = f(xx, yy, pp) else { continue };
                let w: Word = w
                    .into_iter()
                    .map(|(k, l)| (if refl { -k } else { k }, if flip { -l } else { l }))
                    .collect();
                let len: f64 = w.iter().map(|(_, l)| l.abs()).sum::<f64>() * rho;
                if best.as_ref().is_some_and(|b| len >= b.0) {
                    continue;
                }
                let e = end_of(&w, rho);
                if (e[0] - goal[0]).abs() < 1e-6
                    && (e[1] - goal[1]).abs() < 1e-6
                    && m(e[2] - goal[2]).abs() < 1e-6
                {
                    best = Some((len, w));
                }
            }
        }
        best.map(|(_, w)| Self {
            start: q0,
            rho,
            segments: w
                .into_iter()
                .filter(|(_, l)| l.abs() > 1e-12)
                .map(|(k, l)| (k, l * rho))
                .collect(),
        })
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|(_, l)| l.abs()).sum()
    }

    /// Length with the reversed parts weighted by `reverse_factor`, plus
    /// `switch` per change of driving direction (the search's cost model).
    pub fn cost(&self, reverse_factor: f64, switch: f64) -> f64 {
        let mut c = 0.0;
        for (k, &(_, l)) in self.segments.iter().enumerate() {
            c += if l < 0.0 { -l * reverse_factor } else { l };
            if k > 0 && (self.segments[k - 1].1 < 0.0) != (l < 0.0) {
                c += switch;
            }
        }
        c
    }

    /// Whether any part is driven backwards.
    pub fn reverses(&self) -> bool {
        self.segments.iter().any(|&(_, l)| l < 0.0)
    }

    /// Poses after the start, at most `step` apart along every segment (the
    /// segment ends, cusps included), each with whether it is reached driving
    /// backwards. The last pose is the goal.
    pub fn sample(&self, step: f64) -> Vec<([f64; 3], bool)> {
        let mut out = Vec::new();
        let mut q = self.start;
        for &(k, l) in &self.segments {
            let n = (l.abs() / step.max(1e-6)).ceil().max(1.0) as usize;
            for i in 1..=n {
                out.push((
                    advance(q, k as f64 / self.rho, l * i as f64 / n as f64),
                    l < 0.0,
                ));
            }
            q = advance(q, k as f64 / self.rho, l);
        }
        out
    }
}

/// Length (m) of the shortest path found from `q0` to `q1` with turning radius
/// `rho` ([`ReedsSheppPath::shortest`], else the Dubins length).
pub fn length(q0: [f64; 3], q1: [f64; 3], rho: f64) -> f64 {
    match ReedsSheppPath::shortest(q0, q1, rho) {
        Some(p) => p.length(),
        None => DubinsPath::shortest(q0, q1, rho).map_or(f64::INFINITY, |d| d.length()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn straight_back_and_forth() {
        assert!((length([0.0, 0.0, 0.0], [-2.0, 0.0, 0.0], 0.5) - 2.0).abs() < 1e-9);
        assert!((length([0.0, 0.0, 0.0], [3.0, 0.0, 0.0], 0.5) - 3.0).abs() < 1e-9);
        // A quarter turn backwards to the right-rear.
        let l = length([0.0, 0.0, 0.0], [-1.0, -1.0, -PI / 2.0 + PI], 1.0);
        assert!(l <= PI / 2.0 + 1e-6, "{l}");
    }

    proptest! {
        #[test]
        fn bounded_by_euclid_and_dubins(x0 in -5.0..5.0f64, y0 in -5.0..5.0f64, t0 in -4.0..4.0f64,
                                        x1 in -5.0..5.0f64, y1 in -5.0..5.0f64, t1 in -4.0..4.0f64, rho in 0.2..2.0f64) {
            let l = length([x0, y0, t0], [x1, y1, t1], rho);
            let d = DubinsPath::shortest([x0, y0, t0], [x1, y1, t1], rho).unwrap().length();
            prop_assert!(l >= (x1 - x0).hypot(y1 - y0) - 1e-9);
            prop_assert!(l <= d + 1e-6, "rs {l} > dubins {d}");
        }

        #[test]
        fn path_reaches_goal(x0 in -5.0..5.0f64, y0 in -5.0..5.0f64, t0 in -4.0..4.0f64,
                             x1 in -5.0..5.0f64, y1 in -5.0..5.0f64, t1 in -4.0..4.0f64, rho in 0.2..2.0f64) {
            let (q0, q1) = ([x0, y0, t0], [x1, y1, t1]);
            if let Some(p) = ReedsSheppPath::shortest(q0, q1, rho) {
                prop_assert!((p.length() - length(q0, q1, rho)).abs() < 1e-9);
                let s = p.sample(0.05);
                let (e, _) = *s.last().unwrap();
                prop_assert!((e[0] - x1).abs() < 1e-5 && (e[1] - y1).abs() < 1e-5, "{e:?}");
                prop_assert!(m(e[2] - t1).abs() < 1e-5);
                // Samples at most 0.05 m apart along the path, and backwards exactly on reversed parts.
                let mut prev = q0;
                for (q, back) in &s {
                    prop_assert!((q[0] - prev[0]).hypot(q[1] - prev[1]) <= 0.05 + 1e-9);
                    let fwd = (q[0] - prev[0]) * prev[2].cos() + (q[1] - prev[1]) * prev[2].sin();
                    prop_assert!(fwd.abs() < 1e-12 || (fwd < 0.0) == *back);
                    prev = *q;
                }
                prop_assert!(p.cost(2.0, 1.0) >= p.length() - 1e-9);
            }
        }
    }
}
#[cfg(test)]
mod family_stats {
    use super::*;
    #[test]
    fn families_validate() {
        let mut rng = crate::testmaps::SplitMix::new(1);
        let mut ok = [0usize; 3];
        for _ in 0..2000 {
            let (x, y, phi) = (
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
            );
            for (fi, f) in [lsl, lsr, lrl].iter().enumerate() {
                for (flip, refl) in [(false, false), (true, false), (false, true), (true, true)] {
                    let (xx, yy, pp) = (
                        if flip { -x } else { x },
                        if refl { -y } else { y },
                        if flip != refl { -phi } else { phi },
                    );
                    if let Some(w) = f(xx, yy, pp) {
                        let w: Word = w
                            .into_iter()
                            .map(|(k, l)| (if refl { -k } else { k }, if flip { -l } else { l }))
                            .collect();
                        let e = end_of(&w, 1.0);
                        if (e[0] - x).abs() < 1e-6
                            && (e[1] - y).abs() < 1e-6
                            && m(e[2] - phi).abs() < 1e-6
                        {
                            ok[fi] += 1;
                        }
                    }
                }
            }
        }
        assert!(ok.iter().all(|&n| n > 100), "{ok:?}");
    }
}
