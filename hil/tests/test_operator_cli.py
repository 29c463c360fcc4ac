"""`python -m host_tools move|status|hold|clear-faults` as an operator runs them, against the virtual rig.

The command runs in a subprocess and sees only an address and a key file, as on a
bench; the test holds the virtual rig (paced at half real time, its link on a loopback
TCP port) and reads the truth from its side. `served_rig` is the one place that starts
it, so it can become `python -m hil serve` without touching the tests. No figure here
depends on wall-clock speed: the timeouts are generous and the checks are on
exit codes, states and the frame's true pose.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from host_tools.link import FaultBit, State
from hil.scenarios._goals import surveyed_start
from hil.tests._rig_helpers import FULL, TOP
from hil.virtual_rig import VirtualRig

pytestmark = pytest.mark.sim
TIMEOUT_S = 240.0                 # generous: a loaded 2-core machine


SPEED = 0.5                       # controller seconds per wall second: the host gets twice the time


@pytest.fixture(scope="module")
def rig_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The full-scale rig with a 250 ms batch lead instead of 50 ms: on a loaded 2-core machine
    a Python host can be that late (as on a slow link to a bench)."""
    text = FULL.read_text()
    assert "lead_ticks = 5 " in text
    path = tmp_path_factory.mktemp("rig") / "full_scale_lead25.toml"
    path.write_text(text.replace("lead_ticks = 5 ", "lead_ticks = 25 ", 1))
    return path


class PacedRig:
    """A lock-step virtual rig stepped by a thread at SPEED x real time, its link on a loopback
    TCP port: to the command it is a controller with its own clock, as a bench is. Unlike the
    sim's real-time mode no tick is ever late for the plant, whatever the machine's load.
    Truth, trace and faults are read between ticks (the lock). What `python -m hil serve`
    will offer; then this class goes."""

    def __init__(self, rig_file: Path) -> None:
        self.vr = VirtualRig(rig_file, seed=1, mode="lockstep", link="tcp:0")
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._pace, name="paced-rig", daemon=True)
        self.thread.start()

    def _pace(self) -> None:
        t0, k0 = time.monotonic(), self.vr.next_tick
        while not self.stop.is_set():
            due = k0 + int((time.monotonic() - t0) * 100 * SPEED)
            if self.vr.next_tick < due:
                with self.lock:
                    self.vr.run_until(min(due, self.vr.next_tick + 5))
            else:
                time.sleep(0.002)

    def wait_ticks(self, n: int) -> None:
        end = self.vr.next_tick + n
        deadline = time.monotonic() + TIMEOUT_S
        while self.vr.next_tick < end and time.monotonic() < deadline:
            time.sleep(0.01)
        assert self.vr.next_tick >= end, "the paced rig stopped"

    def truth(self) -> np.ndarray:
        with self.lock:
            return self.vr.truth().pose

    def trace(self) -> dict[str, np.ndarray]:
        with self.lock:
            return self.vr.trace.arrays()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5.0)
        self.vr.close()


@pytest.fixture
def served_rig(tmp_path: Path, rig_file: Path) -> Iterator[tuple[list[str], PacedRig]]:
    """(the command's rig options: address, key file, rig file; the rig, for truth and faults)."""
    rig = PacedRig(rig_file)
    try:
        key_file = tmp_path / "link.key"
        key_file.write_text(rig.vr.key.hex() + "\n")
        yield ["--rig", rig.vr.link_address, "--key-file", str(key_file), "--rig-config", str(rig_file)], rig
    finally:
        rig.close()


def host_tools(*args: str, **kw: object) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "WALLBOT_LINK_KEY"}
    return subprocess.Popen([sys.executable, "-m", "host_tools", *args], cwd=TOP, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)  # type: ignore[call-overload]


def start_pose_args() -> list[str]:
    s = surveyed_start(FULL)
    return ["--start-pose", f"{s[0]:.4f}", f"{s[1]:.4f}", f"{math.degrees(s[2]):.4f}"]


def test_move_arrives_at_the_goal(served_rig: tuple[list[str], PacedRig], tmp_path: Path) -> None:
    # Invariant: `move` drives the frame to its goal through nothing but the address and key:
    # exit 0, the frame's TRUE pose within the acceptance 0.1 m of the goal, progress lines
    # (their 2 s spacing: host_tools/tests/test_operator.py), the calibration written for the
    # next run, which `status --calibration` then reads back: its pose within 0.05 m of the
    # truth (the 0.1 m acceptance, halved). Catches a move that reports
    # arrival from its own estimate while the frame is elsewhere.
    link, vr = served_rig
    start = surveyed_start(FULL)
    goal = start[:2] + np.array([-0.08, -0.06])
    cal = tmp_path / "imu_cal.json"
    p = host_tools("move", *link, "--to", f"{goal[0]:.4f}", f"{goal[1]:.4f}", *start_pose_args(),
                   "--calibration", str(cal))
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0, err
    truth = vr.truth()
    assert float(np.hypot(*(truth[:2] - goal))) <= 0.1, (truth, goal, out)
    lines = [ln for ln in out.splitlines() if ln.startswith("t ")]
    assert len(lines) >= 2 and all(w in lines[0] for w in ("to go", "ETA", "currents", "state")), out
    assert cal.exists()
    status = host_tools("status", *link, "--calibration", str(cal), "--json")
    out, err = status.communicate(timeout=TIMEOUT_S)
    assert status.returncode == 0, (out, err)
    pose = json.loads(out)["pose"]
    truth = vr.truth()
    assert float(np.hypot(pose[0] - truth[0], pose[1] - truth[1])) <= 0.05, (pose, out)


def test_ctrl_c_safe_holds_and_exits_130(served_rig: tuple[list[str], PacedRig]) -> None:
    # Invariant: SIGINT during a move sends safe-hold, waits for its acknowledgement and exits
    # 130; the controller is then in SAFE_HOLD with the commanded-hold flag and no drive; and so
    # even where `move` was started with SIGINT ignored (inherited: a background job of a
    # non-interactive shell, as a clean-clone CI run was: the move then ran on to its goal).
    # Catches an interrupt that leaves the controller streaming or exits before the ack.
    link, vr = served_rig
    start = surveyed_start(FULL)
    p = host_tools("move", *link, "--to", f"{start[0] - 0.3:.4f}", f"{start[1] - 0.2:.4f}", *start_pose_args(),
                   preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert p.stdout is not None
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:                   # wait for the move to be under way
        line = p.stdout.readline()
        if line.startswith("t ") or not line:
            break
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 130, (out, err)
    assert "safe-hold acknowledged" in out
    vr.wait_ticks(3)
    tr = vr.trace()
    assert tr["state"][-1] == State.SAFE_HOLD and tr["fault_flags"][-1] & FaultBit.COMMANDED_HOLD
    assert not tr["duty"][-1].any()


def test_status_hold_and_clear_faults(served_rig: tuple[list[str], PacedRig]) -> None:
    # Invariant: `status` reports the state, faults, pose and currents; `clear-faults` is refused
    # (exit 1, FAULT_PERSISTS) while a stuck sensor still reads its rail and works once it does
    # not; `hold` leaves the controller in a commanded safe-hold. Catches a clear that hides a
    # present fault, or commands that report success without the controller's acknowledgement.
    link, vr = served_rig
    p = host_tools("status", *link)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0, err
    assert "state IDLE" in out and "faults none" in out and "pose x" in out
    with vr.lock:
        vr.vr.inject("stuck_sensor", 2, 4095)
    vr.wait_ticks(60)
    p = host_tools("clear-faults", *link)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 1 and "FAULT_PERSISTS" in err and "stuck sensor M3" in err, (out, err)
    with vr.lock:
        vr.vr.repair("stuck_sensor", 2)
    vr.wait_ticks(5)
    p = host_tools("clear-faults", *link, "--json")
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0 and '"ack": "OK"' in out and '"state": "IDLE"' in out, (out, err)
    p = host_tools("hold", *link)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0 and "state SAFE_HOLD" in out, (out, err)


@pytest.mark.parametrize("args, env_key, what", [
    (["--to", "1.6", "2.1"], None, "WALLBOT_LINK_KEY"),
    (["--to", "nan", "2.1"], "00" * 32, "--to must be finite"),
    (["--to", "1.6", "2.1", "--rig", "usb:0"], "00" * 32, "bad rig address 'usb:0'"),
    (["--to", "1.6", "2.1"], "zz", "not hex"),
    (["--to", "1.6", "2.1", "--calibration", "/nonexistent/cal.json"], "00" * 32, "calibration file"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], env_key: str | None, what: str) -> None:
    # Invariant: bad input (no key, a NaN goal, an unknown address, a malformed key, a missing
    # calibration) is refused before anything is sent: exit 2, one line on stderr naming it, no
    # traceback. Catches a crash or a connection attempt with input that was never valid.
    rig = [] if "--rig" in args else ["--rig", "tcp:127.0.0.1:9"]
    env = {k: v for k, v in os.environ.items() if k != "WALLBOT_LINK_KEY"}
    if env_key is not None:
        env["WALLBOT_LINK_KEY"] = env_key
    extra = [] if "--calibration" in args else ["--start-pose", "1.675", "2.2", "0"]
    p = subprocess.run([sys.executable, "-m", "host_tools", "move", *rig, *args, *extra], cwd=TOP, env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert what in p.stderr and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
