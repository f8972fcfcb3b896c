//! The simulated object: what the simulator knows and the controller must not.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, InputError};

/// A simulated object held between two fingers: a linear spring with Coulomb friction.
///
/// ```
/// use deligrasp_core::sim::SimObject;
/// let ball = SimObject { name: "ball".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 500.0, friction_coefficient: 0.6, ..SimObject::PLAIN };
/// assert!(ball.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimObject {
    /// Name, for messages.
    pub name: String,
    /// Width across the closing axis, mm.
    pub width_mm: f64,
    /// True mass, g.
    pub mass_g: f64,
    /// True spring constant between the fingers (total force over total compression), N/m.
    #[serde(alias = "spring_constant_n_per_m")]
    // the old name: files written with it still load
    pub k_n_per_m: f64,
    /// True Coulomb friction coefficient between fingers and object.
    pub friction_coefficient: f64,
    /// Contact force beyond which the object counts as damaged, N (infinite: never).
    pub damage_force_n: f64,
    /// Width lost per mm the object slides down through the fingers (0 for a box,
    /// about 0.3 for a sphere held near its equator), mm/mm. Negative where the object
    /// widens above the grasp, as a cup does toward its rim: sliding down then squeezes
    /// it harder.
    pub taper: f64,
    /// How far the object can slide before it leaves the fingers, mm.
    pub grip_length_mm: f64,
    /// Share of the carried weight that reaches the servos' load sensing through the
    /// finger's lever arm (0: none).
    pub load_coupling: f64,
    /// Compression over which the object doubles its stiffness, mm (infinite: a linear
    /// spring). Real produce and packaging stiffen as they are squeezed:
    /// `F = k x (1 + x / stiffening_mm)`.
    #[serde(default = "linear")]
    pub stiffening_mm: f64,
}

fn linear() -> f64 {
    f64::INFINITY
}

impl SimObject {
    /// The base of an object to fill by name: never damaged, straight-sided, a linear
    /// spring, held over a 10 mm grip; no name, and every number the caller must give
    /// (width, mass, k, mu) NaN, which [`SimObject::validate`] refuses.
    ///
    /// ```
    /// use deligrasp_core::sim::SimObject;
    /// let cube = SimObject { name: "foam cube".into(), width_mm: 45.0, mass_g: 28.0,
    ///     k_n_per_m: 250.0, friction_coefficient: 0.6, ..SimObject::PLAIN };
    /// assert!(cube.validate().is_ok());
    /// assert!(SimObject { mass_g: f64::NAN, ..cube }.validate().is_err());
    /// ```
    pub const PLAIN: Self = Self {
        name: String::new(),
        width_mm: f64::NAN,
        mass_g: f64::NAN,
        k_n_per_m: f64::NAN,
        friction_coefficient: f64::NAN,
        damage_force_n: f64::INFINITY,
        taper: 0.0,
        grip_length_mm: 10.0,
        load_coupling: 0.0,
        stiffening_mm: f64::INFINITY,
    };

    /// Total contact force at a compression, N.
    ///
    /// ```
    /// use deligrasp_core::sim::SimObject;
    /// let mut o = SimObject { name: "o".to_string(), width_mm: 40.0, mass_g: 10.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN };
    /// assert!((o.force_for_compression_n(2.0) - 2.0).abs() < 1e-12);
    /// o.stiffening_mm = 2.0;
    /// assert!((o.force_for_compression_n(2.0) - 4.0).abs() < 1e-12);
    /// assert!((o.compression_for_force_mm(4.0) - 2.0).abs() < 1e-9);
    /// ```
    pub fn force_for_compression_n(&self, compression_mm: f64) -> f64 {
        let x = compression_mm.max(0.0);
        let stiffening = if self.stiffening_mm.is_finite() {
            x / self.stiffening_mm
        } else {
            0.0
        };
        self.k_n_per_m / 1000.0 * x * (1.0 + stiffening)
    }

    /// The compression at which the object pushes back with `force_n`, mm.
    pub fn compression_for_force_mm(&self, force_n: f64) -> f64 {
        let k_n_per_mm = self.k_n_per_m / 1000.0;
        let f = force_n.max(0.0);
        if !self.stiffening_mm.is_finite() {
            return f / k_n_per_mm;
        }
        // k (x + x² / s) = F, the positive root.
        let s = self.stiffening_mm;
        s / 2.0 * ((1.0 + 4.0 * f / (k_n_per_mm * s)).sqrt() - 1.0)
    }

    /// The compression at which the object balances a spring pressing on it from
    /// `depth_mm` of overlap: `F(x) = spring_n_per_mm (depth_mm - x)`, mm (0 when the
    /// overlap is none). A compliant servo acts as that spring between its goal and the
    /// object.
    ///
    /// ```
    /// use deligrasp_core::sim::SimObject;
    /// let o = SimObject { name: "box".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN }; // 1 N/mm
    /// // Two equal springs in series share the overlap.
    /// assert!((o.compression_against_spring_mm(1.0, 4.0) - 2.0).abs() < 1e-12);
    /// ```
    pub fn compression_against_spring_mm(&self, spring_n_per_mm: f64, depth_mm: f64) -> f64 {
        if depth_mm <= 0.0 || spring_n_per_mm <= 0.0 {
            return 0.0;
        }
        // (k / s) x² + (k + c) x - c D = 0, its positive root in the form that stays
        // accurate when the object is linear (s infinite).
        let k = self.k_n_per_m / 1000.0;
        let a = if self.stiffening_mm.is_finite() {
            k / self.stiffening_mm
        } else {
            0.0
        };
        let b = k + spring_n_per_mm;
        let cd = spring_n_per_mm * depth_mm;
        2.0 * cd / (b + (b * b + 4.0 * a * cd).sqrt())
    }

    /// Rejects objects that cannot exist, naming the field.
    pub fn validate(&self) -> Result<(), InputError> {
        check_range("width_mm", self.width_mm, 0.0, true, 1000.0, " mm")?;
        check_range("mass_g", self.mass_g, 0.0, true, 1e6, " g")?;
        check_range("k_n_per_m", self.k_n_per_m, 0.0, true, 1e7, " N/m")?;
        check_range(
            "friction_coefficient",
            self.friction_coefficient,
            0.0,
            true,
            10.0,
            "",
        )?;
        if self.damage_force_n.is_nan() || self.damage_force_n <= 0.0 {
            return Err(InputError::new(
                "damage_force_n",
                self.damage_force_n,
                "a positive force in N, or inf",
            ));
        }
        check_range("taper", self.taper, -1.0, false, 10.0, " mm/mm")?;
        check_range(
            "grip_length_mm",
            self.grip_length_mm,
            0.0,
            true,
            1000.0,
            " mm",
        )?;
        check_range("load_coupling", self.load_coupling, 0.0, false, 1.0, "")?;
        if self.stiffening_mm.is_nan() || self.stiffening_mm <= 0.0 {
            return Err(InputError::new(
                "stiffening_mm",
                self.stiffening_mm,
                "a positive compression in mm, or inf",
            ));
        }
        Ok(())
    }
}
