//! The control loop's cost per reading with and without an arm: the simulated MAGPIE's
//! `read_state`, alone and mounted on a UR arm whose RTDE stream runs at 125 Hz (a virtual
//! controller in this process, so its threads compete for the same cores: a pessimistic
//! bound for a real robot, whose controller is another machine). Run with
//! `cargo bench --bench arm`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deligrasp_core::arm::Mounted;
use deligrasp_core::sim::{SimConfig, SimGripper};
use deligrasp_core::{catalog, Gripper, GripperCommand};
use deligrasp_runtime::arm::{ArmConfig, UrLift};
use deligrasp_ur::virtual_controller::{VirtualConfig, VirtualController};

/// The simulated MAGPIE holding a raspberry.
fn holding() -> SimGripper {
    let raspberry = catalog::find("raspberry").expect("in the catalog");
    let mut sim = SimGripper::new(raspberry.sim_object(), SimConfig::default(), 0);
    let grip = GripperCommand {
        aperture_mm: 17.0,
        force_limit_n: 0.2,
    };
    sim.command(grip)
        .expect("the simulator takes any command in range");
    sim
}

fn readings(c: &mut Criterion) {
    let mut group = c.benchmark_group("read_state");
    let mut alone = holding();
    group.bench_function("sim", |b| b.iter(|| black_box(alone.read_state())));

    // A loopback address of its own, so the bench never meets a real controller's ports.
    let host = std::net::IpAddr::from([127, 0, 77, 1]);
    let config = VirtualConfig {
        script_port: deligrasp_ur::script::SECONDARY_PORT,
        ..VirtualConfig::default()
    };
    let controller = VirtualController::serve((host, deligrasp_ur::rtde::PORT), config)
        .expect("loopback is free for the bench");
    let arm = UrLift::connect(host, &ArmConfig::default()).expect("the virtual arm is ready");
    let mut mounted = Mounted::new(holding(), arm);
    group.bench_function("sim on a UR arm streaming at 125 Hz", |b| {
        b.iter(|| black_box(mounted.read_state()))
    });
    group.finish();
    drop(mounted);
    drop(controller);
}

criterion_group!(benches, readings);
criterion_main!(benches);
