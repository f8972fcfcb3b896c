//! A synthetic depth view of a simulated object on a table, ray-cast with parry, so that
//! simulated grasps run perception too.
//!
//! The camera looks straight down at the table from `camera_height_m`: camera x is
//! world x, camera y is world -y, camera z (the optical axis, the approach) is world -z.
//! The object rests on the table under the camera, turned by `yaw_rad` about the
//! vertical.

mod noise;
mod shape;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::query::Ray;
use serde::{Deserialize, Serialize};

pub use noise::CameraNoise;
pub use shape::Shape;

use crate::depth::{points_from_depth, DepthImage, Intrinsics};
use crate::error::{check_above, PerceptionError};
use crate::grasp::{grasp_from_points, GraspOptions, GraspTarget};

/// Most pixels a synthetic view may have (4096 x 4096): its depth buffer is then 128 MiB.
pub const MAX_PIXELS: usize = 4096 * 4096;

/// What the synthetic camera sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SyntheticScene {
    /// The object on the table.
    pub shape: Shape,
    /// Its turn about the vertical, radians.
    pub yaw_rad: f64,
    /// Where its centre stands on the table, metres (world x, y; the camera is above 0, 0).
    pub offset_m: [f64; 2],
    /// Height of the camera above the table, metres.
    pub camera_height_m: f64,
    /// The camera's intrinsics, pixels.
    pub intrinsics: Intrinsics,
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
}

impl SyntheticScene {
    /// `shape` under a 640 x 480 camera (fx = fy = 600 px, like a RealSense D4xx at VGA)
    /// 0.25 m above the table.
    pub fn new(shape: Shape) -> Self {
        Self {
            shape,
            yaw_rad: 0.0,
            offset_m: [0.0, 0.0],
            camera_height_m: 0.25,
            intrinsics: Intrinsics::new(600.0, 600.0, 319.5, 239.5),
            width: 640,
            height: 480,
        }
    }

    /// The same scene with the object turned by `yaw_rad`.
    pub fn with_yaw(mut self, yaw_rad: f64) -> Self {
        self.yaw_rad = yaw_rad;
        self
    }

    /// The object's pose in the camera frame.
    pub fn object_in_camera(&self) -> Isometry3<f64> {
        let world_from_camera = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, self.camera_height_m),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let world_from_object = Isometry3::from_parts(
            Translation3::new(
                self.offset_m[0],
                self.offset_m[1],
                self.shape.height_m() / 2.0,
            ),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw_rad),
        );
        world_from_camera.inverse() * world_from_object
    }

    fn validate(&self) -> Result<(), PerceptionError> {
        self.intrinsics.validate()?;
        check_above("camera_height_m", self.camera_height_m, 0.0, true, " m")?;
        if self.width == 0 || self.height == 0 {
            return Err(PerceptionError::Empty {
                field: "image size",
                detail: format!("{} x {} pixels", self.height, self.width),
            });
        }
        // Checked before any buffer is sized: a product that wraps would index out of
        // bounds, and one that does not would ask for more memory than there is.
        let pixels = self.width.checked_mul(self.height);
        if pixels.is_none_or(|p| p > MAX_PIXELS) {
            return Err(PerceptionError::Invalid {
                field: "image size",
                value: self.width as f64 * self.height as f64,
                expected: format!("at most {MAX_PIXELS} pixels (width x height)"),
            });
        }
        self.shape.validate()?;
        if self.shape.height_m() >= self.camera_height_m {
            return Err(PerceptionError::Invalid {
                field: "camera_height_m",
                value: self.camera_height_m,
                expected: format!("more than the object's height, {} m", self.shape.height_m()),
            });
        }
        Ok(())
    }

    /// Renders the depth image (metres, row-major; the table everywhere else) and the
    /// mask of the object's pixels.
    ///
    /// ```
    /// use deligrasp_perception::{Shape, SyntheticScene};
    /// let view = SyntheticScene::new(Shape::Sphere { radius_m: 0.01 }).render().unwrap();
    /// let centre = 240 * 640 + 320;
    /// assert!(view.mask[centre] && (view.depth[centre] - 0.23).abs() < 1e-4);
    /// assert_eq!(view.depth[0], 0.25); // the table
    /// ```
    pub fn render(&self) -> Result<SyntheticView, PerceptionError> {
        self.validate()?;
        let pose = self.object_in_camera();
        let k = self.intrinsics;
        let n = self.width * self.height;
        let (mut depth, mut mask) = (vec![self.camera_height_m; n], vec![false; n]);
        // Only pixels inside the object's projected bounding circle can hit it.
        let r = self.shape.bounding_radius_m();
        let solid = self.shape.parts();
        let near = pose.translation.vector.z - r;
        let c = pose.translation.vector;
        let (u0, v0) = k.project([c.x, c.y, c.z]);
        let reach_u = r * k.fx / near.max(1e-6) + 2.0;
        let reach_v = r * k.fy / near.max(1e-6) + 2.0;
        let clamp = |x: f64, hi: usize| x.max(0.0).min(hi as f64) as usize;
        let (ua, ub) = (
            clamp(u0 - reach_u, self.width),
            clamp(u0 + reach_u + 1.0, self.width),
        );
        let (va, vb) = (
            clamp(v0 - reach_v, self.height),
            clamp(v0 + reach_v + 1.0, self.height),
        );
        for v in va..vb {
            for u in ua..ub {
                let dir = Vector3::new((u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0);
                let ray = Ray::new(Point3::origin(), dir);
                let hit = solid.cast_ray(&pose, &ray, 10.0, true);
                if let Some(t) = hit {
                    // dir.z = 1, so the time of impact is the depth.
                    if t < self.camera_height_m {
                        depth[v * self.width + u] = t;
                        mask[v * self.width + u] = true;
                    }
                }
            }
        }
        Ok(SyntheticView {
            depth,
            mask,
            width: self.width,
            height: self.height,
            intrinsics: k,
        })
    }
}

/// A rendered depth image with the object's mask.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticView {
    /// Depth, metres, row-major.
    pub depth: Vec<f64>,
    /// `true` where the object is, row-major.
    pub mask: Vec<bool>,
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
}

impl SyntheticView {
    /// The object's points (camera frame, metres).
    pub fn object_points(&self) -> Result<Vec<[f64; 3]>, PerceptionError> {
        let image = DepthImage::new(&self.depth, self.width, self.height)?;
        points_from_depth(&image, &self.intrinsics, Some(&self.mask))
    }
}

/// What the simulated palm camera sees of a described object `width_mm` wide: the
/// points (camera frame, metres) of [`Shape::for_object`] rendered under the default
/// camera with a depth camera's noise ([`CameraNoise::DEPTH_CAMERA`]).
///
/// # Errors
/// `width_mm` not a positive finite width, or the view cannot be rendered.
pub fn simulated_camera_points(
    description: &str,
    width_mm: f64,
) -> Result<Vec<[f64; 3]>, PerceptionError> {
    check_above("width_mm", width_mm, 0.0, true, " mm")?;
    let mut view = SyntheticScene::new(Shape::for_object(description, width_mm)).render()?;
    CameraNoise::DEPTH_CAMERA.apply(&mut view)?;
    view.object_points()
}

/// Perceives a simulated object the way a palm camera would: [`grasp_from_points`] on
/// its [`simulated_camera_points`].
///
/// ```
/// let t = deligrasp_perception::perceive_simulated("raspberry", 20.0,
///     &Default::default()).unwrap();
/// assert!((t.width_mm - 20.0).abs() < 1.0, "{}", t.width_mm);
/// ```
pub fn perceive_simulated(
    description: &str,
    width_mm: f64,
    options: &GraspOptions,
) -> Result<GraspTarget, PerceptionError> {
    grasp_from_points(&simulated_camera_points(description, width_mm)?, options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_image_too_large_to_allocate_is_refused_by_name() {
        for (width, height) in [(1 << 32, 1 << 32), (100_000, 100_000)] {
            let mut scene = SyntheticScene::new(Shape::Sphere { radius_m: 0.01 });
            (scene.width, scene.height) = (width, height);
            let err = scene.render().unwrap_err();
            assert_eq!(err.field(), "image size", "{width} x {height}");
        }
    }

    #[test]
    fn rendered_shapes_measure_their_width() {
        let shapes = [
            Shape::Box {
                size_m: [0.03, 0.06, 0.02],
            },
            Shape::Cylinder {
                radius_m: 0.03,
                length_m: 0.08,
                upright: true,
            },
            Shape::Cylinder {
                radius_m: 0.02,
                length_m: 0.1,
                upright: false,
            },
            Shape::Sphere { radius_m: 0.015 },
        ];
        for shape in shapes {
            for yaw in [0.4, 2.5] {
                // Half VGA keeps the debug-build test quick; pixels are 2x coarser.
                let mut scene = SyntheticScene::new(shape).with_yaw(yaw);
                scene.intrinsics = Intrinsics::new(300.0, 300.0, 159.5, 119.5);
                (scene.width, scene.height) = (320, 240);
                let view = scene.render().unwrap();
                let t = grasp_from_points(&view.object_points().unwrap(), &GraspOptions::default())
                    .unwrap();
                // Curved silhouettes are seen at grazing angles and read narrow by up
                // to about two pixels (0.8 mm each here).
                let tol = if matches!(shape, Shape::Box { .. }) {
                    1.0
                } else {
                    3.0
                };
                assert!(
                    (t.width_mm - shape.width_mm()).abs() < tol,
                    "{shape:?} yaw {yaw}: {} vs {}",
                    t.width_mm,
                    shape.width_mm()
                );
            }
        }
    }

    #[test]
    fn too_close_a_camera_is_an_error() {
        let mut s = SyntheticScene::new(Shape::Sphere { radius_m: 0.2 });
        s.camera_height_m = 0.3;
        assert_eq!(s.render().unwrap_err().field(), "camera_height_m");
    }
}
