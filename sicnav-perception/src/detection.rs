//! Human detections from lidar images: mask + organised point cloud -> 3-D centroid.
//!
//! An Ouster lidar delivers signal, reflectivity and range *images* of `H x W`
//! pixels, and every pixel is one point of the organised point cloud. The
//! instance-segmentation network (YOLOv9-seg in the paper) runs on the signal and
//! reflectivity images outside this crate; its detections arrive here as masks
//! ([`Mask`]: a pixel list or a contour polygon) with a confidence, in the JSON
//! shape of [`crate::messages::MaskFrame`]. No network weights are loaded here.
//!
//! A mask drawn around a person also covers pixels of the ground at their feet
//! and of the background between their arms and legs. Following Sec. II-B of the
//! paper, [`extract_centroid`] sorts the ranges `r_i = ||p_i||` of the mask's
//! valid pixels, keeps those with
//!
//! ```text
//! Q(q_lo) <= r_i <= Q(q_hi),      (q_lo, q_hi) = (0.05, 0.65) by default,
//! ```
//!
//! where `Q(q)` is the empirical quantile with linear interpolation between
//! order statistics (`Q(q) = r_(floor(h)) + (h - floor(h)) (r_(floor(h)+1) -
//! r_(floor(h)))`, `h = q (n - 1)`, ranks from 0), and returns the Euclidean mean
//! `c = (1/m) sum p_i` of the `m` kept 3-D points. The upper quantile well below
//! the median-to-max range removes the far background, the lower one removes
//! stray near returns (ground right in front, a passing arm).
//!
//! Pixels with a non-finite coordinate or a range of zero ("no return" on
//! Ouster sensors) are invalid and never used.

use serde::{Deserialize, Serialize};

/// A detection mask in image coordinates: `u` is the column (0..W), `v` the row
/// (0..H), as in OpenCV contours.
///
/// JSON: `{"pixels": [[u, v], ...]}` or `{"polygon": [[u, v], ...]}` (a closed
/// contour; the last vertex connects back to the first; fractional vertices are
/// allowed). The image's horizontal wrap-around (360 degrees) is not modelled:
/// a contour crossing the seam must be split into two masks by the producer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mask {
    /// The mask's pixels `[u, v]` (duplicates are counted once).
    Pixels(Vec<[u32; 2]>),
    /// A contour polygon `[u, v]`; pixels whose centre lies inside or on the
    /// boundary belong to the mask.
    Polygon(Vec<[f64; 2]>),
}

/// An organised point cloud: `height x width` pixels in row-major order, each one
/// 3-D point `[x, y, z]` in the sensor frame (m). Invalid pixels are `NaN` or
/// all-zero.
#[derive(Clone, Debug, PartialEq)]
pub struct OrganizedCloud {
    width: usize,
    height: usize,
    points: Vec<[f32; 3]>,
}

/// Errors of building an [`OrganizedCloud`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// Width or height is zero.
    #[error("organised cloud has a zero dimension ({width} x {height})")]
    ZeroSize {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// The number of points (or bytes) does not match `width x height`.
    #[error("organised cloud of {width} x {height} needs {expected} {unit}, got {got}")]
    SizeMismatch {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
        /// Expected count.
        expected: usize,
        /// Received count.
        got: usize,
        /// `points` or `bytes`.
        unit: &'static str,
    },
}

impl OrganizedCloud {
    /// A cloud from row-major points; `points.len()` must be `width * height`.
    pub fn new(width: usize, height: usize, points: Vec<[f32; 3]>) -> Result<Self, CloudError> {
        if width == 0 || height == 0 {
            return Err(CloudError::ZeroSize { width, height });
        }
        let expected = width.saturating_mul(height);
        if points.len() != expected {
            return Err(CloudError::SizeMismatch {
                width,
                height,
                expected,
                got: points.len(),
                unit: "points",
            });
        }
        Ok(Self {
            width,
            height,
            points,
        })
    }

    /// A cloud from the raw little-endian `f32` triplets `x y z` of a ROS
    /// `PointCloud2`-like buffer without padding (12 bytes per pixel, row-major).
    pub fn from_xyz_le_bytes(
        width: usize,
        height: usize,
        bytes: &[u8],
    ) -> Result<Self, CloudError> {
        if width == 0 || height == 0 {
            return Err(CloudError::ZeroSize { width, height });
        }
        let expected = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(12))
            .unwrap_or(usize::MAX);
        if bytes.len() != expected {
            return Err(CloudError::SizeMismatch {
                width,
                height,
                expected,
                got: bytes.len(),
                unit: "bytes",
            });
        }
        let points = bytes
            .chunks_exact(12)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                [f(0), f(4), f(8)]
            })
            .collect();
        Self::new(width, height, points)
    }

    /// Image width W (columns).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height H (rows).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The point of pixel `(u, v)` if it is inside the image.
    pub fn point(&self, u: usize, v: usize) -> Option<[f32; 3]> {
        (u < self.width && v < self.height).then(|| self.points[v * self.width + u])
    }
}

/// Parameters of [`extract_centroid`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ExtractionConfig {
    /// Lower range quantile kept (default 0.05, the paper's 5th percentile).
    pub lower_quantile: f64,
    /// Upper range quantile kept (default 0.65, the paper's 65th percentile).
    pub upper_quantile: f64,
    /// Fewest kept points for a detection (default 3).
    pub min_points: usize,
    /// Ranges below this are treated as invalid (m, default 0.05; Ouster
    /// reports 0 for "no return").
    pub min_range: f64,
    /// Ranges above this are treated as invalid (m, default 200).
    pub max_range: f64,
}

impl Default for ExtractionConfig {
    fn default() -> Self {
        Self {
            lower_quantile: 0.05,
            upper_quantile: 0.65,
            min_points: 3,
            min_range: 0.05,
            max_range: 200.0,
        }
    }
}

impl ExtractionConfig {
    /// Checks `0 <= lower < upper <= 1`, `min_points >= 1` and the range bounds.
    pub fn validate(&self) -> Result<(), DetectionError> {
        let (lo, hi) = (self.lower_quantile, self.upper_quantile);
        if !(lo.is_finite() && hi.is_finite() && (0.0..=1.0).contains(&lo) && hi <= 1.0 && lo < hi)
        {
            return Err(DetectionError::InvalidQuantiles { lo, hi });
        }
        if self.min_points == 0 {
            return Err(DetectionError::InvalidConfig("min_points must be >= 1"));
        }
        if !(self.min_range.is_finite() && self.min_range >= 0.0 && self.max_range > self.min_range)
        {
            return Err(DetectionError::InvalidConfig(
                "need finite 0 <= min_range < max_range",
            ));
        }
        Ok(())
    }
}

/// Why a mask gave no detection.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DetectionError {
    /// The mask has no pixel (or no vertex).
    #[error("empty mask")]
    EmptyMask,
    /// A polygon with fewer than 3 vertices, a non-finite vertex or zero area.
    #[error("degenerate polygon: {0}")]
    DegeneratePolygon(&'static str),
    /// No pixel of the mask lies inside the image.
    #[error("mask lies outside the {width} x {height} image")]
    OutsideImage {
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// The mask's pixels have no valid lidar return.
    #[error("none of the mask's {pixels} pixels has a valid return")]
    NoValidReturns {
        /// Pixels of the mask inside the image.
        pixels: usize,
    },
    /// Too few points survive the range-percentile filter.
    #[error("only {kept} points kept after the range filter, need {required}")]
    TooFewPoints {
        /// Kept points.
        kept: usize,
        /// Required points.
        required: usize,
    },
    /// The confidence is not a finite number in [0, 1].
    #[error("confidence {0} is not in [0, 1]")]
    InvalidConfidence(f64),
    /// The quantiles are not `0 <= lo < hi <= 1`.
    #[error("range quantiles ({lo}, {hi}) must satisfy 0 <= lo < hi <= 1")]
    InvalidQuantiles {
        /// Lower quantile.
        lo: f64,
        /// Upper quantile.
        hi: f64,
    },
    /// Another configuration error.
    #[error("invalid extraction config: {0}")]
    InvalidConfig(&'static str),
}

/// A detection reduced to a 3-D point in the sensor frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detection3D {
    /// Euclidean mean of the kept points `[x, y, z]` (m, sensor frame).
    pub centroid: [f64; 3],
    /// The detector's confidence, passed through (in [0, 1]).
    pub confidence: f64,
    /// Number of points averaged.
    pub point_count: usize,
    /// Valid returns of the mask before the range filter.
    pub valid_count: usize,
    /// The kept range interval `[Q(lo), Q(hi)]` (m).
    pub range_interval: [f64; 2],
}

impl Detection3D {
    /// The centroid's ground-plane position in the world frame, for a sensor at
    /// world pose `(x, y, theta)`: `R(theta) [cx, cy] + [x, y]`.
    pub fn to_world_2d(&self, sensor_pose: [f64; 3]) -> [f64; 2] {
        let [x, y, th] = sensor_pose;
        let (s, c) = th.sin_cos();
        let [cx, cy, _] = self.centroid;
        [x + c * cx - s * cy, y + s * cx + c * cy]
    }
}

/// The pixels `(u, v)` of a mask that lie inside a `width x height` image,
/// sorted and without duplicates.
pub fn mask_pixels(
    mask: &Mask,
    width: usize,
    height: usize,
) -> Result<Vec<(usize, usize)>, DetectionError> {
    let mut px: Vec<(usize, usize)> = match mask {
        Mask::Pixels(p) => {
            if p.is_empty() {
                return Err(DetectionError::EmptyMask);
            }
            p.iter()
                .map(|&[u, v]| (u as usize, v as usize))
                .filter(|&(u, v)| u < width && v < height)
                .collect()
        }
        Mask::Polygon(poly) => rasterize_polygon(poly, width, height)?,
    };
    px.sort_unstable_by_key(|&(u, v)| (v, u));
    px.dedup();
    if px.is_empty() {
        return Err(DetectionError::OutsideImage { width, height });
    }
    Ok(px)
}

/// Scan-line fill of a closed polygon, clipped to the image: a pixel `(u, v)`
/// belongs to it if its centre `(u, v)` is inside (even-odd rule) or within half
/// a pixel of an edge.
fn rasterize_polygon(
    poly: &[[f64; 2]],
    width: usize,
    height: usize,
) -> Result<Vec<(usize, usize)>, DetectionError> {
    if poly.is_empty() {
        return Err(DetectionError::EmptyMask);
    }
    if poly.len() < 3 {
        return Err(DetectionError::DegeneratePolygon("fewer than 3 vertices"));
    }
    if poly.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(DetectionError::DegeneratePolygon("non-finite vertex"));
    }
    let n = poly.len();
    let area2: f64 = (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if area2.abs() < 1e-9 {
        return Err(DetectionError::DegeneratePolygon("zero area"));
    }
    let (w, h) = (width as f64, height as f64);
    let vmin = poly.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let vmax = poly.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let umin = poly.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let umax = poly.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    if vmax < -0.5 || vmin > h - 0.5 || umax < -0.5 || umin > w - 0.5 {
        return Ok(Vec::new());
    }
    let v0 = vmin.ceil().max(0.0) as usize;
    let v1 = (vmax.floor().min(h - 1.0)).max(0.0) as usize;
    let mut out = Vec::new();
    let mut xs: Vec<f64> = Vec::with_capacity(n);
    for v in v0..=v1 {
        let y = v as f64;
        xs.clear();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            if (a[1] <= y && y < b[1]) || (b[1] <= y && y < a[1]) {
                xs.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            push_span(&mut out, pair[0], pair[1], v, w);
        }
    }
    // Boundary pixels (horizontal edges and thin slivers the scan line misses).
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).clamp(1, 4096);
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let (u, v) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            let (ur, vr) = (u.round(), v.round());
            if ur >= 0.0 && vr >= 0.0 && ur < w && vr < h {
                out.push((ur as usize, vr as usize));
            }
        }
    }
    Ok(out)
}

fn push_span(out: &mut Vec<(usize, usize)>, xa: f64, xb: f64, v: usize, w: f64) {
    let ua = xa.ceil().max(0.0);
    let ub = xb.floor().min(w - 1.0);
    if ub < ua {
        return;
    }
    for u in ua as usize..=ub as usize {
        out.push((u, v));
    }
}

/// Empirical quantile with linear interpolation of a sorted, non-empty slice.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    debug_assert!(!sorted.is_empty());
    let h = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let i = h.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
}

/// Valid 3-D points (f64) of a mask, with their ranges.
fn valid_points(
    mask: &Mask,
    cloud: &OrganizedCloud,
    cfg: &ExtractionConfig,
) -> Result<Vec<([f64; 3], f64)>, DetectionError> {
    let px = mask_pixels(mask, cloud.width, cloud.height)?;
    let pts: Vec<([f64; 3], f64)> = px
        .iter()
        .filter_map(|&(u, v)| cloud.point(u, v))
        .filter_map(|p| {
            let p = [p[0] as f64, p[1] as f64, p[2] as f64];
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            (r.is_finite() && r >= cfg.min_range && r <= cfg.max_range).then_some((p, r))
        })
        .collect();
    if pts.is_empty() {
        return Err(DetectionError::NoValidReturns { pixels: px.len() });
    }
    Ok(pts)
}

/// The 3-D centroid of a detection by the range-percentile filter (module docs).
pub fn extract_centroid(
    mask: &Mask,
    confidence: f64,
    cloud: &OrganizedCloud,
    cfg: &ExtractionConfig,
) -> Result<Detection3D, DetectionError> {
    cfg.validate()?;
    if !(confidence.is_finite() && (0.0..=1.0).contains(&confidence)) {
        return Err(DetectionError::InvalidConfidence(confidence));
    }
    let pts = valid_points(mask, cloud, cfg)?;
    let mut ranges: Vec<f64> = pts.iter().map(|p| p.1).collect();
    ranges.sort_by(f64::total_cmp);
    let lo = quantile_sorted(&ranges, cfg.lower_quantile);
    let hi = quantile_sorted(&ranges, cfg.upper_quantile);
    let mut sum = [0.0; 3];
    let mut m = 0usize;
    for (p, r) in &pts {
        if *r >= lo && *r <= hi {
            for k in 0..3 {
                sum[k] += p[k];
            }
            m += 1;
        }
    }
    if m < cfg.min_points {
        return Err(DetectionError::TooFewPoints {
            kept: m,
            required: cfg.min_points,
        });
    }
    Ok(Detection3D {
        centroid: sum.map(|s| s / m as f64),
        confidence,
        point_count: m,
        valid_count: pts.len(),
        range_interval: [lo, hi],
    })
}

/// The plain Euclidean mean of all valid points of the mask (no range filter):
/// the baseline the percentile filter is compared against.
pub fn plain_centroid(
    mask: &Mask,
    cloud: &OrganizedCloud,
    cfg: &ExtractionConfig,
) -> Result<[f64; 3], DetectionError> {
    let pts = valid_points(mask, cloud, cfg)?;
    let mut sum = [0.0; 3];
    for (p, _) in &pts {
        for k in 0..3 {
            sum[k] += p[k];
        }
    }
    Ok(sum.map(|s| s / pts.len() as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn flat_cloud(w: usize, h: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> OrganizedCloud {
        let pts = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(|(u, v)| f(u, v))
            .collect();
        OrganizedCloud::new(w, h, pts).unwrap()
    }

    #[test]
    fn quantiles_interpolate() {
        let s = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&s, 0.0), 0.0);
        assert_eq!(quantile_sorted(&s, 0.5), 2.0);
        assert!((quantile_sorted(&s, 0.65) - 2.6).abs() < 1e-12);
        assert_eq!(quantile_sorted(&[7.0], 0.3), 7.0);
    }

    #[test]
    fn polygon_rasterizes_rectangle() {
        let poly = Mask::Polygon(vec![[2.0, 1.0], [5.0, 1.0], [5.0, 3.0], [2.0, 3.0]]);
        let px = mask_pixels(&poly, 10, 10).unwrap();
        assert_eq!(px.len(), 4 * 3);
        assert!(px.contains(&(2, 1)) && px.contains(&(5, 3)));
        // Clipped to the image.
        let poly = Mask::Polygon(vec![[-5.0, -5.0], [3.0, -5.0], [3.0, 1.0], [-5.0, 1.0]]);
        assert_eq!(mask_pixels(&poly, 10, 10).unwrap().len(), 4 * 2);
    }

    #[test]
    fn bad_masks_are_rejected_with_reason() {
        let cloud = flat_cloud(4, 4, |_, _| [1.0, 0.0, 0.0]);
        let cfg = ExtractionConfig::default();
        let e = |m: Mask| extract_centroid(&m, 0.9, &cloud, &cfg).unwrap_err();
        assert_eq!(e(Mask::Pixels(vec![])), DetectionError::EmptyMask);
        assert_eq!(e(Mask::Polygon(vec![])), DetectionError::EmptyMask);
        assert!(matches!(
            e(Mask::Polygon(vec![[0.0, 0.0], [1.0, 1.0]])),
            DetectionError::DegeneratePolygon(_)
        ));
        assert!(matches!(
            e(Mask::Polygon(vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])),
            DetectionError::DegeneratePolygon("zero area")
        ));
        assert!(matches!(
            e(Mask::Pixels(vec![[9, 9]])),
            DetectionError::OutsideImage { .. }
        ));
        assert!(matches!(
            e(Mask::Pixels(vec![[0, 0], [1, 0]])),
            DetectionError::TooFewPoints { kept: 2, .. }
        ));
        let nan = flat_cloud(4, 4, |_, _| [f32::NAN, 0.0, 0.0]);
        assert!(matches!(
            extract_centroid(&Mask::Pixels(vec![[0, 0]]), 0.5, &nan, &cfg),
            Err(DetectionError::NoValidReturns { pixels: 1 })
        ));
        let m = Mask::Pixels(vec![[0, 0], [1, 0], [2, 0]]);
        assert!(matches!(
            extract_centroid(&m, f64::NAN, &cloud, &cfg),
            Err(DetectionError::InvalidConfidence(_))
        ));
        let bad = ExtractionConfig {
            lower_quantile: 0.7,
            ..cfg
        };
        assert!(matches!(
            extract_centroid(&m, 0.5, &cloud, &bad),
            Err(DetectionError::InvalidQuantiles { .. })
        ));
    }

    #[test]
    fn percentile_filter_drops_background() {
        // 20 person pixels at range ~4 m, 10 background pixels at 12 m.
        let cloud = flat_cloud(30, 1, |u, _| {
            if u < 20 {
                [4.0 + 0.01 * u as f32, 0.0, 0.0]
            } else {
                [12.0, 0.0, 0.0]
            }
        });
        let m = Mask::Pixels((0..30).map(|u| [u, 0]).collect());
        let cfg = ExtractionConfig::default();
        let d = extract_centroid(&m, 0.8, &cloud, &cfg).unwrap();
        assert!(d.centroid[0] < 4.2, "{d:?}");
        assert_eq!(d.valid_count, 30);
        let plain = plain_centroid(&m, &cloud, &cfg).unwrap();
        assert!(plain[0] > 6.0);
    }

    #[test]
    fn bytes_parser_checks_size() {
        let mut b = Vec::new();
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let c = OrganizedCloud::from_xyz_le_bytes(2, 1, &b).unwrap();
        assert_eq!(c.point(1, 0), Some([4.0, 5.0, 6.0]));
        assert!(OrganizedCloud::from_xyz_le_bytes(3, 1, &b).is_err());
        assert!(OrganizedCloud::from_xyz_le_bytes(0, 1, &b).is_err());
    }

    proptest! {
        /// Arbitrary bytes and dimensions never panic the cloud parser.
        #[test]
        fn cloud_parser_never_panics(w in 0usize..40, h in 0usize..40, bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
            let _ = OrganizedCloud::from_xyz_le_bytes(w, h, &bytes);
        }

        /// Arbitrary masks (huge, negative, NaN vertices) never panic the extractor.
        #[test]
        fn extractor_never_panics(
            poly in proptest::collection::vec((any::<f64>(), any::<f64>()), 0..8),
            pixels in proptest::collection::vec((any::<u32>(), 0u32..12), 0..20),
            conf in any::<f64>(),
            vals in proptest::collection::vec(any::<f32>(), 3 * 8 * 6),
        ) {
            let pts: Vec<[f32; 3]> = vals.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            let cloud = OrganizedCloud::new(8, 6, pts).unwrap();
            let cfg = ExtractionConfig::default();
            let poly: Vec<[f64; 2]> = poly.into_iter().map(|(a, b)| [a, b]).collect();
            let _ = extract_centroid(&Mask::Polygon(poly), conf, &cloud, &cfg);
            let px: Vec<[u32; 2]> = pixels.into_iter().map(|(a, b)| [a % 16, b]).collect();
            if let Ok(d) = extract_centroid(&Mask::Pixels(px), conf, &cloud, &cfg) {
                prop_assert!(d.centroid.iter().all(|c| c.is_finite()));
                prop_assert!(d.point_count >= cfg.min_points);
            }
        }
    }
}
