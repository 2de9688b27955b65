//! Ground removal for 3-D point clouds: a per-bin ground-plane fit in the
//! spirit of Patchwork++ (Lee et al. 2022), without its temporal adaptation.
//!
//! # Method
//! Points (z up, in any frame whose z axis is vertical) are binned in polar
//! coordinates around the sensor's `origin` xy: rings with the given radial
//! `ring_edges` (wider far away, where points are sparse), `sectors` equal
//! angular sectors. Each sector is processed from the inside out:
//! 1. *Seeds*: the mean height of the `num_lpr` lowest points (the lowest
//!    point representative, LPR); points below `LPR + seed_height` are seeds.
//! 2. *Plane*: principal component analysis of the seeds (normal = eigenvector
//!    of the smallest eigenvalue of their covariance); points within
//!    `distance_threshold` of the plane are ground; refit on them,
//!    `iterations` times. If the seeds span less than `0.1` m in their second
//!    direction (a strip), the inner bin's normal is kept and only the offset fitted.
//! 3. *Checks*: the plane must be upright (`n_z >= cos(max_slope)`) and its
//!    LPR no higher than `max_step` above the inner bin's ground (else the bin
//!    sees the top of an object, not the floor); a rejected bin has no ground.
//!    Bins with fewer than `min_points` points are ground below
//!    `inner ground + distance_threshold`.
//!
//! # Limits
//! - **Steps going down** (a drop-off, stairs down, a platform edge) are not
//!   detected: the lower ground is simply not seen or is fitted as ground; the
//!   paper names this as a limitation too. Non-drivable flat areas (grass,
//!   road lanes) are ground as well.
//! - Curbs lower than `distance_threshold` (default 5 cm) vanish with the ground;
//!   higher curb faces stay as obstacle points. A raised surface filling a
//!   whole bin (a sidewalk) is ground if it is at most `max_step` above the inner bin.
//! - Slopes steeper than `max_slope` are obstacles; no tracking over time.

use crate::MappingError;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Parameters of the ground segmentation.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundParams {
    /// Ring boundaries in metres from the sensor (default `[0.3, 2, 4, 7, 11, 16, 22, 30]`);
    /// points outside are never ground.
    pub ring_edges: Vec<f64>,
    /// Angular sectors per ring (default 32).
    pub sectors: usize,
    /// Number of lowest points of the LPR (default 10).
    pub num_lpr: usize,
    /// Seeds lie below `LPR + seed_height` (m, default 0.05).
    pub seed_height: f64,
    /// Ground points lie within this distance of the plane (m, default 0.05).
    pub distance_threshold: f64,
    /// Plane refits (default 3).
    pub iterations: usize,
    /// Largest ground slope (rad, default 25 degrees).
    pub max_slope: f64,
    /// Largest rise of the ground between neighbouring rings (m, default 0.3).
    pub max_step: f64,
    /// Bins with fewer points use the inner plane (default 5).
    pub min_points: usize,
    /// Expected ground height at the sensor's position (default 0.0).
    pub ground_z: f64,
}

impl Default for GroundParams {
    fn default() -> Self {
        Self {
            ring_edges: vec![0.3, 2.0, 4.0, 7.0, 11.0, 16.0, 22.0, 30.0],
            sectors: 32,
            num_lpr: 10,
            seed_height: 0.05,
            distance_threshold: 0.05,
            iterations: 3,
            max_slope: 25f64.to_radians(),
            max_step: 0.3,
            min_points: 5,
            ground_z: 0.0,
        }
    }
}

impl GroundParams {
    /// Checks ranges.
    ///
    /// # Errors
    /// [`MappingError::InvalidParameter`].
    pub fn validate(&self) -> Result<(), MappingError> {
        let bad = |m: &str| Err(MappingError::InvalidParameter(m.to_string()));
        if self.ring_edges.len() < 2
            || self.ring_edges.windows(2).any(|w| !(w[1] > w[0]))
            || !(self.ring_edges[0] >= 0.0)
        {
            return bad("ring_edges must be at least two increasing non-negative radii");
        }
        if self.sectors == 0 || self.num_lpr == 0 {
            return bad("sectors and num_lpr must be positive");
        }
        if !(self.seed_height > 0.0 && self.distance_threshold > 0.0 && self.max_step >= 0.0) {
            return bad(
                "seed_height and distance_threshold must be positive, max_step non-negative",
            );
        }
        if !(self.max_slope > 0.0
            && self.max_slope < std::f64::consts::FRAC_PI_2
            && self.ground_z.is_finite())
        {
            return bad("max_slope must lie in (0, pi/2) and ground_z be finite");
        }
        Ok(())
    }
}

/// A ground plane `n . p = d` with `n_z > 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Offset.
    pub d: f64,
}

impl Plane {
    /// Height of the plane at `(x, y)`.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let [a, b, c] = self.normal;
        (self.d - a * x - b * y) / c
    }
    /// Signed distance of a point.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        self.normal[0] * p[0] + self.normal[1] * p[1] + self.normal[2] * p[2] - self.d
    }
}

fn fit_plane(pts: &[[f64; 3]], prior: [f64; 3]) -> Plane {
    let n = pts.len().max(1) as f64;
    let mut m = Vector3::zeros();
    for p in pts {
        m += Vector3::new(p[0], p[1], p[2]);
    }
    m /= n;
    let mut c = Matrix3::zeros();
    for p in pts {
        let d = Vector3::new(p[0], p[1], p[2]) - m;
        c += d * d.transpose();
    }
    c /= n;
    let eig = SymmetricEigen::new(c);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let normal = if eig.eigenvalues[idx[1]] < 0.1 * 0.1 || pts.len() < 3 {
        Vector3::new(prior[0], prior[1], prior[2])
    } else {
        let v = eig.eigenvectors.column(idx[0]).into_owned();
        if v[2] < 0.0 {
            -v
        } else {
            v
        }
    };
    Plane {
        normal: [normal[0], normal[1], normal[2]],
        d: normal.dot(&m),
    }
}

/// Result of a segmentation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GroundSegmentation {
    /// Per input point: true for ground.
    pub ground: Vec<bool>,
    /// Number of ground points.
    pub n_ground: usize,
}

/// Labels ground points. Non-finite points are not ground.
///
/// # Errors
/// Invalid parameters.
pub fn segment_ground(
    points: &[[f64; 3]],
    origin: [f64; 2],
    p: &GroundParams,
) -> Result<GroundSegmentation, MappingError> {
    p.validate()?;
    let rings = p.ring_edges.len() - 1;
    let nb = rings * p.sectors;
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nb];
    for (k, q) in points.iter().enumerate() {
        if !q.iter().all(|v| v.is_finite()) {
            continue;
        }
        let (dx, dy) = (q[0] - origin[0], q[1] - origin[1]);
        let r = dx.hypot(dy);
        if r < p.ring_edges[0] || r >= p.ring_edges[rings] {
            continue;
        }
        let ring = p.ring_edges.partition_point(|&e| e <= r) - 1;
        let a = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let s = ((a / std::f64::consts::TAU * p.sectors as f64) as usize).min(p.sectors - 1);
        bins[ring * p.sectors + s].push(k as u32);
    }
    let mut ground = vec![false; points.len()];
    let cos_slope = p.max_slope.cos();
    for s in 0..p.sectors {
        let mut prior = Plane {
            normal: [0.0, 0.0, 1.0],
            d: p.ground_z,
        };
        for ring in 0..rings {
            let idx = &bins[ring * p.sectors + s];
            if idx.is_empty() {
                continue;
            }
            let pts: Vec<[f64; 3]> = idx.iter().map(|&k| points[k as usize]).collect();
            if pts.len() < p.min_points {
                for (&k, q) in idx.iter().zip(&pts) {
                    if q[2] - prior.height_at(q[0], q[1]) <= p.distance_threshold {
                        ground[k as usize] = true;
                    }
                }
                continue;
            }
            let mut zs: Vec<f64> = pts.iter().map(|q| q[2]).collect();
            zs.sort_by(f64::total_cmp);
            let lpr =
                zs[..p.num_lpr.min(zs.len())].iter().sum::<f64>() / p.num_lpr.min(zs.len()) as f64;
            // Expected ground height here from the inner plane.
            let (mx, my) = pts.iter().fold((0.0, 0.0), |a, q| (a.0 + q[0], a.1 + q[1]));
            let (mx, my) = (mx / pts.len() as f64, my / pts.len() as f64);
            if lpr - prior.height_at(mx, my) > p.max_step {
                continue; // only object tops visible
            }
            let mut sel: Vec<[f64; 3]> = pts
                .iter()
                .copied()
                .filter(|q| q[2] < lpr + p.seed_height)
                .collect();
            let mut plane = fit_plane(&sel, prior.normal);
            for _ in 0..p.iterations {
                sel = pts
                    .iter()
                    .copied()
                    .filter(|q| plane.distance(*q).abs() <= p.distance_threshold)
                    .collect();
                if sel.len() < 3 {
                    break;
                }
                plane = fit_plane(&sel, prior.normal);
            }
            if plane.normal[2] < cos_slope {
                continue; // a wall, not ground
            }
            for (&k, q) in idx.iter().zip(&pts) {
                if plane.distance(*q).abs() <= p.distance_threshold {
                    ground[k as usize] = true;
                }
            }
            prior = plane;
        }
    }
    let n_ground = ground.iter().filter(|&&g| g).count();
    Ok(GroundSegmentation { ground, n_ground })
}

/// The non-ground points, in order.
///
/// # Errors
/// Invalid parameters.
pub fn remove_ground(
    points: &[[f64; 3]],
    origin: [f64; 2],
    p: &GroundParams,
) -> Result<Vec<[f64; 3]>, MappingError> {
    let seg = segment_ground(points, origin, p)?;
    Ok(points
        .iter()
        .zip(&seg.ground)
        .filter(|(_, &g)| !g)
        .map(|(q, _)| *q)
        .collect())
}

/// Integrates a 3-D cloud into a 2-D grid: removes the ground, keeps points
/// between `min_height` and `max_height` above `ground_z` (the robot's
/// height band; overhangs above it are no obstacles), and ray-casts their xy
/// from the sensor's xy with the human filter of [`crate::OccupancyGrid::integrate_scan`].
///
/// # Errors
/// Invalid ground parameters.
pub fn integrate_cloud(
    grid: &mut crate::OccupancyGrid,
    sensor: [f64; 3],
    points: &[[f64; 3]],
    params: &GroundParams,
    height_band: [f64; 2],
    tracked_humans: &[[f64; 2]],
) -> Result<usize, MappingError> {
    let kept = remove_ground(points, [sensor[0], sensor[1]], params)?;
    let flat: Vec<[f64; 2]> = kept
        .iter()
        .filter(|q| {
            let h = q[2] - params.ground_z;
            h >= height_band[0] && h <= height_band[1]
        })
        .map(|q| [q[0], q[1]])
        .collect();
    grid.integrate_scan([sensor[0], sensor[1]], &flat, tracked_humans);
    Ok(flat.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[derive(Clone, Copy, PartialEq, Debug)]
    enum Kind {
        Road,
        Ramp,
        CurbFace,
        Box,
        Pole,
        Sidewalk,
    }

    /// Road z = 0 for y < 6, a 12 cm curb face at y = 6 (x in 2..10) with a
    /// raised sidewalk beyond, a 5 degree ramp for x < -3, a 0.6 m box and a pole.
    fn scene(seed: u64) -> Vec<([f64; 3], Kind)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        let noise = |rng: &mut ChaCha8Rng| rng.random_range(-0.01..0.01);
        for _ in 0..30000 {
            let x = rng.random_range(-15.0..15.0f64);
            let y = rng.random_range(-15.0..15.0f64);
            if x.hypot(y) < 0.5 {
                continue;
            }
            if x < -3.0 {
                let z = (-3.0 - x) * 5f64.to_radians().tan();
                out.push(([x, y, z + noise(&mut rng)], Kind::Ramp));
            } else if y < 6.0 || !(2.0..10.0).contains(&x) {
                out.push(([x, y, noise(&mut rng)], Kind::Road));
            } else {
                out.push(([x, y, 0.12 + noise(&mut rng)], Kind::Sidewalk));
            }
        }
        for _ in 0..400 {
            let x = rng.random_range(2.0..10.0);
            let z = rng.random_range(0.0..0.12);
            out.push(([x, 6.0 + noise(&mut rng), z], Kind::CurbFace));
        }
        for _ in 0..1500 {
            // Box 1 x 1 x 0.6 at (5, -5): its four faces and top.
            let f = rng.random_range(0..5);
            let (u, v) = (rng.random_range(-0.5..0.5), rng.random_range(0.0..0.6));
            let q = match f {
                0 => [5.0 - 0.5, -5.0 + u, v],
                1 => [5.0 + 0.5, -5.0 + u, v],
                2 => [5.0 + u, -5.5, v],
                3 => [5.0 + u, -4.5, v],
                _ => [5.0 + u, -5.0 + rng.random_range(-0.5..0.5), 0.6],
            };
            out.push((q, Kind::Box));
        }
        for _ in 0..300 {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            out.push((
                [
                    -1.0 + 0.05 * a.cos(),
                    8.0 + 0.05 * a.sin(),
                    rng.random_range(0.0..2.0),
                ],
                Kind::Pole,
            ));
        }
        out
    }

    #[test]
    fn floor_and_ramp_removed_obstacles_and_curb_kept() {
        let sc = scene(3);
        let pts: Vec<[f64; 3]> = sc.iter().map(|x| x.0).collect();
        let seg = segment_ground(&pts, [0.0, 0.0], &GroundParams::default()).unwrap();
        let frac = |k: Kind, ground: bool, pred: &dyn Fn(&[f64; 3]) -> bool| {
            let sel: Vec<usize> = (0..sc.len())
                .filter(|&i| sc[i].1 == k && pred(&sc[i].0))
                .collect();
            sel.iter().filter(|&&i| seg.ground[i] == ground).count() as f64
                / sel.len().max(1) as f64
        };
        let all = |_: &[f64; 3]| true;
        assert!(
            frac(Kind::Road, true, &all) > 0.97,
            "road removed {}",
            frac(Kind::Road, true, &all)
        );
        assert!(
            frac(Kind::Ramp, true, &all) > 0.93,
            "ramp removed {}",
            frac(Kind::Ramp, true, &all)
        );
        let high = |q: &[f64; 3]| q[2] > 0.08;
        assert!(
            frac(Kind::CurbFace, false, &high) > 0.9,
            "curb kept {}",
            frac(Kind::CurbFace, false, &high)
        );
        let above = |q: &[f64; 3]| q[2] > 0.07;
        assert!(
            frac(Kind::Box, false, &above) > 0.97,
            "box kept {}",
            frac(Kind::Box, false, &above)
        );
        assert!(
            frac(Kind::Pole, false, &above) > 0.97,
            "pole kept {}",
            frac(Kind::Pole, false, &above)
        );
    }

    #[test]
    fn cloud_to_grid_marks_obstacles_not_floor() {
        let sc = scene(5);
        let pts: Vec<[f64; 3]> = sc.iter().map(|x| x.0).collect();
        let info = crate::GridInfo::new(300, 300, 0.1, [-15.0, -15.0]).unwrap();
        let mut g = crate::OccupancyGrid::new(info, crate::LogOddsParams::default()).unwrap();
        for _ in 0..3 {
            integrate_cloud(
                &mut g,
                [0.0, 0.0, 0.5],
                &pts,
                &GroundParams::default(),
                [0.08, 1.5],
                &[],
            )
            .unwrap();
        }
        let occ = |p: [f64; 2]| {
            let (i, j) = info.cell_in(p).unwrap();
            g.state(i, j) == crate::CellState::Occupied
        };
        assert!(occ([4.5, -5.0]) || occ([4.55, -5.0]), "box face missing");
        assert!(
            !occ([1.0, -8.0]) && !occ([-8.0, 3.0]),
            "floor or ramp in the grid"
        );
        let occupied = g.occupied_mask().iter().filter(|&&o| o).count();
        assert!(
            occupied < 400,
            "{occupied} occupied cells: ground leaked in"
        );
    }

    #[test]
    fn bad_points_and_params() {
        let pts = vec![[f64::NAN, 0.0, 0.0], [1.0, 1.0, 0.0]];
        let seg = segment_ground(&pts, [0.0, 0.0], &GroundParams::default()).unwrap();
        assert!(!seg.ground[0]);
        let p = GroundParams {
            ring_edges: vec![1.0],
            ..Default::default()
        };
        assert!(segment_ground(&pts, [0.0, 0.0], &p).is_err());
    }
}
