"""deligrasp: LLM-parameterised delicate grasping (the DeliGrasp method) from Python.

The Rust runtime plans a grasp from a description (estimates of mass, friction and
stiffness -> minimum force and force ramp), runs the adaptive controller on a simulated
or real MAGPIE gripper, and records every run to an MCAP log. This package exposes it
with numpy in and out::

    import deligrasp
    result = deligrasp.grasp("raspberry", log_dir="runs")          # simulated MAGPIE
    log = deligrasp.read_log(result.log_path)
    print(result.held, log.samples["contact_force_n"].max())
    target = deligrasp.perception.grasp_from_points(points)         # (N, 3) metres
    print(target.width_mm)

Units are in the names: ``_mm``, ``_n`` (newtons), ``_m``, ``_s``, ``k_n_per_m``.
Bad input raises :class:`ValueError` naming the argument; hardware faults raise
:class:`GripperError` (or a subclass), with the same messages as the ``deligrasp`` CLI.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field, fields
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _native
from ._native import (
    GripperConnectionError,
    GripperError,
    GripperTimeoutError,
    Magpie,
    ServoFaultError,
    SimGripper,
    UrArm,
    WrongModelError,
)
from . import perception
from .perception import GraspTarget

__version__: str = _native.__version__

__all__ = [
    "grasp",
    "plan",
    "read_log",
    "catalog",
    "GraspResult",
    "GraspPlan",
    "Log",
    "GraspTarget",
    "SimGripper",
    "Magpie",
    "UrArm",
    "GripperError",
    "GripperTimeoutError",
    "ServoFaultError",
    "GripperConnectionError",
    "WrongModelError",
    "perception",
]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class GraspResult:
    """How one grasp went (the document ``deligrasp grasp --json`` prints).

    Attributes:
        held: ``True`` when the object was lifted and held (or a check completed).
        outcome: ``held``, ``checked``, ``slipped``, ``damaged``, ``infeasible`` or
            ``aborted``.
        log_path: The MCAP run log written, or ``None`` with ``log=False``.
        final_aperture_mm: Distance between the fingers at the end, mm.
        contact_force_n: Contact force when the controller stopped closing, N.
        measured_k_n_per_m: The object's stiffness measured while closing, N/m (``None``
            when too few samples were in contact).
        plan: The plan that ran: estimates, controller inputs, clamps (a dict).
        report: The controller's full report (steps, timings, ...; a dict).
        target: What perception measured: from ``points``, or, in simulation without
            ``width_mm``, from a synthetic camera view of the catalog object. ``None``
            when ``width_mm`` was given, on hardware without ``points``, or for an object
            the catalog does not know.
    """

    held: bool
    outcome: str
    log_path: Optional[str]
    final_aperture_mm: float
    contact_force_n: float
    measured_k_n_per_m: Optional[float]
    plan: Dict[str, Any]
    report: Dict[str, Any]
    target: Optional[GraspTarget] = None


def _num(v: Any) -> float:
    """A JSON number (``"NaN"`` and ``"Infinity"`` arrive as strings), NaN for ``null``."""
    return float("nan") if v is None else float(v)


def _opt_num(v: Any) -> Optional[float]:
    """A JSON number as :func:`_num` reads it, but ``None`` stays ``None`` (absent)."""
    return None if v is None else float(v)


def _floats(points: Any, name: str, ndim: int) -> np.ndarray:
    """``points`` as a C-contiguous float64 array, without a copy when it already is one."""
    try:
        a = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an array of numbers: {e}") from None
    if a.ndim != ndim:
        want = "(N, 3)" if name == "points" else "(height, width)"
        raise ValueError(f"{name}: expected a {ndim}-d array {want}, got shape {a.shape}")
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    return a


def grasp(
    description: str,
    *,
    verb: str = "pick",
    gripper: Optional[Union[SimGripper, Magpie]] = None,
    points: Optional[Any] = None,
    width_mm: Optional[float] = None,
    log_dir: Optional[PathLike] = None,
    log: bool = True,
    seed: Optional[int] = None,
    config: Optional[PathLike] = None,
    hold_s: Optional[float] = None,
    approach: Sequence[float] = (0.0, 0.0, 1.0),
    strategy: str = "dg",
    mass_g: Optional[float] = None,
    friction_coefficient: Optional[float] = None,
    k_n_per_m: Optional[float] = None,
    dx_mm: Optional[float] = None,
    spring_constant_n_per_m: Optional[float] = None,
    arm: Optional[Any] = None,
    arm_timeout_s: float = 1.0,
    depth: Optional[PathLike] = None,
    intrinsics: Optional[PathLike] = None,
    mask: Optional[PathLike] = None,
) -> GraspResult:
    """Plans and runs one grasp of ``description``, like ``deligrasp grasp``.

    Args:
        description: The object in words (``"raspberry"``, ``"paper cup filled with water"``).
        verb: ``"pick"`` lifts and holds; ``"check ..."`` closes to the force and opens.
        gripper: A :class:`SimGripper` (default: simulating the described object) or an
            open :class:`Magpie`.
        points: The object's points, an ``(N, 3)`` array in metres (camera frame), or
            the path (``str`` or ``os.PathLike``) of a point-cloud file: ``.ply`` (ASCII
            or binary; vertex x, y, z float or double), ``.pcd`` (ascii or binary; x, y,
            z of TYPE F) or ``.npy`` (an ``(N, 3)`` float32/float64 array), read by the
            same Rust readers as ``deligrasp grasp --points``. Their width across the
            closing axis becomes the plan's width, and they go into the run log.
        depth: Instead of ``points``, the path of a 16-bit grayscale depth PNG (a
            RealSense z16 frame) in units of ``intrinsics``' ``depth_scale_m`` (0 = no
            reading), as ``--depth``.
        intrinsics: With ``depth``: the camera's TOML file, ``fx``, ``fy``, ``cx``,
            ``cy`` in pixels and ``depth_scale_m``, metres per depth unit (default 0.001).
        mask: With ``depth``: an 8-bit grayscale PNG of its size, non-zero = the object
            (default: the table plane removed, the cluster nearest the image centre).
        width_mm: The object's width, mm (overrides ``points`` and the catalog).
        log_dir: Directory of the run log (default ``runs``), ``<UTC time>_<object>.mcap``.
        log: Write a run log.
        seed: Simulator seed (default: the SimGripper's, else 0).
        config: A ``deligrasp.toml`` (default: ``./deligrasp.toml`` if present).
        hold_s: How long to hold after lifting, s.
        approach: The approach direction in the points' frame.
        strategy: ``"dg"`` (DeliGrasp), ``"dg_direct"``, one of the paper's baselines
            (``"in_place_2n"``, ...) or ``"dg_plus"`` and its single improvements
            (``"dg_plus_measured_k"``, ...): any name ``deligrasp grasp --help`` lists.
        mass_g: Estimated mass, g (overrides the catalog's, as ``--mass-g``).
        friction_coefficient: Estimated friction coefficient (``--mu``).
        k_n_per_m: Estimated spring constant, N/m (``--k-n-per-m``).
        dx_mm: Closing step, mm (``--dx-mm``). For an object the catalog does not
            know, give the three estimates and ``width_mm``.
        spring_constant_n_per_m: The former name of ``k_n_per_m``; still accepted, with
            a :class:`DeprecationWarning`.
        arm: The arm carrying a :class:`Magpie`: a :class:`UrArm`, or any object with
            ``start_move(delta_mm, speed_mm_per_s, accel_m_per_s2)`` (start a straight move
            by ``delta_mm`` = (x, y, z) mm, z up, and return once under way),
            ``state() -> (position_mm, moving)`` and ``stop()``. The grasp lifts through
            it by ``[controller.lift]`` within ``[arm]``, holds, sets the object down and
            opens; an exception in it (its traceback in the error) or a call that takes
            longer than ``arm_timeout_s`` ends the grasp as a :class:`GripperError` with
            the gripper left safe.
        arm_timeout_s: How long each call on ``arm`` may take, s.

    Returns:
        A :class:`GraspResult`.

    Raises:
        ValueError: Bad input (unknown object without estimates, bad points, a file
            that cannot be read or used: the message starts with its path), naming it.
        GripperError: The gripper failed.
        KeyboardInterrupt: Ctrl-C during the grasp (the log is finished first).

    Example::

        >>> r = deligrasp.grasp("raspberry", log=False)
        >>> r.held, r.outcome
        (True, 'held')
    """
    points_file = None
    if isinstance(points, (str, os.PathLike)):
        points_file, points = os.fspath(points), None
    pts = None if points is None else _floats(points, "points", 2)
    if spring_constant_n_per_m is not None:
        if k_n_per_m is not None:
            raise ValueError(
                "spring_constant_n_per_m is the former name of k_n_per_m: give only k_n_per_m"
            )
        warnings.warn(
            "spring_constant_n_per_m is now k_n_per_m", DeprecationWarning, stacklevel=2
        )
        k_n_per_m = spring_constant_n_per_m
    doc = json.loads(
        _native.grasp(
            description,
            verb=verb,
            gripper=gripper,
            points=pts,
            width_mm=width_mm,
            log_dir=None if log_dir is None else os.fspath(log_dir),
            log=log,
            seed=seed,
            config=None if config is None else os.fspath(config),
            hold_s=hold_s,
            approach=tuple(float(v) for v in approach),
            strategy=strategy,
            mass_g=mass_g,
            friction_coefficient=friction_coefficient,
            k_n_per_m=k_n_per_m,
            dx_mm=dx_mm,
            arm=arm,
            arm_timeout_s=arm_timeout_s,
            points_file=points_file,
            depth=None if depth is None else os.fspath(depth),
            intrinsics=None if intrinsics is None else os.fspath(intrinsics),
            mask=None if mask is None else os.fspath(mask),
        )
    )
    report = doc["report"]
    stiffness = report.get("stiffness") or {}
    target = doc.get("target")
    return GraspResult(
        held=bool(doc["held"]),
        outcome=doc["outcome"],
        log_path=doc.get("log_path"),
        final_aperture_mm=_num(report.get("final_aperture_mm")),
        contact_force_n=_num(report.get("contact_force_n")),
        measured_k_n_per_m=stiffness.get("k_n_per_m"),
        plan=doc["plan"],
        report=report,
        target=None if target is None else GraspTarget._from_dict(target),
    )


@dataclass(frozen=True)
class GraspPlan:
    """A plan, with the same fields as ``deligrasp plan --json``.

    Estimates: ``mass_g``, ``friction_coefficient``, ``k_n_per_m`` (``None``
    for a direct plan), ``weight`` and ``compliance`` classes; controller inputs:
    ``goal_aperture_mm``, ``start_aperture_mm``, ``dx_mm``,
    ``df_n``, ``f_min_n`` (``F_min = m g / mu``),
    ``required_force_n``, ``target_force_n``; ``feasible``; every ``clamps`` entry;
    provenance (``source``, ``variant``, ``model``, ensemble counts, and for a JSON
    answer ``structured_output``: the form it was asked in and why) and ``warnings``.
    ``raw`` is the whole JSON object.
    """

    description: str
    verb: str
    variant: str
    source: str
    model: str
    grasp_description: str
    complete_grasp: bool
    weight: Any
    compliance: Any
    mass_g: Optional[float]
    friction_coefficient: Optional[float]
    k_n_per_m: Optional[float]
    goal_aperture_mm: float
    start_aperture_mm: float
    dx_mm: float
    df_n: float
    llm_df_n: Optional[float]
    f_min_n: Optional[float]
    required_force_n: float
    target_force_n: float
    force_deviation: Any
    feasible: bool
    clamps: List[Dict[str, Any]]
    samples_requested: int
    samples_valid: int
    repairs: int
    agreement: List[Dict[str, Any]]
    llm_ms: float
    structured_output: Optional[Dict[str, Any]]
    warnings: List[str]
    raw: Dict[str, Any] = field(repr=False, default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        # Attributes under the names they had before the project-wide ones.
        current = _FORMER_PLAN_NAMES.get(name)
        if current is None:
            raise AttributeError(f"GraspPlan has no attribute {name!r}")
        warnings.warn(f"GraspPlan.{name} is now {current}", DeprecationWarning, stacklevel=2)
        return getattr(self, current)


_FORMER_PLAN_NAMES = {
    "spring_constant_n_per_m": "k_n_per_m",
    "slip_closure_mm": "dx_mm",
    "slip_force_increase_n": "df_n",
    "llm_slip_force_increase_n": "llm_df_n",
}


# GraspPlan's number fields: decoded with _opt_num, so "Infinity" arrives as a float.
_PLAN_NUMBERS = frozenset(
    f.name for f in fields(GraspPlan) if f.type in ("float", "Optional[float]")
)


def plan(
    description: str,
    *,
    verb: str = "pick",
    response_text: Optional[str] = None,
    width_mm: Optional[float] = None,
    variant: Optional[str] = None,
    format: Optional[str] = None,
    config: Optional[PathLike] = None,
    llm_base_url: Optional[str] = None,
    model: Optional[str] = None,
    samples: Optional[int] = None,
    no_cache: bool = False,
    refresh: bool = False,
    api_key_env: Optional[str] = None,
    temperature: Optional[float] = None,
    json_mode: Optional[str] = None,
    max_tokens: Optional[int] = None,
    llm_timeout_s: Optional[float] = None,
) -> GraspPlan:
    """Plans a grasp without moving anything, like ``deligrasp plan --json``.

    Plans through the property cache (seeded with the paper's estimates), then the LLM
    configured in ``[planner]`` (or ``llm_base_url``). With ``response_text`` it parses
    that saved LLM answer instead (nothing the model wrote is executed).

    Args:
        description: The object in words.
        verb: The grasp verb.
        response_text: A saved LLM answer to parse instead of asking.
        width_mm: Object width across the fingers, mm (default: the catalog's).
        variant: Prompt variant ``dg``, ``cot`` or ``direct``.
        format: Answer format ``text`` or ``json``.
        config: A ``deligrasp.toml``.
        llm_base_url: Base URL of an OpenAI-compatible API.
        model: Model name.
        samples: Answers to combine (the mode of each estimate).
        no_cache: Neither read nor write the property cache.
        refresh: Ask the LLM even when the cache has an answer.
        api_key_env: Environment variable holding the API key (never printed).
        temperature: Sampling temperature, 0 to 2.
        json_mode: How a JSON answer's schema is sent: ``auto`` (ask the server once,
            remember its answer), ``json_schema``, ``json_object`` or ``prompt``.
        max_tokens: Most tokens an answer may take (default: sized to the prompt).
        llm_timeout_s: Timeout of one LLM request, s.

        The LLM arguments are ``deligrasp plan``'s flags of the same names; each wins
        over the config's ``[planner]``.

    Raises:
        ValueError: No valid plan, with the CLI's message.

    Example::

        >>> deligrasp.plan("raspberry").mass_g
        5.0
    """
    doc = json.loads(
        _native.plan(
            description,
            verb=verb,
            width_mm=width_mm,
            response_text=response_text,
            variant=variant,
            format=format,
            config=None if config is None else os.fspath(config),
            llm_base_url=llm_base_url,
            model=model,
            samples=samples,
            no_cache=no_cache,
            refresh=refresh,
            api_key_env=api_key_env,
            temperature=temperature,
            json_mode=json_mode,
            max_tokens=max_tokens,
            llm_timeout_s=llm_timeout_s,
        )
    )
    values = {
        f.name: _opt_num(doc.get(f.name)) if f.name in _PLAN_NUMBERS else doc.get(f.name)
        for f in fields(GraspPlan)
        if f.name != "raw"
    }
    return GraspPlan(**values, raw=doc)


@dataclass(frozen=True)
class Log:
    """A run log read back (``deligrasp.read_log``).

    Attributes:
        path: The file.
        plan: The plan message (estimates, params with clamps, source), or ``None``.
        outcome: How the run ended (``report`` or ``error``), or ``None`` when cut short.
        metadata: The metadata records by name; ``metadata["deligrasp.run"]`` holds the
            run's (versions, config, description, gripper, seed), JSON values decoded.
        samples: Every sensor sample as numpy arrays: ``t`` (= ``t_s``, s),
            ``aperture_mm``, ``contact_force_n``, ``force_limit_n``, ``finger_force_n``
            (N, 2), ``moving`` (bool), ``phase`` (list of str).
        commands: Every command: ``t``, ``aperture_mm``, ``force_limit_n``, ``phase``.
        steps: The controller's steps (dicts).
        point_clouds: Perceived point clouds, (N, 3) float arrays in metres.
        grasp_poses: Grasp poses (``foxglove.FrameTransform`` dicts, ``grasp`` in
            ``camera``).
        arm: Every reading of the arm carrying the gripper (dicts: ``t_s``, ``phase``,
            ``position_mm`` in the arm's base frame, ``moving``); empty without an arm.
        tool_poses: The tool's pose at each of those readings (``foxglove.FrameTransform``
            dicts, ``tool`` in ``base``, metres).
        truncated: The file ended early; read up to its last complete chunk.
        warnings: What the reader noticed.
    """

    path: str
    plan: Optional[Dict[str, Any]]
    outcome: Optional[Dict[str, Any]]
    metadata: Dict[str, Dict[str, Any]]
    samples: Dict[str, Any]
    commands: Dict[str, Any]
    steps: List[Dict[str, Any]]
    point_clouds: List[np.ndarray]
    grasp_poses: List[Dict[str, Any]]
    arm: List[Dict[str, Any]]
    tool_poses: List[Dict[str, Any]]
    truncated: bool
    warnings: List[str]


def _decode(value: str) -> Any:
    try:
        return json.loads(value)
    except ValueError:
        return value


def read_log(path: PathLike) -> Log:
    """Reads an MCAP run log (as written by ``deligrasp grasp`` or :func:`grasp`).

    Truncated files (a crash, a kill) are read up to the last complete chunk and marked
    ``truncated``.

    Raises:
        OSError: The file cannot be read.
        ValueError: It is not a deligrasp MCAP log or is corrupt (the message says where).

    Example::

        >>> log = deligrasp.read_log(deligrasp.grasp("raspberry").log_path)
        >>> float(log.samples["contact_force_n"].max()) > 0
        True
    """
    d = _native.read_log(os.fspath(path))
    metadata = {
        name: {k: _decode(v) for k, v in record.items()}
        for name, record in json.loads(d["metadata"]).items()
    }
    return Log(
        path=d["path"],
        plan=json.loads(d["plan"]),
        outcome=json.loads(d["outcome"]),
        metadata=metadata,
        samples=d["samples"],
        commands=d["commands"],
        steps=json.loads(d["steps"]),
        point_clouds=list(d["point_clouds"]),
        grasp_poses=json.loads(d["grasp_poses"]),
        arm=json.loads(d["arm"]),
        tool_poses=json.loads(d["tool_poses"]),
        truncated=bool(d["truncated"]),
        warnings=list(d["warnings"]),
    )


def catalog() -> List[Dict[str, Any]]:
    """The simulator's object catalog: ``id``, ``name``, ``aliases``, ``width_mm``."""
    return json.loads(_native.catalog())
