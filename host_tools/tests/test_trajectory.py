"""Quintic trajectory: boundary conditions, the 99 % duration rule, the velocity limit, sampling.
Peaks are re-measured here independently (exact polynomial roots and dense sampling)."""
from __future__ import annotations

import re

import numpy as np
import pytest

from host_tools.trajectory import (USE_FRACTION, Trajectory, TrajectoryError, plan_trajectory, quintic_coefficients,
                                   rest_state)

A_MAX = np.array([0.05, 0.05, 0.05])
V_MAX = np.array([0.03, 0.03, 0.05])


def _exact_peak(coef: np.ndarray, duration: float, order: int) -> np.ndarray:
    """max |d^order p / dt^order| on [0, T] per axis, from numpy's polynomial roots."""
    out = []
    for c in coef:
        p = np.polynomial.Polynomial(c).deriv(order)
        crit = [r.real for r in p.deriv().roots() if abs(r.imag) < 1e-9 and 0 < r.real < duration]
        out.append(max(abs(p(t)) for t in [0.0, duration, *crit]))
    return np.array(out)


def test_boundary_conditions_hold_for_random_states() -> None:
    # Invariant: eq. 4.4: position, velocity and acceleration match at both ends (a5 sign fixed).
    rng = np.random.default_rng(0)
    for _ in range(50):
        s, e, t = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.uniform(0.5, 20.0)
        coef = quintic_coefficients(s, e, t)
        for order in range(3):
            polys = [np.polynomial.Polynomial(c).deriv(order) for c in coef]
            assert [p(0.0) for p in polys] == pytest.approx(s[order], abs=1e-9)
            assert [p(t) for p in polys] == pytest.approx(e[order], abs=1e-9)


def test_short_move_uses_99_percent_of_the_acceleration_limit() -> None:
    # Invariant: the doubling + bisection stops with the binding limit used to 99..100 %:
    # an acceleration-bound move peaks at 0.99..1.00 a_max and stays under v_max.
    traj = plan_trajectory(rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0]), A_MAX, V_MAX)
    acc = _exact_peak(traj.coefficients, traj.duration_s, 2)
    vel = _exact_peak(traj.coefficients, traj.duration_s, 1)
    assert USE_FRACTION * A_MAX[0] <= acc[0] <= A_MAX[0] * (1 + 1e-9)
    assert np.all(acc <= A_MAX * (1 + 1e-9)) and np.all(vel <= V_MAX)


def test_long_move_uses_99_percent_of_the_velocity_limit() -> None:
    # Invariant: a velocity-bound move peaks at 0.99..1.00 v_max with acceleration under a_max.
    traj = plan_trajectory(rest_state([0.8, 1.0, 0.0]), rest_state([2.4, 3.0, 0.1]), A_MAX, V_MAX)
    acc = _exact_peak(traj.coefficients, traj.duration_s, 2)
    vel = _exact_peak(traj.coefficients, traj.duration_s, 1)
    assert USE_FRACTION * V_MAX[1] <= vel[1] <= V_MAX[1] * (1 + 1e-9)
    assert np.all(acc < A_MAX) and np.all(vel <= V_MAX * (1 + 1e-9))


def test_moving_start_state_respects_both_limits() -> None:
    # Invariant: re-plans from a moving state keep every axis within both limits, by dense sampling.
    start = np.array([[1.0, 2.0, 0.05], [0.02, -0.01, 0.01], [0.0, 0.0, 0.0]])
    traj = plan_trajectory(start, rest_state([1.6, 1.7, 0.1]), A_MAX, V_MAX)
    t = np.linspace(0, traj.duration_s, 200001)
    _, v, a = traj.evaluate(t)
    assert np.all(np.abs(a).max(axis=0) <= A_MAX * (1 + 1e-9))
    assert np.all(np.abs(v).max(axis=0) <= V_MAX * (1 + 1e-9))
    assert max(np.max(np.abs(a).max(axis=0) / A_MAX), np.max(np.abs(v).max(axis=0) / V_MAX)) >= 0.99 - 1e-6


def test_sampling_every_10_ms_ends_at_the_goal() -> None:
    # Invariant: points are 10 ms apart, the last one is the end state at rest.
    traj = plan_trajectory(rest_state([1.0, 1.0, 0.0]), rest_state([1.3, 1.2, 0.05]), A_MAX, V_MAX)
    t, p, v, a = traj.sample(0.01)
    assert np.allclose(np.diff(t)[:-1], 0.01) and 0 < t[-1] - t[-2] <= 0.01 + 1e-12
    assert t[-1] == pytest.approx(traj.duration_s)
    assert p[-1] == pytest.approx([1.3, 1.2, 0.05]) and v[-1] == pytest.approx(np.zeros(3), abs=1e-12)
    assert p[0] == pytest.approx([1.0, 1.0, 0.0]) and a[0] == pytest.approx(np.zeros(3), abs=1e-12)


def test_unreachable_limits_raise() -> None:
    # Invariant: a start already faster than v_max has no valid duration: explicit error.
    start = np.array([[1.0, 1.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(TrajectoryError):
        plan_trajectory(start, rest_state([1.5, 1.0, 0.0]), A_MAX, V_MAX)
    with pytest.raises(ValueError):
        plan_trajectory(rest_state([np.nan, 1.0, 0.0]), rest_state([1.5, 1.0, 0.0]), A_MAX, V_MAX)


def test_duration_hint_is_kept_only_when_it_meets_the_rule() -> None:
    # Invariant: a re-plan hint never bypasses the 99 % rule: a good hint is kept as is, a bad one
    # (too short or too long) gives the same duration as no hint.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    kept = plan_trajectory(s, e, A_MAX, V_MAX, hint_s=plain.duration_s)
    assert kept.duration_s == plain.duration_s
    for bad in (0.5 * plain.duration_s, 2.0 * plain.duration_s):
        assert plan_trajectory(s, e, A_MAX, V_MAX, hint_s=bad).duration_s == pytest.approx(plain.duration_s)


# ---- exact edges, the duration rule's figures and error paths ----

def test_duration_must_be_positive() -> None:
    # Invariant: the coefficients exist only for T > 0; 0, a negative and a NaN duration are refused,
    # naming the value.
    s, e = rest_state([0.0, 0.0, 0.0]), rest_state([1.0, 0.0, 0.0])
    assert quintic_coefficients(s, e, 1e-3).shape == (3, 6)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match=f"^duration must be > 0, got {bad}$"):
            quintic_coefficients(s, e, bad)


def test_rest_to_rest_duration_is_the_analytic_optimum_plus_a_tenth_of_a_percent() -> None:
    # Invariant: a rest-to-rest quintic over distance d peaks at |acc| = 10 / sqrt(3) d / T^2 and
    # |vel| = 15 / 8 d / T; the planner lands on 1.001 x the shortest T both limits allow, for an
    # acceleration-bound, a velocity-bound and a rotation-bound move (the binding axis decides).
    for end, axis in (([1.02, 1.01, 0.0], 0), ([2.4, 3.0, 0.1], 1), ([1.0, 1.0, 0.12], 2)):
        d = np.abs(np.array(end) - [1.0, 1.0, 0.0])
        t_opt = float(np.max(np.maximum(np.sqrt(10 / np.sqrt(3) * d / A_MAX), 15 / 8 * d / V_MAX)))
        traj = plan_trajectory(rest_state([1.0, 1.0, 0.0]), rest_state(end), A_MAX, V_MAX)
        assert traj.duration_s == pytest.approx(1.001 * t_opt, rel=1e-6), end
        ratio = np.maximum(_exact_peak(traj.coefficients, traj.duration_s, 2) / A_MAX,
                           _exact_peak(traj.coefficients, traj.duration_s, 1) / V_MAX)
        assert int(np.argmax(ratio)) == axis


def test_peak_ratio_is_exact_not_sampled() -> None:
    # Invariant: Trajectory.peak_ratio equals the exact peaks (polynomial roots) to 1e-9, for random
    # moving boundary states, where a 65-point sample alone would miss by up to a few per cent.
    rng = np.random.default_rng(4)
    for _ in range(40):
        s, e = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        duration = float(rng.uniform(0.5, 5.0))
        traj = Trajectory(quintic_coefficients(s, e, duration), duration)
        exact = max(np.max(_exact_peak(traj.coefficients, duration, 2) / A_MAX),
                    np.max(_exact_peak(traj.coefficients, duration, 1) / V_MAX))
        assert traj.peak_ratio(A_MAX, V_MAX) == pytest.approx(exact, rel=1e-9)


def test_evaluate_holds_the_end_state_only_after_the_end() -> None:
    # Invariant: at t = T the trajectory has its end state (a moving end keeps its velocity and
    # acceleration); after T it rests at the end position; before 0 it is at the start position.
    s = rest_state([0.0, 0.0, 0.0])
    e = np.array([[1.0, 2.0, 0.1], [0.2, -0.1, 0.01], [0.05, 0.02, -0.01]])
    traj = Trajectory(quintic_coefficients(s, e, 4.0), 4.0)
    p, v, a = traj.evaluate([-1.0, 4.0, 4.5])
    assert p[0] == pytest.approx(s[0], abs=1e-12) and v[0] == pytest.approx(np.zeros(3), abs=1e-12)
    assert p[1] == pytest.approx(e[0]) and v[1] == pytest.approx(e[1]) and a[1] == pytest.approx(e[2])
    assert p[2] == pytest.approx(e[0]) and np.all(v[2] == 0.0) and np.all(a[2] == 0.0)


@pytest.mark.parametrize("duration,n", [(0.07, 8), (0.3, 31), (0.075, 9)])
def test_sampling_ends_at_t_exactly_once(duration: float, n: int) -> None:
    # Invariant: sample(dt) gives 0, dt, 2 dt, ... and T itself as the last point, once: a T that is a
    # whole number of steps but divides to just above it (0.07 / 0.01 = 7.000000000000001) adds no
    # duplicate point, and a T between steps (0.075) ends with a short step.
    traj = Trajectory(quintic_coefficients(rest_state([0, 0, 0]), rest_state([1, 0, 0]), duration), duration)
    t, p, _, _ = traj.sample(0.01)
    assert len(t) == n and t[-1] == duration and np.all(np.diff(t) > 0)
    assert p[-1] == pytest.approx([1.0, 0.0, 0.0])


def test_minimum_duration_stretches_a_move_and_is_ignored_when_shorter() -> None:
    # Invariant: min_duration_s longer than the limits need is the duration exactly (the move is
    # stretched, under 99 % of the limits); a shorter one changes nothing about the 99 % rule.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    slow = plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=10.0)
    assert slow.duration_s == 10.0 and slow.peak_ratio(A_MAX, V_MAX) < USE_FRACTION
    short = plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=0.7 * plain.duration_s)
    assert USE_FRACTION <= short.peak_ratio(A_MAX, V_MAX) <= 1.0
    assert plain.duration_s <= short.duration_s <= plain.duration_s / np.sqrt(USE_FRACTION)


def test_hint_at_or_below_the_minimum_is_not_taken() -> None:
    # Invariant: a hint is only a first guess above min_duration_s (and above 0): a zero or negative
    # hint, or one not above the minimum, leaves the result to the search.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    for hint in (0.0, -plain.duration_s):
        assert plan_trajectory(s, e, A_MAX, V_MAX, hint_s=hint).duration_s == plain.duration_s
    stretched = plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=plain.duration_s, hint_s=plain.duration_s)
    assert stretched.duration_s == plain.duration_s


def test_bad_shapes_states_and_limits_are_refused_one_rule_at_a_time() -> None:
    # Invariant: each input rule refuses on its own with a ValueError that says which: shapes (3, 3)
    # and (3,), finite states, limits > 0 on every axis.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.5, 1.0, 0.0])
    shape = "start/end must be (3, 3) and limits (3,)"
    for args in ((s[:2], e, A_MAX, V_MAX), (s, e[:, :2], A_MAX, V_MAX), (s, e, A_MAX[:2], V_MAX),
                 (s, e, A_MAX, V_MAX[:2])):
        with pytest.raises(ValueError, match=f"^{re.escape(shape)}$"):
            plan_trajectory(*args)
    for bad_s, bad_e in ((rest_state([np.inf, 1.0, 0.0]), e), (s, rest_state([1.0, np.nan, 0.0]))):
        with pytest.raises(ValueError, match="^start and end states must be finite$"):
            plan_trajectory(bad_s, bad_e, A_MAX, V_MAX)
    for a, v in ((np.array([0.05, 0.0, 0.05]), V_MAX), (np.array([-0.05, 0.05, 0.05]), V_MAX),
                 (A_MAX, np.array([0.03, 0.03, 0.0])), (A_MAX, np.array([0.03, 0.03, -0.05]))):
        with pytest.raises(ValueError, match="^limits must be > 0$"):
            plan_trajectory(s, e, a, v)
    start = np.array([[1.0, 1.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    with pytest.raises(TrajectoryError, match=r"^no duration up to 4096 s keeps within the limits \(start state"):
        plan_trajectory(start, e, A_MAX, V_MAX)


def test_single_precision_inputs_are_planned_and_evaluated_in_double() -> None:
    # Invariant: states, limits and times are converted to float64 first, so float32 inputs (telemetry)
    # give exactly the float64 result of the same values: the duration, and positions, velocities and
    # accelerations at float32 times (at float32(T), just past T, the end state is held).
    start = np.array([[1.0, 2.0, 0.05], [0.013, -0.011, 0.007], [0.001, 0.002, -0.001]], np.float32)
    end = rest_state([1.61, 1.73, 0.1]).astype(np.float32)
    a32, v32 = A_MAX.astype(np.float32), V_MAX.astype(np.float32)
    t32 = plan_trajectory(start, end, a32, v32)
    t64 = plan_trajectory(start.astype(np.float64), end.astype(np.float64), a32.astype(np.float64),
                          v32.astype(np.float64))
    assert t32.duration_s == t64.duration_s
    moving_end = np.array([[1.0, 2.0, 0.1], [0.2, -0.1, 0.01], [0.05, 0.02, -0.01]])
    traj = Trajectory(quintic_coefficients(rest_state([0.0, 0.0, 0.0]), moving_end, 0.07), 0.07)
    times = np.array([0.0, 0.035, 0.07, 0.1], np.float32)            # float32(0.07) > 0.07
    assert float(times[2]) > 0.07                                      # the premise
    for got, want in zip(traj.evaluate(times), traj.evaluate(times.astype(np.float64))):
        np.testing.assert_array_equal(got, want)
    assert np.all(traj.evaluate(times)[1][2] == 0.0)


def test_default_sampling_step_is_the_10_ms_tick() -> None:
    # Invariant: sample() without a step samples every control tick (10 ms).
    traj = plan_trajectory(rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0]), A_MAX, V_MAX)
    t, _, _, _ = traj.sample()
    assert np.allclose(np.diff(t)[:-1], 0.01) and t[-1] == traj.duration_s


def _meets_the_99_percent_rule(traj: Trajectory) -> bool:
    """0.99 <= the larger of the exact peaks over the limits <= 1 (independent of the planner's own ratio)."""
    r = max(np.max(_exact_peak(traj.coefficients, traj.duration_s, 2) / A_MAX),
            np.max(_exact_peak(traj.coefficients, traj.duration_s, 1) / V_MAX))
    return bool(USE_FRACTION - 1e-9 <= r <= 1.0 + 1e-9)


def test_moving_boundary_states_meet_the_rule_by_their_exact_peaks() -> None:
    # Invariant: the search judges the polynomial it returns: with start and end velocities and
    # accelerations on every axis (each of T v_s, T v_e, T^2 a_s, T^2 a_e enters), the exact peaks of
    # the result use 99..100 % of the binding limit.
    start = np.array([[1.0, 2.0, 0.05], [0.01, -0.008, 0.01], [2e-3, 3e-3, -2e-3]])
    end = np.array([[1.3, 1.9, 0.0], [-0.006, 0.012, 0.02], [-3e-4, 2e-4, 4e-4]])
    for s, e in ((start, end), (start, rest_state(end[0])), (rest_state(start[0]), end)):
        assert _meets_the_99_percent_rule(plan_trajectory(s, e, A_MAX, V_MAX))


def test_moves_shorter_than_the_search_start_still_meet_the_rule() -> None:
    # Invariant: the search starts at 20 ms at least; a move that needs less (a 1 um step: ~11 ms) is
    # bisected down to the 99 % band, not left at 20 ms, also when a smaller min_duration_s is given
    # (the bug: with min_duration_s > 0 the start was returned unrefined).
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.0 + 1e-6, 1.0, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    assert plain.duration_s < 0.02 and _meets_the_99_percent_rule(plain)
    floor = plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=0.001)
    assert floor.duration_s == pytest.approx(plain.duration_s, rel=0.01) and _meets_the_99_percent_rule(floor)


def test_minimum_duration_between_search_start_and_optimum_is_the_duration() -> None:
    # Invariant: a min_duration_s the limits allow is the duration exactly, whatever the search would
    # start from (here above the 1 um step's optimum, below the 20 ms start).
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.0 + 1e-6, 1.0, 0.0])
    assert plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=0.015).duration_s == 0.015


def test_a_move_to_where_the_frame_rests_is_planned_in_place() -> None:
    # Invariant: start = end at rest is not an error: the trajectory stays at the pose, at rest.
    pose = rest_state([1.2, 2.0, 0.03])
    traj = plan_trajectory(pose, pose, A_MAX, V_MAX)
    p, v, a = traj.evaluate(np.linspace(0.0, 1.0, 11))
    assert np.all(p == pose[0]) and np.all(v == 0.0) and np.all(a == 0.0)


def test_a_good_hint_is_kept_exactly_and_a_short_one_never() -> None:
    # Invariant: a hint inside the 99 % band is the duration exactly (also below 1 s), although the
    # search alone would give another; a hint that exceeds a limit (by up to 2x) is never taken.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.004, 1.0, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    assert plain.duration_s < 1.0
    hint = 1.003 * plain.duration_s
    kept = plan_trajectory(s, e, A_MAX, V_MAX, hint_s=hint)
    assert kept.duration_s == hint and _meets_the_99_percent_rule(kept)
    for short in (0.8, 0.95):
        assert plan_trajectory(s, e, A_MAX, V_MAX, hint_s=short * plain.duration_s).duration_s == plain.duration_s


def test_coefficients_are_double_for_any_input_and_one_axis_works_alone() -> None:
    # Invariant: quintic_coefficients converts its states to float64 (float32 states give exactly the
    # coefficients of the same values in double), and a single axis given as (3,) states gets its 6
    # coefficients, the same as that axis inside a batch.
    s32 = np.array([[1.0, 2.0, 0.05], [0.013, -0.011, 0.007], [0.0013, 0.0021, -0.0011]], np.float32)
    e32 = np.array([[1.61, 1.73, 0.1], [0.011, 0.017, -0.013], [-0.0017, 0.0012, 0.0019]], np.float32)
    batch = quintic_coefficients(s32, e32, 7.3)
    np.testing.assert_array_equal(batch, quintic_coefficients(s32.astype(np.float64), e32.astype(np.float64), 7.3))
    assert batch.dtype == np.float64 and batch.shape == (3, 6)
    one = quintic_coefficients(s32[:, 1], e32[:, 1], 7.3)
    assert one.shape == (6,)
    np.testing.assert_array_equal(one, batch[1])


def test_peak_ratio_is_exact_where_a_slow_moves_peaks_are_flat() -> None:
    # Invariant: the peaks are refined to the critical point also where the normalised polynomial is
    # nearly flat there (a slow 16 s move with small boundary velocities and accelerations: its second
    # derivative in normalised time is small at the peak, and the grid's best sample is 0.2 % low).
    s = np.array([[-0.00024, -9e-05, 0.0], [2e-05, -0.0001, -0.00012], [-0.00029, 0.00014, 7e-05]])
    e = np.array([[-0.00024, 0.00011, -0.00013], [0.00027, 7e-05, -4e-05], [0.0002, -7e-05, 0.00022]])
    traj = Trajectory(quintic_coefficients(s, e, 16.353), 16.353)
    exact = max(np.max(_exact_peak(traj.coefficients, 16.353, 2) / A_MAX),
                np.max(_exact_peak(traj.coefficients, 16.353, 1) / V_MAX))
    assert traj.peak_ratio(A_MAX, V_MAX) == pytest.approx(exact, rel=1e-9)


def _hints_at_the_limit(s: np.ndarray, e: np.ndarray, a: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """Two adjacent hints (to the last bit) that plan_trajectory keeps and does not keep: bisection on its own
    decision, between the planned duration (kept as a hint) and half of it (over the limits, not kept)."""
    def kept(t: float) -> bool:
        return plan_trajectory(s, e, a, v, hint_s=t).duration_s == t
    inside = plan_trajectory(s, e, a, v).duration_s
    outside = 0.5 * inside
    assert kept(inside) and not kept(outside)                           # the bracket
    while float(np.nextafter(outside, inside)) != inside:
        mid = 0.5 * (outside + inside)
        inside, outside = (mid, outside) if kept(mid) else (inside, mid)
    return inside, outside                   # Python floats, as the planner's own durations (a NumPy float64
                                             # times a float32 array is float64; a Python float is not)


@pytest.mark.parametrize("end_pos", [[1.003, 2.002, 0.051], [1.61, 1.73, 0.1]])
def test_single_precision_inputs_decide_a_hint_at_the_limit_as_double_does(end_pos: list[float]) -> None:
    # Invariant: states and limits are converted to float64 before any arithmetic, also inside the duration
    # search (T v, T^2 a and T v_max, T^2 a_max would otherwise be rounded in float32, ~1e-7): float32 inputs
    # decide the two hints either side of the limit's edge (adjacent doubles) as the same values in double do
    # (kept exactly, or searched to the same duration), for an acceleration-bound (short) and a velocity-bound
    # (long) move.
    start = np.array([[1.0, 2.0, 0.05], [0.0013, -0.0011, 0.0007], [0.0011, 0.0021, -0.0013]], np.float32)
    end = np.array([end_pos, [0.0011, 0.0017, -0.0013], [-0.0017, 0.0012, 0.0019]], np.float32)
    a32, v32 = A_MAX.astype(np.float32), V_MAX.astype(np.float32)
    d64 = [x.astype(np.float64) for x in (start, end, a32, v32)]
    for hint in _hints_at_the_limit(*d64):
        assert plan_trajectory(start, end, a32, v32, hint_s=hint).duration_s == \
            plan_trajectory(*d64, hint_s=hint).duration_s


def test_no_arithmetic_on_a_zero_duration() -> None:
    # Invariant: the limits are never evaluated at T = 0 (0 / 0 in the normalisation): neither the default
    # min_duration_s of 0 nor a zero hint is tried, so planning raises no floating-point warning.
    import warnings
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="warn"):
            plain = plan_trajectory(s, e, A_MAX, V_MAX)
            assert plan_trajectory(s, e, A_MAX, V_MAX, hint_s=0.0).duration_s == plain.duration_s


def test_the_search_tries_4096_s_itself() -> None:
    # Invariant: "no duration up to 4096 s" is inclusive: a move that needs about 3000 s (0.16 m at
    # 1e-4 m/s), searched from a 2048 s minimum that is too short, is planned at 4096 s's bisection, not
    # refused.
    v = np.array([1e-4, 1e-4, 1e-4])
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.16, 1.0, 0.0])
    traj = plan_trajectory(s, e, A_MAX, v, min_duration_s=2048.0)
    assert 2048.0 < traj.duration_s < 4096.0
    assert USE_FRACTION <= traj.peak_ratio(A_MAX, v) <= 1.0


def test_a_minimum_the_limits_do_not_allow_is_not_the_duration() -> None:
    # Invariant: min_duration_s is returned as is only when the limits allow it: a minimum 10 % shorter than
    # the planned duration (peaks ~1.2x the limits) is searched past to a duration that keeps them.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.02, 1.01, 0.0])
    plain = plan_trajectory(s, e, A_MAX, V_MAX)
    short = plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=0.9 * plain.duration_s)
    assert short.duration_s > 0.9 * plain.duration_s and _meets_the_99_percent_rule(short)


def test_the_duration_is_never_below_the_minimum() -> None:
    # Invariant: the duration is at least min_duration_s even where only shorter ones keep the limits: with
    # boundary accelerations that over long durations swing the move past them (peaks over the limits beyond
    # ~190 s, within them from ~0.52 s), a 250 s minimum is refused, not answered with a 0.52 s plan.
    s = np.array([[1.0, 2.0, 0.05], [0.0013, -0.0011, 0.0007], [0.0011, 0.0021, -0.0013]])
    e = np.array([[1.003, 2.002, 0.051], [0.0011, 0.0017, -0.0013], [-0.0017, 0.0012, 0.0019]])
    assert plan_trajectory(s, e, A_MAX, V_MAX).duration_s < 1.0             # the premise: short ones keep them
    with pytest.raises(TrajectoryError, match=r"^no duration up to 4096 s keeps within the limits"):
        plan_trajectory(s, e, A_MAX, V_MAX, min_duration_s=250.0)


@pytest.mark.parametrize("step_m", [1e-8, 1e-10])
def test_moves_far_below_the_search_start_meet_the_rule(step_m: float) -> None:
    # Invariant: the 99 % rule holds however short the move: a 10 nm and a 0.1 nm step (~1 ms and ~0.1 ms)
    # are bisected into the band; the bisection's width stop (relative, 1e-9 of T) never ends it first.
    s, e = rest_state([1.0, 1.0, 0.0]), rest_state([1.0 + step_m, 1.0, 0.0])
    traj = plan_trajectory(s, e, A_MAX, V_MAX)
    assert traj.duration_s < 2e-3 and _meets_the_99_percent_rule(traj)
