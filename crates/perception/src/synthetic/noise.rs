//! What a real depth camera adds to the ideal view: noise along each pixel's ray,
//! flying pixels at the object's silhouette, and stray points near it.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::SyntheticView;
use crate::error::{check_above, PerceptionError};

/// Largest fraction of the object's pixels that may be flying pixels or strays.
pub const MAX_NOISE_FRACTION: f64 = 0.5;

/// A depth camera's errors, applied to a [`SyntheticView`] by [`CameraNoise::apply`].
/// Fractions are of the object's pixels; the seed makes a noisy view reproducible.
///
/// ```
/// use deligrasp_perception::{CameraNoise, Shape, SyntheticScene};
/// let scene = SyntheticScene::new(Shape::Box { size_m: [0.04, 0.06, 0.03] });
/// let mut view = scene.render().unwrap();
/// let clean = view.mask.iter().filter(|m| **m).count();
/// let noise = CameraNoise { depth_sigma_m: 0.001, flying_fraction: 0.01, ..CameraNoise::NONE };
/// noise.apply(&mut view).unwrap();
/// let noisy = view.mask.iter().filter(|m| **m).count();
/// assert_eq!(noisy, clean + (0.01 * clean as f64).round() as usize); // the flying pixels
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraNoise {
    /// Standard deviation of the depth error along each pixel's ray, metres (0.5-2 mm
    /// for stereo and time-of-flight cameras at grasping range).
    pub depth_sigma_m: f64,
    /// Flying pixels: pixels just outside the silhouette that read a depth between the
    /// object's and the table's (the mixed returns at a depth edge), as a fraction of the
    /// object's pixels; the segmentation keeps them.
    pub flying_fraction: f64,
    /// Strays: pixels around the object (its image rectangle grown by half on each side)
    /// at random depths about the object's, as a fraction of its pixels.
    pub outlier_fraction: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for CameraNoise {
    fn default() -> Self {
        Self::NONE
    }
}

impl CameraNoise {
    /// The ideal camera.
    pub const NONE: Self = Self {
        depth_sigma_m: 0.0,
        flying_fraction: 0.0,
        outlier_fraction: 0.0,
        seed: 0,
    };

    /// A stereo depth camera at grasping range, as the simulator sees through: 1 mm of
    /// depth noise and 1 % flying pixels.
    pub const DEPTH_CAMERA: Self = Self {
        depth_sigma_m: 0.001,
        flying_fraction: 0.01,
        outlier_fraction: 0.0,
        seed: 0,
    };

    /// Refuses a negative or non-finite sigma and fractions outside 0..=0.5.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        check_above("depth_sigma_m", self.depth_sigma_m, 0.0, false, " m")?;
        for (field, v) in [
            ("flying_fraction", self.flying_fraction),
            ("outlier_fraction", self.outlier_fraction),
        ] {
            if !(0.0..=MAX_NOISE_FRACTION).contains(&v) {
                return Err(PerceptionError::Invalid {
                    field,
                    value: v,
                    expected: format!("a fraction from 0 to {MAX_NOISE_FRACTION}"),
                });
            }
        }
        Ok(())
    }

    /// Adds the noise to `view`: flying pixels and strays join the mask, then every
    /// masked pixel's depth is perturbed along its ray.
    ///
    /// # Errors
    /// The noise is out of range ([`CameraNoise::validate`]).
    pub fn apply(&self, view: &mut SyntheticView) -> Result<(), PerceptionError> {
        self.validate()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let object: Vec<usize> = (0..view.mask.len()).filter(|&i| view.mask[i]).collect();
        if object.is_empty() {
            return Ok(());
        }
        let count = |f: f64| (f * object.len() as f64).round() as usize;
        let bounds = PixelBox::around(&object, view.width);
        add_flying(view, &bounds, count(self.flying_fraction), &mut rng);
        add_strays(
            view,
            &object,
            &bounds,
            count(self.outlier_fraction),
            &mut rng,
        );
        if self.depth_sigma_m > 0.0 {
            let normal =
                Normal::new(0.0, self.depth_sigma_m).map_err(|_| PerceptionError::Invalid {
                    field: "depth_sigma_m",
                    value: self.depth_sigma_m,
                    expected: "a finite standard deviation".into(),
                })?;
            for (d, _) in view.depth.iter_mut().zip(&view.mask).filter(|(_, m)| **m) {
                *d = (*d + normal.sample(&mut rng)).max(1e-4);
            }
        }
        Ok(())
    }
}

/// The image rectangle the object's pixels span, inclusive.
struct PixelBox {
    u0: usize,
    u1: usize,
    v0: usize,
    v1: usize,
}

impl PixelBox {
    /// The rectangle of the pixels `object` (row-major indices, not empty) in an image
    /// `w` wide.
    fn around(object: &[usize], w: usize) -> Self {
        let (mut u0, mut u1, mut v0, mut v1) = (usize::MAX, 0, usize::MAX, 0);
        for &i in object {
            let (u, v) = (i % w, i / w);
            (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
        }
        Self { u0, u1, v0, v1 }
    }

    /// The rectangle grown by `grow(width or height)` pixels on each side, kept inside a
    /// `w` x `h` image.
    fn grown(&self, w: usize, h: usize, grow: impl Fn(usize) -> usize) -> Self {
        let (gu, gv) = (grow(self.u1 - self.u0), grow(self.v1 - self.v0));
        Self {
            u0: self.u0.saturating_sub(gu),
            u1: (self.u1 + gu).min(w - 1),
            v0: self.v0.saturating_sub(gv),
            v1: (self.v1 + gv).min(h - 1),
        }
    }
}

/// Up to `n` background pixels beside the object (all within a pixel of its rectangle
/// `bounds`) read a depth between the object neighbour's and their own.
fn add_flying(view: &mut SyntheticView, bounds: &PixelBox, n: usize, rng: &mut impl Rng) {
    if n == 0 {
        return;
    }
    let (w, h) = (view.width, view.height);
    let near = bounds.grown(w, h, |_| 1);
    let mut edge: Vec<(usize, usize)> = Vec::new(); // (background pixel, object neighbour)
    for v in near.v0..=near.v1 {
        for u in near.u0..=near.u1 {
            let i = v * w + u;
            if view.mask[i] {
                continue;
            }
            let neighbours = [
                (u > 0).then(|| i - 1),
                (u + 1 < w).then(|| i + 1),
                (v > 0).then(|| i - w),
                (v + 1 < h).then(|| i + w),
            ];
            if let Some(j) = neighbours.into_iter().flatten().find(|&j| view.mask[j]) {
                edge.push((i, j));
            }
        }
    }
    edge.shuffle(rng);
    for &(i, j) in edge.iter().take(n) {
        let (near, far) = (view.depth[j], view.depth[i]);
        view.depth[i] = near + rng.gen::<f64>() * (far - near);
        view.mask[i] = true;
    }
}

/// `n` pixels in the object's rectangle `bounds` grown by half on each side read random
/// depths within the object's depth range grown by its own span on either side.
fn add_strays(
    view: &mut SyntheticView,
    object: &[usize],
    bounds: &PixelBox,
    n: usize,
    rng: &mut impl Rng,
) {
    if n == 0 {
        return;
    }
    let (near, far) = object.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &i| {
        (lo.min(view.depth[i]), hi.max(view.depth[i]))
    });
    let area = bounds.grown(view.width, view.height, |size| size / 2 + 1);
    let span = (far - near).max(0.01);
    let (lo, hi) = ((near - span).max(1e-3), far + span);
    for _ in 0..n {
        let i = rng.gen_range(area.v0..=area.v1) * view.width + rng.gen_range(area.u0..=area.u1);
        view.depth[i] = rng.gen_range(lo..hi);
        view.mask[i] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Shape, SyntheticScene};

    fn view() -> SyntheticView {
        let mut scene = SyntheticScene::new(Shape::Sphere { radius_m: 0.02 });
        scene.intrinsics = crate::Intrinsics::new(300.0, 300.0, 159.5, 119.5);
        (scene.width, scene.height) = (320, 240);
        scene.render().unwrap()
    }

    #[test]
    fn the_same_seed_gives_the_same_view_and_sigma_is_sigma() {
        let noise = CameraNoise {
            depth_sigma_m: 0.002,
            flying_fraction: 0.02,
            outlier_fraction: 0.03,
            seed: 9,
        };
        let clean = view();
        let (mut a, mut b) = (clean.clone(), clean.clone());
        noise.apply(&mut a).unwrap();
        noise.apply(&mut b).unwrap();
        assert_eq!(a, b);
        // On the object's own pixels the error's spread is the sigma asked for.
        let errs: Vec<f64> = (0..clean.mask.len())
            .filter(|&i| clean.mask[i] && (a.depth[i] - clean.depth[i]).abs() < 0.01)
            .map(|i| a.depth[i] - clean.depth[i])
            .collect();
        let var = errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64;
        assert!((var.sqrt() - 0.002).abs() < 0.0002, "{}", var.sqrt());
    }

    #[test]
    fn flying_pixels_lie_between_the_object_and_the_table() {
        let clean = view();
        let mut v = clean.clone();
        let noise = CameraNoise {
            flying_fraction: 0.05,
            ..CameraNoise::NONE
        };
        noise.apply(&mut v).unwrap();
        let flying: Vec<usize> = (0..v.mask.len())
            .filter(|&i| v.mask[i] && !clean.mask[i])
            .collect();
        let object = clean.mask.iter().filter(|m| **m).count();
        assert_eq!(flying.len(), (0.05 * object as f64).round() as usize);
        let top = clean.depth.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(flying
            .iter()
            .all(|&i| v.depth[i] >= top && v.depth[i] <= 0.25));
    }

    #[test]
    fn out_of_range_noise_is_refused_by_name() {
        let mut v = view();
        for (bad, field) in [
            (
                CameraNoise {
                    depth_sigma_m: -1.0,
                    ..CameraNoise::NONE
                },
                "depth_sigma_m",
            ),
            (
                CameraNoise {
                    flying_fraction: 0.6,
                    ..CameraNoise::NONE
                },
                "flying_fraction",
            ),
            (
                CameraNoise {
                    outlier_fraction: f64::NAN,
                    ..CameraNoise::NONE
                },
                "outlier_fraction",
            ),
        ] {
            assert_eq!(bad.apply(&mut v).unwrap_err().field(), field);
        }
    }
}
