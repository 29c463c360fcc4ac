"""Rotation as a resource, goal validation, and wrench-feasible move planning."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from host_tools.config import RigConfig, TensionLimits
from host_tools.kinematics import required_wrench, structure_matrix
from host_tools.planner import (InfeasibleMoveError, best_rotation, goal_rotation, line_speed_ratio,
                                plan_move, reel_in_speed_m_s, rotation_candidates, rotation_margin_rad,
                                rotation_margins, solve_points)
from host_tools.tension import distribute_tensions
from host_tools.workspace import inner_grid, raised_centre_anchor, tension_map



@pytest.fixture
def rig(rig: RigConfig) -> RigConfig:
    """The full-scale rig at the report's 500-3000 N: the geometry these tests probe (bands,
    reference coverage, refusals) is the report's; the shipped file caps at 2300 N."""
    return dataclasses.replace(rig, tension=TensionLimits(500.0, 3000.0))

def test_best_rotation_has_the_lowest_peak_tension(rig: RigConfig) -> None:
    # Invariant: the chosen rotation's peak tension is the minimum over all candidates (brute force).
    xy = np.array([[1.675, 2.0], [1.2, 2.8], [2.3, 1.2]])
    rot, peak = best_rotation(rig, xy)
    for i, (x, y) in enumerate(xy):
        cands = rotation_candidates(rig)
        poses = np.column_stack([np.full(cands.size, x), np.full(cands.size, y), cands])
        peaks = solve_points(rig, poses).max_tension
        assert peak[i] == pytest.approx(peaks.min())
        assert abs(rot[i]) <= rig.frame.rotation_tolerance_rad + 1e-12


def test_level_frame_feasible_only_on_a_diagonal_band(rig: RigConfig) -> None:
    # Invariant (the design brief's finding): at rotation 0 the feasible set is a band from top
    # left to bottom right; the free rotation opens the opposite corners.
    band = np.array([[0.75, 3.25], [1.675, 2.0], [2.5, 1.0]])
    off = np.array([[2.75, 3.25], [0.75, 1.0], [0.75, 2.0], [2.5, 2.5]])
    assert solve_points(rig, np.column_stack([band, np.zeros(3)])).feasible.all()
    assert not solve_points(rig, np.column_stack([off, np.zeros(4)])).feasible.any()
    free, _ = best_rotation(rig, off)
    assert np.isfinite(free).sum() == 2      # (0.75, 1.0) and (0.75, 2.0) open up when rotated


def test_inner_grid_coverage_matches_the_independent_reference(rig: RigConfig) -> None:
    # Invariant: the design brief's independent measurement (39 % at rotation 0, 76 % with the
    # rotation free, 500-3000 N: the report's limits, above the shipped file's 2300 N) is
    # reproduced within a few points on the inner grid.
    m = tension_map(rig, *inner_grid(rig))
    assert m.coverage_rot0 == pytest.approx(0.39, abs=0.02)
    assert m.coverage_free == pytest.approx(0.76, abs=0.04)
    raised = tension_map(raised_centre_anchor(rig), *inner_grid(rig))
    assert raised.coverage_free > m.coverage_free     # the report's anchor study: more workspace


def test_goal_outside_the_workspace_is_refused_with_a_reason(rig: RigConfig) -> None:
    # Invariant: unreachable goals raise InfeasibleMoveError saying why, before any motion.
    with pytest.raises(InfeasibleMoveError, match="outside the wrench-feasible workspace"):
        goal_rotation(rig, 0.3, 3.7)
    with pytest.raises(InfeasibleMoveError, match="off the"):
        goal_rotation(rig, 4.0, 2.0)
    with pytest.raises(InfeasibleMoveError, match="exceeds the"):
        goal_rotation(rig, 1.6, 2.0, np.radians(10.0))
    with pytest.raises(InfeasibleMoveError, match="at that rotation"):
        goal_rotation(rig, 2.5, 2.5, 0.0)
    with pytest.raises(InfeasibleMoveError, match="not finite"):
        goal_rotation(rig, float("nan"), 2.0)


def _check_every_point(rig: RigConfig, move) -> None:  # noqa: ANN001
    smp = move.samples
    a = structure_matrix(rig, smp.poses)
    w = required_wrench(rig, smp.accels)
    t = move.tensions
    assert np.all(t >= rig.tension.min_n) and np.all(t <= rig.tension.max_n)
    assert np.linalg.norm(np.einsum("nij,nj->ni", a, t) - w, axis=1).max() < 1e-6 * np.linalg.norm(w, axis=1).min()
    assert np.all(np.abs(smp.poses[:, 2]) <= rig.frame.rotation_tolerance_rad + 1e-9)
    assert np.allclose(np.diff(smp.times)[:-1], rig.control.dt_s)


def test_planned_move_is_feasible_at_every_point(rig: RigConfig) -> None:
    # Invariant: every 10 ms point of a returned move (gravity + inertia) has tensions inside the
    # limits that produce the wrench, and the move ends at the goal.
    move = plan_move(rig, np.array([1.2, 2.4, 0.05]), 2.0, 1.8)
    _check_every_point(rig, move)
    assert move.samples.poses[-1] == pytest.approx(move.goal)
    assert move.goal[:2] == pytest.approx([2.0, 1.8])


def test_rotation_profile_is_bent_when_the_straight_one_fails(rig: RigConfig) -> None:
    # Invariant: when interpolating the rotation straight would cross infeasible ground, the planner
    # bends the rotation profile, and the bent move is feasible everywhere.
    start = np.array([0.5, 3.5, np.radians(-5.0)])
    straight_goal = goal_rotation(rig, 1.5, 1.5)
    s = np.linspace(0, 1, 41)
    straight = np.column_stack([0.5 + s, 3.5 - 2 * s, start[2] + s * (straight_goal - start[2])])
    assert not solve_points(rig, straight).feasible.all()     # the premise of this test
    move = plan_move(rig, start, 1.5, 1.5)
    assert move.profile is not None and any("rotation profile" in n for n in move.notes)
    _check_every_point(rig, move)


def test_move_through_infeasible_ground_is_refused_with_where(rig: RigConfig) -> None:
    # Invariant: a move that no rotation profile or duration makes feasible is refused, naming the
    # time and pose of a failing point.
    with pytest.raises(InfeasibleMoveError, match=r"refused: at t = .* s .*pose \("):
        plan_move(rig, np.array([0.5, 3.5, np.radians(-5.0)]), 0.75, 0.75)


def test_infeasible_start_plans_its_way_back_into_the_band(rig: RigConfig) -> None:
    # Invariant (issue 13): a start pose the wires cannot hold at its rotation, but can at another
    # rotation there, gives a move (not a refusal forever) whose reference starts at the nearest
    # rotation with margin and is feasible at every point.
    start = np.array([0.75, 2.0, 0.0])
    assert not solve_points(rig, start).feasible[0]          # the premise
    move = plan_move(rig, start, 2.0, 2.0)
    assert any("outside the feasible band" in n for n in move.notes)
    _check_every_point(rig, move)
    back, _ = best_rotation(rig, start[None, :2], near=start[2:3], margin_rad=rotation_margin_rad(rig))
    assert move.samples.poses[0] == pytest.approx([0.75, 2.0, back[0]])
    assert move.samples.poses[-1] == pytest.approx(move.goal)


def test_start_where_no_rotation_is_feasible_is_refused(rig: RigConfig) -> None:
    # Invariant: where no rotation in the tolerance is wrench-feasible, there is no way back into
    # the band to plan: the move is refused, saying so.
    start = np.array([0.3, 3.7, 0.0])
    assert np.isnan(best_rotation(rig, start[None, :2])[0][0])   # the premise
    with pytest.raises(InfeasibleMoveError, match="start pose .* not wrench-feasible.*no rotation"):
        plan_move(rig, start, 2.0, 2.0)


def test_rotation_margins_are_distances_to_the_nearest_unholdable_rotation() -> None:
    # Invariant: a feasible candidate's margin is its distance to the nearest infeasible candidate
    # or to the band's end (beyond the tolerance counts as infeasible), less one step (a lower
    # bound on the distance to the true edge); infeasible candidates have -inf.
    rots = np.arange(-4.0, 4.5, 1.0)              # 9 candidates, step 1
    feasible = np.array([[False, True, True, True, True, True, False, False, True],
                         [True] * 9])
    m = rotation_margins(feasible, rots)
    assert np.array_equal(m[0], [-np.inf, 0, 1, 2, 1, 0, -np.inf, -np.inf, 0])
    assert np.array_equal(m[1], [0, 1, 2, 3, 4, 3, 2, 1, 0])


def _band(rig: RigConfig, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    rots = rotation_candidates(rig)
    return rots, solve_points(rig, np.column_stack([np.full(rots.size, x), np.full(rots.size, y), rots])).feasible


@pytest.mark.parametrize("xy", [(1.75, 1.6), (3.25, 1.6), (3.25, 2.4), (1.75, 2.4), (2.5, 2.0), (1.0, 2.8)])
def test_goal_rotation_keeps_the_stop_tolerance_inside_the_band(wide_wall: RigConfig, xy) -> None:  # noqa: ANN001
    # Invariant (issue 13): every rotation the stop rule accepts around the chosen goal rotation
    # is one the wires hold; where the band is narrower than that, the goal is the band's middle.
    # On the wide wall the old choice (lowest peak tension) sat on the band's edge, e.g. +3.50 deg
    # at (1.75, 1.6) where 3.50-7.50 deg is feasible, and a frame stopping at +3.0 deg was stranded.
    rot = goal_rotation(wide_wall, *xy)
    rots, ok = _band(wide_wall, *xy)
    tol = rotation_margin_rad(wide_wall)
    step = float(rots[1] - rots[0])
    near = np.abs(rots - rot) <= tol + 1e-12
    lo, hi = rots[ok].min(), rots[ok].max()
    if hi - lo >= 2 * tol + 2 * step:
        assert ok[near].all() and near.sum() >= 2 * round(tol / step) + 1
    else:
        assert abs(rot - (lo + hi) / 2) <= step + 1e-12


def test_path_rotations_keep_their_margin_where_the_band_allows(wide_wall: RigConfig) -> None:
    # Invariant: the planned path's rotation stays the margin (stop tolerance) inside the feasible
    # band wherever the band there is wide enough (checked every 0.5 s along a wide-wall move);
    # the straight interpolation crossed the band's edge on this move.
    a, b = np.array([1.75, 2.4]), np.array([3.25, 1.6])
    move = plan_move(wide_wall, np.array([*a, goal_rotation(wide_wall, *a)]), *b)
    _check_every_point(wide_wall, move)
    tol = rotation_margin_rad(wide_wall)
    rots = rotation_candidates(wide_wall)
    step = float(rots[1] - rots[0])
    for p in move.samples.poses[::50]:
        _, ok = _band(wide_wall, p[0], p[1])
        if rots[ok].max() - rots[ok].min() >= 2 * tol + 4 * step:
            r = np.linspace(p[2] - tol + step, p[2] + tol - step, 9)
            assert solve_points(wide_wall, np.column_stack([np.full(9, p[0]), np.full(9, p[1]), r])).feasible.all(), p


def test_tensions_of_points_equal_direct_solver(rig: RigConfig) -> None:
    # Invariant: solve_points is exactly the polygon solver on the structure matrix and wrench.
    poses = np.array([[1.3, 2.5, 0.02], [2.0, 1.5, 0.1]])
    acc = np.array([[0.01, 0.0, 0.0], [0.0, -0.02, 0.01]])
    a = distribute_tensions(structure_matrix(rig, poses), required_wrench(rig, acc), 500, 3000)
    assert np.array_equal(solve_points(rig, poses, acc).tensions, a.tensions)


def test_reel_in_speed_follows_the_winch_model(rig: RigConfig) -> None:
    # Invariant (design brief): at 12 V, R ~0.18 ohm, Ke 0.0128 V s/rad through 153:1 on a 1 in drum
    # the line runs ~78 mm/s unloaded (less the stall current's drop: 75) and ~45 mm/s at 2 kN;
    # the speed falls with tension and is never negative.
    v = reel_in_speed_m_s(rig, np.array([0.0, 2000.0, 1e6]))
    assert v[0] == pytest.approx(0.0752, abs=0.001)
    assert v[1] == pytest.approx(0.045, abs=0.001)
    assert v[2] == 0.0


def test_move_speed_uses_the_margin_of_the_busiest_winch(rig: RigConfig) -> None:
    # Invariant (issue 13 item 6): a planned move's busiest wire needs speed_margin of its winch's
    # line speed (reel-in at its tension, or the pay-out speed), not more, and not needlessly less
    # (within 3 %); a smaller margin gives a slower move.
    start = np.array([1.2, 1.6, goal_rotation(rig, 1.2, 1.6)])
    move = plan_move(rig, start, 2.2, 1.6)
    ratio = line_speed_ratio(rig, move.samples.poses, move.tensions, rig.control.dt_s)
    assert rig.planner.speed_margin * 0.97 <= ratio <= rig.planner.speed_margin * (1 + 1e-6)
    slow = dataclasses.replace(rig, planner=dataclasses.replace(rig.planner, speed_margin=0.3))
    slower = plan_move(slow, start, 2.2, 1.6)
    assert slower.speed_limit_m_s < move.speed_limit_m_s
    assert line_speed_ratio(slow, slower.samples.poses, slower.tensions, rig.control.dt_s) <= 0.3 * (1 + 1e-6)
