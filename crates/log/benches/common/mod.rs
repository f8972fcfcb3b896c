//! The gripper state both log benches record: sample-sized, varying a little per index.

use deligrasp_core::GripperState;

/// The `i`-th sample of a hold.
pub fn state(i: u64) -> GripperState {
    GripperState {
        t_s: i as f64 * 1e-3,
        aperture_mm: 20.0 - (i % 100) as f64 * 0.01,
        finger_force_n: [0.1, 0.1 + (i % 7) as f64 * 0.001],
        contact_force_n: 0.2,
        force_limit_n: 0.3,
        moving: i & 1 == 0,
    }
}
