"""Helpers the scenarios share: hold streams, waiting on telemetry, frame motion, plots."""
from __future__ import annotations

from typing import Callable

import numpy as np

from hil.link import Telemetry
from hil.rig import Rig
from hil.scenarios._loop import ClosedLoop

MOTOR_NAMES = ("M1", "M2", "M3", "M4", "M5")


def start_holding(rig: Rig, replan_hz: float = 10.0, seconds: float = 1.0) -> ClosedLoop:
    """Estimates the pose and streams hold batches (no goal) for `seconds`: the controller RUNNING."""
    loop = ClosedLoop(rig, replan_hz=replan_hz)
    loop.start()
    stream(loop, seconds)
    return loop


def stream(loop: ClosedLoop, seconds: float) -> None:
    """Keeps the closed loop going (hold or move) for `seconds` of controller time."""
    end = loop.rig.next_tick() + int(round(seconds * loop.cfg.control.rate_hz))
    while loop.rig.next_tick() < end:
        loop.step()


def wait_for(rig: Rig, pred: Callable[[Telemetry], bool], max_ticks: int, step: int = 1,
             keep_alive: bool = False) -> Telemetry | None:
    """First telemetry (from now) satisfying pred within max_ticks, else None.

    keep_alive pings every 10 ticks so the link stays up while no batch is sent.
    """
    start = rig.next_tick()
    seen = start
    while rig.next_tick() < start + max_ticks:
        if keep_alive and (rig.next_tick() - start) % 10 == 0:
            rig.ping()
        rig.wait_ticks(step)
        for t in rig.telemetry_since(seen):
            if pred(t):
                return t
        seen = rig.next_tick() - 1
    return None


def max_motion_since(rig: Rig, tick: int) -> float | None:
    """Largest distance (m) the frame origin moved from where it was at `tick` (virtual rig only)."""
    if rig.virtual is None:
        return None
    tr = rig.virtual.trace.arrays()
    sel = tr["tick"] >= tick
    if not np.any(sel):
        return 0.0
    p = tr["pose"][sel, :2]
    return float(np.max(np.linalg.norm(p - p[0], axis=1)))


def fault_bit(base: int, motor: int) -> int:
    return 1 << (base + motor)


def figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 6.0)):  # type: ignore[no-untyped-def]
    """A matplotlib figure on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False)
    return plt, fig, axes
