"""Motion controller: re-planned feedforward batches of wire set-points.

Transport-free: `MotionController.update(estimate, now_tick)` returns a Batch
(start_tick, float32 (n_points, 5) set-points in newtons) or None when no new
batch is due; the caller encodes and sends it (host_tools/link). Set-points follow
docs/force-setpoints.md: a wire that shortens gets its planned tension (the
winch reels in while its pull exceeds the tension); a wire that lengthens
needs pay-out commands (negative set-points) because the winch self-locks; the
firmware pays out at a speed set by |F| (open-loop voltage drive), so |F| is the
wire's "pay-out effort".

Feedback: every batch is re-planned from the current estimate (its pose,
extrapolated to the tick where the batch takes effect) to the goal, carrying
the previous plan's velocity so a frame that lags is driven on rather than
re-started from rest. Each lengthening wire's effort is its planned rate plus a
gain times its length error against the reference (the move checked at
set_goal, so re-planning cannot reset it), and pose feedback adds a wrench
towards it. The reference's clock runs with the controller's, slowed as the
frame falls behind it (`planner.reference_max_lag_m`) and stopped while the
controller is not driving: it waits for the frame instead of paying the wires
out ahead of it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .config import PlannerConfig, RigConfig
from .estimation import PoseEstimate
from .kinematics import structure_matrix, wire_lengths
from .planner import (InfeasibleMoveError, Move, Samples, best_rotation, describe_pose, motion_limits,
                      payout_running_share, plan_move, rotation_margin_rad, sample_motion, solve_points)
from .tension import distribute_tensions
from .trajectory import Trajectory, TrajectoryError, plan_trajectory, rest_state

F64 = NDArray[np.float64]

PAYOUT_MIN_SPEED_M_S = 2e-4   # below this a wire is held rather than crept out


@dataclass(frozen=True)
class Batch:
    """One batch for the motor controller; point k applies at tick start_tick + k."""
    start_tick: int
    setpoints: NDArray[np.float32]   # (n_points, 5) N; < 0 means pay out
    mode: str                        # "move" or "hold"
    tensions: F64                    # (n_points, 5) planned tensions, N
    poses: F64                       # (n_points, 3) planned poses
    velocities: F64                  # (n_points, 3) planned velocities
    accels: F64                      # (n_points, 3) planned accelerations
    duration_s: float                # planned time to the goal from start_tick (0 when holding)
    payout_points: NDArray[np.int64]  # (5,) how many points of each wire carry pay-out
    message: str = ""


def payout_profile(planner: PlannerConfig, ticks: NDArray[np.int64]) -> F64:
    """(n,) share of its wanted pay-out speed each tick gets, 0..1, on absolute ticks (so re-plans
    agree): 0 in the take-up pause (the last `payout_take_up_ticks` of every
    `payout_period_ticks`), ramping up over the first and down over the last `payout_ramp_ticks`
    of the stretch between pauses, 1 between. Why the ramps: a pause locks every paid wire at
    once while the reeling drums, ~4.4 t of line inertia each, run on and stretch the wires
    (a self-locking drum keeps that stretch: 1.1-1.4 kN on 500-630 N targets), and a stretch
    that starts at full effort pays out faster than those drums can accelerate the frame
    (wires below 250 N in 62 % of the ticks 0.25-0.75 s after a pause; docs/planner.md,
    "True tensions")."""
    pl = planner
    run = pl.payout_period_ticks - pl.payout_take_up_ticks
    phase = np.asarray(ticks) % pl.payout_period_ticks
    if pl.payout_ramp_ticks == 0:
        return (phase < run).astype(np.float64)
    r = float(pl.payout_ramp_ticks)
    up, down = (phase + 0.5) / r, (run - phase - 0.5) / r
    return np.where(phase < run, np.clip(np.minimum(up, down), 0.0, 1.0), 0.0)


def payout_efforts(rates: F64, error: F64, planner: PlannerConfig, ticks: NDArray[np.int64]) -> F64:
    """Pay-out effort (N, >= 0; 0 means no pay-out) of each point and wire: (n, 5).

    rates: (n, 5) planned lengthening rates (m/s) of the batch points; error: (5,) reference
    length minus length at the estimate (m); ticks: (n,) controller ticks of the points. The
    wanted wire speed is the rate, scaled up by the inverse of the pay-out profile's mean
    (`payout_running_share`) so it holds on average, plus `payout_gain_per_s` times the error
    (capped at `payout_max_error_m`), all times the profile (`payout_profile`: the take-up pause
    and the ramps). Where it is positive the firmware drives backwards at a speed ~ |F|
    (docs/force-setpoints.md), so the effort is `payout_breakaway_n` plus speed times
    `payout_n_per_m_s`, at most `payout_max_n`. Elsewhere the wire keeps its tension (locked,
    or reeling in). The take-up pause carries tension on every wire: a wire paid out faster
    than the frame moves went slack, which the pose cannot show; its tension reels the slack in
    while a taut wire just locks, and the firmware keeps reeling in a wire still reeling at the
    pause's end, until taut, for up to 1 s of the next pay-out (docs/lib-mc_core.md).
    """
    err = np.clip(error, -planner.payout_max_error_m, planner.payout_max_error_m)
    profile = payout_profile(planner, ticks)[:, None]
    # P / (P - U - R), the inverse of payout_running_share, written as main wrote P / (P - U):
    # without ramps the set-points are main's to the bit (lock-step runs are that sensitive).
    pl = planner
    scale = pl.payout_period_ticks / (pl.payout_period_ticks - pl.payout_take_up_ticks - pl.payout_ramp_ticks)
    speed = (rates * scale + pl.payout_gain_per_s * err[None, :]) * profile
    effort = planner.payout_breakaway_n + speed * planner.payout_n_per_m_s
    paying = speed > PAYOUT_MIN_SPEED_M_S
    return np.where(paying, np.minimum(effort, planner.payout_max_n), 0.0)


def commanded_tensions(rig: RigConfig, poses: F64, planned: F64) -> F64:
    """(n, 5) tensions to command for the planned ones (n, 5) at poses (n, 3): the same wrench
    with every wire at least `planner.tension_floor_margin_n` above `tension.min_n` where the
    wires can hold that, else the planned tensions. The plan's feasibility still counts from
    tension.min_n (the workspace does not shrink); the margin is for the winches: a reeling
    drum pulls its target times its torque constant's error (+-15 %) less friction, and a
    paid-out wire loses tension to its drum's speed error, so a wire planned at min_n runs
    at 0.6-0.8 of it and dips below half of it as the frame sets off (docs/planner.md)."""
    margin = rig.planner.tension_floor_margin_n
    if margin == 0.0 or len(planned) == 0:
        return planned
    a = structure_matrix(rig, poses)
    wrench = np.einsum("nij,nj->ni", a, planned)
    raised = distribute_tensions(a, wrench, rig.tension.min_n + margin, rig.tension.max_n)
    return np.where(raised.feasible[:, None], raised.tensions, planned)


def drum_inertia_pull(rig: RigConfig, rates: F64, ticks: NDArray[np.int64]) -> F64:
    """(n, 5) extra pull (N) a reeling wire needs to accelerate its drum with the frame.

    rates: (n, 5) planned lengthening rates (m/s) of the batch points at `ticks`. The frame
    moves as the paid-out wires let it: at the planned rate times the pay-out profile over its
    mean (`payout_profile`, `payout_running_share`), so it starts and stops with every take-up
    pause. A wire that shortens is reeled in by a current-controlled drum whose armature is
    `winch.line_mass_kg` (~4.4 t on the shipped winches) referred to the wire: to follow the
    frame it must pull that mass times its line acceleration more than its tension (less while
    the frame slows), else the tension sags as the frame sets off (to ~250 N on a 500 N
    target) and the drum runs on and stretches the wires when it stops. Zero where a wire
    lengthens (its drum is paid out or locked, not reeled) and with no rotor inertia told."""
    mass = rig.winch.line_mass_kg
    if mass == 0.0 or len(rates) < 2:
        return np.zeros_like(rates)
    reel = -rates * (payout_profile(rig.planner, ticks) / payout_running_share(rig.planner))[:, None]
    accel = np.gradient(reel, rig.control.dt_s, axis=0)       # + : the drum reels in faster
    return np.where(rates < 0.0, mass * accel, 0.0)


def reeling_pulls(rig: RigConfig, commanded: F64, inertia: F64) -> F64:
    """(n, 5) tension set-points: the commanded tensions plus the drums' inertia fed forward
    (`drum_inertia_pull`), at most `tension.max_n`, and, while the frame slows, never below half
    of `tension.min_n` (the drum still reels in) nor below `faults.slack_force_n`, where the
    firmware's broken-wire check arms (a commanded tension already below it is left as it is).
    Below that the check's count restarts: without the ramps the feed-forward's dips at every
    pause did that on the mock-up's broken M2 each period, and it was never flagged."""
    floor = np.minimum(commanded, max(0.5 * rig.tension.min_n, rig.faults.slack_force_n))
    return np.clip(commanded + inertia, floor, rig.tension.max_n)


def along_the_way(velocity: F64, pose: ArrayLike, goal_xy: ArrayLike) -> F64:
    """The part of a planned velocity (3,) a new plan from pose to goal_xy carries on with:
    its component along the straight way there (and the rotation rate), not across it. A
    quintic turns a start velocity v across the way into a bulge of ~0.2 v T off the line
    (15 mm/s over a 70 s move: 0.2 m); the frame's momentum at these speeds (under 1 N s)
    is the pose feedback's to take up."""
    way = np.asarray(goal_xy)[:2] - np.asarray(pose)[:2]      # goal_xy: (x, y) or a pose
    norm = float(np.hypot(*way))
    out = np.array(velocity, dtype=np.float64)
    if norm == 0.0:
        out[:2] = 0.0
    else:
        u = way / norm
        out[:2] = float(out[:2] @ u) * u
    return out


class MotionController:
    """Plans a move to a goal and turns it into batches at `replan_hz` (default from the rig)."""

    def __init__(self, rig: RigConfig, replan_hz: float | None = None) -> None:
        hz = rig.planner.replan_hz if replan_hz is None else replan_hz
        if not (0.0 < hz <= rig.control.rate_hz):
            raise ValueError(f"replan_hz must be in (0, {rig.control.rate_hz}], got {hz}")
        self.rig = rig
        self.replan_ticks = max(1, int(round(rig.control.rate_hz / hz)))
        self.move: Move | None = None
        self.goal: F64 | None = None
        self.holding = True
        self._next_tick: int | None = None
        self._ref_index = 0.0                     # where the reference is in the move's samples ...
        self._ref_tick = 0                        # ... at this controller tick
        self.last_batch: Batch | None = None

    # -- goals -------------------------------------------------------------------------------
    def set_goal(self, estimate: PoseEstimate, x: float, y: float,
                 rotation: float | None = None) -> Move:
        """Plan and check the whole move from the estimate; raises InfeasibleMoveError (goal
        outside the wrench-feasible workspace, or a point on the way that fails) and then keeps
        the previous goal."""
        # From rest, or (a goal changed mid-move) on with the running plan's velocity along the
        # new way; never the estimate's velocity: after a hold it is noise and settling, and a
        # quintic carries a start velocity v ~0.2 v T off its start (4 mm/s over a 70 s move: 60 mm,
        # follow_trajectory's move 12 on full scale seed 1), with the pose feedback pulling after it.
        v0, _ = self._planned_state(estimate.tick)
        start = np.vstack([estimate.pose, along_the_way(v0, estimate.pose, (x, y)), np.zeros(3)])
        move = plan_move(self.rig, start, x, y, rotation)
        self.move, self.goal, self.holding, self._next_tick = move, move.goal, False, None
        self._ref_index, self._ref_tick = 0.0, estimate.tick
        return move

    def at_goal(self, estimate: PoseEstimate) -> bool:
        """Within the stop rule's tolerances, slow, and at a pose the wires hold with tensions
        inside the limits: a rotation the wires cannot hold is never accepted as arrival."""
        if self.goal is None:
            return True
        pl = self.rig.planner
        return bool(np.hypot(*(estimate.pose[:2] - self.goal[:2])) <= pl.position_tolerance_m
                    and abs(estimate.pose[2] - self.goal[2]) <= np.radians(pl.rotation_tolerance_deg)
                    and np.hypot(*estimate.velocity[:2]) <= pl.stop_speed_m_s
                    and solve_points(self.rig, estimate.pose).feasible[0])

    # -- the loop ----------------------------------------------------------------------------
    def update(self, estimate: PoseEstimate, now_tick: int) -> Batch | None:
        """Next batch if one is due at now_tick (every replan_ticks), else None."""
        if self._next_tick is not None and now_tick < self._next_tick:
            return None
        self._next_tick = now_tick + self.replan_ticks
        rig = self.rig
        start_tick = now_tick + rig.planner.lead_ticks
        lead_s = (start_tick - estimate.tick) * rig.control.dt_s
        p0 = estimate.pose + estimate.velocity * lead_s
        v0, a0 = self._planned_state(start_tick)
        if self.goal is not None and not self.holding and self.at_goal(estimate):
            self.holding = True
        elif self.goal is not None and self.holding and (not self._within(estimate, 2.0)
                                                         or not solve_points(rig, estimate.pose).feasible[0]):
            self.holding = False               # pushed away from the goal or out of the band: move back
        if self.goal is None or self.holding:
            batch = self._hold(start_tick, estimate.pose, "at goal" if self.goal is not None else "no goal")
        else:
            self._advance_reference(start_tick, p0)
            batch = self._move(start_tick, p0, v0, a0)
        self.last_batch = batch
        return batch

    def _within(self, estimate: PoseEstimate, factor: float) -> bool:
        assert self.goal is not None
        return bool(np.hypot(*(estimate.pose[:2] - self.goal[:2]))
                    <= factor * self.rig.planner.position_tolerance_m)

    def _hold(self, start_tick: int, pose: F64, why: str) -> Batch:
        """Static tensions at the pose; where its rotation is outside the feasible band, those of
        the nearest rotation with margin there (the frame is still held, by tensions outside the
        limits; these pull it back into the band). Raises where no rotation is feasible."""
        n = self.rig.control.batch_points
        sol = solve_points(self.rig, pose)
        if not sol.feasible[0]:
            rot, _ = best_rotation(self.rig, pose[None, :2], near=pose[2:3],
                                   margin_rad=rotation_margin_rad(self.rig))
            if np.isnan(rot[0]):
                raise InfeasibleMoveError(f"cannot hold at {describe_pose(pose)}: no rotation in the"
                                          " tolerance is wrench-feasible there")
            pose = np.array([pose[0], pose[1], rot[0]])
            sol = solve_points(self.rig, pose)
            why += f"; tensions of rotation {np.degrees(rot[0]):+.2f} deg (the estimate's is outside the band)"
        t = np.repeat(sol.tensions, n, axis=0)
        cmd = np.repeat(commanded_tensions(self.rig, pose[None], sol.tensions), n, axis=0)
        return Batch(start_tick, cmd.astype(np.float32), "hold", t, np.repeat(pose[None], n, axis=0),
                     np.zeros((n, 3)), np.zeros((n, 3)), 0.0, np.zeros(5, dtype=np.int64), why)

    def _feedback_accel(self, pose: F64, tick: int) -> F64:
        """Pose feedback as an acceleration (3,): a proportional pull towards where the checked
        move (planned at set_goal) is at `tick`, its goal once it has ended.

        Re-planning from the estimate cannot reset this error, so it corrects what the
        feedforward model gets wrong: a COM offset's moment, winch friction, a frame that
        lags. Saturated by the [planner] limits.
        """
        if self.move is None:
            return np.zeros(3)
        pl = self.rig.planner
        err = self._reference_pose(tick) - pose
        force = pl.feedback_force_n_per_m * err[:2]
        norm = float(np.hypot(*force))
        if norm > pl.feedback_max_force_n:
            force *= pl.feedback_max_force_n / norm
        moment = float(np.clip(pl.feedback_moment_nm_per_rad * err[2], -pl.feedback_max_moment_nm,
                               pl.feedback_max_moment_nm))
        return np.array([force[0] / self.rig.frame.mass_kg, force[1] / self.rig.frame.mass_kg,
                         moment / self.rig.frame.inertia_zz_kg_m2])

    def _reference_pose(self, tick: int) -> F64:
        """Where the reference (the move checked at set_goal) is at `tick` (its goal once it has
        ended): from where its clock stands, on at the controller's pace."""
        assert self.move is not None
        ref = self.move.samples.poses
        k = int(np.floor(self._ref_index + tick - self._ref_tick + 1e-9))
        return ref[min(max(k, 0), len(ref) - 1)]

    def _advance_reference(self, tick: int, pose: F64) -> None:
        """Moves the reference's clock on to `tick`, the frame (estimated) at `pose`.

        With `planner.reference_max_lag_m` > 0 it advances by the ticks since the last batch, at
        most one re-planning period (a pause in driving, such as the loop's length-disagreement
        hold, does not count), times 1 - lag / reference_max_lag_m (0 beyond it), the lag being
        the frame's distance from where the reference stands. Why: a reference that runs on
        ahead of a frame its reeling wires cannot lift at the planned pace tops up the pay-out
        of the lengthening ones against lengths the frame is not at, and they go slack (full
        scale seed 6: M5 at 0 N, then 0.11 m behind after four length holds). With 0 the
        reference keeps the controller's time."""
        elapsed = tick - self._ref_tick
        lag_max = self.rig.planner.reference_max_lag_m
        if lag_max > 0.0:
            lag = float(np.hypot(*(self._reference_pose(self._ref_tick)[:2] - pose[:2])))
            elapsed = min(max(elapsed, 0), self.replan_ticks) * max(0.0, 1.0 - lag / lag_max)
        self._ref_index += elapsed
        self._ref_tick = tick

    def _reference_lengths(self, tick: int) -> F64:
        """(5,) wire lengths at the reference pose of `tick` (m)."""
        return wire_lengths(self.rig, self._reference_pose(tick))

    def _planned_state(self, start_tick: int) -> tuple[F64, F64]:
        """Velocity and acceleration of the last move batch's plan at start_tick (so a re-plan
        continues the profile instead of restarting it), else rest: a hold's frame is at rest
        (what the estimate says it does is noise, or a push the pose feedback answers)."""
        b = self.last_batch
        if b is None or b.mode != "move" or not 0 <= start_tick - b.start_tick < len(b.velocities):
            return np.zeros(3), np.zeros(3)
        k = start_tick - b.start_tick
        return b.velocities[k].copy(), b.accels[k].copy()

    def _replan(self, start_tick: int, p0: F64, v0: F64, a0: F64) -> Trajectory:
        """Quintic from the estimated pose, with the plan's velocity and acceleration, to rest at
        the goal. The velocity is clipped into the limits; if the carried state makes the limits
        unreachable the acceleration restarts at zero (a tension step of m * a, a few newtons)."""
        assert self.goal is not None and self.move is not None
        a_max, v_max = motion_limits(self.rig, self.move.speed_limit_m_s)
        v = np.clip(v0, -0.98 * v_max, 0.98 * v_max)
        a = np.clip(a0, -0.98 * a_max, 0.98 * a_max)
        b = self.last_batch
        hint = None if b is None or b.mode != "move" else b.duration_s - (start_tick - b.start_tick) * self.rig.control.dt_s
        try:
            return plan_trajectory(np.vstack([p0, v, a]), rest_state(self.goal), a_max, v_max, hint_s=hint)
        except TrajectoryError:
            return plan_trajectory(np.vstack([p0, v, np.zeros(3)]), rest_state(self.goal), a_max, v_max)

    def _move(self, start_tick: int, p0: F64, v0: F64, a0: F64) -> Batch:
        rig, n, dt = self.rig, self.rig.control.batch_points, self.rig.control.dt_s
        traj = self._replan(start_tick, p0, v0, a0)
        t = np.arange(n + 1) * dt
        profile = self.move.profile if self.move is not None else None
        smp = sample_motion(traj, t, profile, dt)
        # A re-plan from a noisy angular velocity may overshoot a goal rotation at the edge
        # of the tolerance: the rotation never leaves the band the tool holder absorbs.
        tol = rig.frame.rotation_tolerance_rad
        np.clip(smp.poses[:, 2], -tol, tol, out=smp.poses[:, 2])
        fb = self._feedback_accel(p0, start_tick)
        sol = solve_points(rig, smp.poses[:n], smp.accels[:n] + fb)
        message = ""
        if not np.all(sol.feasible) and np.any(fb != 0.0):
            sol = solve_points(rig, smp.poses[:n], smp.accels[:n])   # feedforward alone
            message = "feedback dropped (infeasible with it)"
        if not np.all(sol.feasible):
            # Off the checked path: move the failing points to their nearest feasible rotation.
            bad = ~sol.feasible
            rot, _ = best_rotation(rig, smp.poses[:n][bad, :2], smp.accels[:n][bad],
                                   near=smp.poses[:n][bad, 2])
            if np.any(np.isnan(rot)):
                k = int(np.argmax(bad))
                raise InfeasibleMoveError(f"re-plan from {describe_pose(p0)} fails at t ="
                                          f" {smp.times[k]:.2f} s, pose {describe_pose(smp.poses[k])}:"
                                          " no rotation in the tolerance is wrench-feasible")
            smp.poses[np.flatnonzero(bad), 2] = rot
            sol = solve_points(rig, smp.poses[:n], smp.accels[:n] + fb)   # the feedback turns it back
            if not np.all(sol.feasible):
                sol = solve_points(rig, smp.poses[:n], smp.accels[:n])
            message = f"rotation adjusted at {int(bad.sum())} points"
            if not np.all(sol.feasible):
                raise InfeasibleMoveError(f"re-plan from {describe_pose(p0)}: {int((~sol.feasible).sum())}"
                                          " points stay infeasible after the rotation adjustment")
        lengths = wire_lengths(rig, smp.poses)
        rates = np.diff(lengths, axis=0) / dt
        efforts = payout_efforts(rates, self._reference_lengths(start_tick) - wire_lengths(rig, p0),
                                 rig.planner, start_tick + np.arange(n))
        paying = efforts > 0.0
        pull = reeling_pulls(rig, commanded_tensions(rig, smp.poses[:n], sol.tensions),
                             drum_inertia_pull(rig, rates, start_tick + np.arange(n)))
        setpoints = np.where(paying, -efforts, pull).astype(np.float32)
        return Batch(start_tick, setpoints, "move", sol.tensions, smp.poses[:n], smp.velocities[:n],
                     smp.accels[:n], traj.duration_s, paying.sum(axis=0).astype(np.int64), message)

    @property
    def samples(self) -> Samples | None:
        return None if self.move is None else self.move.samples
