"""Shared fixtures of the Python tests: synthetic point clouds."""

import numpy as np
import pytest


def box_surface(rng, size, n):
    """``n`` points uniform over the surface of a box of edge lengths ``size`` (m)."""
    size = np.asarray(size, dtype=float)
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    face = rng.choice(3, n, p=areas / areas.sum())
    p = (rng.random((n, 3)) - 0.5) * size
    side = np.where(rng.random(n) < 0.5, -0.5, 0.5)
    p[np.arange(n), face] = side * size[face]
    return p


def cylinder_surface(rng, radius, length, n):
    """Points on a cylinder's side and caps, axis along x (lying), metres."""
    t = rng.random(n) * 2 * np.pi
    x = (rng.random(n) - 0.5) * length
    p = np.stack([x, radius * np.cos(t), radius * np.sin(t)], axis=1)
    caps = rng.random(n) < 0.2
    r = radius * np.sqrt(rng.random(caps.sum()))
    p[caps, 0] = np.where(rng.random(caps.sum()) < 0.5, -length / 2, length / 2)
    p[caps, 1] = r * np.cos(t[caps])
    p[caps, 2] = r * np.sin(t[caps])
    return p


def yaw(points, angle, offset=(0.0, 0.0, 0.4)):
    c, s = np.cos(angle), np.sin(angle)
    r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return points @ r.T + np.asarray(offset)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
