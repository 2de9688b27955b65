//! Dubins paths: the shortest forward-only path between two poses with a
//! bounded curvature `1 / rho` (Dubins 1957), in the closed form of Shkel and
//! Lumelsky over the six words LSL, RSR, LSR, RSL, RLR, LRL.
//!
//! With `d = |q1 - q0| / rho`, `theta = atan2(dy, dx)`, `alpha = th0 - theta`,
//! `beta = th1 - theta`, each word gives normalised segment lengths
//! `(t, p, q)` or is infeasible; the path length is `rho (t + p + q)`.

use std::f64::consts::TAU;

/// Kind of a path segment: curvature sign (+1 left, 0 straight, -1 right).
pub type Steer = i8;

/// A Dubins path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DubinsPath {
    /// Start pose `[x, y, theta]`.
    pub start: [f64; 3],
    /// Turning radius.
    pub rho: f64,
    /// Segment kinds.
    pub steer: [Steer; 3],
    /// Segment lengths (m).
    pub lengths: [f64; 3],
}

fn mod2pi(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// Advances pose `q` by arc length `s` with curvature `k` (`k = 0`: straight).
#[inline]
pub fn advance(q: [f64; 3], k: f64, s: f64) -> [f64; 3] {
    let [x, y, th] = q;
    if k.abs() < 1e-12 {
        [x + s * th.cos(), y + s * th.sin(), th]
    } else {
        let th2 = th + k * s;
        [
            x + (th2.sin() - th.sin()) / k,
            y + (th.cos() - th2.cos()) / k,
            th2,
        ]
    }
}

impl DubinsPath {
    /// The shortest Dubins path from `q0` to `q1` with radius `rho > 0`
    /// (`None` for invalid input).
    pub fn shortest(q0: [f64; 3], q1: [f64; 3], rho: f64) -> Option<Self> {
        if !(rho > 0.0) || !q0.iter().chain(q1.iter()).all(|v| v.is_finite()) {
            return None;
        }
        let (dx, dy) = (q1[0] - q0[0], q1[1] - q0[1]);
        let d = dx.hypot(dy) / rho;
        let theta = if d > 1e-12 { mod2pi(dy.atan2(dx)) } else { 0.0 };
        let alpha = mod2pi(q0[2] - theta);
        let beta = mod2pi(q1[2] - theta);
        let (sa, sb, ca, cb) = (alpha.sin(), beta.sin(), alpha.cos(), beta.cos());
        let c_ab = (alpha - beta).cos();
        let d2 = d * d;
        let mut best: Option<([Steer; 3], [f64; 3])> = None;
        let mut consider = |steer: [Steer; 3], tpq: Option<[f64; 3]>| {
            if let Some(l) = tpq {
                let tot = l[0] + l[1] + l[2];
                if best.is_none_or(|b| tot < b.1[0] + b.1[1] + b.1[2]) {
                    best = Some((steer, l));
                }
            }
        };
        // LSL
        consider([1, 0, 1], {
            let p2 = 2.0 + d2 - 2.0 * c_ab + 2.0 * d * (sa - sb);
            (p2 >= 0.0).then(|| {
                let t1 = (cb - ca).atan2(d + sa - sb);
                [mod2pi(t1 - alpha), p2.sqrt(), mod2pi(beta - t1)]
            })
        });
        // RSR
        consider([-1, 0, -1], {
            let p2 = 2.0 + d2 - 2.0 * c_ab + 2.0 * d * (sb - sa);
            (p2 >= 0.0).then(|| {
                let t1 = (ca - cb).atan2(d - sa + sb);
                [mod2pi(alpha - t1), p2.sqrt(), mod2pi(t1 - beta)]
            })
        });
        // LSR
        consider([1, 0, -1], {
            let p2 = -2.0 + d2 + 2.0 * c_ab + 2.0 * d * (sa + sb);
            (p2 >= 0.0).then(|| {
                let p = p2.sqrt();
                let t0 = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
                [mod2pi(t0 - alpha), p, mod2pi(t0 - beta)]
            })
        });
        // RSL
        consider([-1, 0, 1], {
            let p2 = -2.0 + d2 + 2.0 * c_ab - 2.0 * d * (sa + sb);
            (p2 >= 0.0).then(|| {
                let p = p2.sqrt();
                let t0 = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
                [mod2pi(alpha - t0), p, mod2pi(beta - t0)]
            })
        });
        // RLR
        consider([-1, 1, -1], {
            let c = (6.0 - d2 + 2.0 * c_ab + 2.0 * d * (sa - sb)) / 8.0;
            (c.abs() <= 1.0).then(|| {
                let phi = (ca - cb).atan2(d - sa + sb);
                let p = mod2pi(TAU - c.acos());
                let t = mod2pi(alpha - phi + mod2pi(p / 2.0));
                [t, p, mod2pi(alpha - beta - t + p)]
            })
        });
        // LRL
        consider([1, -1, 1], {
            let c = (6.0 - d2 + 2.0 * c_ab + 2.0 * d * (sb - sa)) / 8.0;
            (c.abs() <= 1.0).then(|| {
                let phi = (ca - cb).atan2(d + sa - sb);
                let p = mod2pi(TAU - c.acos());
                let t = mod2pi(-alpha - phi + p / 2.0);
                [t, p, mod2pi(beta - alpha - t + p)]
            })
        });
        let (steer, l) = best?;
        Some(Self {
            start: q0,
            rho,
            steer,
            lengths: [l[0] * rho, l[1] * rho, l[2] * rho],
        })
    }

    /// Total length (m).
    pub fn length(&self) -> f64 {
        self.lengths.iter().sum()
    }

    /// Pose at arc length `s` from the start.
    pub fn pose_at(&self, s: f64) -> [f64; 3] {
        let mut q = self.start;
        let mut rem = s.clamp(0.0, self.length());
        for k in 0..3 {
            let l = self.lengths[k].min(rem);
            q = advance(q, self.steer[k] as f64 / self.rho, l);
            rem -= l;
            if rem <= 0.0 {
                break;
            }
        }
        q
    }

    /// Poses every `step` metres (at least the two ends), each with the curvature of its segment.
    pub fn sample(&self, step: f64) -> Vec<([f64; 3], f64)> {
        let len = self.length();
        let n = (len / step.max(1e-6)).ceil().max(1.0) as usize;
        (0..=n)
            .map(|i| {
                let s = len * i as f64 / n as f64;
                let mut acc = 0.0;
                let mut k = 0;
                while k < 2 && s > acc + self.lengths[k] {
                    acc += self.lengths[k];
                    k += 1;
                }
                (self.pose_at(s), self.steer[k] as f64 / self.rho)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ang_diff(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(TAU);
        d.min(TAU - d)
    }

    proptest! {
        #[test]
        fn dubins_reaches_goal(x0 in -5.0..5.0f64, y0 in -5.0..5.0f64, t0 in -4.0..4.0f64,
                               x1 in -5.0..5.0f64, y1 in -5.0..5.0f64, t1 in -4.0..4.0f64, rho in 0.2..2.0f64) {
            let p = DubinsPath::shortest([x0, y0, t0], [x1, y1, t1], rho).unwrap();
            let q = p.pose_at(p.length());
            prop_assert!((q[0] - x1).abs() < 1e-6 && (q[1] - y1).abs() < 1e-6, "{q:?}");
            prop_assert!(ang_diff(q[2], t1) < 1e-6);
            // Never shorter than the straight line.
            prop_assert!(p.length() >= (x1 - x0).hypot(y1 - y0) - 1e-9);
        }
    }

    #[test]
    fn straight_and_u_turn() {
        let p = DubinsPath::shortest([0.0, 0.0, 0.0], [3.0, 0.0, 0.0], 1.0).unwrap();
        assert!((p.length() - 3.0).abs() < 1e-9);
        // Turning around to a point 2 rho to the left: a half circle.
        let p =
            DubinsPath::shortest([0.0, 0.0, 0.0], [0.0, 2.0, std::f64::consts::PI], 1.0).unwrap();
        assert!((p.length() - std::f64::consts::PI).abs() < 1e-9);
        assert!(DubinsPath::shortest([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 0.0).is_none());
    }
}
