"""Tension distribution for 3 DOF and 5 wires.

`distribute_tensions` (the planner's solver): the feasible set
{t : A t = w, t_min <= t <= t_max} is the image of a convex polygon in the 2-D
null space of the 3x5 structure matrix A (Gouttefarde et al., IEEE T-RO 2015,
"n+2 cables"). With t = t_p + N lam, t_p = A^+ w (minimum-norm particular
solution) and N an orthonormal null-space basis, the box limits are ten
half-planes in lam; the polygon's vertices are the pairwise intersections of
their boundary lines that satisfy all ten.

The point chosen in the polygon is the minimum 2-norm tension vector: because
N is orthonormal and t_p is orthogonal to it, ||t||^2 = ||t_p||^2 + ||lam||^2,
so the choice is the Euclidean projection of lam = 0 onto the polygon. It is
unique and continuous in (A, w) wherever the polygon has an interior, and it
keeps tensions (motor current, heat, frame stress) lowest, the report's own
goal. It lies on the polygon's edge: some wires run at t_min, which is the
designed margin above the winch's nonlinear low-current region.

`gradient_descent_tensions` is the report's solver (chapter 5.4.1), kept only
as the benchmark baseline.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

RESIDUAL_LIMIT = 1e-6   # relative equilibrium residual ||A t - w|| / ||w|| every solution meets
_RANK_TOL = 1e-9        # smallest/largest singular value below this: A is singular
_PAIR_I, _PAIR_J = np.triu_indices(10, 1)  # the 45 pairs of the 10 constraint lines


@dataclass(frozen=True)
class TensionSolution:
    """Batch result. Infeasible rows have NaN tensions and feasible == False."""
    tensions: F64   # (N, 5) N
    feasible: NDArray[np.bool_]  # (N,)
    residual: F64   # (N,) relative equilibrium residual (NaN where infeasible)
    singular: NDArray[np.bool_]  # (N,) structure matrix lost rank (a reason for infeasibility)

    @property
    def max_tension(self) -> F64:
        """(N,) largest wire tension per row, +inf where infeasible (so min() picks feasible ones)."""
        return np.where(self.feasible, np.nanmax(np.where(self.feasible[:, None], self.tensions, 0.0),
                                                 axis=1), np.inf)


def _batch(a: ArrayLike, w: ArrayLike) -> tuple[F64, F64, bool]:
    a = np.asarray(a, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    single = a.ndim == 2
    if single:
        a, w = a[None], w[None]
    if a.ndim != 3 or a.shape[1:] != (3, 5) or w.shape != (a.shape[0], 3):
        raise ValueError(f"need A (N, 3, 5) and w (N, 3), got {np.shape(a)} and {np.shape(w)}")
    return a, w, single


def feasible_polygons(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float
                      ) -> tuple[F64, F64, F64, NDArray[np.bool_], NDArray[np.bool_]]:
    """Polygon of each row in null-space coordinates lam.

    Returns (t_p (N,5), null basis (N,5,2), vertices (N,45,2), vertex valid mask (N,45),
    singular (N,)). A row is feasible iff any vertex is valid.
    """
    if not (0.0 <= t_min < t_max) or not np.isfinite(t_max):
        raise ValueError(f"tension limits must satisfy 0 <= t_min < t_max, got {t_min}, {t_max}")
    a, w, _ = _batch(a, w)
    u, s, vt = np.linalg.svd(a)                       # (N,3,3), (N,3), (N,5,5)
    singular = s[:, 2] <= _RANK_TOL * s[:, 0]
    s_safe = np.where(singular[:, None], 1.0, s)
    t_p = np.einsum("nij,nj->ni", vt[:, :3, :].transpose(0, 2, 1),
                    np.einsum("nji,nj->ni", u, w) / s_safe)
    null = vt[:, 3:, :].transpose(0, 2, 1)            # (N,5,2), orthonormal columns
    g = np.concatenate([null, -null], axis=1)         # (N,10,2): g lam <= h
    h = np.concatenate([t_max - t_p, t_p - t_min], axis=1)
    gi, gj, hi, hj = g[:, _PAIR_I], g[:, _PAIR_J], h[:, _PAIR_I], h[:, _PAIR_J]
    det = gi[..., 0] * gj[..., 1] - gi[..., 1] * gj[..., 0]
    ok = np.abs(det) > 1e-12
    det = np.where(ok, det, 1.0)
    verts = np.stack([(hi * gj[..., 1] - hj * gi[..., 1]) / det,
                      (gi[..., 0] * hj - gj[..., 0] * hi) / det], axis=-1)   # (N,45,2)
    slack = h[:, None, :] - np.einsum("nkc,npc->npk", g, verts)            # (N,45,10)
    valid = ok & np.all(slack >= -1e-9 * t_max, axis=-1) & ~singular[:, None]
    return t_p, null, verts, valid, singular


def distribute_tensions(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float) -> TensionSolution:
    """Minimum-2-norm wire tensions with A t = w inside [t_min, t_max], for a batch.

    a: (N, 3, 5) structure matrices (or one (3, 5)); w: (N, 3) wrenches (Fx N, Fy N, Mz N m).
    Rows with no solution (empty polygon, singular A, or a residual above
    RESIDUAL_LIMIT) come back infeasible with NaN tensions; nothing is clipped
    into a wrong answer.
    """
    a3, w3, _ = _batch(a, w)
    t_p, null, verts, valid, singular = feasible_polygons(a3, w3, t_min, t_max)
    g = np.concatenate([null, -null], axis=1)
    h = np.concatenate([t_max - t_p, t_p - t_min], axis=1)
    # Candidates for the projection of lam = 0: the origin, its foot on each of the
    # ten lines, and the vertices; keep the feasible one nearest the origin.
    gn = np.einsum("nkc,nkc->nk", g, g)
    feet = g * (h / gn)[..., None]                                           # (N,10,2)
    cand = np.concatenate([np.zeros((a3.shape[0], 1, 2)), feet, verts], axis=1)  # (N,56,2)
    slack = h[:, None, :] - np.einsum("nkc,npc->npk", g, cand)
    cand_ok = np.all(slack >= -1e-9 * t_max, axis=-1)
    cand_ok[:, 11:] &= valid
    cand_ok &= ~singular[:, None]
    dist = np.where(cand_ok, np.einsum("npc,npc->np", cand, cand), np.inf)
    best = np.argmin(dist, axis=1)
    lam = cand[np.arange(a3.shape[0]), best]
    feasible = np.isfinite(dist[np.arange(a3.shape[0]), best])
    t = np.clip(t_p + np.einsum("nkc,nc->nk", null, lam), t_min, t_max)
    residual = equilibrium_residual(a3, w3, t)
    feasible &= residual < RESIDUAL_LIMIT
    t[~feasible] = np.nan
    residual[~feasible] = np.nan
    return TensionSolution(t, feasible, residual, singular)


def equilibrium_residual(a: ArrayLike, w: ArrayLike, t: ArrayLike) -> F64:
    """Relative residual ||A t - w|| / max(||w||, 1 N) per row: (N,)."""
    a3, w3, _ = _batch(a, w)
    t = np.atleast_2d(np.asarray(t, dtype=np.float64))
    err = np.einsum("nij,nj->ni", a3, t) - w3
    return np.linalg.norm(err, axis=1) / np.maximum(np.linalg.norm(w3, axis=1), 1.0)


# --- the report's solver: benchmark baseline only -------------------------------------------

GD_STEP_FRACTIONS = (0.3, 0.3, 1.5)   # alpha for the Fx, Fy and Mz steps (eq. 5.8)
GD_TOLERANCE = (1.0, 1.0, 0.1)        # acceptable discrepancy: N, N, N m
GD_MAX_ITERATIONS = 5000


def gradient_descent_tensions(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float,
                              step: tuple[float, float, float] = GD_STEP_FRACTIONS,
                              tol: tuple[float, float, float] = GD_TOLERANCE,
                              max_iterations: int = GD_MAX_ITERATIONS) -> tuple[F64, bool, int]:
    """The report's gradient descent for ONE pose (A (3,5), w (3,)).

    Initial guess at the lower bound; each iteration computes the discrepancies
    eps = w - A t (eq. 5.4), steps every wire force by the per-axis gradients
    (the rows of A, eq. 5.6) times the step fractions (eq. 5.8, signed so the
    step reduces eps), clamps into [t_min, t_max], and stops when every
    discrepancy is within tolerance or after max_iterations.
    Returns (tensions, converged, iterations).
    """
    a = np.asarray(a, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    alpha = np.asarray(step)
    tol_v = np.asarray(tol)
    t = np.full(5, t_min)
    for k in range(max_iterations):
        eps = w - a @ t
        if np.all(np.abs(eps) < tol_v):
            return t, True, k
        t = np.clip(t + a.T @ (alpha * eps), t_min, t_max)
    eps = w - a @ t
    return t, bool(np.all(np.abs(eps) < tol_v)), max_iterations
