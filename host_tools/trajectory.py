"""Quintic trajectories (report chapter 4.3) with acceleration- and velocity-limited duration.

One quintic per axis (x, y, rotation), all sharing one duration T so the
motion stays on the straight line between rest states. Boundary conditions
(eq. 4.4): position, velocity and acceleration at t = 0 and t = T. The
coefficients are eq. 4.5 with its a5 sign corrected (the report prints
"12 x_s + 12 x_e"; the constraints give 12 (x_e - x_s)).

Duration (chapter 4.3.1): double T until the limits hold, then bisect between
the last failing and first passing T until the binding limit is used to
within 99 %: 0.99 <= max over axes of (peak |acc| / a_max, peak |vel| / v_max) <= 1.
Peaks are exact (critical points of the polynomials), not sampled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

USE_FRACTION = 0.99      # the 99 % rule
_T_START_S = 0.02        # shortest duration the doubling search starts from
_T_MAX_S = 4096.0        # give up beyond this (limits unreachable from the start state)


class TrajectoryError(ValueError):
    """No duration satisfies the limits (e.g. the start state already exceeds them)."""


def quintic_coefficients(start: ArrayLike, end: ArrayLike, duration_s: float) -> F64:
    """Coefficients a0..a5 per axis for start/end states.

    start, end: (3, n_axes) rows position, velocity, acceleration. Returns (n_axes, 6).
    """
    s = np.asarray(start, dtype=np.float64)
    e = np.asarray(end, dtype=np.float64)
    t = float(duration_s)
    if not t > 0.0:
        raise ValueError(f"duration must be > 0, got {duration_s}")
    xs, vs, acs = s
    xe, ve, ace = e
    a3 = (20 * (xe - xs) - (8 * ve + 12 * vs) * t + (ace - 3 * acs) * t * t) / (2 * t ** 3)
    a4 = (30 * (xs - xe) + (14 * ve + 16 * vs) * t + (3 * acs - 2 * ace) * t * t) / (2 * t ** 4)
    a5 = (12 * (xe - xs) - 6 * (ve + vs) * t + (ace - acs) * t * t) / (2 * t ** 5)
    return np.stack([xs, vs, acs / 2.0, a3, a4, a5], axis=-1)


def _eval(coef: F64, t: F64, order: int) -> F64:
    """Derivative `order` of each axis polynomial at times t: (len(t), n_axes)."""
    c = coef
    for _ in range(order):
        c = c[:, 1:] * np.arange(1, c.shape[1])
    return (t[:, None] ** np.arange(c.shape[1])) @ c.T


_GRID = np.linspace(0.0, 1.0, 65)
_POW = np.arange(6)
_VANDER = _GRID[:, None] ** _POW               # (65, 6): tau^0..tau^5
_DERIV = np.diag(np.arange(1.0, 6.0), 1)       # coefficients (rows) of d/dtau
# tau-coefficients of the normalised quintic q(tau) = p(T tau), linear in
# u = (x_s, x_e, T v_s, T v_e, T^2 a_s, T^2 a_e): q = _BASIS @ u.
_BASIS = np.column_stack([quintic_coefficients(*np.split(np.eye(6)[k].reshape(6, 1)[[0, 2, 4, 1, 3, 5]], 2), 1.0)[0]
                          for k in range(6)])


def _ratio_tau(q: F64, duration: float, a_max: F64, v_max: F64) -> float:
    """Largest of peak |vel| / v_max and peak |acc| / a_max over [0, T] for tau-coefficients
    q (6, n_axes) of p(T tau).

    The largest sample of each on a 65-point grid is refined by Newton steps on the
    next derivative to the critical point itself, so the peaks are exact, not sampled.
    """
    dq = _DERIV @ q
    f = np.concatenate([dq / (duration * v_max), (_DERIV @ dq) / (duration ** 2 * a_max)], axis=1)
    f1 = _DERIV @ f
    f2 = _DERIV @ f1
    vals = np.abs(_VANDER @ f)                         # (65, 2 n_axes)
    k = np.argmax(vals, axis=0)
    tau = _GRID[k]
    for _ in range(3):
        pw = tau[:, None] ** _POW
        den = np.einsum("ij,ji->i", pw, f2)
        safe = np.abs(den) > 1e-300
        step = np.where(safe, np.einsum("ij,ji->i", pw, f1) / np.where(safe, den, 1.0), 0.0)
        tau = np.clip(tau - step, 0.0, 1.0)
    refined = np.abs(np.einsum("ij,ji->i", tau[:, None] ** _POW, f))
    return float(max(vals.max(), refined.max()))


@dataclass(frozen=True)
class Trajectory:
    coefficients: F64   # (3, 6): x, y, rotation
    duration_s: float

    def evaluate(self, t: ArrayLike) -> tuple[F64, F64, F64]:
        """Position, velocity, acceleration at times t (clamped to [0, T]): each (n, 3)."""
        tt = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0, self.duration_s)
        held = np.atleast_1d(np.asarray(t, dtype=np.float64)) > self.duration_s
        p, v, a = (_eval(self.coefficients, tt, k) for k in range(3))
        v[held] = 0.0   # past the end the trajectory rests at its end state
        a[held] = 0.0
        return p, v, a

    def sample(self, dt_s: float = 0.01) -> tuple[F64, F64, F64, F64]:
        """Points every dt_s from 0 through T (last one at T): times (n,), pos, vel, acc (n, 3)."""
        n = int(np.ceil(self.duration_s / dt_s - 1e-9)) + 1
        t = np.minimum(np.arange(n) * dt_s, self.duration_s)
        return (t, *self.evaluate(t))

    def peak_ratio(self, accel_limit: ArrayLike, speed_limit: ArrayLike) -> float:
        """Largest of peak |acc| / accel_limit and peak |vel| / speed_limit over the move."""
        q = (self.coefficients * self.duration_s ** _POW).T
        return _ratio_tau(q, self.duration_s, np.asarray(accel_limit), np.asarray(speed_limit))


def plan_trajectory(start: ArrayLike, end: ArrayLike, accel_limit: ArrayLike,
                    speed_limit: ArrayLike, min_duration_s: float = 0.0,
                    hint_s: float | None = None) -> Trajectory:
    """Quintic through the boundary states with the shortest duration the limits allow.

    start, end: (3, 3) rows position, velocity, acceleration; columns x, y, rotation.
    accel_limit, speed_limit: (3,) per-axis limits (m/s^2, rad/s^2; m/s, rad/s).
    The duration is at least min_duration_s (used to stretch a move), and is min_duration_s
    itself when the limits allow that. hint_s (e.g. the
    time left on the previous plan when re-planning) is tried first and kept when it
    already meets the 99 % rule; otherwise the search runs as usual.
    """
    s = np.asarray(start, dtype=np.float64)
    e = np.asarray(end, dtype=np.float64)
    a_max = np.asarray(accel_limit, dtype=np.float64)
    v_max = np.asarray(speed_limit, dtype=np.float64)
    if s.shape != (3, 3) or e.shape != (3, 3) or a_max.shape != (3,) or v_max.shape != (3,):
        raise ValueError("start/end must be (3, 3) and limits (3,)")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(e))):
        raise ValueError("start and end states must be finite")
    if not (np.all(a_max > 0) and np.all(v_max > 0)):
        raise ValueError("limits must be > 0")

    seen: dict[float, float] = {}

    def ratio(t: float) -> float:
        # Memoised: the bisection asks again for the duration it has just moved to.
        if t not in seen:
            u = np.stack([s[0], e[0], t * s[1], t * e[1], t * t * s[2], t * t * e[2]])
            seen[t] = _ratio_tau(_BASIS @ u, t, a_max, v_max)
        return seen[t]

    if hint_s is not None and hint_s > max(min_duration_s, 0.0):
        r = ratio(hint_s)
        if USE_FRACTION <= r <= 1.0:
            return Trajectory(quintic_coefficients(s, e, hint_s), float(hint_s))
    if min_duration_s > 0.0 and ratio(min_duration_s) <= 1.0:
        # The limits allow the minimum itself: it is the shortest duration >= min_duration_s
        # (a stretched move, under 99 % of its limits).
        return Trajectory(quintic_coefficients(s, e, min_duration_s), float(min_duration_s))
    # Start the doubling at half the rest-to-rest optimum (peak |acc| = 5.77 d / T^2,
    # peak |vel| = 1.875 d / T): one doubling then brackets typical moves. lo always fails
    # the limits (min_duration_s does, or is 0), hi keeps them once the doubling stops.
    dist = np.abs(e[0] - s[0])
    guess = 1.001 * float(np.max(np.maximum(np.sqrt(5.7735 * dist / a_max), 1.875 * dist / v_max)))
    lo, hi = max(min_duration_s, 0.0), max(0.5 * guess, _T_START_S, min_duration_s)
    while ratio(hi) > 1.0:               # doubling
        lo, hi = hi, hi * 2.0
        if hi > _T_MAX_S:
            raise TrajectoryError(f"no duration up to {_T_MAX_S:.0f} s keeps within the limits"
                                  f" (start state {s.tolist()})")
    for _ in range(100):                 # bisection to the 99 % band
        if ratio(hi) >= USE_FRACTION or hi - lo < 1e-9 * hi:
            break
        mid = 0.5 * (lo + hi)
        if ratio(mid) > 1.0:
            lo = mid
        else:
            hi = mid
    return Trajectory(quintic_coefficients(s, e, hi), hi)


def rest_state(pose: ArrayLike) -> F64:
    """(3, 3) boundary state at rest at a pose."""
    return np.vstack([np.asarray(pose, dtype=np.float64), np.zeros(3), np.zeros(3)])
