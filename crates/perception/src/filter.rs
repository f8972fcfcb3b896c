//! Point filters: voxel downsampling and statistical outlier removal.

use std::collections::{BinaryHeap, HashMap};

use crate::error::{check_above, PerceptionError};
use crate::grasp::check_points;

/// Largest voxel index along an axis (2^53: every integer below is exact in an f64).
const MAX_CELL_INDEX: f64 = 9_007_199_254_740_992.0;

/// The centroid of the points in each occupied voxel (cubes of side `voxel_m`, metres),
/// in the order each voxel was first seen.
///
/// # Errors
/// `voxel_m` not a positive finite length, or too small to index the points' extent;
/// `points` empty or not finite.
///
/// ```
/// use deligrasp_perception::voxel_downsample;
/// let pts = [[0.001, 0.0, 0.0], [0.003, 0.0, 0.0], [0.5, 0.0, 0.0]];
/// let out = voxel_downsample(&pts, 0.01).unwrap();
/// assert_eq!(out.len(), 2);
/// assert!((out[0][0] - 0.002).abs() < 1e-12);
/// ```
pub fn voxel_downsample(
    points: &[[f64; 3]],
    voxel_m: f64,
) -> Result<Vec<[f64; 3]>, PerceptionError> {
    check_above("voxel_size_m", voxel_m, 0.0, true, " m")?;
    check_points(points.as_flattened())?;
    // Cell indices must fit an i64 exactly; past that, casts saturate and far-apart
    // points would share a cell.
    let reach_m = points
        .as_flattened()
        .iter()
        .fold(0.0f64, |m, c| m.max(c.abs()));
    if reach_m / voxel_m > MAX_CELL_INDEX {
        return Err(PerceptionError::Invalid {
            field: "voxel_size_m",
            value: voxel_m,
            expected: format!(
                "at least {} m for points reaching {reach_m} m",
                reach_m / MAX_CELL_INDEX
            ),
        });
    }
    let mut cells: HashMap<[i64; 3], usize> = HashMap::new();
    let mut sums: Vec<([f64; 3], u32)> = Vec::new();
    for p in points {
        let key = p.map(|c| (c / voxel_m).floor() as i64);
        let slot = *cells.entry(key).or_insert_with(|| {
            sums.push(([0.0; 3], 0));
            sums.len() - 1
        });
        let (s, n) = &mut sums[slot];
        for i in 0..3 {
            s[i] += p[i];
        }
        *n += 1;
    }
    Ok(sums
        .into_iter()
        .map(|(s, n)| s.map(|c| c / f64::from(n)))
        .collect())
}

/// Statistical outlier removal (as in PCL and Open3D): a point is kept when the mean
/// distance to its `neighbors` nearest neighbours is at most `mean + std_ratio * std` of
/// that distance over all points.
///
/// # Errors
/// `neighbors` zero, `std_ratio` negative or not finite, `points` empty or not finite.
///
/// ```
/// use deligrasp_perception::remove_statistical_outliers;
/// let mut pts: Vec<[f64; 3]> = (0..100).map(|i| [i as f64 * 0.001, 0.0, 0.0]).collect();
/// pts.push([1.0, 1.0, 1.0]); // far away
/// let kept = remove_statistical_outliers(&pts, 8, 1.0).unwrap();
/// assert_eq!(kept.len(), 100);
/// assert!(!kept.contains(&[1.0, 1.0, 1.0]));
/// ```
pub fn remove_statistical_outliers(
    points: &[[f64; 3]],
    neighbors: usize,
    std_ratio: f64,
) -> Result<Vec<[f64; 3]>, PerceptionError> {
    if neighbors == 0 {
        return Err(PerceptionError::Invalid {
            field: "outlier_neighbors",
            value: 0.0,
            expected: "at least 1 neighbour".into(),
        });
    }
    check_above("outlier_std_ratio", std_ratio, 0.0, false, "")?;
    check_points(points.as_flattened())?;
    if points.len() <= neighbors {
        return Ok(points.to_vec());
    }
    let tree = KdTree::new(points);
    let mean_d: Vec<f64> = (0..points.len())
        .map(|i| {
            let near = tree.nearest(points[i], neighbors + 1);
            let (sum, n) = near
                .iter()
                .filter(|(_, j)| *j != i)
                .take(neighbors)
                .fold((0.0, 0usize), |(s, n), (d2, _)| (s + d2.sqrt(), n + 1));
            sum / n.max(1) as f64
        })
        .collect();
    let n = mean_d.len() as f64;
    let mean = mean_d.iter().sum::<f64>() / n;
    let var = mean_d.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n;
    let limit = mean + std_ratio * var.sqrt();
    Ok(points
        .iter()
        .zip(&mean_d)
        .filter(|(_, &d)| d <= limit)
        .map(|(p, _)| *p)
        .collect())
}

/// A static 3-d tree over point indices (median splits, cycling x, y, z).
struct KdTree<'a> {
    points: &'a [[f64; 3]],
    order: Vec<usize>,
}

#[derive(PartialEq)]
struct Candidate(f64, usize);
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

impl<'a> KdTree<'a> {
    fn new(points: &'a [[f64; 3]]) -> Self {
        let mut order: Vec<usize> = (0..points.len()).collect();
        Self::build(points, &mut order, 0);
        Self { points, order }
    }

    fn build(points: &[[f64; 3]], idx: &mut [usize], depth: usize) {
        if idx.len() <= 1 {
            return;
        }
        let axis = depth % 3;
        let mid = idx.len() / 2;
        idx.select_nth_unstable_by(mid, |&a, &b| points[a][axis].total_cmp(&points[b][axis]));
        let (left, right) = idx.split_at_mut(mid);
        Self::build(points, left, depth + 1);
        Self::build(points, &mut right[1..], depth + 1);
    }

    /// The `k` nearest points to `q` as (squared distance, index), nearest first.
    fn nearest(&self, q: [f64; 3], k: usize) -> Vec<(f64, usize)> {
        let mut heap = BinaryHeap::with_capacity(k + 1);
        self.search(q, k, 0, self.order.len(), 0, &mut heap);
        let mut out: Vec<(f64, usize)> = heap.into_iter().map(|c| (c.0, c.1)).collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    fn search(
        &self,
        q: [f64; 3],
        k: usize,
        lo: usize,
        hi: usize,
        depth: usize,
        heap: &mut BinaryHeap<Candidate>,
    ) {
        if lo >= hi {
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let i = self.order[mid];
        let p = self.points[i];
        let d2 = (0..3).map(|a| (p[a] - q[a]).powi(2)).sum::<f64>();
        if heap.len() < k {
            heap.push(Candidate(d2, i));
        } else if heap.peek().is_some_and(|w| d2 < w.0) {
            heap.pop();
            heap.push(Candidate(d2, i));
        }
        let axis = depth % 3;
        let diff = q[axis] - p[axis];
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(q, k, near.0, near.1, depth + 1, heap);
        if heap.len() < k || heap.peek().is_some_and(|w| diff * diff < w.0) {
            self.search(q, k, far.0, far.1, depth + 1, heap);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn kd_tree_matches_brute_force() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let pts: Vec<[f64; 3]> = (0..500)
            .map(|_| [rng.gen(), rng.gen(), rng.gen()])
            .collect();
        let tree = KdTree::new(&pts);
        for q in pts.iter().take(50) {
            let got: Vec<f64> = tree.nearest(*q, 7).iter().map(|c| c.0).collect();
            let mut all: Vec<f64> = pts
                .iter()
                .map(|p| (0..3).map(|a| (p[a] - q[a]).powi(2)).sum())
                .collect();
            all.sort_by(f64::total_cmp);
            assert_eq!(got, all[..7].to_vec());
        }
    }

    #[test]
    fn bad_parameters_name_their_field() {
        let pts = [[0.0; 3]; 4];
        assert_eq!(
            voxel_downsample(&pts, 0.0).unwrap_err().field(),
            "voxel_size_m"
        );
        // 1 m with 1e-20 m voxels: indices past what an i64 holds exactly.
        let far = [[0.0; 3], [1.0, 0.0, 0.0]];
        assert_eq!(
            voxel_downsample(&far, 1e-20).unwrap_err().field(),
            "voxel_size_m"
        );
        assert_eq!(
            remove_statistical_outliers(&pts, 0, 1.0)
                .unwrap_err()
                .field(),
            "outlier_neighbors"
        );
        assert_eq!(
            remove_statistical_outliers(&pts, 3, f64::NAN)
                .unwrap_err()
                .field(),
            "outlier_std_ratio"
        );
    }
}
