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


# Every message kind a run can write, by schema name.
ALL_SCHEMAS = {
    "deligrasp.Plan", "deligrasp.GripperCommand", "deligrasp.SensorSample",
    "deligrasp.ControllerStep", "deligrasp.Outcome", "deligrasp.BusCounters",
    "deligrasp.ServoError", "deligrasp.ArmState", "foxglove.Log", "foxglove.PointCloud", "foxglove.FrameTransform",
}


# The strings a non-finite number is written as, where a schema declares a number.
NON_FINITE = ["NaN", "Infinity", "-Infinity"]
# The keywords whose values are subschemas (a map of them, one, or a list of them).
SUBSCHEMA_MAPS, SUBSCHEMAS, SUBSCHEMA_LISTS = {"properties"}, {"items", "additionalProperties"}, {
    "anyOf", "oneOf", "allOf", "prefixItems"
}


def with_documented_forms(schema):
    """A `deligrasp.*` schema widened by exactly the two forms its description documents,
    which Foxglove's parser leaves no way to declare: a number may be one of the
    NON_FINITE strings, a field marked "nullable" may be null. Nothing else changes."""
    if not isinstance(schema, dict):
        return schema
    out = dict(schema)
    for key, value in schema.items():
        if key in SUBSCHEMA_MAPS:
            out[key] = {name: with_documented_forms(s) for name, s in value.items()}
        elif key in SUBSCHEMAS:
            out[key] = with_documented_forms(value)
        elif key in SUBSCHEMA_LISTS:
            out[key] = [with_documented_forms(s) for s in value]
    if out.get("type") == "number":
        out = {"anyOf": [out, {"enum": NON_FINITE}]}
    if schema.get("nullable") is True:
        out = {"anyOf": [out, {"type": "null"}]}
    return out


def validators(schema):
    """The validator of a channel's schema as its description reads (`deligrasp.*`:
    with_documented_forms; Foxglove's own: as written), and of the schema as written."""
    validator_for = pytest.importorskip(
        "jsonschema", reason="the jsonschema package is not installed (pip install jsonschema)"
    ).Draft202012Validator
    document = json.loads(schema.data)
    validator_for.check_schema(document)
    read = with_documented_forms(document) if schema.name.startswith("deligrasp.") else document
    return validator_for(read), validator_for(document)


def schema_errors(path):
    """Each message of the log at `path` checked against the JSON Schema its channel
    declares, read with its documented forms: the schema names seen, and the first few
    violations."""
    seen, errors, _ = checked(path)
    return seen, errors


def checked(path):
    """schema_errors, and how many messages needed a documented form."""
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        checks, seen, errors, documented = {}, set(), [], 0
        for schema, channel, message in reader.iter_messages():
            if schema.id not in checks:
                checks[schema.id] = validators(schema)
            read, as_written = checks[schema.id]
            seen.add(schema.name)
            value = json.loads(message.data)
            for error in read.iter_errors(value):
                errors.append(f"{channel.topic} ({schema.name}) at {list(error.absolute_path)}: {error.message}")
            documented += not as_written.is_valid(value)
    return seen, errors[:5], documented


def test_the_schemas_refuse_what_a_run_never_writes(recorded):
    # The validation above means something only if the schemas can fail: a force that is
    # a word, a sample without its time, a phase that does not exist, a null where no
    # field is nullable; and the documented forms are the only widening.
    with open(recorded, "rb") as f:
        reader = mcap_reader.make_reader(f)
        schema, _, message = next(reader.iter_messages(topics=["/gripper/state"]))
        plan_schema, _, plan = next(reader.iter_messages(topics=["/deligrasp/plan"]))
    validator, as_written = validators(schema)
    sample = json.loads(message.data)
    assert validator.is_valid(sample) and as_written.is_valid(sample)
    assert validator.is_valid(dict(sample, contact_force_n="NaN"))
    assert not as_written.is_valid(dict(sample, contact_force_n="NaN"))
    assert not validator.is_valid(dict(sample, contact_force_n="heavy"))
    assert not validator.is_valid(dict(sample, contact_force_n=None))
    assert not validator.is_valid(dict(sample, phase="wobble"))
    assert not validator.is_valid({k: v for k, v in sample.items() if k != "t_s"})
    plan_validator, _ = validators(plan_schema)
    plan = json.loads(plan.data)
    assert plan_validator.is_valid(dict(plan, catalog_id=None))
    assert not plan_validator.is_valid(dict(plan, catalog_id="NaN"))


def run_cli(args, tmp_path, name):
    """`deligrasp grasp ARGS --log FILE`; the log's path (a grasp may end failed)."""
    path = tmp_path / f"{name}.mcap"
    out = subprocess.run(
        deligrasp_command() + ["grasp"] + args + ["--log", str(path)],
        capture_output=True, text=True, timeout=900, check=False, cwd=tmp_path,
    )
    assert out.returncode in (0, 2), out.stderr
    assert path.is_file(), out.stderr
    return path


def test_every_message_a_run_writes_validates_against_its_schema(recorded, tmp_path):
    runs = [
        recorded,  # a held raspberry, seen by the simulated camera: points and pose too
        run_cli(["bag of rice"], tmp_path, "infeasible"),  # refused: non-finite numbers
        run_cli(["avocado", "--verb", "check ripeness"], tmp_path, "check"),
        run_cli(["mandarin", "--width-mm", "48", "--strategy", "in_motion_0_5n"], tmp_path, "baseline"),
    ]
    seen, documented = set(), {}
    for path in runs:
        names, errors, documented[path.stem] = checked(path)
        assert not errors, f"{path.name}: " + "; ".join(errors)
        seen |= names
    # Real runs carry the documented forms (null where no LLM was asked, the refused
    # grasp's "NaN" final aperture), which their schemas as written refuse.
    assert all(documented.values()), documented
    # The hardware's own messages come from the faulted run below, the arm's from
    # test_python_arm.py.
    hardware = {"deligrasp.BusCounters", "deligrasp.ServoError", "deligrasp.ArmState"}
    assert seen >= ALL_SCHEMAS - hardware, seen


@pytest.mark.skipif(
    not os.path.isfile(os.environ.get("DELIGRASP_BIN", "")) or os.name == "nt",
    reason="needs the deligrasp CLI (DELIGRASP_BIN, set by scripts/test.sh) and a pty",
)
def test_the_messages_of_a_faulted_hardware_run_validate_too(tmp_path):
    # The real serial path to a simulated MAGPIE whose motor 1 overloads at the grasp's
    # third command: bus counters and the servo's error flags are logged.
    binary = os.environ["DELIGRASP_BIN"]
    bus = subprocess.Popen(
        [binary, "sim-bus", "--pty", "--inject", "overload:1@sync_write=3"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    try:
        port = bus.stdout.readline().strip()
        assert port, "sim-bus printed no port"
        path = tmp_path / "faulted.mcap"
        out = subprocess.run(
            [binary, "grasp", "raspberry", "--port", port, "--log", str(path)],
            capture_output=True, text=True, timeout=300, check=False,
        )
    finally:
        bus.kill()
        bus.wait()
    assert out.returncode != 0 and path.is_file(), out.stderr
    seen, errors = schema_errors(path)
    assert not errors, "; ".join(errors)
    assert {"deligrasp.BusCounters", "deligrasp.ServoError"} <= seen, seen
