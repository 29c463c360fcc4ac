"""Quintic trajectory: boundary conditions, the 99 % duration rule, the velocity limit, sampling.
Peaks are re-measured here independently (exact polynomial roots and dense sampling)."""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.trajectory import (USE_FRACTION, TrajectoryError, plan_trajectory, quintic_coefficients,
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
