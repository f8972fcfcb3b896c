//! The grasp force model of the paper ("Grasp Force Modeling"): Coulomb friction between
//! two fingers and an object of mass `m` under gravity and lift acceleration.

/// Standard gravity as the paper uses it, in m/s².
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Minimum total grip force that keeps an object from slipping, in N:
/// `F_min = m (g + a_lift) / mu`.
///
/// `mass_g` in grams, `lift_accel_m_per_s2` the upward acceleration of the gripper
/// (0 at rest), `mu` the Coulomb friction coefficient between fingers and object.
///
/// ```
/// use deligrasp_core::physics::f_min_n;
/// // The paper's paper airplane: 5 g, mu 0.5 -> 0.098 N.
/// assert!((f_min_n(5.0, 0.5, 0.0) - 0.0981).abs() < 1e-9);
/// ```
pub fn f_min_n(mass_g: f64, mu: f64, lift_accel_m_per_s2: f64) -> f64 {
    mass_g / 1000.0 * (GRAVITY_M_PER_S2 + lift_accel_m_per_s2) / mu
}

/// The grip force at which an object is already slipping downwards with
/// `slip_accel_m_per_s2`, in N: `m (g - a_slip) / mu`.
///
/// ```
/// use deligrasp_core::physics::{f_min_n, slipping_force_n};
/// assert!(slipping_force_n(100.0, 0.5, 1.0) < f_min_n(100.0, 0.5, 0.0));
/// ```
pub fn slipping_force_n(mass_g: f64, mu: f64, slip_accel_m_per_s2: f64) -> f64 {
    mass_g / 1000.0 * (GRAVITY_M_PER_S2 - slip_accel_m_per_s2) / mu
}

/// The controller's force increment per closing step, in N, before any floor:
/// `c * k * dx` with `k` in N/m and `dx` in mm (converted to metres here).
///
/// ```
/// use deligrasp_core::physics::df_n;
/// // k = 1000 N/m, dx = 2 mm, c = 0.1 -> 0.2 N.
/// assert!((df_n(0.1, 1000.0, 2.0) - 0.2).abs() < 1e-12);
/// ```
pub fn df_n(damping: f64, k_n_per_m: f64, dx_mm: f64) -> f64 {
    damping * k_n_per_m * dx_mm / 1000.0
}

/// Weight of an object in N.
pub fn weight_n(mass_g: f64) -> f64 {
    mass_g / 1000.0 * GRAVITY_M_PER_S2
}
