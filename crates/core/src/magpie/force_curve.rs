//! Force <-> servo load register, per finger, through the MAGPIE's fitted curve.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, InputError};

/// How far apart the two pieces of a [`ForceCurve`] may be at `switch_load`, N (the
/// MAGPIE's: 0.243 and 0.244 N against a stated 0.25 N).
pub const SWITCH_TOLERANCE_N: f64 = 0.05;

/// The fitted relation between an AX-12A load register value `L` (0..1023) and one
/// finger's force in N.
///
/// Above `switch_load` it is the quadratic `high[0] L² + high[1] L + high[2]`; below it
/// `low[0] L² + low[1] L`. The defaults are the MAGPIE's calibration.
///
/// ```
/// use deligrasp_core::magpie::ForceCurve;
/// let curve = ForceCurve::default();
/// assert_eq!(curve.load_for_force_n(1.0).round(), 122.0);
/// assert!((curve.force_n_for_load(122.0) - 1.0).abs() < 0.01);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceCurve {
    /// Coefficients (L², L, 1) of the curve at and above `switch_load`.
    #[serde(deserialize_with = "super::arrays::high")]
    pub high: [f64; 3],
    /// Coefficients (L², L) of the curve below `switch_load`.
    #[serde(deserialize_with = "super::arrays::low")]
    pub low: [f64; 2],
    /// Load register value where the two pieces meet.
    pub switch_load: f64,
    /// Force below which the inverse uses the low piece, N.
    pub switch_force_n: f64,
    /// Smallest force per finger the curve is used for, N.
    pub min_finger_force_n: f64,
}

impl Default for ForceCurve {
    fn default() -> Self {
        Self {
            high: [-1.889e-5, 0.038399, -3.4073],
            low: [-7e-7, 0.0025],
            switch_load: 100.0,
            switch_force_n: 0.25,
            min_finger_force_n: 0.15 / 2.0,
        }
    }
}

impl ForceCurve {
    /// One finger's force for a load register magnitude, N (never negative).
    pub fn force_n_for_load(&self, load: f64) -> f64 {
        let load = load.clamp(0.0, self.peak_load());
        let n = if load >= self.switch_load {
            (self.high[0] * load + self.high[1]) * load + self.high[2]
        } else {
            (self.low[0] * load + self.low[1]) * load
        };
        n.max(0.0)
    }

    /// The load register value (fractional) that corresponds to one finger's force.
    /// Forces beyond the curve's peak give the peak's load.
    pub fn load_for_force_n(&self, force_n: f64) -> f64 {
        if !force_n.is_finite() || force_n <= 0.0 {
            return 0.0;
        }
        let (a, b, c) = if force_n < self.switch_force_n {
            (self.low[0], self.low[1], -force_n)
        } else {
            (self.high[0], self.high[1], self.high[2] - force_n)
        };
        let load = if a == 0.0 {
            // A straight-line fit: no parabola to take a root of.
            -c / b
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc <= 0.0 {
                return self.peak_load();
            }
            // The smaller root: the rising side of a downward-opening parabola.
            (-b + disc.sqrt()) / (2.0 * a)
        };
        load.max(0.0).min(self.peak_load())
    }

    /// The load register value where the curve peaks (about 1016; 1023, the register's
    /// top, for a curve that does not bend over).
    pub fn peak_load(&self) -> f64 {
        if self.high[0] < 0.0 {
            // An unvalidated curve (NaN coefficients) must still give a usable bound.
            let peak = -self.high[1] / (2.0 * self.high[0]);
            if peak.is_nan() {
                0.0
            } else {
                peak.clamp(0.0, 1023.0)
            }
        } else {
            1023.0
        }
    }

    /// Checks the curve can be inverted: finite coefficients; force rising with load
    /// from zero through `switch_load` (where both pieces must give `switch_force_n`
    /// within [`SWITCH_TOLERANCE_N`]) and on to the peak. Names the field at fault
    /// (`force_curve.high`, ...).
    ///
    /// ```
    /// use deligrasp_core::magpie::ForceCurve;
    /// assert!(ForceCurve::default().validate().is_ok());
    /// let flipped = ForceCurve { high: [1.9e-5, -0.038, -3.4], ..ForceCurve::default() };
    /// assert_eq!(flipped.validate().unwrap_err().field, "force_curve.high");
    /// ```
    pub fn validate(&self) -> Result<(), InputError> {
        for (field, coefficients) in [
            ("force_curve.high", &self.high[..]),
            ("force_curve.low", &self.low[..]),
        ] {
            if let Some(&bad) = coefficients.iter().find(|c| !c.is_finite()) {
                return Err(InputError::new(field, bad, "finite coefficients"));
            }
        }
        check_range(
            "force_curve.switch_load",
            self.switch_load,
            0.0,
            true,
            1023.0,
            "",
        )?;
        let s = self.switch_load;
        let rising = "force rising with load up to switch_load (slope > 0)";
        if self.low[1] <= 0.0 {
            return Err(InputError::new("force_curve.low", self.low[1], rising));
        }
        for (field, slope) in [
            ("force_curve.low", 2.0 * self.low[0] * s + self.low[1]),
            ("force_curve.high", 2.0 * self.high[0] * s + self.high[1]),
        ] {
            if slope <= 0.0 {
                return Err(InputError::new(
                    field,
                    slope,
                    "force rising with load at switch_load (slope > 0)",
                ));
            }
        }
        let low_n = (self.low[0] * s + self.low[1]) * s;
        let high_n = (self.high[0] * s + self.high[1]) * s + self.high[2];
        for (field, at_switch_n) in [("force_curve.low", low_n), ("force_curve.high", high_n)] {
            if (at_switch_n - self.switch_force_n).abs() > SWITCH_TOLERANCE_N {
                return Err(InputError::new(
                    field,
                    at_switch_n,
                    format!(
                        "the force at switch_load within {SWITCH_TOLERANCE_N} N of \
                         switch_force_n, {} N",
                        self.switch_force_n
                    ),
                ));
            }
        }
        check_range(
            "force_curve.switch_force_n",
            self.switch_force_n,
            0.0,
            true,
            self.peak_force_n(),
            " N (below the curve's peak force)",
        )?;
        check_range(
            "force_curve.min_finger_force_n",
            self.min_finger_force_n,
            0.0,
            false,
            self.peak_force_n(),
            " N",
        )?;
        Ok(())
    }

    /// The largest force one finger can produce, N (about 16.1).
    pub fn peak_force_n(&self) -> f64 {
        self.force_n_for_load(self.peak_load())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_inverse_values() {
        let curve = ForceCurve::default();
        for (force_n, load) in [
            (0.15, 61.0),
            (1.0, 122.0),
            (2.0, 152.0),
            (4.0, 216.0),
            (8.0, 361.0),
            (16.0, 941.0),
        ] {
            assert_eq!(curve.load_for_force_n(force_n).round(), load, "{force_n} N");
        }
    }

    #[test]
    fn peak_is_about_16_1_n_near_1016() {
        let curve = ForceCurve::default();
        assert!((curve.peak_load() - 1016.4).abs() < 0.1);
        assert!((curve.peak_force_n() - 16.107).abs() < 0.01);
        assert_eq!(curve.load_for_force_n(20.0), curve.peak_load());
    }

    #[test]
    fn inverse_round_trips() {
        let curve = ForceCurve::default();
        for i in 1..160 {
            let f = i as f64 * 0.1;
            let back = curve.force_n_for_load(curve.load_for_force_n(f));
            assert!((back - f).abs() < 0.01, "{f} -> {back}");
        }
    }

    #[test]
    fn curves_that_cannot_be_inverted_are_named_and_do_not_panic() {
        let sign_typo = ForceCurve {
            high: [-1.9e-5, -0.038, -3.4],
            ..ForceCurve::default()
        };
        assert_eq!(sign_typo.validate().unwrap_err().field, "force_curve.high");
        // Unvalidated, it still reads without panicking.
        assert_eq!(sign_typo.peak_load(), 0.0);
        assert_eq!(sign_typo.load_for_force_n(1.0), 0.0);
        let nan = ForceCurve {
            low: [f64::NAN, 0.0025],
            ..ForceCurve::default()
        };
        assert_eq!(nan.validate().unwrap_err().field, "force_curve.low");
        // The low piece peaks at L = 62.5, before the switch at 100: forces between its
        // peak and the switch would have no load to map to.
        let early_peak = ForceCurve {
            low: [-2e-5, 0.0025],
            ..ForceCurve::default()
        };
        assert_eq!(early_peak.validate().unwrap_err().field, "force_curve.low");
        // Past the high piece's peak, force falls with load.
        let late_switch = ForceCurve {
            switch_load: 1020.0,
            ..ForceCurve::default()
        };
        assert_eq!(
            late_switch.validate().unwrap_err().field,
            "force_curve.high"
        );
        let off_switch = ForceCurve {
            switch_force_n: 0.5,
            ..ForceCurve::default()
        };
        assert_eq!(off_switch.validate().unwrap_err().field, "force_curve.low");
        let bad_switch = ForceCurve {
            switch_load: f64::NAN,
            ..ForceCurve::default()
        };
        assert_eq!(
            bad_switch.validate().unwrap_err().field,
            "force_curve.switch_load"
        );
    }

    #[test]
    fn a_straight_line_fit_inverts() {
        let line = ForceCurve {
            low: [0.0, 0.0025],
            ..ForceCurve::default()
        };
        assert!(line.validate().is_ok());
        let load = line.load_for_force_n(0.2);
        assert!((load - 80.0).abs() < 1e-9, "{load}");
        assert!((line.force_n_for_load(load) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_do_not_panic() {
        let curve = ForceCurve::default();
        assert_eq!(curve.load_for_force_n(f64::NAN), 0.0);
        assert_eq!(curve.load_for_force_n(-1.0), 0.0);
        assert_eq!(curve.force_n_for_load(-5.0), 0.0);
    }
}
