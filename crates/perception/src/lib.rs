//! # deligrasp-perception
//!
//! From a depth camera to where and how wide to grasp: depth image + pinhole intrinsics
//! (+ an optional object mask) to points in metres ([`points_from_depth`]); voxel
//! downsampling and statistical outlier removal ([`voxel_downsample`],
//! [`remove_statistical_outliers`]); the part of the object the fingers close on (the
//! points within [`GraspOptions::closing_depth_m`] of its top, strays and flying pixels
//! dropped), its PCA frame across the approach direction and its oriented bounding box,
//! whose smaller in-plane extent is the width the fingers close across, each side's edge
//! fitted to the outline and, on a curved side, to its profile ([`grasp_from_points`] ->
//! [`GraspTarget`], with the width's uncertainty); and a synthetic depth view of a
//! simulated object on a table, with a depth camera's noise ([`SyntheticScene`],
//! [`CameraNoise`]) so the simulated pipeline perceives too. Real data comes from files
//! ([`files`]): PLY, PCD
//! and `.npy` point clouds, and 16-bit depth PNGs with their intrinsics and an optional
//! mask; without a mask, [`segment_nearest`] finds the object (the table plane removed,
//! the nearest cluster kept).
//!
//! Units: metres for points and depths, millimetres for widths (`width_mm`), pixels for
//! intrinsics. Bad input is a [`PerceptionError`] that names the array or field.
//!
//! ```
//! use deligrasp_perception::{grasp_from_points, points_from_depth, DepthImage,
//!     GraspOptions, Shape, SyntheticScene};
//!
//! // A 30 x 50 x 20 mm box on the table, turned 0.5 rad, seen from 25 cm above.
//! let view = SyntheticScene::new(Shape::Box { size_m: [0.03, 0.05, 0.02] })
//!     .with_yaw(0.5).render().unwrap();
//! let image = DepthImage::new(&view.depth, view.width, view.height).unwrap();
//! let points = points_from_depth(&image, &view.intrinsics, Some(&view.mask)).unwrap();
//! let target = grasp_from_points(&points, &GraspOptions::default()).unwrap();
//! assert!((target.width_mm - 30.0).abs() < 1.0);
//! assert!(target.feasible);
//! ```

pub mod depth;
pub mod error;
pub mod files;
pub mod filter;
pub mod grasp;
pub mod segment;
pub mod synthetic;
mod width;

pub use depth::{points_from_depth, DepthImage, Intrinsics};
pub use error::PerceptionError;
pub use files::ObjectFiles;
pub use filter::{remove_statistical_outliers, voxel_downsample};
pub use grasp::{
    grasp_from_points, grasp_from_xyz, pca_frame, GraspOptions, GraspTarget, PcaFrame,
    CLOSING_DEPTH_M, MIN_POINTS,
};
pub use segment::{segment_nearest, SegmentOptions};
pub use synthetic::{
    perceive_simulated, simulated_camera_points, CameraNoise, Shape, SyntheticScene, SyntheticView,
};
