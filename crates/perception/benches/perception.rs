//! `grasp_from_points` on 100,000 points (the Rust side of
//! `benches/perception_vs_numpy.py`): `cargo bench -p deligrasp-perception`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deligrasp_perception::{grasp_from_xyz, GraspOptions, Shape, SyntheticScene};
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

fn bench(c: &mut Criterion) {
    let xyz = points(100_000);
    let options = GraspOptions::default();
    c.bench_function("grasp_from_points/100k", |b| {
        b.iter(|| grasp_from_xyz(black_box(&xyz), &options))
    });
    let scene = SyntheticScene::new(Shape::Sphere { radius_m: 0.02 });
    c.bench_function("synthetic_view/render 640x480 sphere", |b| {
        b.iter(|| black_box(&scene).render())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
