"""Null-space polygon tension distribution vs. independent solvers, and the report's GD."""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from host_tools.config import RigConfig
from host_tools.kinematics import required_wrench, structure_matrix
from host_tools.tension import (RESIDUAL_LIMIT, GD_MAX_ITERATIONS, GD_TOLERANCE, distribute_tensions,
                                equilibrium_residual, feasible_polygons, gradient_descent_tensions)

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


def test_a_float32_wrench_gives_the_residual_of_its_float64_value(rig: RigConfig) -> None:
    # Invariant: the wrench is converted to float64 before any arithmetic, so a float32 wrench gives
    # bit for bit the residual of the same values as float64 (a float32 ||w|| differs by ~1e-8).
    a, w = _random_problems(rig, 50, 7)
    w32 = w.astype(np.float32)
    t = np.full((50, 5), 1500.0)
    assert np.all(np.linalg.norm(w32, axis=1) > 1.0)   # ||w||, not the 1 N floor, is the divisor
    assert np.array_equal(equilibrium_residual(a, w32, t), equilibrium_residual(a, w32.astype(np.float64), t))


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


def _nan_equal(x: np.ndarray, y: np.ndarray) -> None:
    np.testing.assert_array_equal(x, y)  # NaN == NaN here, as numpy's testing does


@pytest.mark.parametrize("n", [4096, 2 * 4096 + 7])
def test_a_large_batch_equals_the_same_rows_in_small_batches(rig: RigConfig, n: int) -> None:
    # Invariant: batches above 4096 rows are solved in bounded-memory chunks with exactly the result of
    # solving the rows in small batches: every row, every field, in order (n = 4096 is the boundary: one
    # chunk, no recursion; 8199 needs three chunks, the last one short).
    a, w = _random_problems(rig, n, 11)
    big = distribute_tensions(a, w, LO, HI)
    parts = [distribute_tensions(a[i:i + 1000], w[i:i + 1000], LO, HI) for i in range(0, n, 1000)]
    for f in ("tensions", "feasible", "residual", "singular"):
        _nan_equal(getattr(big, f), np.concatenate([getattr(p, f) for p in parts]))
    assert big.tensions.shape == (n, 5)


def test_residual_is_relative_with_a_one_newton_floor(rig: RigConfig) -> None:
    # Invariant: equilibrium_residual = ||A t - w|| / max(||w||, 1 N) per row; distribute_tensions
    # reports exactly that residual for feasible rows (below RESIDUAL_LIMIT) and NaN for the others.
    a = structure_matrix(rig, np.array([[1.6, 2.0, 0.0], [1.6, 2.0, 0.0]]))
    t = np.full((2, 5), 700.0)
    w = np.array([[0.3, 0.4, 0.0], [3000.0, 4000.0, 0.0]])            # ||w|| = 0.5 N (floored to 1), 5000 N
    err = np.linalg.norm(np.einsum("nij,nj->ni", a, t) - w, axis=1)
    np.testing.assert_allclose(equilibrium_residual(a, w, t), err / np.array([1.0, 5000.0]), rtol=1e-12)
    a, w = _random_problems(rig, 200, 12)
    sol = distribute_tensions(a, w, LO, HI)
    assert sol.feasible.any() and not sol.feasible.all()
    ok = sol.feasible
    np.testing.assert_allclose(sol.residual[ok], equilibrium_residual(a[ok], w[ok], sol.tensions[ok]), rtol=1e-12)
    assert np.all(sol.residual[ok] < RESIDUAL_LIMIT) and np.all(np.isnan(sol.residual[~ok]))


def test_upper_limit_holds_exactly_where_it_binds(rig: RigConfig) -> None:
    # Invariant: tensions never exceed t_max, not even by rounding, where the upper limit binds (a
    # tight 1200 N limit makes it active on many rows; the solver clips to the box).
    a, w = _random_problems(rig, 3000, 13)
    hi = 1200.0
    sol = distribute_tensions(a, w, LO, hi)
    t = sol.tensions[sol.feasible]
    assert np.sum(np.isclose(t, hi, rtol=0, atol=1e-6)) >= 10, "the limit must bind for this to mean much"
    assert t.max() <= hi and t.min() >= LO


def test_limit_rules_at_their_edges(rig: RigConfig) -> None:
    # Invariant: 0 <= t_min < t_max < inf, inclusive at 0, exclusive at t_min == t_max; the refusal
    # names the values; each shape rule refuses on its own.
    a = structure_matrix(rig, np.array([1.6, 2.0, 0.0]))
    w = required_wrench(rig, np.zeros(3))
    assert distribute_tensions(a, w, 0.0, HI).feasible[0]          # t_min = 0 is allowed
    assert distribute_tensions(a, w, 0.5, HI).feasible[0]
    for lo, hi in ((HI, HI), (-1.0, HI), (LO, np.inf), (HI + 1.0, HI)):
        with pytest.raises(ValueError, match=rf"0 <= t_min < t_max, got {lo}, {hi}"):
            distribute_tensions(a, w, lo, hi)
    for bad_a, bad_w in ((np.zeros((2, 3, 5)), np.zeros((3, 3))), (np.zeros((1, 4, 5)), np.zeros((1, 3))),
                         (np.zeros((1, 3, 5)), np.zeros((1, 4))), (np.zeros((3, 5, 1)), np.zeros((3, 3)))):
        with pytest.raises(ValueError, match=re.escape(f"got {bad_a.shape} and {bad_w.shape}")):
            distribute_tensions(bad_a, bad_w, LO, HI)


def test_singular_rows_raise_no_numeric_warnings() -> None:
    # Invariant: a singular A is handled without dividing by its zero singular values (no NaN/inf
    # warnings leak from the solver), and no pseudo-inverse solution is returned for it.
    a = np.zeros((3, 5))
    a[1] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = distribute_tensions(a, np.array([0.0, 2600.0, 0.0]), LO, HI)
        t_p, _, _, valid, singular = feasible_polygons(a, np.array([0.0, 2600.0, 0.0]), LO, HI)
    assert sol.singular[0] and not sol.feasible[0] and singular[0] and not valid.any()
    assert np.all(np.isfinite(t_p))


def test_rank_tolerance_is_relative_to_the_largest_singular_value() -> None:
    # Invariant: A is singular iff s3 <= 1e-9 * s1 (smallest vs largest singular value): s = (10, 1e-3,
    # 5e-9) is singular (5e-9 <= 1e-8) although s3 > 1e-9 * s2 and s3 > 1e-9 / s1; s3 = 2e-8 is not.
    rng = np.random.default_rng(3)
    u, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    v, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    flags = []
    for s3 in (5e-9, 2e-8):
        a = u @ np.diag([10.0, 1e-3, s3]) @ v[:3]
        flags.append(bool(distribute_tensions(a, np.array([0.0, 1.0, 0.0]), LO, HI).singular[0]))
    assert flags == [True, False]


def test_gradient_descent_convergence_is_checked_after_the_last_step(rig: RigConfig) -> None:
    # Invariant: converged means |w - A t| < tol after the last iteration too: capping the iterations at
    # exactly the count it needed still reports converged, one fewer does not.
    easy = np.array([1.3, 2.6, 0.0])
    a, w = structure_matrix(rig, easy), required_wrench(rig, np.zeros(3))
    _, ok, k = gradient_descent_tensions(a, w, LO, HI)
    assert ok and k > 1
    t, ok_cap, it = gradient_descent_tensions(a, w, LO, HI, max_iterations=k)
    assert (ok_cap, it) == (True, k) and np.all(np.abs(w - a @ t) < GD_TOLERANCE)
    _, ok_short, it = gradient_descent_tensions(a, w, LO, HI, max_iterations=k - 1)
    assert (ok_short, it) == (False, k - 1)


def test_single_precision_input_is_solved_in_double(rig: RigConfig) -> None:
    # Invariant: inputs are converted to float64 before solving, so float32 arrays (e.g. from the
    # firmware's telemetry) give exactly the float64 result of the same values, in every entry point.
    a, w = _random_problems(rig, 300, 14)
    a32, w32 = a.astype(np.float32), w.astype(np.float32)
    a64, w64 = a32.astype(np.float64), w32.astype(np.float64)
    s32, s64 = distribute_tensions(a32, w32, LO, HI), distribute_tensions(a64, w64, LO, HI)
    assert s64.feasible.any()
    for f in ("tensions", "feasible", "residual", "singular"):
        _nan_equal(getattr(s32, f), getattr(s64, f))
    t = np.nan_to_num(s64.tensions, nan=LO)
    np.testing.assert_array_equal(equilibrium_residual(a32, w32, t.astype(np.float32)),
                                  equilibrium_residual(a64, w64, t.astype(np.float32).astype(np.float64)))
    easy = structure_matrix(rig, np.array([1.3, 2.6, 0.0])).astype(np.float32)
    w0 = required_wrench(rig, np.zeros(3)).astype(np.float32)
    g32 = gradient_descent_tensions(easy, w0, LO, HI)
    g64 = gradient_descent_tensions(easy.astype(np.float64), w0.astype(np.float64), LO, HI)
    np.testing.assert_array_equal(g32[0], g64[0])
    assert g32[1:] == g64[1:]


def test_singular_matrix_is_infeasible_even_when_solvable() -> None:
    # Invariant: a rank-deficient A is refused although its equations could be met exactly: here A has
    # singular values (1, 1, 0) and w lies in its range, so the unscaled particular solution even has a
    # zero residual; the row must still come back singular and infeasible with NaN tensions.
    a = np.zeros((3, 5))
    a[0, 0] = 1.0
    a[1, 1] = 1.0
    sol = distribute_tensions(a, np.array([700.0, 800.0, 0.0]), LO, HI)
    assert sol.singular[0] and not sol.feasible[0] and np.all(np.isnan(sol.tensions[0]))


def test_gradient_descent_stays_inside_the_limits_where_it_cannot_converge(rig: RigConfig) -> None:
    # Invariant: every iterate is clamped into [t_min, t_max]: where no solution exists (a 550 N limit
    # the wires would need to exceed) the result still lies inside the limits.
    hi = LO + 50.0
    pose = np.array([1.3, 2.6, 0.0])
    t, ok, _ = gradient_descent_tensions(structure_matrix(rig, pose), required_wrench(rig, np.zeros(3)),
                                         LO, hi, max_iterations=500)
    assert not ok and LO <= t.min() and t.max() <= hi
    assert np.isclose(t.max(), hi), "the upper limit must bind for this to mean much"


# ---- the tolerance rules at their exact boundary (structure matrices whose SVD is exact) ----

def _axis_matrix(s3: float = 1.0) -> np.ndarray:
    """A = [diag(1, 1, s3) | 0]: wires 1-3 carry Fx, Fy, Mz alone (their tensions fixed by w), wires 4-5
    carry nothing (the null space is theirs). LAPACK's SVD of it is exact, so a rule's boundary is hit
    exactly, not to within rounding."""
    a = np.zeros((3, 5))
    a[0, 0], a[1, 1], a[2, 2] = 1.0, 1.0, s3
    return a


def test_rank_rule_is_inclusive_at_exactly_1e9() -> None:
    # Invariant: singular iff s3 <= 1e-9 * s1, inclusive: singular values exactly (1, 1, 1e-9) are
    # singular, (1, 1, 2e-9) are not.
    flags = [bool(distribute_tensions(_axis_matrix(s3), np.array([600.0, 600.0, 600.0 * s3]), LO, HI).singular[0])
             for s3 in (1e-9, 2e-9)]
    assert flags == [True, False]


def test_box_tolerance_is_inclusive_at_exactly_1e9_of_t_max() -> None:
    # Invariant: a tension may sit up to 1e-9 * t_max outside the box (rounding), inclusive: wire 1 fixed
    # at exactly t_min - 1e-9 * t_max is inside (the polygon exists, the solution clips it to t_min);
    # one float further it is not.
    t_max = 3000.0
    edge = 0.0 - 1e-9 * t_max
    for w0, inside in ((edge, True), (float(np.nextafter(edge, -1.0)), False)):
        w = np.array([w0, 600.0, 700.0])
        t_p, _, _, valid, _ = feasible_polygons(_axis_matrix(), w, 0.0, t_max)
        assert t_p[0, 0] == w0                                    # the premise: exact
        assert bool(valid.any()) == inside
        sol = distribute_tensions(_axis_matrix(), w, 0.0, t_max)
        assert bool(sol.feasible[0]) == inside and (not inside or sol.tensions[0, 0] == 0.0)


def test_residual_limit_is_exclusive() -> None:
    # Invariant: a solution is kept only if its relative residual is below RESIDUAL_LIMIT: wire 1 fixed
    # RESIDUAL_LIMIT below t_min = 0 (inside the box tolerance) is clipped to 0, a residual of exactly
    # the limit (||w|| < 1 N, so it is not scaled): refused; one float less: kept.
    for miss, kept in ((RESIDUAL_LIMIT, False), (float(np.nextafter(RESIDUAL_LIMIT, 0.0)), True)):
        sol = distribute_tensions(_axis_matrix(), np.array([-miss, 0.5, 0.5]), 0.0, HI)
        assert bool(sol.feasible[0]) == kept
        if kept:
            assert sol.residual[0] == miss and sol.tensions[0].tolist() == [0.0, 0.5, 0.5, 0.0, 0.0]


def test_gradient_descent_tolerance_is_exclusive() -> None:
    # Invariant: converged means |w - A t| < tol on every axis, strictly: a start whose discrepancies are
    # exactly the tolerances (1, 0.5, 0.25) takes a step (and reports not converged with no iterations
    # left); with tolerances one float larger it has converged before any step.
    a, w, tol = _axis_matrix(), np.array([LO + 1.0, LO + 0.5, LO + 0.25]), (1.0, 0.5, 0.25)
    looser = tuple(float(x) for x in np.nextafter(tol, np.inf))
    assert gradient_descent_tensions(a, w, LO, HI, tol=tol, max_iterations=0)[1:] == (False, 0)
    assert gradient_descent_tensions(a, w, LO, HI, tol=looser, max_iterations=0)[1:] == (True, 0)
    assert gradient_descent_tensions(a, w, LO, HI, tol=tol)[1:] == (True, 1)
    assert gradient_descent_tensions(a, w, LO, HI, tol=looser)[1:] == (True, 0)
