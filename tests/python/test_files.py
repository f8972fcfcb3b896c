"""``deligrasp.grasp(points=PATH)`` and ``depth=PATH, intrinsics=PATH[, mask=PATH]`` read
the files through the CLI's Rust readers: the same width as ``deligrasp grasp --points`` /
``--depth`` for the same file, and the same messages for bad files."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import deligrasp

DATA = Path(__file__).resolve().parents[1] / "data"
BINARY = os.environ.get("DELIGRASP_BIN", "")
ESTIMATES = dict(mass_g=50, friction_coefficient=0.5, k_n_per_m=2000)
BOX_WIDTH_MM = 40.0

needs_cli = pytest.mark.skipif(
    not os.path.isfile(BINARY), reason="needs the deligrasp CLI (DELIGRASP_BIN, set by scripts/test.sh)"
)

SOURCES = [
    (["--points", DATA / "box.ply"], dict(points=DATA / "box.ply")),
    (["--points", DATA / "box.pcd"], dict(points=str(DATA / "box.pcd"))),
    (["--points", DATA / "box.npy"], dict(points=DATA / "box.npy")),
    (
        ["--depth", DATA / "box_depth.png", "--intrinsics", DATA / "camera.toml"],
        dict(depth=DATA / "box_depth.png", intrinsics=DATA / "camera.toml"),
    ),
    (
        ["--depth", DATA / "box_depth.png", "--intrinsics", DATA / "camera.toml", "--mask", DATA / "box_mask.png"],
        dict(depth=DATA / "box_depth.png", intrinsics=DATA / "camera.toml", mask=str(DATA / "box_mask.png")),
    ),
]


def cli_width_mm(flags):
    out = subprocess.run(
        [BINARY, "grasp", "cardboard box", "--mass-g", "50", "--mu", "0.5", "--k", "2000", "--json", "--no-log"]
        + [str(f) for f in flags],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)["target"]["width_mm"]


@needs_cli
@pytest.mark.parametrize("flags, kwargs", SOURCES, ids=["ply", "pcd", "npy", "depth", "depth+mask"])
def test_python_and_the_cli_see_the_same_width(flags, kwargs):
    r = deligrasp.grasp("cardboard box", log=False, **ESTIMATES, **kwargs)
    assert r.held
    assert abs(r.target.width_mm - BOX_WIDTH_MM) < 1.5
    # The same readers and the same perception: the same number, to the last bit.
    assert r.target.width_mm == cli_width_mm(flags)
    assert r.plan["estimates"]["width_mm"] == r.target.width_mm


def test_a_file_reads_as_its_array():
    from_file = deligrasp.grasp("cardboard box", log=False, points=DATA / "box.npy", **ESTIMATES)
    from_array = deligrasp.grasp("cardboard box", log=False, points=np.load(DATA / "box.npy"), **ESTIMATES)
    assert from_file.target.width_mm == from_array.target.width_mm


def test_the_points_go_into_the_log(tmp_path):
    r = deligrasp.grasp("cardboard box", log_dir=tmp_path, points=DATA / "box.ply", **ESTIMATES)
    assert b"/perception/points" in Path(r.log_path).read_bytes()


def test_bad_files_raise_value_error_naming_the_file(tmp_path):
    missing = tmp_path / "missing.pcd"
    with pytest.raises(ValueError, match=f"^{missing}: cannot be read"):
        deligrasp.grasp("cardboard box", log=False, points=missing, **ESTIMATES)
    cut = tmp_path / "cut.npy"
    cut.write_bytes((DATA / "box.npy").read_bytes()[:-5])
    with pytest.raises(ValueError, match=f"^{cut}: truncated: the header declares 1200 rows, the file holds 1199"):
        deligrasp.grasp("cardboard box", log=False, points=cut, **ESTIMATES)
    wrong = tmp_path / "wrong.npy"
    np.save(wrong, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"wrong.npy: shape \(4, 2\): expected \(N, 3\)"):
        deligrasp.grasp("cardboard box", log=False, points=wrong, **ESTIMATES)
    nan = tmp_path / "nan.npy"
    a = np.load(DATA / "box.npy")
    a[7, 1] = np.nan
    np.save(nan, a)
    with pytest.raises(ValueError, match=r"nan.npy: row 7: y is NaN, not a finite number"):
        deligrasp.grasp("cardboard box", log=False, points=nan, **ESTIMATES)
    with pytest.raises(ValueError, match=r"cloud.xyz: unknown point-cloud format"):
        deligrasp.grasp("cardboard box", log=False, points=tmp_path / "cloud.xyz", **ESTIMATES)


def test_file_arguments_that_do_not_go_together_are_refused():
    depth, k = DATA / "box_depth.png", DATA / "camera.toml"
    cases = [
        (dict(points=DATA / "box.ply", depth=depth, intrinsics=k), "points, depth: give"),
        (dict(points=np.zeros((3, 3)), depth=depth, intrinsics=k), "points, depth: give"),
        (dict(depth=depth), "depth: needs intrinsics"),
        (dict(intrinsics=k), "intrinsics: goes with depth"),
        (dict(points=DATA / "box.ply", mask=DATA / "box_mask.png"), "mask: goes with depth"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            deligrasp.grasp("cardboard box", log=False, **ESTIMATES, **kwargs)
