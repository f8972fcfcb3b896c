"""Grasp width under a depth camera's noise: deligrasp against Open3D, side by side.

    pip install . open3d-cpu        # Open3D needs libusb-1.0-0 (apt) on Debian
    python benches/perception_widths.py [--repeat R] [--markdown]

Renders the synthetic camera's view (VGA, 0.25 m above the table) of nine shapes at three
poses each (under the camera, and off by up to 16 mm), adds the camera noise of each
condition, and measures the width across the closing axis two ways on the same points:

- deligrasp: ``perception.grasp_from_points`` with its defaults (strays and flying pixels
  dropped, the width within 30 mm of the object's top);
- Open3D: statistical outlier removal (20 neighbours, 2 standard deviations) and the
  oriented bounding box (``robust=True``), its smaller extent across the approach.

The truth is ``perception.shape_width_mm`` at the 30 mm closing depth: the widest part
parallel fingers pass on the way down (for the cone, 45 mm, not its 70 mm base). Prints,
per condition and shape, the worst error over the poses (mm, signed) of each, and the
median time per cloud of each, in this one run.
"""

import argparse
import statistics
import time

import numpy as np
import open3d as o3d

from deligrasp import perception

SHAPES = [
    ("box 40x60x30", {"kind": "box", "size_m": [0.04, 0.06, 0.03]}),
    ("box 30x80x50", {"kind": "box", "size_m": [0.03, 0.08, 0.05]}),
    ("cup 75", {"kind": "cylinder", "radius_m": 0.0375, "length_m": 0.095, "upright": True}),
    ("can lying 66", {"kind": "cylinder", "radius_m": 0.033, "length_m": 0.12, "upright": False}),
    ("ball 50", {"kind": "sphere", "radius_m": 0.025}),
    ("cone 70->30", {"kind": "frustum", "bottom_radius_m": 0.035, "top_radius_m": 0.015, "height_m": 0.08}),
    ("paper cup 50->80", {"kind": "frustum", "bottom_radius_m": 0.025, "top_radius_m": 0.04, "height_m": 0.095}),
    ("capsule 36x110", {"kind": "capsule", "radius_m": 0.018, "length_m": 0.11}),
    ("mug 80 + handle", {"kind": "mug", "radius_m": 0.04, "height_m": 0.09, "handle_m": [0.03, 0.01, 0.06]}),
]
POSES = [(0.3, (0.0, 0.0)), (1.1, (0.01, -0.008)), (2.4, (-0.012, 0.01))]
CONDITIONS = [
    ("clean", {}),
    ("0.5 mm", {"depth_sigma_m": 0.0005}),
    ("1 mm + 1 % flying", {"depth_sigma_m": 0.001, "flying_fraction": 0.01}),
    ("1 mm + 1 % flying + 5 % strays", {"depth_sigma_m": 0.001, "flying_fraction": 0.01, "outlier_fraction": 0.05}),
    ("2 mm + 5 % flying + 5 % strays", {"depth_sigma_m": 0.002, "flying_fraction": 0.05, "outlier_fraction": 0.05}),
]


def open3d_width_mm(points):
    """Open3D's answer: outlier removal, then the oriented box's smaller extent across z."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    cloud, _ = cloud.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
    box = cloud.get_oriented_bounding_box(robust=True)
    axes = np.asarray(box.R)
    across = np.argsort(np.abs(axes[2, :]))[:2]  # the two axes least along the approach
    return 1000.0 * float(np.min(np.asarray(box.extent)[across]))


def timed(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        value = f()
        times.append(time.perf_counter() - t0)
    return value, statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per cloud (median)")
    ap.add_argument("--markdown", action="store_true", help="print tables for BENCHMARKS.md")
    args = ap.parse_args()
    ours_t, o3d_t, sizes = [], [], []
    for cname, noise in CONDITIONS:
        rows = []
        for name, shape in SHAPES:
            truth = perception.shape_width_mm(shape)
            worst = [0.0, 0.0]
            for i, (yaw, offset) in enumerate(POSES):
                depth, mask, k = perception.synthetic_view(
                    shape, yaw_rad=yaw, offset_m=offset, noise=dict(noise, seed=i)
                )
                pts = perception.points_from_depth(depth, k, mask)
                ours, t1 = timed(lambda: perception.grasp_from_points(pts).width_mm, args.repeat)
                theirs, t2 = timed(lambda: open3d_width_mm(pts), args.repeat)
                ours_t.append(t1)
                o3d_t.append(t2)
                sizes.append(len(pts))
                for j, w in enumerate((ours, theirs)):
                    if abs(w - truth) > abs(worst[j]):
                        worst[j] = w - truth
            rows.append((name, truth, worst[0], worst[1]))
        print(f"\n{cname}: worst error over {len(POSES)} poses, mm (truth at the 30 mm closing depth)")
        if args.markdown:
            print("\n| shape | truth | deligrasp | Open3D |\n| --- | --- | --- | --- |")
            for name, truth, a, b in rows:
                mark = "**" if abs(a) < abs(b) else ""
                print(f"| {name} | {truth:.1f} | {mark}{a:+.2f}{mark} | {b:+.2f} |")
        else:
            for name, truth, a, b in rows:
                print(f"  {name:18} truth {truth:6.2f}  deligrasp {a:+6.2f}  Open3D {b:+7.2f}")
        closer = sum(abs(a) < abs(b) for _, _, a, b in rows)
        print(f"  deligrasp closer on {closer} of {len(rows)} shapes")
    ours_ms, o3d_ms = 1000 * statistics.median(ours_t), 1000 * statistics.median(o3d_t)
    print(
        f"\ntime per cloud (median over {len(ours_t)} clouds of {min(sizes)}-{max(sizes)} points): "
        f"deligrasp {ours_ms:.2f} ms, Open3D {o3d_ms:.2f} ms ({o3d_ms / ours_ms:.1f}x)"
    )


if __name__ == "__main__":
    main()
