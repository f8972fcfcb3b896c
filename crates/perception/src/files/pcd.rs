//! PCD point clouds (the Point Cloud Library's format, version 0.7 and earlier):
//! `DATA ascii` or `DATA binary`. The points are the fields `x`, `y` and `z` (`TYPE F`,
//! `SIZE` 4 or 8, `COUNT` 1, metres); other fields are skipped. `DATA binary_compressed`
//! is refused with how to convert it. Binary data is little-endian, as PCL writes it.

use super::{body_lines, finite, header_lines, number, Scalar};

/// A field of a record: its name, type and how many values it holds.
#[derive(Debug)]
struct Field {
    name: String,
    scalar: Scalar,
    count: usize,
}

/// The header's fields, declared points, and whether the data is binary.
fn header(lines: &[String]) -> Result<(Vec<Field>, u64, bool), String> {
    let mut names: Vec<String> = Vec::new();
    let (mut sizes, mut types, mut counts) = (Vec::new(), Vec::new(), None);
    let (mut width, mut height, mut points) = (None, None, None);
    let mut binary = false;
    for (i, line) in lines.iter().enumerate() {
        let at = |what: String| format!("header line {}: {what}", i + 1);
        let whole = |v: &str| {
            v.parse::<u64>()
                .map_err(|_| at(format!("{v:?} is not a whole number")))
        };
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        match key {
            _ if key.starts_with('#') => {}
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => sizes = rest.iter().map(|v| whole(v)).collect::<Result<_, _>>()?,
            "TYPE" => types = rest.iter().map(|s| s.to_string()).collect(),
            "COUNT" => {
                counts = Some(
                    rest.iter()
                        .map(|v| whole(v))
                        .collect::<Result<Vec<_>, _>>()?,
                )
            }
            "WIDTH" | "HEIGHT" | "POINTS" => {
                let [v] = rest[..] else {
                    return Err(at(format!("{key} needs one number")));
                };
                let v = Some(whole(v)?);
                match key {
                    "WIDTH" => width = v,
                    "HEIGHT" => height = v,
                    _ => points = v,
                }
            }
            "DATA" => match rest[..] {
                ["ascii"] => binary = false,
                ["binary"] => binary = true,
                ["binary_compressed"] => {
                    return Err(
                        "DATA binary_compressed is not supported: convert the file to \
                                binary (`pcl_convert_pcd_ascii_binary IN.pcd OUT.pcd 1`) or \
                                ascii (... 0)"
                            .into(),
                    )
                }
                _ => return Err(at(format!("unknown DATA {:?}", rest.join(" ")))),
            },
            _ => return Err(at(format!("unknown header entry {key:?}"))),
        }
    }
    if names.is_empty() {
        return Err("the header has no FIELDS line".into());
    }
    let counts = counts.unwrap_or_else(|| vec![1; names.len()]);
    for (what, n) in [
        ("SIZE", sizes.len()),
        ("TYPE", types.len()),
        ("COUNT", counts.len()),
    ] {
        if n != names.len() {
            return Err(format!("{what} has {n} entries for {} FIELDS", names.len()));
        }
    }
    let mut fields = Vec::new();
    for (((name, size), ty), count) in names.into_iter().zip(sizes).zip(types).zip(counts) {
        let scalar = match (ty.as_str(), size) {
            ("I", 1) => Scalar::I8,
            ("U", 1) => Scalar::U8,
            ("I", 2) => Scalar::I16,
            ("U", 2) => Scalar::U16,
            ("I", 4) => Scalar::I32,
            ("U", 4) => Scalar::U32,
            ("F", 4) => Scalar::F32,
            ("F", 8) => Scalar::F64,
            _ => {
                return Err(format!(
                    "field {name:?} has TYPE {ty} SIZE {size}; expected I or U of 1, 2 or 4 \
                     bytes, or F of 4 or 8"
                ))
            }
        };
        // Bounded so that a record's size cannot overflow (no real field holds more).
        if count == 0 || count > 1 << 16 {
            return Err(format!("field {name:?} has COUNT {count}"));
        }
        fields.push(Field {
            name,
            scalar,
            count: count as usize,
        });
    }
    let declared = match (points, width, height) {
        (Some(p), _, _) => p,
        (None, Some(w), Some(h)) => w.saturating_mul(h),
        _ => return Err("the header declares neither POINTS nor WIDTH and HEIGHT".into()),
    };
    Ok((fields, declared, binary))
}

/// The indices of `x`, `y` and `z` among the fields.
fn xyz_of(fields: &[Field]) -> Result<[usize; 3], String> {
    let mut at = [0; 3];
    for (slot, axis) in at.iter_mut().zip(["x", "y", "z"]) {
        let i = fields
            .iter()
            .position(|f| f.name == axis)
            .ok_or_else(|| format!("the header has no {axis} field"))?;
        let f = &fields[i];
        if !f.scalar.is_float() || f.count != 1 {
            return Err(format!(
                "field {axis} is {} x {}; expected one float (TYPE F, SIZE 4 or 8, COUNT 1)",
                f.count,
                f.scalar.c_name()
            ));
        }
        *slot = i;
    }
    Ok(at)
}

fn truncated(declared: u64, read: u64) -> String {
    format!("truncated: the header declares {declared} points, the file ends after {read}")
}

/// The points (metres) of a PCD file's bytes, or what is wrong with it.
pub(crate) fn parse(bytes: &[u8]) -> Result<Vec<[f64; 3]>, String> {
    let (lines, data_at) = header_lines(bytes, |l| l.starts_with("DATA"), "DATA")?;
    let (fields, declared, binary) = header(&lines)?;
    let xyz = xyz_of(&fields)?;
    let body = &bytes[data_at..];
    let mut points = Vec::new();
    if binary {
        // Byte offsets of x, y and z in a record.
        let offset =
            |i: usize| -> usize { fields[..i].iter().map(|f| f.scalar.size() * f.count).sum() };
        let record = offset(fields.len());
        for (row, r) in (0..declared).zip(body.chunks(record)) {
            if r.len() < record {
                return Err(truncated(declared, row));
            }
            let p = xyz.map(|i| fields[i].scalar.read(&r[offset(i)..], false));
            points.push(finite(p, row, None)?);
        }
    } else {
        // Index of the first value of each field in a row of tokens.
        let first: Vec<usize> = fields
            .iter()
            .scan(0, |n, f| {
                let at = *n;
                *n += f.count;
                Some(at)
            })
            .collect();
        let values: usize = fields.iter().map(|f| f.count).sum();
        let mut lines = body_lines(body, lines.len() + 1)?.into_iter();
        for row in 0..declared {
            let Some((line, text)) = lines.next() else {
                return Err(truncated(declared, row));
            };
            let tokens: Vec<&str> = text.split_whitespace().collect();
            if tokens.len() != values {
                return Err(format!(
                    "line {line}: row {row} has {} values, expected {values}",
                    tokens.len()
                ));
            }
            let mut p = [0.0; 3];
            for (v, &i) in p.iter_mut().zip(&xyz) {
                *v = number(tokens[first[i]], line)?;
            }
            points.push(finite(p, row, Some(line))?);
        }
    }
    if (points.len() as u64) < declared {
        return Err(truncated(declared, points.len() as u64));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::super::read_points;
    use super::super::test_files::{error_of, write, POINTS};

    /// A PCD header with a leading rgb field, x, y, z of `xyz_size` bytes and a 2-count
    /// normal field.
    fn header(data: &str, points: usize, xyz_size: usize) -> String {
        format!(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS rgb x y z n\n\
             SIZE 4 {xyz_size} {xyz_size} {xyz_size} 2\nTYPE U F F F I\nCOUNT 1 1 1 1 2\n\
             WIDTH {points}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA {data}\n"
        )
    }

    fn binary(points: &[[f64; 3]], declared: usize, xyz_size: usize) -> Vec<u8> {
        let mut out = header("binary", declared, xyz_size).into_bytes();
        for p in points {
            out.extend(0xff00ffu32.to_le_bytes());
            for v in p {
                if xyz_size == 4 {
                    out.extend((*v as f32).to_le_bytes());
                } else {
                    out.extend(v.to_le_bytes());
                }
            }
            out.extend([1, 0, 2, 0]);
        }
        out
    }

    const ROWS: &str = "16711935 0 0 0.3 1 2\n16711935 0.02 0 0.3 1 2\n16711935 0 0.05 0.25 1 2\n";

    #[test]
    fn ascii_and_binary_read_x_y_z() {
        let (_d, path) = write(
            "a.pcd",
            format!("{}{ROWS}", header("ascii", 3, 4)).as_bytes(),
        );
        assert_eq!(read_points(&path).unwrap(), POINTS);
        let (_d, path) = write("b.pcd", &binary(&POINTS, 3, 8));
        assert_eq!(read_points(&path).unwrap(), POINTS);
        let (_d, path) = write("b.pcd", &binary(&POINTS, 3, 4));
        let got = read_points(&path).unwrap();
        assert_eq!(got[1][0], f64::from(0.02f32));
    }

    #[test]
    fn a_truncated_file_says_how_many_points_it_has() {
        let e = error_of(
            "t.pcd",
            format!("{}{ROWS}", header("ascii", 5, 4)).as_bytes(),
        );
        assert!(
            e.ends_with("truncated: the header declares 5 points, the file ends after 3"),
            "{e}"
        );
        let mut bytes = binary(&POINTS, 3, 8);
        bytes.pop();
        let e = error_of("t.pcd", &bytes);
        assert!(
            e.ends_with("truncated: the header declares 3 points, the file ends after 2"),
            "{e}"
        );
        // A huge declared count allocates nothing for it.
        let e = error_of("t.pcd", &binary(&POINTS, usize::MAX >> 1, 8));
        assert!(e.contains("the file ends after 3"), "{e}");
        let e = error_of("t.pcd", b"VERSION 0.7\nFIELDS x y z\n");
        assert!(
            e.ends_with("truncated: the header ends without its `DATA` line"),
            "{e}"
        );
    }

    #[test]
    fn nan_rows_are_named() {
        let rows = ROWS.replace("0.02 0 0.3", "0.02 0 nan");
        let e = error_of(
            "n.pcd",
            format!("{}{rows}", header("ascii", 3, 4)).as_bytes(),
        );
        assert!(
            e.contains(": row 1 (line 13): z is NaN, not a finite number"),
            "{e}"
        );
        let mut pts = POINTS;
        pts[0][1] = f64::NEG_INFINITY;
        let e = error_of("n.pcd", &binary(&pts, 3, 8));
        assert!(e.contains(": row 0: y is -inf, not a finite number"), "{e}");
    }

    #[test]
    fn compressed_and_bad_headers_are_refused_by_name() {
        let e = error_of("c.pcd", header("binary_compressed", 3, 4).as_bytes());
        assert!(
            e.contains("DATA binary_compressed is not supported: convert the file"),
            "{e}"
        );
        let cases = [
            (
                "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n",
                "SIZE has 2 entries for 3 FIELDS",
            ),
            (
                "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n",
                "the header has no z field",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nPOINTS 1\nDATA ascii\n",
                "field \"z\" has TYPE F SIZE 2; expected I or U of 1, 2 or 4 bytes, or F of 4 or 8",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F I\nPOINTS 1\nDATA ascii\n",
                "field z is 1 x int32; expected one float (TYPE F, SIZE 4 or 8, COUNT 1)",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n",
                "the header declares neither POINTS nor WIDTH and HEIGHT",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS many\nDATA ascii\n",
                "header line 4: \"many\" is not a whole number",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA utf8\n",
                "header line 5: unknown DATA \"utf8\"",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2\n",
                "line 6: row 0 has 2 values, expected 3",
            ),
            ("SIZE 4 4 4\nDATA ascii\n", "the header has no FIELDS line"),
            (
                "ply\nDATA ascii\n",
                "header line 1: unknown header entry \"ply\"",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 0\nDATA ascii\n",
                "holds no points",
            ),
        ];
        for (text, want) in cases {
            let e = error_of("h.pcd", text.as_bytes());
            assert!(e.ends_with(want), "{e} / {want}");
        }
    }
}
