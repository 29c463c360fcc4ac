"""MotionController: batch format and timing, set-point convention, pay-out efforts, refusal,
and a closed loop against a kinematic stand-in plant with noisy IMU fixes."""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.config import RigConfig
import dataclasses

from host_tools.controller import (PAYOUT_MIN_SPEED_M_S, Batch, MotionController, along_the_way,
                                   commanded_tensions, drum_inertia_pull, payout_efforts, payout_profile,
                                   reeling_pulls)
from host_tools.kinematics import structure_matrix
from host_tools.estimation import PoseEstimate, PoseKalmanFilter, least_squares_pose, wire_plane_angles
from host_tools.kinematics import wire_lengths
from host_tools.planner import InfeasibleMoveError, payout_running_share, solve_points

START = np.array([1.675, 2.2, 0.0])


def _at(pose: np.ndarray, tick: int = 0) -> PoseEstimate:
    return PoseEstimate(np.asarray(pose, dtype=float), np.zeros(3), tick)


def test_batches_are_float32_tagged_and_paced(rig: RigConfig) -> None:
    # Invariant: a batch is (batch_points, 5) float32 taking effect lead_ticks after the call,
    # one per re-plan period (None in between), and 100 Hz re-planning is possible.
    mc = MotionController(rig)
    mc.set_goal(_at(START), 1.8, 2.1)
    b = mc.update(_at(START, 40), 40)
    assert isinstance(b, Batch) and b.setpoints.dtype == np.float32
    assert b.setpoints.shape == (rig.control.batch_points, 5)
    assert b.start_tick == 40 + rig.planner.lead_ticks
    assert all(mc.update(_at(START, t), t) is None for t in range(41, 40 + mc.replan_ticks))
    assert mc.update(_at(START, 40 + mc.replan_ticks), 40 + mc.replan_ticks) is not None
    fast = MotionController(rig, replan_hz=100.0)
    fast.set_goal(_at(START), 1.8, 2.1)
    assert all(fast.update(_at(START, t), t) is not None for t in range(5))
    with pytest.raises(ValueError):
        MotionController(rig, replan_hz=1000.0)


def test_setpoints_follow_the_convention(rig: RigConfig) -> None:
    # Invariant (docs/force-setpoints.md): finite values; tension targets inside the limits;
    # pay-out (negative) only on wires the plan lengthens (the estimate here follows the plan
    # exactly, so no length error), never beyond -payout_max_n.
    mc = MotionController(rig)
    mc.set_goal(_at(START), 1.8, 2.1)
    paid = 0
    for t in range(0, 6000, mc.replan_ticks):
        b = mc.update(_at(mc._reference_pose(t + rig.planner.lead_ticks), t), t)
        assert b is not None and np.all(np.isfinite(b.setpoints))
        pos = b.setpoints[b.setpoints > 0]
        # a reeling drum's pull may drop below the planned minimum while the frame slows (its
        # inertia fed forward), never below half of it nor where the slack check arms; the planned
        # tensions keep the limits
        floor = max(0.5 * rig.tension.min_n, rig.faults.slack_force_n)
        assert np.all(pos >= np.float32(floor)) and np.all(pos <= np.float32(rig.tension.max_n))
        assert np.all(b.tensions >= rig.tension.min_n - 1e-6) and np.all(b.tensions <= rig.tension.max_n + 1e-6)
        assert np.all(b.setpoints >= -np.float32(rig.planner.payout_max_n))
        lengthening = np.diff(wire_lengths(rig, b.poses), axis=0) > 0
        assert not np.any((b.setpoints[:-1] < 0) & ~lengthening)
        paid += int(b.payout_points.sum())
    assert paid > 0


def test_payout_effort_follows_speed_and_length_error(rig: RigConfig) -> None:
    # Invariant: effort = breakaway + (rate * P / (P - U) + gain * capped error) *
    # payout_n_per_m_s, capped at payout_max_n (P, U: the pay-out period and its take-up pause,
    # so the rate holds on average); a wire that should not get longer (speed <=
    # PAYOUT_MIN_SPEED_M_S) gets 0 (it keeps its tension); a lagging wire pays out faster, one
    # ahead slower.
    pl = rig.planner
    at = np.array([pl.payout_ramp_ticks], dtype=np.int64)   # past the ramp: full pay-out
    rates = np.array([[0.01, -0.01, 0.0, 0.0, 0.5]])
    err = np.array([0.0, 0.0, 0.005, -0.005, 0.0])
    e = payout_efforts(rates, err, pl, at)[0]
    share = payout_running_share(pl)
    assert share < 1.0 and payout_profile(pl, at)[0] == 1.0
    assert e[0] == pytest.approx(pl.payout_breakaway_n + 0.01 / share * pl.payout_n_per_m_s)
    assert e[1] == 0.0 and e[3] == 0.0
    assert e[2] == pytest.approx(pl.payout_breakaway_n + pl.payout_gain_per_s * 0.005 * pl.payout_n_per_m_s)
    assert e[4] == pl.payout_max_n
    capped = payout_efforts(np.zeros((1, 5)), np.full(5, 10.0), pl, at)[0]
    assert capped == pytest.approx(np.full(5, min(pl.payout_max_n, pl.payout_breakaway_n + pl.payout_gain_per_s
                                                  * pl.payout_max_error_m * pl.payout_n_per_m_s)))
    tiny = payout_efforts(np.full((1, 5), 0.5 * PAYOUT_MIN_SPEED_M_S), np.zeros(5), pl, at)
    assert np.all(tiny == 0.0)


def test_payout_pauses_for_slack_take_up_on_absolute_ticks(rig: RigConfig) -> None:
    # Invariant: the last payout_take_up_ticks of every payout_period_ticks (counted from tick 0,
    # so every re-plan agrees) carry no pay-out on any wire; every other point pays out.
    pl = rig.planner
    n = 3 * pl.payout_period_ticks
    ticks = 1234 + np.arange(n, dtype=np.int64)
    e = payout_efforts(np.full((n, 5), 0.01), np.zeros(5), pl, ticks)
    pause = (ticks % pl.payout_period_ticks) >= pl.payout_period_ticks - pl.payout_take_up_ticks
    # outside it every point pays out but the ramps' first and last ticks, whose share of the
    # wanted speed is below PAYOUT_MIN_SPEED_M_S
    fast = payout_profile(pl, ticks) * 0.01 / payout_running_share(pl) > PAYOUT_MIN_SPEED_M_S
    assert np.all(e[pause] == 0.0) and np.all(e[~pause & fast] > 0.0) and np.all(e[~fast] == 0.0)
    assert np.sum(~pause & ~fast) <= 3 * 2 * max(pl.payout_ramp_ticks // 10, 1)
    assert pause.sum() == 3 * pl.payout_take_up_ticks


@pytest.mark.parametrize("ramp", [0, 1, 40, 74])
def test_payout_profile_ramps_inside_the_stretch_and_keeps_the_mean(rig: RigConfig, ramp: int) -> None:
    # Invariant: the profile is 0 in the take-up pause and 0..1 elsewhere, rises over the first
    # and falls over the last payout_ramp_ticks of a stretch (symmetric: the frame starts as
    # gently as it stops), is 1 between, and its mean over a period is payout_running_share,
    # the share the feed-forward divides by and the planner's pay-out speed uses.
    pl = dataclasses.replace(rig.planner, payout_period_ticks=200, payout_take_up_ticks=50, payout_ramp_ticks=ramp)
    ticks = 400 + np.arange(200, dtype=np.int64)
    f = payout_profile(pl, ticks)
    run = f[:150]
    assert np.all(f[150:] == 0.0) and np.all((run > 0.0) & (run <= 1.0))
    assert np.allclose(run, run[::-1])
    if ramp:
        assert np.all(np.diff(run[:ramp]) > 0) and np.all(run[ramp:150 - ramp] == 1.0) and run[0] < 1.0
    else:
        assert np.all(run == 1.0)
    assert f.mean() == pytest.approx(payout_running_share(pl))
    # a constant planned rate is paid out at that rate on average over a period (within the
    # ramp ends' few ticks below PAYOUT_MIN_SPEED_M_S, which hold instead)
    rate = 0.01
    e = payout_efforts(np.full((200, 5), rate), np.zeros(5), pl, ticks)
    speed = np.where(e > 0, (e - pl.payout_breakaway_n) / pl.payout_n_per_m_s, 0.0)
    assert np.all(e < pl.payout_max_n) and speed[:, 0].mean() == pytest.approx(rate, rel=0.01)


def test_commanded_tensions_keep_the_wrench_above_the_floor_where_they_can(rig: RigConfig) -> None:
    # Invariant: the commanded tensions make the planned wrench exactly (A t equal), keep every
    # wire at least tension.min_n + tension_floor_margin_n where the wires can hold that, fall
    # back to the plan where they cannot (the workspace does not shrink), never exceed
    # tension.max_n, and with no margin are the plan itself.
    poses = np.array([START, [1.5, 1.9, 0.0], [1.9, 2.4, 0.0], [2.1, 1.7, 0.0]])
    sol = solve_points(rig, poses)
    assert np.all(sol.feasible)
    for margin in (150.0, 1700.0):
        told = dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, tension_floor_margin_n=margin))
        t = commanded_tensions(told, poses, sol.tensions)
        a = structure_matrix(rig, poses)
        assert np.einsum("nij,nj->ni", a, t) == pytest.approx(np.einsum("nij,nj->ni", a, sol.tensions), abs=1e-3)
        raised = np.all(t >= rig.tension.min_n + margin - 1e-6, axis=1)
        kept = np.all(t == sol.tensions, axis=1)
        assert np.all(raised | kept) and np.all(t <= rig.tension.max_n + 1e-6)
        assert raised.all() if margin == 150.0 else kept.all()   # 2200 N on every wire holds no pose
    untold = dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, tension_floor_margin_n=0.0))
    assert commanded_tensions(untold, poses, sol.tensions) is sol.tensions


def test_drum_inertia_is_fed_forward_on_reeling_wires_only(rig: RigConfig) -> None:
    # Invariant: a shortening wire's pull gets line mass x the line acceleration the pay-out
    # profile gives the frame: + while the frame sets off (ramp up), - while it slows (ramp
    # down), 0 at a steady pace and in the pause; a lengthening wire (paid out or locked) gets
    # nothing, and without a told rotor inertia nothing is added anywhere.
    pl = dataclasses.replace(rig.planner, payout_period_ticks=200, payout_take_up_ticks=50, payout_ramp_ticks=40)
    told = dataclasses.replace(rig, planner=pl, winch=dataclasses.replace(rig.winch, rotor_inertia_kg_m2=3.0e-5))
    ticks = 1000 + np.arange(200, dtype=np.int64)          # phase 0..199 of a period
    rate = 0.012
    rates = np.tile([-rate, rate, 0.0, -rate, rate], (200, 1))
    ff = drum_inertia_pull(told, rates, ticks)
    mass = told.winch.line_mass_kg
    assert mass == pytest.approx(3.0e-5 * (153.0 / 0.0127) ** 2, rel=1e-3)      # ~4.35 t
    slope = mass * rate / payout_running_share(pl) / (pl.payout_ramp_ticks * rig.control.dt_s)
    assert ff[10:30, 0] == pytest.approx(slope) and ff[10:30, 3] == pytest.approx(slope)
    assert ff[120:140, 0] == pytest.approx(-slope)
    assert np.all(ff[50:100, 0] == 0.0) and np.all(ff[160:, 0] == 0.0)
    assert np.all(ff[:, [1, 2, 4]] == 0.0)
    untold = dataclasses.replace(told, winch=dataclasses.replace(rig.winch, rotor_inertia_kg_m2=0.0))
    assert np.all(drum_inertia_pull(untold, rates, ticks) == 0.0)


def test_reeling_pulls_keep_the_slack_check_armed(rig: RigConfig) -> None:
    # Invariant: the inertia feed-forward never takes a tension set-point below
    # faults.slack_force_n (nor half of tension.min_n), where the firmware's broken-wire check
    # stops counting, nor above tension.max_n; a commanded tension already below that floor is
    # kept, and without feed-forward the commanded tensions pass unchanged.
    floor = max(0.5 * rig.tension.min_n, rig.faults.slack_force_n)
    commanded = np.array([[rig.tension.min_n, 1000.0, 0.5 * floor, 2000.0, rig.tension.max_n]])
    slowing = np.full((1, 5), -5000.0)
    got = reeling_pulls(rig, commanded, slowing)[0]
    assert got == pytest.approx([floor, floor, 0.5 * floor, floor, floor])
    assert np.all(reeling_pulls(rig, commanded, -slowing) <= rig.tension.max_n)
    assert np.array_equal(reeling_pulls(rig, commanded, np.zeros((1, 5))), commanded)


def test_goal_outside_the_workspace_is_refused_and_the_old_goal_kept(rig: RigConfig) -> None:
    # Invariant: a refused goal changes nothing: the controller keeps driving the accepted one.
    mc = MotionController(rig)
    mc.set_goal(_at(START), 1.8, 2.1)
    with pytest.raises(InfeasibleMoveError, match="outside the wrench-feasible workspace"):
        mc.set_goal(_at(START), 0.2, 3.8)
    assert mc.goal is not None and mc.goal[:2] == pytest.approx([1.8, 2.1])


def _cross_track(xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = (b - a) / np.hypot(*(b - a))
    d = xy - a
    return np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])


def test_a_move_starts_from_rest_or_the_running_plan_along_its_new_way(rig: RigConfig) -> None:
    # Invariant: a move's reference (what the pose feedback pulls towards) stays on the straight
    # line from its start to its goal. From a hold it starts at rest whatever velocity the
    # estimate shows (noise: a quintic carries a start velocity v ~0.2 v T off its start, 4 mm/s
    # over 70 s is 60 mm), and so does its first re-plan; a goal changed mid-move goes on with
    # the running plan's velocity along the new way (not across it).
    est = PoseEstimate(START.copy(), np.array([-0.003, 0.004, 0.001]), 0)
    mc = MotionController(rig)
    move = mc.set_goal(est, 2.2, 2.2)                  # straight right
    assert _cross_track(move.samples.poses[:, :2], START[:2], move.goal[:2]).max() < 1e-6
    assert move.samples.velocities[0, :2] == pytest.approx([0.0, 0.0], abs=1e-12)   # rotation: its profile's
    assert mc._planned_state(rig.planner.lead_ticks) == (pytest.approx(np.zeros(3)), pytest.approx(np.zeros(3)))
    tick = 40
    first = mc.update(PoseEstimate(START.copy(), est.velocity, tick), tick)
    assert first is not None and first.mode == "move" and first.velocities[0, :2] == pytest.approx([0.0, 0.0], abs=1e-12)
    for t in range(tick + mc.replan_ticks, tick + 1500, mc.replan_ticks):   # ~15 s along, on the plan
        prev = mc.last_batch
        assert prev is not None
        mc.update(PoseEstimate(prev.poses[t - prev.start_tick], np.zeros(3), t), t)
    b = mc.last_batch
    assert b is not None and b.mode == "move" and np.hypot(*b.velocities[10, :2]) > 1e-4
    here = b.poses[10]
    turn = mc.set_goal(PoseEstimate(here, np.zeros(3), b.start_tick + 10), here[0], 2.6)   # now straight up
    assert _cross_track(turn.samples.poses[:, :2], here[:2], turn.goal[:2]).max() < 1e-6
    assert turn.samples.velocities[0, :2] == pytest.approx([0.0, b.velocities[10, 1]], abs=1e-12)
    assert b.velocities[10, 0] > 1e-4                  # it was moving right: that part is not carried


def test_along_the_way_projects_on_the_way_and_keeps_the_rotation_rate() -> None:
    # Invariant: the translational part is projected on the unit vector to the goal (sign
    # kept: a frame moving away keeps that), the rotation rate is untouched, the input is not
    # modified, and at the goal itself (no way) no translational velocity is carried.
    v = np.array([0.003, -0.004, 0.01])
    out = along_the_way(v, [1.0, 1.0, 0.0], [1.0, 3.0])          # way straight up
    assert out == pytest.approx([0.0, -0.004, 0.01]) and v[0] == 0.003
    diag = along_the_way(v, [0, 0, 0], [1, 1, 0.5])                # integers, and a goal pose
    assert diag.dtype == np.float64
    assert diag == pytest.approx([-0.0005, -0.0005, 0.01])
    assert along_the_way(v, [2.0, 2.0, 0.0], [2.0, 2.0]) == pytest.approx([0.0, 0.0, 0.01])
    whole = along_the_way(np.array([3, 4, 1]), [0.0, 0.0, 0.0], [3.0, 4.0])   # an integer velocity
    assert whole.dtype == np.float64 and whole == pytest.approx([3.0, 4.0, 1.0])


def test_feedback_pulls_towards_the_reference(rig: RigConfig) -> None:
    # Invariant: the pose feedback points from the estimate towards where the checked move is at
    # that tick (its goal once it has ended) and is saturated by the configured limits.
    mc = MotionController(rig)
    mc.set_goal(_at(START), 1.8, 2.1)
    off = START + np.array([0.0, -0.01, -0.02])       # below the start and rotated clockwise
    fb = mc._feedback_accel(off, 0)
    assert fb[1] > 0 and fb[2] > 0
    late = mc._feedback_accel(START, 10 ** 6)          # long after the plan ended: towards the goal
    assert late[0] > 0 and late[1] < 0 and late[2] > 0
    far = mc._feedback_accel(START + np.array([0.0, -1.0, -1.0]), 0)
    assert far[2] * rig.frame.inertia_zz_kg_m2 == pytest.approx(rig.planner.feedback_max_moment_nm)
    assert np.hypot(*far[:2]) * rig.frame.mass_kg == pytest.approx(rig.planner.feedback_max_force_n)


def test_closed_loop_reaches_the_goal_and_holds(rig: RigConfig) -> None:
    # Invariant: with a plant that only achieves 60 % of each commanded step and noisy IMU fixes,
    # re-planning from the estimate still brings the frame within the stop tolerance, then the
    # controller holds (no pay-out) and stays there.
    rng = np.random.default_rng(5)
    have = np.array([w.name in rig.imu.wire_imus for w in rig.wires])
    truth = START.copy()

    def fix(p: np.ndarray):  # noqa: ANN202
        th = np.where(have, wire_plane_angles(rig, p) + rng.normal(0, rig.imu.wire_angle_sigma_rad, 5), np.nan)
        return least_squares_pose(rig, th, p[2] + rng.normal(0, rig.imu.frame_rotation_sigma_rad))

    kf = PoseKalmanFilter(rig, fix(truth), 0)
    mc = MotionController(rig)
    mc.set_goal(kf.estimate, 1.75, 2.15)
    batch: Batch | None = None
    held_from = None
    for tick in range(1, 8000):
        if batch is not None:
            k = tick - batch.start_tick
            if 0 < k < len(batch.poses):
                truth = truth + 0.6 * (batch.poses[k] - batch.poses[k - 1])
        kf.predict(tick)
        if tick % 10 == 0:
            kf.update(fix(truth))
        b = mc.update(kf.estimate, tick)
        if b is not None:
            batch = b
            if b.mode == "hold":
                held_from = held_from or tick
                assert b.payout_points.sum() == 0
        if held_from and tick - held_from > 300:
            break
    assert held_from is not None, "never reached the goal"
    assert np.hypot(*(truth[:2] - mc.goal[:2])) < 2 * rig.planner.position_tolerance_m
    assert mc.holding


def test_stop_rule_never_accepts_a_rotation_the_wires_cannot_hold(wide_wall: RigConfig) -> None:
    # Invariant (issue 13): arrival needs a pose the wires hold inside the limits, not only one
    # within the stop tolerances. At (3.25, 2.4) on the wide wall only 6.25-7.50 deg is feasible:
    # a frame at rest there at +5.5 deg is within 2 deg of the goal rotation but not arrived.
    goal = (3.25, 2.4)
    mc = MotionController(wide_wall)
    mc.set_goal(_at(np.array([*goal, np.radians(6.875)])), *goal)
    assert mc.goal is not None
    outside = np.array([*goal, np.radians(5.5)])
    assert abs(outside[2] - mc.goal[2]) <= np.radians(wide_wall.planner.rotation_tolerance_deg)
    assert not solve_points(wide_wall, outside).feasible[0]        # the premise
    assert not mc.at_goal(_at(outside))
    assert mc.at_goal(_at(mc.goal))


def test_out_of_band_pose_is_held_and_moved_back_not_refused(wide_wall: RigConfig) -> None:
    # Invariant: a frame that leaves the feasible band gets hold tensions of the nearest rotation
    # with margin (inside the limits) instead of an exception, and a controller holding at its
    # goal starts moving again when the estimate leaves the band.
    start = np.array([2.5, 2.2, 0.0])                 # the wide wall's rigged start: outside the band
    assert not solve_points(wide_wall, start).feasible[0]
    idle = MotionController(wide_wall)
    b = idle.update(_at(start), 0)
    assert b is not None and b.mode == "hold"
    assert np.all((b.setpoints >= wide_wall.tension.min_n) & (b.setpoints <= wide_wall.tension.max_n))
    mc = MotionController(wide_wall)
    mc.set_goal(_at(start), 3.25, 2.4)                # planned from inside the band, not refused
    assert mc.goal is not None
    assert mc.update(_at(mc.goal, 0), 0).mode == "hold"          # type: ignore[union-attr]
    drifted = mc.goal - np.array([0.0, 0.0, np.radians(1.5)])
    assert not solve_points(wide_wall, drifted).feasible[0]
    assert mc.update(_at(drifted, 100), 100).mode == "move"      # type: ignore[union-attr]


def test_payout_effort_edges_clamps_and_the_minimum_speed(rig: RigConfig) -> None:
    # Invariant: the length error is capped at +-payout_max_error_m on both sides (seen with a gain small
    # enough that the cap's effort stays below payout_max_n); a wire exactly at PAYOUT_MIN_SPEED_M_S
    # holds, the next float above it pays out.
    pl = dataclasses.replace(rig.planner, payout_gain_per_s=1.0)
    at = np.array([pl.payout_ramp_ticks], dtype=np.int64)
    assert payout_profile(pl, at)[0] == 1.0
    cap = pl.payout_max_error_m
    up = payout_efforts(np.zeros((1, 5)), np.full(5, 10.0), pl, at)[0]
    assert up == pytest.approx(np.full(5, pl.payout_breakaway_n + cap * pl.payout_n_per_m_s))
    assert np.all(up < pl.payout_max_n)
    rate = 2.0 * cap * payout_running_share(pl)            # its speed 2 cap less the capped error: cap
    down = payout_efforts(np.full((1, 5), rate), np.full(5, -10.0), pl, at)[0]
    assert down == pytest.approx(np.full(5, pl.payout_breakaway_n + cap * pl.payout_n_per_m_s))
    edge = payout_efforts(np.zeros((1, 5)), np.array([PAYOUT_MIN_SPEED_M_S, np.nextafter(PAYOUT_MIN_SPEED_M_S, 1.0),
                                                      0.0, 0.0, 0.0]), pl, at)[0]
    assert edge[0] == 0.0 and edge[1] > 0.0


def test_drum_inertia_edges(rig: RigConfig) -> None:
    # Invariant: fewer than two points get no feed-forward (zeros of their shape), two points already
    # do (a line acceleration needs two); a wire whose planned rate is exactly 0 at a point (locked,
    # between reeling and paying) gets nothing there.
    told = dataclasses.replace(rig, winch=dataclasses.replace(rig.winch, rotor_inertia_kg_m2=3.0e-5))
    pl = told.planner
    start = pl.payout_period_ticks - pl.payout_take_up_ticks - 2      # the last two points before the pause
    one = drum_inertia_pull(told, np.full((1, 5), -0.01), np.array([start], dtype=np.int64))
    assert one.shape == (1, 5) and np.all(one == 0.0)
    assert drum_inertia_pull(told, np.zeros((0, 5)), np.zeros(0, dtype=np.int64)).shape == (0, 5)
    two = drum_inertia_pull(told, np.full((2, 5), -0.01), start + np.arange(2, dtype=np.int64))
    assert np.all(two != 0.0)
    rates = np.tile(np.linspace(-0.01, 0.01, 5)[:, None], (1, 5))      # point 2 at exactly 0
    ff = drum_inertia_pull(told, rates, start - 2 + np.arange(5, dtype=np.int64))
    assert rates[2, 0] == 0.0 and np.all(ff[2] == 0.0) and np.all(ff[:2] != 0.0)
    # only a zero line mass turns the feed-forward off: exactly 1 kg (1/64 kg m^2 through 8 rad per m) is fed forward
    unit = dataclasses.replace(told, winch=dataclasses.replace(told.winch, rotor_inertia_kg_m2=1.0 / 64.0,
                                                               gear_ratio=2.0, drum_diameter_m=0.5))
    assert unit.winch.line_mass_kg == 1.0
    assert np.all(drum_inertia_pull(unit, rates, start - 2 + np.arange(5, dtype=np.int64))[:2] != 0.0)


def test_reeling_floor_is_half_the_minimum_tension_where_that_is_above_the_slack_check(rig: RigConfig) -> None:
    # Invariant: the slowing floor is the larger of half tension.min_n and faults.slack_force_n: with the
    # slack check at 100 N, half of the 500 N minimum (250 N) is the floor.
    told = dataclasses.replace(rig, faults=dataclasses.replace(rig.faults, slack_force_n=100.0))
    got = reeling_pulls(told, np.array([[1000.0] * 5]), np.full((1, 5), -5000.0))[0]
    assert got == pytest.approx(np.full(5, 0.5 * told.tension.min_n))
