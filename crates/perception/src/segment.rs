//! Finding the object in a depth image without a mask: the table plane is fitted and
//! removed, and the cluster of what stands out of it nearest a pixel is kept. The same
//! method, defaults and steps as the Python package's numpy-only `DepthSegmenter`
//! (`python/deligrasp/perception.py`), so a depth frame without a mask finds the same
//! object from the CLI as from Python.

use nalgebra::{Matrix3, Vector3};

use crate::depth::{DepthImage, Intrinsics};
use crate::error::PerceptionError;

/// How [`segment_nearest`] separates the object from the table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// Points this close to the table plane (or below it) are table, metres.
    pub plane_tolerance_m: f64,
    /// Neighbouring pixels whose depths differ by less join one cluster, metres.
    pub join_m: f64,
    /// Smaller clusters are ignored as noise, pixels.
    pub min_pixels: usize,
    /// The pixel `(column, row)` to keep the nearest cluster to; `None`: the image centre.
    pub pixel: Option<(f64, f64)>,
    /// RANSAC iterations of the plane fit.
    pub iterations: usize,
    /// Seed of the RANSAC samples (the same seed, the same mask).
    pub seed: u64,
}

impl Default for SegmentOptions {
    /// The Python `DepthSegmenter`'s defaults: 4 mm, 10 mm, 20 pixels, the centre, 200, 0.
    fn default() -> Self {
        Self {
            plane_tolerance_m: 0.004,
            join_m: 0.01,
            min_pixels: 20,
            pixel: None,
            iterations: 200,
            seed: 0,
        }
    }
}

/// Most points the plane is fitted over (an even subsample beyond that).
const PLANE_SAMPLE: usize = 20_000;

/// SplitMix64: a small deterministic generator for the RANSAC samples.
struct SplitMix(u64);

impl SplitMix {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

/// The table plane `(n, d)` (`n . p + d = 0`, `n` unit, `d >= 0`: the camera, at the
/// origin, is on the side of positive `n . p + d`) of `points`: RANSAC, then least
/// squares over its inliers.
fn table_plane(points: &[Vector3<f64>], o: &SegmentOptions) -> (Vector3<f64>, f64) {
    let stride = points.len().div_ceil(PLANE_SAMPLE).max(1);
    let sample: Vec<Vector3<f64>> = points.iter().step_by(stride).copied().collect();
    let inliers = |n: Vector3<f64>, d: f64| {
        sample
            .iter()
            .filter(move |p| (n.dot(p) + d).abs() < o.plane_tolerance_m)
    };
    let mut rng = SplitMix(o.seed);
    let (mut best, mut best_count) = ((Vector3::z(), 0.0), 0);
    for _ in 0..o.iterations {
        let [a, b, c] = [0; 3].map(|_| sample[rng.below(sample.len())]);
        let Some(n) = (b - a).cross(&(c - a)).try_normalize(1e-12) else {
            continue;
        };
        let d = -n.dot(&a);
        let count = inliers(n, d).count();
        if count > best_count {
            (best, best_count) = ((n, d), count);
        }
    }
    let (mut n, mut d) = best;
    let fit: Vec<Vector3<f64>> = inliers(n, d).copied().collect();
    if fit.len() >= 3 {
        let centre = fit.iter().sum::<Vector3<f64>>() / fit.len() as f64;
        let scatter: Matrix3<f64> = fit
            .iter()
            .map(|p| (p - centre) * (p - centre).transpose())
            .sum();
        let eig = scatter.symmetric_eigen();
        n = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
        d = -n.dot(&centre);
    }
    if d < 0.0 {
        (n, d) = (-n, -d);
    }
    (n, d)
}

/// Union-find root of `i`, halving the path on the way.
fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// The mask (row-major, like `depth`) of the object nearest `options.pixel`: the pixels
/// with a reading that stand more than `plane_tolerance_m` out of the table plane,
/// grouped 4-connected where neighbouring depths differ by less than `join_m`; of the
/// clusters of at least `min_pixels`, the one with the pixel nearest `options.pixel`.
///
/// # Errors
/// [`PerceptionError`] naming `depth`: NaN, infinite or negative values, fewer than 3
/// readings, or nothing standing out of the table.
///
/// ```
/// use deligrasp_perception::{segment_nearest, DepthImage, SegmentOptions, Shape, SyntheticScene};
/// let view = SyntheticScene::new(Shape::Sphere { radius_m: 0.02 }).render().unwrap();
/// let image = DepthImage::new(&view.depth, view.width, view.height).unwrap();
/// let mask = segment_nearest(&image, &view.intrinsics, &SegmentOptions::default()).unwrap();
/// let agree = mask.iter().zip(&view.mask).filter(|(a, b)| a == b).count();
/// assert!(agree as f64 > 0.99 * mask.len() as f64);
/// ```
pub fn segment_nearest(
    depth: &DepthImage<'_>,
    intrinsics: &Intrinsics,
    options: &SegmentOptions,
) -> Result<Vec<bool>, PerceptionError> {
    // points_from_depth checks every value and the intrinsics, and its points come in
    // pixel order, so they are matched back to the pixels with a reading.
    let points = crate::points_from_depth(depth, intrinsics, None)?;
    if points.len() < 3 {
        return Err(PerceptionError::Empty {
            field: "depth",
            detail: "fewer than 3 pixels have a reading (> 0)".into(),
        });
    }
    let pixels: Vec<usize> = (0..depth.data.len())
        .filter(|&i| depth.data[i] > 0.0)
        .collect();
    let points: Vec<Vector3<f64>> = points.into_iter().map(Vector3::from).collect();
    let (n, d) = table_plane(&points, options);
    let mut foreground = vec![false; depth.data.len()];
    for (&i, p) in pixels.iter().zip(&points) {
        foreground[i] = n.dot(p) + d > options.plane_tolerance_m;
    }
    let (w, z) = (depth.width, depth.data);
    let mut parent: Vec<usize> = (0..z.len()).collect();
    for i in 0..z.len() {
        if !foreground[i] {
            continue;
        }
        let right = (i % w + 1 < w).then_some(i + 1);
        let below = Some(i + w).filter(|&j| j < z.len());
        for j in [right, below].into_iter().flatten() {
            if foreground[j] && (z[i] - z[j]).abs() < options.join_m {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let labels: Vec<usize> = (0..z.len()).map(|i| root(&mut parent, i)).collect();
    let mut sizes = vec![0usize; z.len()];
    for i in (0..z.len()).filter(|&i| foreground[i]) {
        sizes[labels[i]] += 1;
    }
    let (pu, pv) = options.pixel.unwrap_or((
        (depth.width - 1) as f64 / 2.0,
        (depth.height - 1) as f64 / 2.0,
    ));
    let mut best: Option<(f64, usize)> = None;
    for i in 0..z.len() {
        let r = labels[i];
        if !foreground[i] || sizes[r] < options.min_pixels {
            continue;
        }
        let (du, dv) = ((i % w) as f64 - pu, (i / w) as f64 - pv);
        let dist = du * du + dv * dv;
        if best.is_none_or(|(b, _)| dist < b) {
            best = Some((dist, r));
        }
    }
    let Some((_, object)) = best else {
        return Err(PerceptionError::Empty {
            field: "depth",
            detail: format!(
                "nothing stands out of the table plane (no cluster of {} pixels or more \
                 higher than {} m above it); give a mask",
                options.min_pixels, options.plane_tolerance_m
            ),
        });
    };
    Ok((0..z.len())
        .map(|i| foreground[i] && labels[i] == object)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Shape, SyntheticScene};

    #[test]
    fn the_object_nearest_the_pixel_is_kept() {
        let mut scene = SyntheticScene::new(Shape::Box {
            size_m: [0.03, 0.05, 0.02],
        });
        scene.offset_m = [0.05, 0.0];
        let view = scene.render().unwrap();
        let image = DepthImage::new(&view.depth, view.width, view.height).unwrap();
        // The box is off-centre; it is still the only thing on the table. Of its sides,
        // the lowest 4 mm count as table.
        let mask = segment_nearest(&image, &view.intrinsics, &SegmentOptions::default()).unwrap();
        let wrong = mask.iter().zip(&view.mask).filter(|(a, b)| a != b).count();
        let object = view.mask.iter().filter(|&&m| m).count();
        assert!(wrong * 50 < object, "{wrong} of {object} pixels");
        assert!(mask
            .iter()
            .zip(&view.mask)
            .all(|(&got, &truth)| truth || !got));
    }

    #[test]
    fn an_empty_table_is_an_error() {
        let depth = vec![0.25; 64 * 48];
        let image = DepthImage::new(&depth, 64, 48).unwrap();
        let k = Intrinsics::new(60.0, 60.0, 31.5, 23.5);
        let e = segment_nearest(&image, &k, &SegmentOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("depth: nothing stands out of the table plane"),
            "{e}"
        );
        let e = segment_nearest(
            &DepthImage::new(&[0.0; 4], 2, 2).unwrap(),
            &k,
            &SegmentOptions::default(),
        );
        assert_eq!(e.unwrap_err().field(), "depth");
    }
}
