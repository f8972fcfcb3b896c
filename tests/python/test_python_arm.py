"""A grasp lifted by an arm written in Python (`grasp(..., arm=obj)`): the lift and the
set-down go through it, and an arm that raises or hangs ends the grasp with the gripper
left safe. The MAGPIE is `deligrasp sim-bus` on a pty."""

import os
import subprocess
import sys
import time

import pytest

import deligrasp
from conftest import read_servo, sim_bus
from test_log_mcap import schema_errors

pytestmark = pytest.mark.skipif(
    not os.path.isfile(os.environ.get("DELIGRASP_BIN", "")) or sys.platform == "win32",
    reason="needs the deligrasp CLI (DELIGRASP_BIN, set by scripts/test.sh) and a pty",
)


class TimedArm:
    """Moves straight up or down at the asked speed, in real time."""

    def __init__(self):
        self.moves, self.stopped = [], False
        self.z0_mm, self.goal_mm, self.t0, self.duration_s = 0.0, 0.0, 0.0, 0.0

    def z_mm(self):
        done = min(1.0, (time.monotonic() - self.t0) / self.duration_s) if self.duration_s else 1.0
        return self.z0_mm + done * (self.goal_mm - self.z0_mm)

    def start_move(self, delta_mm, speed_mm_per_s, accel_m_per_s2):
        self.moves.append((tuple(delta_mm), speed_mm_per_s, accel_m_per_s2))
        self.z0_mm = self.z_mm()
        self.goal_mm = self.z0_mm + delta_mm[2]
        self.t0, self.duration_s = time.monotonic(), abs(delta_mm[2]) / speed_mm_per_s

    def state(self):
        return (0.0, 0.0, self.z_mm()), time.monotonic() - self.t0 < self.duration_s

    def stop(self):
        self.stopped = True


class FailingArm(TimedArm):
    """Loses its connection a moment into the lift."""

    def state(self):
        if self.moves and time.monotonic() - self.t0 > 0.1:
            raise ConnectionError("the arm's controller went away")
        return super().state()


class HangingArm(TimedArm):
    """Stops answering a moment into the lift, for 1.5 s."""

    returned = False

    def state(self):
        if self.moves and time.monotonic() - self.t0 > 0.1:
            time.sleep(1.5)
            self.returned = True
        return super().state()


def assert_released(port):
    # As on_fault = "release" leaves it: torque on at the smallest force.
    servos = [read_servo(port, motor) for motor in (1, 2)]
    assert servos == [(1, 30), (1, 30)], servos


def test_a_python_arm_lifts_and_sets_the_object_down(tmp_path):
    with sim_bus(tmp_path) as port:
        arm = TimedArm()
        r = deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=arm, log_dir=tmp_path, hold_s=0.2)
        assert r.held, r.outcome
        assert r.report["lifted"] and r.report["set_down"]
        (up, speed, accel), (down, _, _) = arm.moves
        assert (up, down, speed, accel) == ((0.0, 0.0, 50.0), (0.0, 0.0, -50.0), 100.0, 1.0)
        assert arm.z_mm() == pytest.approx(0.0)
        # The arm's path is logged, each reading with the tool's pose on /tf, and every
        # message validates against its channel's schema.
        log = deligrasp.read_log(r.log_path)
        z = [a["position_mm"][2] for a in log.arm]
        assert max(z) == pytest.approx(50.0, abs=1.0) and z[0] == z[-1] == pytest.approx(0.0)
        assert [p["translation"]["z"] * 1000 for p in log.tool_poses] == pytest.approx(z)
        assert {p["child_frame_id"] for p in log.tool_poses} == {"tool"}
        seen, errors = schema_errors(r.log_path)
        assert not errors, "; ".join(errors)
        assert "deligrasp.ArmState" in seen
        # The log replays to the same commands, the set-down's opening among them.
        replay = subprocess.run(
            [os.environ["DELIGRASP_BIN"], "replay", "--verify", r.log_path],
            capture_output=True, text=True, timeout=60,
        )
        assert replay.returncode == 0, replay.stdout + replay.stderr


def test_an_arm_that_raises_ends_the_grasp_with_its_traceback_and_everything_safe(tmp_path):
    with sim_bus(tmp_path) as port:
        arm = FailingArm()
        with pytest.raises(deligrasp.GripperError) as raised:
            deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=arm, log=False)
        message = str(raised.value)
        assert "arm python:FailingArm: state() raised" in message, message
        assert "Traceback" in message and "ConnectionError: the arm's controller went away" in message
        assert arm.stopped
        assert_released(port)


def test_an_arm_that_hangs_past_its_deadline_ends_the_grasp_safely(tmp_path):
    with sim_bus(tmp_path) as port:
        arm = HangingArm()
        with pytest.raises(deligrasp.GripperError, match=r"state\(\) did not return within 500ms"):
            deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=arm, arm_timeout_s=0.5, log=False)
        assert not arm.returned, "the grasp waited for the hung call"
        assert_released(port)
        # The grasp did not wait for it, but the hung call still ends on its thread.
        deadline = time.monotonic() + 5.0
        while not arm.returned and time.monotonic() < deadline:
            time.sleep(0.05)
        assert arm.returned
        time.sleep(0.1)


def test_the_interpreter_exits_cleanly_past_a_call_that_never_returns(tmp_path):
    # The hung call keeps its (daemon) thread; exiting must neither wait for it nor abort.
    code = f"""
import subprocess, sys, time
import deligrasp

class Stuck:
    moving = False
    def start_move(self, delta_mm, speed_mm_per_s, accel_m_per_s2):
        self.moving = True
    def state(self):
        if self.moving:
            time.sleep(120)  # far past the deadline and the interpreter's exit
        return (0.0, 0.0, 0.0), False
    def stop(self):
        pass

bus = subprocess.Popen([{os.environ["DELIGRASP_BIN"]!r}, "sim-bus", "--pty"], stdout=subprocess.PIPE, text=True)
port = bus.stdout.readline().strip()
try:
    deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=Stuck(), arm_timeout_s=0.3, log=False)
except deligrasp.GripperError as e:
    print("ended:", e)
finally:
    bus.kill()
    bus.wait()
"""
    # Waiting for the hung call would take two minutes: the timeout says it did.
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    assert "ended:" in out.stdout and "did not return within 300ms" in out.stdout, out.stdout


def test_arms_are_checked_before_anything_moves(tmp_path):
    with pytest.raises(ValueError, match="the simulated gripper hangs from a simulated arm"):
        deligrasp.grasp("raspberry", arm=TimedArm(), log=False)
    with sim_bus(tmp_path) as port:
        with pytest.raises(TypeError, match="has no start_move"):
            deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=object(), log=False)
        with pytest.raises(ValueError, match="arm_timeout_s"):
            deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=TimedArm(), arm_timeout_s=0, log=False)


def test_a_ur_arm_from_python_lifts_and_sets_down(tmp_path, sim_arm):
    # The project's UR driver as an arm object, against the virtual controller.
    host, command = sim_arm
    with sim_bus(tmp_path) as port:
        arm = deligrasp.UrArm(host)
        assert repr(arm) == f'UrArm(host="{host}")'
        (_, _, z0), moving = arm.state()
        assert not moving
        r = deligrasp.grasp("raspberry", gripper=deligrasp.Magpie(port), arm=arm, log=False, hold_s=0.2)
        assert r.held and r.report["lifted"] and r.report["set_down"], r.outcome
        (_, _, z), moving = arm.state()
        assert z == pytest.approx(z0, abs=1.0) and not moving
    with pytest.raises(ValueError, match="not an IP address"):
        deligrasp.UrArm("robot.local")
