"""Goal points and move sequences for the acceptance scenarios, from the rig's own geometry.

The closed loop itself is host_tools.loop (what `python -m host_tools move` runs);
this is the harness's side: which points to visit, in what order, and what the
frame truly did on the way (the virtual rig's trace; nothing on a bench).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from host_tools.config import RigConfig
from host_tools.loop import ClosedLoop, MoveResult
from host_tools.session import Session
from hil.plant import load_plant_params
from hil.virtual_rig import VirtualRig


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


def run_sequence(rig: Session, vrig: VirtualRig | None, loop: ClosedLoop, points: np.ndarray,
                 order: tuple[int, ...], speed_floor_m_s: float = 0.004) -> list[Leg]:
    """Moves to points[order[0]] (not counted), then along order; one Leg per counted move.
    Each move's timeout allows for speed_floor_m_s plus a minute."""
    def here() -> np.ndarray:
        return vrig.truth().pose if vrig is not None else loop.estimate().pose

    def move(p: np.ndarray) -> MoveResult:
        dist = float(np.hypot(*(here()[:2] - p)))
        return loop.move_to(float(p[0]), float(p[1]), timeout_s=60.0 + dist / speed_floor_m_s)

    move(points[order[0]])
    legs = []
    for k in order[1:]:
        start, t0 = here(), rig.next_tick()
        res = move(points[k])
        legs.append(Leg(start, res.goal, res, t0, rig.next_tick()))
    return legs


def truth_path(vrig: VirtualRig | None, start_tick: int, end_tick: int) -> np.ndarray:
    """(N, 3) true poses between two ticks (virtual rig), empty on the bench."""
    if vrig is None:
        return np.zeros((0, 3))
    tr = vrig.trace.arrays()
    sel = (tr["tick"] >= start_tick) & (tr["tick"] < end_tick)
    return tr["pose"][sel]


def cross_track(path_xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) of each point from the segment a-b."""
    ab = b - a
    t = np.clip(((path_xy - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(path_xy - (a + t[:, None] * ab), axis=1)
