//! What both log benches share: the gripper state they record (sample-sized, varying a
//! little per index) and how many interleaved rounds they time.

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

/// Rounds of an interleaved side-by-side timing: `full` for a measurement (`cargo bench`
/// passes `--bench`), one when the bench only checks that it works (`cargo test` runs it
/// with no arguments, `cargo bench -- --test` with `--test`).
pub fn rounds(full: u32) -> u32 {
    let has = |flag: &str| std::env::args().any(|a| a == flag);
    if !has("--bench") || has("--test") {
        1
    } else {
        full
    }
}
