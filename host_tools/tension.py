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
_CHUNK_ROWS = 4096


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


def _constraints(a: F64, w: F64, t_min: float, t_max: float) -> tuple[F64, F64, F64, F64, NDArray[np.bool_]]:
    """t = t_p + N lam; limits as g lam <= h. Returns t_p (N,5), N (N,5,2), g (N,10,2), h (N,10),
    singular (N,)."""
    if not (0.0 <= t_min < t_max) or not np.isfinite(t_max):
        raise ValueError(f"tension limits must satisfy 0 <= t_min < t_max, got {t_min}, {t_max}")
    u, s, vt = np.linalg.svd(a)                       # (N,3,3), (N,3), (N,5,5)
    singular = s[:, 2] <= _RANK_TOL * s[:, 0]
    s_safe = np.where(singular[:, None], 1.0, s)
    coef = (np.transpose(u, (0, 2, 1)) @ w[:, :, None])[:, :, 0] / s_safe
    t_p = (np.transpose(vt[:, :3, :], (0, 2, 1)) @ coef[:, :, None])[:, :, 0]
    null = np.transpose(vt[:, 3:, :], (0, 2, 1))      # (N,5,2), orthonormal columns
    g = np.concatenate([null, -null], axis=1)
    h = np.concatenate([t_max - t_p, t_p - t_min], axis=1)
    return t_p, null, g, h, singular


def _vertices(g: F64, h: F64) -> tuple[F64, NDArray[np.bool_]]:
    """Pairwise intersections of the 10 boundary lines: (N,45,2) and a mask of proper crossings."""
    gi, gj, hi, hj = g[:, _PAIR_I], g[:, _PAIR_J], h[:, _PAIR_I], h[:, _PAIR_J]
    det = gi[..., 0] * gj[..., 1] - gi[..., 1] * gj[..., 0]
    ok = np.abs(det) > 1e-12
    det = np.where(ok, det, 1.0)
    verts = np.stack([(hi * gj[..., 1] - hj * gi[..., 1]) / det,
                      (gi[..., 0] * hj - gj[..., 0] * hi) / det], axis=-1)
    return verts, ok


def _inside(g: F64, h: F64, pts: F64, t_max: float) -> NDArray[np.bool_]:
    """Which points (N,P,2) satisfy all ten limits (to 1e-9 of t_max): (N,P)."""
    slack = h[:, None, :] - pts @ np.transpose(g, (0, 2, 1))
    return np.all(slack >= -1e-9 * t_max, axis=-1)


def feasible_polygons(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float
                      ) -> tuple[F64, F64, F64, NDArray[np.bool_], NDArray[np.bool_]]:
    """Polygon of each row in null-space coordinates lam.

    Returns (t_p (N,5), null basis (N,5,2), vertices (N,45,2), vertex valid mask (N,45),
    singular (N,)). A row is feasible iff any vertex is valid; the valid vertices,
    ordered by angle about their mean, are the polygon.
    """
    a3, w3, _ = _batch(a, w)
    t_p, null, g, h, singular = _constraints(a3, w3, t_min, t_max)
    verts, ok = _vertices(g, h)
    return t_p, null, verts, ok & _inside(g, h, verts, t_max) & ~singular[:, None], singular


def distribute_tensions(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float) -> TensionSolution:
    """Minimum-2-norm wire tensions with A t = w inside [t_min, t_max], for a batch.

    a: (N, 3, 5) structure matrices (or one (3, 5)); w: (N, 3) wrenches (Fx N, Fy N, Mz N m).
    Rows with no solution (empty polygon, singular A, or a residual above
    RESIDUAL_LIMIT) come back infeasible with NaN tensions; nothing is clipped
    into a wrong answer.
    """
    a3, w3, _ = _batch(a, w)
    n = a3.shape[0]
    if n > _CHUNK_ROWS:       # bounded memory: the candidate arrays are ~5 kB per row
        parts = [distribute_tensions(a3[i:i + _CHUNK_ROWS], w3[i:i + _CHUNK_ROWS], t_min, t_max)
                 for i in range(0, n, _CHUNK_ROWS)]
        return TensionSolution(*(np.concatenate([getattr(p, f) for p in parts])
                                 for f in ("tensions", "feasible", "residual", "singular")))
    t_p, null, g, h, singular = _constraints(a3, w3, t_min, t_max)
    verts, ok = _vertices(g, h)
    # Candidates for the projection of lam = 0 onto the polygon: the origin itself, its
    # foot on each of the ten lines, and the vertices; the feasible one nearest wins.
    gn = np.einsum("nkc,nkc->nk", g, g)        # 0 where a wire's tension is fixed by w alone
    feet = g * (h / np.where(gn > 0.0, gn, 1.0))[..., None]
    cand = np.concatenate([np.zeros((n, 1, 2)), feet, verts], axis=1)      # (N,56,2)
    cand_ok = _inside(g, h, cand, t_max) & ~singular[:, None]
    cand_ok[:, 11:] &= ok
    dist = np.where(cand_ok, np.einsum("npc,npc->np", cand, cand), np.inf)
    best = np.argmin(dist, axis=1)
    rows = np.arange(n)
    feasible = np.isfinite(dist[rows, best])
    t = np.clip(t_p + (null @ cand[rows, best][:, :, None])[:, :, 0], t_min, t_max)
    residual = equilibrium_residual(a3, w3, t)
    feasible &= residual < RESIDUAL_LIMIT
    t[~feasible] = np.nan
    residual[~feasible] = np.nan
    return TensionSolution(t, feasible, residual, singular)


def equilibrium_residual(a: ArrayLike, w: ArrayLike, t: ArrayLike) -> F64:
    """Relative residual ||A t - w|| / max(||w||, 1 N) per row: (N,)."""
    a3, w3, _ = _batch(a, w)
    t = np.atleast_2d(np.asarray(t, dtype=np.float64))
    err = (a3 @ t[:, :, None])[:, :, 0] - w3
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
