//! The width estimator on the synthetic camera's views of every benchmark shape, at
//! three poses each (the object under the camera, and off by up to 16 mm): within
//! 0.5 mm of the true width (at the closing depth) on clean views, a ball's and a lying
//! can's included (their widest line lies below the outline the camera sees), within
//! 1.5 mm with 1 mm of depth noise and 1 % flying pixels,
//! no worse than that with 5 % strays added, and within 2 mm at 2 mm of noise and 5 % of
//! both.

use deligrasp_perception::{
    grasp_from_points, CameraNoise, GraspOptions, Shape, SyntheticScene, CLOSING_DEPTH_M,
};

/// The benchmark's shapes, named.
fn shapes() -> Vec<(&'static str, Shape)> {
    vec![
        (
            "box 40x60x30",
            Shape::Box {
                size_m: [0.04, 0.06, 0.03],
            },
        ),
        (
            "box 30x80x50",
            Shape::Box {
                size_m: [0.03, 0.08, 0.05],
            },
        ),
        (
            "cup 75",
            Shape::Cylinder {
                radius_m: 0.0375,
                length_m: 0.095,
                upright: true,
            },
        ),
        (
            "can lying 66",
            Shape::Cylinder {
                radius_m: 0.033,
                length_m: 0.12,
                upright: false,
            },
        ),
        ("ball 50", Shape::Sphere { radius_m: 0.025 }),
        (
            "cone 70->30",
            Shape::Frustum {
                bottom_radius_m: 0.035,
                top_radius_m: 0.015,
                height_m: 0.08,
            },
        ),
        (
            "paper cup 50->80",
            Shape::Frustum {
                bottom_radius_m: 0.025,
                top_radius_m: 0.04,
                height_m: 0.095,
            },
        ),
        (
            "capsule 36x110",
            Shape::Capsule {
                radius_m: 0.018,
                length_m: 0.11,
            },
        ),
        (
            "mug 80 + handle",
            Shape::Mug {
                radius_m: 0.04,
                height_m: 0.09,
                handle_m: [0.03, 0.01, 0.06],
            },
        ),
    ]
}

/// Turn (rad) and place (m) of each pose.
const POSES: [(f64, [f64; 2]); 3] = [
    (0.3, [0.0, 0.0]),
    (1.1, [0.01, -0.008]),
    (2.4, [-0.012, 0.01]),
];

/// The worst error (mm, signed) over the poses of each shape under `noise`.
fn worst_errors(noise: CameraNoise) -> Vec<(&'static str, f64)> {
    shapes()
        .into_iter()
        .map(|(name, shape)| {
            let truth = shape.width_at_mm(CLOSING_DEPTH_M);
            let worst = POSES
                .iter()
                .enumerate()
                .map(|(i, &(yaw, offset))| {
                    let mut scene = SyntheticScene::new(shape).with_yaw(yaw);
                    scene.offset_m = offset;
                    let mut view = scene.render().unwrap();
                    CameraNoise {
                        seed: i as u64,
                        ..noise
                    }
                    .apply(&mut view)
                    .unwrap();
                    let points = view.object_points().unwrap();
                    let t = grasp_from_points(&points, &GraspOptions::default()).unwrap();
                    t.width_mm - truth
                })
                .fold(0.0f64, |w, e| if e.abs() > w.abs() { e } else { w });
            (name, worst)
        })
        .collect()
}

fn check(noise: CameraNoise, tolerance_mm: f64) {
    let errors = worst_errors(noise);
    let table: Vec<String> = errors
        .iter()
        .map(|(n, e)| format!("{n}: {e:+.2} mm"))
        .collect();
    assert!(
        errors.iter().all(|(_, e)| e.abs() <= tolerance_mm),
        "{noise:?} within {tolerance_mm} mm:\n{}",
        table.join("\n")
    );
}

#[test]
fn clean_views_within_half_a_millimetre() {
    check(CameraNoise::NONE, 0.5);
}

#[test]
fn a_depth_camera_within_one_and_a_half_millimetres() {
    check(CameraNoise::DEPTH_CAMERA, 1.5);
}

#[test]
fn strays_too() {
    check(
        CameraNoise {
            outlier_fraction: 0.05,
            ..CameraNoise::DEPTH_CAMERA
        },
        1.5,
    );
    check(
        CameraNoise {
            depth_sigma_m: 0.002,
            flying_fraction: 0.05,
            outlier_fraction: 0.05,
            seed: 0,
        },
        2.0,
    );
}

#[test]
fn the_uncertainty_covers_the_error_on_a_box() {
    let shape = Shape::Box {
        size_m: [0.04, 0.06, 0.03],
    };
    let mut view = SyntheticScene::new(shape).with_yaw(0.3).render().unwrap();
    CameraNoise::DEPTH_CAMERA.apply(&mut view).unwrap();
    let t = grasp_from_points(&view.object_points().unwrap(), &GraspOptions::default()).unwrap();
    let error = (t.width_mm - shape.width_at_mm(CLOSING_DEPTH_M)).abs();
    assert!(
        t.width_uncertainty_mm > 0.3 && t.width_uncertainty_mm < 2.0,
        "{t:?}"
    );
    assert!(error <= t.width_uncertainty_mm, "{error} vs {t:?}");
}
