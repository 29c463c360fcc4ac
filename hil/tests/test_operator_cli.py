"""`python -m host_tools move|status|hold|clear-faults` as an operator runs them, against the virtual rig.

The command runs in a subprocess and sees only an address and a key file, as on a
bench; the test holds the virtual rig (real time, its link on a loopback TCP port)
and reads the truth from its side. `served_rig` is the one place that starts it, so
it can become `python -m hil serve` without touching the tests. No figure here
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


@pytest.fixture
def served_rig(tmp_path: Path) -> Iterator[tuple[str, Path, VirtualRig]]:
    """(address, key file, the virtual rig for truth) of a real-time virtual rig on TCP."""
    with VirtualRig(FULL, seed=1, mode="realtime", link="tcp:0") as vr:
        key_file = tmp_path / "link.key"
        key_file.write_text(vr.key.hex() + "\n")
        yield vr.link_address, key_file, vr


def host_tools(*args: str, **kw: object) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "WALLBOT_LINK_KEY"}
    return subprocess.Popen([sys.executable, "-m", "host_tools", *args], cwd=TOP, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)  # type: ignore[call-overload]


def start_pose_args() -> list[str]:
    s = surveyed_start(FULL)
    return ["--start-pose", f"{s[0]:.4f}", f"{s[1]:.4f}", f"{math.degrees(s[2]):.4f}"]


def test_move_arrives_at_the_goal(served_rig: tuple[str, Path, VirtualRig], tmp_path: Path) -> None:
    # Invariant: `move` drives the frame to its goal through nothing but the address and key:
    # exit 0, the frame's TRUE pose within the acceptance 0.1 m of the goal, a progress line at
    # least every 2 s of controller time, and the calibration written for the next run (which
    # a second `move --calibration` then uses to go on). Catches a move that reports
    # arrival from its own estimate while the frame is elsewhere.
    address, key_file, vr = served_rig
    start = surveyed_start(FULL)
    goal = start[:2] + np.array([-0.08, -0.06])
    cal = tmp_path / "imu_cal.json"
    t0 = vr.next_tick
    p = host_tools("move", "--rig", address, "--key-file", str(key_file), "--to", f"{goal[0]:.4f}",
                   f"{goal[1]:.4f}", *start_pose_args(), "--calibration", str(cal))
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0, err
    truth = vr.truth().pose
    assert float(np.hypot(*(truth[:2] - goal))) <= 0.1, (truth, goal, out)
    lines = [ln for ln in out.splitlines() if ln.startswith("t ")]
    stamps = [float(ln.split()[1]) for ln in lines]
    ticks = vr.next_tick - t0
    assert lines and "state" in lines[-1] and "currents" in lines[0]
    assert max(np.diff([0.0, *stamps])) <= 2.0 + 0.2 and len(stamps) >= (ticks / 100.0 - 10.0) / 2.0 - 1, out
    assert cal.exists()
    on = goal + np.array([-0.06, -0.04])
    again = host_tools("move", "--rig", address, "--key-file", str(key_file), "--to", f"{on[0]:.4f}",
                       f"{on[1]:.4f}", "--calibration", str(cal), "--json")
    out, err = again.communicate(timeout=TIMEOUT_S)
    assert again.returncode == 0, (out, err)
    assert json.loads(out)["exit"] == 0
    assert float(np.hypot(*(vr.truth().pose[:2] - on))) <= 0.1


def test_ctrl_c_safe_holds_and_exits_130(served_rig: tuple[str, Path, VirtualRig]) -> None:
    # Invariant: SIGINT during a move sends safe-hold, waits for its acknowledgement and exits
    # 130; the controller is then in SAFE_HOLD with the commanded-hold flag and no drive.
    # Catches an interrupt that leaves the controller streaming or exits before the ack.
    address, key_file, vr = served_rig
    start = surveyed_start(FULL)
    p = host_tools("move", "--rig", address, "--key-file", str(key_file), "--to", f"{start[0] - 0.3:.4f}",
                   f"{start[1] - 0.2:.4f}", *start_pose_args())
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
    vr.run_until(vr.next_tick + 3, timeout_s=30.0)
    tr = vr.trace.arrays()
    assert tr["state"][-1] == State.SAFE_HOLD and tr["fault_flags"][-1] & FaultBit.COMMANDED_HOLD
    assert not tr["duty"][-1].any()


def test_status_hold_and_clear_faults(served_rig: tuple[str, Path, VirtualRig]) -> None:
    # Invariant: `status` reports the state, faults, pose and currents; `clear-faults` is refused
    # (exit 1, FAULT_PERSISTS) while a stuck sensor still reads its rail and works once it does
    # not; `hold` leaves the controller in a commanded safe-hold. Catches a clear that hides a
    # present fault, or commands that report success without the controller's acknowledgement.
    address, key_file, vr = served_rig
    link = ["--rig", address, "--key-file", str(key_file)]
    p = host_tools("status", *link)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 0, err
    assert "state IDLE" in out and "faults none" in out and "pose x" in out
    vr.inject("stuck_sensor", 2, 4095)
    vr.run_until(vr.next_tick + 60, timeout_s=30.0)
    p = host_tools("clear-faults", *link)
    out, err = p.communicate(timeout=TIMEOUT_S)
    assert p.returncode == 1 and "FAULT_PERSISTS" in err and "stuck sensor M3" in err, (out, err)
    vr.repair("stuck_sensor", 2)
    vr.run_until(vr.next_tick + 5, timeout_s=30.0)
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
