"""host_tools.operator without a rig: progress-line spacing, fault names, calibration files."""
from __future__ import annotations

import io
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from host_tools.config import RigConfig
from host_tools.estimation import PoseEstimate
from host_tools.link import FaultBit, State, Telemetry
from host_tools.loop import ImuCalibration
from host_tools.operator import PROGRESS_EVERY_S, Progress, fault_names


class _Clock:
    """A session stand-in: a controller tick the test moves on, and one telemetry frame."""

    def __init__(self) -> None:
        self.tick = 1000

    def next_tick(self) -> int:
        return self.tick

    def latest_telemetry(self) -> Telemetry:
        return Telemetry(self.tick - 1, 0, (1.0, 2.0, 3.0, 4.0, 5.0), (10, 20, 30, 40, 50), (1, 1, 1, 1, 1),
                         (600.0,) * 5, 7, 3, 0, State.RUNNING, 0, 0)


def test_progress_line_at_least_every_two_seconds_of_controller_time(rig: RigConfig) -> None:
    # Invariant: whatever the re-planning period, a progress line comes as soon as 2 s of
    # controller time have passed since the last (and the first one at once), each naming
    # pose, distance to go, time left, currents and state. Catches lines counted in calls
    # or wall time instead of controller ticks, or a first line only after 2 s.
    clock = _Clock()
    batch = SimpleNamespace(mode="move", duration_s=30.0, start_tick=1000)
    loop = SimpleNamespace(cfg=rig, controller=SimpleNamespace(last_batch=batch))
    out = io.StringIO()
    progress = Progress(clock, loop, (1.0, 2.0), out)  # type: ignore[arg-type]
    est = PoseEstimate(np.array([1.3, 2.4, 0.0]), np.zeros(3), 1000)
    printed_at = []
    for step in range(0, 1000, 7):                # re-planning every 7 ticks, 10 s in all
        clock.tick = 1000 + step
        before = out.getvalue().count("\n")
        progress(est)
        if out.getvalue().count("\n") > before:
            printed_at.append(step)
    every = int(PROGRESS_EVERY_S * rig.control.rate_hz)
    assert printed_at[0] == 0
    assert all(0 < b - a <= every + 7 - 1 for a, b in zip(printed_at, printed_at[1:]))
    assert all(b - a >= every for a, b in zip(printed_at, printed_at[1:]))
    first = out.getvalue().splitlines()[0]
    assert "to go 0.500 m" in first and "ETA 30.0 s" in first and "currents 1.0 2.0 3.0 4.0 5.0 A" in first
    assert "state RUNNING" in first


def test_fault_names_read_every_bit() -> None:
    # Invariant: the operator sees each latched fault by kind and motor (M1..M5) and the flags;
    # catches an off-by-one motor or a bit base mixed up.
    flags = (1 << (FaultBit.OVERCURRENT_BASE + 0)) | (1 << (FaultBit.STUCK_SENSOR_BASE + 2)) \
        | (1 << (FaultBit.SLACK_WIRE_BASE + 4)) | FaultBit.LINK_LOSS | FaultBit.COMMANDED_HOLD
    assert fault_names(flags) == ["over-current M1", "stuck sensor M3", "slack wire M5", "link loss",
                                  "commanded hold"]
    assert fault_names(0) == []


def test_calibration_file_round_trip_and_refusals(tmp_path: Path, rig: RigConfig) -> None:
    # Invariant: a stored calibration reads back exactly, and a file for another rig, with the
    # wrong number of offsets or non-finite ones is refused naming the file (bad input, exit 2).
    path = tmp_path / "cal.json"
    cal = ImuCalibration(np.array([0.01, 0.0, -0.02, 0.0, 0.0]), 0.003)
    cal.save(path, rig.name)
    back = ImuCalibration.load(path, rig.name)
    np.testing.assert_array_equal(back.wire_offset_rad, cal.wire_offset_rad)
    assert back.rotation_offset_rad == cal.rotation_offset_rad
    with pytest.raises(ValueError, match="made on rig"):
        ImuCalibration.load(path, "another rig")
    d = json.loads(path.read_text())
    for bad in ({**d, "wire_offset_rad": [0.0] * 4}, {**d, "rotation_offset_rad": math.nan}):
        path.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=str(path)):
            ImuCalibration.load(path, rig.name)
    with pytest.raises(ValueError, match="cannot read"):
        ImuCalibration.load(tmp_path / "missing.json", rig.name)
