"""The bench path in CI: host commands against `python -m hil serve` through tcp: and serial: addresses.

The host side runs as a user runs it (subprocesses, the key in WALLBOT_LINK_KEY),
the served rig knows nothing of it; the plant's truth comes from the served
rig's --truth log only. `pytest -m bench_path` selects these.

SPEED: the closed-loop runs go at --speed 2. A loaded 2-core machine keeps the
rig itself at 3x and more (~0.16 CPU s per controller second, rig and host
together); what limits it is the host getting each batch to the controller
within planner.lead_ticks (5 ticks = 25 ms of wall time at 2x) of planning it,
with the planner's cycle at ~15 ms (p99 ~40 ms) under load. A late batch is
refused and the previous one plays on, so a few do no harm; 2x keeps them few
(docs/virtual-rig.md) and the three moves within a few minutes.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hil.plant import load_plant_params
from hil.tests._rig_helpers import assert_streaming_spliced, loaded_full_scale
from hil.tests._serve_helpers import TOP, served
from hil.truth import LogTruth
from host_tools.config import DEFAULT_RIG

pytestmark = [pytest.mark.sim, pytest.mark.bench_path, pytest.mark.slow]

SPEED = 2.0
MOVE_TOLERANCE_M = 0.03


def _run(args: list[str], env: dict[str, str], timeout_s: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], cwd=TOP, env=env, capture_output=True, text=True,
                          timeout=timeout_s)


def _report(path: Path) -> dict:
    return json.loads(path.read_text())


def _failed(rep: dict) -> list:
    return [(c["name"], c["metrics"]) for c in rep["cases"] if not c["passed"]]


def test_operator_move_over_tcp_ends_at_the_goal_by_the_truth_log(tmp_path: Path) -> None:
    # Invariant (issue 12, done-when): `host_tools move` against a served rig over TCP exits 0
    # and the truth log's last pose is within 0.03 m of the goal (the host never sees truth).
    plant = load_plant_params(DEFAULT_RIG).plant
    x0, y0 = plant.start_m
    goal = np.array([x0 + 0.2, y0 - 0.1])
    with served(tmp_path, speed=SPEED) as srv:
        proc = _run(["host_tools", "move", "--rig", srv.address, "--to", f"{goal[0]:.3f}", f"{goal[1]:.3f}",
                     "--start-pose", f"{x0}", f"{y0}", f"{plant.start_rotation_deg}"], srv.env(), 600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "Traceback" not in proc.stderr
        log = LogTruth(srv.truth)
        time.sleep(0.5)                                   # the frame is held: a few more entries
        final = log.pose_at(log.newest_tick())  # type: ignore[arg-type]
    err = float(np.hypot(*(final[:2] - goal)))
    assert err <= MOVE_TOLERANCE_M, f"truth ends {1000 * err:.1f} mm from the goal"


@pytest.mark.parametrize("name", ["reach_goal", "follow_trajectory"])
def test_closed_loop_scenarios_pass_over_tcp_judged_on_the_truth_log(name: str, tmp_path: Path) -> None:
    # Invariant: the quick closed-loop scenarios pass on a served rig over TCP, judged on the
    # --truth log (each case says where its truth came from), as on `--rig sim`.
    with served(tmp_path, speed=SPEED) as srv:
        report = tmp_path / "report.json"
        proc = _run(["hil", "run", name, "--quick", "--rig", srv.address, "--truth", str(srv.truth),
                     "--report", str(report)], srv.env(), 900)
    assert "Traceback" not in proc.stderr, proc.stderr
    rep = _report(report)
    assert proc.returncode == 0 and rep["passed"], (proc.stdout[-3000:], _failed(rep))
    moves = [c for c in rep["cases"] if c["name"].startswith("move")]
    assert moves and all(str(c["metrics"].get("truth", "")).startswith("truth log") for c in moves)


def test_underrun_passes_over_a_pty_serial_link(tmp_path: Path) -> None:
    # Invariant: a scenario runs unchanged over a serial: address (a pty), its frame-held check
    # judged on the truth log.
    with served(tmp_path, link="pty") as srv:
        assert srv.address.startswith("serial:/dev/pts/")
        report = tmp_path / "report.json"
        proc = _run(["hil", "run", "underrun", "--quick", "--rig", srv.address, "--truth", str(srv.truth),
                     "--report", str(report)], srv.env(), 300)
    rep = _report(report)
    assert proc.returncode == 0 and rep["passed"], (proc.stdout[-3000:], proc.stderr[-2000:], _failed(rep))
    held = next(c for c in rep["cases"] if c["name"] == "frame held")
    assert held["metrics"]["max_motion_m"] is not None and not math.isnan(held["metrics"]["max_motion_m"])


def test_streaming_passes_over_tcp_in_real_time(tmp_path: Path) -> None:
    # Invariant: batches splice at their stated tick over TCP, none refused, the rig in real time
    # (speed 1): the timing path a bench takes. Sized for a loaded 2-core machine as the in-process
    # streaming test is (a 9-tick lead; the scenario's jitter and underrun verdicts are host-pace
    # figures there, so its exit code is not the verdict).
    loaded = loaded_full_scale(tmp_path)
    with served(tmp_path, speed=1.0, rig_config=loaded) as srv:
        report = tmp_path / "report.json"
        proc = _run(["hil", "run", "streaming", "--quick", "--rig", srv.address, "--rig-config", str(loaded),
                     "--report", str(report)], srv.env(), 300)
    rep = _report(report)
    assert proc.returncode in (0, 1), (proc.stdout[-3000:], proc.stderr[-2000:])
    assert_streaming_spliced(rep["cases"])


def test_a_fault_scenario_on_a_served_rig_lists_what_it_cannot_check(tmp_path: Path) -> None:
    # Invariant: a fault only the in-process virtual rig can inject is not faked over a link:
    # wire_break on a served rig lists its checks as not checked (none passes, none fails, so
    # the run is not a pass: exit 1) and ends cleanly, never with a traceback.
    with served(tmp_path, speed=SPEED) as srv:
        report = tmp_path / "report.json"
        proc = _run(["hil", "run", "wire_break", "--quick", "--rig", srv.address, "--truth", str(srv.truth),
                     "--report", str(report)], srv.env(), 300)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    rep = _report(report)
    assert rep["cases"] == [] and not rep["passed"]
    assert {c["name"] for c in rep["not_checked"]} == {"wire_break on M2 detected", "no drive after the fault",
                                                       "frame held", "lengthening wire_break detected",
                                                       "lengthening: frame motion before detection",
                                                       "lengthening: no drive after", "lengthening: frame held"}
    assert all("virtual rig" in c["why"] for c in rep["not_checked"])
