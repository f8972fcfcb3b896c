//! The recorder's cost: how many sample-sized messages per second it sustains, and the
//! time a control step takes with logging on versus off, side by side in one run.
//!
//! `cargo bench -p deligrasp-log --bench recorder`; the ratios are printed at the end.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use deligrasp_core::controller::{run_adaptive_observed, ControllerConfig, NoObserver, Phase};
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_log::{RecorderOptions, RecordingObserver};

mod common;
use common::{rounds, state};

const MESSAGES: u64 = 50_000;
/// Interleaved grasps for the on/off ratio.
const REPS: u32 = 400;

/// Sends `MESSAGES` samples and finishes the file: sustained messages per second.
fn throughput(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut group = c.benchmark_group("recorder");
    group.throughput(Throughput::Elements(MESSAGES));
    group.sample_size(10);
    group.bench_function("samples_written_and_finished", |b| {
        b.iter(|| {
            // A run log never overwrites a file: each round starts from none.
            let path = dir.path().join("bench.mcap");
            let _ = std::fs::remove_file(&path);
            let recorder = RecorderOptions::new()
                .channel_capacity(MESSAGES as usize)
                .create(&path)
                .expect("create");
            for i in 0..MESSAGES {
                recorder.sample(Phase::Hold, &state(i));
            }
            let stats = recorder.finish().expect("finish");
            assert_eq!(stats.dropped_messages, 0);
        })
    });
    group.finish();
}

fn grasp(log: Option<&deligrasp_log::Recorder>) -> usize {
    let params = GraspParams::from_estimates(
        &Estimates {
            mass_g: 30.0,
            friction_coefficient: 0.6,
            k_n_per_m: 300.0,
            width_mm: 45.0,
            dx_mm: 1.0,
            ..Estimates::PICK
        },
        &Default::default(),
        &Default::default(),
    )
    .expect("params");
    let config = ControllerConfig {
        hold_s: 0.2,
        ..Default::default()
    };
    let mut gripper = SimGripper::new(
        SimObject {
            name: "foam".to_string(),
            width_mm: 45.0,
            mass_g: 28.0,
            k_n_per_m: 250.0,
            friction_coefficient: 0.6,
            ..SimObject::PLAIN
        },
        SimConfig::default(),
        1,
    );
    let report = match log {
        Some(r) => run_adaptive_observed(
            &mut gripper,
            &params,
            &config,
            &mut RecordingObserver::new(r),
            "dg",
        ),
        None => run_adaptive_observed(&mut gripper, &params, &config, &mut NoObserver, "dg"),
    }
    .expect("grasp");
    report.steps.len()
}

/// A whole simulated grasp (controller + simulator), logging off and on, interleaved.
fn control_step(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let recorder = RecorderOptions::new()
        .create(&dir.path().join("steps.mcap"))
        .expect("create");
    let mut group = c.benchmark_group("control_step");
    group.sample_size(20);
    group.bench_function("logging_off", |b| b.iter(|| grasp(None)));
    group.bench_function("logging_on", |b| b.iter(|| grasp(Some(&recorder))));
    group.finish();
    drop(recorder);
    // Side by side, interleaved, for the ratio, on a fresh recorder whose channel holds
    // every message (the simulator runs far faster than real time; a real grasp makes
    // about 160 messages a second).
    let recorder = RecorderOptions::new()
        .channel_capacity(400_000)
        .create(&dir.path().join("ratio.mcap"))
        .expect("create");
    let steps = grasp(None) as u32;
    let (mut off, mut on) = (Duration::ZERO, Duration::ZERO);
    let reps = rounds(REPS);
    for _ in 0..reps {
        let t = Instant::now();
        grasp(None);
        off += t.elapsed();
        let t = Instant::now();
        grasp(Some(&recorder));
        on += t.elapsed();
    }
    let stats = recorder.finish().expect("finish");
    println!(
        "control step: {:.1} us off, {:.1} us on per step ({steps} steps a grasp): logging adds {:.2}% ({} dropped)",
        off.as_secs_f64() * 1e6 / f64::from(reps) / f64::from(steps),
        on.as_secs_f64() * 1e6 / f64::from(reps) / f64::from(steps),
        (on.as_secs_f64() / off.as_secs_f64() - 1.0) * 100.0,
        stats.dropped_messages
    );
}

criterion_group!(benches, throughput, control_step);
criterion_main!(benches);
