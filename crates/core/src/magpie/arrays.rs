//! Fixed-size arrays from TOML that refuse the wrong number of values. Serde's own
//! `[T; N]` reads the first N values and silently drops the rest, so `ids = [1, 2, 3]`
//! would read as `[1, 2]`.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// Exactly `N` values, else an error naming `field`.
fn exact<'de, D, T, const N: usize>(d: D, field: &str) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let values = Vec::<T>::deserialize(d)?;
    let len = values.len();
    values.try_into().map_err(|_| {
        D::Error::custom(format!(
            "invalid {field}: expected exactly {N} values, got {len}"
        ))
    })
}

/// `ids`: the two motors.
pub(super) fn ids<'de, D: Deserializer<'de>>(d: D) -> Result<[u8; 2], D::Error> {
    exact(d, "ids (the left and the right finger's motor)")
}

/// `linkage.fingers`: one entry per finger.
pub(super) fn fingers<'de, D, T>(d: D) -> Result<[T; 2], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(d, "linkage.fingers (one per finger)")
}

/// `force_curve.high`: the coefficients of L², L and 1.
pub(super) fn high<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    exact(d, "force_curve.high (the coefficients of L^2, L and 1)")
}

/// `force_curve.low`: the coefficients of L² and L.
pub(super) fn low<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    exact(d, "force_curve.low (the coefficients of L^2 and L)")
}

/// `finger_angle_limits_deg`: a (low, high) pair per finger.
pub(super) fn angle_limits<'de, D: Deserializer<'de>>(d: D) -> Result<[[f64; 2]; 2], D::Error> {
    let field = "finger_angle_limits_deg (a [low, high] pair per finger)";
    let pairs: [Vec<f64>; 2] = exact(d, field)?;
    let [left, right] = pairs.map(|pair| <[f64; 2]>::try_from(pair).map_err(|p| p.len()));
    match (left, right) {
        (Ok(left), Ok(right)) => Ok([left, right]),
        (Err(len), _) | (_, Err(len)) => Err(D::Error::custom(format!(
            "invalid {field}: expected exactly 2 values in each pair, got {len}"
        ))),
    }
}
