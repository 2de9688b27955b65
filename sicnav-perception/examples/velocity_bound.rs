//! How low can the velocity RMSE of the ORCA benchmark go? A reference
//! estimator with information no tracker has:
//! `cargo run -p sicnav-perception --release --example velocity_bound [-- SIGMA]`.
//!
//! For every ORCA human separately (perfect association, no false positives,
//! no latency, the benchmark's 10 Hz frames, 10 % misses and sigma, default
//! 0.05 m), a Kalman filter on `(p, v)` per axis that knows **when** the
//! human's velocity can change (the RVO2 step boundaries, every 0.25 s) and,
//! at each boundary, adds to the velocity variance
//!
//! * `linear`: the mean per-step increment variance of the crowd `E[dv_x^2]`
//!   (between boundaries the motion is exactly constant-velocity, so this is
//!   the best *linear* estimator for these second-order statistics);
//! * `oracle`: the actual increment's variance `|dv|^2 / 2` of that step (it
//!   knows whether and how much, not in which direction, the velocity changes).
//!
//! Errors are taken after the update at each frame (t >= 1 s), against the
//! truth velocity at the frame stamp, as in the benchmark.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sicnav_perception::synthetic::{truth_crowd, EvalConfig, TruthSource};

#[derive(Clone, Copy)]
struct Axis {
    p: f64,
    v: f64,
    pp: f64,
    pv: f64,
    vv: f64,
}

impl Axis {
    fn predict(&mut self, dt: f64) {
        self.p += self.v * dt;
        let pp = self.pp + 2.0 * dt * self.pv + dt * dt * self.vv;
        let pv = self.pv + dt * self.vv;
        self.pp = pp;
        self.pv = pv;
    }
    fn update(&mut self, z: f64, r: f64) {
        let s = self.pp + r;
        let (kp, kv) = (self.pp / s, self.pv / s);
        let nu = z - self.p;
        self.p += kp * nu;
        self.v += kv * nu;
        let (pp, pv, vv) = (self.pp, self.pv, self.vv);
        self.pp = (1.0 - kp) * pp;
        self.pv = (1.0 - kp) * pv;
        self.vv = vv - kv * pv;
    }
}

fn main() {
    let sigma: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.05);
    let noise = Normal::new(0.0, sigma).expect("sigma >= 0");
    let (dt_orca, dt_frame, miss) = (0.25, 0.1, 0.10);
    let mut crowds = Vec::new();
    for seed in 1..=10u64 {
        let cfg = EvalConfig {
            seed,
            truth: TruthSource::Orca,
            ..Default::default()
        };
        crowds.push(truth_crowd(&cfg).expect("valid"));
    }
    // Per-step velocity increments (mid-interval to mid-interval).
    let (mut s2, mut n) = (0.0, 0usize);
    for c in &crowds {
        let steps = (c.duration() / dt_orca) as usize;
        for k in 1..steps {
            let a = c.at((k as f64 - 0.5) * dt_orca);
            let b = c.at((k as f64 + 0.5) * dt_orca);
            for (x, y) in a.iter().zip(&b) {
                s2 += (y.velocity[0] - x.velocity[0]).powi(2)
                    + (y.velocity[1] - x.velocity[1]).powi(2);
                n += 1;
            }
        }
    }
    let var_step = s2 / n as f64 / 2.0;
    println!("ORCA seeds 1-10, sigma {sigma} m, 10 Hz, 10 % misses; mean per-step increment variance {var_step:.4} (m/s)^2 per axis");
    for oracle in [false, true] {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut e2, mut m) = (0.0, 0usize);
        for c in &crowds {
            for i in 0..c.len() {
                let frames = (c.duration() / dt_frame).round() as usize;
                let h0 = c.at(0.0)[i];
                let mut f = [0usize, 1].map(|ax| Axis {
                    p: h0.position[ax],
                    v: 0.0,
                    pp: sigma * sigma,
                    pv: 0.0,
                    vv: 1.0,
                });
                let mut t = 0.0;
                let mut next_b = 1usize;
                for k in 1..=frames {
                    let tk = k as f64 * dt_frame;
                    // Boundaries strictly before the frame (at a tie the frame
                    // sees the velocity it moved with, then the step happens).
                    while (next_b as f64) * dt_orca < tk - 1e-9 {
                        let b = next_b as f64 * dt_orca;
                        let vb_old = c.at(b)[i].velocity;
                        let vb_new = c.at(b + 1e-6)[i].velocity;
                        for fa in f.iter_mut() {
                            fa.predict(b - t);
                            fa.vv += if oracle {
                                ((vb_new[0] - vb_old[0]).powi(2) + (vb_new[1] - vb_old[1]).powi(2))
                                    / 2.0
                                    + 1e-12
                            } else {
                                var_step
                            };
                        }
                        t = b;
                        next_b += 1;
                    }
                    let h = c.at(tk)[i];
                    for fa in f.iter_mut() {
                        fa.predict(tk - t);
                    }
                    t = tk;
                    if rng.random::<f64>() >= miss {
                        for (ax, fa) in f.iter_mut().enumerate() {
                            fa.update(h.position[ax] + noise.sample(&mut rng), sigma * sigma);
                        }
                    }
                    if tk >= 1.0 {
                        e2 += (f[0].v - h.velocity[0]).powi(2) + (f[1].v - h.velocity[1]).powi(2);
                        m += 1;
                    }
                }
            }
        }
        println!(
            "{}: velocity RMSE {:.4} m/s over {m} human-frames",
            if oracle {
                "oracle (knows each step's increment size)"
            } else {
                "linear (knows the step times)"
            },
            (e2 / m as f64).sqrt()
        );
    }
}
