//! Point clouds and depth frames read from files, so that real camera data reaches the
//! grasp without Python: PLY ([`ply`]), PCD ([`pcd`]) and NumPy `.npy` ([`npy`]) point
//! clouds, and 16-bit depth PNGs with their camera's intrinsics and an optional object
//! mask ([`depth_png`]). [`ObjectFiles`] is what a front end was given; [`ObjectFiles::read`]
//! gives the object's points, metres, camera frame.
//!
//! The readers are small parsers of their own rather than `ply-rs`, `pcd-rs` or `npyz`:
//! those size their buffers from the lengths a header declares (`npyz` collects by the
//! declared shape, `pcd-rs` allocates the declared compressed size) and report errors
//! without the row, and `ply-rs` is no longer maintained. Here no declared length is
//! trusted: a file is read whole within [`MAX_FILE_BYTES`], every buffer grows only with
//! the data actually present, and a file with less data than its header declares is
//! refused as truncated. Every error is a [`PerceptionError::File`] that starts with the
//! file's path and says what is wrong and where.
//!
//! ```
//! use deligrasp_perception::files::ObjectFiles;
//! let dir = std::env::temp_dir().join(format!("deligrasp-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("three.ply");
//! std::fs::write(&path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
//!     property float y\nproperty float z\nend_header\n0 0 0.3\n0.02 0 0.3\n0 0.05 0.3\n").unwrap();
//! let points = ObjectFiles::Points(path.clone()).read().unwrap();
//! assert_eq!(points, vec![[0.0, 0.0, 0.3], [0.02, 0.0, 0.3], [0.0, 0.05, 0.3]]);
//! let err = ObjectFiles::Points(dir.join("missing.ply")).read().unwrap_err();
//! assert!(err.to_string().contains("missing.ply: cannot be read"));
//! ```

pub mod depth_png;
pub mod npy;
pub mod pcd;
pub mod ply;

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::PerceptionError;

pub use depth_png::{read_camera, read_depth_png, read_mask_png, Camera, DepthFrame};

/// The largest file a reader takes, bytes (256 MiB: a binary cloud of about 10 million
/// float points). Larger files are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// The files a grasp perceives its object from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ObjectFiles {
    /// A point cloud, metres, camera frame; its format from its extension: `.ply`,
    /// `.pcd` or `.npy`.
    Points(PathBuf),
    /// A 16-bit depth PNG and its camera.
    Depth {
        /// The depth image: 16-bit grayscale PNG, in units of the camera's
        /// `depth_scale_m` (0 = no reading).
        depth: PathBuf,
        /// The camera's intrinsics and depth scale, TOML ([`read_camera`]).
        intrinsics: PathBuf,
        /// The object's pixels: an 8-bit grayscale PNG the depth image's size, non-zero
        /// = object. Without it the object is found by [`crate::segment_nearest`]
        /// (the table plane removed, the cluster nearest the image centre kept).
        mask: Option<PathBuf>,
    },
}

impl ObjectFiles {
    /// The object's points, metres, camera frame (x right, y down, z forward).
    ///
    /// # Errors
    /// [`PerceptionError::File`] naming the file: missing or unreadable, unknown
    /// extension, truncated, wrong shape or format, NaN or infinite values (with the
    /// row), or fewer than [`crate::MIN_POINTS`] points left.
    pub fn read(&self) -> Result<Vec<[f64; 3]>, PerceptionError> {
        let (points, path) = match self {
            Self::Points(path) => (read_points(path)?, path),
            Self::Depth {
                depth,
                intrinsics,
                mask,
            } => (
                depth_png::points_from_files(depth, intrinsics, mask.as_deref())?,
                depth,
            ),
        };
        if points.len() < crate::MIN_POINTS {
            return Err(file_error(
                path,
                format!(
                    "{} point(s) left, fewer than the {} a grasp needs",
                    points.len(),
                    crate::MIN_POINTS
                ),
            ));
        }
        Ok(points)
    }
}

/// A format's reader: the points of a file's bytes, or what is wrong with them.
type Parser = fn(&[u8]) -> Result<Vec<[f64; 3]>, String>;

/// The points (metres) of a `.ply`, `.pcd` or `.npy` file, by its extension (any case).
///
/// # Errors
/// As [`ObjectFiles::read`]; an extension other than those three is refused by name.
pub fn read_points(path: &Path) -> Result<Vec<[f64; 3]>, PerceptionError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let read: Parser = match ext.as_deref() {
        Some("ply") => ply::parse,
        Some("pcd") => pcd::parse,
        Some("npy") => npy::parse,
        _ => {
            return Err(file_error(
                path,
                "unknown point-cloud format: expected a .ply, .pcd or .npy file",
            ))
        }
    };
    let bytes = read_capped(path)?;
    let points = read(&bytes).map_err(|detail| file_error(path, detail))?;
    if points.is_empty() {
        return Err(file_error(path, "holds no points"));
    }
    Ok(points)
}

/// A [`PerceptionError::File`] for `path`.
pub(crate) fn file_error(path: &Path, detail: impl Into<String>) -> PerceptionError {
    PerceptionError::File {
        path: path.display().to_string(),
        detail: detail.into(),
    }
}

/// The whole file, refused past [`MAX_FILE_BYTES`] (checked on the size it has and on
/// what is read, so a file that grows while read is still bounded).
pub(crate) fn read_capped(path: &Path) -> Result<Vec<u8>, PerceptionError> {
    let unreadable = |e: std::io::Error| file_error(path, format!("cannot be read: {e}"));
    let file = std::fs::File::open(path).map_err(unreadable)?;
    let meta = file.metadata().map_err(unreadable)?;
    if meta.is_dir() {
        return Err(file_error(path, "cannot be read: it is a directory"));
    }
    let too_large = || {
        file_error(
            path,
            format!("larger than the {} MiB a file may be", MAX_FILE_BYTES >> 20),
        )
    };
    if meta.len() > MAX_FILE_BYTES {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(unreadable)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(too_large());
    }
    Ok(bytes)
}

/// A scalar type of a binary point record (PLY's and PCD's both).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    /// Bytes per value.
    pub(crate) fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// Its name as a C-like type (`uint8`, `float32`), for messages.
    pub(crate) fn c_name(self) -> &'static str {
        match self {
            Self::I8 => "int8",
            Self::U8 => "uint8",
            Self::I16 => "int16",
            Self::U16 => "uint16",
            Self::I32 => "int32",
            Self::U32 => "uint32",
            Self::F32 => "float32",
            Self::F64 => "float64",
        }
    }

    pub(crate) fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }

    /// The value at the start of `b` (at least [`Scalar::size`] bytes), widened to f64.
    pub(crate) fn read(self, b: &[u8], big_endian: bool) -> f64 {
        fn take<const N: usize>(b: &[u8], big_endian: bool) -> [u8; N] {
            let mut a = [0u8; N];
            a.copy_from_slice(&b[..N]);
            if big_endian {
                a.reverse();
            }
            a
        }
        match self {
            Self::I8 => f64::from(b[0] as i8),
            Self::U8 => f64::from(b[0]),
            Self::I16 => f64::from(i16::from_le_bytes(take(b, big_endian))),
            Self::U16 => f64::from(u16::from_le_bytes(take(b, big_endian))),
            Self::I32 => f64::from(i32::from_le_bytes(take(b, big_endian))),
            Self::U32 => f64::from(u32::from_le_bytes(take(b, big_endian))),
            Self::F32 => f64::from(f32::from_le_bytes(take(b, big_endian))),
            Self::F64 => f64::from_le_bytes(take(b, big_endian)),
        }
    }
}

/// `p` when its three coordinates are finite, else the row's error (`row` counts from 0,
/// as the array's index; `line`, from 1, where the format is text).
pub(crate) fn finite(p: [f64; 3], row: u64, line: Option<usize>) -> Result<[f64; 3], String> {
    match p.iter().position(|v| !v.is_finite()) {
        None => Ok(p),
        Some(axis) => Err(format!(
            "row {row}{}: {} is {}, not a finite number (remove the row, or mark no reading \
             another way)",
            line.map_or(String::new(), |l| format!(" (line {l})")),
            ["x", "y", "z"][axis],
            p[axis]
        )),
    }
}

/// The header of a text-headed format (PLY, PCD): its lines up to and including the
/// line `end` ends with (`end_header`, `DATA ...`), and the byte offset of the data after it.
/// `is_end` gets each trimmed line.
pub(crate) fn header_lines(
    bytes: &[u8],
    is_end: impl Fn(&str) -> bool,
    end_name: &str,
) -> Result<(Vec<String>, usize), String> {
    let mut lines = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let len = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len() - at, |n| n + 1);
        let raw = &bytes[at..at + len];
        let line = std::str::from_utf8(raw)
            .map_err(|_| format!("header line {} is not text", lines.len() + 1))?
            .trim()
            .to_string();
        at += len;
        let end = is_end(&line);
        lines.push(line);
        if end {
            return Ok((lines, at));
        }
    }
    Err(format!(
        "truncated: the header ends without its `{end_name}` line"
    ))
}

/// The lines of a text body, with their 1-based line numbers in the whole file
/// (`first_line` is the body's first), blank lines skipped.
pub(crate) fn body_lines(body: &[u8], first_line: usize) -> Result<Vec<(usize, &str)>, String> {
    let text = std::str::from_utf8(body).map_err(|e| {
        let line = first_line
            + body[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
        format!("line {line} is not text")
    })?;
    Ok(text
        .lines()
        .enumerate()
        .map(|(i, l)| (first_line + i, l.trim()))
        .filter(|(_, l)| !l.is_empty())
        .collect())
}

/// A number of an ASCII body.
pub(crate) fn number(token: &str, line: usize) -> Result<f64, String> {
    token
        .parse::<f64>()
        .map_err(|_| format!("line {line}: {token:?} is not a number"))
}

#[cfg(test)]
pub(crate) mod test_files {
    //! Files the readers' tests write.

    use std::path::PathBuf;

    /// Writes `bytes` to `name` in a new temporary directory (kept alive by the guard).
    pub(crate) fn write(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        (dir, path)
    }

    /// The message of reading `name` holding `bytes` as a point cloud.
    pub(crate) fn error_of(name: &str, bytes: &[u8]) -> String {
        let (_dir, path) = write(name, bytes);
        let e = super::read_points(&path).unwrap_err().to_string();
        assert!(e.starts_with(&path.display().to_string()), "{e}");
        e
    }

    /// Three points of a 20 x 50 mm triangle 0.3 m away, and their PLY/PCD text rows.
    pub(crate) const POINTS: [[f64; 3]; 3] = [[0.0, 0.0, 0.3], [0.02, 0.0, 0.3], [0.0, 0.05, 0.25]];
}

#[cfg(test)]
mod tests {
    use super::test_files::{error_of, write};
    use super::*;

    #[test]
    fn a_missing_file_is_named() {
        let e = read_points(Path::new("/nonexistent/cloud.ply")).unwrap_err();
        assert_eq!(e.field(), "file");
        let e = e.to_string();
        assert!(
            e.starts_with("/nonexistent/cloud.ply: cannot be read: "),
            "{e}"
        );
    }

    #[test]
    fn a_directory_is_not_a_cloud() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.ply");
        std::fs::create_dir(&path).unwrap();
        let e = read_points(&path).unwrap_err().to_string();
        assert!(e.ends_with("cannot be read: it is a directory"), "{e}");
    }

    #[test]
    fn an_unknown_extension_is_refused_by_name() {
        for name in ["cloud.xyz", "cloud"] {
            let e = error_of(name, b"0 0 0\n");
            assert!(
                e.ends_with("unknown point-cloud format: expected a .ply, .pcd or .npy file"),
                "{e}"
            );
        }
    }

    #[test]
    fn too_few_points_for_a_grasp_name_the_file() {
        let (_dir, path) = write(
            "two.ply",
            b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
              property float z\nend_header\n0 0 1\n1 0 1\n",
        );
        let e = ObjectFiles::Points(path.clone())
            .read()
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!(
                "{}: 2 point(s) left, fewer than the 3 a grasp needs",
                path.display()
            )
        );
    }

    #[test]
    fn scalars_read_both_byte_orders() {
        assert_eq!(Scalar::F32.read(&1.5f32.to_be_bytes(), true), 1.5);
        assert_eq!(Scalar::F64.read(&(-2.25f64).to_le_bytes(), false), -2.25);
        assert_eq!(Scalar::I16.read(&(-3i16).to_be_bytes(), true), -3.0);
        assert_eq!(Scalar::U32.read(&7u32.to_le_bytes(), false), 7.0);
        assert_eq!(Scalar::I8.read(&[0xff], false), -1.0);
    }
}
