"""Pose from IMU wire angles: two-wire intersection, least squares, and a Kalman filter.

Measurements: each wire IMU gives its wire's direction in the wall plane as an
angle theta_i = atan2(u_y, u_x) of the wire from the frame towards its anchor
(rad, wall frame); the frame IMU gives the frame rotation about the wall normal
(rad). Missing wires are NaN. Degenerate geometry raises DegenerateGeometryError
instead of returning a number.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .config import RigConfig
from .kinematics import rotated_attachments, wire_directions, wire_lengths

F64 = NDArray[np.float64]

_MIN_CROSSING_SIN = np.sin(np.radians(2.0))   # two wires closer than 2 deg: no usable crossing
_MAX_CONDITION = 1e10                          # least-squares normal matrix condition limit
_FIT_STEPS = 30                                # Gauss-Newton steps at most (3-5 for consistent angles)
_FIT_DONE_STEP = 1e-9                          # a step this small (m, rad): converged, stop
# Where the budget runs out, a last step below this is settled all the same (the forward-
# difference Jacobian's noise keeps steps at 1e-9-1e-8 for angles 0.1-0.2 rad inconsistent).
_FIT_SETTLED_STEP = 1e-6


class DegenerateGeometryError(ValueError):
    """The measurements do not determine the pose (parallel wires, too few angles...)."""


class UnsettledFitError(DegenerateGeometryError):
    """The least-squares fit had not settled after its step budget: no fix (the angles fit no pose
    well: a bad IMU, a wrong calibration), rather than the last iterate passed on as one."""


def wire_plane_angles(rig: RigConfig, pose: ArrayLike) -> F64:
    """Measurement model: what each wire IMU reads at a pose, (5,) or (N, 5) rad.

    The IMU rides on the wire (body x along the 3-D wire, towards the anchor; body
    z the wall normal made orthogonal to it) and reads theta = atan2(a_x, a_y) of
    gravity (lib/wire_angle): a_x = u_y and a_y = u_x / sqrt(1 - u_z^2), so
    theta = atan2(u_y, u_x / sqrt(1 - u_z^2)); the standoff enters through u_z.
    """
    u = wire_directions(rig, pose)
    return np.arctan2(u[..., 1], u[..., 0] / np.sqrt(1.0 - u[..., 2] ** 2))


def _wrap(a: F64) -> F64:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _check_angles(rig: RigConfig, angles: ArrayLike) -> F64:
    th = np.asarray(angles, dtype=np.float64)
    if th.shape != (len(rig.wires),):
        raise ValueError(f"wire angles must have shape ({len(rig.wires)},) with NaN for wires"
                         f" without an IMU, got {th.shape}")
    if np.any(np.isinf(th)):
        raise ValueError("wire angles must be finite or NaN (missing)")
    return th


def two_wire_intersection(rig: RigConfig, angles: ArrayLike, rotation_rad: float,
                          wires: tuple[str, str] | None = None) -> F64:
    """The report's estimate (chapter 4.2): cross two wire lines at a known rotation.

    Each wire's attachment point lies on the line through its anchor along
    -direction; shifting both lines by the rotated attachment offsets makes them
    cross at the COM. wires: the two wire names (default: the rig's first two
    wire IMUs). Returns pose (x, y, rotation).
    """
    th = _check_angles(rig, angles)
    if not np.isfinite(rotation_rad):
        raise DegenerateGeometryError("two-wire intersection needs the frame rotation (frame IMU)")
    names = wires if wires is not None else tuple(rig.imu.wire_imus[:2])
    if len(names) != 2:
        raise DegenerateGeometryError(f"two-wire intersection needs two wire IMUs, rig has"
                                      f" {list(rig.imu.wire_imus)}")
    i, j = (rig.wire_index(n) for n in names)
    if not (np.isfinite(th[i]) and np.isfinite(th[j])):
        raise DegenerateGeometryError(f"no angle for wire {names[0] if np.isnan(th[i]) else names[1]}")
    pose0 = np.array([0.0, 0.0, rotation_rad])
    r = rotated_attachments(rig, pose0)[:, :2]
    di = np.array([np.cos(th[i]), np.sin(th[i])])
    dj = np.array([np.cos(th[j]), np.sin(th[j])])
    cross = di[0] * dj[1] - di[1] * dj[0]
    if abs(cross) < _MIN_CROSSING_SIN:
        raise DegenerateGeometryError(f"wires {names[0]} and {names[1]} are within 2 deg of parallel"
                                      f" ({np.degrees(th[i]):.2f} vs {np.degrees(th[j]):.2f} deg):"
                                      " their crossing point is undetermined")
    # c = a_i - r_i - s_i d_i = a_j - r_j - s_j d_j  ->  s_i d_i - s_j d_j = b
    b = (rig.anchors[i, :2] - r[i]) - (rig.anchors[j, :2] - r[j])
    s = np.linalg.solve(np.column_stack([di, -dj]), b)
    if np.any(s <= 0.0):
        raise DegenerateGeometryError(f"wire angles of {names[0]} and {names[1]} cross behind an"
                                      " anchor: inconsistent measurements")
    c = rig.anchors[i, :2] - r[i] - s[0] * di
    return np.array([c[0], c[1], rotation_rad])


@dataclass(frozen=True)
class PoseFix:
    pose: F64         # (3,) x m, y m, rotation rad
    covariance: F64   # (3, 3)
    rms_residual: float  # of the normalised residuals (about 1 when the noise model is right)


def least_squares_pose(rig: RigConfig, angles: ArrayLike, rotation_rad: float = float("nan"),
                       initial: ArrayLike | None = None) -> PoseFix:
    """Weighted least squares over every available wire angle plus the frame rotation.

    Gauss-Newton from `initial` (default: the two-wire intersection if available,
    else the wall centre). Weights from imu.wire_angle_sigma_rad and
    imu.frame_rotation_sigma_rad. Raises DegenerateGeometryError when fewer than
    three independent measurements constrain (x, y, rotation), UnsettledFitError (one) when
    the fit has not settled within its step budget.
    """
    th = _check_angles(rig, angles)
    have = np.isfinite(th)
    use_rot = bool(np.isfinite(rotation_rad))
    if have.sum() + use_rot < 3:
        raise DegenerateGeometryError(f"{int(have.sum())} wire angle(s)"
                                      f"{' and the rotation' if use_rot else ''} cannot fix 3 unknowns")
    if initial is not None:
        x = np.asarray(initial, dtype=np.float64).copy()
    else:
        try:
            x = two_wire_intersection(rig, th, rotation_rad)
        except DegenerateGeometryError:
            x = np.array([rig.wall.width_m / 2, rig.wall.height_m / 2,
                          rotation_rad if use_rot else 0.0])
    sig_w, sig_r = rig.imu.wire_angle_sigma_rad, rig.imu.frame_rotation_sigma_rad

    def residuals(poses: F64) -> F64:
        """Normalised residuals for poses (K, 3): (K, n_measurements)."""
        r = _wrap(th[have][None, :] - wire_plane_angles(rig, poses)[:, have]) / sig_w
        if use_rot:
            r = np.column_stack([r, _wrap(rotation_rad - poses[:, 2]) / sig_r])
        return r

    h = 1e-7
    for _ in range(_FIT_STEPS):
        both = residuals(np.vstack([x, x + np.eye(3) * h]))   # the point and 3 forward steps
        res = both[0]
        jac = (both[1:] - res).T / h
        normal = jac.T @ jac
        if np.linalg.cond(normal) > _MAX_CONDITION:
            raise DegenerateGeometryError("wire angles and rotation do not determine the pose"
                                          " (near-parallel wires at this position)")
        step = np.linalg.solve(normal, -jac.T @ res)
        x = x + step
        if np.max(np.abs(step)) < _FIT_DONE_STEP:
            res = residuals(x[None])[0]
            break
    else:
        if not np.max(np.abs(step)) < _FIT_SETTLED_STEP:
            raise UnsettledFitError(f"the pose fit had not settled after {_FIT_STEPS} Gauss-Newton steps (last step"
                                    f" {np.max(np.abs(step)):.2g} m or rad): the angles fit no pose")
    return PoseFix(x, np.linalg.inv(normal), float(np.sqrt(np.mean(res ** 2))))


@dataclass(frozen=True)
class PoseEstimate:
    """What the controller consumes: pose and velocity at a controller tick."""
    pose: F64       # (3,) m, m, rad
    velocity: F64   # (3,) m/s, m/s, rad/s
    tick: int       # controller tick (10 ms) the estimate refers to
    covariance: F64 = field(default_factory=lambda: np.zeros((6, 6)))


class PoseKalmanFilter:
    """Constant-velocity Kalman filter over (x, y, rot, vx, vy, omega), driven by the commanded
    acceleration and corrected by least-squares pose fixes."""

    def __init__(self, rig: RigConfig, fix: PoseFix, tick: int) -> None:
        self.rig = rig
        self.x = np.concatenate([fix.pose, np.zeros(3)])
        self.p = np.zeros((6, 6))
        self.p[:3, :3] = fix.covariance
        from .planner import speed_limit_m_s        # planner does not import estimation
        self.p[3:, 3:] = np.eye(3) * (2.0 * speed_limit_m_s(rig, rig.tension.min_n)) ** 2
        self.tick = tick

    def predict(self, tick: int, accel: ArrayLike | None = None) -> None:
        """Advance to `tick` with the commanded acceleration (m/s^2, m/s^2, rad/s^2; default 0)."""
        if tick < self.tick:
            raise ValueError(f"cannot predict backwards (tick {tick} < {self.tick})")
        dt = (tick - self.tick) * self.rig.control.dt_s
        a = np.zeros(3) if accel is None else np.asarray(accel, dtype=np.float64)
        f = np.eye(6)
        f[:3, 3:] = np.eye(3) * dt
        self.x = f @ self.x + np.concatenate([0.5 * dt * dt * a, dt * a])
        q1 = self.rig.planner.process_accel_sigma_m_s2 ** 2
        q = np.block([[np.eye(3) * dt ** 4 / 4, np.eye(3) * dt ** 3 / 2],
                      [np.eye(3) * dt ** 3 / 2, np.eye(3) * dt ** 2]]) * q1
        self.p = f @ self.p @ f.T + q
        self.tick = tick

    def update(self, fix: PoseFix) -> None:
        """Correct with a pose fix taken at the filter's current tick."""
        h = np.zeros((3, 6))
        h[:, :3] = np.eye(3)
        innov = fix.pose - self.x[:3]
        innov[2] = _wrap(np.array([innov[2]]))[0]
        s = self.p[:3, :3] + fix.covariance
        k = np.linalg.solve(s, h @ self.p).T
        self.x = self.x + k @ innov
        # Joseph form, symmetrised: the short form (I - K H) P loses positive definiteness over
        # a few thousand updates with fixes much noisier than the prediction (measured: a negative
        # rotation variance after ~1700 fixes, 170 s, then the estimate ran away from the fixes).
        a = np.eye(6) - k @ h
        p = a @ self.p @ a.T + k @ fix.covariance @ k.T
        self.p = 0.5 * (p + p.T)

    def update_lengths(self, lengths_m: ArrayLike, sigma_m: float, gate: float = 3.0) -> NDArray[np.bool_]:
        """Correct with wire lengths taken at the filter's tick: lengths_m (5,) is each wire's
        paid-out length plus its offset fixed at a known pose (WireLengthMonitor.offset), which
        for a taut wire is geometry(pose); NaN for a wire not to use. A wire whose innovation
        exceeds `gate` standard deviations (its own, with the pose's uncertainty) is left out:
        slack or broken, it would pull the estimate off. Returns which wires were used."""
        z = np.asarray(lengths_m, dtype=np.float64)
        pose = self.x[:3]
        h_step = 1e-6
        base = wire_lengths(self.rig, pose)
        jac = (wire_lengths(self.rig, pose[None, :] + np.eye(3) * h_step) - base[None, :]).T / h_step   # (5, 3)
        innov = z - base
        var = np.einsum("ij,jk,ik->i", jac, self.p[:3, :3], jac) + sigma_m ** 2
        used = np.isfinite(innov) & (np.abs(innov) <= gate * np.sqrt(var))
        if not used.any():
            return used
        h = np.zeros((int(used.sum()), 6))
        h[:, :3] = jac[used]
        r = np.eye(h.shape[0]) * sigma_m ** 2
        s = h @ self.p @ h.T + r
        k = np.linalg.solve(s, h @ self.p).T
        self.x = self.x + k @ innov[used]
        a = np.eye(6) - k @ h
        p = a @ self.p @ a.T + k @ r @ k.T            # Joseph form, as update()
        self.p = 0.5 * (p + p.T)
        return used

    @property
    def estimate(self) -> PoseEstimate:
        return PoseEstimate(self.x[:3].copy(), self.x[3:].copy(), self.tick, self.p.copy())


class WireLengthMonitor:
    """Each wire's paid-out length (telemetry) against the estimated pose.

    A taut wire's length is geometry(pose) plus an offset fixed where the monitor starts (the
    paid-out count starts anywhere): `disagreement` is paid-out + offset - geometry(pose), + where
    more wire is out than the pose needs (slack), - where the pose needs more than is out.

    The check (`update`) is on changes over a sliding window (`window_ticks`), which takes out
    the slow drift of an uncalibrated count (R or Ke off: mm/s). Over the window the frame's
    move as the lengths tell it is the least-squares pose change of the best four of the five
    wires (leaving out the one that fits worst: a slack wire being reeled in, a broken one
    spinning, change their count without moving the frame). Where the IMU estimate moved more
    than `limit_m` away from that, the frame moved without its wires paying out or reeling
    in: it swung off a wire that no longer holds it. (A wire reeling in slack changes its own
    length by 3-5 cm in half a second in normal moves, so single-wire length changes are no
    use as a break check; that is the controller's current check, over seconds.)

    The estimate's own noise sets how far is too far (`threshold`): at least `limit_m`, at least
    the `floor_m` the caller gives (its pose fixes' noise), and where `noise_ratio` > 0 at least
    that many times the median gap of the last `noise_ticks` (the IMUs read every jolt of the
    frame as tilt: 3-4 mm typical, 20-45 mm at a slack wire snapping taut in healthy moves, so
    a fixed figure either misses a break that swings the frame by 5-15 mm or stops healthy
    moves). The median follows the estimate's noise of the moment, and one jolt moves it little.
    """

    def __init__(self, rig: RigConfig, window_ticks: int, limit_m: float, noise_ratio: float = 0.0,
                 noise_ticks: int = 500) -> None:
        if window_ticks < 1 or not limit_m > 0.0 or not noise_ratio >= 0.0 or noise_ticks < 1:
            raise ValueError(f"window_ticks and noise_ticks must be >= 1, limit_m > 0 and noise_ratio >= 0,"
                             f" got {window_ticks}, {noise_ticks}, {limit_m}, {noise_ratio}")
        self.rig, self.window, self.limit = rig, int(window_ticks), float(limit_m)
        self.noise_ratio, self.noise_ticks = float(noise_ratio), int(noise_ticks)
        self.offset: F64 | None = None
        self.history: list[tuple[int, F64, F64]] = []     # (tick, pose, paid-out)
        self.gaps: list[tuple[int, float]] = []           # (tick, gap) of the last noise_ticks, kept over starts
        self.noise_m = 0.0                                # median of those before the newest

    def start(self, pose: ArrayLike, paid_out_m: ArrayLike) -> None:
        """Fixes the offsets at a pose where every wire is taut (the start of a move or a hold)."""
        self.offset = wire_lengths(self.rig, pose) - np.asarray(paid_out_m, dtype=np.float64)
        self.history = []

    def disagreement(self, pose: ArrayLike, paid_out_m: ArrayLike) -> F64:
        """(5,) m: paid-out + offset - geometry(pose)."""
        assert self.offset is not None, "call start() first"
        return np.asarray(paid_out_m, dtype=np.float64) + self.offset - wire_lengths(self.rig, pose)

    def update(self, tick: int, pose: ArrayLike, paid_out_m: ArrayLike) -> tuple[float, int]:
        """Adds the pose and lengths of `tick`; returns (how far, m, the estimated pose moved in x, y
        from where the lengths say it moved since the oldest sample at most `window_ticks` before,
        the wire the lengths' fit left out)."""
        p = np.asarray(pose, dtype=np.float64).copy()
        paid = np.asarray(paid_out_m, dtype=np.float64).copy()
        self.history.append((int(tick), p, paid))
        while self.history[0][0] < tick - self.window:
            self.history.pop(0)
        _, p0, paid0 = self.history[0]
        moved, left_out = lengths_pose_change(self.rig, p, paid - paid0)
        gap = float(np.hypot(*(p[:2] - p0[:2] - moved[:2])))
        while self.gaps and self.gaps[0][0] < tick - self.noise_ticks:
            self.gaps.pop(0)
        self.noise_m = float(np.median([g for _, g in self.gaps])) if self.gaps else 0.0
        self.gaps.append((int(tick), gap))
        return gap, left_out

    def threshold(self, floor_m: float = 0.0) -> float:
        """The gap (m) above which `faulty` says so: the largest of limit_m, floor_m and noise_ratio x
        the median gap before the newest."""
        return max(self.limit, float(floor_m), self.noise_ratio * self.noise_m)

    def faulty(self, gap_m: float, floor_m: float = 0.0) -> bool:
        """The estimate moved more than the threshold away from what the lengths say (strictly)."""
        return gap_m > self.threshold(floor_m)


def lengths_pose_change(rig: RigConfig, pose: ArrayLike, paid_change_m: ArrayLike) -> tuple[F64, int]:
    """The pose change (3,) that best explains the wires' paid-out changes (5,) at `pose` (a taut
    wire's length change is its Jacobian row times the pose change), fitted to the four wires
    that agree best; returns it and the index of the wire left out."""
    p = np.asarray(pose, dtype=np.float64)
    dl = np.asarray(paid_change_m, dtype=np.float64)
    h = 1e-6
    jac = (wire_lengths(rig, p[None, :] + np.eye(3) * h) - wire_lengths(rig, p)[None, :]).T / h
    best: tuple[float, F64, int] | None = None
    for drop in range(len(dl)):
        keep = np.arange(len(dl)) != drop
        dp, *_ = np.linalg.lstsq(jac[keep], dl[keep], rcond=None)
        r = float(np.linalg.norm(jac[keep] @ dp - dl[keep]))
        if best is None or r < best[0]:
            best = (r, dp, drop)
    assert best is not None
    return best[1], best[2]


class WireLengthObserver:
    """Paid-out lengths as pose observations for PoseKalmanFilter.update_lengths.

    A taut wire's length is geometry(pose) + offset, the offset fixed at the start pose and then
    re-anchored slowly to the filter's estimate (time constant `anchor_s`): the IMU angles keep
    the pose's absolute level, the lengths its fast changes, as a complementary filter, so what
    drifts slowly in a paid-out count (a speed estimate with R or Ke a little off, the rope's
    stretch as its tension changes) cannot pull the estimate away. A wire outside the filter's
    gate (slack, broken) is not used and its offset is not moved.
    """

    def __init__(self, rig: RigConfig, sigma_m: float, anchor_s: float) -> None:
        if not (sigma_m > 0.0 and anchor_s > 0.0):
            raise ValueError(f"sigma_m and anchor_s must be > 0, got {sigma_m}, {anchor_s}")
        self.rig, self.sigma, self.anchor_s = rig, float(sigma_m), float(anchor_s)
        self.offset: F64 | None = None
        self.tick: int | None = None

    def start(self, pose: ArrayLike, paid_out_m: ArrayLike, tick: int) -> None:
        self.offset = wire_lengths(self.rig, pose) - np.asarray(paid_out_m, dtype=np.float64)
        self.tick = int(tick)

    def observe(self, kf: PoseKalmanFilter, paid_out_m: ArrayLike) -> NDArray[np.bool_]:
        """Updates kf (at its tick) with the lengths; re-anchors the used wires' offsets. Returns
        which wires were used."""
        assert self.offset is not None and self.tick is not None, "call start() first"
        paid = np.asarray(paid_out_m, dtype=np.float64)
        used = kf.update_lengths(paid + self.offset, self.sigma)
        dt = max(0, kf.tick - self.tick) * self.rig.control.dt_s
        share = min(1.0, dt / self.anchor_s)
        gap = wire_lengths(self.rig, kf.x[:3]) - (paid + self.offset)
        self.offset = self.offset + np.where(used, share * gap, 0.0)
        self.tick = kf.tick
        return used
