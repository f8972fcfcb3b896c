"""Perception: from a depth camera (or your own point cloud) to where and how wide to grasp.

- :func:`grasp_from_points`: the grasp target of an object's points (Rust; PCA across the
  approach direction and the oriented bounding box; ``width_mm`` is the extent along the
  closing axis).
- :func:`points_from_depth`: a depth image (metres) + pinhole intrinsics (+ mask) to
  camera-frame points in metres (Rust).
- :class:`Segmenter`: the protocol ``segment(rgb, depth, description) -> mask``;
  :class:`DepthSegmenter` needs only numpy (fit and remove the table plane, keep the
  cluster nearest the image centre or a given pixel); :class:`OwlSamSegmenter` uses
  OWL-ViT boxes and SAM masks through ``transformers`` (extra ``[vision]``).
- :func:`synthetic_view`: a ray-cast depth image of a box, cylinder or sphere on a table.
- :class:`RealSenseCamera`: frames from an Intel RealSense (extra ``[realsense]``).

Example::

    >>> import numpy as np
    >>> from deligrasp import perception
    >>> depth, mask, k = perception.synthetic_view({"kind": "box", "size_m": [0.03, 0.06, 0.02]})
    >>> pts = perception.points_from_depth(depth, k, mask)
    >>> round(perception.grasp_from_points(pts).width_mm)
    30
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Optional, Protocol, Sequence, Tuple, Union, runtime_checkable

import numpy as np

from . import _native

__all__ = [
    "GraspTarget",
    "Intrinsics",
    "grasp_from_points",
    "points_from_depth",
    "synthetic_view",
    "shape_width_mm",
    "Segmenter",
    "DepthSegmenter",
    "OwlSamSegmenter",
    "RealSenseCamera",
]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, pixels (OpenCV convention: column u, row v, pixel centres at
    integer coordinates)."""

    fx: float
    fy: float
    cx: float
    cy: float


IntrinsicsLike = Union[Intrinsics, Sequence[float], Dict[str, float], Any]


def _intrinsics(k: IntrinsicsLike) -> Tuple[float, float, float, float]:
    if isinstance(k, Intrinsics):
        return (k.fx, k.fy, k.cx, k.cy)
    if isinstance(k, dict):
        try:
            return (float(k["fx"]), float(k["fy"]), float(k["cx"]), float(k["cy"]))
        except KeyError as e:
            raise ValueError(f"intrinsics: missing {e.args[0]!r} (need fx, fy, cx, cy)") from None
    if all(hasattr(k, a) for a in ("fx", "fy", "ppx", "ppy")):  # pyrealsense2.intrinsics
        return (float(k.fx), float(k.fy), float(k.ppx), float(k.ppy))
    a = np.asarray(k, dtype=np.float64)
    if a.shape == (3, 3):  # a camera matrix K
        return (float(a[0, 0]), float(a[1, 1]), float(a[0, 2]), float(a[1, 2]))
    if a.shape == (4,):
        return tuple(float(v) for v in a)  # type: ignore[return-value]
    raise ValueError(
        f"intrinsics: expected Intrinsics, (fx, fy, cx, cy), a 3x3 K or a dict, got shape {a.shape}"
    )


@dataclass(frozen=True)
class GraspTarget:
    """Where and how wide to grasp.

    Attributes:
        width_mm: Extent along the closing axis, mm: the fingers must open past it.
        width_uncertainty_mm: About how far ``width_mm`` may be off, mm (two point
            spacings plus how far the fitted edges lie from the outermost points).
        length_mm: Extent along the fingers' faces, mm.
        depth_mm: Extent along the approach, mm.
        position: Centre of the oriented bounding box, metres (the points' frame).
        orientation: The grasp frame as a unit quaternion ``(x, y, z, w)``.
        axes: ``(3, 3)`` array of the grasp frame's axes as rows: closing, along the
            faces, approach.
        feasible: ``width_mm <= max_aperture_mm``.
        max_aperture_mm: The gripper's widest opening it was checked against, mm.
        point_count: Points used.
    """

    width_mm: float
    width_uncertainty_mm: float
    length_mm: float
    depth_mm: float
    position: Tuple[float, float, float]
    orientation: Tuple[float, float, float, float]
    axes: np.ndarray
    feasible: bool
    max_aperture_mm: float
    point_count: int

    @staticmethod
    def _from_dict(d: Dict[str, Any]) -> "GraspTarget":
        return GraspTarget(
            width_mm=float(d["width_mm"]),
            width_uncertainty_mm=float(d.get("width_uncertainty_mm", 0.0)),
            length_mm=float(d["length_mm"]),
            depth_mm=float(d["depth_mm"]),
            position=tuple(float(v) for v in d["position"]),  # type: ignore[arg-type]
            orientation=tuple(float(v) for v in d["orientation"]),  # type: ignore[arg-type]
            axes=np.asarray(d["axes"], dtype=np.float64),
            feasible=bool(d["feasible"]),
            max_aperture_mm=float(d["max_aperture_mm"]),
            point_count=int(d["point_count"]),
        )


def _points(points: Any) -> np.ndarray:
    try:
        a = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"points: expected an (N, 3) array of numbers: {e}") from None
    if a.ndim != 2 or a.shape[1:] != (3,):
        raise ValueError(f"points: expected an (N, 3) array of x, y, z in metres, got shape {a.shape}")
    # Read in place when it already is C-contiguous float64 (no copy), else one copy.
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


def grasp_from_points(
    points: Any,
    approach: Sequence[float] = (0.0, 0.0, 1.0),
    *,
    max_aperture_mm: Optional[float] = None,
    voxel_size_m: Optional[float] = None,
    outlier_neighbors: int = 0,
    outlier_std_ratio: float = 2.0,
    closing_depth_m: Optional[float] = 0.03,
    remove_strays: bool = True,
) -> GraspTarget:
    """The grasp target of an object's points.

    Strays and flying pixels are dropped (points with no neighbours at their own depth)
    and only the points within ``closing_depth_m`` of the object's top are kept: the
    part parallel fingers close on. PCA of those projected across ``approach`` gives the
    in-plane axes; the closing axis is the one with the smaller extent and ``width_mm``
    the extent along it (the oriented bounding box). A C-contiguous float64 array is
    read in place, without a copy, and the GIL is released while Rust computes.

    Args:
        points: ``(N, 3)`` array, metres, ``N >= 3``, finite.
        approach: Direction the gripper approaches along (camera z by default).
        max_aperture_mm: The gripper's widest opening (default: the MAGPIE's 105 mm).
        voxel_size_m: Downsample to voxels of this size first.
        outlier_neighbors: Neighbours of the statistical outlier filter (0: off).
        outlier_std_ratio: Standard deviations a point's neighbour distance may exceed the mean by.
        closing_depth_m: How far below the top the fingertips close, metres (``None``:
            the whole object's footprint).
        remove_strays: Drop stray points and flying pixels first, and fit each side's
            edge to the outline of the points (and, on a curved side, to its profile)
            rather than take the outermost point.

    Raises:
        ValueError: Wrong shape, NaN/inf (with the row), fewer than 3 points, a zero approach.

    Example::

        >>> import numpy as np
        >>> pts = np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.05, 0], [0.02, 0.05, 0.01]])
        >>> round(grasp_from_points(pts).width_mm, 3)
        20.0
    """
    a = _points(points)
    appr = tuple(float(v) for v in approach)
    if len(appr) != 3:
        raise ValueError(f"approach: expected 3 numbers, got {len(appr)}")
    return GraspTarget._from_dict(
        json.loads(
            _native.grasp_from_points(
                a,
                approach=appr,
                max_aperture_mm=max_aperture_mm,
                voxel_size_m=voxel_size_m,
                outlier_neighbors=int(outlier_neighbors),
                outlier_std_ratio=float(outlier_std_ratio),
                closing_depth_m=None if closing_depth_m is None else float(closing_depth_m),
                remove_strays=bool(remove_strays),
            )
        )
    )


def points_from_depth(depth: Any, intrinsics: IntrinsicsLike, mask: Optional[Any] = None) -> np.ndarray:
    """Camera-frame points (metres; x right, y down, z forward) of the pixels with a depth
    reading (``> 0``) that ``mask`` selects.

    Args:
        depth: ``(H, W)`` depth image in metres (``0`` = no reading; convert a uint16
            image with its depth scale first).
        intrinsics: :class:`Intrinsics`, ``(fx, fy, cx, cy)``, a 3x3 camera matrix, a dict,
            or a ``pyrealsense2.intrinsics``.
        mask: Optional ``(H, W)`` boolean (or 0/1) array of the object's pixels.

    Returns:
        ``(N, 3)`` float64 array.

    Raises:
        ValueError: Wrong shapes, NaN/inf/negative depths (with the pixel), bad intrinsics,
            no pixel with a reading.

    Example::

        >>> import numpy as np
        >>> points_from_depth(np.array([[1.0, 2.0]]), (100, 100, 0, 0)).tolist()
        [[0.0, 0.0, 1.0], [0.02, 0.0, 2.0]]
    """
    try:
        d = np.asarray(depth, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"depth: expected a (height, width) array of numbers: {e}") from None
    if d.ndim != 2:
        raise ValueError(f"depth: expected a (height, width) array, got shape {d.shape}")
    if d.size == 0:
        raise ValueError(f"depth: the image is empty (shape {d.shape})")
    d = np.ascontiguousarray(d)
    m = None
    if mask is not None:
        m = np.ascontiguousarray(np.asarray(mask).astype(bool, copy=False))
        if m.shape != d.shape:
            raise ValueError(f"mask: expected shape {d.shape} like depth, got {m.shape}")
    fx, fy, cx, cy = _intrinsics(intrinsics)
    return _native.points_from_depth(d, fx, fy, cx, cy, m)


def synthetic_view(
    shape: Dict[str, Any],
    *,
    yaw_rad: float = 0.0,
    offset_m: Tuple[float, float] = (0.0, 0.0),
    camera_height_m: float = 0.25,
    width: int = 640,
    height: int = 480,
    fx: float = 600.0,
    fy: float = 600.0,
    noise: Optional[Dict[str, Any]] = None,
) -> Tuple[np.ndarray, np.ndarray, Intrinsics]:
    """A ray-cast depth image (metres) of one object on a table, seen from straight above.

    Args:
        shape: ``{"kind": "box", "size_m": [x, y, z]}``, ``{"kind": "cylinder",
            "radius_m": r, "length_m": l, "upright": True}``, ``{"kind": "sphere",
            "radius_m": r}``, ``{"kind": "frustum", "bottom_radius_m": rb,
            "top_radius_m": rt, "height_m": h}``, ``{"kind": "capsule", "radius_m": r,
            "length_m": l}`` or ``{"kind": "mug", "radius_m": r, "height_m": h,
            "handle_m": [reach, thickness, height]}``.
        yaw_rad: The object's turn about the vertical.
        offset_m: Where it stands on the table relative to the point under the camera.
        camera_height_m: Camera height above the table.
        width, height: Image size, pixels.
        fx, fy: Focal lengths, pixels (principal point at the image centre).
        noise: A depth camera's errors: ``{"depth_sigma_m": 0.001, "flying_fraction":
            0.01, "outlier_fraction": 0.0, "seed": 0}`` (any of the keys; none by default).

    Returns:
        ``(depth, mask, intrinsics)``: ``(H, W)`` float64 depths (the table at
        ``camera_height_m``), ``(H, W)`` bool mask of the object, and the intrinsics.
    """
    depth, mask, k = _native.synthetic_view(
        json.dumps(shape),
        yaw_rad=float(yaw_rad),
        offset_m=(float(offset_m[0]), float(offset_m[1])),
        camera_height_m=float(camera_height_m),
        width=int(width),
        height=int(height),
        fx=float(fx),
        fy=float(fy),
        noise_json=None if noise is None else json.dumps(noise),
    )
    return depth, mask, Intrinsics(*k)


def shape_width_mm(shape: Dict[str, Any], closing_depth_m: Optional[float] = 0.03) -> float:
    """The true width, mm, of a :func:`synthetic_view` shape that a top-down grasp meets
    with its fingertips ``closing_depth_m`` below the object's top (the widest part the
    fingers pass); ``None``: the whole object's smaller horizontal extent.

    Example::

        >>> cone = {"kind": "frustum", "bottom_radius_m": 0.035, "top_radius_m": 0.015, "height_m": 0.08}
        >>> round(shape_width_mm(cone), 6), round(shape_width_mm(cone, None), 6)
        (45.0, 70.0)
    """
    return float(
        _native.shape_width_mm(
            json.dumps(shape), None if closing_depth_m is None else float(closing_depth_m)
        )
    )


@runtime_checkable
class Segmenter(Protocol):
    """Anything that finds the described object in an RGB-D frame."""

    def segment(self, rgb: Optional[np.ndarray], depth: np.ndarray, description: str) -> np.ndarray:
        """Returns an ``(H, W)`` boolean mask of ``description``'s pixels."""
        ...


class DepthSegmenter:
    """Segments the object nearest a pixel from depth alone (numpy only).

    Fits the table plane with RANSAC over the back-projected pixels, removes everything
    within ``plane_tolerance_m`` of it (and below it), groups the remaining pixels into
    4-connected clusters whose neighbouring depths differ by less than ``join_m``, and
    keeps the cluster nearest ``pixel`` (default: the image centre).

    Args:
        intrinsics: The depth camera's intrinsics.
        plane_tolerance_m: Points this close to the table plane are table.
        join_m: Neighbouring pixels whose depths differ by less join one cluster.
        min_pixels: Smaller clusters are ignored as noise.
        pixel: ``(u, v)`` = (column, row) to pick the nearest cluster to.
        iterations: RANSAC iterations.
        seed: RANSAC seed (deterministic by default).

    Example::

        >>> depth, truth, k = synthetic_view({"kind": "sphere", "radius_m": 0.02})
        >>> mask = DepthSegmenter(k).segment(None, depth, "ball")
        >>> bool((mask == truth).mean() > 0.99)
        True
    """

    def __init__(
        self,
        intrinsics: IntrinsicsLike,
        *,
        plane_tolerance_m: float = 0.004,
        join_m: float = 0.01,
        min_pixels: int = 20,
        pixel: Optional[Tuple[int, int]] = None,
        iterations: int = 200,
        seed: int = 0,
    ) -> None:
        self.intrinsics = _intrinsics(intrinsics)
        self.plane_tolerance_m = float(plane_tolerance_m)
        self.join_m = float(join_m)
        self.min_pixels = int(min_pixels)
        self.pixel = pixel
        self.iterations = int(iterations)
        self.seed = int(seed)

    def _plane(self, pts: np.ndarray) -> Tuple[np.ndarray, float]:
        rng = np.random.default_rng(self.seed)
        n = len(pts)
        sample = pts if n <= 20000 else pts[rng.choice(n, 20000, replace=False)]
        best = (np.array([0.0, 0.0, 1.0]), 0.0, -1)
        for _ in range(self.iterations):
            a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
            normal = np.cross(b - a, c - a)
            norm = np.linalg.norm(normal)
            if norm < 1e-12:
                continue
            normal /= norm
            d = -normal @ a
            inliers = int((np.abs(sample @ normal + d) < self.plane_tolerance_m).sum())
            if inliers > best[2]:
                best = (normal, d, inliers)
        normal, d, _ = best
        # Refine by least squares over the inliers.
        inl = sample[np.abs(sample @ normal + d) < self.plane_tolerance_m]
        if len(inl) >= 3:
            centre = inl.mean(axis=0)
            _, _, vt = np.linalg.svd(inl - centre, full_matrices=False)
            normal = vt[2]
            d = -normal @ centre
        # Orient the normal towards the camera (origin): objects are on that side.
        if d < 0:
            normal, d = -normal, -d
        return normal, float(d)

    def segment(self, rgb: Optional[np.ndarray], depth: np.ndarray, description: str = "") -> np.ndarray:
        """The mask of the object nearest the chosen pixel (``rgb`` and ``description``
        are not used; they are there for the :class:`Segmenter` protocol)."""
        d = np.asarray(depth, dtype=np.float64)
        if d.ndim != 2 or d.size == 0:
            raise ValueError(f"depth: expected a non-empty (height, width) array, got shape {d.shape}")
        if not np.isfinite(d).all():
            raise ValueError("depth: contains NaN or inf; mark pixels without a reading with 0")
        h, w = d.shape
        fx, fy, cx, cy = self.intrinsics
        v, u = np.mgrid[0:h, 0:w]
        valid = d > 0
        if valid.sum() < 3:
            raise ValueError("depth: fewer than 3 pixels have a reading (> 0)")
        pts = np.stack([(u - cx) * d / fx, (v - cy) * d / fy, d], axis=-1)
        normal, off = self._plane(pts[valid])
        height = pts @ normal + off  # > 0: towards the camera, above the table
        fg = valid & (height > self.plane_tolerance_m)
        labels = _components(fg, d, self.join_m)
        ids, counts = np.unique(labels[labels > 0], return_counts=True)
        ids = ids[counts >= self.min_pixels]
        if len(ids) == 0:
            return np.zeros((h, w), dtype=bool)
        pu, pv = self.pixel if self.pixel is not None else ((w - 1) / 2.0, (h - 1) / 2.0)
        best, best_d = ids[0], np.inf
        for i in ids:
            rows, cols = np.nonzero(labels == i)
            dist = np.min((cols - pu) ** 2 + (rows - pv) ** 2)
            if dist < best_d:
                best, best_d = i, dist
        return labels == best


def _components(fg: np.ndarray, depth: np.ndarray, join_m: float) -> np.ndarray:
    """4-connected labels of ``fg`` joining neighbours whose depths differ by < join_m
    (union-find over the pixel grid, vectorised edges)."""
    h, w = fg.shape
    parent = np.arange(h * w)

    def find(x: np.ndarray) -> np.ndarray:
        while True:
            px = parent[x]
            if np.array_equal(px, x):
                return x
            parent[x] = parent[px]
            x = parent[x]

    idx = np.arange(h * w).reshape(h, w)
    edges = []
    right = fg[:, :-1] & fg[:, 1:] & (np.abs(depth[:, :-1] - depth[:, 1:]) < join_m)
    edges.append((idx[:, :-1][right], idx[:, 1:][right]))
    down = fg[:-1, :] & fg[1:, :] & (np.abs(depth[:-1, :] - depth[1:, :]) < join_m)
    edges.append((idx[:-1, :][down], idx[1:, :][down]))
    a = np.concatenate([e[0] for e in edges])
    b = np.concatenate([e[1] for e in edges])
    # Iterate min-label propagation until stable (hooks both ends to the smaller root).
    while len(a):
        ra, rb = find(a), find(b)
        differ = ra != rb
        if not differ.any():
            break
        lo, hi = np.minimum(ra[differ], rb[differ]), np.maximum(ra[differ], rb[differ])
        np.minimum.at(parent, hi, lo)
        a, b = a[differ], b[differ]
    roots = find(np.arange(h * w))
    labels = np.where(fg.ravel(), roots + 1, 0).reshape(h, w)
    return labels


class OwlSamSegmenter:
    """OWL-ViT finds the described object's box, SAM masks it (the paper's perception).

    Needs ``transformers`` and ``torch`` (``pip install "deligrasp[vision]"``). Models are
    loaded by name (or passed in, e.g. small randomly initialised ones for tests);
    nothing is downloaded until a name is loaded.

    Args:
        detector: Hugging Face name of an OWL-ViT model, or a loaded
            ``OwlViTForObjectDetection``.
        segmenter: Name of a SAM model, or a loaded ``SamModel``.
        detector_processor, segmenter_processor: The matching processors (loaded by
            name when the models are given by name).
        threshold: Lowest detection score accepted.
        device: Torch device.
    """

    def __init__(
        self,
        detector: Any = "google/owlvit-base-patch32",
        segmenter: Any = "facebook/sam-vit-base",
        *,
        detector_processor: Any = None,
        segmenter_processor: Any = None,
        threshold: float = 0.1,
        device: str = "cpu",
    ) -> None:
        try:
            import transformers
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError('OwlSamSegmenter needs transformers: pip install "deligrasp[vision]"') from e
        if isinstance(detector, str):
            detector_processor = detector_processor or transformers.OwlViTProcessor.from_pretrained(detector)
            detector = transformers.OwlViTForObjectDetection.from_pretrained(detector)
        if isinstance(segmenter, str):
            segmenter_processor = segmenter_processor or transformers.SamProcessor.from_pretrained(segmenter)
            segmenter = transformers.SamModel.from_pretrained(segmenter)
        if detector_processor is None or segmenter_processor is None:
            raise ValueError("detector_processor and segmenter_processor are needed with loaded models")
        self.detector = detector.to(device).eval()
        self.segmenter = segmenter.to(device).eval()
        self.detector_processor = detector_processor
        self.segmenter_processor = segmenter_processor
        self.threshold = float(threshold)
        self.device = device

    def detect(self, rgb: np.ndarray, description: str) -> Optional[Tuple[float, float, float, float]]:
        """The best box ``(x0, y0, x1, y1)`` in pixels for ``description``, or ``None``."""
        import torch

        img = np.asarray(rgb)
        if img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f"rgb: expected an (H, W, 3) image, got shape {img.shape}")
        inputs = self.detector_processor(text=[[description]], images=img, return_tensors="pt").to(self.device)
        with torch.no_grad():
            out = self.detector(**inputs)
        logits = out.logits[0].max(dim=-1).values.sigmoid()
        best = int(logits.argmax())
        if float(logits[best]) < self.threshold:
            return None
        cx, cy, bw, bh = out.pred_boxes[0, best].tolist()  # normalised centre format
        h, w = img.shape[:2]
        return ((cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h)

    def segment(self, rgb: Optional[np.ndarray], depth: np.ndarray, description: str) -> np.ndarray:
        """The mask of ``description`` (all ``False`` when it is not found)."""
        import torch

        if rgb is None:
            raise ValueError("rgb: OwlSamSegmenter needs the colour image")
        img = np.asarray(rgb)
        h, w = img.shape[:2]
        box = self.detect(img, description)
        if box is None:
            return np.zeros((h, w), dtype=bool)
        inputs = self.segmenter_processor(img, input_boxes=[[list(box)]], return_tensors="pt").to(self.device)
        with torch.no_grad():
            out = self.segmenter(**inputs, multimask_output=False)
        masks = self.segmenter_processor.image_processor.post_process_masks(
            out.pred_masks.cpu(), inputs["original_sizes"].cpu(), inputs["reshaped_input_sizes"].cpu()
        )
        return np.asarray(masks[0][0, 0], dtype=bool)


class RealSenseCamera:
    """Aligned colour and depth frames from an Intel RealSense (``pip install
    "deligrasp[realsense]"``).

    Example::

        with RealSenseCamera() as cam:
            rgb, depth_m, k = cam.capture()
            mask = DepthSegmenter(k).segment(rgb, depth_m, "cup")
            target = grasp_from_points(points_from_depth(depth_m, k, mask))
    """

    def __init__(self, width: int = 640, height: int = 480, fps: int = 30) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError as e:  # pragma: no cover - needs the camera's library
            raise ImportError('RealSenseCamera needs pyrealsense2: pip install "deligrasp[realsense]"') from e
        self._rs = rs
        self._pipeline = rs.pipeline()
        self._config = rs.config()
        self._config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        self._config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        self._align = rs.align(rs.stream.color)
        self._profile = None

    def __enter__(self) -> "RealSenseCamera":
        self._profile = self._pipeline.start(self._config)
        return self

    def __exit__(self, *exc: Any) -> None:
        self._pipeline.stop()
        self._profile = None

    def capture(self) -> Tuple[np.ndarray, np.ndarray, Intrinsics]:
        """``(rgb (H, W, 3) uint8, depth (H, W) metres, intrinsics of the colour stream)``."""
        if self._profile is None:
            raise RuntimeError("RealSenseCamera: use it in a `with` block (the stream is not started)")
        frames = self._align.process(self._pipeline.wait_for_frames())
        depth, color = frames.get_depth_frame(), frames.get_color_frame()
        scale = self._profile.get_device().first_depth_sensor().get_depth_scale()
        k = color.profile.as_video_stream_profile().intrinsics
        return (
            np.asanyarray(color.get_data()).copy(),
            np.asanyarray(depth.get_data()).astype(np.float64) * scale,
            Intrinsics(k.fx, k.fy, k.ppx, k.ppy),
        )
