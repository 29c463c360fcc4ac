"""Benchmarks: tension solver vs. the report's gradient descent, and one planner cycle.

Each returns {name: (value, unit)}; the CLI prints them as `name value unit` lines
(tools/bench.py collects those) or as JSON.
"""
from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .config import RigConfig
from .controller import Batch, MotionController
from .link import Auth, Encoder, ForceBatch
from .estimation import PoseKalmanFilter, least_squares_pose, wire_plane_angles
from .kinematics import required_wrench, structure_matrix
from .tension import distribute_tensions, gradient_descent_tensions
from .workspace import inner_grid, tension_map

Figures = dict[str, tuple[float, str]]


def bench_tension(rig: RigConfig, repeats: int = 30) -> Figures:
    """Both solvers on the same static poses: the inner wall grid at rotation 0."""
    xs, ys = inner_grid(rig)
    gx, gy = np.meshgrid(xs, ys)
    poses = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    a = structure_matrix(rig, poses)
    w = required_wrench(rig, np.zeros_like(poses))
    lo, hi = rig.tension.min_n, rig.tension.max_n
    n = len(poses)

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = distribute_tensions(a, w, lo, hi)
        times.append(time.perf_counter() - t0)
    poly_per100 = float(np.median(times)) * 100.0 / n

    t0 = time.perf_counter()
    gd = [gradient_descent_tensions(a[i], w[i], lo, hi) for i in range(n)]
    gd_per100 = (time.perf_counter() - t0) * 100.0 / n
    gd_ok = np.array([c for _, c, _ in gd])

    t = sol.tensions[sol.feasible]
    if t.size and (t.min() < lo or t.max() > hi or np.nanmax(sol.residual) >= 1e-6):
        raise AssertionError("polygon solver returned a solution outside the limits or residual")
    m = tension_map(rig, xs, ys)
    return {
        "tension.polygon_batch_us": (poly_per100 * 1e6, "us"),
        "tension.gd_batch_ms": (gd_per100 * 1e3, "ms"),
        "tension.speedup_vs_gd": (gd_per100 / poly_per100, "ratio"),
        "tension.coverage_polygon": (float(sol.feasible.mean()), "fraction"),
        "tension.coverage_gd": (float(gd_ok.mean()), "fraction"),
        "tension.gd_only_points": (float(np.sum(gd_ok & ~sol.feasible)), "count"),
        "tension.max_residual": (float(np.nanmax(sol.residual)) if sol.feasible.any() else 0.0, "ratio"),
        "workspace.coverage_rot0": (m.coverage_rot0, "fraction"),
        "workspace.coverage_free": (m.coverage_free, "fraction"),
    }


def _packer() -> Callable[[Batch, int], bytes]:
    """Encode a batch as an authenticated link frame, as the operator's session does."""
    enc = Encoder(Auth(bytes(range(32))))
    return lambda batch, seq: enc.encode(ForceBatch(seq, batch.start_tick, batch.setpoints))


def bench_cycle(rig: RigConfig, cycles: int = 200, seed: int = 1) -> Figures:
    """One planner cycle, re-planning every call: pose fix from noisy wire angles, Kalman
    update, re-plan + tension distribution + pay-out for a 100-point batch, and encoding."""
    rng = np.random.default_rng(seed)
    start = np.array([1.2, 2.4, 0.05])
    truth = start.copy()
    sig = rig.imu.wire_angle_sigma_rad
    have = np.array([w.name in rig.imu.wire_imus for w in rig.wires])

    def measure(pose: np.ndarray) -> tuple[np.ndarray, float]:
        th = np.where(have, wire_plane_angles(rig, pose) + rng.normal(0, sig, 5), np.nan)
        return th, float(pose[2] + rng.normal(0, rig.imu.frame_rotation_sigma_rad))

    th, rot = measure(truth)
    kf = PoseKalmanFilter(rig, least_squares_pose(rig, th, rot), 0)
    mc = MotionController(rig, replan_hz=rig.control.rate_hz)
    mc.set_goal(kf.estimate, 2.0, 1.8)
    pack = _packer()
    times = []
    sent: list[Batch] = []
    for tick in range(1, cycles + 1):
        active = [b for b in sent if b.start_tick <= tick]
        if active:   # the "plant" follows the active batch's plan exactly
            b = active[-1]
            truth = b.poses[min(tick - b.start_tick, len(b.poses) - 1)].copy()
        th, rot = measure(truth)
        t0 = time.perf_counter()
        kf.predict(tick)
        kf.update(least_squares_pose(rig, th, rot, initial=kf.estimate.pose))
        batch = mc.update(kf.estimate, tick)
        assert batch is not None
        frame = pack(batch, tick)
        times.append(time.perf_counter() - t0)
        sent = [b for b in sent if b.start_tick > tick - len(b.poses)][-8:] + [batch]
        assert len(frame) > 2000
    ms = np.array(times) * 1e3
    return {"planner.cycle_ms": (float(np.median(ms)), "ms"),
            "planner.cycle_p99_ms": (float(np.percentile(ms, 99)), "ms")}
