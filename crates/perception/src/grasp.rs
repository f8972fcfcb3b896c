//! The grasp frame and width of an object from its points: PCA across the approach
//! direction and the oriented bounding box in that frame.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::Cuboid;
use serde::{Deserialize, Serialize};

use crate::error::{check_above, PerceptionError};
use crate::filter::{remove_statistical_outliers, voxel_downsample};

/// Fewest points a grasp frame is computed from.
pub const MIN_POINTS: usize = 3;

/// How [`grasp_from_points`] reads a point cloud.
///
/// ```
/// use deligrasp_perception::GraspOptions;
/// let o = GraspOptions::default();
/// assert_eq!(o.approach, [0.0, 0.0, 1.0]);
/// assert_eq!(o.max_aperture_mm, 105.0); // the MAGPIE's
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GraspOptions {
    /// Direction the gripper approaches along, in the points' frame (need not be unit
    /// length); the camera's optical axis `(0, 0, 1)` by default.
    pub approach: [f64; 3],
    /// Widest opening of the gripper, mm: a wider object is infeasible.
    pub max_aperture_mm: f64,
    /// Downsample to voxels of this side first, metres (`None`: no downsampling).
    pub voxel_size_m: Option<f64>,
    /// Neighbours of the statistical outlier filter (`0`: no filter).
    pub outlier_neighbors: usize,
    /// Standard deviations above the mean neighbour distance a point may lie.
    pub outlier_std_ratio: f64,
    /// How far below the object's top the fingertips close, metres: the width is that of
    /// the part of the object within this depth, which parallel fingers meet (`None`:
    /// the whole object's footprint).
    pub closing_depth_m: Option<f64>,
    /// Measure like a depth camera's points need: drop stray points and flying pixels
    /// (points with too few neighbours at their own depth, the reach scaled to the points'
    /// own spacing), then find each side's edge from the outline of the points (a curve
    /// through the outermost point of each slice along the object) and, where the side is
    /// a curved surface seen edge-on (a ball, a lying can), from its profile followed
    /// down below what the camera saw. `false`: the outermost points, as they are.
    pub remove_strays: bool,
}

/// [`GraspOptions::closing_depth_m`] by default, metres.
pub const CLOSING_DEPTH_M: f64 = 0.03;

impl Default for GraspOptions {
    fn default() -> Self {
        Self {
            approach: [0.0, 0.0, 1.0],
            max_aperture_mm: deligrasp_core::GripperLimits::magpie().max_aperture_mm,
            voxel_size_m: None,
            outlier_neighbors: 0,
            outlier_std_ratio: 2.0,
            closing_depth_m: Some(CLOSING_DEPTH_M),
            remove_strays: true,
        }
    }
}

/// Where and how wide to grasp: the centre and axes of the oriented bounding box, in the
/// frame across the approach direction, of the part of the object the fingers close on
/// (within [`GraspOptions::closing_depth_m`] of its top).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspTarget {
    /// Centre of the bounding box, metres, in the points' frame.
    pub position: [f64; 3],
    /// Orientation of the grasp frame as a unit quaternion `[x, y, z, w]`: its x axis is
    /// the closing axis, z the approach, y = z x x.
    pub orientation: [f64; 4],
    /// The grasp frame's axes as rows: `axes[0]` closing (the fingers close along it),
    /// `axes[1]` along the fingers' faces, `axes[2]` the approach. Unit vectors.
    pub axes: [[f64; 3]; 3],
    /// Extent of the object along the closing axis, mm: the width the fingers must open
    /// past (the smaller in-plane extent). With [`GraspOptions::remove_strays`], between
    /// the edges fitted to the outline and profile of each side; otherwise between the
    /// outermost points.
    pub width_mm: f64,
    /// About how far `width_mm` may be off, mm: two point spacings (the surface lies
    /// somewhere between samples) plus how far the fitted edges lie from the outermost
    /// points on each side (noise, a flying pixel, or a surface followed below what the
    /// camera saw), so that `width_mm + width_uncertainty_mm` clears every point.
    #[serde(default)]
    pub width_uncertainty_mm: f64,
    /// Extent along `axes[1]`, mm (the larger in-plane extent).
    pub length_mm: f64,
    /// Extent along the approach, mm.
    pub depth_mm: f64,
    /// Whether the gripper opens wide enough: `width_mm <= max_aperture_mm`.
    pub feasible: bool,
    /// The gripper's widest opening it was checked against, mm.
    pub max_aperture_mm: f64,
    /// Points the frame was computed from (after any filtering).
    pub point_count: usize,
}

impl GraspTarget {
    /// The grasp pose as an isometry (points' frame <- grasp frame).
    pub fn pose(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.orientation;
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.position)),
            UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z)),
        )
    }

    /// The oriented bounding box as a parry [`Cuboid`] (half extents, metres) at
    /// [`GraspTarget::pose`].
    ///
    /// ```
    /// use deligrasp_perception::{grasp_from_points, GraspOptions};
    /// let pts = [[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.05, 0.0], [0.02, 0.05, 0.01]];
    /// let t = grasp_from_points(&pts, &GraspOptions::default()).unwrap();
    /// let (_pose, cuboid) = t.bounding_box();
    /// assert!((cuboid.half_extents.x - 0.01).abs() < 1e-6);
    /// ```
    pub fn bounding_box(&self) -> (Isometry3<f64>, Cuboid) {
        let h = Vector3::new(self.width_mm, self.length_mm, self.depth_mm) / 2000.0;
        (self.pose(), Cuboid::new(h))
    }
}

/// Checks an `(N, 3)` array of points given flat (`x0, y0, z0, x1, ...`), metres.
pub(crate) fn check_points(xyz: &[f64]) -> Result<usize, PerceptionError> {
    if !xyz.len().is_multiple_of(3) {
        return Err(PerceptionError::Shape {
            field: "points",
            expected: "an (N, 3) array of x, y, z".into(),
            found: format!("{} values, not a multiple of 3", xyz.len()),
        });
    }
    let n = xyz.len() / 3;
    if n == 0 {
        return Err(PerceptionError::Empty {
            field: "points",
            detail: format!("no points (at least {MIN_POINTS} are needed)"),
        });
    }
    if let Some(i) = xyz.iter().position(|v| !v.is_finite()) {
        return Err(PerceptionError::NotFinite {
            field: "points",
            at: format!("row {}, column {}", i / 3, i % 3),
            value: xyz[i],
            hint: "",
        });
    }
    Ok(n)
}

/// [`grasp_from_xyz`] on points as `[x, y, z]` rows, metres.
///
/// ```
/// use deligrasp_perception::{grasp_from_points, GraspOptions};
/// // The corners of a 30 x 80 x 20 mm box, rotated 30 degrees about z.
/// let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
/// let mut pts = Vec::new();
/// for x in [-0.015, 0.015] { for y in [-0.04, 0.04] { for z in [0.0, 0.02] {
///     pts.push([c * x - s * y, s * x + c * y, z]);
/// }}}
/// let t = grasp_from_points(&pts, &GraspOptions::default()).unwrap();
/// assert!((t.width_mm - 30.0).abs() < 1e-3 && (t.length_mm - 80.0).abs() < 1e-3);
/// assert!(t.feasible);
/// ```
pub fn grasp_from_points(
    points: &[[f64; 3]],
    options: &GraspOptions,
) -> Result<GraspTarget, PerceptionError> {
    grasp_from_xyz(points.as_flattened(), options)
}

/// The grasp target of an object from its points, given flat (`x0, y0, z0, x1, ...`,
/// metres; an `(N, 3)` C-contiguous array as is): optional voxel downsampling and outlier
/// removal; strays dropped and the points within the closing depth of the top kept
/// (see [`GraspOptions`]); then PCA of those points projected across the approach
/// direction. The closing axis is the in-plane direction of the smaller extent, and
/// `width_mm` the extent along it (the oriented bounding box in that frame).
///
/// # Errors
/// [`PerceptionError`] naming `points` (wrong length, fewer than [`MIN_POINTS`], NaN or
/// infinite values with their row), `approach` (zero or not finite), `max_aperture_mm`,
/// `voxel_size_m`, `outlier_*` or `closing_depth_m`.
pub fn grasp_from_xyz(xyz: &[f64], options: &GraspOptions) -> Result<GraspTarget, PerceptionError> {
    let a = unit_approach(options.approach)?;
    check_above("max_aperture_mm", options.max_aperture_mm, 0.0, true, " mm")?;
    if let Some(d) = options.closing_depth_m {
        check_above("closing_depth_m", d, 0.0, true, " m")?;
    }
    check_points(xyz)?;
    let filtered = filter_points(xyz, options)?;
    let xyz = filtered.as_deref().map_or(xyz, <[[f64; 3]]>::as_flattened);
    check_min_points(xyz.len() / 3)?;
    let reach = crate::width::reach(xyz, a, options.closing_depth_m, options.remove_strays);
    let xyz = &reach.within[..];
    let n = xyz.len() / 3;
    check_min_points(n)?;
    let (c, cov) = centroid_and_covariance(xyz, n);
    let (minor, major) = in_plane_axes(xyz, c, cov, a);
    let axes3 = [minor, major, a];
    let (outer_lo, outer_hi) = extents_along(xyz, c, &axes3);
    let (mut lo, mut hi) = (outer_lo, outer_hi);
    if options.remove_strays {
        let (l, h) = crate::width::edges(xyz, c, &axes3, (lo, hi), reach.spacing_m, reach.bottom_m);
        lo[..2].copy_from_slice(&l);
        hi[..2].copy_from_slice(&h);
    }
    let mut target = target_from_box(c, &axes3, lo, hi, n, options.max_aperture_mm);
    // The edges' disagreement with the outermost points on the closing axis (a noisy
    // point or a flying pixel beyond an edge; a limb followed below what was seen).
    let k = closing_axis(&lo, &hi);
    let disagreement = (outer_hi[k] - hi[k]).abs() + (lo[k] - outer_lo[k]).abs();
    target.width_uncertainty_mm = (2.0 * reach.spacing_m + disagreement) * 1000.0;
    Ok(target)
}

/// The approach direction as a unit vector, refusing one that cannot be normalised.
fn unit_approach(approach: [f64; 3]) -> Result<Vector3<f64>, PerceptionError> {
    let a = Vector3::from(approach);
    let norm = a.norm();
    if !norm.is_finite() || norm < 1e-12 {
        return Err(PerceptionError::Invalid {
            field: "approach",
            value: norm,
            expected: "a finite, non-zero direction (length of the vector given)".into(),
        });
    }
    Ok(a / norm)
}

/// The points after the optional voxel downsampling and outlier removal; `None` when
/// neither is asked for, so the caller's slice is used without a copy.
fn filter_points(
    xyz: &[f64],
    options: &GraspOptions,
) -> Result<Option<Vec<[f64; 3]>>, PerceptionError> {
    if options.voxel_size_m.is_none() && options.outlier_neighbors == 0 {
        return Ok(None);
    }
    let mut pts: Vec<[f64; 3]> = xyz.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    if let Some(v) = options.voxel_size_m {
        pts = voxel_downsample(&pts, v)?;
    }
    if options.outlier_neighbors > 0 {
        pts = remove_statistical_outliers(
            &pts,
            options.outlier_neighbors,
            options.outlier_std_ratio,
        )?;
    }
    Ok(Some(pts))
}

/// Refuses fewer than [`MIN_POINTS`] points (a frame needs a spread in two directions).
fn check_min_points(n: usize) -> Result<(), PerceptionError> {
    if n < MIN_POINTS {
        return Err(PerceptionError::Empty {
            field: "points",
            detail: format!("{n} points (at least {MIN_POINTS} are needed)"),
        });
    }
    Ok(())
}

/// The centroid and the covariance about it of `n` flat points, in two passes.
fn centroid_and_covariance(xyz: &[f64], n: usize) -> (Vector3<f64>, Matrix3<f64>) {
    let mut sum = [0.0f64; 3];
    for p in xyz.chunks_exact(3) {
        sum[0] += p[0];
        sum[1] += p[1];
        sum[2] += p[2];
    }
    let c = Vector3::from(sum) / n as f64;
    let mut s = [0.0f64; 6]; // xx xy xz yy yz zz
    for p in xyz.chunks_exact(3) {
        let (x, y, z) = (p[0] - c.x, p[1] - c.y, p[2] - c.z);
        s[0] += x * x;
        s[1] += x * y;
        s[2] += x * z;
        s[3] += y * y;
        s[4] += y * z;
        s[5] += z * z;
    }
    let cov = Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]) / n as f64;
    (c, cov)
}

/// The minor and major axes in the plane across the unit approach `a`: PCA of the
/// covariance there, refined (or, for a nearly isotropic cross section, replaced) by a
/// search for the direction of the smallest extent.
fn in_plane_axes(
    xyz: &[f64],
    c: Vector3<f64>,
    cov: Matrix3<f64>,
    a: Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // An orthonormal basis (b1, b2) of the plane, then the 2x2 covariance there and its
    // major axis in closed form.
    let (b1, b2) = crate::width::plane_basis(a);
    let (m11, m12, m22) = (
        b1.dot(&(cov * b1)),
        b1.dot(&(cov * b2)),
        b2.dot(&(cov * b2)),
    );
    let theta = 0.5 * (2.0 * m12).atan2(m11 - m22);
    // With nearly equal in-plane variances (a square or round cross section) the PCA
    // axes are ill-defined: search the direction of the smallest extent instead.
    let disc = ((m11 - m22).powi(2) + 4.0 * m12 * m12).sqrt();
    let (l_max, l_min) = ((m11 + m22 + disc) / 2.0, (m11 + m22 - disc) / 2.0);
    let minor_angle = theta + std::f64::consts::FRAC_PI_2;
    let theta = if l_min > ISOTROPIC_RATIO * l_max {
        min_extent_angle(xyz, c, b1, b2, None)
    } else {
        // Sampling noise tilts PCA's axes a little; the extent has a kink at the true
        // minimum, so refine it nearby.
        min_extent_angle(xyz, c, b1, b2, Some(minor_angle))
    } + std::f64::consts::FRAC_PI_2;
    let major = b1 * theta.cos() + b2 * theta.sin();
    (a.cross(&major), major)
}

/// The least and greatest offset of the points from `c` along each of `axes`.
fn extents_along(xyz: &[f64], c: Vector3<f64>, axes: &[Vector3<f64>; 3]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in xyz.chunks_exact(3) {
        let d = Vector3::new(p[0] - c.x, p[1] - c.y, p[2] - c.z);
        for k in 0..3 {
            let t = axes[k].dot(&d);
            lo[k] = lo[k].min(t);
            hi[k] = hi[k].max(t);
        }
    }
    (lo, hi)
}

/// Which of the two in-plane axes of the box `lo..hi` the fingers close along: the one
/// with the smaller extent (PCA's minor axis unless the spread and the extent disagree,
/// as for an L-shaped cloud); the first on a tie.
fn closing_axis(lo: &[f64; 3], hi: &[f64; 3]) -> usize {
    usize::from(hi[0] - lo[0] > hi[1] - lo[1])
}

/// The grasp target of the box spanned by `lo..hi` along `axes` (minor, major,
/// approach) about `c`.
fn target_from_box(
    c: Vector3<f64>,
    axes3: &[Vector3<f64>; 3],
    lo: [f64; 3],
    hi: [f64; 3],
    point_count: usize,
    max_aperture_mm: f64,
) -> GraspTarget {
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let (x, wx, wy, cx, cy) = if closing_axis(&lo, &hi) == 0 {
        (axes3[0], ext[0], ext[1], 0, 1)
    } else {
        (axes3[1], ext[1], ext[0], 1, 0)
    };
    let z = axes3[2];
    let y = z.cross(&x);
    let centre = c
        + axes3[cx] * (lo[cx] + hi[cx]) / 2.0
        + axes3[cy] * (lo[cy] + hi[cy]) / 2.0
        + z * (lo[2] + hi[2]) / 2.0;
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let q = UnitQuaternion::from_rotation_matrix(&rot);
    let width_mm = wx * 1000.0;
    GraspTarget {
        position: centre.into(),
        orientation: [q.i, q.j, q.k, q.w],
        axes: [x.into(), y.into(), z.into()],
        width_mm,
        length_mm: wy * 1000.0,
        depth_mm: ext[2] * 1000.0,
        width_uncertainty_mm: 0.0,
        feasible: width_mm <= max_aperture_mm,
        max_aperture_mm,
        point_count,
    }
}

/// In-plane variance ratio (smaller / larger) above which [`grasp_from_xyz`] searches
/// the closing direction instead of trusting PCA's axes.
pub const ISOTROPIC_RATIO: f64 = 0.5;

/// Half-width of the search around PCA's minor axis, radians (3 degrees).
pub const REFINE_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// Points the coarse scan of [`min_extent_angle`] looks at (a strided sample: the
/// refinement that follows sees every point that can matter).
const COARSE_SAMPLE: usize = 8192;

/// The least and greatest projection of `uv` on the direction at angle `t`.
fn extent_at(uv: &[[f64; 2]], t: f64) -> f64 {
    let (cs, sn) = (t.cos(), t.sin());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for q in uv {
        let v = cs * q[0] + sn * q[1];
        lo = lo.min(v);
        hi = hi.max(v);
    }
    hi - lo
}

/// The in-plane angle (from `b1` towards `b2`) along which the points' extent is least:
/// golden-section search within [`REFINE_RAD`] of `near`, or, without a guess, within
/// a step of the best of a coarse scan in 5 degree steps over half a turn.
fn min_extent_angle(
    xyz: &[f64],
    c: Vector3<f64>,
    b1: Vector3<f64>,
    b2: Vector3<f64>,
    near: Option<f64>,
) -> f64 {
    let uv_of = |p: &[f64]| {
        let d = Vector3::new(p[0] - c.x, p[1] - c.y, p[2] - c.z);
        [b1.dot(&d), b2.dot(&d)]
    };
    let (t, half) = match near {
        Some(t) => (t, REFINE_RAD),
        None => {
            let step = 5f64.to_radians();
            let stride = (xyz.len() / 3).div_ceil(COARSE_SAMPLE).max(1);
            let coarse: Vec<[f64; 2]> = xyz.chunks_exact(3).step_by(stride).map(uv_of).collect();
            let best = (0..36)
                .map(|i| i as f64 * step)
                .min_by(|a, b| extent_at(&coarse, *a).total_cmp(&extent_at(&coarse, *b)))
                .unwrap_or(0.0);
            (best, step)
        }
    };
    // Within the window a point's projection moves by at most r * half (r its distance
    // from the centroid): only points that can reach the extremes matter.
    let (cs, sn) = (t.cos(), t.sin());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in xyz.chunks_exact(3) {
        let q = uv_of(p);
        let v = cs * q[0] + sn * q[1];
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let uv: Vec<[f64; 2]> = xyz
        .chunks_exact(3)
        .map(uv_of)
        .filter(|q| {
            let v = cs * q[0] + sn * q[1];
            let slack = (q[0] * q[0] + q[1] * q[1]).sqrt() * half;
            v + slack >= hi || v - slack <= lo
        })
        .collect();
    let (mut a, mut b) = (t - half, t + half);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (extent_at(&uv, x1), extent_at(&uv, x2));
    while b - a > 1e-5 {
        if f1 <= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - g * (b - a);
            f1 = extent_at(&uv, x1);
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + g * (b - a);
            f2 = extent_at(&uv, x2);
        }
    }
    (a + b) / 2.0
}

/// The principal axes of a point cloud (3-d PCA): centroid (metres), axes as rows sorted
/// by decreasing variance (unit vectors, right-handed), and the variances (m^2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PcaFrame {
    /// Mean of the points, metres.
    pub centroid: [f64; 3],
    /// Principal axes as rows, largest variance first.
    pub axes: [[f64; 3]; 3],
    /// Variance along each axis, m^2.
    pub variances_m2: [f64; 3],
}

/// The 3-d principal axes of `points` (metres).
///
/// ```
/// use deligrasp_perception::pca_frame;
/// let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.1, 0.0], [3.0, 0.0, 0.0]];
/// let f = pca_frame(&pts).unwrap();
/// assert!(f.axes[0][0].abs() > 0.99); // along x
/// ```
pub fn pca_frame(points: &[[f64; 3]]) -> Result<PcaFrame, PerceptionError> {
    let n = check_points(points.as_flattened())?;
    check_min_points(n)?;
    let pts: Vec<parry3d_f64::math::Point<f64>> =
        points.iter().map(|p| nalgebra::Point3::from(*p)).collect();
    let centroid = parry3d_f64::utils::center(&pts);
    let cov = parry3d_f64::utils::cov(&pts);
    let eig = cov.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let e = |k: usize| -> Vector3<f64> { eig.eigenvectors.column(order[k]).into() };
    let (a0, a1) = (e(0), e(1));
    let a2 = a0.cross(&a1);
    Ok(PcaFrame {
        centroid: centroid.coords.into(),
        axes: [a0.into(), a1.into(), a2.into()],
        variances_m2: order.map(|i| eig.eigenvalues[i]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn rotated(points: &[[f64; 3]], yaw: f64, t: [f64; 3]) -> Vec<[f64; 3]> {
        let (c, s) = (yaw.cos(), yaw.sin());
        points
            .iter()
            .map(|p| {
                [
                    c * p[0] - s * p[1] + t[0],
                    s * p[0] + c * p[1] + t[1],
                    p[2] + t[2],
                ]
            })
            .collect()
    }

    fn box_surface(rng: &mut impl Rng, size: [f64; 3], n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| {
                let mut p = [0.0; 3];
                for (k, v) in p.iter_mut().enumerate() {
                    *v = rng.gen_range(-0.5..0.5) * size[k];
                }
                let face = rng.gen_range(0..3);
                p[face] = if rng.gen_bool(0.5) { 0.5 } else { -0.5 } * size[face];
                p
            })
            .collect()
    }

    #[test]
    fn boxes_in_random_yaws_within_a_millimetre() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let w = rng.gen_range(0.01..0.09);
            let l = w * rng.gen_range(1.0..3.0);
            let pts = box_surface(&mut rng, [w, l, 0.03], 5000);
            let yaw = rng.gen_range(-3.2..3.2);
            let pts = rotated(&pts, yaw, [0.1, -0.05, 0.4]);
            let t = grasp_from_points(&pts, &GraspOptions::default()).unwrap();
            assert!(
                (t.width_mm - w * 1000.0).abs() < 1.0,
                "{} vs {}",
                t.width_mm,
                w * 1000.0
            );
            // The closing axis is across the box's short side.
            let along = [yaw.cos(), yaw.sin(), 0.0];
            let dot = t.axes[0].iter().zip(along).map(|(a, b)| a * b).sum::<f64>();
            assert!(
                dot.abs() > 0.999 || l < 1.05 * w,
                "closing axis {:?} should be along {along:?}",
                t.axes[0]
            );
            assert!((t.position[0] - 0.1).abs() < 1e-3 && (t.position[2] - 0.4).abs() < 1e-3);
            let (iso, _) = t.bounding_box();
            let x = iso.rotation * Vector3::x();
            assert!((x - Vector3::from(t.axes[0])).norm() < 1e-9);
        }
    }

    #[test]
    fn wider_than_the_gripper_is_infeasible() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let pts = box_surface(&mut rng, [0.2, 0.3, 0.05], 2000);
        let t = grasp_from_points(&pts, &GraspOptions::default()).unwrap();
        assert!(!t.feasible && t.width_mm > 105.0);
    }

    #[test]
    fn other_approach_directions() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let pts = box_surface(&mut rng, [0.04, 0.06, 0.02], 4000);
        // Approach along x: the plane across it is (y, z); the smaller extent is z.
        let o = GraspOptions {
            approach: [2.0, 0.0, 0.0],
            ..Default::default()
        };
        let t = grasp_from_points(&pts, &o).unwrap();
        assert!((t.width_mm - 20.0).abs() < 0.5, "{}", t.width_mm);
        assert!((t.depth_mm - 40.0).abs() < 1e-9);
    }

    #[test]
    fn filtering_drops_outliers() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let mut pts = box_surface(&mut rng, [0.03, 0.05, 0.02], 4000);
        pts.push([0.3, 0.0, 0.0]);
        let plain = GraspOptions {
            closing_depth_m: None,
            remove_strays: false,
            ..Default::default()
        };
        let raw = grasp_from_points(&pts, &plain).unwrap();
        assert!(raw.length_mm > 200.0);
        // The statistical filter drops it...
        let o = GraspOptions {
            voxel_size_m: Some(0.001),
            outlier_neighbors: 8,
            ..plain
        };
        let t = grasp_from_points(&pts, &o).unwrap();
        assert!((t.width_mm - 30.0).abs() < 1.0, "{}", t.width_mm);
        // ... and so does the default stray filter, with no options set.
        let t = grasp_from_points(&pts, &GraspOptions::default()).unwrap();
        assert!(
            (t.width_mm - 30.0).abs() < 1.0 && t.length_mm < 51.0,
            "{t:?}"
        );
    }

    #[test]
    fn bad_input_names_the_array() {
        let o = GraspOptions::default();
        let e = grasp_from_xyz(&[0.0; 7], &o).unwrap_err();
        assert_eq!(e.field(), "points");
        let e = grasp_from_points(&[[0.0; 3], [f64::NAN, 0.0, 0.0], [1.0; 3]], &o).unwrap_err();
        assert_eq!(
            e.to_string(),
            "points: NaN at row 1, column 0 is not a finite number"
        );
        let e = grasp_from_points(&[[0.0; 3]; 2], &o).unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        let bad = GraspOptions {
            approach: [0.0; 3],
            ..o
        };
        assert_eq!(
            grasp_from_points(&[[0.0; 3]; 3], &bad).unwrap_err().field(),
            "approach"
        );
    }

    #[test]
    fn pca_axes_are_sorted_and_right_handed() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pts = box_surface(&mut rng, [0.01, 0.1, 0.05], 3000);
        let f = pca_frame(&pts).unwrap();
        assert!(f.variances_m2[0] >= f.variances_m2[1] && f.variances_m2[1] >= f.variances_m2[2]);
        assert!(f.axes[0][1].abs() > 0.99 && f.axes[2][0].abs() > 0.99);
    }
}
