"""Wrench-feasible motion: rotation choice, trajectory checks, and move planning.

Orientation is a resource: a goal is (x, y) with the rotation free within
+-frame.rotation_tolerance_deg unless the caller fixes it. The planner picks the
rotation with the lowest peak tension among those with a margin (the stop rule's
rotation tolerance) from any rotation the wires cannot hold, keeps the path's
rotations inside the band with the same margin where it can, plans the quintic,
and checks every 10 ms point (gravity plus inertia) for a tension distribution
inside the limits. When points fail it tries the straight rotation interpolation,
then the feasible rotation nearest it, then stretches the duration; if points
still fail it refuses and says where. A start outside the band is planned from
the nearest rotation with margin (the way back in), not refused.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .config import PlannerConfig, RigConfig
from .kinematics import required_wrench, structure_matrix, wire_lengths
from .tension import TensionSolution
from .tension_kernel import distribute_tensions   # tension.distribute_tensions, compiled
from .trajectory import Trajectory, TrajectoryError, plan_trajectory, rest_state

F64 = NDArray[np.float64]

ROTATION_CANDIDATES = 61   # rotations tried across the tolerance band (0.25 deg apart at 7.5 deg)
_PROFILE_KNOTS = 41        # rotation profile resolution along the path
_SPEED_ITERATIONS = 4      # re-plans to bring the wires' speeds within the winch model's margin


class InfeasibleMoveError(ValueError):
    """A goal or move the wires cannot hold; the message says where and why."""


def describe_pose(pose: ArrayLike) -> str:
    p = np.asarray(pose, dtype=np.float64)
    return f"({p[0]:.3f} m, {p[1]:.3f} m, {np.degrees(p[2]):+.2f} deg)"


def solve_points(rig: RigConfig, poses: ArrayLike, accels: ArrayLike | None = None) -> TensionSolution:
    """Tensions for poses (N, 3) with COM accelerations (N, 3) (default: static)."""
    p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    a = np.zeros_like(p) if accels is None else np.atleast_2d(np.asarray(accels, dtype=np.float64))
    return distribute_tensions(structure_matrix(rig, p), required_wrench(rig, a),
                               rig.tension.min_n, rig.tension.max_n)


def rotation_candidates(rig: RigConfig, n: int = ROTATION_CANDIDATES) -> F64:
    tol = rig.frame.rotation_tolerance_rad
    return np.linspace(-tol, tol, n) if tol > 0 else np.zeros(1)


def rotation_margins(feasible: NDArray[np.bool_], rots: F64) -> F64:
    """(N, K) margin of each candidate rotation: its distance to the nearest rotation the wires
    cannot hold, candidates beyond the tolerance band counting as such, less one candidate step
    (the band's edge lies somewhere between the last feasible and the first infeasible
    candidate, so this is a lower bound). -inf where the candidate itself is infeasible."""
    step = float(rots[1] - rots[0]) if rots.size > 1 else 0.0
    ext = np.concatenate([[rots[0] - step], rots, [rots[-1] + step]]) if step > 0 else rots
    bad = np.pad(~feasible, ((0, 0), (1, 1)), constant_values=True) if step > 0 else ~feasible
    dist = np.abs(rots[None, :, None] - ext[None, None, :])            # (1, K, K+2)
    nearest = np.min(np.where(bad[:, None, :], dist, np.inf), axis=2)   # (N, K)
    return np.where(feasible, nearest - step, -np.inf)


def best_rotation(rig: RigConfig, xy: ArrayLike, accels: ArrayLike | None = None,
                  near: ArrayLike | None = None, margin_rad: float | None = None) -> tuple[F64, F64]:
    """Per point (N, 2): the rotation inside the tolerance with the lowest peak tension.

    With `near` (N,) it instead picks the feasible rotation closest to near[i]
    (used to bend a rotation profile as little as possible). margin_rad keeps to
    rotations at least that far from any rotation the wires cannot hold
    (`rotation_margins`); where the band is narrower, to those with the largest margin
    (its middle). Returns (rotations (N,), peak tensions (N,)); NaN / inf where no
    rotation is feasible.
    """
    pts = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    rots = rotation_candidates(rig)
    n, k = pts.shape[0], rots.size
    poses = np.column_stack([np.repeat(pts, k, axis=0), np.tile(rots, n)])
    acc = None if accels is None else np.repeat(np.atleast_2d(accels), k, axis=0)
    peak = solve_points(rig, poses, acc).max_tension.reshape(n, k)
    if margin_rad is not None:
        margin = rotation_margins(np.isfinite(peak), rots)
        wanted = np.minimum(margin_rad, margin.max(axis=1, initial=-np.inf))
        peak = np.where(margin >= wanted[:, None] - 1e-12, peak, np.inf)
    if near is None:
        cost = peak + 1e-6 * np.abs(rots)[None, :]          # ties: the smaller rotation
    else:
        cost = np.where(np.isfinite(peak), np.abs(rots[None, :] - np.asarray(near)[:, None]), np.inf)
    j = np.argmin(cost, axis=1)
    ok = np.isfinite(cost[np.arange(n), j])
    return np.where(ok, rots[j], np.nan), np.where(ok, peak[np.arange(n), j], np.inf)


def rotation_margin_rad(rig: RigConfig) -> float:
    """The margin goal and path rotations keep from the band's edge: the stop rule's rotation
    tolerance, so a frame that stops anywhere the rule accepts is still where the wires hold it."""
    return float(np.radians(rig.planner.rotation_tolerance_deg))


def goal_rotation(rig: RigConfig, x: float, y: float, rotation: float | None = None) -> float:
    """Validate a goal and choose its rotation; raises InfeasibleMoveError with the reason."""
    if not (np.isfinite(x) and np.isfinite(y)) or (rotation is not None and not np.isfinite(rotation)):
        raise InfeasibleMoveError(f"goal ({x}, {y}, {rotation}) is not finite")
    if not (0.0 < x < rig.wall.width_m and 0.0 < y < rig.wall.height_m):
        raise InfeasibleMoveError(f"goal ({x:.3f} m, {y:.3f} m) is off the {rig.wall.width_m} x"
                                  f" {rig.wall.height_m} m wall")
    lo, hi = rig.tension.min_n, rig.tension.max_n
    if rotation is not None:
        if abs(rotation) > rig.frame.rotation_tolerance_rad + 1e-12:
            raise InfeasibleMoveError(f"goal rotation {np.degrees(rotation):.2f} deg exceeds the"
                                      f" +-{rig.frame.rotation_tolerance_deg} deg tolerance")
        if not solve_points(rig, [[x, y, rotation]]).feasible[0]:
            raise InfeasibleMoveError(f"goal {describe_pose([x, y, rotation])} is outside the"
                                      f" wrench-feasible workspace: no tensions in [{lo:.0f}, {hi:.0f}] N"
                                      " hold the frame there at that rotation")
        return float(rotation)
    # Keep the stop tolerance inside the feasible band (whose edge is the tool holder's tolerance
    # or the wires' limits, whichever comes first), so a frame that stops within tolerance of the
    # goal rotation is still where the wires can hold it; where the band is narrower, its middle.
    rot, _ = best_rotation(rig, [[x, y]], margin_rad=rotation_margin_rad(rig))
    if np.isnan(rot[0]):
        raise InfeasibleMoveError(f"goal ({x:.3f} m, {y:.3f} m) is outside the wrench-feasible"
                                  f" workspace: at no rotation within +-{rig.frame.rotation_tolerance_deg}"
                                  f" deg do tensions in [{lo:.0f}, {hi:.0f}] N hold the frame there")
    return float(rot[0])


@dataclass(frozen=True)
class RotationProfile:
    """Rotation as a function of progress along the start->goal segment (0..1)."""
    start_xy: F64
    goal_xy: F64
    knots: F64        # (K,) progress
    rotation: F64     # (K,) rad

    def progress(self, xy: F64) -> F64:
        d = self.goal_xy - self.start_xy
        n2 = float(d @ d)
        if n2 == 0.0:
            return np.ones(xy.shape[0])
        return np.clip((xy - self.start_xy) @ d / n2, 0.0, 1.0)

    def at(self, xy: F64) -> F64:
        return np.interp(self.progress(xy), self.knots, self.rotation)


@dataclass(frozen=True)
class Samples:
    """Sampled motion, every 10 ms: times (n,), poses/velocities/accelerations (n, 3)."""
    times: F64
    poses: F64
    velocities: F64
    accels: F64


def sample_motion(traj: Trajectory, t: F64, profile: RotationProfile | None, dt: float) -> Samples:
    """Evaluate a trajectory at times t; a rotation profile (if any) replaces the rotation axis.

    The profile's rotation is blended in from the trajectory's start rotation over
    the move; angular velocity and acceleration then come from finite differences.
    """
    p, v, a = traj.evaluate(t)
    if profile is not None:
        blend = 1.0 - np.clip(t / traj.duration_s, 0.0, 1.0)
        p0 = traj.evaluate(np.zeros(1))[0][0]
        offset = p0[2] - profile.at(p0[None, :2])[0]
        p[:, 2] = profile.at(p[:, :2]) + offset * blend
        if t.size > 2:
            v[:, 2] = np.gradient(p[:, 2], dt)
            a[:, 2] = np.gradient(v[:, 2], dt)
    return Samples(t, p, v, a)


@dataclass
class Move:
    """A checked move: the reference trajectory, its rotation profile and every 10 ms point."""
    goal: F64                      # (3,) goal pose
    trajectory: Trajectory
    profile: RotationProfile | None
    samples: Samples
    tensions: F64                  # (n, 5) N
    speed_limit_m_s: float         # per-axis speed limit of the move (speed_limit_m_s), before any stretch
    notes: list[str] = field(default_factory=list)


def reel_in_speed_m_s(rig: RigConfig, tension_n: ArrayLike) -> F64:
    """Line speed (m/s) a winch reels in at full duty against a wire tension (told model): the
    supply less the armature's drop at the current for that tension, over the back-EMF constant,
    through the gear onto the drum. 0 where the winch cannot pull that tension at all."""
    w = rig.winch
    current = w.stall_current_a + np.asarray(tension_n, dtype=np.float64) / w.k_tau_n_per_a
    volts = w.supply_v * w.duty_max / (w.duty_max + 1) - w.resistance_ohm * current
    return np.maximum(volts, 0.0) / w.back_emf_v_s_per_rad * (w.drum_diameter_m / 2.0) / w.gear_ratio


def payout_running_share(pl: PlannerConfig) -> float:
    """Mean of the pay-out profile over a period (host_tools.controller.payout_profile): a wire
    pays out only in period - take-up of every period ticks, ramped up and down over
    payout_ramp_ticks at each end (each ramp counts half)."""
    return (pl.payout_period_ticks - pl.payout_take_up_ticks - pl.payout_ramp_ticks) / pl.payout_period_ticks


def payout_speed_m_s(rig: RigConfig) -> float:
    """Line speed (m/s) of the largest pay-out the planner commands (payout_max_n), averaged over
    the pay-out profile (payout_running_share: the take-up pause and the ramps)."""
    pl = rig.planner
    return (pl.payout_max_n - pl.payout_breakaway_n) / pl.payout_n_per_m_s * payout_running_share(pl)


def line_speed_ratio(rig: RigConfig, poses: F64, tensions: F64, dt: float) -> float:
    """Largest share of its winch's line speed any wire needs along sampled poses (n, 3) with
    planned tensions (n, 5): a lengthening wire against `payout_speed_m_s`, a shortening one
    against `reel_in_speed_m_s` at its planned tension. 1.0 is the winch model's limit."""
    if len(poses) < 2:
        return 0.0
    rates = np.diff(wire_lengths(rig, poses), axis=0) / dt          # (n-1, 5), + = lengthening
    reel = reel_in_speed_m_s(rig, np.maximum(tensions[1:], tensions[:-1]))
    need = np.where(rates > 0.0, rates / payout_speed_m_s(rig),
                    -rates / np.maximum(reel, 1e-9))
    return float(np.max(need))


def speed_limit_m_s(rig: RigConfig, peak_tension_n: float) -> float:
    """Per-axis frame speed (m/s) to start a move's search from: `planner.speed_margin` times the
    slower of the reel-in speed at the path's peak tension and the pay-out speed (a wire's rate
    is at most the frame's speed). plan_move then scales it so no wire needs more than the
    margin of its own line speed (`line_speed_ratio`)."""
    line = min(float(reel_in_speed_m_s(rig, peak_tension_n)), payout_speed_m_s(rig))
    return rig.planner.speed_margin * line


def _path_peak_tension(rig: RigConfig, start: F64, goal: F64, profile: RotationProfile | None) -> float:
    """Largest static tension along the start->goal segment (41 knots; tension.max_n where a knot
    is infeasible): what the reeling winches must pull on the way."""
    knots = np.linspace(0.0, 1.0, _PROFILE_KNOTS)
    xy = start[None, :2] + knots[:, None] * (goal[:2] - start[:2])[None, :]
    rot = profile.at(xy) if profile is not None else start[2] + knots * (goal[2] - start[2])
    peak = solve_points(rig, np.column_stack([xy, rot])).max_tension
    return float(np.min([np.max(peak), rig.tension.max_n]))


def motion_limits(rig: RigConfig, speed_m_s: float, stretch: float = 1.0) -> tuple[F64, F64]:
    """Per-axis acceleration and speed limits (x, y, rotation) for a move at speed_m_s, slowed by
    `stretch` (durations x stretch)."""
    pl = rig.planner
    return (np.array([pl.max_accel_m_s2, pl.max_accel_m_s2, pl.max_angular_accel_rad_s2]) / stretch ** 2,
            np.array([speed_m_s, speed_m_s, pl.max_angular_speed_rad_s]) / stretch)


def plan_move(rig: RigConfig, start: ArrayLike, x: float, y: float,
              rotation: float | None = None) -> Move:
    """Plan and check a move from a start state ((3,) pose at rest or (3, 3) state) to (x, y).

    Raises InfeasibleMoveError naming the first failing point when no rotation
    profile or duration makes every point wrench-feasible.
    """
    s = np.asarray(start, dtype=np.float64)
    s = rest_state(s) if s.shape == (3,) else s
    goal = np.array([x, y, goal_rotation(rig, x, y, rotation)])
    recovery = []
    if not solve_points(rig, s[0]).feasible[0]:
        # A frame that ended up outside the band (pushed, or stopped short of a rotation) is
        # still held by its wires, only not with tensions inside the limits. Plan from the
        # nearest rotation with margin there: the move's reference starts back inside the band,
        # and the controller's pose feedback turns the frame to it first.
        rot, _ = best_rotation(rig, s[0][None, :2], near=s[0][2:3], margin_rad=rotation_margin_rad(rig))
        if not np.isfinite(rot[0]):
            raise InfeasibleMoveError(f"start pose {describe_pose(s[0])} is not wrench-feasible at its"
                                      " rotation; no rotation in the tolerance is")
        recovery.append(f"start rotation {np.degrees(s[0, 2]):+.2f} deg is outside the feasible band;"
                        f" the move starts from {np.degrees(rot[0]):+.2f} deg")
        s = s.copy()
        s[0, 2], s[1, 2], s[2, 2] = rot[0], 0.0, 0.0
    dt = rig.control.dt_s
    failure = ""
    profiles: list[RotationProfile | None] = [None]
    if rotation is None:
        # Path rotations with margin first (a frame that strays by the stop tolerance stays
        # feasible), then the straight interpolation, then the feasible rotation nearest it.
        profiles = [_feasible_profile(rig, s[0], goal, rotation_margin_rad(rig)), None,
                    _feasible_profile(rig, s[0], goal)]
    top_speed = float(rig.planner.speed_margin * reel_in_speed_m_s(rig, rig.tension.min_n))
    for profile in profiles:
        speed = speed_limit_m_s(rig, _path_peak_tension(rig, s[0], goal, profile))
        for stretch in (1.0, 2.0, 4.0):
            for _ in range(_SPEED_ITERATIONS):
                a_max, v_max = motion_limits(rig, speed, stretch)
                try:
                    traj = plan_trajectory(s, rest_state(goal), a_max, v_max)
                except TrajectoryError as e:
                    raise InfeasibleMoveError(f"cannot plan from {describe_pose(s[0])}: {e}") from e
                n = int(np.ceil(traj.duration_s / dt - 1e-9)) + 1
                smp = sample_motion(traj, np.minimum(np.arange(n) * dt, traj.duration_s), profile, dt)
                sol = solve_points(rig, smp.poses, smp.accels)
                if not np.all(sol.feasible):
                    break
                # Winch model: the busiest wire uses speed_margin of its line speed (scaled both
                # ways: the start is a bound, a wire's rate is often well below the frame's speed).
                ratio = line_speed_ratio(rig, smp.poses, sol.tensions, dt) / rig.planner.speed_margin
                if 0.97 <= ratio <= 1.0 + 1e-6 or (ratio < 1.0 and speed >= top_speed):
                    break
                speed = min(speed / max(ratio * 1.01, 1e-9), top_speed)
            if np.all(sol.feasible):
                notes = list(recovery)
                if profile is not None:
                    notes.append("rotation profile along the path kept inside the feasible band")
                if stretch > 1.0:
                    notes.append(f"duration stretched x{stretch:g} to lower inertial forces")
                return Move(goal, traj, profile, smp, sol.tensions, speed, notes)
            bad = ~sol.feasible
            k = int(np.argmax(bad))
            failure = (f"at t = {smp.times[k]:.2f} s of {traj.duration_s:.2f} s, pose"
                       f" {describe_pose(smp.poses[k])}, no tensions in [{rig.tension.min_n:.0f},"
                       f" {rig.tension.max_n:.0f}] N give the required wrench"
                       f" {np.array2string(required_wrench(rig, smp.accels[k]), precision=2)}"
                       f" ({int(bad.sum())} of {n} points fail)")
            if not np.any(solve_points(rig, smp.poses[bad]).feasible):
                break       # statically infeasible there: a longer duration cannot help
        if profile is None and len(profiles) == 3 and profiles[2] is None:
            failure += (f"; the path crosses ground where no rotation within"
                        f" +-{rig.frame.rotation_tolerance_deg} deg is feasible")
            break
    raise InfeasibleMoveError(f"move {describe_pose(s[0])} -> {describe_pose(goal)} refused: {failure}")


def _feasible_profile(rig: RigConfig, start: F64, goal: F64, margin_rad: float | None = None
                      ) -> RotationProfile | None:
    """Feasible rotation nearest the straight rotation interpolation, at knots along the path;
    with margin_rad, the nearest with that margin (`best_rotation`). Where the straight value is
    within half a candidate step of the chosen candidate it is kept, so a straight profile that
    already has the margin stays exactly straight. None where some knot has no feasible rotation."""
    knots = np.linspace(0.0, 1.0, _PROFILE_KNOTS)
    xy = start[None, :2] + knots[:, None] * (goal[:2] - start[:2])[None, :]
    straight = start[2] + knots * (goal[2] - start[2])
    rot, _ = best_rotation(rig, xy, near=straight, margin_rad=margin_rad)
    if np.any(np.isnan(rot[1:-1])):
        return None
    cands = rotation_candidates(rig)
    half_step = 0.5 * float(cands[1] - cands[0]) if cands.size > 1 else 0.0
    rot = np.where(np.abs(rot - straight) <= half_step + 1e-12, straight, rot)
    rot[0], rot[-1] = start[2], goal[2]
    return RotationProfile(start[:2].copy(), goal[:2].copy(), knots, rot)
