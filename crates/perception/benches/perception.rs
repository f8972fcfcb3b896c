//! `grasp_from_points` on 100,000 points: `cargo bench -p deligrasp-perception`.
//! Two clouds: points spread through a box (the Rust side of
//! `benches/perception_vs_numpy.py`, which times the plain extent: no closing depth, no
//! stray filter), and a depth camera's view of a can lying on the table, with 1 mm of
//! depth noise and 1 % flying pixels, through the default (robust) estimator.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deligrasp_perception::{
    grasp_from_xyz, CameraNoise, GraspOptions, Intrinsics, Shape, SyntheticScene,
};
use rand::{Rng, SeedableRng};

fn points(n: usize) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let (c, s) = (0.5f64.cos(), 0.5f64.sin());
    (0..n)
        .flat_map(|_| {
            let (x, y, z) = (
                rng.gen_range(-0.02..0.02),
                rng.gen_range(-0.04..0.04),
                rng.gen_range(0.0..0.03),
            );
            [c * x - s * y, s * x + c * y, 0.3 + z]
        })
        .collect()
}

/// 100,000 points of a can lying under a camera whose resolution is chosen so that
/// the can fills about that many pixels, with 1 mm of noise and 1 % flying pixels.
fn camera_points() -> Vec<f64> {
    let can = Shape::Cylinder {
        radius_m: 0.033,
        length_m: 0.12,
        upright: false,
    };
    let view = |scale: f64| {
        let mut scene = SyntheticScene::new(can).with_yaw(0.4);
        let (w, h) = ((640.0 * scale) as usize, (480.0 * scale) as usize);
        scene.intrinsics = Intrinsics::new(
            600.0 * scale,
            600.0 * scale,
            (w as f64 - 1.0) / 2.0,
            (h as f64 - 1.0) / 2.0,
        );
        (scene.width, scene.height) = (w, h);
        let mut view = scene.render().expect("the scene renders");
        CameraNoise::DEPTH_CAMERA
            .apply(&mut view)
            .expect("the noise is in range");
        view.object_points().expect("the view has points")
    };
    let at_vga = view(1.0).len() as f64;
    let mut points = view((105_000.0 / at_vga).sqrt());
    assert!(points.len() >= 100_000, "{} points", points.len());
    // Evenly spaced rows of the image, not its first ones, so the cut keeps the outline.
    let step = points.len() as f64 / 100_000.0;
    points = (0..100_000)
        .map(|i| points[(i as f64 * step) as usize])
        .collect();
    points.as_flattened().to_vec()
}

fn bench(c: &mut Criterion) {
    let xyz = points(100_000);
    let plain = GraspOptions {
        closing_depth_m: None,
        remove_strays: false,
        ..Default::default()
    };
    c.bench_function("grasp_from_points/100k plain extent", |b| {
        b.iter(|| grasp_from_xyz(black_box(&xyz), &plain))
    });
    let camera = camera_points();
    let robust = GraspOptions::default();
    c.bench_function("grasp_from_points/100k camera points, robust", |b| {
        b.iter(|| grasp_from_xyz(black_box(&camera), &robust))
    });
    let scene = SyntheticScene::new(Shape::Sphere { radius_m: 0.02 });
    c.bench_function("synthetic_view/render 640x480 sphere", |b| {
        b.iter(|| black_box(&scene).render())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
