"""Ground truth for the scenarios, from wherever it exists.

    TraceTruth(vrig)      the virtual rig in this process (`--rig sim`): its per-tick trace
    LogTruth(path)        the `--truth FILE.jsonl` log of `python -m hil serve` (hil/serve.py),
                          read as it grows, 10 Hz of rig time
    truth_source(...)     the one that applies, or None (a bench: a person measures)

Both answer in controller ticks (the numbers telemetry carries), so a scenario
asks for the truth of the ticks it drove and never learns where it came from.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np

NOT_AVAILABLE = "not available (no --truth log): measured figures only"


class TruthError(RuntimeError):
    """The truth log is missing, malformed, or does not follow the rig being driven."""


class Truth(Protocol):
    label: str

    def samples(self, start_tick: int, end_tick: int) -> dict[str, np.ndarray]:
        """{"tick" (N,), "pose" (N, 3), "tension" (N, 5)} for start_tick <= tick < end_tick (the
        in-process trace adds "duty" and "direction" (N, 5))."""

    def pose_at(self, tick: int) -> np.ndarray:
        """The true pose (x, y, rotation) at the newest entry at or before tick."""


def label(truth: Truth | None) -> str:
    """Where a figure's truth came from, for the report."""
    return truth.label if truth is not None else NOT_AVAILABLE


def path(truth: Truth | None, start_tick: int, end_tick: int) -> np.ndarray:
    """(N, 3) true poses between two ticks; empty without truth."""
    if truth is None:
        return np.zeros((0, 3))
    return truth.samples(start_tick, end_tick)["pose"]


def max_motion(truth: Truth, since_tick: int, until_tick: int) -> float:
    """Largest distance (m) the frame origin moved from where it was at since_tick (the log's
    entries: every tick on the virtual rig, every 10th from a --truth log)."""
    p = truth.samples(since_tick, until_tick)["pose"]
    if len(p) == 0:
        return 0.0
    return float(np.max(np.linalg.norm(p[:, :2] - p[0, :2], axis=1)))


class TraceTruth:
    """The virtual rig's own per-tick trace (hil.virtual_rig.Trace)."""

    label = "virtual rig plant (every tick)"

    def __init__(self, vrig: Any) -> None:
        self.vrig = vrig

    def samples(self, start_tick: int, end_tick: int) -> dict[str, np.ndarray]:
        tr = self.vrig.trace.arrays()
        sel = (tr["tick"] >= start_tick) & (tr["tick"] < end_tick)
        return {"tick": tr["tick"][sel], "pose": tr["pose"][sel], "tension": tr["tension"][sel],
                "duty": tr["duty"][sel], "direction": tr["direction"][sel]}

    def pose_at(self, tick: int) -> np.ndarray:
        tr = self.vrig.trace.arrays()
        sel = tr["tick"] <= tick
        if not np.any(sel):
            return np.asarray(self.vrig.truth().pose)
        return np.asarray(tr["pose"][np.nonzero(sel)[0][-1]])


class LogTruth:
    """A `hil serve --truth` log, read incrementally while the server appends to it."""

    def __init__(self, path: str | Path, wait_s: float = 5.0) -> None:
        self.path = Path(path)
        self.label = f"truth log {self.path} (10 Hz)"
        self.wait_s = wait_s
        try:
            self._f = open(self.path, "r", encoding="utf-8")
        except OSError as exc:
            raise TruthError(f"--truth {self.path}: cannot read: {exc.strerror}") from None
        self._partial = ""
        self.header: dict[str, Any] | None = None
        self.every = 10
        self._tick: list[int] = []
        self._pose: list[list[float]] = []
        self._tension: list[list[float]] = []
        self._line = 0
        self.refresh()
        if self.header is None:
            raise TruthError(f"--truth {self.path}: not a `hil serve --truth` log (no header line)")

    def refresh(self) -> None:
        """Reads the lines appended since the last call (a line still being written waits)."""
        text = self._partial + self._f.read()
        lines = text.split("\n")
        self._partial = lines.pop()
        for line in lines:
            self._line += 1
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if self.header is None:
                    if rec.get("truth_log") != 1:
                        raise ValueError("first line is not a truth-log header")
                    self.header = rec
                    self.every = int(rec.get("every_ticks", 10))
                    continue
                tick, pose, tension = int(rec["tick"]), [float(v) for v in rec["pose"]], rec["tension_n"]
                if len(pose) != 3 or len(tension) != 5 or not all(math.isfinite(v) for v in pose):
                    raise ValueError("pose must be 3 finite numbers, tension_n 5")
            except (ValueError, KeyError, TypeError) as exc:
                raise TruthError(f"--truth {self.path}: line {self._line}: {exc}") from None
            if self._tick and tick <= self._tick[-1]:
                raise TruthError(f"--truth {self.path}: line {self._line}: tick {tick} after"
                                 f" {self._tick[-1]} (two runs in one log?)")
            self._tick.append(tick)
            self._pose.append(pose)
            self._tension.append([float(v) for v in tension])

    def newest_tick(self) -> int | None:
        self.refresh()
        return self._tick[-1] if self._tick else None

    def _wait_for(self, tick: int) -> None:
        """Waits (up to wait_s) until the log holds the entry at or after the tick's 10-tick slot."""
        want = tick - tick % self.every
        deadline = time.monotonic() + self.wait_s
        while True:
            newest = self.newest_tick()
            if newest is not None and newest >= want:
                return
            if time.monotonic() >= deadline:
                raise TruthError(f"--truth {self.path}: no entry for tick {want} within {self.wait_s:g} s"
                                 f" (newest: {newest}); is `hil serve --truth` writing it for this rig?")
            time.sleep(0.02)

    def check_follows(self, controller_tick: int, tolerance_ticks: int = 300) -> None:
        """Raises TruthError unless the log is being written by the rig at controller_tick."""
        self._wait_for(max(0, controller_tick - tolerance_ticks))
        newest = self.newest_tick()
        assert newest is not None
        if abs(newest - controller_tick) > tolerance_ticks:
            raise TruthError(f"--truth {self.path}: the log is at tick {newest}, the controller at tick"
                             f" {controller_tick}: not this rig's log")

    def samples(self, start_tick: int, end_tick: int) -> dict[str, np.ndarray]:
        self._wait_for(end_tick - 1)
        t = np.array(self._tick, dtype=np.int64)
        sel = (t >= start_tick) & (t < end_tick)
        return {"tick": t[sel], "pose": np.array(self._pose).reshape(-1, 3)[sel],
                "tension": np.array(self._tension).reshape(-1, 5)[sel]}

    def pose_at(self, tick: int) -> np.ndarray:
        self._wait_for(tick)
        t = np.array(self._tick, dtype=np.int64)
        idx = np.nonzero(t <= tick)[0]
        if len(idx) == 0:
            raise TruthError(f"--truth {self.path}: no entry at or before tick {tick}")
        return np.array(self._pose[int(idx[-1])])

    def close(self) -> None:
        self._f.close()


def truth_source(vrig: Any | None, truth_log: str | Path | None) -> Truth | None:
    """The virtual rig's trace when the rig is in this process, else the --truth log, else None."""
    if vrig is not None:
        return TraceTruth(vrig)
    if truth_log is not None:
        return LogTruth(truth_log)
    return None
