"""Goal points and move sequences for the acceptance scenarios, from the rig's own geometry.

The closed loop itself is host_tools.loop (what `python -m host_tools move` runs);
this is the harness's side: which points to visit, in what order, with progress
lines on the way (what the frame truly did comes from hil.truth).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from host_tools.config import RigConfig
from host_tools.estimation import PoseEstimate
from host_tools.loop import ClosedLoop, MoveResult
from host_tools.session import Session
from hil.plant import load_plant_params
from hil.truth import Truth


def surveyed_start(rig_config: str | Path) -> np.ndarray:
    """The pose the frame is rigged at (the rig file's [plant] start), as a person surveys it
    on the bench before the first move: (x m, y m, rotation rad)."""
    sec = load_plant_params(rig_config).plant
    return np.array([sec.start_m[0], sec.start_m[1], math.radians(sec.start_rotation_deg)])


def _anchor_box(cfg: RigConfig) -> tuple[float, float, float, float]:
    a = np.array([w.anchor_m for w in cfg.wires])
    return float(a[:, 0].min()), float(a[:, 0].max()), float(a[:, 1].min()), float(a[:, 1].max())


def feasible(cfg: RigConfig, xy: np.ndarray) -> np.ndarray:
    """Which (N, 2) points the planner can hold with the rotation free inside its tolerance."""
    from host_tools.planner import best_rotation
    rot, _ = best_rotation(cfg, xy)
    return np.isfinite(rot)


def square_points(cfg: RigConfig, half_width_share: float, half_height_share: float) -> np.ndarray:
    """Four feasible corners of a rectangle around the anchors' centre (shrunk until feasible),
    order: lower-left, lower-right, upper-right, upper-left."""
    x0, x1, y0, y1 = _anchor_box(cfg)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    for shrink in np.linspace(1.0, 0.2, 17):
        dx, dy = shrink * half_width_share * (x1 - x0), shrink * half_height_share * (y1 - y0)
        pts = np.array([[cx - dx, cy - dy], [cx + dx, cy - dy], [cx + dx, cy + dy], [cx - dx, cy + dy]])
        if np.all(feasible(cfg, pts)):
            return pts
    raise RuntimeError("no feasible rectangle around the workspace centre: check the rig file")


def grid_points(cfg: RigConfig, n: int, share: float = 0.3) -> np.ndarray:
    """n feasible points spread over the inner part of the workspace (a 5 x 4 grid, thinned)."""
    x0, x1, y0, y1 = _anchor_box(cfg)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    xs = cx + np.linspace(-share, share, 5) * (x1 - x0)
    ys = cy + np.linspace(-share, share, 4) * (y1 - y0)
    pts = np.array([[x, y] for y in ys for x in xs])
    ok = pts[feasible(cfg, pts)]
    if len(ok) < n:
        raise RuntimeError(f"only {len(ok)} feasible grid points in the inner workspace, need {n}")
    return ok[np.round(np.linspace(0, len(ok) - 1, n)).astype(int)]


# Every ordered pair of 4 points once: an Euler circuit of the complete directed graph K4.
EULER_K4 = (0, 1, 2, 3, 0, 2, 1, 3, 2, 0, 3, 1, 0)


@dataclass
class Leg:
    """One counted move of a sequence: where from, where to, and what the truth did."""

    start: np.ndarray            # truth (or estimate on the bench) pose at the start
    goal: np.ndarray
    result: MoveResult
    start_tick: int
    end_tick: int


def run_sequence(rig: Session, truth: Truth | None, loop: ClosedLoop, points: np.ndarray,
                 order: tuple[int, ...], speed_floor_m_s: float = 0.004,
                 say: Callable[[str], None] | None = None, progress_every_s: float = 5.0) -> list[Leg]:
    """Moves to points[order[0]] (not counted), then along order; one Leg per counted move.
    Each move's timeout allows for speed_floor_m_s plus a minute. say(line) gets each move's
    start, a line every progress_every_s of wall time, and its result."""
    def here() -> np.ndarray:
        return truth.pose_at(rig.next_tick() - 1) if truth is not None else loop.estimate().pose

    def move(p: np.ndarray, what: str) -> MoveResult:
        pos = here()
        dist = float(np.hypot(*(pos[:2] - p)))
        if say:
            say(f"{what}: ({pos[0]:.3f}, {pos[1]:.3f}) -> ({p[0]:.3f}, {p[1]:.3f}) m, {dist:.3f} m")
        t0, tick0, next_line = time.monotonic(), rig.next_tick(), time.monotonic() + progress_every_s

        def on_step(est: PoseEstimate) -> None:
            nonlocal next_line
            if say and time.monotonic() >= next_line:
                next_line += progress_every_s
                left = float(np.hypot(*(est.pose[:2] - p)))
                say(f"  {what}: {(rig.next_tick() - tick0) / loop.cfg.control.rate_hz:6.1f} s of controller time,"
                    f" estimate ({est.pose[0]:.3f}, {est.pose[1]:.3f}) m, {left:.3f} m to go")
        res = loop.move_to(float(p[0]), float(p[1]), timeout_s=60.0 + dist / speed_floor_m_s, on_step=on_step)
        if say:
            say(f"  {what}: {'arrived' if res.reached else 'NOT arrived: ' + res.message} after"
                f" {res.ticks / loop.cfg.control.rate_hz:.1f} s of controller time ({time.monotonic() - t0:.1f} s wall)")
        return res

    move(points[order[0]], "to the first point")
    legs = []
    for n, k in enumerate(order[1:], 1):
        start, t0 = here(), rig.next_tick()
        res = move(points[k], f"move {n}/{len(order) - 1}")
        legs.append(Leg(start, res.goal, res, t0, rig.next_tick()))
    return legs


def batches_refused(rig: Session, start_tick: int, end_tick: int) -> dict[str, int]:
    """Refusals (reason name -> count) of the batches sent between two ticks."""
    out: dict[str, int] = {}
    for r in rig.batches:
        if start_tick <= r.sent_tick < end_tick and r.ack is not None and r.ack.reason != 0:
            out[r.ack.reason.name] = out.get(r.ack.reason.name, 0) + 1
    return out


def cross_track(path_xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) of each point from the segment a-b."""
    ab = b - a
    t = np.clip(((path_xy - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(path_xy - (a + t[:, None] * ab), axis=1)
