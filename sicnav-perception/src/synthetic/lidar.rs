//! Synthetic Ouster-like range images of a person, for the centroid filter.
//!
//! An `H x W` spinning lidar (vertical field of view +-22.5 deg, 360 deg
//! horizontally, like an OS1-128 at 1024 columns) at height `sensor_height`
//! above a flat ground sees one person (a vertical cylinder of radius 0.22 m and
//! height 1.75 m) at distance `d` in front of a wall (a vertical plane
//! perpendicular to the line of sight, `gap` metres behind the person). Pixel
//! `(u, v)` casts the ray of azimuth `pi - 2 pi (u + 0.5) / W` and elevation
//! `22.5 deg - 45 deg (v + 0.5) / H`; its point is the nearest hit, with
//! Gaussian range noise. The masks imitate a segmentation network's errors:
//! the person's pixels dilated by a few pixels (which adds background around the
//! silhouette), plus a band of ground pixels below the feet; and a bounding-box
//! polygon.

use crate::detection::{Mask, OrganizedCloud};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

/// A generated scene.
#[derive(Clone, Debug)]
pub struct PersonScene {
    /// The organised cloud.
    pub cloud: OrganizedCloud,
    /// Dilated silhouette + ground band, as a pixel list.
    pub mask: Mask,
    /// Bounding box of the dilated silhouette and the ground band, as a polygon.
    pub box_polygon: Mask,
    /// Mean of the person's own (noise-free) points: what the filter should recover.
    pub surface_centroid: [f64; 3],
    /// The person's axis `[x, y]`.
    pub axis: [f64; 2],
    /// Pixels of the mask that are not the person.
    pub foreign_fraction: f64,
}

/// Scene parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneConfig {
    /// Image width (default 1024).
    pub width: usize,
    /// Image height (default 128).
    pub height: usize,
    /// Sensor height above ground (default 0.5 m).
    pub sensor_height: f64,
    /// Range noise standard deviation (default 0.01 m).
    pub range_sigma: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            width: 1024,
            height: 128,
            sensor_height: 0.5,
            range_sigma: 0.01,
        }
    }
}

const BODY_R: f64 = 0.22;
const BODY_H: f64 = 1.75;

#[derive(Clone, Copy, PartialEq)]
enum Hit {
    Person,
    Ground,
    Wall,
}

/// A random scene: distance 2-12 m, azimuth +-60 deg, wall 0.8-6 m behind,
/// dilation 1-3 pixels, ground band 1-4 rows.
pub fn person_scene(cfg: &SceneConfig, seed: u64) -> PersonScene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = rng.random_range(2.0..12.0);
    let phi: f64 = rng.random_range(-PI / 3.0..PI / 3.0);
    render(cfg, [d * phi.cos(), d * phi.sin()], &mut rng)
}

/// A scene with the person's axis at `axis` (sensor frame, m; at least 0.5 m
/// away); wall gap, dilation, ground band and range noise drawn with `seed`.
pub fn person_scene_at(cfg: &SceneConfig, axis: [f64; 2], seed: u64) -> PersonScene {
    render(cfg, axis, &mut ChaCha8Rng::seed_from_u64(seed))
}

fn render(cfg: &SceneConfig, axis: [f64; 2], rng: &mut ChaCha8Rng) -> PersonScene {
    let d = axis[0].hypot(axis[1]).max(0.5);
    let phi = axis[1].atan2(axis[0]);
    let gap = rng.random_range(0.8..6.0);
    let dilate = rng.random_range(1..=3) as i64;
    let band = rng.random_range(1..=4) as i64;
    let noise = Normal::new(0.0, cfg.range_sigma.max(1e-9)).expect("positive sigma");
    let axis = [d * phi.cos(), d * phi.sin()];
    let nrm = [phi.cos(), phi.sin()];
    let wall_d = d + gap;
    let hz = -cfg.sensor_height;
    let (w, h) = (cfg.width, cfg.height);
    let mut pts = vec![[f32::NAN; 3]; w * h];
    let mut kind = vec![None; w * h];
    let mut surf = [0.0; 3];
    let mut n_surf = 0usize;
    for v in 0..h {
        let el = (22.5 - 45.0 * (v as f64 + 0.5) / h as f64).to_radians();
        for u in 0..w {
            let az = PI - 2.0 * PI * (u as f64 + 0.5) / w as f64;
            let dir = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let mut best = (f64::INFINITY, Hit::Wall);
            if dir[2] < -1e-9 {
                best = (hz / dir[2], Hit::Ground);
            }
            let dn = dir[0] * nrm[0] + dir[1] * nrm[1];
            if dn > 1e-9 {
                let t = wall_d / dn;
                if t < best.0 {
                    best = (t, Hit::Wall);
                }
            }
            // Cylinder: |(t dir_xy) - axis| = R.
            let a = dir[0] * dir[0] + dir[1] * dir[1];
            let b = -2.0 * (dir[0] * axis[0] + dir[1] * axis[1]);
            let c = axis[0] * axis[0] + axis[1] * axis[1] - BODY_R * BODY_R;
            let disc = b * b - 4.0 * a * c;
            if a > 1e-12 && disc >= 0.0 {
                let t = (-b - disc.sqrt()) / (2.0 * a);
                let z = t * dir[2];
                if t > 0.0 && t < best.0 && z >= hz && z <= hz + BODY_H {
                    best = (t, Hit::Person);
                }
            }
            if !best.0.is_finite() || best.0 > 120.0 {
                continue;
            }
            let t = best.0;
            if best.1 == Hit::Person {
                for k in 0..3 {
                    surf[k] += t * dir[k];
                }
                n_surf += 1;
            }
            let tn = t + noise.sample(rng);
            pts[v * w + u] = [
                (tn * dir[0]) as f32,
                (tn * dir[1]) as f32,
                (tn * dir[2]) as f32,
            ];
            kind[v * w + u] = Some(best.1);
        }
    }
    let person: Vec<(i64, i64)> = (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .filter(|&(u, v)| kind[v * w + u] == Some(Hit::Person))
        .map(|(u, v)| (u as i64, v as i64))
        .collect();
    let mut mask_set = std::collections::BTreeSet::new();
    let (mut u0, mut u1, mut v0, mut v1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
    for &(u, v) in &person {
        for du in -dilate..=dilate {
            for dv in -dilate..=dilate {
                let (uu, vv) = (u + du, v + dv);
                if uu >= 0 && vv >= 0 && (uu as usize) < w && (vv as usize) < h {
                    mask_set.insert((uu, vv));
                }
            }
        }
        u0 = u0.min(u);
        u1 = u1.max(u);
        v0 = v0.min(v);
        v1 = v1.max(v);
    }
    // Ground band below the lowest person row, as wide as the silhouette.
    for v in v1 + 1..=(v1 + band).min(h as i64 - 1) {
        for u in u0..=u1 {
            mask_set.insert((u, v));
        }
    }
    let foreign = mask_set
        .iter()
        .filter(|&&(u, v)| kind[v as usize * w + u as usize] != Some(Hit::Person))
        .count();
    let foreign_fraction = foreign as f64 / mask_set.len().max(1) as f64;
    let (bu0, bu1) = (
        (u0 - dilate).max(0) as f64,
        (u1 + dilate).min(w as i64 - 1) as f64,
    );
    let (bv0, bv1) = (
        (v0 - dilate).max(0) as f64,
        (v1 + band).min(h as i64 - 1) as f64,
    );
    PersonScene {
        cloud: OrganizedCloud::new(w, h, pts).expect("sizes match"),
        mask: Mask::Pixels(
            mask_set
                .iter()
                .map(|&(u, v)| [u as u32, v as u32])
                .collect(),
        ),
        box_polygon: Mask::Polygon(vec![[bu0, bv0], [bu1, bv0], [bu1, bv1], [bu0, bv1]]),
        surface_centroid: surf.map(|s| s / n_surf.max(1) as f64),
        axis,
        foreign_fraction,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detection::{extract_centroid, plain_centroid, ExtractionConfig};

    fn xy_err(a: [f64; 3], b: [f64; 3]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    /// The range-percentile filter against the plain mean, on 100 seeded scenes
    /// with masks that include ground and background pixels.
    #[test]
    fn percentile_filter_shrinks_centroid_error() {
        let cfg = SceneConfig::default();
        let ex = ExtractionConfig::default();
        let n = 100;
        let mut res = [[0.0f64; 2]; 2]; // [mask kind][plain, filtered] mean xy error
        let mut axis_err = [0.0f64; 2];
        let mut worse = 0;
        let mut foreign = 0.0;
        for seed in 0..n {
            let s = person_scene(&cfg, 1000 + seed);
            foreign += s.foreign_fraction;
            for (k, m) in [&s.mask, &s.box_polygon].into_iter().enumerate() {
                let plain = plain_centroid(m, &s.cloud, &ex).unwrap();
                let filt = extract_centroid(m, 0.9, &s.cloud, &ex).unwrap();
                let (ep, ef) = (
                    xy_err(plain, s.surface_centroid),
                    xy_err(filt.centroid, s.surface_centroid),
                );
                res[k][0] += ep / n as f64;
                res[k][1] += ef / n as f64;
                if k == 0 {
                    if ef > ep {
                        worse += 1;
                    }
                    let ax = [s.axis[0], s.axis[1], 0.0];
                    axis_err[0] += xy_err([plain[0], plain[1], 0.0], ax) / n as f64;
                    axis_err[1] += xy_err([filt.centroid[0], filt.centroid[1], 0.0], ax) / n as f64;
                }
            }
        }
        eprintln!(
            "centroid study over {n} scenes (mean foreign-pixel fraction of the pixel masks {:.2}):\n\
             pixel mask : plain mean {:.3} m, percentile filter {:.3} m (x{:.1} smaller), worse in {worse}/{n}\n\
             box polygon: plain mean {:.3} m, percentile filter {:.3} m (x{:.1} smaller)\n\
             vs body axis (pixel mask): plain {:.3} m, filter {:.3} m",
            foreign / n as f64,
            res[0][0],
            res[0][1],
            res[0][0] / res[0][1],
            res[1][0],
            res[1][1],
            res[1][0] / res[1][1],
            axis_err[0],
            axis_err[1]
        );
        assert!(res[0][1] < 0.5 * res[0][0], "{res:?}");
        assert!(res[1][1] < 0.5 * res[1][0], "{res:?}");
        assert!(axis_err[1] < axis_err[0]);
        assert!(worse <= n / 10);
    }
}
