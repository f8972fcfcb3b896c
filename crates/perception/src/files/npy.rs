//! NumPy `.npy` arrays (format versions 1, 2 and 3, as `np.save` writes them): an
//! `(N, 3)` array of x, y, z in metres, `float32` or `float64` of either byte order, in
//! C order. Other shapes, dtypes and Fortran order are refused by name.

use super::{finite, Scalar};

const MAGIC: &[u8] = b"\x93NUMPY";

/// A value of the header's Python dict literal.
#[derive(Debug, PartialEq)]
enum Value {
    Str(String),
    Bool(bool),
    Tuple(Vec<u64>),
}

/// Parses the header dict (`{'descr': '<f8', 'fortran_order': False, 'shape': (5, 3), }`).
fn dict(text: &str) -> Result<Vec<(String, Value)>, String> {
    let bad = || format!("the header {:?} is not a dict numpy writes", text.trim());
    let mut s = text.trim().strip_prefix('{').ok_or_else(bad)?.trim_start();
    let mut out = Vec::new();
    let string = |s: &str| -> Option<(String, usize)> {
        let q = s.chars().next().filter(|c| *c == '\'' || *c == '"')?;
        let end = s[1..].find(q)?;
        Some((s[1..1 + end].to_string(), end + 2))
    };
    loop {
        if let Some(rest) = s.strip_prefix('}') {
            return if rest.trim().is_empty() {
                Ok(out)
            } else {
                Err(bad())
            };
        }
        let (key, n) = string(s).ok_or_else(bad)?;
        s = s[n..]
            .trim_start()
            .strip_prefix(':')
            .ok_or_else(bad)?
            .trim_start();
        let value = if let Some(rest) = s.strip_prefix("True") {
            s = rest;
            Value::Bool(true)
        } else if let Some(rest) = s.strip_prefix("False") {
            s = rest;
            Value::Bool(false)
        } else if let Some(rest) = s.strip_prefix('(') {
            let end = rest.find(')').ok_or_else(bad)?;
            let dims = rest[..end]
                .split(',')
                .map(str::trim)
                .filter(|d| !d.is_empty())
                .map(|d| d.trim_end_matches('L').parse::<u64>().map_err(|_| bad()))
                .collect::<Result<Vec<_>, _>>()?;
            s = &rest[end + 1..];
            Value::Tuple(dims)
        } else {
            let (v, n) = string(s).ok_or_else(bad)?;
            s = &s[n..];
            Value::Str(v)
        };
        out.push((key, value));
        s = s.trim_start();
        s = s.strip_prefix(',').unwrap_or(s).trim_start();
    }
}

/// The points (metres) of a `.npy` file's bytes, or what is wrong with it.
pub(crate) fn parse(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    if bytes.len() < MAGIC.len() + 2 || !bytes.starts_with(MAGIC) {
        return Err("not a .npy file: it does not start with \\x93NUMPY".into());
    }
    let major = bytes[MAGIC.len()];
    let (len_bytes, at) = match major {
        1 => (2, MAGIC.len() + 2),
        2 | 3 => (4, MAGIC.len() + 2),
        v => return Err(format!("unknown .npy format version {v}")),
    };
    let header_end = bytes
        .get(at..at + len_bytes)
        .map(|b| {
            b.iter()
                .rev()
                .fold(0usize, |n, &x| (n << 8) | usize::from(x))
        })
        .and_then(|n| (at + len_bytes).checked_add(n))
        .filter(|&end| end <= bytes.len())
        .ok_or("truncated: the file ends inside its header")?;
    let text = std::str::from_utf8(&bytes[at + len_bytes..header_end])
        .map_err(|_| "the header is not text")?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    for (key, value) in dict(text)? {
        match (key.as_str(), value) {
            ("descr", Value::Str(d)) => descr = Some(d),
            ("fortran_order", Value::Bool(f)) => fortran = Some(f),
            ("shape", Value::Tuple(s)) => shape = Some(s),
            (k, v) => return Err(format!("header entry {k:?} = {v:?} is not understood")),
        }
    }
    let descr = descr.ok_or("the header has no descr")?;
    let (scalar, big_endian) = match descr.as_str() {
        "<f4" => (Scalar::F32, false),
        "<f8" => (Scalar::F64, false),
        ">f4" => (Scalar::F32, true),
        ">f8" => (Scalar::F64, true),
        "=f4" => (Scalar::F32, cfg!(target_endian = "big")),
        "=f8" => (Scalar::F64, cfg!(target_endian = "big")),
        d => {
            return Err(format!(
                "dtype {d:?}: expected float32 or float64 (points.astype(np.float64))"
            ))
        }
    };
    if fortran.ok_or("the header has no fortran_order")? {
        return Err("the array is in Fortran order: save np.ascontiguousarray(points)".into());
    }
    let shape = shape.ok_or("the header has no shape")?;
    let [rows, 3] = shape[..] else {
        let dims: Vec<String> = shape.iter().map(u64::to_string).collect();
        return Err(format!(
            "shape ({}): expected (N, 3), x, y, z in metres",
            dims.join(", ")
        ));
    };
    let data = &bytes[header_end..];
    let row_bytes = 3 * scalar.size();
    let whole_rows = (data.len() / row_bytes) as u64;
    if whole_rows < rows {
        return Err(format!(
            "truncated: the header declares {rows} rows, the file holds {whole_rows}"
        ));
    }
    if data.len() as u64 != rows * row_bytes as u64 {
        return Err(format!(
            "{} bytes after the data of {rows} rows: not one array",
            data.len() as u64 - rows * row_bytes as u64
        ));
    }
    data.chunks_exact(row_bytes)
        .zip(0u64..)
        .map(|(r, row)| {
            let v = |i: usize| scalar.read(&r[i * scalar.size()..], big_endian);
            finite([v(0), v(1), v(2)], row, None)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::read_points;
    use super::super::test_files::{error_of, write, POINTS};

    /// A version-1 `.npy` as numpy writes it (header padded to 64 bytes, `\n` last).
    fn npy(descr: &str, shape: &str, fortran: bool, data: &[u8]) -> Vec<u8> {
        let f = if fortran { "True" } else { "False" };
        let mut h = format!("{{'descr': '{descr}', 'fortran_order': {f}, 'shape': {shape}, }}");
        while (10 + h.len() + 1) % 64 != 0 {
            h.push(' ');
        }
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((h.len() as u16).to_le_bytes());
        out.extend(h.as_bytes());
        out.extend(data);
        out
    }

    fn f8(points: &[[f64; 3]], big: bool) -> Vec<u8> {
        points
            .iter()
            .flatten()
            .flat_map(|v| {
                if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                }
            })
            .collect()
    }

    #[test]
    fn float64_and_float32_of_both_orders_read() {
        let (_d, path) = write("a.npy", &npy("<f8", "(3, 3)", false, &f8(&POINTS, false)));
        assert_eq!(read_points(&path).unwrap(), POINTS);
        let (_d, path) = write("a.npy", &npy(">f8", "(3, 3)", false, &f8(&POINTS, true)));
        assert_eq!(read_points(&path).unwrap(), POINTS);
        let f4: Vec<u8> = POINTS
            .iter()
            .flatten()
            .flat_map(|v| (*v as f32).to_le_bytes())
            .collect();
        let (_d, path) = write("a.npy", &npy("<f4", "(3, 3)", false, &f4));
        assert_eq!(read_points(&path).unwrap()[2][2], f64::from(0.25f32));
    }

    #[test]
    fn wrong_shapes_dtypes_and_order_are_named() {
        let data = f8(&POINTS, false);
        let cases = [
            (
                npy("<f8", "(9,)", false, &data),
                "shape (9): expected (N, 3), x, y, z in metres",
            ),
            (
                npy("<f8", "(3, 3, 1)", false, &data),
                "shape (3, 3, 1): expected (N, 3), x, y, z in metres",
            ),
            (
                npy("<f8", "(9, 1)", false, &data),
                "shape (9, 1): expected (N, 3), x, y, z in metres",
            ),
            (
                npy("<i8", "(3, 3)", false, &data),
                "dtype \"<i8\": expected float32 or float64 (points.astype(np.float64))",
            ),
            (
                npy("<f8", "(3, 3)", true, &data),
                "the array is in Fortran order: save np.ascontiguousarray(points)",
            ),
            (npy("<f8", "(0, 3)", false, &[]), "holds no points"),
            (
                b"PK\x03\x04".to_vec(),
                "not a .npy file: it does not start with \\x93NUMPY",
            ),
            (
                b"\x93NUMPY\x09\x00".to_vec(),
                "unknown .npy format version 9",
            ),
            (
                b"\x93NUMPY\x01\x00\xff\xff{".to_vec(),
                "truncated: the file ends inside its header",
            ),
        ];
        for (bytes, want) in cases {
            let e = error_of("w.npy", &bytes);
            assert!(e.ends_with(want), "{e} / {want}");
        }
        let mut bad = npy("<f8", "(3, 3)", false, &data);
        bad[10] = b'[';
        assert!(error_of("w.npy", &bad).contains("is not a dict numpy writes"));
    }

    #[test]
    fn truncated_and_padded_data_is_refused() {
        let mut data = f8(&POINTS, false);
        data.truncate(data.len() - 1);
        let e = error_of("t.npy", &npy("<f8", "(3, 3)", false, &data));
        assert!(
            e.ends_with("truncated: the header declares 3 rows, the file holds 2"),
            "{e}"
        );
        // A declared count far beyond the file allocates nothing for it.
        let e = error_of("t.npy", &npy("<f8", "(1000000000000, 3)", false, &data));
        assert!(
            e.ends_with("the header declares 1000000000000 rows, the file holds 2"),
            "{e}"
        );
        let mut data = f8(&POINTS, false);
        data.push(0);
        let e = error_of("t.npy", &npy("<f8", "(3, 3)", false, &data));
        assert!(
            e.ends_with("1 bytes after the data of 3 rows: not one array"),
            "{e}"
        );
    }

    #[test]
    fn nan_rows_are_named() {
        let mut pts = POINTS;
        pts[1][2] = f64::NAN;
        let e = error_of("n.npy", &npy("<f8", "(3, 3)", false, &f8(&pts, false)));
        assert!(e.contains(": row 1: z is NaN, not a finite number"), "{e}");
    }
}
