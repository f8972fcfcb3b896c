//! `deligrasp grasp --points FILE` and `--depth PNG --intrinsics TOML [--mask PNG]`: the
//! width perception measures in real-format files plans the grasp and is reported in
//! `--json`'s `target`; bad files are refused (exit 1) naming them, before anything
//! moves. Runs on the files checked into tests/data (written by
//! scripts/make_test_data.py: a 40 x 60 x 30 mm box) and on files written here.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_deligrasp");

/// The box's width across the closing axis, mm.
const BOX_WIDTH_MM: f64 = 40.0;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A grasp of the box, with estimates (the catalog does not know it).
const GRASP: [&str; 8] = [
    "grasp",
    "cardboard box",
    "--mass-g",
    "50",
    "--mu",
    "0.5",
    "--k",
    "2000",
];

/// [`GRASP`] `--json --no-log` with `perception`'s flags.
fn grasp(perception: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN)
        .args(GRASP)
        .args(["--json", "--no-log"])
        .args(perception)
        .output()
        .expect("deligrasp runs")
}

fn doc(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Grasps from `flags` and returns the width perception reported, mm, after checking
/// that it planned the grasp and the grasp held (exit 0).
fn width_mm(flags: &[&std::ffi::OsStr]) -> f64 {
    let out = grasp(flags);
    let d = doc(&out);
    assert_eq!(out.status.code(), Some(0), "{flags:?}: {d}");
    let w = d["target"]["width_mm"].as_f64().expect("target.width_mm");
    assert_eq!(d["plan"]["estimates"]["width_mm"].as_f64(), Some(w), "{d}");
    // The fingers start two steps and the width's uncertainty wider.
    let u = d["target"]["width_uncertainty_mm"]
        .as_f64()
        .expect("target.width_uncertainty_mm");
    assert!(u > 0.0, "{d}");
    assert_eq!(
        d["plan"]["estimates"]["width_uncertainty_mm"].as_f64(),
        Some(u),
        "{d}"
    );
    let (start, dx) = (
        &d["plan"]["params"]["start_aperture_mm"],
        &d["plan"]["params"]["dx_mm"],
    );
    let wanted = w + u + 2.0 * dx.as_f64().expect("dx_mm");
    assert!(
        (start.as_f64().expect("start_aperture_mm") - wanted).abs() < 1e-9,
        "{d}"
    );
    w
}

fn refs(v: &[std::ffi::OsString]) -> Vec<&std::ffi::OsStr> {
    v.iter().map(|s| s.as_os_str()).collect()
}

fn points_flag(path: &Path) -> Vec<std::ffi::OsString> {
    vec!["--points".into(), path.into()]
}

#[test]
fn the_checked_in_files_of_every_format_measure_the_box() {
    for name in ["box.ply", "box.pcd", "box.npy"] {
        let w = width_mm(&refs(&points_flag(&data(name))));
        assert!((w - BOX_WIDTH_MM).abs() < 0.5, "{name}: {w} mm");
    }
    let depth = vec![
        "--depth".into(),
        data("box_depth.png").into_os_string(),
        "--intrinsics".into(),
        data("camera.toml").into_os_string(),
    ];
    let mut masked = depth.clone();
    masked.extend(["--mask".into(), data("box_mask.png").into_os_string()]);
    for flags in [depth, masked] {
        // One pixel at 0.22 m is 0.73 mm: the top face reads up to a pixel narrow.
        let w = width_mm(&refs(&flags));
        assert!((w - BOX_WIDTH_MM).abs() < 1.5, "{flags:?}: {w} mm");
    }
}

/// The box's surface, sampled on a grid, turned 0.5 rad, 0.3 m away: metres.
fn box_points() -> Vec<[f64; 3]> {
    let (c, s) = (0.5f64.cos(), 0.5f64.sin());
    let mut out = Vec::new();
    for i in 0..=10 {
        for j in 0..=10 {
            let (a, b) = (i as f64 / 10.0 - 0.5, j as f64 / 10.0 - 0.5);
            for p in [
                [0.02, a * 0.06, b * 0.03],
                [-0.02, a * 0.06, b * 0.03],
                [a * 0.04, 0.03, b * 0.03],
                [a * 0.04, -0.03, b * 0.03],
                [a * 0.04, b * 0.06, 0.015],
            ] {
                out.push([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2] + 0.3]);
            }
        }
    }
    out
}

fn ply_big_endian(points: &[[f64; 3]]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_big_endian 1.0\nelement vertex {}\nproperty double x\n\
         property double y\nproperty double z\nproperty float confidence\nend_header\n",
        points.len()
    )
    .into_bytes();
    for p in points {
        for v in p {
            out.extend(v.to_be_bytes());
        }
        out.extend(1.0f32.to_be_bytes());
    }
    out
}

fn pcd_ascii(points: &[[f64; 3]]) -> Vec<u8> {
    let mut out = format!(
        "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n\
         POINTS {n}\nDATA ascii\n",
        n = points.len()
    );
    for p in points {
        out.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    out.into_bytes()
}

fn npy_f32(points: &[[f64; 3]]) -> Vec<u8> {
    let mut h = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, 3), }}",
        points.len()
    );
    while (h.len() + 11) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    for v in points.iter().flatten() {
        out.extend((*v as f32).to_le_bytes());
    }
    out
}

fn png(width: u32, height: u32, bits: png::BitDepth, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, width, height);
    e.set_color(png::ColorType::Grayscale);
    e.set_depth(bits);
    e.write_header().unwrap().write_image_data(data).unwrap();
    out
}

/// A 40 x 60 mm rectangle 20 mm above a table 0.3 m below the camera, 200 x 150 pixels
/// (fx = fy = 250), in millimetres (the default depth scale): depth PNG and intrinsics.
fn depth_frame(dir: &Path) -> (PathBuf, PathBuf) {
    let (w, h, f) = (200usize, 150usize, 250.0);
    let (cx, cy) = ((w - 1) as f64 / 2.0, (h - 1) as f64 / 2.0);
    let mut z16 = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let (x, y) = ((u as f64 - cx) * 0.28 / f, (v as f64 - cy) * 0.28 / f);
            let on_box = x.abs() <= 0.02 && y.abs() <= 0.03;
            z16.extend((if on_box { 280u16 } else { 300 }).to_be_bytes());
        }
    }
    let depth = dir.join("frame.png");
    std::fs::write(
        &depth,
        png(w as u32, h as u32, png::BitDepth::Sixteen, &z16),
    )
    .unwrap();
    let k = dir.join("cam.toml");
    std::fs::write(&k, format!("fx = {f}\nfy = {f}\ncx = {cx}\ncy = {cy}\n")).unwrap();
    (depth, k)
}

#[test]
fn files_written_here_measure_the_box() {
    let dir = tempfile::tempdir().unwrap();
    let pts = box_points();
    for (name, bytes) in [
        ("box_be.ply", ply_big_endian(&pts)),
        ("box.PCD", pcd_ascii(&pts)),
        ("box32.npy", npy_f32(&pts)),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let w = width_mm(&refs(&points_flag(&path)));
        // The grid is coarse (4-6 mm) and its top face too sparse for the stray filter,
        // which keeps the sides: the closing axis then comes within half a degree.
        assert!((w - BOX_WIDTH_MM).abs() < 0.5, "{name}: {w} mm");
    }
    let (depth, k) = depth_frame(dir.path());
    let flags = vec![
        "--depth".into(),
        depth.into_os_string(),
        "--intrinsics".into(),
        k.into_os_string(),
    ];
    let w = width_mm(&refs(&flags));
    // A pixel at 0.28 m is 1.1 mm.
    assert!((w - BOX_WIDTH_MM).abs() < 1.5, "{w} mm");
}

#[test]
fn the_points_and_the_grasp_pose_go_into_the_run_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    let flags = points_flag(&data("box.npy"));
    let out = Command::new(BIN)
        .args(GRASP)
        .args(refs(&flags))
        .arg("--log")
        .arg(&log)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&log).unwrap();
    let has = |s: &str| bytes.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(has("/perception/points") && has("/tf"));
}

#[test]
fn bad_files_exit_1_naming_the_file_before_anything_moves() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let pts = box_points();
    let mut cut = ply_big_endian(&pts);
    cut.truncate(cut.len() - 10);
    let cases = [
        (dir.path().join("missing.ply"), "cannot be read"),
        (
            write("cut.ply", &cut),
            "truncated: the header declares 605 vertex rows, the file ends after 604",
        ),
        (
            write("cloud.xyz", b"0 0 0\n"),
            "unknown point-cloud format: expected a .ply, .pcd or .npy file",
        ),
        (
            write("cut.npy", &npy_f32(&pts)[..192]),
            "truncated: the header declares 605 rows, the file holds 5",
        ),
    ];
    for (path, want) in cases {
        let out = grasp(&refs(&points_flag(&path)));
        let d = doc(&out);
        assert_eq!(out.status.code(), Some(1), "{d}");
        let message = format!("{}: {want}", path.display());
        let error = d["error"].as_str().unwrap();
        assert!(error.starts_with(&message), "{error} / {message}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(&message));
        // Refused before the grasp: no report, nothing moved.
        assert!(d.get("report").is_none(), "{d}");
    }
    let (depth, k) = depth_frame(dir.path());
    let small = write("small.png", &png(3, 2, png::BitDepth::Eight, &[255; 6]));
    let flags = vec![
        "--depth".into(),
        depth.into_os_string(),
        "--intrinsics".into(),
        k.into_os_string(),
        "--mask".into(),
        small.clone().into_os_string(),
    ];
    let out = grasp(&refs(&flags));
    assert_eq!(out.status.code(), Some(1));
    let message = format!(
        "{}: 3 x 2 pixels; the mask must be 200 x 150 like the depth image",
        small.display()
    );
    assert_eq!(doc(&out)["error"].as_str(), Some(message.as_str()));
}

#[test]
fn points_depth_and_perception_exclude_each_other() {
    let ply = data("box.ply").into_os_string();
    let png = data("box_depth.png").into_os_string();
    let toml = data("camera.toml").into_os_string();
    let cases: Vec<Vec<std::ffi::OsString>> = vec![
        vec![
            "--points".into(),
            ply.clone(),
            "--depth".into(),
            png.clone(),
            "--intrinsics".into(),
            toml.clone(),
        ],
        vec![
            "--points".into(),
            ply.clone(),
            "--perception".into(),
            "python:m:f".into(),
        ],
        vec![
            "--depth".into(),
            png.clone(),
            "--intrinsics".into(),
            toml.clone(),
            "--perception".into(),
            "python:m:f".into(),
        ],
        vec!["--depth".into(), png.clone()],
        vec!["--points".into(), ply, "--mask".into(), png],
    ];
    for flags in cases {
        let out = grasp(&refs(&flags));
        assert_eq!(out.status.code(), Some(1), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("cannot be used with") || err.contains("required arguments"),
            "{flags:?}: {err}"
        );
    }
}
