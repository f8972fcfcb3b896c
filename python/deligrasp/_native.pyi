"""Typing stubs of the extension module (use the wrappers in ``deligrasp``)."""

from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class GripperError(Exception): ...
class GripperTimeoutError(GripperError): ...
class ServoFaultError(GripperError): ...
class GripperConnectionError(GripperError): ...
class WrongModelError(GripperError): ...

class SimGripper:
    """A simulated MAGPIE holding one catalog object (default: the described one)."""

    object: Optional[str]
    seed: int
    realtime: bool
    def __init__(self, object: Optional[str] = None, seed: int = 0, realtime: bool = False) -> None: ...

class UrArm:
    """A Universal Robots arm at ``host`` (RTDE on 30004, the lift program sent to 30002;
    ``deligrasp sim-arm`` serves both), within the config's ``[arm]`` limits; connecting
    uploads the lift program and waits until it runs (raises GripperError)."""

    host: str
    def __init__(self, host: str, config: Optional[str] = None) -> None: ...
    def start_move(
        self, delta_mm: Tuple[float, float, float], speed_mm_per_s: float, accel_m_per_s2: float
    ) -> None: ...
    def state(self) -> Tuple[Tuple[float, float, float], bool]: ...
    def stop(self) -> None: ...

class Magpie:
    """The real MAGPIE on a serial port, opened at construction (raises GripperError)."""

    port: str
    warnings: List[str]
    def __init__(
        self,
        port: str,
        calibration: Optional[str] = None,
        baud: Optional[int] = None,
        config: Optional[str] = None,
    ) -> None: ...
    def close(self) -> None: ...

def grasp_from_points(
    points: npt.NDArray[np.float64],
    approach: Tuple[float, float, float] = ...,
    max_aperture_mm: Optional[float] = None,
    voxel_size_m: Optional[float] = None,
    outlier_neighbors: int = 0,
    outlier_std_ratio: float = 2.0,
    closing_depth_m: Optional[float] = 0.03,
    remove_strays: bool = True,
) -> str: ...
def points_from_depth(
    depth: npt.NDArray[np.float64],
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    mask: Optional[npt.NDArray[np.bool_]] = None,
) -> npt.NDArray[np.float64]: ...
def synthetic_view(
    shape_json: str,
    yaw_rad: float = 0.0,
    offset_m: Tuple[float, float] = ...,
    camera_height_m: float = 0.25,
    width: int = 640,
    height: int = 480,
    fx: float = 600.0,
    fy: float = 600.0,
    cx: Optional[float] = None,
    cy: Optional[float] = None,
    noise_json: Optional[str] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], Tuple[float, float, float, float]]: ...
def perceive_simulated(description: str, width_mm: float) -> str: ...
def shape_width_mm(shape_json: str, closing_depth_m: Optional[float] = None) -> float: ...
def plan(
    description: str,
    verb: str = "pick",
    width_mm: Optional[float] = None,
    response_text: Optional[str] = None,
    variant: Optional[str] = None,
    format: Optional[str] = None,
    config: Optional[str] = None,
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
) -> str: ...
def grasp(
    description: str,
    verb: str = "pick",
    gripper: Optional[Union[SimGripper, Magpie]] = None,
    points: Optional[npt.NDArray[np.float64]] = None,
    width_mm: Optional[float] = None,
    log_dir: Optional[str] = None,
    log: bool = True,
    seed: Optional[int] = None,
    config: Optional[str] = None,
    hold_s: Optional[float] = None,
    approach: Tuple[float, float, float] = ...,
    strategy: str = "dg",
    mass_g: Optional[float] = None,
    friction_coefficient: Optional[float] = None,
    k_n_per_m: Optional[float] = None,
    dx_mm: Optional[float] = None,
    arm: Optional[Any] = None,
    arm_timeout_s: float = 1.0,
    points_file: Optional[str] = None,
    depth: Optional[str] = None,
    intrinsics: Optional[str] = None,
    mask: Optional[str] = None,
) -> str: ...
def read_log(path: str) -> Dict[str, Any]: ...
def catalog() -> str: ...
