//! PLY point clouds (Stanford polygon format): `format ascii 1.0`,
//! `binary_little_endian 1.0` or `binary_big_endian 1.0`. The points are the `vertex`
//! element's `x`, `y` and `z` (`float`/`float32` or `double`/`float64`, metres); its other
//! properties, and the elements before it (with list properties), are skipped; what
//! comes after it (faces) is not read.

use super::{body_lines, finite, header_lines, number, Scalar};

/// A property of an element: a scalar, or a list (its count's type, its items' type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Scalar(Scalar),
    List(Scalar, Scalar),
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<(String, Kind)>,
}

fn scalar(name: &str) -> Result<Scalar, String> {
    Ok(match name {
        "char" | "int8" => Scalar::I8,
        "uchar" | "uint8" => Scalar::U8,
        "short" | "int16" => Scalar::I16,
        "ushort" | "uint16" => Scalar::U16,
        "int" | "int32" => Scalar::I32,
        "uint" | "uint32" => Scalar::U32,
        "float" | "float32" => Scalar::F32,
        "double" | "float64" => Scalar::F64,
        _ => return Err(format!("unknown property type {name:?}")),
    })
}

/// `None` for ASCII, else whether the binary data is big-endian.
type Format = Option<bool>;

fn header(lines: &[String]) -> Result<(Format, Vec<Element>), String> {
    if lines.first().map(String::as_str) != Some("ply") {
        return Err("not a PLY file: it does not start with `ply`".into());
    }
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(1) {
        let at = |what: String| format!("header line {}: {what}", i + 1);
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, _version] => {
                format = Some(match *f {
                    "ascii" => None,
                    "binary_little_endian" => Some(false),
                    "binary_big_endian" => Some(true),
                    _ => return Err(at(format!("unknown format {f:?}"))),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count
                    .parse()
                    .map_err(|_| at(format!("element count {count:?} is not a whole number")))?,
                properties: Vec::new(),
            }),
            ["property", "list", count, item, name] => elements
                .last_mut()
                .ok_or_else(|| at("a property before any element".into()))?
                .properties
                .push((
                    name.to_string(),
                    Kind::List(scalar(count).map_err(at)?, scalar(item).map_err(at)?),
                )),
            ["property", ty, name] => elements
                .last_mut()
                .ok_or_else(|| at("a property before any element".into()))?
                .properties
                .push((name.to_string(), Kind::Scalar(scalar(ty).map_err(at)?))),
            ["comment", ..] | ["obj_info", ..] | ["end_header"] | [] => {}
            _ => return Err(at(format!("cannot read {line:?}"))),
        }
    }
    let format = format.ok_or("the header has no `format` line")?;
    // An element with no properties would be records of no bytes: a declared count
    // could then loop without reading anything.
    if let Some(e) = elements
        .iter()
        .find(|e| e.properties.is_empty() && e.count > 0)
    {
        return Err(format!("element {:?} has no properties", e.name));
    }
    Ok((format, elements))
}

/// The indices of `x`, `y` and `z` among the vertex element's properties.
fn xyz_of(vertex: &Element) -> Result<[usize; 3], String> {
    let mut at = [0; 3];
    for (slot, axis) in at.iter_mut().zip(["x", "y", "z"]) {
        let i = vertex
            .properties
            .iter()
            .position(|(n, _)| n == axis)
            .ok_or_else(|| format!("the vertex element has no {axis} property"))?;
        match vertex.properties[i].1 {
            Kind::Scalar(s) if s.is_float() => *slot = i,
            Kind::Scalar(s) => {
                return Err(format!(
                    "vertex property {axis} is {}; expected float or double",
                    s.c_name()
                ))
            }
            Kind::List(..) => {
                return Err(format!(
                    "vertex property {axis} is a list; expected float or double"
                ))
            }
        }
    }
    Ok(at)
}

fn truncated(e: &Element, read: u64) -> String {
    format!(
        "truncated: the header declares {} {} rows, the file ends after {read}",
        e.count, e.name
    )
}

/// The vertices (metres) of a PLY file's bytes, or what is wrong with it.
pub(crate) fn parse(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let (lines, data_at) = header_lines(bytes, |l| l == "end_header", "end_header")?;
    let (format, elements) = header(&lines)?;
    let v = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or("the header declares no vertex element")?;
    let xyz = xyz_of(&elements[v])?;
    let body = &bytes[data_at..];
    match format {
        None => ascii(body, lines.len() + 1, &elements[..=v], xyz),
        Some(big_endian) => binary(body, big_endian, &elements[..=v], xyz),
    }
}

/// The ASCII body: one line per row; `elements` ends with the vertex element.
fn ascii(
    body: &[u8],
    first_line: usize,
    elements: &[Element],
    xyz: [usize; 3],
) -> Result<Vec<[f64; 3]>, String> {
    let mut lines = body_lines(body, first_line)?.into_iter();
    let mut points = Vec::new();
    let last = elements.len() - 1;
    for (ei, e) in elements.iter().enumerate() {
        for row in 0..e.count {
            let (line, text) = lines.next().ok_or_else(|| truncated(e, row))?;
            let mut tokens = text.split_whitespace();
            let mut values = [0.0; 3];
            for (pi, (name, kind)) in e.properties.iter().enumerate() {
                let mut next = || {
                    tokens.next().ok_or_else(|| {
                        format!("line {line}: {} row {row} ends before its {name}", e.name)
                    })
                };
                let v = number(next()?, line)?;
                if let Kind::List(..) = kind {
                    for _ in 0..list_len(v, line)? {
                        number(next()?, line)?;
                    }
                } else if let Some(axis) = xyz.iter().position(|&x| x == pi) {
                    values[axis] = v;
                }
            }
            if ei == last {
                points.push(finite(values, row, Some(line))?);
            }
        }
    }
    Ok(points)
}

fn list_len(v: f64, line: usize) -> Result<u64, String> {
    if v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64 {
        Ok(v as u64)
    } else {
        Err(format!(
            "line {line}: list length {v} is not a whole number"
        ))
    }
}

/// The binary body: records one after the other; `elements` ends with the vertex element.
fn binary(
    body: &[u8],
    big_endian: bool,
    elements: &[Element],
    xyz: [usize; 3],
) -> Result<Vec<[f64; 3]>, String> {
    let mut at = 0usize;
    let mut points = Vec::new();
    let last = elements.len() - 1;
    // `take` advances over `n` bytes, or says the element's row `row` is cut short.
    for (ei, e) in elements.iter().enumerate() {
        for row in 0..e.count {
            let mut take = |n: usize| -> Result<&[u8], String> {
                let end = at.checked_add(n).filter(|&end| end <= body.len());
                let end = end.ok_or_else(|| truncated(e, row))?;
                let bytes = &body[at..end];
                at = end;
                Ok(bytes)
            };
            let mut values = [0.0; 3];
            for (pi, (_, kind)) in e.properties.iter().enumerate() {
                match *kind {
                    Kind::Scalar(s) => {
                        let v = s.read(take(s.size())?, big_endian);
                        if let Some(axis) = xyz.iter().position(|&x| x == pi) {
                            values[axis] = v;
                        }
                    }
                    Kind::List(count, item) => {
                        let n = count.read(take(count.size())?, big_endian);
                        if n < 0.0 || n.fract() != 0.0 {
                            return Err(format!("{} row {row}: list length {n}", e.name));
                        }
                        // At most u32::MAX items of at most 8 bytes: no overflow.
                        take(n as usize * item.size())?;
                    }
                }
            }
            if ei == last {
                points.push(finite(values, row, None)?);
            }
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::super::read_points;
    use super::super::test_files::{error_of, write, POINTS};

    const HEADER_XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    fn ascii(rows: &str, count: usize) -> Vec<u8> {
        format!("ply\nformat ascii 1.0\ncomment made by a test\nelement vertex {count}\n{HEADER_XYZ}end_header\n{rows}")
            .into_bytes()
    }

    /// A binary PLY of `points`: double x, a uchar, double y, float z, a list, then faces.
    fn binary(points: &[[f64; 3]], big: bool, declared: usize) -> Vec<u8> {
        let order = if big { "big" } else { "little" };
        let mut out = format!(
            "ply\r\nformat binary_{order}_endian 1.0\r\nelement camera 1\r\nproperty list uchar int ids\r\n\
             element vertex {declared}\r\nproperty double x\r\nproperty uchar intensity\r\n\
             property double y\r\nproperty float z\r\nproperty list uchar float extra\r\n\
             element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
        )
        .into_bytes();
        let f32b = |v: f32| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let f64b = |v: f64| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        // The camera element: a list of two ints.
        out.extend([2u8, 0, 0, 0, 1, 0, 0, 0, 2]);
        for p in points {
            out.extend(f64b(p[0]));
            out.push(200);
            out.extend(f64b(p[1]));
            out.extend(f32b(p[2] as f32));
            out.push(1);
            out.extend(f32b(9.0));
        }
        out.extend([3u8, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2]);
        out
    }

    #[test]
    fn ascii_and_both_binary_orders_read_the_vertices() {
        let (_d, path) = write("a.ply", &ascii("0 0 0.3\n0.02 0 0.3\n\n0 0.05 0.25\n", 3));
        assert_eq!(read_points(&path).unwrap(), POINTS);
        for big in [false, true] {
            let (_d, path) = write("b.PLY", &binary(&POINTS, big, 3));
            let got = read_points(&path).unwrap();
            for (g, p) in got.iter().zip(POINTS) {
                assert_eq!([g[0], g[1]], [p[0], p[1]]);
                assert_eq!(g[2], f64::from(p[2] as f32));
            }
        }
    }

    #[test]
    fn a_truncated_file_says_how_many_rows_it_has() {
        let e = error_of("t.ply", &ascii("0 0 0.3\n0.02 0 0.3\n", 3));
        assert!(
            e.ends_with("truncated: the header declares 3 vertex rows, the file ends after 2"),
            "{e}"
        );
        let mut bytes = binary(&POINTS, false, 3);
        bytes.truncate(bytes.len() - 13 - 10);
        let e = error_of("t.ply", &bytes);
        assert!(
            e.ends_with("truncated: the header declares 3 vertex rows, the file ends after 2"),
            "{e}"
        );
        // A declared count far beyond the data allocates nothing for it.
        let e = error_of("t.ply", &binary(&POINTS, true, usize::MAX >> 1));
        assert!(e.contains("the file ends after 3"), "{e}");
        let e = error_of("t.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n");
        assert!(
            e.ends_with("truncated: the header ends without its `end_header` line"),
            "{e}"
        );
    }

    #[test]
    fn nan_and_infinite_rows_are_named() {
        let e = error_of("n.ply", &ascii("0 0 0.3\n0.02 nan 0.3\n0 0.05 0.25\n", 3));
        assert!(
            e.contains(": row 1 (line 10): y is NaN, not a finite number"),
            "{e}"
        );
        let mut pts = POINTS;
        pts[2][0] = f64::INFINITY;
        let e = error_of("n.ply", &binary(&pts, false, 3));
        assert!(e.contains(": row 2: x is inf, not a finite number"), "{e}");
    }

    #[test]
    fn bad_headers_and_rows_are_named() {
        let cases: [(&[u8], &str); 9] = [
            (b"", "truncated: the header ends without its `end_header` line"),
            (b"PCD\nend_header\n", "not a PLY file: it does not start with `ply`"),
            (
                b"ply\nformat ascii 1.0\nend_header\n",
                "the header declares no vertex element",
            ),
            (
                b"ply\nformat utf8 1.0\nend_header\n",
                "header line 2: unknown format \"utf8\"",
            ),
            (
                b"ply\nelement vertex 1\nproperty float x\nend_header\n",
                "the header has no `format` line",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex -1\nend_header\n",
                "header line 3: element count \"-1\" is not a whole number",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n",
                "the vertex element has no z property",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty float y\nproperty float z\nend_header\n",
                "vertex property x is int32; expected float or double",
            ),
            (
                b"ply\nformat ascii 1.0\nelement vertex 3\nproperty half x\nend_header\n",
                "header line 4: unknown property type \"half\"",
            ),
        ];
        for (bytes, want) in cases {
            let e = error_of("h.ply", bytes);
            assert!(e.ends_with(want), "{e} / {want}");
        }
        let e = error_of("r.ply", &ascii("0 0 0.3\n0.02 0\n0 0.05 0.25\n", 3));
        assert!(
            e.ends_with("line 10: vertex row 1 ends before its z"),
            "{e}"
        );
        let e = error_of("r.ply", &ascii("0 0 0.3\n0.02 zero 0.3\n0 0.05 0.25\n", 3));
        assert!(e.ends_with("line 10: \"zero\" is not a number"), "{e}");
        let e = error_of("r.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
        assert!(e.ends_with("holds no points"), "{e}");
    }
}
