"""Reach goal: 12 moves between 4 points (every ordered pair once), each ending within 0.1 m and 7.5 deg.

The planner is in the loop: IMU samples -> pose estimate -> MotionController ->
force batches, re-planned at the rig's rate. The IMUs are calibrated at the
surveyed start pose; the frame first moves to the first point (not counted).
Each move ends when the controller holds at its goal (plus 2 s) or times out;
the error is the frame's true pose against the goal (rotation against the
planner's goal rotation): the virtual rig's plant, or a served rig's --truth
log; without truth (a bench) the estimate's, and the report says so. A move the
planner refuses is reported as refused, with its reason. Pass: 12 of 12 within
0.1 m and 7.5 deg, median final position error < 0.02 m. Quick (pytest): 2
moves on a smaller square.
"""
from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Iterator

import numpy as np

from hil.scenarios import Options, Report
from hil.scenarios._common import figure, save_figure, true_tension_metrics
from host_tools.loop import ClosedLoop
from host_tools.session import Session
from hil.scenarios._goals import EULER_K4, Leg, batches_refused, run_sequence, square_points, surveyed_start
from hil.truth import Truth, label, path

POS_LIMIT_M = 0.1
ROT_LIMIT_DEG = 7.5
MEDIAN_LIMIT_M = 0.02


Drive = tuple[list[Leg], np.ndarray, Session, "Truth | None"]
# Drives kept for the scenarios that run this move sequence (reach_goal, follow_trajectory) inside
# `shared_drive()`: in lock-step one rig file and seed drive the same moves, so one drive serves both.
_shared: dict[tuple[object, ...], Drive] | None = None


@contextmanager
def shared_drive() -> Iterator[None]:
    """Within it, reach_goal and follow_trajectory on the same address, rig file, seed and size
    share one drive (the campaign's runs of one rig and seed); its sessions close on leaving."""
    global _shared
    _shared = {}
    try:
        yield
    finally:
        drives, _shared = _shared, None
        for _, _, rig, _ in drives.values():
            rig.close()


def release(rig: Session) -> None:
    """A scenario is done with the drive's session: closes it, unless a shared drive keeps it."""
    if _shared is None:
        rig.close()


def drive(opts: Options, name: str, quick_order: tuple[int, ...]) -> Drive:
    """Opens the rig, calibrates, runs the sequence; returns the legs, the points, the session
    (the caller hands it to `release`) and where its truth comes from (None on a bench)."""
    key = (opts.address, str(opts.rig_config), opts.seed, opts.quick, quick_order)
    if _shared is not None and key in _shared:
        return _shared[key]
    got = _drive(opts, name, quick_order)
    if _shared is not None:
        _shared[key] = got
    return got


def _drive(opts: Options, name: str, quick_order: tuple[int, ...]) -> Drive:
    rig, vrig = opts.open_rig(telemetry_every=10)
    try:
        truth = opts.truth(rig, vrig)
        loop = ClosedLoop(rig)
        opts.say(f"{name}: {loop.cfg.name} frame on {opts.address}; calibrating the IMUs at the surveyed start")
        loop.start(known_pose=surveyed_start(opts.rig_config))
        share = (0.06, 0.04) if opts.quick else (0.15, 0.1)
        pts = square_points(loop.cfg, *share)
        # Timeouts: a minute plus the distance at 4 mm/s (quick: 10 mm/s, to keep pytest short).
        legs = run_sequence(rig, truth, loop, pts, quick_order if opts.quick else EULER_K4,
                            speed_floor_m_s=0.01 if opts.quick else 0.004, say=lambda s: opts.say(f"{name}: {s}"))
    except BaseException:
        rig.close()
        raise
    return legs, pts, rig, truth


def worst_of(truths: list[dict[str, float | None]]) -> dict[str, float | None]:
    """The worst move's true-tension figures (lowest in-band share, highest tension and slack share)."""
    def pick(key: str, f: object) -> float | None:
        v = [m[key] for m in truths if m[key] is not None]
        return f(v) if v else None  # type: ignore[operator]
    return {"worst_true_tension_in_band_fraction": pick("true_tension_in_band_fraction", min),
            "worst_true_tension_max_n": pick("true_tension_max_n", max),
            "worst_true_slack_fraction": pick("true_slack_fraction", max)}


def leg_name(i: int, leg: Leg) -> str:
    return f"move {i + 1}: ({leg.start[0]:.2f}, {leg.start[1]:.2f}) -> ({leg.goal[0]:.2f}, {leg.goal[1]:.2f})"


def refused_case(rep: Report, i: int, leg: Leg) -> bool:
    """Adds the case of a move the planner refused (at its start or on a re-plan); True if it was."""
    msg = leg.result.message
    if not (msg.startswith("refused: ") or msg.startswith("re-plan refused: ")):
        return False
    rep.add(f"{leg_name(i, leg)}: refused by the planner", False, outcome="refused by the planner",
            reason=msg.split(": ", 1)[1], arrived=False, seconds=leg.result.ticks / 100.0)
    return True


def plot_legs(rep: Report, opts: Options, name: str, truth: Truth | None, legs: list[Leg], pts: np.ndarray,
              title: str) -> None:
    plt, fig, ax = figure(1, 1, (7.0, 6.0))
    a = ax[0, 0]
    for n, leg in enumerate(legs):
        p = path(truth, leg.start_tick, leg.end_tick)
        if len(p):
            a.plot(p[:, 0], p[:, 1], lw=1, color="C0", label="true path" if n == 0 else None)
        est = np.array(leg.result.est_pose).reshape(-1, 3)
        if len(est):
            a.plot(est[:, 0], est[:, 1], lw=0.8, ls="--", color="C1", label="estimate" if n == 0 else None)
        a.plot([leg.start[0], leg.goal[0]], [leg.start[1], leg.goal[1]], "k:", lw=0.5)
    a.plot(pts[:, 0], pts[:, 1], "ks", mfc="none", ms=10, label="goals")
    if legs:
        a.plot(*legs[0].start[:2], "go", label="start of move 1")
    a.set_aspect("equal")
    a.set_xlabel("x, m")
    a.set_ylabel("y, m")
    a.set_title(f"{title}\n{opts.address}, {opts.rig_config.name}, seed {opts.seed}; truth: {label(truth)}",
                fontsize=9)
    a.legend(fontsize=8)
    save_figure(rep, opts, plt, fig, name)


def run(opts: Options) -> Report:
    rep = Report("reach_goal")
    legs, pts, rig, truth = drive(opts, "reach_goal", (0, 1, 0))
    try:
        errors, truths = [], []
        for i, leg in enumerate(legs):
            if refused_case(rep, i, leg):
                continue
            final = truth.pose_at(leg.end_tick - 1) if truth is not None else leg.result.final_estimate
            pos_err = float(np.hypot(*(final[:2] - leg.goal[:2])))
            rot_err = math.degrees(abs(final[2] - leg.goal[2]))
            errors.append(pos_err)
            truths.append(true_tension_metrics(truth, opts.rig_config, leg.start_tick, leg.end_tick))
            rep.add(leg_name(i, leg), pos_err <= POS_LIMIT_M and rot_err <= ROT_LIMIT_DEG, position_error_m=pos_err,
                    rotation_error_deg=rot_err, arrived=leg.result.reached, seconds=leg.result.ticks / 100.0,
                    distance_m=float(np.hypot(*(leg.goal[:2] - leg.start[:2]))), note=leg.result.message,
                    truth=label(truth), measured_by="truth" if truth is not None else "IMU estimate",
                    batches_refused=str(batches_refused(rig, leg.start_tick, leg.end_tick)), **truths[-1])
        med = float(np.median(errors)) if errors else float("nan")
        rep.add("median final error", len(errors) == len(legs) and bool(errors) and med < MEDIAN_LIMIT_M,
                median_error_m=med, max_error_m=max(errors) if errors else None, limit_m=MEDIAN_LIMIT_M,
                moves=len(errors), moves_refused=len(legs) - len(errors), **worst_of(truths))
        plot_legs(rep, opts, "reach_goal", truth, legs, pts, f"reach goal: median final error {1000 * med:.1f} mm")
    finally:
        release(rig)
    return rep
