//! Depth frames from files: a 16-bit grayscale depth PNG as a RealSense (or any camera
//! that saves `z16` frames) writes it, in units of a depth scale (metres per unit; 0 =
//! no reading), the camera's intrinsics and depth scale from a TOML file, and an
//! optional 8-bit mask PNG of the object's pixels.
//!
//! The intrinsics file (pixels; OpenCV convention, as [`Intrinsics`]):
//!
//! ```toml
//! fx = 600.0
//! fy = 600.0
//! cx = 319.5
//! cy = 239.5
//! depth_scale_m = 0.001   # metres per depth unit [default 0.001, a RealSense D4xx's]
//! ```

use std::path::Path;

use serde::Deserialize;

use super::{file_error, read_capped};
use crate::depth::{points_from_depth, DepthImage, Intrinsics};
use crate::error::{check_above, PerceptionError};
use crate::segment::{segment_nearest, SegmentOptions};
use crate::synthetic::MAX_PIXELS;

/// The depth scale when the intrinsics file gives none, metres per unit (1 mm: a
/// RealSense D4xx's default).
pub const DEFAULT_DEPTH_SCALE_M: f64 = 0.001;

/// A depth camera as its intrinsics file describes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Pinhole intrinsics, pixels.
    pub intrinsics: Intrinsics,
    /// Metres per unit of its depth images.
    pub depth_scale_m: f64,
}

/// The intrinsics file, as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    depth_scale_m: Option<f64>,
}

/// The camera of an intrinsics TOML file (`fx`, `fy`, `cx`, `cy` in pixels;
/// `depth_scale_m`, metres per depth unit, default [`DEFAULT_DEPTH_SCALE_M`]).
///
/// # Errors
/// [`PerceptionError::File`] naming the file: unreadable, not TOML, a key missing or
/// unknown, or a value out of range (a focal length <= 0, a depth scale <= 0, NaN).
pub fn read_camera(path: &Path) -> Result<Camera, PerceptionError> {
    let bytes = read_capped(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| file_error(path, "is not text"))?;
    let file: CameraFile = toml::from_str(text)
        .map_err(|e| file_error(path, format!("not an intrinsics file: {}", e.message())))?;
    let camera = Camera {
        intrinsics: Intrinsics::new(file.fx, file.fy, file.cx, file.cy),
        depth_scale_m: file.depth_scale_m.unwrap_or(DEFAULT_DEPTH_SCALE_M),
    };
    let checked = camera.intrinsics.validate().and_then(|()| {
        check_above(
            "depth_scale_m",
            camera.depth_scale_m,
            0.0,
            true,
            " m per unit",
        )
    });
    checked.map_err(|e| file_error(path, e.to_string()))?;
    Ok(camera)
}

/// A depth image read from a file, metres, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthFrame {
    /// `width * height` depths, metres (0 = no reading).
    pub depth_m: Vec<f64>,
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

/// A decoded PNG: its samples (big-endian for 16 bits), size and format.
struct Png {
    data: Vec<u8>,
    width: usize,
    height: usize,
    color: png::ColorType,
    bits: png::BitDepth,
}

fn decode(path: &Path, expand: bool) -> Result<Png, PerceptionError> {
    let bytes = read_capped(path)?;
    // The decoder may allocate what 16-bit RGBA of the largest image takes, no more.
    let limits = png::Limits {
        bytes: MAX_PIXELS * 8,
    };
    let mut decoder = png::Decoder::new_with_limits(std::io::Cursor::new(&bytes), limits);
    decoder.set_transformations(if expand {
        png::Transformations::EXPAND
    } else {
        png::Transformations::IDENTITY
    });
    let bad = |e: png::DecodingError| {
        let what = match e {
            png::DecodingError::IoError(_) => "truncated",
            _ => "not a PNG the reader can decode",
        };
        file_error(path, format!("{what}: {e}"))
    };
    let mut reader = decoder.read_info().map_err(bad)?;
    let (w, h) = reader.info().size();
    let (width, height) = (w as usize, h as usize);
    // Checked before the image buffer is sized from the header's size.
    if width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(file_error(
            path,
            format!("{width} x {height} pixels: more than the {MAX_PIXELS} an image may have"),
        ));
    }
    let (color, bits) = reader.output_color_type();
    let mut data = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut data).map_err(bad)?;
    Ok(Png {
        data,
        width,
        height,
        color,
        bits,
    })
}

/// The depth image (metres) of a 16-bit grayscale PNG whose values are units of
/// `depth_scale_m` (0 = no reading).
///
/// # Errors
/// [`PerceptionError::File`] naming the file: unreadable, truncated or not a PNG, not
/// 16-bit grayscale, or larger than [`MAX_PIXELS`].
pub fn read_depth_png(path: &Path, depth_scale_m: f64) -> Result<DepthFrame, PerceptionError> {
    let png = decode(path, false)?;
    if (png.color, png.bits) != (png::ColorType::Grayscale, png::BitDepth::Sixteen) {
        return Err(file_error(
            path,
            format!(
                "a {:?} {}-bit PNG; a depth image is 16-bit grayscale (z16)",
                png.color, png.bits as u8
            ),
        ));
    }
    let depth_m = png
        .data
        .chunks_exact(2)
        .map(|b| f64::from(u16::from_be_bytes([b[0], b[1]])) * depth_scale_m)
        .collect();
    Ok(DepthFrame {
        depth_m,
        width: png.width,
        height: png.height,
    })
}

/// The mask (row-major, `true` = object) of an 8-bit grayscale PNG (palette and 1, 2
/// or 4-bit grayscale are expanded to it) that must be `width x height` pixels, like the
/// depth image; non-zero is the object.
///
/// # Errors
/// [`PerceptionError::File`] naming the file: unreadable, truncated or not a PNG, not
/// grayscale, or another size than the depth image's.
pub fn read_mask_png(
    path: &Path,
    width: usize,
    height: usize,
) -> Result<Vec<bool>, PerceptionError> {
    let png = decode(path, true)?;
    if (png.color, png.bits) != (png::ColorType::Grayscale, png::BitDepth::Eight) {
        return Err(file_error(
            path,
            format!(
                "a {:?} {}-bit PNG; a mask is 8-bit grayscale (non-zero = object)",
                png.color, png.bits as u8
            ),
        ));
    }
    if (png.width, png.height) != (width, height) {
        return Err(file_error(
            path,
            format!(
                "{} x {} pixels; the mask must be {width} x {height} like the depth image",
                png.width, png.height
            ),
        ));
    }
    Ok(png.data.iter().map(|&v| v != 0).collect())
}

/// The object's points (metres, camera frame) of a depth PNG, its camera's intrinsics
/// file and an optional mask PNG; without a mask, the object is found by
/// [`segment_nearest`] with its defaults.
///
/// # Errors
/// [`PerceptionError::File`] naming the file that is wrong (the depth image also when
/// no pixel of the object has a reading).
pub(crate) fn points_from_files(
    depth: &Path,
    intrinsics: &Path,
    mask: Option<&Path>,
) -> Result<Vec<[f64; 3]>, PerceptionError> {
    let camera = read_camera(intrinsics)?;
    let frame = read_depth_png(depth, camera.depth_scale_m)?;
    let in_depth = |e: PerceptionError| file_error(depth, e.to_string());
    let image = DepthImage::new(&frame.depth_m, frame.width, frame.height).map_err(in_depth)?;
    let mask = match mask {
        Some(m) => read_mask_png(m, frame.width, frame.height)?,
        None => segment_nearest(&image, &camera.intrinsics, &SegmentOptions::default())
            .map_err(in_depth)?,
    };
    points_from_depth(&image, &camera.intrinsics, Some(&mask)).map_err(in_depth)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::super::test_files::write;
    use super::super::ObjectFiles;
    use super::*;
    use crate::{grasp_from_points, GraspOptions, Shape, SyntheticScene};

    /// A PNG of `data` (row-major samples; 16-bit ones big-endian).
    pub(crate) fn png_bytes(
        width: u32,
        height: u32,
        color: png::ColorType,
        bits: png::BitDepth,
        data: &[u8],
    ) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, width, height);
        e.set_color(color);
        e.set_depth(bits);
        e.write_header().unwrap().write_image_data(data).unwrap();
        out
    }

    /// A box of 30 x 50 x 20 mm rendered at 320 x 240 as a z16 PNG in 0.1 mm units, its
    /// mask PNG and intrinsics TOML, in `dir`.
    fn box_frame(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf) {
        let mut scene = SyntheticScene::new(Shape::Box {
            size_m: [0.03, 0.05, 0.02],
        })
        .with_yaw(0.5);
        scene.intrinsics = Intrinsics::new(300.0, 300.0, 159.5, 119.5);
        (scene.width, scene.height) = (320, 240);
        let view = scene.render().unwrap();
        let z16: Vec<u8> = view
            .depth
            .iter()
            .flat_map(|z| ((z / 1e-4).round() as u16).to_be_bytes())
            .collect();
        let mask: Vec<u8> = view.mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
        let (depth, mask_path, k) = (dir.join("d.png"), dir.join("m.png"), dir.join("k.toml"));
        let gray = png::ColorType::Grayscale;
        std::fs::write(
            &depth,
            png_bytes(320, 240, gray, png::BitDepth::Sixteen, &z16),
        )
        .unwrap();
        std::fs::write(
            &mask_path,
            png_bytes(320, 240, gray, png::BitDepth::Eight, &mask),
        )
        .unwrap();
        std::fs::write(
            &k,
            "fx = 300.0\nfy = 300.0\ncx = 159.5\ncy = 119.5\ndepth_scale_m = 0.0001\n",
        )
        .unwrap();
        (depth, mask_path, k)
    }

    #[test]
    fn a_depth_frame_with_or_without_a_mask_measures_the_box() {
        let dir = tempfile::tempdir().unwrap();
        let (depth, mask, intrinsics) = box_frame(dir.path());
        for mask in [Some(mask), None] {
            let files = ObjectFiles::Depth {
                depth: depth.clone(),
                intrinsics: intrinsics.clone(),
                mask: mask.clone(),
            };
            let points = files.read().unwrap();
            let t = grasp_from_points(&points, &GraspOptions::default()).unwrap();
            assert!((t.width_mm - 30.0).abs() < 1.5, "{mask:?}: {}", t.width_mm);
        }
    }

    #[test]
    fn the_depth_scale_defaults_to_a_millimetre() {
        let (_d, path) = write("k.toml", b"fx = 1.0\nfy = 2.0\ncx = 3.0\ncy = 4.0\n");
        let camera = read_camera(&path).unwrap();
        assert_eq!(camera.intrinsics, Intrinsics::new(1.0, 2.0, 3.0, 4.0));
        assert_eq!(camera.depth_scale_m, 0.001);
        let gray = png::ColorType::Grayscale;
        let (_d, path) = write(
            "d.png",
            &png_bytes(2, 1, gray, png::BitDepth::Sixteen, &[0, 0, 1, 0]),
        );
        assert_eq!(
            read_depth_png(&path, 0.001).unwrap().depth_m,
            vec![0.0, 0.256]
        );
    }

    #[test]
    fn bad_intrinsics_files_are_named() {
        let cases: [(&[u8], &str); 5] = [
            (
                b"fx = 1.0\nfy = 2.0\ncx = 3.0\n",
                "not an intrinsics file: missing field `cy`",
            ),
            (
                b"fx = 1.0\nfy = 2.0\ncx = 3.0\ncy = 4.0\nfz = 1\n",
                "not an intrinsics file: unknown field `fz`",
            ),
            (
                b"fx = -1.0\nfy = 2.0\ncx = 3.0\ncy = 4.0\n",
                "intrinsics.fx: invalid value -1 (expected a finite number > 0 px)",
            ),
            (
                b"fx = 1.0\nfy = 2.0\ncx = 3.0\ncy = 4.0\ndepth_scale_m = 0.0\n",
                "depth_scale_m: invalid value 0 (expected a finite number > 0 m per unit)",
            ),
            (
                b"fx = 1.0\nfy = 2.0\ncx = nan\ncy = 4.0\n",
                "intrinsics.cx: invalid value NaN (expected a finite number of pixels)",
            ),
        ];
        for (text, want) in cases {
            let (_d, path) = write("k.toml", text);
            let e = read_camera(&path).unwrap_err().to_string();
            assert!(e.starts_with(&path.display().to_string()), "{e}");
            assert!(e.contains(want), "{e} / {want}");
        }
    }

    #[test]
    fn bad_depth_and_mask_pngs_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let (depth, mask, k) = box_frame(dir.path());
        let read = |depth: &Path, mask: Option<&Path>| {
            points_from_files(depth, &k, mask).unwrap_err().to_string()
        };
        let path = |p: &Path| p.display().to_string();
        // Missing.
        let e = read(&dir.path().join("none.png"), None);
        assert!(
            e.starts_with(&format!(
                "{}: cannot be read",
                path(&dir.path().join("none.png"))
            )),
            "{e}"
        );
        // Truncated.
        let bytes = std::fs::read(&depth).unwrap();
        let cut = dir.path().join("cut.png");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = read(&cut, None);
        assert!(
            e.starts_with(&format!("{}: truncated: ", path(&cut))),
            "{e}"
        );
        // Not a PNG.
        std::fs::write(&cut, b"P5\n2 2\n255\n").unwrap();
        let e = read(&cut, None);
        assert!(
            e.starts_with(&format!("{}: not a PNG the reader can decode", path(&cut))),
            "{e}"
        );
        // An 8-bit image as depth, a 16-bit one as mask.
        let e = read(&mask, None);
        assert!(
            e.ends_with("a Grayscale 8-bit PNG; a depth image is 16-bit grayscale (z16)"),
            "{e}"
        );
        let e = read(&depth, Some(&depth));
        assert!(
            e.ends_with("a Grayscale 16-bit PNG; a mask is 8-bit grayscale (non-zero = object)"),
            "{e}"
        );
        // A mask of another size.
        let small = dir.path().join("small.png");
        let gray = png::ColorType::Grayscale;
        std::fs::write(
            &small,
            png_bytes(4, 3, gray, png::BitDepth::Eight, &[1; 12]),
        )
        .unwrap();
        let e = read(&depth, Some(&small));
        assert_eq!(
            e,
            format!(
                "{}: 4 x 3 pixels; the mask must be 320 x 240 like the depth image",
                path(&small)
            )
        );
        // A mask over pixels without readings: no points left.
        let empty = dir.path().join("empty.png");
        std::fs::write(
            &empty,
            png_bytes(320, 240, gray, png::BitDepth::Eight, &[0; 320 * 240]),
        )
        .unwrap();
        let e = read(&depth, Some(&empty));
        assert_eq!(
            e,
            format!(
                "{}: depth: no pixel inside the mask has a depth reading (> 0)",
                path(&depth)
            )
        );
        // Nothing but table, no mask.
        let flat = dir.path().join("flat.png");
        let z16: Vec<u8> = [2500u16; 320 * 240]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        std::fs::write(
            &flat,
            png_bytes(320, 240, gray, png::BitDepth::Sixteen, &z16),
        )
        .unwrap();
        let e = read(&flat, None);
        assert!(
            e.starts_with(&format!(
                "{}: depth: nothing stands out of the table plane",
                path(&flat)
            )),
            "{e}"
        );
    }
}
