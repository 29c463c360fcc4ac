"""host_tools.controller at its exact edges: the stop rule's tolerances, the re-start band, what a
hold batch carries, the rotation an out-of-band hold takes, and the one-line refusals. Through the
public API (MotionController, Batch) so these hold whatever else the controller gains."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from host_tools.config import DEFAULT_RIG, RigConfig, load_rig_config
from host_tools.controller import MotionController
from host_tools.estimation import PoseEstimate
from host_tools.planner import InfeasibleMoveError, describe_pose, rotation_candidates, solve_points

START = np.array([1.675, 2.2, 0.0])
GOAL = (1.8, 2.1)


@pytest.fixture(scope="module")
def rig() -> RigConfig:
    """The shipped rig without the pay-out ramps, the tension floor margin and the drums' inertia
    feed-forward (test_controller.py tests those): the base convention these edges pin."""
    told = load_rig_config(DEFAULT_RIG)
    return dataclasses.replace(
        told, planner=dataclasses.replace(told.planner, payout_ramp_ticks=0, tension_floor_margin_n=0.0),
        winch=dataclasses.replace(told.winch, rotor_inertia_kg_m2=0.0))


def _at(pose: np.ndarray, tick: int = 0, velocity: np.ndarray | None = None) -> PoseEstimate:
    return PoseEstimate(np.asarray(pose, dtype=float), np.zeros(3) if velocity is None else velocity, tick)


def _offset_exactly(base: float, d: float) -> float:
    """A float x with x - base == d exactly (so a difference computed from it is exactly d)."""
    x = base + d
    for _ in range(8):
        if x - base == d:
            return float(x)
        x = np.nextafter(x, np.inf if x - base < d else -np.inf)
    raise AssertionError(f"no float at exactly {d} from {base}")


def _beyond(base: float, d: float) -> float:
    """The next float past base + d, away from base: just beyond the edge."""
    x = float(np.nextafter(_offset_exactly(base, d), np.inf if d > 0 else -np.inf))
    assert abs(x - base) > abs(d)
    return x


def _at_distance(goal: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray]:
    """(a pose at exactly d from goal in x, y as the controller measures it, np.hypot of the
    difference; the pose one float further in y). A coordinate difference of exactly d is not a
    float near 2 m, so y sits just inside d and a small x offset makes up the rest."""
    y = goal[1] + d
    while y - goal[1] >= d:
        y = np.nextafter(y, -np.inf)
    dy = y - goal[1]
    x = goal[0] + np.sqrt((d - dy) * (d + dy))
    at = np.array([x, y, goal[2]])
    past = np.array([x, np.nextafter(y, np.inf), goal[2]])
    assert np.hypot(*(at[:2] - goal[:2])) == d and np.hypot(*(past[:2] - goal[:2])) > d    # the premise
    return at, past


def _controller(rig: RigConfig) -> MotionController:
    mc = MotionController(rig)
    mc.set_goal(_at(START), *GOAL)
    assert mc.goal is not None
    return mc


def test_stop_rule_edges_are_inclusive(rig: RigConfig) -> None:
    # Invariant: the frame has arrived when it is within position_tolerance_m of the goal, within
    # rotation_tolerance_deg of its rotation and at most stop_speed_m_s fast, each limit itself
    # included; one float beyond any of them is not arrival.
    mc = _controller(rig)
    pl, g = rig.planner, mc.goal
    assert g is not None
    tol, rot_tol, v_stop = pl.position_tolerance_m, float(np.radians(pl.rotation_tolerance_deg)), pl.stop_speed_m_s
    at_xy, past_xy = _at_distance(g, tol)
    at_r, past_r = np.array([g[0], g[1], _offset_exactly(g[2], -rot_tol)]), np.array([g[0], g[1], _beyond(g[2], -rot_tol)])
    assert mc.at_goal(_at(at_xy)) and mc.at_goal(_at(at_r))
    assert not mc.at_goal(_at(past_xy)) and not mc.at_goal(_at(past_r))
    assert mc.at_goal(_at(g, velocity=np.array([0.0, v_stop, 0.0])))
    assert mc.at_goal(_at(g, velocity=np.array([-v_stop, 0.0, 5.0])))          # the angular speed is not the rule
    assert not mc.at_goal(_at(g, velocity=np.array([float(np.nextafter(v_stop, 1.0)), 0.0, 0.0])))
    assert not mc.at_goal(_at(g, velocity=np.array([0.0, -float(np.nextafter(v_stop, 1.0)), 0.0])))
    assert MotionController(rig).at_goal(_at(START))                           # no goal: nothing to reach


def test_a_holding_controller_moves_again_beyond_twice_the_tolerance(rig: RigConfig) -> None:
    # Invariant: once holding at its goal, the controller keeps holding while the estimate stays
    # within 2 x position_tolerance_m of the goal (that distance included) and starts moving back
    # beyond it.
    tol = rig.planner.position_tolerance_m
    mc = _controller(rig)
    g = mc.goal
    assert g is not None
    b = mc.update(_at(g), 0)
    assert b is not None and b.mode == "hold" and mc.holding
    edge, past = _at_distance(g, 2.0 * tol)
    t = mc.replan_ticks
    b = mc.update(_at(edge, t), t)
    assert b is not None and b.mode == "hold" and mc.holding
    b = mc.update(_at(past, 2 * t), 2 * t)
    assert b is not None and b.mode == "move" and not mc.holding


def test_hold_batch_holds_still_at_the_pose(rig: RigConfig) -> None:
    # Invariant: a hold batch is the pose's static tensions on every point (set-points their float32),
    # at that pose, with zero velocity and acceleration, no duration and no pay-out (counted in
    # int64, as in a move batch); it says why.
    n = rig.control.batch_points
    idle = MotionController(rig)
    b = idle.update(_at(START, 7), 7)
    assert b is not None and b.mode == "hold" and b.message == "no goal"
    assert b.start_tick == 7 + rig.planner.lead_ticks
    static = solve_points(rig, START).tensions
    assert np.array_equal(b.tensions, np.repeat(static, n, axis=0))
    assert np.array_equal(b.setpoints, b.tensions.astype(np.float32)) and b.setpoints.dtype == np.float32
    assert np.array_equal(b.poses, np.repeat(START[None], n, axis=0))
    assert np.array_equal(b.velocities, np.zeros((n, 3))) and np.array_equal(b.accels, np.zeros((n, 3)))
    assert b.duration_s == 0.0 and np.array_equal(b.payout_points, np.zeros(5, dtype=np.int64))
    assert b.payout_points.dtype == np.int64         # counts, as a move batch's are
    mc = _controller(rig)
    assert mc.goal is not None
    arrived = mc.update(_at(mc.goal), 0)
    assert arrived is not None and arrived.mode == "hold" and arrived.message == "at goal"


@pytest.mark.parametrize("rotation_deg,held_deg", [(0.0, 4.75), (11.0, 5.5)])
def test_out_of_band_hold_takes_the_nearest_rotation_with_margin(wide_wall: RigConfig, rotation_deg: float,
                                                                 held_deg: float) -> None:
    # Invariant: a frame outside the feasible rotation band is held with the tensions of the rotation
    # nearest its own that keeps rotation_tolerance_deg (2 deg) from the band's edge: at (2.5, 2.2) on
    # the wide wall the candidates (0.25 deg apart) hold 2.75..7.50 deg, a margin counts from the
    # first rotation that does not hold less one step, so from below that is 2.50 + 0.25 + 2 = 4.75
    # deg, from above 7.75 - 0.25 - 2 = 5.50 deg; x and y stay the estimate's, and the message says so.
    xy = np.array([2.5, 2.2])
    rots = rotation_candidates(wide_wall)
    feasible = solve_points(wide_wall, np.column_stack([np.repeat(xy[None], rots.size, 0), rots])).feasible
    assert np.degrees(rots[feasible][[0, -1]]) == pytest.approx([2.75, 7.5])        # the premise
    assert np.all(feasible[(rots >= rots[feasible][0]) & (rots <= rots[feasible][-1])])
    b = MotionController(wide_wall).update(_at(np.array([*xy, np.radians(rotation_deg)])), 0)
    assert b is not None and b.mode == "hold"
    held = b.poses[0]
    assert held[:2].tolist() == xy.tolist() and np.degrees(held[2]) == pytest.approx(held_deg, abs=1e-9)
    assert np.array_equal(b.poses, np.repeat(held[None], wide_wall.control.batch_points, axis=0))
    assert np.array_equal(b.tensions[0], solve_points(wide_wall, held).tensions[0])
    assert b.message == (f"no goal; tensions of rotation {np.degrees(held[2]):+.2f} deg"
                         " (the estimate's is outside the band)")


def test_a_pose_no_rotation_holds_is_refused_in_one_line(rig: RigConfig) -> None:
    # Invariant: where no rotation in the tolerance is wrench-feasible, holding raises
    # InfeasibleMoveError naming the pose, instead of sending tensions the wires cannot give.
    pose = np.array([0.3, 0.3, 0.0])
    rots = rotation_candidates(rig)
    assert not solve_points(rig, np.column_stack([np.repeat(pose[None, :2], rots.size, 0), rots])).feasible.any()
    with pytest.raises(InfeasibleMoveError) as e:
        MotionController(rig).update(_at(pose), 0)
    assert str(e.value) == (f"cannot hold at {describe_pose(pose)}: no rotation in the tolerance is"
                            " wrench-feasible there")


def test_replan_rate_is_checked_and_sets_the_batch_cadence(rig: RigConfig) -> None:
    # Invariant: replan_hz must lie in (0, rate_hz] (rate_hz itself allowed: a batch every tick);
    # the default is the rig's; the cadence is rate_hz / replan_hz ticks, rounded.
    rate = rig.control.rate_hz
    assert MotionController(rig).replan_ticks == round(rate / rig.planner.replan_hz)
    assert MotionController(rig, replan_hz=rate).replan_ticks == 1
    assert MotionController(rig, replan_hz=rate / 7).replan_ticks == 7
    for bad in (0.0, -1.0, float(np.nextafter(rate, np.inf)), float("nan")):
        with pytest.raises(ValueError, match=rf"^replan_hz must be in \(0, {rate}\], got {bad}$"):
            MotionController(rig, replan_hz=bad)


def _drive_on_reference(mc: MotionController, until: int) -> None:
    """Updates mc every re-planning period from tick 0 to before `until`, the estimate always on
    the reference: its clock (which runs only while the controller drives) then stands at `until`."""
    lead = mc.rig.planner.lead_ticks
    for t in range(0, until, mc.replan_ticks):
        b = mc.update(_at(mc._reference_pose(t + lead), t + lead), t)
        assert b is not None and b.mode == "move"


def _moving(rig: RigConfig) -> tuple[MotionController, int]:
    """A controller 4 s into its move, the estimate on the checked move; (it, the next tick due)."""
    mc = _controller(rig)
    t = 40 * mc.replan_ticks
    _drive_on_reference(mc, t)
    b = mc.update(_at(mc._reference_pose(t + rig.planner.lead_ticks), t), t)
    assert b is not None and b.mode == "move"
    return mc, t + mc.replan_ticks


def test_a_new_goal_is_moved_to_even_when_it_is_near(rig: RigConfig) -> None:
    # Invariant: setting a goal starts a move at once (the next update gives a batch whatever the
    # re-plan cadence), also to a goal within the 2 x tolerance re-start band but beyond the stop rule.
    tol = rig.planner.position_tolerance_m
    mc = MotionController(rig)
    assert mc.update(_at(START), 0) is not None and mc.update(_at(START, 1), 1) is None
    mc.set_goal(_at(START, 1), START[0] + 1.5 * tol, START[1])
    b = mc.update(_at(START, 2), 2)
    assert b is not None and b.mode == "move" and not mc.holding


def test_the_batch_starts_where_the_estimate_will_be_at_its_first_tick(rig: RigConfig) -> None:
    # Invariant: a batch is planned from the estimate extrapolated at its velocity to the batch's start
    # tick (lead_ticks after the call, plus the estimate's own age), not from where the estimate was;
    # the first batch of a move starts its plan at rest (the estimate's velocity moves the start, it is
    # not carried into the plan: test_controller's "starts from rest").
    mc = _controller(rig)
    v = np.array([0.004, -0.003, 0.0])
    est = _at(START, 3, velocity=v)
    b = mc.update(est, 10)
    assert b is not None and b.mode == "move"
    lead_s = (10 + rig.planner.lead_ticks - 3) * rig.control.dt_s
    assert b.poses[0, :2] == pytest.approx(START[:2] + v[:2] * lead_s, abs=1e-12)
    assert b.velocities[0, :2] == pytest.approx([0.0, 0.0], abs=1e-12)


def test_a_replan_carries_the_last_plan_on_and_keeps_its_arrival(rig: RigConfig) -> None:
    # Invariant: re-planned from an estimate on the last plan, a batch continues that plan: it starts with
    # the last batch's velocity and acceleration at its start tick (not the measured velocity, here 0) and
    # arrives when the last one would have.
    mc, t = _moving(rig)
    b1 = mc.last_batch
    assert b1 is not None
    k = t + rig.planner.lead_ticks - b1.start_tick
    b2 = mc.update(_at(b1.poses[k], t + rig.planner.lead_ticks), t)
    assert b2 is not None and b2.mode == "move"
    assert np.array_equal(b2.velocities[0, :2], b1.velocities[k, :2])
    assert np.array_equal(b2.accels[0, :2], b1.accels[k, :2])
    assert np.linalg.norm(b1.velocities[k, :2]) > 0.0 and np.linalg.norm(b1.accels[k, :2]) > 0.0
    assert b2.duration_s == pytest.approx(b1.duration_s - k * rig.control.dt_s, abs=1e-9)


@pytest.mark.parametrize("late,carried", [(0, True), (99, True), (100, False)])
def test_the_last_plan_is_carried_only_while_its_batch_lasts(rig: RigConfig, late: int, carried: bool) -> None:
    # Invariant: a re-plan whose start tick is still inside the last batch (its first point, at the
    # same start tick, to its point batch_points - 1) starts from that plan's velocity; one starting at
    # or after the batch's end starts at rest (the measured velocity is not carried into a plan).
    assert rig.control.batch_points == 100
    mc, t = _moving(rig)
    b0 = mc.last_batch
    assert b0 is not None
    lead = rig.planner.lead_ticks
    b1 = mc.update(_at(b0.poses[t + lead - b0.start_tick], t + lead), t)   # a batch carried on from b0
    assert b1 is not None and np.linalg.norm(b1.velocities[0, :2]) > 0.0     # so its first velocity is not rest
    now = b1.start_tick + late - lead
    mc._next_tick = None                       # due now, whatever the re-planning period
    measured = np.array([0.0005, -0.0003, 0.0])
    b2 = mc.update(_at(b1.poses[min(late, 99)], now + lead, velocity=measured), now)
    assert b2 is not None and b2.mode == "move"
    if carried:
        assert np.array_equal(b2.velocities[0, :2], b1.velocities[late, :2])
    else:
        assert np.array_equal(b2.velocities[0, :2], np.zeros(2))
        assert np.array_equal(b2.accels[0, :2], np.zeros(2))


def test_move_setpoints_are_tensions_or_the_payout_efforts(rig: RigConfig) -> None:
    # Invariant: in a move batch each point's set-point is minus the pay-out effort (payout_efforts of the
    # planned lengthening rate, the length error against the checked move at the start tick and the
    # point's tick) where that effort is positive, else the planned tension, as float32; payout_points
    # counts the paying points of each wire.
    from host_tools.controller import payout_efforts
    from host_tools.kinematics import wire_lengths
    mc, t = _moving(rig)
    lag = np.array([-0.004, 0.003, 0.0])               # the estimate lags the checked move: a length error
    est = _at(mc._reference_pose(t + rig.planner.lead_ticks) + lag, t + rig.planner.lead_ticks)
    b = mc.update(est, t)
    assert b is not None and b.mode == "move"
    n = rig.control.batch_points
    rates = np.diff(wire_lengths(rig, b.poses), axis=0) / rig.control.dt_s           # points 0..n-2
    error = wire_lengths(rig, mc._reference_pose(b.start_tick)) - wire_lengths(rig, b.poses[0])
    efforts = payout_efforts(rates, error, rig.planner, b.start_tick + np.arange(n - 1))
    expect = np.where(efforts > 0.0, -efforts, b.tensions[:-1]).astype(np.float32)
    assert np.array_equal(b.setpoints[:-1], expect)
    assert (efforts > 0.0).any() and (efforts == 0.0).any()
    assert np.array_equal(b.payout_points, (b.setpoints < 0).sum(axis=0))


def test_feedback_is_the_configured_gain_below_saturation(rig: RigConfig) -> None:
    # Invariant: a small offset from where the checked move is at that tick gives the feedback
    # acceleration gain * error / mass (x, y) and moment gain * error / inertia (rotation), exactly;
    # the reference is the move's start before it began and its end after it ended.
    mc = _controller(rig)
    pl, fr = rig.planner, rig.frame
    assert mc.samples is not None
    poses = mc.samples.poses
    d = np.array([0.001, -0.002, 0.003])
    for tick, ref in ((-50, poses[0]), (0, poses[0]), (37, poses[37]), (len(poses) - 1, poses[-1]), (10 ** 6, poses[-1])):
        fb = mc._feedback_accel(ref + d, tick)
        assert fb == pytest.approx([-pl.feedback_force_n_per_m * d[0] / fr.mass_kg,
                                    -pl.feedback_force_n_per_m * d[1] / fr.mass_kg,
                                    -pl.feedback_moment_nm_per_rad * d[2] / fr.inertia_zz_kg_m2], rel=1e-9), tick
    assert np.array_equal(MotionController(rig)._feedback_accel(START, 0), np.zeros(3))


def test_a_zero_feedback_force_limit_gives_no_feedback_force(rig: RigConfig) -> None:
    # Invariant: feedback_max_force_n = 0 (a valid limit: feedback off in x, y) gives zero feedback
    # force, with or without a position error, and no division by the zero norm at zero error.
    off = dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, feedback_max_force_n=0.0))
    mc = _controller(off)
    assert mc.samples is not None
    ref = mc.samples.poses[37]
    for d in (np.zeros(3), np.array([0.01, -0.02, 0.0])):
        fb = mc._feedback_accel(ref + d, 37)
        assert np.array_equal(fb[:2], np.zeros(2)), d


def test_a_feedback_of_exactly_one_is_dropped_where_it_is_infeasible() -> None:
    # Invariant: any nonzero feedback, (1, 1, 1) m/s^2, rad/s^2 included, is dropped (the feedforward
    # alone solved) where the points are infeasible with it and feasible without. Gains chosen so the
    # feedback is exactly 1: force gain mass / e at an error of e = 2^-6 m, a moment saturated at I.
    told = load_rig_config(DEFAULT_RIG)
    fr, e = told.frame, 1.0 / 64
    rig = dataclasses.replace(told, planner=dataclasses.replace(
        told.planner, feedback_force_n_per_m=fr.mass_kg / e, feedback_max_force_n=1e6,
        feedback_moment_nm_per_rad=1e6, feedback_max_moment_nm=fr.inertia_zz_kg_m2))
    mc = MotionController(rig)
    mc.set_goal(_at(np.array([2.54, 1.0, 0.0])), 2.59, 1.0)    # near the wall's right edge
    pose = mc._reference_pose(0) - np.array([e, e, 1e-4])
    assert np.array_equal(mc._feedback_accel(pose, 0), np.ones(3))
    batch = mc.update(_at(pose, 0), -rig.planner.lead_ticks)  # the batch starts at tick 0, from pose
    assert batch is not None and batch.mode == "move"
    assert batch.message == "feedback dropped (infeasible with it)"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_replan_from_a_too_fast_plan_starts_inside_the_speed_limits(rig: RigConfig, sign: float) -> None:
    # Invariant: a carried velocity beyond the move's speed limits (a plan made under other limits)
    # is clipped to 0.98 of them, in either direction, before re-planning, so the plan can keep them.
    from host_tools.planner import motion_limits
    mc, t = _moving(rig)
    assert mc.move is not None and mc.last_batch is not None
    _, v_max = motion_limits(rig, mc.move.speed_limit_m_s)
    b1 = mc.last_batch
    fast = b1.velocities.copy()
    fast[:, 0], fast[:, 1] = 10 * v_max[0] * sign, -10 * v_max[1] * sign
    mc.last_batch = dataclasses.replace(b1, velocities=fast)
    k = t + rig.planner.lead_ticks - b1.start_tick
    b = mc.update(_at(b1.poses[k], t + rig.planner.lead_ticks), t)
    assert b is not None and b.mode == "move"
    assert b.velocities[0, :2] == pytest.approx([0.98 * v_max[0] * sign, -0.98 * v_max[1] * sign], rel=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_carried_acceleration_is_clipped_into_the_limits(rig: RigConfig, sign: float) -> None:
    # Invariant: a re-plan starts with the last plan's acceleration clipped to 0.98 of the move's
    # acceleration limits, in either direction: a short move (3 cm in x, rotation kept) whose plan
    # peaks above that (it may use 99-100 % of the limit) is re-planned from the clipped value.
    from host_tools.planner import motion_limits
    lead = rig.planner.lead_ticks
    mc = MotionController(rig)
    mc.set_goal(_at(START), START[0] + sign * 0.03, START[1], 0.0)
    assert mc.move is not None
    a_max, _ = motion_limits(rig, mc.move.speed_limit_m_s)
    b = mc.update(_at(START, lead), 0)
    assert b is not None and b.mode == "move"
    clipped = 0
    for now in range(mc.replan_ticks, 200, mc.replan_ticks):     # the first 2 s of the 5.9 s move
        k = now + lead - b.start_tick
        carried = b.accels[k, 0]
        b = mc.update(_at(b.poses[k], now + lead), now)
        assert b is not None and b.mode == "move"
        assert b.accels[0, 0] == pytest.approx(np.clip(carried, -0.98 * a_max[0], 0.98 * a_max[0]), rel=1e-12)
        clipped += abs(carried) > 0.98 * a_max[0]
    assert clipped > 0                                   # the premise: the plan did go above 0.98


def test_a_carried_state_no_plan_can_keep_restarts_the_acceleration_at_zero(rig: RigConfig) -> None:
    # Invariant: when the last plan's state (here 0.98 of the speed limit and still accelerating towards
    # the goal at half the limit) leaves no quintic to rest within the limits, the re-plan keeps its
    # velocity but restarts its acceleration at zero (a tension step of m * a) instead of failing.
    import dataclasses
    from host_tools.planner import motion_limits
    lead = rig.planner.lead_ticks
    mc = MotionController(rig)
    mc.set_goal(_at(START), START[0] + 0.1, START[1], 0.0)
    assert mc.move is not None
    a_max, v_max = motion_limits(rig, mc.move.speed_limit_m_s)
    b = mc.update(_at(START, lead), 0)
    assert b is not None and b.mode == "move"
    n = len(b.velocities)
    mc.last_batch = dataclasses.replace(b, velocities=np.tile([0.98 * v_max[0], 0.0, 0.0], (n, 1)),
                                        accels=np.tile([0.5 * a_max[0], 0.0, 0.0], (n, 1)))
    b2 = mc.update(_at(START, lead + mc.replan_ticks), mc.replan_ticks)
    assert b2 is not None and b2.mode == "move" and 0.0 < b2.duration_s < np.inf
    assert np.array_equal(b2.accels[0, :2], np.zeros(2))
    assert b2.velocities[0, :2] == pytest.approx([0.98 * v_max[0], 0.0], abs=1e-15)
    assert b2.poses[0, :2] == pytest.approx(START[:2], abs=1e-15)


def test_a_replan_follows_the_checked_moves_rotation_profile(wide_wall: RigConfig) -> None:
    # Invariant: where the checked move bends its rotation along a profile (the wide wall's narrow band),
    # re-plans sample that profile too: from an estimate on the checked move, every point's rotation is
    # the profile's at its position, so no point needs adjusting.
    mc = MotionController(wide_wall)
    mc.set_goal(_at(np.array([2.5, 2.2, 0.0])), 3.25, 2.4)
    assert mc.move is not None and mc.move.profile is not None           # the premise
    t, lead = 300, wide_wall.planner.lead_ticks
    b = mc.update(_at(mc._reference_pose(t + lead), t + lead), t)
    assert b is not None and b.mode == "move" and b.message == ""
    assert b.poses[:, 2] == pytest.approx(mc.move.profile.at(b.poses[:, :2]), abs=1e-9)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_a_replan_never_leaves_the_rotation_tolerance(mockup: RigConfig, sign: float) -> None:
    # Invariant: an estimate spinning fast (10 rad/s) at the edge of the rotation tolerance extrapolates
    # beyond it; the re-planned rotation is clipped to the tolerance on either side. Near (0.49, 3.58) on
    # the mock-up only -7.50..-4.75 deg hold: at -7.5 deg the points hold without the pose feedback
    # (dropped, said so); at +7.5 deg every point is moved to the nearest rotation that holds, -4.75 deg
    # (said so).
    tol = mockup.frame.rotation_tolerance_rad
    xy = np.array([0.49375, 3.5833333333333335])
    mc = MotionController(mockup)
    mc.set_goal(_at(np.array([*xy, -0.05])), 0.52, 3.55)
    off = np.array([0.001, -0.001])                   # off the reference in x and y too: no feedback axis is 0
    b = mc.update(_at(np.array([*(xy + off), sign * (tol - 0.001)]), 0, velocity=np.array([0.0, 0.0, sign * 10.0])), 0)
    assert b is not None and b.mode == "move"
    assert np.all(mc._feedback_accel(b.poses[0], b.start_tick) != 0.0)
    assert np.all(np.abs(b.poses[:, 2]) <= tol)
    if sign < 0:
        assert np.all(b.poses[:, 2] == -tol) and b.message == "feedback dropped (infeasible with it)"
        # dropped means the planned acceleration alone, not no acceleration at all
        assert np.any(b.accels != 0.0)
        assert np.array_equal(b.tensions, solve_points(mockup, b.poses, b.accels).tensions)
    else:
        assert b.message == f"rotation adjusted at {mockup.control.batch_points} points"
        # the adjusted points get the pose feedback back where it holds (here it does)
        p0 = np.array([*(xy + off), sign * (tol - 0.001)]) + np.array([0.0, 0.0, sign * 10.0]) * (
            b.start_tick * mockup.control.dt_s)
        with_feedback = solve_points(mockup, b.poses, b.accels + mc._feedback_accel(p0, b.start_tick))
        assert with_feedback.feasible.all() and np.array_equal(b.tensions, with_feedback.tensions)
        assert np.degrees(b.poses[:, 2]) == pytest.approx(np.full(len(b.poses), -4.75), abs=1e-9)   # the nearest that holds


def test_move_tensions_carry_the_planned_acceleration_and_the_feedback(rig: RigConfig) -> None:
    # Invariant: a move batch's tensions are the wrench-feasible tensions for the planned acceleration
    # plus the pose feedback towards the checked move (every axis of it here), when those are feasible
    # (then nothing is dropped and nothing said).
    mc, t = _moving(rig)
    lag = np.array([-0.004, 0.003, 0.002])
    b = mc.update(_at(mc._reference_pose(t + rig.planner.lead_ticks) + lag, t + rig.planner.lead_ticks), t)
    assert b is not None and b.mode == "move" and b.message == ""
    fb = mc._feedback_accel(b.poses[0], b.start_tick)
    assert np.all(fb != 0.0)
    assert np.array_equal(b.tensions, solve_points(rig, b.poses, b.accels + fb).tensions)


def test_a_replan_off_the_profile_blends_its_offset_out_over_the_move(wide_wall: RigConfig) -> None:
    # Invariant: a re-plan from an estimate whose rotation is off the checked move's profile takes the
    # profile (not a quintic of its own in rotation): each point's rotation is the profile's at its
    # position plus the estimate's offset from it, blended out linearly in time over the re-plan.
    mc = MotionController(wide_wall)
    mc.set_goal(_at(np.array([2.5, 2.2, 0.0])), 3.25, 2.4)
    assert mc.move is not None and mc.move.profile is not None           # the premise
    t, lead, dt = 300, wide_wall.planner.lead_ticks, wide_wall.control.dt_s
    on = mc._reference_pose(t + lead)
    offset = float(np.radians(0.1))
    b = mc.update(_at(on + np.array([0.0, 0.0, offset]), t + lead), t)
    assert b is not None and b.mode == "move" and b.message == ""
    blend = 1.0 - np.arange(len(b.poses)) * dt / b.duration_s
    start_offset = on[2] + offset - mc.move.profile.at(b.poses[:1, :2])[0]
    assert abs(start_offset) > 0.5 * offset                               # the premise: off the profile
    assert b.poses[:, 2] == pytest.approx(mc.move.profile.at(b.poses[:, :2]) + start_offset * blend, abs=1e-9)


def test_a_hold_commands_the_raised_floor_and_keeps_the_planned_tensions(rig: RigConfig) -> None:
    # Invariant: with a tension floor margin told, a hold batch's set-points are the pose's static
    # tensions raised to min_n + margin on every wire (the same wrench: commanded_tensions at that
    # pose), while the batch's tensions stay the plan's.
    from host_tools.controller import commanded_tensions
    margin = 150.0
    told = dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, tension_floor_margin_n=margin))
    b = MotionController(told).update(_at(START), 0)
    assert b is not None and b.mode == "hold"
    static = solve_points(told, START).tensions
    raised = commanded_tensions(told, START[None], static)
    assert np.all(raised >= told.tension.min_n + margin - 1e-6) and not np.array_equal(raised, static)
    assert np.array_equal(b.setpoints, np.repeat(raised, told.control.batch_points, axis=0).astype(np.float32))
    assert np.array_equal(b.tensions, np.repeat(static, told.control.batch_points, axis=0))


def test_a_replan_clips_the_rotation_at_the_upper_tolerance_where_it_holds(rig: RigConfig) -> None:
    # Invariant: an estimate spinning fast (10 rad/s) just inside +rotation_tolerance extrapolates beyond
    # it; the re-plan clips every point to +tolerance exactly, and where that rotation holds (at the
    # start, +7.5 deg does) nothing is adjusted.
    tol = rig.frame.rotation_tolerance_rad
    assert solve_points(rig, np.array([*START[:2], tol])).feasible[0]        # the premise
    mc = _controller(rig)
    b = mc.update(_at(np.array([*START[:2], tol - 0.001]), 0, velocity=np.array([0.0, 0.0, 10.0])), 0)
    assert b is not None and b.mode == "move" and b.message == ""
    assert np.all(b.poses[:, 2] == tol)


def test_a_replan_from_where_no_rotation_holds_is_refused_in_one_line(rig: RigConfig) -> None:
    # Invariant: a re-plan whose points have no wrench-feasible rotation in the tolerance (an estimate
    # far outside the workspace) raises InfeasibleMoveError naming where it starts and the first
    # failing point's time and pose, instead of sending tensions the wires cannot give.
    mc = _controller(rig)
    far = np.array([0.3, 0.3, 0.0])
    with pytest.raises(InfeasibleMoveError) as e:
        mc.update(_at(far), 0)
    assert str(e.value) == (f"re-plan from {describe_pose(far)} fails at t = 0.00 s, pose {describe_pose(far)}:"
                            " no rotation in the tolerance is wrench-feasible")


def test_adjusted_points_drop_the_feedback_where_it_does_not_hold(mockup: RigConfig) -> None:
    # Invariant: after the rotation adjustment the feedback is tried again; where the points do not hold
    # with it (here 3 cm off the reference in x and y, the feedback saturated) the batch carries the
    # feedforward alone at the adjusted rotation (feasible: the adjustment chose it so), not no tensions.
    tol = mockup.frame.rotation_tolerance_rad
    xy = np.array([0.49375, 3.5833333333333335])
    mc = MotionController(mockup)
    mc.set_goal(_at(np.array([*xy, -0.05])), 0.52, 3.55)
    est = _at(np.array([*(xy + 0.03), tol - 0.001]), 0, velocity=np.array([0.0, 0.0, 10.0]))
    b = mc.update(est, 0)
    assert b is not None and b.mode == "move"
    assert b.message == f"rotation adjusted at {mockup.control.batch_points} points"
    p0 = est.pose + est.velocity * (b.start_tick * mockup.control.dt_s)
    assert not solve_points(mockup, b.poses, b.accels + mc._feedback_accel(p0, b.start_tick)).feasible.all()
    alone = solve_points(mockup, b.poses, b.accels)
    assert alone.feasible.all() and np.array_equal(b.tensions, alone.tensions)


@pytest.mark.parametrize("case", ["across_the_pause", "tiny_efforts", "floor_margin", "drum_inertia"])
def test_move_setpoints_on_absolute_ticks_any_effort_and_the_raised_floor(rig: RigConfig, case: str) -> None:
    # Invariant: a move batch's set-points are minus the pay-out effort where it is positive (however
    # small: 0.3-0.6 N with no breakaway and 20 N per m/s, 4 s into the move), judged on the points' absolute ticks (a batch
    # from tick 245 pays nothing in the take-up pause at 250..299 and pays out before and after it), else
    # the commanded tensions (with a floor margin told: the planned ones raised, commanded_tensions).
    from host_tools.controller import commanded_tensions, payout_efforts
    from host_tools.kinematics import wire_lengths
    pl = rig.planner
    told = {"across_the_pause": rig,
            "tiny_efforts": dataclasses.replace(rig, planner=dataclasses.replace(pl, payout_breakaway_n=0.0,
                                                                                 payout_n_per_m_s=20.0)),
            "floor_margin": dataclasses.replace(rig, planner=dataclasses.replace(pl, tension_floor_margin_n=150.0)),
            "drum_inertia": dataclasses.replace(rig, winch=dataclasses.replace(rig.winch, rotor_inertia_kg_m2=3.0e-5))}[case]
    lead, n, dt = pl.lead_ticks, rig.control.batch_points, rig.control.dt_s
    now = 240 if case in ("across_the_pause", "drum_inertia") else 400
    mc = MotionController(told)
    mc.set_goal(_at(START), *GOAL)
    _drive_on_reference(mc, now)
    b = mc.update(_at(mc._reference_pose(now + lead), now + lead), now)
    assert b is not None and b.mode == "move"
    ticks = b.start_tick + np.arange(n - 1)
    rates = np.diff(wire_lengths(told, b.poses), axis=0) / dt
    error = wire_lengths(told, mc._reference_pose(b.start_tick)) - wire_lengths(told, b.poses[0])
    efforts = payout_efforts(rates, error, told.planner, ticks)
    commanded = commanded_tensions(told, b.poses, b.tensions)
    paying = b.setpoints < 0
    assert np.array_equal(b.payout_points, paying.sum(axis=0)) and b.payout_points.dtype == np.int64
    if case == "drum_inertia":   # the feed-forward on the points' absolute ticks (the last two need point n)
        from host_tools.controller import drum_inertia_pull, reeling_pulls
        pull = reeling_pulls(told, commanded[:-1], drum_inertia_pull(told, rates, ticks))
        assert np.array_equal(b.setpoints[:-3], np.where(efforts > 0.0, -efforts, pull).astype(np.float32)[:-2])
        assert not np.array_equal(pull, commanded[:-1])
        return
    assert np.array_equal(b.setpoints[:-1], np.where(efforts > 0.0, -efforts, commanded[:-1]).astype(np.float32))
    if case == "across_the_pause":
        pause = (ticks % pl.payout_period_ticks) >= pl.payout_period_ticks - pl.payout_take_up_ticks
        assert pause.sum() == pl.payout_take_up_ticks and b.start_tick == 245
        assert not paying[:-1][pause].any() and paying[:-1][~pause].any(axis=0).sum() >= 2
    elif case == "tiny_efforts":
        assert paying.any() and np.all(b.setpoints[paying] > -1.0), b.setpoints[paying].min()
    else:
        assert np.all(commanded >= rig.tension.min_n + 150.0 - 1e-6) and not np.array_equal(commanded, b.tensions)


def test_a_new_goal_at_the_tick_of_the_last_batch_carries_its_first_point(rig: RigConfig) -> None:
    # Invariant: a re-plan whose start tick is the last move batch's own start tick (a new goal set and
    # planned in the same tick) carries that batch's first point's velocity, not the measured one.
    mc, t = _moving(rig)
    b1 = mc.last_batch
    assert b1 is not None
    now = b1.start_tick - rig.planner.lead_ticks
    mc.set_goal(_at(b1.poses[0], now), GOAL[0] + 0.05, GOAL[1])
    b2 = mc.update(_at(b1.poses[0], now + rig.planner.lead_ticks, velocity=np.array([0.0005, -0.0003, 0.0])), now)
    assert b2 is not None and b2.mode == "move"
    assert np.array_equal(b2.velocities[0, :2], b1.velocities[0, :2])


def test_the_reference_is_timed_from_the_estimate_the_goal_was_set_at(rig: RigConfig) -> None:
    # Invariant: the checked move's reference starts at the tick of the estimate set_goal planned from:
    # at that tick it is the move's first pose, k ticks later its k-th, before it the first.
    mc = MotionController(rig)
    mc.set_goal(_at(START, 500), *GOAL)
    assert mc.samples is not None
    poses = mc.samples.poses
    assert np.array_equal(mc._reference_pose(500), poses[0]) and np.array_equal(mc._reference_pose(537), poses[37])
    assert np.array_equal(mc._reference_pose(10), poses[0])


def test_feedback_moment_saturates_in_both_directions(rig: RigConfig) -> None:
    # Invariant: the feedback moment is clipped to +-feedback_max_moment_nm: a large rotation error of
    # either sign gives the limit with that sign.
    mc = _controller(rig)
    for sign in (1.0, -1.0):
        fb = mc._feedback_accel(START + np.array([0.0, 0.0, -sign * 1.0]), 0)
        assert fb[2] * rig.frame.inertia_zz_kg_m2 == pytest.approx(sign * rig.planner.feedback_max_moment_nm)


def test_a_new_controller_holds_and_a_slow_replan_rate_is_allowed(rig: RigConfig) -> None:
    # Invariant: a controller without a goal is holding; any replan_hz above 0 up to rate_hz is allowed
    # (1 Hz and 0.5 Hz too: a batch every 100 / 200 ticks); a move that leaves a hold says so (holding False).
    assert MotionController(rig).holding is True
    assert MotionController(rig, replan_hz=1.0).replan_ticks == 100
    assert MotionController(rig, replan_hz=0.5).replan_ticks == 200
    mc = _controller(rig)
    assert mc.holding is False
    g = mc.goal
    assert g is not None and mc.update(_at(g), 0).mode == "hold" and mc.holding is True     # type: ignore[union-attr]
    far = np.array([g[0] + 0.05, g[1], g[2]])
    assert mc.update(_at(far, 10), 10).mode == "move" and mc.holding is False              # type: ignore[union-attr]


def _lagging(rig: RigConfig, lag_max: float) -> tuple[MotionController, int]:
    """A controller with planner.reference_max_lag_m = lag_max driven 2 s on its reference;
    (it, the tick its next batch is due)."""
    mc = MotionController(dataclasses.replace(rig, planner=dataclasses.replace(rig.planner,
                                                                               reference_max_lag_m=lag_max)))
    mc.set_goal(_at(START), *GOAL)
    _drive_on_reference(mc, 200)
    return mc, 200


@pytest.mark.parametrize("share, advanced", [(0.0, 1.0), (0.5, 0.5), (1.0, 0.0), (1.2, 0.0)])
def test_the_reference_advances_slower_the_further_the_frame_is_behind(rig: RigConfig, share: float,
                                                                        advanced: float) -> None:
    # Invariant: per batch the reference's clock advances by the ticks since the last one times
    # 1 - lag / reference_max_lag_m, and not at all from that lag on (never back): a frame on its
    # reference gets it at the controller's pace, one half the limit behind half of it.
    mc, t = _lagging(rig, 0.05)
    i0, ref = mc._ref_index, mc._reference_pose(mc._ref_tick)
    pose = ref + np.array([0.6, 0.8, 0.0]) * share * 0.05        # |(0.6, 0.8)| = 1: the lag is share x limit
    b = mc.update(_at(pose, t + rig.planner.lead_ticks), t)
    assert b is not None and b.mode == "move"
    assert mc._ref_tick == t + rig.planner.lead_ticks
    assert mc._ref_index == pytest.approx(i0 + advanced * mc.replan_ticks, abs=1e-9)


@pytest.mark.parametrize("lag_max, advanced", [(0.05, 10), (0.0, 260)])
def test_a_pause_in_driving_does_not_run_the_reference_on(rig: RigConfig, lag_max: float, advanced: int) -> None:
    # Invariant: with the reference waiting for the frame (reference_max_lag_m > 0), ticks without
    # batches (the loop's length-disagreement hold sends none for 2.5 s) advance it by one
    # re-planning period at most; with 0 it keeps the controller's time, the whole gap (the last
    # batch was at tick 190, this one 260 ticks later).
    mc, t = _lagging(rig, lag_max)
    assert mc.replan_ticks == 10
    i0, here = mc._ref_index, mc._reference_pose(mc._ref_tick)
    later = t + 250
    b = mc.update(_at(here, later + rig.planner.lead_ticks), later)
    assert b is not None and b.mode == "move"
    assert mc._ref_index == pytest.approx(i0 + advanced, abs=1e-9)


def test_a_frame_that_does_not_move_is_never_left_further_behind_than_the_limit(rig: RigConfig) -> None:
    # Invariant: a frame held where the move starts (its reeling wires cannot lift it) is left at
    # most reference_max_lag_m behind (plus what the reference moves in the last period it
    # advanced), and the reference gets close to that (it waits, not stops).
    mc, _ = _lagging(rig, 0.05)
    mc.set_goal(_at(START, 0), *GOAL)
    mc._next_tick = None
    lags = []
    for t in range(0, 6000, mc.replan_ticks):
        mc.update(_at(START, t + rig.planner.lead_ticks), t)
        lags.append(float(np.hypot(*(mc._reference_pose(mc._ref_tick)[:2] - START[:2]))))
    assert mc.move is not None
    step = mc.replan_ticks * rig.control.dt_s * float(np.max(np.hypot(*mc.move.samples.velocities[:, :2].T)))
    assert 0.0 < step < 0.002 and max(lags) <= 0.05 + step and lags[-1] > 0.045


@pytest.mark.parametrize("goal_tick", [5, 20])
def test_a_batch_at_or_before_the_references_tick_does_not_move_it(rig: RigConfig, goal_tick: int) -> None:
    # Invariant: the reference's clock never runs on for a batch taking effect at (0 ticks since)
    # or before (a goal set from an estimate newer than the batch's tick) where it stands.
    mc = MotionController(dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, reference_max_lag_m=0.05)))
    mc.set_goal(_at(START, goal_tick), *GOAL)
    b = mc.update(_at(START, goal_tick), 0)
    assert b is not None and b.start_tick == rig.planner.lead_ticks == 5
    assert mc._ref_index == 0.0 and mc._ref_tick == 5
