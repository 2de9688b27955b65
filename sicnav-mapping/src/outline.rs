//! Closed outlines of cell sets: the building blocks of the closed obstacle
//! regions of [`crate::segments`].
//!
//! # Thick parts: a square opening
//! [`square_opening`] keeps the cells of a mask covered by some `m x m` square
//! of mask cells (erosion then dilation by the square, both by run-length
//! sweeps, `O(cells)` for any `m`). With `m = floor(2 tol / res) + 1` the
//! opening holds the parts of an obstacle thicker than `2 tol`: an
//! axis-aligned wall of `n < m` cells has its cell centres within
//! `(n - 1) res / 2 <= tol - res / 2` of its centre line (half a cell of slack,
//! so a slightly tilted fit still holds them); axis-aligned
//! rectangles and walls of at least `m` cells are kept whole, including their
//! corners, and a half-plane at any angle is kept whole too.
//!
//! # Crack contours
//! [`trace_rings`] follows the cell edges between mask and non-mask cells
//! (beyond the grid is non-mask): every mask cell contributes its sides whose
//! neighbour is not in the mask, directed counter-clockwise around the cell,
//! so the region lies on the left; outer boundaries run counter-clockwise and
//! holes clockwise. At a vertex shared by two diagonal mask cells the right
//! turn is taken (8-connectivity, as the clusters). Only the corners are kept.
//! The even-odd union of the rings is exactly the union of the cells, and every
//! cell centre lies `res / 2` inside.
//!
//! # Simplification
//! [`simplify_ring`] is Douglas–Peucker on a closed ring (split at the
//! lexicographically smallest vertex, a convex corner, and the vertex farthest
//! from it). Every removed vertex lies within `eps` of the simplified ring, and
//! every point of a simplified edge lies within `eps` of the original chain it
//! replaces. Hence after simplification with `eps` every cell centre is within
//! `res / 2 + eps` of the ring boundary, and a cell centre farther than that
//! from the boundary keeps its even-odd inside/outside status: it is inside.

/// Morphological opening of `mask` (`w x h`, row-major) by an `m x m` square:
/// a cell is kept iff some `m x m` square of mask cells contains it (beyond the
/// grid is not mask). `m == 0` or a square larger than the grid keeps nothing.
///
/// Four row-major run-length sweeps: mask runs of `m` to the right, of those
/// `m` rows up (the lower-left anchors of full squares), then anchors within
/// `m - 1` to the left and `m - 1` rows down.
pub fn square_opening(w: usize, h: usize, mask: &[bool], m: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    if m == 0 || m > w || m > h || m > u16::MAX as usize || mask.len() != w * h {
        return out;
    }
    let m16 = m as u16;
    // Full squares: `run[k]` = mask cells to the right of k (capped), then the
    // number of rows above with a horizontal run of m.
    let mut anchor = vec![false; w * h];
    let mut col = vec![0u16; w];
    let mut any = false;
    for j in (0..h).rev() {
        let row = &mask[j * w..(j + 1) * w];
        let mut run = 0u16;
        for i in (0..w).rev() {
            run = if row[i] { (run + 1).min(m16) } else { 0 };
            col[i] = if run >= m16 { (col[i] + 1).min(m16) } else { 0 };
            if col[i] >= m16 {
                anchor[j * w + i] = true;
                any = true;
            }
        }
    }
    if !any {
        return out;
    }
    // Covered: an anchor within m - 1 to the left and m - 1 rows below.
    let far = m16;
    col.iter_mut().for_each(|c| *c = far);
    for j in 0..h {
        let mut since = far;
        for (i, c) in col.iter_mut().enumerate() {
            let k = j * w + i;
            since = if anchor[k] {
                0
            } else {
                since.saturating_add(1).min(far)
            };
            *c = if since < m16 {
                0
            } else {
                c.saturating_add(1).min(far)
            };
            out[k] = *c < m16 && mask[k];
        }
    }
    out
}

/// Cells of `w x h` within the `(2 r + 1)`-square around a cell of `mask` (a
/// square dilation; beyond the grid is not mask). Run-length sweeps both ways
/// along the rows, then both ways along the columns.
pub fn square_dilation(w: usize, h: usize, mask: &[bool], r: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    if mask.len() != w * h {
        return out;
    }
    let r = r.min(w.max(h));
    let far = r + 1;
    let mut rows = vec![false; w * h];
    for j in 0..h {
        let (src, dst) = (&mask[j * w..(j + 1) * w], &mut rows[j * w..(j + 1) * w]);
        let mut since = far;
        for i in 0..w {
            since = if src[i] { 0 } else { (since + 1).min(far) };
            dst[i] = since <= r;
        }
        since = far;
        for i in (0..w).rev() {
            since = if src[i] { 0 } else { (since + 1).min(far) };
            dst[i] |= since <= r;
        }
    }
    let mut col = vec![far; w];
    for j in 0..h {
        for (i, c) in col.iter_mut().enumerate() {
            let k = j * w + i;
            *c = if rows[k] { 0 } else { (*c + 1).min(far) };
            out[k] = *c <= r;
        }
    }
    col.iter_mut().for_each(|c| *c = far);
    for j in (0..h).rev() {
        for (i, c) in col.iter_mut().enumerate() {
            let k = j * w + i;
            *c = if rows[k] { 0 } else { (*c + 1).min(far) };
            out[k] |= *c <= r;
        }
    }
    out
}

/// A crack contour: corner vertices on the cell-corner lattice (`(i, j)` is the
/// lower-left corner of cell `(i, j)`), and the linear index of a mask cell on
/// its left (the region side).
#[derive(Clone, Debug, PartialEq)]
pub struct LatticeRing {
    /// Corner vertices in traversal order (region on the left).
    pub corners: Vec<(i32, i32)>,
    /// A mask cell adjacent to the ring.
    pub cell: usize,
}

const DIRS: [(i32, i32); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)]; // E, N, W, S

/// Crack contours of `mask` (`w x h`, row-major; beyond the grid is not mask).
pub fn trace_rings(w: usize, h: usize, mask: &[bool]) -> Vec<LatticeRing> {
    let vw = w + 1;
    let mut out_dirs = vec![0u8; (w + 1) * (h + 1)];
    let at = |i: i64, j: i64| -> bool {
        i >= 0
            && j >= 0
            && (i as usize) < w
            && (j as usize) < h
            && mask[j as usize * w + i as usize]
    };
    let mut starts = Vec::new();
    for j in 0..h {
        for i in 0..w {
            if !mask[j * w + i] {
                continue;
            }
            let (ii, jj) = (i as i64, j as i64);
            if !at(ii, jj - 1) {
                out_dirs[j * vw + i] |= 1; // bottom: (i, j) -> E
                starts.push(j * vw + i);
            }
            if !at(ii + 1, jj) {
                out_dirs[j * vw + i + 1] |= 2; // right: (i + 1, j) -> N
            }
            if !at(ii, jj + 1) {
                out_dirs[(j + 1) * vw + i + 1] |= 4; // top: (i + 1, j + 1) -> W
            }
            if !at(ii - 1, jj) {
                out_dirs[(j + 1) * vw + i] |= 8; // left: (i, j + 1) -> S
            }
        }
    }
    let mut rings = Vec::new();
    // Every ring has a bottom (eastward) edge, so starting only there finds all.
    for v0 in starts {
        if out_dirs[v0] & 1 == 0 {
            continue;
        }
        let cell = (v0 / vw) * w + v0 % vw; // the cell above an eastward edge
        let mut corners = Vec::new();
        let mut v = v0;
        let mut d = 0usize;
        let first = 0usize;
        loop {
            out_dirs[v] &= !(1u8 << d);
            let (dx, dy) = DIRS[d];
            v = ((v / vw) as i32 + dy) as usize * vw + ((v % vw) as i32 + dx) as usize;
            if v == v0 {
                if d != first {
                    corners.push(((v % vw) as i32, (v / vw) as i32));
                }
                break;
            }
            let o = out_dirs[v];
            // Right turn, straight, left turn (only one exists but at diagonal vertices).
            let next = [(d + 3) % 4, d, (d + 1) % 4]
                .into_iter()
                .find(|&n| o & (1u8 << n) != 0);
            let Some(n) = next else { break }; // cannot happen on a closed boundary
            if n != d {
                corners.push(((v % vw) as i32, (v / vw) as i32));
            }
            d = n;
        }
        // Put the start corner first when it is one.
        if let Some(last) = corners.last().copied() {
            if last == ((v0 % vw) as i32, (v0 / vw) as i32) {
                corners.rotate_right(1);
            }
        }
        if corners.len() >= 3 {
            rings.push(LatticeRing { corners, cell });
        }
    }
    rings
}

fn point_line_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    crate::segments::point_segment_distance(p, [a, b])
}

/// Douglas–Peucker simplification of a closed ring (no repeated first vertex)
/// with tolerance `eps`; returns at least 2 vertices for a ring of 2 or more.
pub fn simplify_ring(ring: &[[f64; 2]], eps: f64) -> Vec<[f64; 2]> {
    let n = ring.len();
    if n <= 3 {
        return ring.to_vec();
    }
    let s = (0..n)
        .min_by(|&a, &b| {
            ring[a][0]
                .total_cmp(&ring[b][0])
                .then(ring[a][1].total_cmp(&ring[b][1]))
        })
        .unwrap_or(0);
    let pts: Vec<[f64; 2]> = (0..=n).map(|k| ring[(s + k) % n]).collect(); // closed chain
    let d2 = |k: usize| {
        let (dx, dy) = (pts[k][0] - pts[0][0], pts[k][1] - pts[0][1]);
        dx * dx + dy * dy
    };
    let f = (1..n).max_by(|&a, &b| d2(a).total_cmp(&d2(b))).unwrap_or(1);
    let mut keep = vec![false; n + 1];
    keep[0] = true;
    keep[f] = true;
    keep[n] = true;
    let mut stack = vec![(0usize, f), (f, n)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut worst, mut at) = (-1.0f64, a);
        for k in a + 1..b {
            let d = point_line_distance(pts[k], pts[a], pts[b]);
            if d > worst {
                worst = d;
                at = k;
            }
        }
        if worst > eps {
            keep[at] = true;
            stack.push((a, at));
            stack.push((at, b));
        }
    }
    (0..n).filter(|&k| keep[k]).map(|k| pts[k]).collect()
}

/// Even-odd inside test of `p` against a set of closed rings.
pub fn inside_rings(p: [f64; 2], rings: &[Vec<[f64; 2]>]) -> bool {
    let mut inside = false;
    for r in rings {
        let n = r.len();
        if n < 3 {
            continue;
        }
        let mut j = n - 1;
        for i in 0..n {
            let (a, b) = (r[i], r[j]);
            if (a[1] > p[1]) != (b[1] > p[1])
                && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
            {
                inside = !inside;
            }
            j = i;
        }
    }
    inside
}

/// Distance from `p` to the boundary of a set of closed rings.
pub fn rings_boundary_distance(p: [f64; 2], rings: &[Vec<[f64; 2]>]) -> f64 {
    let mut best = f64::INFINITY;
    for r in rings {
        let n = r.len();
        for i in 0..n {
            best = best.min(point_line_distance(p, r[i], r[(i + 1) % n]));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_mask(rng: &mut rand_chacha::ChaCha8Rng, w: usize, h: usize) -> Vec<bool> {
        let mut m = vec![false; w * h];
        for _ in 0..rng.random_range(1..6) {
            let (i0, j0) = (rng.random_range(0..w), rng.random_range(0..h));
            let (i1, j1) = (
                (i0 + rng.random_range(1..12)).min(w),
                (j0 + rng.random_range(1..12)).min(h),
            );
            let clear = rng.random_bool(0.3);
            for j in j0..j1 {
                for i in i0..i1 {
                    m[j * w + i] = !clear;
                }
            }
        }
        m
    }

    #[test]
    fn opening_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            let (w, h) = (rng.random_range(1..25), rng.random_range(1..25));
            let mask = random_mask(&mut rng, w, h);
            let m = rng.random_range(1..7);
            let got = square_opening(w, h, &mask, m);
            for j in 0..h {
                for i in 0..w {
                    // Brute force: some full square inside the grid contains (i, j).
                    let mut want = false;
                    for aj in j.saturating_sub(m - 1)..=j {
                        for ai in i.saturating_sub(m - 1)..=i {
                            if ai + m <= w
                                && aj + m <= h
                                && (aj..aj + m).all(|y| (ai..ai + m).all(|x| mask[y * w + x]))
                            {
                                want = true;
                            }
                        }
                    }
                    assert_eq!(got[j * w + i], want, "w {w} h {h} m {m} cell ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn dilation_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for _ in 0..100 {
            let (w, h) = (rng.random_range(1..20), rng.random_range(1..20));
            let mask = random_mask(&mut rng, w, h);
            let r = rng.random_range(0..4);
            let got = square_dilation(w, h, &mask, r);
            for j in 0..h {
                for i in 0..w {
                    let want = (j.saturating_sub(r)..(j + r + 1).min(h)).any(|y| {
                        (i.saturating_sub(r)..(i + r + 1).min(w)).any(|x| mask[y * w + x])
                    });
                    assert_eq!(got[j * w + i], want);
                }
            }
        }
    }

    /// The even-odd union of the traced rings is the mask: every cell centre is
    /// inside iff its cell is set, also with holes and diagonal contacts.
    #[test]
    fn rings_reproduce_the_mask() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..300 {
            let (w, h) = (rng.random_range(1..20), rng.random_range(1..20));
            let mut mask = random_mask(&mut rng, w, h);
            for c in mask.iter_mut() {
                if rng.random_bool(0.05) {
                    *c = !*c; // speckle: single cells, diagonal contacts, holes
                }
            }
            let rings: Vec<Vec<[f64; 2]>> = trace_rings(w, h, &mask)
                .into_iter()
                .map(|r| {
                    assert!(mask[r.cell]);
                    r.corners
                        .iter()
                        .map(|&(i, j)| [i as f64, j as f64])
                        .collect()
                })
                .collect();
            for j in 0..h {
                for i in 0..w {
                    let c = [i as f64 + 0.5, j as f64 + 0.5];
                    assert_eq!(inside_rings(c, &rings), mask[j * w + i], "cell ({i}, {j})");
                    assert!(
                        (rings_boundary_distance(c, &rings) >= 0.5 - 1e-12) || rings.is_empty()
                    );
                }
            }
            // Simplified: centres farther than 0.5 + eps from the boundary keep their status,
            // and set cells are within 0.5 + eps of the region.
            let eps = 1.3;
            let simple: Vec<Vec<[f64; 2]>> = rings.iter().map(|r| simplify_ring(r, eps)).collect();
            for j in 0..h {
                for i in 0..w {
                    let c = [i as f64 + 0.5, j as f64 + 0.5];
                    let d = rings_boundary_distance(c, &simple);
                    if mask[j * w + i] {
                        assert!(inside_rings(c, &simple) || d <= 0.5 + eps + 1e-9);
                    } else if d > 0.5 + eps + 1e-9 {
                        assert!(!inside_rings(c, &simple));
                    }
                }
            }
        }
    }

    #[test]
    fn rectangle_ring_has_four_corners() {
        let (w, h) = (10, 8);
        let mut mask = vec![false; w * h];
        for j in 2..5 {
            for i in 1..9 {
                mask[j * w + i] = true;
            }
        }
        let rings = trace_rings(w, h, &mask);
        assert_eq!(rings.len(), 1);
        assert_eq!(rings[0].corners, vec![(1, 2), (9, 2), (9, 5), (1, 5)]);
    }
}
