"""Grasp from a point cloud: render what a palm camera sees of a box on the table,
segment it from depth alone, measure its width from the points, and grasp it in
simulation with that width.

    python examples/grasp_from_point_cloud.py
"""

import tempfile

import numpy as np

import deligrasp
from deligrasp import perception

# A 45 x 70 x 30 mm box (about an avocado's width), turned 0.6 rad, 25 cm below the camera.
depth, _, k = perception.synthetic_view({"kind": "box", "size_m": [0.045, 0.07, 0.03]}, yaw_rad=0.6)
depth = depth + np.random.default_rng(0).normal(0.0, 0.0003, depth.shape)  # sensor noise

mask = perception.DepthSegmenter(k).segment(None, depth, "avocado")
points = perception.points_from_depth(depth, k, mask)
target = perception.grasp_from_points(points, outlier_neighbors=8)
print(f"{len(points)} points: width {target.width_mm:.1f} mm, length {target.length_mm:.1f} mm,"
      f" centre {np.round(target.position, 3).tolist()} m, feasible {target.feasible}")
assert abs(target.width_mm - 45.0) < 2.0

with tempfile.TemporaryDirectory() as runs:
    result = deligrasp.grasp("avocado", points=points, log_dir=runs)
    print(f"{result.outcome}: final aperture {result.final_aperture_mm:.1f} mm, "
          f"contact {result.contact_force_n:.2f} N, k {result.measured_k_n_per_m or float('nan'):.0f} N/m")
    assert result.held
