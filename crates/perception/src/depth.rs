//! Depth images to points: the pinhole camera model.

use serde::{Deserialize, Serialize};

use crate::error::{check_above, PerceptionError};

/// Pinhole intrinsics of a depth camera, in pixels (OpenCV convention: pixel `(u, v)` is
/// column `u`, row `v`, and its centre is at integer coordinates).
///
/// ```
/// use deligrasp_perception::Intrinsics;
/// let k = Intrinsics::new(600.0, 600.0, 320.0, 240.0);
/// assert!(k.validate().is_ok());
/// assert!(Intrinsics::new(f64::NAN, 600.0, 320.0, 240.0).validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length along image columns (x), pixels.
    pub fx: f64,
    /// Focal length along image rows (y), pixels.
    pub fy: f64,
    /// Principal point, column, pixels.
    pub cx: f64,
    /// Principal point, row, pixels.
    pub cy: f64,
}

impl Intrinsics {
    /// Intrinsics from focal lengths and principal point, pixels.
    pub const fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self { fx, fy, cx, cy }
    }

    /// Checks that the focal lengths are positive and every value finite.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        check_above("intrinsics.fx", self.fx, 0.0, true, " px")?;
        check_above("intrinsics.fy", self.fy, 0.0, true, " px")?;
        for (field, v) in [("intrinsics.cx", self.cx), ("intrinsics.cy", self.cy)] {
            if !v.is_finite() {
                return Err(PerceptionError::Invalid {
                    field,
                    value: v,
                    expected: "a finite number of pixels".into(),
                });
            }
        }
        Ok(())
    }

    /// The camera-frame point (metres) of pixel column `u`, row `v` at depth `z_m`.
    ///
    /// ```
    /// use deligrasp_perception::Intrinsics;
    /// let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0);
    /// assert_eq!(k.deproject(420.0, 240.0, 0.5), [0.1, 0.0, 0.5]);
    /// ```
    pub fn deproject(&self, u: f64, v: f64, z_m: f64) -> [f64; 3] {
        [
            (u - self.cx) * z_m / self.fx,
            (v - self.cy) * z_m / self.fy,
            z_m,
        ]
    }

    /// The pixel `(u, v)` a camera-frame point (metres, `z > 0`) projects to.
    pub fn project(&self, p: [f64; 3]) -> (f64, f64) {
        (
            self.fx * p[0] / p[2] + self.cx,
            self.fy * p[1] / p[2] + self.cy,
        )
    }
}

/// A depth image in metres, row-major (`height` rows of `width` pixels), borrowed.
/// A depth of `0` means "no reading" and is skipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthImage<'a> {
    /// `width * height` depths, metres, row-major.
    pub data: &'a [f64],
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl<'a> DepthImage<'a> {
    /// Wraps `data` (metres, row-major) after checking its length against `width * height`.
    ///
    /// ```
    /// use deligrasp_perception::DepthImage;
    /// assert!(DepthImage::new(&[0.5; 6], 3, 2).is_ok());
    /// let err = DepthImage::new(&[0.5; 5], 3, 2).unwrap_err();
    /// assert!(err.to_string().contains("depth"));
    /// ```
    pub fn new(data: &'a [f64], width: usize, height: usize) -> Result<Self, PerceptionError> {
        if width == 0 || height == 0 {
            return Err(PerceptionError::Empty {
                field: "depth",
                detail: format!("the image is empty ({height} x {width} pixels)"),
            });
        }
        if width.checked_mul(height) != Some(data.len()) {
            return Err(PerceptionError::Shape {
                field: "depth",
                // u128: the product that did not fit a usize must not overflow here.
                expected: format!(
                    "{} values ({height} x {width})",
                    width as u128 * height as u128
                ),
                found: format!("{} values", data.len()),
            });
        }
        Ok(Self {
            data,
            width,
            height,
        })
    }
}

/// The points (metres, camera frame: x right, y down, z forward) of every pixel with a
/// depth reading (`> 0`) that the optional `mask` (row-major, like `depth`) selects.
///
/// # Errors
/// [`PerceptionError`] naming `depth` (NaN, infinite or negative values; the message
/// says where), `mask` (a size other than the image's), `intrinsics.*`, or `depth`
/// again when no pixel has a reading.
///
/// ```
/// use deligrasp_perception::{points_from_depth, DepthImage, Intrinsics};
/// // 2 x 2 image, principal point at the top-left pixel.
/// let depth = [1.0, 1.0, 0.0, 2.0];
/// let k = Intrinsics::new(100.0, 100.0, 0.0, 0.0);
/// let pts = points_from_depth(&DepthImage::new(&depth, 2, 2).unwrap(), &k, None).unwrap();
/// assert_eq!(pts, vec![[0.0, 0.0, 1.0], [0.01, 0.0, 1.0], [0.02, 0.02, 2.0]]);
/// ```
pub fn points_from_depth(
    depth: &DepthImage<'_>,
    intrinsics: &Intrinsics,
    mask: Option<&[bool]>,
) -> Result<Vec<[f64; 3]>, PerceptionError> {
    intrinsics.validate()?;
    if let Some(m) = mask {
        if m.len() != depth.data.len() {
            return Err(PerceptionError::Shape {
                field: "mask",
                expected: format!(
                    "{} values ({} x {}, like depth)",
                    depth.data.len(),
                    depth.height,
                    depth.width
                ),
                found: format!("{} values", m.len()),
            });
        }
    }
    let mut points = Vec::new();
    for (row, line) in depth.data.chunks_exact(depth.width).enumerate() {
        for (col, &z) in line.iter().enumerate() {
            if !z.is_finite() {
                return Err(PerceptionError::NotFinite {
                    field: "depth",
                    at: format!("row {row}, column {col}"),
                    value: z,
                    hint: "; mark pixels without a reading with 0",
                });
            }
            if z < 0.0 {
                return Err(PerceptionError::Invalid {
                    field: "depth",
                    value: z,
                    expected: format!("a depth >= 0 m at row {row}, column {col} (0 = no reading)"),
                });
            }
            if z == 0.0 || mask.is_some_and(|m| !m[row * depth.width + col]) {
                continue;
            }
            points.push(intrinsics.deproject(col as f64, row as f64, z));
        }
    }
    if points.is_empty() {
        return Err(PerceptionError::Empty {
            field: "depth",
            detail: if mask.is_some() {
                "no pixel inside the mask has a depth reading (> 0)".into()
            } else {
                "no pixel has a depth reading (> 0)".into()
            },
        });
    }
    Ok(points)
}
