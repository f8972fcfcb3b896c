//! Grasp an object the catalog does not know, through the library API.
//!
//! A soft foam cube: we state our own estimates, simulate a cube that is a little heavier
//! and slipperier than we think, and let the adaptive controller measure its stiffness.
//!
//! Run with `cargo run --example custom_object`.

use deligrasp_core::controller::{run_adaptive, ControllerConfig};
use deligrasp_core::params::{Estimates, GraspParams, PlanConstants};
use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
use deligrasp_core::GripperLimits;
use deligrasp_runtime::config::Config;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let config = Config::default();
    let limits: GripperLimits = config.gripper;

    // What we believe: 30 g, mu 0.6, 300 N/m, 45 mm wide, close in 1 mm steps.
    let estimates = Estimates {
        mass_g: 30.0,
        friction_coefficient: 0.6,
        k_n_per_m: 300.0,
        width_mm: 45.0,
        dx_mm: 1.0,
        ..Estimates::PICK
    };
    let params = GraspParams::from_estimates(&estimates, &limits, &PlanConstants::default())?;
    println!(
        "plan: F_min {:.3} N, dF {:.3} N, start at {:.1} mm, feasible: {}",
        params.target_force_n, params.df_n, params.start_aperture_mm, params.feasible
    );

    // What is true: 28 g, mu 0.6, 250 N/m, crushed past 3 N.
    let mut cube = SimObject {
        name: "foam cube".to_string(),
        width_mm: 45.0,
        mass_g: 28.0,
        k_n_per_m: 250.0,
        friction_coefficient: 0.6,
        ..SimObject::PLAIN
    };
    cube.damage_force_n = 3.0;
    let mut gripper = SimGripper::new(cube, SimConfig::default(), 42);

    let report = run_adaptive(&mut gripper, &params, &ControllerConfig::default())?;
    println!(
        "outcome: {} after {} steps, {:.2} s; final aperture {:.1} mm, contact {:.3} N",
        report.outcome.name(),
        report.steps.len(),
        report.timings.total_s,
        report.final_aperture_mm,
        report.contact_force_n
    );
    if let Some(k) = report.measured_k_n_per_m() {
        println!("measured stiffness: {k:.0} N/m (estimated 300, true 250)");
    }
    if !report.outcome.is_success() {
        return Err(format!("the cube was not held: {:?}", report.outcome).into());
    }
    Ok(())
}
