//! The simulated objects: solids resting on the table, their true grasp widths, and
//! their parry shapes for the ray caster.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::shape::SharedShape;
use serde::{Deserialize, Serialize};

use crate::error::{check_above, PerceptionError};

/// Sides of the polygons that approximate a frustum's circles: the flats then lie
/// within 0.12 % of the radius (0.04 mm on a 35 mm radius).
const FRUSTUM_SIDES: usize = 64;

/// A solid resting on the table. Sizes in metres; the object's own axes are x (across
/// which a top-down grasp closes by default), y and z (vertical).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// A box: `size_m` along its own x (the width), y (length) and z (height, vertical).
    Box {
        /// Edge lengths x, y, z, metres.
        size_m: [f64; 3],
    },
    /// A cylinder standing on its base (`upright`) or lying along its own x.
    Cylinder {
        /// Radius, metres.
        radius_m: f64,
        /// Length along its axis, metres.
        length_m: f64,
        /// Axis vertical (a cup) or horizontal (a can on its side).
        upright: bool,
    },
    /// A sphere.
    Sphere {
        /// Radius, metres.
        radius_m: f64,
    },
    /// A truncated cone standing on its base: a paper cup (`top_radius_m` the larger), a
    /// lampshade or a cone with its tip cut (`top_radius_m` the smaller).
    Frustum {
        /// Radius of the base on the table, metres.
        bottom_radius_m: f64,
        /// Radius of the flat top, metres.
        top_radius_m: f64,
        /// Height, metres.
        height_m: f64,
    },
    /// A capsule (a cylinder with hemispherical ends) lying along its own x: a banana's
    /// or a sausage's rough shape.
    Capsule {
        /// Radius, metres.
        radius_m: f64,
        /// Length from tip to tip, metres (at least twice the radius).
        length_m: f64,
    },
    /// An upright cylinder with a handle: a solid tab on its +y side, as long as
    /// `handle_m[0]` outward, `handle_m[1]` thick (along x) and `handle_m[2]` tall,
    /// centred at half height.
    Mug {
        /// Radius of the body, metres.
        radius_m: f64,
        /// Height of the body, metres.
        height_m: f64,
        /// The handle's reach from the body, thickness and height, metres.
        handle_m: [f64; 3],
    },
}

/// The chord of a circle of radius `r` at `d` below its top (its diameter once `d`
/// passes the centre): how wide a lying round shape is within that depth of its top.
fn chord(r: f64, d: f64) -> f64 {
    if d >= r {
        2.0 * r
    } else {
        2.0 * (r * r - (r - d) * (r - d)).max(0.0).sqrt()
    }
}

impl Shape {
    /// The width a top-down grasp closes across when its fingers reach all the way down,
    /// mm: the smaller horizontal extent of the whole object.
    ///
    /// ```
    /// use deligrasp_perception::Shape;
    /// assert_eq!(Shape::Box { size_m: [0.05, 0.03, 0.1] }.width_mm(), 30.0);
    /// assert_eq!(Shape::Sphere { radius_m: 0.01 }.width_mm(), 20.0);
    /// ```
    pub fn width_mm(&self) -> f64 {
        self.width_at_mm(self.height_m())
    }

    /// The width a top-down grasp meets when its fingertips reach `closing_depth_m` below
    /// the object's top, mm: the smaller horizontal extent of the part of the object
    /// within that depth (parallel fingers touch the widest point they pass). The true
    /// width [`crate::GraspOptions::closing_depth_m`] is measured against.
    ///
    /// ```
    /// use deligrasp_perception::Shape;
    /// // A cone-like frustum, 30 mm across at the top and 70 at the base, 80 mm tall:
    /// // 30 mm down it is 45 mm across.
    /// let f = Shape::Frustum { bottom_radius_m: 0.035, top_radius_m: 0.015, height_m: 0.08 };
    /// assert!((f.width_at_mm(0.03) - 45.0).abs() < 1e-9);
    /// // A 50 mm ball: 30 mm down the fingers have passed its equator.
    /// assert!((Shape::Sphere { radius_m: 0.025 }.width_at_mm(0.03) - 50.0).abs() < 1e-9);
    /// ```
    pub fn width_at_mm(&self, closing_depth_m: f64) -> f64 {
        let d = closing_depth_m.clamp(0.0, self.height_m());
        1000.0
            * match *self {
                Shape::Box { size_m } => size_m[0].min(size_m[1]),
                Shape::Cylinder {
                    radius_m,
                    length_m,
                    upright: true,
                } => {
                    let _ = length_m;
                    2.0 * radius_m
                }
                Shape::Cylinder {
                    radius_m,
                    length_m,
                    upright: false,
                } => chord(radius_m, d).min(length_m),
                Shape::Sphere { radius_m } => chord(radius_m, d),
                Shape::Frustum {
                    bottom_radius_m: rb,
                    top_radius_m: rt,
                    height_m,
                } => 2.0 * rt.max(rt + (rb - rt) * d / height_m),
                Shape::Capsule { radius_m, length_m } => {
                    let across = chord(radius_m, d);
                    across.min(length_m - 2.0 * radius_m + across)
                }
                Shape::Mug { radius_m, .. } => 2.0 * radius_m,
            }
    }

    /// Height above the table, metres.
    pub fn height_m(&self) -> f64 {
        match *self {
            Shape::Box { size_m } => size_m[2],
            Shape::Cylinder {
                radius_m,
                length_m,
                upright,
            } => {
                if upright {
                    length_m
                } else {
                    2.0 * radius_m
                }
            }
            Shape::Sphere { radius_m } => 2.0 * radius_m,
            Shape::Frustum { height_m, .. } | Shape::Mug { height_m, .. } => height_m,
            Shape::Capsule { radius_m, .. } => 2.0 * radius_m,
        }
    }

    /// Radius of a sphere about the object's centre that holds it, metres.
    pub fn bounding_radius_m(&self) -> f64 {
        match *self {
            Shape::Box { size_m } => Vector3::from(size_m).norm() / 2.0,
            Shape::Cylinder {
                radius_m, length_m, ..
            } => (radius_m * radius_m + length_m * length_m / 4.0).sqrt(),
            Shape::Sphere { radius_m } => radius_m,
            Shape::Frustum {
                bottom_radius_m,
                top_radius_m,
                height_m,
            } => bottom_radius_m.max(top_radius_m).hypot(height_m / 2.0),
            Shape::Capsule { length_m, .. } => length_m / 2.0,
            Shape::Mug {
                radius_m,
                height_m,
                handle_m,
            } => (radius_m + handle_m[0])
                .hypot(height_m / 2.0)
                .hypot(handle_m[1]),
        }
    }

    /// A plausible shape for a described object `width_mm` wide: cups, cans, bottles,
    /// mugs and glasses stand as cylinders; boxes, bags, cartons, paper airplanes and
    /// packs lie as boxes; everything else (fruit, eggs, sponges...) is a sphere.
    ///
    /// ```
    /// use deligrasp_perception::Shape;
    /// assert!(matches!(Shape::for_object("paper cup filled with water", 60.0),
    ///     Shape::Cylinder { upright: true, .. }));
    /// assert!(matches!(Shape::for_object("raspberry", 20.0), Shape::Sphere { .. }));
    /// ```
    pub fn for_object(description: &str, width_mm: f64) -> Shape {
        let d = description.to_ascii_lowercase();
        let w = width_mm / 1000.0;
        let has = |words: &[&str]| words.iter().any(|k| d.contains(k));
        if has(&["cup", "can", "bottle", "mug", "glass", "jar"]) {
            Shape::Cylinder {
                radius_m: w / 2.0,
                length_m: w * 1.4,
                upright: true,
            }
        } else if has(&[
            "box", "bag", "carton", "airplane", "plane", "pack", "noodle", "chip", "card",
        ]) {
            Shape::Box {
                size_m: [w, w * 1.6, w * 0.6],
            }
        } else {
            Shape::Sphere { radius_m: w / 2.0 }
        }
    }

    /// Refuses sizes that are not positive and finite, or that do not make the solid
    /// (a capsule shorter than its two caps, a handle inside the body).
    pub(crate) fn validate(&self) -> Result<(), PerceptionError> {
        let sizes: Vec<f64> = match *self {
            Shape::Box { size_m } => size_m.to_vec(),
            Shape::Cylinder {
                radius_m, length_m, ..
            }
            | Shape::Capsule { radius_m, length_m } => vec![radius_m, length_m],
            Shape::Sphere { radius_m } => vec![radius_m],
            Shape::Frustum {
                bottom_radius_m,
                top_radius_m,
                height_m,
            } => vec![bottom_radius_m, top_radius_m, height_m],
            Shape::Mug {
                radius_m,
                height_m,
                handle_m,
            } => vec![radius_m, height_m, handle_m[0], handle_m[1], handle_m[2]],
        };
        for v in sizes {
            check_above("shape size", v, 0.0, true, " m")?;
        }
        match *self {
            Shape::Capsule { radius_m, length_m } if length_m < 2.0 * radius_m => {
                Err(PerceptionError::Invalid {
                    field: "shape size",
                    value: length_m,
                    expected: format!("a capsule at least its two caps long, {} m", 2.0 * radius_m),
                })
            }
            Shape::Mug {
                height_m, handle_m, ..
            } if handle_m[2] > height_m => Err(PerceptionError::Invalid {
                field: "shape size",
                value: handle_m[2],
                expected: format!("a handle no taller than the mug, {height_m} m"),
            }),
            _ => Ok(()),
        }
    }

    /// The solid as parry shapes in the object's frame (origin at its centre, z up).
    pub(crate) fn parts(&self) -> SharedShape {
        // parry's round shapes run along their local y: stand them up about x.
        let up = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let lying = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        match *self {
            Shape::Box { size_m } => {
                SharedShape::cuboid(size_m[0] / 2.0, size_m[1] / 2.0, size_m[2] / 2.0)
            }
            Shape::Cylinder {
                radius_m,
                length_m,
                upright,
            } => SharedShape::compound(vec![(
                if upright { up } else { lying },
                SharedShape::cylinder(length_m / 2.0, radius_m),
            )]),
            Shape::Sphere { radius_m } => SharedShape::ball(radius_m),
            Shape::Frustum {
                bottom_radius_m,
                top_radius_m,
                height_m,
            } => frustum(bottom_radius_m, top_radius_m, height_m),
            Shape::Capsule { radius_m, length_m } => SharedShape::compound(vec![(
                lying,
                SharedShape::capsule_y((length_m / 2.0 - radius_m).max(0.0), radius_m),
            )]),
            Shape::Mug {
                radius_m,
                height_m,
                handle_m,
            } => {
                let tab = Isometry3::translation(0.0, radius_m + handle_m[0] / 2.0 - 1e-4, 0.0);
                SharedShape::compound(vec![
                    (up, SharedShape::cylinder(height_m / 2.0, radius_m)),
                    (
                        tab,
                        SharedShape::cuboid(
                            handle_m[1] / 2.0,
                            handle_m[0] / 2.0 + 1e-4,
                            handle_m[2] / 2.0,
                        ),
                    ),
                ])
            }
        }
    }
}

/// A frustum about the origin, z up, as the convex hull of its two rims.
fn frustum(bottom_radius_m: f64, top_radius_m: f64, height_m: f64) -> SharedShape {
    let rim = |r: f64, z: f64| {
        (0..FRUSTUM_SIDES).map(move |i| {
            let t = i as f64 * std::f64::consts::TAU / FRUSTUM_SIDES as f64;
            // Corners outside the circle as far as the flats are inside it, so the
            // polygon's width is the circle's on average over turns.
            let r = 2.0 * r / (1.0 + (std::f64::consts::PI / FRUSTUM_SIDES as f64).cos());
            Point3::new(r * t.cos(), r * t.sin(), z)
        })
    };
    let points: Vec<Point3<f64>> = rim(bottom_radius_m, -height_m / 2.0)
        .chain(rim(top_radius_m, height_m / 2.0))
        .collect();
    // Two distinct rims of positive radius always span a solid, so the hull exists;
    // a cuboid stands in should parry ever refuse it.
    SharedShape::convex_hull(&points).unwrap_or_else(|| {
        let r = bottom_radius_m.max(top_radius_m);
        SharedShape::cuboid(r, r, height_m / 2.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_within_the_closing_depth() {
        let can = Shape::Cylinder {
            radius_m: 0.033,
            length_m: 0.12,
            upright: false,
        };
        // 30 mm down a 66 mm can lying down: 3 mm short of its axis.
        let expected = 2.0 * (33.0f64.powi(2) - 3.0f64.powi(2)).sqrt();
        assert!((can.width_at_mm(0.03) - expected).abs() < 1e-9);
        assert!((can.width_mm() - 66.0).abs() < 1e-9);
        let cup = Shape::Frustum {
            bottom_radius_m: 0.025,
            top_radius_m: 0.04,
            height_m: 0.1,
        };
        assert!((cup.width_at_mm(0.03) - 80.0).abs() < 1e-9, "the rim");
        let capsule = Shape::Capsule {
            radius_m: 0.02,
            length_m: 0.045,
        };
        // Nearly a ball: along its axis it is only 5 mm longer than across.
        assert!((capsule.width_at_mm(0.05) - 40.0).abs() < 1e-9);
        let mug = Shape::Mug {
            radius_m: 0.04,
            height_m: 0.09,
            handle_m: [0.03, 0.01, 0.06],
        };
        assert_eq!(mug.width_at_mm(0.03), 80.0);
    }

    #[test]
    fn impossible_solids_are_refused() {
        let short = Shape::Capsule {
            radius_m: 0.02,
            length_m: 0.03,
        };
        assert!(short
            .validate()
            .unwrap_err()
            .to_string()
            .contains("two caps"));
        let tall = Shape::Mug {
            radius_m: 0.04,
            height_m: 0.05,
            handle_m: [0.02, 0.01, 0.06],
        };
        assert!(tall.validate().unwrap_err().to_string().contains("handle"));
        let flat = Shape::Frustum {
            bottom_radius_m: 0.02,
            top_radius_m: 0.01,
            height_m: 0.0,
        };
        assert_eq!(flat.validate().unwrap_err().field(), "shape size");
    }
}
