"""The planner's tension distribution, compiled: host_tools.tension's algorithm row by row.

`distribute_tensions` here is `host_tools.tension.distribute_tensions` (same arguments, same
TensionSolution, same rules: minimum-2-norm tensions inside [t_min, t_max], infeasible rows
NaN) with everything after numpy's batched SVD done per row in one numba loop instead of
~40 numpy calls on (N, 56, 10) candidate arrays: the planner solves ~100 rows ten times a
second, and those calls were the largest share of a closed-loop run's CPU (docs/virtual-rig.md
"Speed"). The SVD is numpy's own, so the null-space basis and the particular solution are the
reference's; the rest is the same arithmetic per element in IEEE double (no fast-math), but
its small matrix products may sum in another order than numpy's (BLAS), so tensions agree
to a few units in the last place, not bit for bit (`host_tools/tests/test_tension_kernel.py`
holds it to the reference). tension.py stays the readable reference and the one the
benchmark and the mutation tests read.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .tension import _PAIR_I, _PAIR_J, _RANK_TOL, RESIDUAL_LIMIT, TensionSolution, _batch, equilibrium_residual

F64 = NDArray[np.float64]
_N_CAND = 1 + 10 + 45          # the origin, its foot on each of the ten lines, the 45 vertices
_PAIRS = (_PAIR_I.astype(np.int64), _PAIR_J.astype(np.int64))


# Compiled when the module is imported (an explicit signature: numba compiles, or loads its cache,
# at decoration), never at the first call: that call comes in the planner's first batch, and a
# real-time stream has planner.lead_ticks (50 ms) to get it to the controller. Compiling there
# (~7 s without the cache, ~0.5-1.5 s loading it) made the first batch late and refused
# (test_bench_path's streaming over TCP in real time).
_ROWS_SIGNATURE = ("Tuple((f8[:, ::1], b1[::1], b1[::1]))"
                   "(f8[:, :, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1], f8, f8, i8[::1], i8[::1])")


@njit(_ROWS_SIGNATURE, cache=True)
def _rows(u: F64, s: F64, vt: F64, w: F64, t_min: float, t_max: float, pair_i: NDArray[np.int64],
          pair_j: NDArray[np.int64]) -> tuple[F64, NDArray[np.bool_], NDArray[np.bool_]]:
    """Per row: the chosen tensions (clipped, before the residual check), whether any candidate
    was inside the polygon, and whether A was singular."""
    n = u.shape[0]
    tens = np.empty((n, 5))
    feasible = np.zeros(n, dtype=np.bool_)
    singular = np.zeros(n, dtype=np.bool_)
    coef = np.empty(3)
    t_p = np.empty(5)
    g = np.empty((10, 2))
    h = np.empty(10)
    cand = np.empty((_N_CAND, 2))
    ok = np.empty(_N_CAND, dtype=np.bool_)
    tol = -1e-9 * t_max
    for r in range(n):
        sing = s[r, 2] <= _RANK_TOL * s[r, 0]
        singular[r] = sing
        # t_p = V[:, :3] (U^T w / s): the minimum-norm particular solution.
        for i in range(3):
            c = u[r, 0, i] * w[r, 0] + u[r, 1, i] * w[r, 1] + u[r, 2, i] * w[r, 2]
            coef[i] = c / (1.0 if sing else s[r, i])
        for j in range(5):
            t_p[j] = vt[r, 0, j] * coef[0] + vt[r, 1, j] * coef[1] + vt[r, 2, j] * coef[2]
        # Box limits as g lam <= h over the null-space coordinates lam (null basis: vt rows 3, 4).
        for k in range(5):
            g[k, 0], g[k, 1] = vt[r, 3, k], vt[r, 4, k]
            g[k + 5, 0], g[k + 5, 1] = -vt[r, 3, k], -vt[r, 4, k]
            h[k] = t_max - t_p[k]
            h[k + 5] = t_p[k] - t_min
        # Candidates for the projection of lam = 0: the origin, its feet on the lines, the vertices.
        cand[0, 0], cand[0, 1] = 0.0, 0.0
        ok[0] = True
        for k in range(10):
            gn = g[k, 0] * g[k, 0] + g[k, 1] * g[k, 1]
            f = h[k] / (gn if gn > 0.0 else 1.0)
            cand[1 + k, 0], cand[1 + k, 1] = g[k, 0] * f, g[k, 1] * f
            ok[1 + k] = True
        for q in range(45):
            i, j = pair_i[q], pair_j[q]
            det = g[i, 0] * g[j, 1] - g[i, 1] * g[j, 0]
            crossing = abs(det) > 1e-12
            if not crossing:
                det = 1.0
            cand[11 + q, 0] = (h[i] * g[j, 1] - h[j] * g[i, 1]) / det
            cand[11 + q, 1] = (g[i, 0] * h[j] - g[j, 0] * h[i]) / det
            ok[11 + q] = crossing
        best, best_d = 0, np.inf
        for p in range(_N_CAND):
            if sing or not ok[p]:
                continue
            inside = True
            for k in range(10):
                if not h[k] - (cand[p, 0] * g[k, 0] + cand[p, 1] * g[k, 1]) >= tol:   # NaN: outside
                    inside = False
                    break
            if inside:
                d = cand[p, 0] * cand[p, 0] + cand[p, 1] * cand[p, 1]
                if d < best_d:
                    best, best_d = p, d
        feasible[r] = best_d < np.inf
        for j in range(5):
            t = t_p[j] + (g[j, 0] * cand[best, 0] + g[j, 1] * cand[best, 1])
            tens[r, j] = min(max(t, t_min), t_max)
    return tens, feasible, singular


def distribute_tensions(a: ArrayLike, w: ArrayLike, t_min: float, t_max: float) -> TensionSolution:
    """host_tools.tension.distribute_tensions, compiled (see the module docstring)."""
    a3, w3, _ = _batch(a, w)
    if not (0.0 <= t_min < t_max) or not np.isfinite(t_max):
        raise ValueError(f"tension limits must satisfy 0 <= t_min < t_max, got {t_min}, {t_max}")
    u, s, vt = (np.ascontiguousarray(m, dtype=np.float64) for m in np.linalg.svd(a3))
    t, feasible, singular = _rows(u, s, vt, np.ascontiguousarray(w3, dtype=np.float64), float(t_min),
                                  float(t_max), _PAIRS[0], _PAIRS[1])
    # The residual check as the reference makes it (numpy's products), so it rejects the same rows.
    residual = equilibrium_residual(a3, w3, t)
    feasible &= residual < RESIDUAL_LIMIT
    t[~feasible] = np.nan
    residual[~feasible] = np.nan
    return TensionSolution(t, feasible, residual, singular)
