"""The closed loop: pose from the controller's IMU samples, MotionController batches back.

What `python -m host_tools move` runs, and the harness's scenarios and demo with it.
It uses only a Session (host_tools.session) and the planner, so it runs the same on
a board and on the virtual rig; it reads no ground truth (the harness records that
from its side, e.g. through move_to's on_step).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from host_tools.link import ImuSample, Reason, State, Telemetry
from host_tools.link.codec import IMU_KIND_TILT, IMU_MAGNITUDE_OK
from host_tools.config import RigConfig, load_rig_config
from host_tools.controller import MotionController
from host_tools.planner import InfeasibleMoveError
from host_tools.estimation import (DegenerateGeometryError, PoseEstimate, PoseFix, PoseKalmanFilter,
                                   WireLengthMonitor, WireLengthObserver, least_squares_pose,
                                   wire_plane_angles)
from host_tools.session import BatchRecord, RigError, Session

FRAME_NODE = 2          # IMU node ids of the sim and the bench: 0, 1 on the wires, 2 on the frame
# A batch that came too late (or while the last one's start is still to come) leaves the
# previous batch running: in real time under load that happens now and then. A run of them
# (1 s at 10 Hz), or any other refusal, ends the move.
TRANSIENT_REFUSALS = frozenset({Reason.START_TICK_PAST, Reason.BUFFER_BUSY})
MAX_TRANSIENT_IN_A_ROW = 10
# Wire lengths against the pose (host_tools.estimation.WireLengthMonitor): the estimate moving
# further than the wires' lengths say within the window stops the move at once. How far is too
# far comes from the estimate's noise: LENGTH_KF_SIGMAS x the filter's 1-sigma position (its
# covariance: the rig's geometry and IMU noise, 1.8-2.9 mm in moves on the rigs tested), or
# LENGTH_NOISE_RATIO x the median gap of the last LENGTH_NOISE_TICKS where the estimate is noisier
# than that, and never below LENGTH_LIMIT_M. (A fixed 30 mm missed a break that swings the frame
# by 5-15 mm on lighter and smaller rigs: 18-28 mm of gap; the median gap is 2-4 mm in a move.)
# Then, for VERIFY ticks, the wires paid out last (a lengthening wire's break is what this check
# is for) and those reeling in (slack, or broken under tension) get a probe set-point, the others
# none (taut and held: their self-locking drums hold; the probe pulling them too reeled slack in
# and moved the frame 10-30 mm more before the hold). The probe (probe_tension_n) is the pull of a free drum beyond its told friction
# (k_tau x stall current) by LENGTH_PROBE_FRICTION_SHARE of it, so a broken wire's drum turns even
# with its motor's constants 15 % off the told ones (Kt -15 % and friction +15 % need 0.35 of it;
# the 0.15 x slack_force_n of before, 30 N on the mock-up, left such a drum standing), and below a
# taut wire's tension: its drum holds; a slack one is reeled in until taut.
# The IMUs read a jerk of the frame as tilt (a slack wire snapping taut makes the estimate jump
# 30-65 mm for ~0.3 s while the frame moves a few mm), so that alone is no fault. A broken wire's
# drum pulls on nothing: under the probe's pull it spins up all through the hold (measured: ~2
# cm/s after 2.5 s on the mock-up, ~3.5 on full scale, rising the whole time), where a slack
# wire's drum slows down once its slack is in (taut again within ~2 s, docs/lib-mc_core.md). At
# the end of the hold the wire that reeled in most in the last window is broken when it reeled
# in more than LENGTH_REEL_STEPS x the speed one duty step of bridge voltage stands for (what a
# stalled drum's speed estimate can be off by: the bridge's resolution; measured: 0.1 mm per
# window on the healthy moves' holds) and at least LENGTH_SPIN_SHARE of what it reeled in the
# window before (still speeding up, or at its reel ceiling): safe-hold. Otherwise the move goes on.
# A slack wire's drum is a free drum until its slack is in: one with its constants off the told
# ones (Kt -15 %, friction +15 %) pulls only ~0.1 x its friction beyond it under the probe and is
# still speeding up at the end of the hold (mock-up-like rig, seed 5: 1.0 then 1.6 mm per 0.5 s,
# a 1.5 mm floor; broken drums reeled 4.2-18 mm). So a drum spinning up slower than
# LENGTH_SURE_STEPS x the floor's speed is given another window, up to LENGTH_VERIFY_MAX_TICKS of
# hold in all: it is broken if it still spins up then or gets faster than that; slack, it
# comes taut and stops (the frame is held by the other drums meanwhile).
LENGTH_WINDOW_TICKS = 50
LENGTH_LIMIT_M = 0.005
LENGTH_KF_SIGMAS = 4.5
LENGTH_NOISE_RATIO = 6.0
LENGTH_NOISE_TICKS = 500
LENGTH_VERIFY_TICKS = 250
LENGTH_VERIFY_MAX_TICKS = 500
LENGTH_SURE_STEPS = 30.0
LENGTH_REEL_STEPS = 10.0
LENGTH_SPIN_SHARE = 0.9
LENGTH_PROBE_FRICTION_SHARE = 0.5
PLANNER_CAUSE = 1       # SAFE_HOLD cause code: the planner
# Wire lengths as observations of the pose (WireLengthObserver), where the winches' speed model is
# calibrated: 1-sigma of a taut wire's length, and how slowly its offset follows the estimate.
LENGTH_SIGMA_M = 0.005
LENGTH_ANCHOR_S = 2.0


def reel_floor_m(cfg: RigConfig, ticks: int) -> float:
    """Least reel-in (m) over `ticks` that says a drum turns: LENGTH_REEL_STEPS x the line speed one
    duty step of bridge voltage stands for in the speed estimate (back-EMF constant, gear, drum)."""
    w = cfg.winch
    step_m_s = w.supply_v / (w.duty_max + 1) / w.back_emf_v_s_per_rad * (w.drum_diameter_m / 2.0) / w.gear_ratio
    return LENGTH_REEL_STEPS * step_m_s * ticks * cfg.control.dt_s


def probe_tension_n(cfg: RigConfig) -> float:
    """The length check's probe set-point (N): LENGTH_PROBE_FRICTION_SHARE of the told friction
    above it, and below the slack check's arming force (the controller must not judge it)."""
    w = cfg.winch
    return min(LENGTH_PROBE_FRICTION_SHARE * w.k_tau_n_per_a * w.stall_current_a, 0.9 * cfg.faults.slack_force_n)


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

    def save(self, path: str | Path, rig_name: str) -> None:
        """Writes the offsets as JSON (for a later run's `move --calibration FILE`)."""
        Path(path).write_text(json.dumps({"rig": rig_name, "wire_offset_rad": [float(a) for a in self.wire_offset_rad],
                                          "rotation_offset_rad": float(self.rotation_offset_rad)}, indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path, rig_name: str) -> "ImuCalibration":
        """Reads a file `save` wrote for this rig; ValueError naming the file and what is wrong."""
        try:
            d = json.loads(Path(path).read_text())
            wire = np.array(d["wire_offset_rad"], dtype=float)
            rot = float(d["rotation_offset_rad"])
            rig = d["rig"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"calibration file {path}: cannot read it ({exc})") from None
        if rig != rig_name:
            raise ValueError(f"calibration file {path}: made on rig {rig!r}, this is {rig_name!r}")
        if wire.shape != (5,) or not np.all(np.isfinite(wire)) or not math.isfinite(rot):
            raise ValueError(f"calibration file {path}: wire_offset_rad must be 5 finite angles and"
                             " rotation_offset_rad finite")
        return cls(wire, rot)


class PoseSource:
    """Least-squares pose fixes from the latest IMU samples."""

    def __init__(self, rig: Session, cfg: RigConfig, calibration: ImuCalibration | None = None) -> None:
        self.rig = rig
        self.cfg = cfg
        self.wire_nodes = {node: cfg.wire_index(name) for node, name in enumerate(cfg.imu.wire_imus)}
        self.cal = calibration or ImuCalibration()
        self.calibrated = calibration is not None      # offsets known (else zero: mounting error shows)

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
        self.calibrated = True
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
        nodes = len(self.cfg.imu.wire_imus) + 1          # the wire IMUs and the frame IMU (FRAME_NODE)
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
        """The controller tick the samples describe: when they were taken (Session.sample_tick) less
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
    est_pose: list[np.ndarray]    # the estimate at each re-plan
    message: str = ""
    faulted: bool = False         # the controller latched a fault during the move


class ClosedLoop:
    """Estimator + MotionController + Session: `move_to(x, y)` drives the frame there and holds."""

    def __init__(self, rig: Session, cfg: RigConfig | None = None, replan_hz: float | None = None,
                 use_lengths: bool | None = None) -> None:
        self.rig = rig
        self.cfg = cfg or load_rig_config(rig.rig_config)
        self.pose = PoseSource(rig, self.cfg)
        self.controller = MotionController(self.cfg, replan_hz)
        self.kf: PoseKalmanFilter | None = None
        self.batches_sent = 0
        self.refused: Reason | None = None
        self.refused_in_a_row = 0
        # -- wire lengths against the pose (slack or broken wire) --
        self.lengths = WireLengthMonitor(self.cfg, LENGTH_WINDOW_TICKS, LENGTH_LIMIT_M, LENGTH_NOISE_RATIO,
                                         LENGTH_NOISE_TICKS)
        self.wire_fault: str | None = None       # why the loop safe-held, once it has
        self._wire_hold: str | None = None       # ... and what came of the safe-hold
        self.wire_fault_tick: int | None = None  # the controller's tick when the loop safe-held for it
        self.wire_fault_seen_tick: int | None = None  # ... and when it saw the disagreement and stopped the move
        self._suspect: tuple[int, np.ndarray, float, float] | None = None   # (tick, hold tensions, gap, limit)
        self._hold_ticks = LENGTH_VERIFY_TICKS   # how long this probe hold lasts (_verify may lengthen it)
        self.length_pauses = 0                   # holds after which the move went on
        self.length_events: list[tuple[int, float, float]] = []   # (tick, gap m, fastest reel-in m at the end)
        # use_lengths: the paid-out lengths also correct the estimate, worth it once the winches'
        # R and Ke are calibrated (`python -m host_tools calibrate`): by default where the rig file
        # has [winch_calibration]; lengths_used: the last mask
        if use_lengths is None:
            use_lengths = self.cfg.winch_calibration.measured
        self.observer = WireLengthObserver(self.cfg, LENGTH_SIGMA_M, LENGTH_ANCHOR_S) if use_lengths else None
        self.lengths_used: np.ndarray | None = None

    def start(self, known_pose: np.ndarray | None = None, calibration: ImuCalibration | None = None) -> PoseEstimate:
        """Calibrates the IMUs at a known pose (or takes a stored calibration) and starts the estimator."""
        if known_pose is not None:
            self.pose.calibrate(np.asarray(known_pose, dtype=float))
        elif calibration is not None:
            self.pose.cal, self.pose.calibrated = calibration, True
            self.pose.collect(2)
        else:
            self.pose.collect(2)
        samples = self.rig.imu_latest()
        self.kf = PoseKalmanFilter(self.cfg, self.pose.fix(samples), self.pose.measured_tick(samples))
        self._check_lengths(start=True)
        return self.kf.estimate

    # -- wire lengths against the pose ---------------------------------------------------------
    def _telemetry_at(self, tick: int) -> Telemetry | None:
        got = self.rig.telemetry_since(tick)
        return got[0] if got else self.rig.latest_telemetry()

    def _check_lengths(self, start: bool = False) -> None:
        """Compares the paid-out lengths of the estimate's tick with the estimated pose; a wire
        that disagrees (WireLengthMonitor) sets `wire_fault` (move_to then safe-holds)."""
        assert self.kf is not None
        tel = self._telemetry_at(self.kf.tick)
        if tel is None:
            return
        if start or self.lengths.offset is None:
            self.lengths.start(self.kf.x[:3], tel.paid_out_m)
            if self.observer is not None:
                self.observer.start(self.kf.x[:3], tel.paid_out_m, self.kf.tick)
            return
        gap, _ = self.lengths.update(self.kf.tick, self.kf.x[:3], tel.paid_out_m)
        floor = LENGTH_KF_SIGMAS * math.sqrt(max(0.0, float(np.trace(self.kf.p[:2, :2]))))
        if self.lengths.faulty(gap, floor) and self._suspect is None and self.wire_fault is None:
            probe = np.where(self._probe_wires(), probe_tension_n(self.cfg), 0.0)
            self._suspect = (self.rig.next_tick(), probe, gap, self.lengths.threshold(floor))
        if self.observer is not None:                 # after the check: it judges the IMUs' estimate
            self.lengths_used = self.observer.observe(self.kf, tel.paid_out_m)

    def _probe_wires(self) -> np.ndarray:
        """(5,) bool: the wires the probe pulls: those the controller paid out (set-point < 0) in
        the window up to the newest pay-out within the last pay-out period (the planner pauses
        every pay-out for its take-up, planner.payout_period_ticks) and those reeling in now (a
        slack or a broken wire under tension: the controller restarts its loop at the reel
        ceiling); every wire where that leaves none. The rest are taut and held: not broken."""
        back = max(LENGTH_WINDOW_TICKS, self.cfg.planner.payout_period_ticks)
        recent = self.rig.telemetry_since(self.rig.next_tick() - back)
        paying = [t for t in recent if min(t.target_force_n) < 0.0]
        out = np.zeros(len(self.cfg.wires), dtype=bool)
        for t in paying:
            if t.tick > paying[-1].tick - LENGTH_WINDOW_TICKS:
                out |= np.asarray(t.target_force_n) < 0.0
        if recent:
            floor_m_s = reel_floor_m(self.cfg, LENGTH_WINDOW_TICKS) / (LENGTH_WINDOW_TICKS * self.cfg.control.dt_s)
            out |= np.asarray(recent[-1].line_speed_m_s) > floor_m_s
        return out if out.any() else np.ones(len(self.cfg.wires), dtype=bool)

    def _brakes(self, on: bool) -> str:
        try:
            ack = self.rig.safe_hold(on, cause=PLANNER_CAUSE)
            return "safe-hold" if ack.reason == Reason.OK else f"safe-hold refused ({ack.reason.name})"
        except RigError as exc:
            return f"safe-hold NOT acknowledged ({exc})"

    def _verify(self) -> None:
        """While a length disagreement is verified: probe batches; VERIFY ticks on (more for a drum
        spinning up slowly, up to VERIFY_MAX), a wire whose drum still spins up is a wire fault
        (wire_fault, safe-hold), else the move goes on."""
        assert self._suspect is not None and self.kf is not None
        seen, hold, gap, limit = self._suspect
        now = self.rig.next_tick()
        if now - seen >= self._hold_ticks:
            reel_last, reel_before = self._reeled(now)
            floor = reel_floor_m(self.cfg, LENGTH_WINDOW_TICKS)
            spinning = (reel_last > floor) & (reel_last >= LENGTH_SPIN_SHARE * reel_before)
            k = int(np.argmax(np.where(spinning, reel_last, -np.inf)))
            slow = reel_last[k] < LENGTH_SURE_STEPS / LENGTH_REEL_STEPS * floor
            if not (spinning[k] and slow and self._hold_ticks < LENGTH_VERIFY_MAX_TICKS):
                self._judge(now, spinning, k, reel_last, reel_before, floor)
                return
            self._hold_ticks += LENGTH_WINDOW_TICKS   # a slow drum still spinning up: slack or broken?
        n = self.cfg.control.batch_points
        self._submit_in_time(now + self.cfg.planner.lead_ticks, np.repeat(hold[None, :], n, axis=0).astype(np.float32))

    def _judge(self, now: int, spinning: np.ndarray, k: int, reel_last: np.ndarray, reel_before: np.ndarray,
               floor: float) -> None:
        """The end of a probe hold: wire k, spinning up, is broken (wire_fault); none: the move goes on."""
        assert self._suspect is not None and self.kf is not None
        seen, _, gap, limit = self._suspect
        self._suspect, self._hold_ticks = None, LENGTH_VERIFY_TICKS   # the next hold starts short
        self.length_events.append((seen, gap, float(reel_last[k])))
        if spinning[k]:
            self.wire_fault_tick, self.wire_fault_seen_tick = now, seen
            window_s = LENGTH_WINDOW_TICKS * self.cfg.control.dt_s
            self.wire_fault = (f"broken wire {self.cfg.wires[k].name}: the frame moved {1000 * gap:.0f} mm in"
                               f" {self.lengths.window * self.cfg.control.dt_s:g} s without its wires paying out or"
                               f" reeling in (limit {1000 * limit:.0f} mm), and pulled gently for"
                               f" {(now - seen) * self.cfg.control.dt_s:g} s {self.cfg.wires[k].name} still"
                               f" spins up ({1000 * reel_last[k]:.1f} mm reeled in in the last {window_s:g} s,"
                               f" {1000 * reel_before[k]:.1f} mm in the {window_s:g} s before; limit"
                               f" {1000 * floor:.1f} mm): it pulls on nothing")
            return
        self.length_pauses += 1
        tel = self._telemetry_at(self.kf.tick)
        if tel is not None:
            self.lengths.start(self.kf.x[:3], tel.paid_out_m)

    def _reeled(self, now: int) -> tuple[np.ndarray, np.ndarray]:
        """(5,) m each wire reeled in over the last window and over the window before it."""
        w = LENGTH_WINDOW_TICKS
        tel = self.rig.telemetry_since(now - 2 * w)
        zero = np.zeros(len(self.cfg.wires))
        if len(tel) < 3:
            return zero, zero
        ticks = np.array([t.tick for t in tel])
        paid = np.array([t.paid_out_m for t in tel], dtype=np.float64)
        mid = int(np.searchsorted(ticks, ticks[-1] - w))
        mid = min(max(mid, 1), len(tel) - 1)
        return paid[mid] - paid[-1], paid[0] - paid[mid]

    def safe_hold_for_wire(self) -> str:
        """Safe-holds (the brakes hold every wire) after a length disagreement, once; the message."""
        if self._wire_hold is not None:
            return self._wire_hold
        self._wire_hold = f"{self.wire_fault}; {self._brakes(True)}"
        return self._wire_hold
    # -- end of wire lengths -----------------------------------------------------------------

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
            self._check_lengths()
        return self.kf.estimate

    def step(self) -> PoseEstimate:
        """One re-planning period: estimate, maybe send a batch, let the period pass.
        `refused` holds the reason of the last batch the controller refused (None: accepted),
        `refused_in_a_row` how many batches in a row it refused. While a length disagreement is
        being verified it sends probe batches instead (_verify), and none once `wire_fault` is set."""
        est = self.estimate()
        now = self.rig.next_tick()
        if self._suspect is not None:              # a length disagreement: hold batches, no move
            self._verify()
        if self.wire_fault is not None or self._suspect is not None:
            if self.wire_fault is not None:
                self.safe_hold_for_wire()
            self.rig.wait_until_tick(now + self.controller.replan_ticks)
            return est
        batch = self.controller.update(est, now)
        if batch is not None:
            # Waiting for the ack also keeps lock-step runs deterministic: the batch is in the
            # controller before the next tick runs, whatever the pty's scheduling.
            rec = self._submit_in_time(batch.start_tick, batch.setpoints)
            self.refused = rec.ack.reason if rec.ack is not None and rec.ack.reason != Reason.OK else None
            self.refused_in_a_row = 0 if self.refused is None else self.refused_in_a_row + 1
            self.batches_sent += 1
        self.rig.wait_until_tick(now + self.controller.replan_ticks)
        return est

    def _submit_in_time(self, start_tick: int, setpoints: np.ndarray) -> BatchRecord:
        """Submits a batch; when planning outlasted the lead (a loaded host, in real time) its
        first points are for ticks already run: those are dropped and the rest starts lead_ticks
        from now, before sending and once more if the controller still finds it late."""
        lead = self.cfg.planner.lead_ticks
        rec: BatchRecord | None = None
        for attempt in range(2):
            if self.rig.next_tick() >= start_tick or attempt:
                # From lead_ticks after now; on the retry the controller is further on than
                # its newest telemetry says: at least lead_ticks on from the refused start.
                skip = max(self.rig.next_tick() + lead - start_tick, lead if attempt else 1)
                if skip >= len(setpoints) - self.controller.replan_ticks:
                    break                            # too little left to bridge to the next batch
                start_tick, setpoints = start_tick + skip, setpoints[skip:]
            rec = self.rig.submit_batch(start_tick, setpoints)
            if rec.ack is None or rec.ack.reason != Reason.START_TICK_PAST:
                return rec
        return rec if rec is not None else self.rig.submit_batch(start_tick, setpoints)

    def move_to(self, x: float, y: float, rotation: float | None = None, timeout_s: float = 120.0,
                settle_s: float = 2.0, on_step: Callable[[PoseEstimate], None] | None = None) -> MoveResult:
        """Plans and drives a move, then holds for settle_s once the controller reports arrival.
        A move the planner refuses (at the start or on a re-plan) ends unreached with its reason.
        on_step(estimate) runs after every re-planning period (progress lines, harness records)."""
        est = self.estimate()
        start_tick = self.rig.next_tick()
        ests: list[np.ndarray] = []
        try:
            move = self.controller.set_goal(est, x, y, rotation)
        except InfeasibleMoveError as exc:
            return MoveResult(np.array([x, y, np.nan if rotation is None else rotation]), False, 0,
                              est.pose.copy(), ests, f"refused: {exc}")
        goal = np.asarray(move.goal, dtype=float)
        limit = start_tick + int(timeout_s * self.cfg.control.rate_hz)
        arrived_at: int | None = None
        message = ""
        faulted = False
        while self.rig.next_tick() < limit:
            try:
                est = self.step()
            except InfeasibleMoveError as exc:
                message = f"re-plan refused: {exc}"
                break
            ests.append(est.pose.copy())
            if on_step is not None:
                on_step(est)
            tel = self.rig.latest_telemetry()
            if self.refused is not None and (tel is None or tel.state != State.FAULT) and (
                    self.refused not in TRANSIENT_REFUSALS or self.refused_in_a_row >= MAX_TRANSIENT_IN_A_ROW):
                message = f"batch refused: {self.refused.name} ({self.refused_in_a_row} in a row)"
                break
            if tel is not None and tel.state == State.FAULT:
                message = f"controller in FAULT (flags {tel.fault_flags:#x}): nothing drives any more"
                faulted = True
                break
            if self.wire_fault is not None:
                message, faulted = self.safe_hold_for_wire(), True
                break
            if self.controller.holding and arrived_at is None:
                arrived_at = self.rig.next_tick()
            if arrived_at is not None and self.rig.next_tick() - arrived_at >= settle_s * self.cfg.control.rate_hz:
                break
        reached = arrived_at is not None
        if not reached and not message:
            message = f"not at the goal after {timeout_s} s"
        return MoveResult(goal, reached, self.rig.next_tick() - start_tick, est.pose.copy(), ests,
                          message, faulted)
