//! Benchmarks of the core: one controller step, one simulator millisecond, and a whole
//! simulated grasp. Run with `cargo bench --bench core`.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use deligrasp_core::controller::{run_adaptive, ControllerConfig};
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_core::{catalog, Gripper, GripperCommand, GripperError, GripperState, LiftProfile};

/// A gripper that answers at once: the contact force of a spring at the commanded
/// aperture, clamped by the force limit. Isolates the controller's own cost.
struct Instant {
    width_mm: f64,
    k_n_per_mm: f64,
    command: GripperCommand,
    t_s: f64,
}

impl Instant {
    /// A 100 mm object at 10 N/m, the fingers fully open.
    fn soft_wide_object() -> Self {
        Self {
            width_mm: 100.0,
            k_n_per_mm: 0.01,
            command: GripperCommand {
                aperture_mm: 105.0,
                force_limit_n: 1.0,
            },
            t_s: 0.0,
        }
    }
}

impl Gripper for Instant {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.command = command;
        Ok(())
    }
    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        self.t_s += 1e-4;
        let f = (self.k_n_per_mm * (self.width_mm - self.command.aperture_mm))
            .clamp(0.0, self.command.force_limit_n);
        Ok(GripperState {
            t_s: self.t_s,
            aperture_mm: self.command.aperture_mm,
            finger_force_n: [f / 2.0, f / 2.0],
            contact_force_n: f,
            force_limit_n: self.command.force_limit_n,
            moving: false,
        })
    }
    fn now_s(&self) -> f64 {
        self.t_s
    }
    fn wait(&mut self, duration_s: f64) {
        self.t_s += duration_s;
    }
    fn name(&self) -> String {
        "instant".into()
    }
}

fn controller_step(c: &mut Criterion) {
    // 1 mm steps into a 100 mm object at 10 N/m: the target needs about 100 steps.
    let estimates = Estimates {
        mass_g: 50.0,
        friction_coefficient: 0.5,
        k_n_per_m: 100.0,
        width_mm: 100.0,
        dx_mm: 0.5,
        ..Estimates::PICK
    };
    let mut params =
        GraspParams::from_estimates(&estimates, &Default::default(), &Default::default()).unwrap();
    params.complete_grasp = false;
    let config = ControllerConfig::default();
    let steps = {
        let mut g = Instant::soft_wide_object();
        run_adaptive(&mut g, &params, &config).unwrap().steps.len() as u64
    };
    let mut group = c.benchmark_group("controller");
    group.throughput(Throughput::Elements(steps));
    group.bench_function(
        BenchmarkId::new("step", format!("{steps} steps per grasp")),
        |b| {
            b.iter(|| {
                let mut g = Instant::soft_wide_object();
                black_box(run_adaptive(&mut g, black_box(&params), &config).unwrap())
            })
        },
    );
    group.finish();
}

fn simulator_millisecond(c: &mut Criterion) {
    let object = SimObject {
        name: "box".to_string(),
        width_mm: 40.0,
        mass_g: 100.0,
        k_n_per_m: 1000.0,
        friction_coefficient: 0.5,
        ..SimObject::PLAIN
    };
    let mut sim = SimGripper::new(object, SimConfig::default(), 1);
    sim.command(GripperCommand {
        aperture_mm: 30.0,
        force_limit_n: 5.0,
    })
    .unwrap();
    sim.wait(1.0);
    sim.begin_lift(&LiftProfile {
        accel_m_per_s2: 1.0,
        speed_mm_per_s: 10.0,
        height_mm: 1e3,
    })
    .unwrap();
    let mut group = c.benchmark_group("simulator");
    group.throughput(Throughput::Elements(1));
    group.bench_function("millisecond (in contact, lifting)", |b| {
        b.iter(|| sim.advance(black_box(1e-3)))
    });
    group.bench_function("read_state", |b| {
        b.iter(|| black_box(sim.read_state().unwrap()))
    });
    group.finish();
}

fn simulated_grasp(c: &mut Criterion) {
    let raspberry = catalog::find("raspberry").unwrap();
    let params = GraspParams::from_estimates(
        &Estimates {
            mass_g: 5.0,
            friction_coefficient: 0.8,
            k_n_per_m: 50.0,
            width_mm: 20.0,
            dx_mm: 1.0,
            ..Estimates::PICK
        },
        &Default::default(),
        &Default::default(),
    )
    .unwrap();
    let config = ControllerConfig::default();
    c.bench_function("simulated raspberry grasp (dg, 1 s hold)", |b| {
        b.iter(|| {
            let mut sim = SimGripper::new(raspberry.sim_object(), SimConfig::default(), 1);
            black_box(run_adaptive(&mut sim, &params, &config).unwrap())
        })
    });
}

criterion_group!(
    benches,
    controller_step,
    simulator_millisecond,
    simulated_grasp
);
criterion_main!(benches);
