"""The planner in the loop: pose from the rig's IMU samples, MotionController batches back.

Shared by pose_estimation, reach_goal, follow_trajectory and `python -m hil demo`.
Uses only the harness's public Rig API and host_tools' public planner API, so
it runs unchanged on the bench (where `truth()` is not available).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from host_tools.link import ImuSample, State
from host_tools.link.codec import IMU_KIND_TILT, IMU_MAGNITUDE_OK
from hil.rig import Rig, RigError
from host_tools.config import RigConfig, load_rig_config
from host_tools.controller import MotionController
from host_tools.planner import InfeasibleMoveError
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
        angles, rotation = self.mean_angles(n_samples)
        model = wire_plane_angles(self.cfg, known_pose)
        off = np.where(np.isfinite(angles), angles - model, 0.0)
        self.cal = ImuCalibration(np.array([_wrap(a) for a in off]), _wrap(rotation - float(known_pose[2])))
        return self.cal

    def mean_angles(self, n: int) -> tuple[np.ndarray, float]:
        """Mean of n IMU rounds: wire angles (NaN where a wire has no IMU) and frame rotation."""
        data = self.collect(n)
        a = np.array([x for x, _ in data])
        have = np.any(np.isfinite(a), axis=0)
        angles = np.full(a.shape[1], np.nan)
        angles[have] = np.nanmean(a[:, have], axis=0)
        return angles, float(np.nanmean([r for _, r in data]))

    def collect(self, n: int, slowest_hz: float = 1.0) -> list[tuple[np.ndarray, float]]:
        """n rounds of IMU angles, one per IMU period (lets time pass). Assumes no IMU rate: waits
        for rounds as they come, up to n periods of an IMU at slowest_hz plus one second."""
        out = []
        last = -1
        nodes = len(self.cfg.imu.wire_imus) + (1 if self.cfg.imu.frame_imu else 0)
        rate = self.cfg.control.rate_hz
        deadline = self.rig.next_tick() + int((n / slowest_hz + 1.0) * rate)
        while self.rig.next_tick() < deadline:
            samples = self.rig.imu_latest()
            stamp = max((s.timestamp_us for s in samples.values()), default=-1)
            if stamp != last and len(samples) >= nodes:
                out.append(self.raw_angles(samples))
                last = stamp
                if len(out) >= n:
                    return out
            self.rig.wait_ticks(2)
        raise RigError(f"{len(out)} of {n} IMU rounds arrived in {(n / slowest_hz + 1.0):g} s"
                       f" (from {nodes} IMU nodes; newest: {sorted(self.rig.imu_latest())})")

    def fix(self, samples: dict[int, ImuSample], initial: np.ndarray | None = None) -> PoseFix:
        angles, rotation = self.raw_angles(samples)
        angles = angles - self.cal.wire_offset_rad
        rotation = rotation - self.cal.rotation_offset_rad
        return least_squares_pose(self.cfg, angles, rotation, initial=initial)

    def measured_tick(self, samples: dict[int, ImuSample]) -> int:
        """The controller tick the samples describe: when they were taken (Rig.sample_tick) less
        the group delay of the nodes' moving average, (window - 1) / 2 samples at 100 Hz; the
        next tick while a node's clock is not mapped yet."""
        ticks = [self.rig.sample_tick(s) for s in samples.values()]
        if not ticks or any(t is None for t in ticks):
            return self.rig.next_tick()
        delay = (self.cfg.imu.filter_window - 1) / 2.0
        return int(round(float(np.mean(ticks)) - delay))  # type: ignore[arg-type]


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
        samples = self.rig.imu_latest()
        self.kf = PoseKalmanFilter(self.cfg, self.pose.fix(samples), self.pose.measured_tick(samples))
        return self.kf.estimate

    def estimate(self) -> PoseEstimate:
        """The filter's estimate at the tick of the newest IMU round (its `tick` says which; the
        controller extrapolates from there), after updating it with that round if it is new.
        A fix is taken as of when the IMUs measured it, not when it is read: at cruise speed
        the ~0.1 s between the two is 1-2 mm, which the pay-out feedback would turn into
        pay-out faster than the frame moves."""
        assert self.kf is not None, "call start() first"
        samples = self.rig.imu_latest()
        tick = self.pose.measured_tick(samples)
        if tick > self.kf.tick:
            self.kf.predict(tick)
            try:
                self.kf.update(self.pose.fix(samples, initial=self.kf.x[:3]))
            except DegenerateGeometryError:
                pass                               # keep predicting; the caller sees the covariance grow
        return self.kf.estimate

    def step(self) -> PoseEstimate:
        """One re-planning period: estimate, maybe send a batch, let the period pass."""
        est = self.estimate()
        now = self.rig.next_tick()
        batch = self.controller.update(est, now)
        if batch is not None:
            # Waiting for the ack also keeps lock-step runs deterministic: the batch is in the
            # controller before the next tick runs, whatever the pty's scheduling.
            self.rig.submit_batch(batch.start_tick, batch.setpoints)
            self.batches_sent += 1
        self.rig.wait_until_tick(now + self.controller.replan_ticks)
        return est

    def move_to(self, x: float, y: float, rotation: float | None = None, timeout_s: float = 120.0,
                settle_s: float = 2.0) -> MoveResult:
        """Plans and drives a move, then holds for settle_s once the controller reports arrival.
        A move the planner refuses (at the start or on a re-plan) ends unreached with its reason."""
        est = self.estimate()
        start_tick = self.rig.next_tick()
        truth: list[np.ndarray] = []
        ests: list[np.ndarray] = []
        try:
            move = self.controller.set_goal(est, x, y, rotation)
        except InfeasibleMoveError as exc:
            return MoveResult(np.array([x, y, np.nan if rotation is None else rotation]), False, 0,
                              est.pose.copy(), truth, ests, f"refused: {exc}")
        goal = np.asarray(move.goal, dtype=float)
        limit = start_tick + int(timeout_s * self.cfg.control.rate_hz)
        arrived_at: int | None = None
        message = ""
        while self.rig.next_tick() < limit:
            try:
                est = self.step()
            except InfeasibleMoveError as exc:
                message = f"re-plan refused: {exc}"
                break
            ests.append(est.pose.copy())
            if self.rig.virtual is not None:
                truth.append(self.rig.truth().pose)
            tel = self.rig.latest_telemetry()
            if tel is not None and tel.state == State.FAULT:
                message = f"controller in FAULT (flags {tel.fault_flags:#x}): nothing drives any more"
                break
            if self.controller.holding and arrived_at is None:
                arrived_at = self.rig.next_tick()
            if arrived_at is not None and self.rig.next_tick() - arrived_at >= settle_s * self.cfg.control.rate_hz:
                break
        reached = arrived_at is not None
        if not reached and not message:
            message = f"not at the goal after {timeout_s} s"
        return MoveResult(goal, reached, self.rig.next_tick() - start_tick, est.pose.copy(), truth, ests,
                          message)


# ---- goal points for the acceptance scenarios, from the rig's own geometry ---------------------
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


def run_sequence(rig: Rig, loop: ClosedLoop, points: np.ndarray, order: tuple[int, ...],
                 speed_floor_m_s: float = 0.004) -> list[Leg]:
    """Moves to points[order[0]] (not counted), then along order; one Leg per counted move.
    Each move's timeout allows for speed_floor_m_s plus a minute."""
    def here() -> np.ndarray:
        return rig.truth().pose if rig.virtual is not None else loop.estimate().pose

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


def truth_path(rig: Rig, start_tick: int, end_tick: int) -> np.ndarray:
    """(N, 3) true poses between two ticks (virtual rig), empty on the bench."""
    if rig.virtual is None:
        return np.zeros((0, 3))
    tr = rig.virtual.trace.arrays()
    sel = (tr["tick"] >= start_tick) & (tr["tick"] < end_tick)
    return tr["pose"][sel]


def cross_track(path_xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) of each point from the segment a-b."""
    ab = b - a
    t = np.clip(((path_xy - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(path_xy - (a + t[:, None] * ab), axis=1)
