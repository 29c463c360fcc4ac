"""hil.truth.LogTruth: the `hil serve --truth` log read as it grows (no rig needed)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hil.truth import LogTruth, TruthError, max_motion

HEADER = {"truth_log": 1, "rig": "full-scale", "seed": 1, "speed": 1.0, "tick_s": 0.01, "every_ticks": 10}


def _line(tick: int, x: float) -> str:
    return json.dumps({"tick": tick, "t_s": tick / 100, "wall_s": 0.0, "pose": [x, 2.0, 0.0],
                       "tension_n": [500.0] * 5, "wire_length_m": [2.0] * 5}) + "\n"


def test_log_is_read_as_it_grows_and_a_half_written_line_waits(tmp_path: Path) -> None:
    # Invariant: entries appended after opening are seen; a line without its newline yet is not
    # parsed (the writer is mid-line), and is read whole once finished; samples select by tick.
    p = tmp_path / "t.jsonl"
    p.write_text(json.dumps(HEADER) + "\n" + _line(0, 1.0) + _line(10, 1.1))
    log = LogTruth(p, wait_s=0.2)
    assert log.newest_tick() == 10
    with p.open("a") as f:
        whole = _line(20, 1.3)
        f.write(whole[:15])
        f.flush()
        assert log.newest_tick() == 10
        f.write(whole[15:])
    assert log.newest_tick() == 20
    s = log.samples(5, 25)
    assert s["tick"].tolist() == [10, 20] and s["pose"].shape == (2, 3) and s["tension"].shape == (2, 5)
    np.testing.assert_allclose(log.pose_at(19), [1.1, 2.0, 0.0])
    assert max_motion(log, 0, 21) == pytest.approx(0.3)


def test_waiting_for_a_tick_the_log_has_not_reached_times_out_naming_it(tmp_path: Path) -> None:
    # Invariant: asking for truth past the log's end waits, then fails naming the tick (never
    # answers with an older pose as if it were current).
    p = tmp_path / "t.jsonl"
    p.write_text(json.dumps(HEADER) + "\n" + _line(0, 1.0))
    log = LogTruth(p, wait_s=0.1)
    with pytest.raises(TruthError, match="no entry for tick 50"):
        log.pose_at(55)
    with pytest.raises(TruthError, match="no entry for tick 100"):
        log.check_follows(400, tolerance_ticks=300)       # the controller is far ahead of the log


def test_a_log_far_ahead_of_the_controller_is_not_its_log(tmp_path: Path) -> None:
    # Invariant: a log written by another (longer-running) rig is refused, not read as this one's.
    p = tmp_path / "t.jsonl"
    p.write_text(json.dumps(HEADER) + "\n" + "".join(_line(t, 1.0) for t in range(0, 1010, 10)))
    log = LogTruth(p, wait_s=0.1)
    log.check_follows(900, tolerance_ticks=300)
    with pytest.raises(TruthError, match="not this rig's log"):
        log.check_follows(100, tolerance_ticks=300)


@pytest.mark.parametrize("body, needle", [
    ("", "no header line"),
    ('{"tick": 0}\n', "line 1: first line is not a truth-log header"),
    (json.dumps(HEADER) + "\n" + '{"tick": 0, "pose": [1, 2]}\n', "line 2"),
    (json.dumps(HEADER) + "\n" + _line(10, 1.0) + _line(0, 1.0), "line 3: tick 0 after 10"),
])
def test_malformed_logs_are_refused_naming_file_and_line(tmp_path: Path, body: str, needle: str) -> None:
    # Invariant: a log that is not a truth log, or breaks tick order, is refused with the file
    # and line named, never half-used.
    p = tmp_path / "t.jsonl"
    p.write_text(body)
    with pytest.raises(TruthError, match=needle) as exc:
        LogTruth(p, wait_s=0.1)
    assert str(p) in str(exc.value)


def test_missing_log_is_named(tmp_path: Path) -> None:
    # Invariant: a --truth path that cannot be read is one clear error naming it.
    with pytest.raises(TruthError, match="cannot read"):
        LogTruth(tmp_path / "nope.jsonl")
