"""grasp_from_points on 100,000 points: the Rust implementation (through the Python
binding, numpy array read in place) against the same computation written in numpy.

    python benches/perception_vs_numpy.py [--points N] [--repeat R]

Both run in this one process on the same points; the script prints the median of each
and the ratio (target: Rust at least 5x faster). Needs `pip install .` first.
"""

import argparse
import time

import numpy as np

from deligrasp import perception

REFINE_RAD = np.deg2rad(3.0)
ISOTROPIC_RATIO = 0.5


def extent(uv, t):
    v = np.cos(t) * uv[:, 0] + np.sin(t) * uv[:, 1]
    return v.max() - v.min()


def min_extent_angle(uv, near):
    """Golden-section search of the smallest in-plane extent, as in the Rust crate."""
    if near is None:
        angles = np.arange(36) * np.deg2rad(5.0)
        best = angles[np.argmin([extent(uv, t) for t in angles])]
        a, b = best - np.deg2rad(5.0), best + np.deg2rad(5.0)
    else:
        a, b = near - REFINE_RAD, near + REFINE_RAD
    g = (np.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = extent(uv, x1), extent(uv, x2)
    while b - a > 1e-5:
        if f1 <= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - g * (b - a)
            f1 = extent(uv, x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + g * (b - a)
            f2 = extent(uv, x2)
    return (a + b) / 2.0


def grasp_width_numpy(points, approach=(0.0, 0.0, 1.0)):
    """The same algorithm as deligrasp-perception's grasp_from_xyz, in numpy."""
    p = np.asarray(points, dtype=np.float64)
    if not np.isfinite(p).all():
        raise ValueError("points: not finite")
    a = np.asarray(approach, dtype=np.float64)
    a = a / np.linalg.norm(a)
    c = p.mean(axis=0)
    d = p - c
    cov = d.T @ d / len(p)
    helper = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    b1 = helper - a * (a @ helper)
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(a, b1)
    m11, m12, m22 = b1 @ cov @ b1, b1 @ cov @ b2, b2 @ cov @ b2
    theta = 0.5 * np.arctan2(2 * m12, m11 - m22)
    disc = np.sqrt((m11 - m22) ** 2 + 4 * m12 * m12)
    l_max, l_min = (m11 + m22 + disc) / 2, (m11 + m22 - disc) / 2
    uv = np.stack([d @ b1, d @ b2], axis=1)
    near = None if l_min > ISOTROPIC_RATIO * l_max else theta + np.pi / 2
    theta = min_extent_angle(uv, near) + np.pi / 2
    major = b1 * np.cos(theta) + b2 * np.sin(theta)
    minor = np.cross(a, major)
    axes = np.stack([minor, major, a])
    proj = d @ axes.T
    lo, hi = proj.min(axis=0), proj.max(axis=0)
    ext = hi - lo
    return 1000.0 * min(ext[0], ext[1])


def median_time(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.points
    local = np.stack([rng.uniform(-0.02, 0.02, n), rng.uniform(-0.04, 0.04, n), rng.uniform(0, 0.03, n)], axis=1)
    c, s = np.cos(0.5), np.sin(0.5)
    pts = np.ascontiguousarray(local @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [0, 0, 0.3])
    # The plain extent, which the numpy code computes (no closing depth, no stray filter).
    plain = dict(closing_depth_m=None, remove_strays=False)
    w_rust = perception.grasp_from_points(pts, **plain).width_mm
    w_numpy = grasp_width_numpy(pts)
    assert abs(w_rust - w_numpy) < 1e-3, (w_rust, w_numpy)
    t_rust = median_time(lambda: perception.grasp_from_points(pts, **plain), args.repeat)
    t_numpy = median_time(lambda: grasp_width_numpy(pts), args.repeat)
    print(f"grasp_from_points, {n} points (width {w_rust:.3f} mm both), median of {args.repeat}:")
    print(f"  rust (deligrasp.perception): {t_rust * 1e3:8.3f} ms")
    print(f"  numpy                      : {t_numpy * 1e3:8.3f} ms")
    print(f"  ratio numpy / rust         : {t_numpy / t_rust:8.1f}x (target >= 5x)")


if __name__ == "__main__":
    main()
