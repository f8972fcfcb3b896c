#!/usr/bin/env python3
"""Writes the small real-format files of tests/data that the end-to-end tests grasp: a
40 x 60 x 30 mm box (width 40 mm across the closing axis), turned 0.5 rad about the
approach, as a point cloud in each format (box.ply ASCII, box.pcd binary, box.npy
float64) and as a 320 x 240 depth frame seen from 0.25 m above the table (box_depth.png,
16-bit in 0.1 mm units; box_mask.png, 8-bit; camera.toml).

Written with numpy and the standard library only, independently of the Rust readers, so
the files are what other tools write. Run from the repository root:
``python3 scripts/make_test_data.py`` (deterministic: the same files every time).
"""

import struct
import zlib
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "tests" / "data"
SIZE_M = np.array([0.040, 0.060, 0.030])  # x (the width), y, z (along the approach)
YAW_RAD = 0.5
CENTRE_M = np.array([0.01, -0.005, 0.30])


def box_points(n, rng):
    """``n`` points uniform over the box's surface, turned and placed in the camera frame."""
    areas = np.array([SIZE_M[1] * SIZE_M[2], SIZE_M[0] * SIZE_M[2], SIZE_M[0] * SIZE_M[1]])
    face = rng.choice(3, n, p=areas / areas.sum())
    p = (rng.random((n, 3)) - 0.5) * SIZE_M
    p[np.arange(n), face] = np.where(rng.random(n) < 0.5, -0.5, 0.5) * SIZE_M[face]
    c, s = np.cos(YAW_RAD), np.sin(YAW_RAD)
    return p @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + CENTRE_M


def write_ply_ascii(path, pts):
    lines = [
        "ply",
        "format ascii 1.0",
        "comment a 40 x 60 x 30 mm box, metres (scripts/make_test_data.py)",
        f"element vertex {len(pts)}",
        "property float x",
        "property float y",
        "property float z",
        "property uchar intensity",
        "element face 0",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    lines += [f"{x:.6f} {y:.6f} {z:.6f} 128" for x, y, z in pts]
    path.write_text("\n".join(lines) + "\n")


def write_pcd_binary(path, pts):
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\n"
        "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
        f"WIDTH {len(pts)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(pts)}\nDATA binary\n"
    )
    rec = np.zeros(len(pts), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
    rec["x"], rec["y"], rec["z"], rec["rgb"] = pts[:, 0], pts[:, 1], pts[:, 2], 0x808080
    path.write_bytes(header.encode() + rec.tobytes())


def write_png(path, image):
    """A grayscale PNG of a uint8 or uint16 image (16-bit samples big-endian)."""
    h, w = image.shape
    bits = 16 if image.dtype == np.uint16 else 8
    raw = image.astype(">u2" if bits == 16 else "u1").tobytes()
    row = w * bits // 8
    scan = b"".join(b"\x00" + raw[r * row : (r + 1) * row] for r in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, bits, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(scan, 9)) + chunk(b"IEND", b"")
    )


def depth_frame():
    """The box standing on a table 0.25 m below a camera looking straight down (camera x
    = table x, camera z down), its depth in 0.1 mm units and its mask."""
    w, h, f = 320, 240, 300.0
    cx, cy = (w - 1) / 2, (h - 1) / 2
    table_m, top_m = 0.25, 0.25 - SIZE_M[2]
    v, u = np.mgrid[0:h, 0:w]
    # Where each pixel's ray crosses the box's top face, in the box's own axes.
    x, y = (u - cx) * top_m / f, (v - cy) * top_m / f
    c, s = np.cos(YAW_RAD), np.sin(YAW_RAD)
    bx, by = c * x + s * y, -s * x + c * y
    # Seen from straight above the box's centre its walls face away: only its top shows.
    mask = (np.abs(bx) <= SIZE_M[0] / 2) & (np.abs(by) <= SIZE_M[1] / 2)
    depth = np.where(mask, top_m, table_m)
    return np.round(depth / 1e-4).astype(np.uint16), mask, (f, f, cx, cy)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(22)
    write_ply_ascii(OUT / "box.ply", box_points(800, rng))
    write_pcd_binary(OUT / "box.pcd", box_points(1200, rng))
    np.save(OUT / "box.npy", box_points(1200, rng))
    depth, mask, (fx, fy, cx, cy) = depth_frame()
    write_png(OUT / "box_depth.png", depth)
    write_png(OUT / "box_mask.png", mask.astype(np.uint8) * 255)
    (OUT / "camera.toml").write_text(
        "# The camera of box_depth.png (scripts/make_test_data.py): pixels, and metres per depth unit.\n"
        f"fx = {fx}\nfy = {fy}\ncx = {cx}\ncy = {cy}\ndepth_scale_m = 0.0001\n"
    )


if __name__ == "__main__":
    main()
