"""Every grasp leaves an MCAP file that Foxglove's own reader library opens, CRCs checked.

Needs the `mcap` package (pip install mcap). The binary is $DELIGRASP_BIN, else built
and run with `cargo run`; the test is skipped, saying why, when neither is available.
"""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

mcap_reader = pytest.importorskip("mcap.reader", reason="the mcap package is not installed (pip install mcap)")

ROOT = Path(__file__).resolve().parents[2]


def deligrasp_command():
    binary = os.environ.get("DELIGRASP_BIN")
    if binary:
        if not Path(binary).is_file():
            pytest.skip(f"DELIGRASP_BIN={binary} does not exist")
        return [binary]
    if shutil.which("cargo") is None:
        pytest.skip("neither DELIGRASP_BIN nor cargo is available to run deligrasp")
    return ["cargo", "run", "--quiet", "--manifest-path", str(ROOT / "Cargo.toml"), "--"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("runs") / "raspberry.mcap"
    out = subprocess.run(
        deligrasp_command() + ["grasp", "raspberry", "--json", "--log", str(path)],
        capture_output=True, text=True, timeout=900, check=False,
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["log_path"] == str(path)
    return path


def test_the_file_validates_with_crcs(recorded):
    with open(recorded, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        messages = list(reader.iter_messages())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert topics["/gripper/state"] == "deligrasp.SensorSample"
    assert topics["/gripper/command"] == "deligrasp.GripperCommand"
    assert topics["/controller/step"] == "deligrasp.ControllerStep"
    assert topics["/deligrasp/plan"] == "deligrasp.Plan"
    assert topics["/deligrasp/outcome"] == "deligrasp.Outcome"
    assert topics["/log"] == "foxglove.Log"
    assert summary.statistics.message_count == len(messages)
    assert all(schema.encoding == "jsonschema" for schema in summary.schemas.values())
    for schema in summary.schemas.values():
        json.loads(schema.data)
    run = metadata["deligrasp.run"]
    assert run["description"] == "raspberry" and run["seed"] == "0"
    assert metadata["deligrasp.recorder"]["dropped_messages"] == "0"


def test_messages_are_json_with_units_in_the_names(recorded):
    with open(recorded, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        samples = [json.loads(m.data) for _, c, m in reader.iter_messages(topics=["/gripper/state"])]
    assert len(samples) > 100
    first = samples[0]
    assert {"t_s", "aperture_mm", "contact_force_n", "force_limit_n", "finger_force_n"} <= set(first)
    times = [s["t_s"] for s in samples]
    assert times == sorted(times)


def topics(path):
    """The topics a log holds, with their schema names."""
    with open(path, "rb") as f:
        summary = mcap_reader.make_reader(f).get_summary()
    return {
        (c.topic, summary.schemas[c.schema_id].name) for c in summary.channels.values()
    }


@pytest.mark.parametrize(
    "description, extra",
    [
        # The simulated camera's view: points and a grasp pose in both.
        ("raspberry", []),
        # A width given, a baseline: no view, another controller.
        ("mandarin", ["--width-mm", "48", "--strategy", "in_place_2n"]),
    ],
)
def test_the_cli_and_python_give_the_same_document_and_log(tmp_path, description, extra):
    from deligrasp import _native

    cli_log = tmp_path / "cli.mcap"
    out = subprocess.run(
        deligrasp_command() + ["grasp", description, "--json", "--log", str(cli_log)] + extra,
        capture_output=True, text=True, timeout=900, check=False, cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout)
    kwargs = {"log_dir": str(tmp_path / "py")}
    if extra:
        kwargs.update(width_mm=48.0, strategy="in_place_2n")
    py = json.loads(_native.grasp(description, **kwargs))
    # Field by field: the same keys, the same values, but for where each log went.
    assert sorted(cli) == sorted(py)
    for key in cli:
        if key == "log_path":
            assert cli[key] and py[key] and cli[key] != py[key]
            continue
        assert cli[key] == py[key], key
    assert topics(cli["log_path"]) == topics(py["log_path"])
    assert ("/perception/points" in {t for t, _ in topics(py["log_path"])}) == (not extra)
