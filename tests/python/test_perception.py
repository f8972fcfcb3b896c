"""Perception from Python: widths of synthetic objects, pinhole geometry, segmentation,
no copies, and errors for bad arrays."""

import numpy as np
import pytest

import deligrasp
from deligrasp import perception
from conftest import box_surface, cylinder_surface, yaw


def test_boxes_in_random_in_plane_rotations_within_1_mm(rng):
    for _ in range(40):
        w = rng.uniform(0.01, 0.09)
        size = (w, w * rng.uniform(1.0, 3.0), rng.uniform(0.01, 0.06))
        pts = yaw(box_surface(rng, size, 20000), rng.uniform(-np.pi, np.pi))
        t = perception.grasp_from_points(pts)
        assert abs(t.width_mm - w * 1000) < 1.0, (t.width_mm, w * 1000, size)
        assert t.feasible


def test_cylinders_in_random_in_plane_rotations_within_1_mm(rng):
    for _ in range(30):
        r = rng.uniform(0.005, 0.045)
        length = rng.uniform(2.5 * r, 0.15)
        angle = rng.uniform(-np.pi, np.pi)
        pts = yaw(cylinder_surface(rng, r, length, 20000), angle)
        # The whole cylinder's width: fingers reaching 30 mm down meet less of a wide one.
        t = perception.grasp_from_points(pts, closing_depth_m=None)
        assert abs(t.width_mm - 2000 * r) < 1.0, (t.width_mm, 2000 * r)
        # The closing axis is across the cylinder's axis.
        along = np.array([np.cos(angle), np.sin(angle), 0.0])
        assert abs(t.axes[0] @ along) < 0.02
        # Standing upright (axis along the approach): the width is the diameter too.
        upright = cylinder_surface(rng, r, length, 20000)[:, [1, 2, 0]]
        assert abs(perception.grasp_from_points(yaw(upright, angle)).width_mm - 2000 * r) < 1.0


def test_pose_and_frame(rng):
    pts = yaw(box_surface(rng, (0.03, 0.08, 0.02), 20000), 0.3, offset=(0.1, -0.2, 0.5))
    t = perception.grasp_from_points(pts)
    assert np.allclose(t.position, (0.1, -0.2, 0.5), atol=1e-3)
    assert np.allclose(t.axes @ t.axes.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(t.axes) == pytest.approx(1.0)
    assert np.allclose(t.axes[2], (0, 0, 1))
    x, y, z, w = t.orientation
    assert x * x + y * y + z * z + w * w == pytest.approx(1.0)
    assert abs(t.length_mm - 80) < 1 and abs(t.depth_mm - 20) < 1e-6


def test_wider_than_the_gripper_is_infeasible(rng):
    t = perception.grasp_from_points(box_surface(rng, (0.15, 0.3, 0.05), 5000))
    assert not t.feasible and t.width_mm > t.max_aperture_mm == 105.0
    assert perception.grasp_from_points(box_surface(rng, (0.15, 0.3, 0.05), 5000), max_aperture_mm=200).feasible


def test_points_from_depth_hand_computed_pinhole():
    # fx = 500, fy = 400, cx = 1, cy = 0.5; pixel (u, v) at depth z -> ((u-cx) z/fx, (v-cy) z/fy, z)
    depth = np.array([[1.0, 0.0, 2.0], [0.5, 1.5, 0.0]])
    pts = perception.points_from_depth(depth, (500.0, 400.0, 1.0, 0.5))
    expected = [
        [(0 - 1) * 1.0 / 500, (0 - 0.5) * 1.0 / 400, 1.0],
        [(2 - 1) * 2.0 / 500, (0 - 0.5) * 2.0 / 400, 2.0],
        [(0 - 1) * 0.5 / 500, (1 - 0.5) * 0.5 / 400, 0.5],
        [(1 - 1) * 1.5 / 500, (1 - 0.5) * 1.5 / 400, 1.5],
    ]
    assert np.allclose(pts, expected, rtol=0, atol=1e-15)
    mask = np.array([[0, 0, 1], [1, 0, 0]])
    assert np.allclose(perception.points_from_depth(depth, np.array([[500, 0, 1], [0, 400, 0.5], [0, 0, 1]]), mask), [expected[1], expected[2]])
    k = perception.Intrinsics(500.0, 400.0, 1.0, 0.5)
    assert perception.points_from_depth(depth, k).shape == (4, 3)


def test_depth_segmenter_on_a_rendered_table_scene():
    # A box off-centre and a sphere near the centre: the segmenter keeps the sphere,
    # or the box when pointed at it.
    box, box_mask, k = perception.synthetic_view({"kind": "box", "size_m": [0.04, 0.06, 0.03]}, offset_m=(0.09, 0.0), yaw_rad=0.5)
    ball, ball_mask, _ = perception.synthetic_view({"kind": "sphere", "radius_m": 0.02}, offset_m=(-0.01, 0.0))
    depth = np.minimum(box, ball)
    # Tilt the table a little and add sensor noise: the plane is fitted, not assumed.
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w]
    depth = depth + 0.00002 * (u - w / 2) + np.random.default_rng(0).normal(0, 0.0003, depth.shape)
    seg = perception.DepthSegmenter(k)
    assert isinstance(seg, perception.Segmenter)
    mask = seg.segment(None, depth, "ball")
    truth = ball_mask & ~box_mask
    iou = (mask & truth).sum() / (mask | truth).sum()
    assert iou > 0.9, iou
    cols, rows = np.nonzero(box_mask.T)
    at_box = perception.DepthSegmenter(k, pixel=(int(cols.mean()), int(rows.mean()))).segment(None, depth, "box")
    iou = (at_box & box_mask).sum() / (at_box | box_mask).sum()
    assert iou > 0.9, iou
    # The measured width of the segmented box (the tilt added above scales it ~2%).
    t = perception.grasp_from_points(perception.points_from_depth(depth, k, at_box), outlier_neighbors=8)
    assert abs(t.width_mm - 40) < 3.0, t.width_mm


def test_numpy_input_is_read_without_a_copy(rng, monkeypatch):
    pts = np.ascontiguousarray(box_surface(rng, (0.03, 0.05, 0.02), 1000))
    pts.setflags(write=False)  # a read-only view is fine
    seen = []
    real = deligrasp._native.grasp_from_points

    def spy(a, **kw):
        seen.append(a)
        return real(a, **kw)

    monkeypatch.setattr(deligrasp._native, "grasp_from_points", spy)
    perception.grasp_from_points(pts)
    assert seen[0] is pts  # the same object handed to Rust, no copy
    assert np.shares_memory(perception._points(pts), pts)
    # A strided (non-contiguous) view is copied once, and still gives the same answer.
    wide = np.zeros((1000, 6))
    wide[:, :3] = pts
    view = wide[:, :3]
    assert not view.flags.c_contiguous
    assert perception.grasp_from_points(view).width_mm == pytest.approx(perception.grasp_from_points(pts).width_mm)


@pytest.mark.parametrize(
    "points, words",
    [
        (np.zeros((10, 2)), ["points", "(N, 3)", "(10, 2)"]),
        (np.zeros(9), ["points", "(N, 3)"]),
        (np.zeros((0, 3)), ["points", "no points"]),
        (np.zeros((2, 3)), ["points", "at least 3"]),
        (np.array([[0, 0, 0], [1, 1, 1], [0, np.nan, 2]]), ["points", "NaN", "row 2, column 1"]),
        (np.array([[0, 0, 0], [1, 1, 1], [np.inf, 0, 2]]), ["points", "inf", "row 2"]),
        ([["a", "b", "c"]], ["points"]),
    ],
)
def test_bad_points_raise_value_error_naming_the_array(points, words):
    with pytest.raises(ValueError) as e:
        perception.grasp_from_points(points)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_depth_mask_and_intrinsics():
    k = (500.0, 500.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"depth: .*row 0, column 1"):
        perception.points_from_depth(np.array([[1.0, np.nan]]), k)
    with pytest.raises(ValueError, match="depth: .*empty"):
        perception.points_from_depth(np.zeros((0, 4)), k)
    with pytest.raises(ValueError, match="depth"):
        perception.points_from_depth(np.zeros(4), k)
    with pytest.raises(ValueError, match=r"depth: .*-1"):
        perception.points_from_depth(np.array([[1.0, -1.0]]), k)
    with pytest.raises(ValueError, match="depth: no pixel"):
        perception.points_from_depth(np.zeros((2, 2)), k)
    with pytest.raises(ValueError, match="mask: expected shape"):
        perception.points_from_depth(np.ones((2, 2)), k, np.ones((3, 2)))
    with pytest.raises(ValueError, match="intrinsics.fx"):
        perception.points_from_depth(np.ones((2, 2)), (0.0, 500.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="approach"):
        perception.grasp_from_points(np.eye(3), approach=(0, 0, 0))


def test_owl_sam_segmenter_needs_transformers_or_says_how_to_install():
    try:
        import transformers  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"deligrasp\[vision\]"):
            perception.OwlSamSegmenter()
        return
    pytest.skip("transformers is installed: the small random-model test is not written yet")


def test_a_noisy_view_of_a_cone_reads_its_width_at_the_closing_depth():
    # 30 mm down a cone-like frustum 30 mm across at the top and 70 at the base, 80 mm
    # tall: 45 mm. The footprint (the plain extent of every point) is the base, 70 mm.
    shape = {"kind": "frustum", "bottom_radius_m": 0.035, "top_radius_m": 0.015, "height_m": 0.08}
    noise = {"depth_sigma_m": 0.001, "flying_fraction": 0.01, "outlier_fraction": 0.02, "seed": 3}
    depth, mask, k = perception.synthetic_view(shape, yaw_rad=0.4, noise=noise)
    pts = perception.points_from_depth(depth, k, mask)
    assert perception.shape_width_mm(shape) == pytest.approx(45.0)
    assert perception.shape_width_mm(shape, closing_depth_m=None) == pytest.approx(70.0)
    t = perception.grasp_from_points(pts)
    assert abs(t.width_mm - 45.0) < 1.5, t
    assert 0.0 < t.width_uncertainty_mm < 3.0, t
    whole = perception.grasp_from_points(pts, closing_depth_m=None, remove_strays=False)
    assert whole.width_mm > 69.0, whole


def test_bad_noise_is_refused_by_name():
    with pytest.raises(ValueError, match="flying_fraction"):
        perception.synthetic_view({"kind": "sphere", "radius_m": 0.02}, noise={"flying_fraction": 2.0})
    with pytest.raises(ValueError, match="noise"):
        perception.synthetic_view({"kind": "sphere", "radius_m": 0.02}, noise={"sigma": 1.0})
