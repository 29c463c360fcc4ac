"""Null-space polygon tension distribution vs. independent solvers, and the report's GD."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from host_tools.config import RigConfig
from host_tools.kinematics import required_wrench, structure_matrix
from host_tools.tension import (RESIDUAL_LIMIT, GD_MAX_ITERATIONS, GD_TOLERANCE, distribute_tensions,
                                feasible_polygons, gradient_descent_tensions)

LO, HI = 500.0, 3000.0


def _random_problems(rig: RigConfig, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(0.4, 2.95, n), rng.uniform(0.4, 3.6, n),
                             rng.uniform(-0.13, 0.13, n)])
    acc = rng.normal(0, [0.3, 0.3, 0.3], (n, 3))
    return structure_matrix(rig, poses), required_wrench(rig, acc)


def test_every_solution_is_within_limits_with_tiny_residual(rig: RigConfig) -> None:
    # Invariant: a returned solution always satisfies the limits and A t = w to 1e-6.
    a, w = _random_problems(rig, 3000, 1)
    sol = distribute_tensions(a, w, LO, HI)
    t = sol.tensions[sol.feasible]
    assert 0.2 < sol.feasible.mean() < 0.9          # the sample exercises both outcomes
    assert t.min() >= LO and t.max() <= HI
    resid = np.linalg.norm(np.einsum("nij,nj->ni", a[sol.feasible], t) - w[sol.feasible], axis=1)
    assert np.all(resid / np.linalg.norm(w[sol.feasible], axis=1) < RESIDUAL_LIMIT)
    assert np.all(np.isnan(sol.tensions[~sol.feasible]))


def test_feasibility_agrees_with_linear_programming(rig: RigConfig) -> None:
    # Invariant: the polygon is empty exactly when the LP {A t = w, LO <= t <= HI} is infeasible.
    a, w = _random_problems(rig, 200, 2)
    sol = distribute_tensions(a, w, LO, HI)
    for i in range(len(a)):
        lp = linprog(np.zeros(5), A_eq=a[i], b_eq=w[i], bounds=[(LO, HI)] * 5, method="highs")
        if lp.status == 0:
            # LP feasible: ours must be feasible too unless it only fits within a hair of a limit
            slack = min(lp.x.min() - LO, HI - lp.x.max())
            assert sol.feasible[i] or slack < 1e-6, i
        else:
            assert not sol.feasible[i], i


def test_choice_is_the_minimum_two_norm_point(rig: RigConfig) -> None:
    # Invariant: the chosen tensions minimise ||t|| over the feasible set (checked by an
    # independent QP: SLSQP in kN, started from the LP's feasible point).
    a, w = _random_problems(rig, 300, 3)
    sol = distribute_tensions(a, w, LO, HI)
    checked = 0
    for i in np.flatnonzero(sol.feasible)[:25]:
        lp = linprog(np.zeros(5), A_eq=a[i], b_eq=w[i], bounds=[(LO, HI)] * 5, method="highs")
        res = minimize(lambda x: x @ x, lp.x / 1e3, jac=lambda x: 2 * x,
                       constraints=[{"type": "eq", "fun": lambda x, i=i: a[i] @ x - w[i] / 1e3,
                                     "jac": lambda x, i=i: a[i]}],
                       bounds=[(LO / 1e3, HI / 1e3)] * 5, method="SLSQP",
                       options={"ftol": 1e-14, "maxiter": 1000})
        assert res.success, res.message
        assert np.linalg.norm(sol.tensions[i]) <= 1e3 * np.linalg.norm(res.x) + 1e-6
        assert np.linalg.norm(sol.tensions[i]) == pytest.approx(1e3 * np.linalg.norm(res.x), rel=1e-6)
        checked += 1
    assert checked == 25


def test_choice_is_continuous_along_a_path(rig: RigConfig) -> None:
    # Invariant: a continuous choice: 1 mm steps change no tension by more than a few newtons.
    s = np.linspace(0.0, 1.0, 1001)
    poses = np.column_stack([1.2 + 0.5 * s, 2.6 - 0.8 * s, np.radians(4.0) * np.ones_like(s)])
    sol = distribute_tensions(structure_matrix(rig, poses), required_wrench(rig, np.zeros_like(poses)), LO, HI)
    assert sol.feasible.all()
    assert np.max(np.abs(np.diff(sol.tensions, axis=0))) < 5.0


def test_infeasible_point_is_explicit(rig: RigConfig) -> None:
    # Invariant: near a bottom corner the frame cannot be held: feasible False, NaN tensions.
    pose = np.array([0.3, 0.3, 0.0])
    sol = distribute_tensions(structure_matrix(rig, pose), required_wrench(rig, np.zeros(3)), LO, HI)
    assert not sol.feasible[0] and np.all(np.isnan(sol.tensions[0]))


def test_singular_structure_matrix_is_reported() -> None:
    # Invariant: a rank-deficient A (all wires parallel) is flagged, never solved by pseudo-inverse.
    a = np.zeros((3, 5))
    a[1] = 1.0                      # every wire straight up, no moment arm
    sol = distribute_tensions(a, np.array([0.0, 2600.0, 0.0]), LO, HI)
    assert sol.singular[0] and not sol.feasible[0]


def test_polygon_vertices_are_the_feasible_corners(rig: RigConfig) -> None:
    # Invariant: every valid vertex maps to tensions on the box boundary (two wires at a limit)
    # that satisfy A t = w.
    a, w = _random_problems(rig, 50, 4)
    t_p, null, verts, valid, _ = feasible_polygons(a, w, LO, HI)
    for i in np.flatnonzero(valid.any(axis=1))[:10]:
        for v in verts[i][valid[i]]:
            t = t_p[i] + null[i] @ v
            assert np.sum(np.isclose(t, LO, atol=1e-6) | np.isclose(t, HI, atol=1e-6)) >= 2
            assert a[i] @ t == pytest.approx(w[i], abs=1e-6)


def test_bad_limits_and_shapes_are_refused(rig: RigConfig) -> None:
    # Invariant: inverted limits and wrong shapes raise ValueError.
    a = structure_matrix(rig, np.array([1.6, 2.0, 0.0]))
    with pytest.raises(ValueError):
        distribute_tensions(a, np.zeros(3), 3000.0, 500.0)
    with pytest.raises(ValueError):
        distribute_tensions(a, np.zeros(4), LO, HI)


def test_gradient_descent_baseline(rig: RigConfig) -> None:
    # Invariant: the report's solver converges inside the tolerance where the problem is easy,
    # runs to the 5000-iteration cap where none exists, and never beats the exact polygon.
    easy = np.array([1.3, 2.6, 0.0])
    t, ok, it = gradient_descent_tensions(structure_matrix(rig, easy), required_wrench(rig, np.zeros(3)), LO, HI)
    assert ok and it < GD_MAX_ITERATIONS
    assert np.all(np.abs(required_wrench(rig, np.zeros(3)) - structure_matrix(rig, easy) @ t) < GD_TOLERANCE)
    assert LO <= t.min() and t.max() <= HI
    corner = np.array([0.3, 0.3, 0.0])
    _, ok, it = gradient_descent_tensions(structure_matrix(rig, corner), required_wrench(rig, np.zeros(3)), LO, HI)
    assert not ok and it == GD_MAX_ITERATIONS
    a, w = _random_problems(rig, 40, 5)
    poly = distribute_tensions(a, w, LO, HI).feasible
    gd = np.array([gradient_descent_tensions(a[i], w[i], LO, HI, max_iterations=800)[1] for i in range(40)])
    assert not np.any(gd & ~poly)
