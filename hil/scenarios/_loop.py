"""The planner in the loop: pose from the rig's IMU samples, MotionController batches back.

Shared by pose_estimation, reach_goal, follow_trajectory and `python -m hil demo`.
Uses only the harness's public Rig API and host_tools' public planner API, so
it runs unchanged on the bench (where `truth()` is not available).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hil.link import ImuSample
from hil.link.codec import IMU_KIND_TILT, IMU_MAGNITUDE_OK
from hil.rig import Rig, RigError
from host_tools.config import RigConfig, load_rig_config
from host_tools.controller import MotionController
from host_tools.estimation import (DegenerateGeometryError, PoseEstimate, PoseFix, PoseKalmanFilter,
                                   least_squares_pose, wire_plane_angles)

FRAME_NODE = 2          # IMU node ids of the sim and the bench: 0, 1 on the wires, 2 on the frame


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class ImuCalibration:
    """Angle offsets (rad) of each wire IMU and of the frame IMU, from one known pose.

    The mounting error of an IMU shows as an angle offset; reading the IMUs at a
    surveyed pose (the rigged start) and subtracting the model's angles there
    removes it, as a person does on the bench before the first move.
    """

    wire_offset_rad: np.ndarray = field(default_factory=lambda: np.zeros(5))
    rotation_offset_rad: float = 0.0


class PoseSource:
    """Least-squares pose fixes from the latest IMU samples."""

    def __init__(self, rig: Rig, cfg: RigConfig, calibration: ImuCalibration | None = None) -> None:
        self.rig = rig
        self.cfg = cfg
        self.wire_nodes = {node: cfg.wire_index(name) for node, name in enumerate(cfg.imu.wire_imus)}
        self.cal = calibration or ImuCalibration()

    def raw_angles(self, samples: dict[int, ImuSample]) -> tuple[np.ndarray, float]:
        """(wire angles (5,) with NaN where no good sample, frame rotation or NaN), uncalibrated."""
        angles = np.full(len(self.cfg.wires), np.nan)
        rotation = float("nan")
        for node, s in samples.items():
            if not s.flags & IMU_MAGNITUDE_OK:
                continue
            if node == FRAME_NODE and s.kind == IMU_KIND_TILT:
                rotation = float(s.v[1])
            elif node in self.wire_nodes:
                angles[self.wire_nodes[node]] = math.atan2(s.v[1], s.v[0])
        return angles, rotation

    def calibrate(self, known_pose: np.ndarray, n_samples: int = 10) -> ImuCalibration:
        """Averages n_samples IMU rounds at a known pose into angle offsets."""
        rounds = self.collect(n_samples)
        angles = np.nanmean(np.array([a for a, _ in rounds]), axis=0)
        rotation = float(np.nanmean([r for _, r in rounds]))
        model = wire_plane_angles(self.cfg, known_pose)
        off = np.where(np.isfinite(angles), angles - model, 0.0)
        self.cal = ImuCalibration(np.array([_wrap(a) for a in off]), _wrap(rotation - float(known_pose[2])))
        return self.cal

    def collect(self, n: int) -> list[tuple[np.ndarray, float]]:
        """n rounds of IMU angles, one per IMU period (lets time pass)."""
        out = []
        last = -1
        for _ in range(n * 50):
            samples = self.rig.imu_latest()
            stamp = max((s.timestamp_us for s in samples.values()), default=-1)
            if stamp != last and len(samples) >= 3:
                out.append(self.raw_angles(samples))
                last = stamp
                if len(out) >= n:
                    return out
            self.rig.wait_ticks(2)
        raise RigError(f"fewer than {n} IMU rounds arrived")

    def fix(self, initial: np.ndarray | None = None) -> PoseFix:
        angles, rotation = self.raw_angles(self.rig.imu_latest())
        angles = angles - self.cal.wire_offset_rad
        rotation = rotation - self.cal.rotation_offset_rad
        return least_squares_pose(self.cfg, angles, rotation, initial=initial)


@dataclass
class MoveResult:
    goal: np.ndarray
    reached: bool                 # the controller stopped at the goal (its own estimate)
    ticks: int
    final_estimate: np.ndarray
    truth_pose: list[np.ndarray]  # (per replan) truth, virtual rig only
    est_pose: list[np.ndarray]
    message: str = ""


class ClosedLoop:
    """Estimator + MotionController + Rig: `move_to(x, y)` drives the frame there and holds."""

    def __init__(self, rig: Rig, cfg: RigConfig | None = None, replan_hz: float | None = None) -> None:
        self.rig = rig
        self.cfg = cfg or load_rig_config(rig.rig_config)
        self.pose = PoseSource(rig, self.cfg)
        self.controller = MotionController(self.cfg, replan_hz)
        self.kf: PoseKalmanFilter | None = None
        self.batches_sent = 0

    def start(self, known_pose: np.ndarray | None = None) -> PoseEstimate:
        """Calibrates the IMUs at a known pose (if given) and starts the estimator."""
        if known_pose is not None:
            self.pose.calibrate(np.asarray(known_pose, dtype=float))
        else:
            self.pose.collect(2)
        tick = self.rig.next_tick()
        self.kf = PoseKalmanFilter(self.cfg, self.pose.fix(), tick)
        return self.kf.estimate

    def estimate(self) -> PoseEstimate:
        assert self.kf is not None, "call start() first"
        tick = self.rig.next_tick()
        self.kf.predict(tick)
        try:
            self.kf.update(self.pose.fix(initial=self.kf.x[:3]))
        except DegenerateGeometryError:
            pass                                   # keep predicting; the caller sees the covariance grow
        return self.kf.estimate

    def step(self) -> PoseEstimate:
        """One re-planning period: estimate, maybe send a batch, let the period pass."""
        est = self.estimate()
        now = self.rig.next_tick()
        batch = self.controller.update(est, now)
        if batch is not None:
            self.rig.send_batch(batch.start_tick, batch.setpoints)
            self.batches_sent += 1
        self.rig.wait_until_tick(now + self.controller.replan_ticks)
        return est

    def move_to(self, x: float, y: float, rotation: float | None = None, timeout_s: float = 120.0,
                settle_s: float = 2.0) -> MoveResult:
        """Plans and drives a move, then holds for settle_s once the controller reports arrival."""
        est = self.estimate()
        move = self.controller.set_goal(est, x, y, rotation)
        goal = np.asarray(move.goal, dtype=float)
        start_tick = self.rig.next_tick()
        limit = start_tick + int(timeout_s * self.cfg.control.rate_hz)
        truth, ests = [], []
        arrived_at: int | None = None
        while self.rig.next_tick() < limit:
            est = self.step()
            ests.append(est.pose.copy())
            if self.rig.virtual is not None:
                truth.append(self.rig.truth().pose)
            if self.controller.holding and arrived_at is None:
                arrived_at = self.rig.next_tick()
            if arrived_at is not None and self.rig.next_tick() - arrived_at >= settle_s * self.cfg.control.rate_hz:
                break
        reached = arrived_at is not None
        return MoveResult(goal, reached, self.rig.next_tick() - start_tick, est.pose.copy(), truth, ests,
                          "" if reached else f"not at the goal after {timeout_s} s")
