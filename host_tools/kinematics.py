"""3-D wire kinematics and the 3x5 structure matrix.

A pose is (x, y, rotation) of the COM in the wall frame (m, m, rad); the COM sits
`frame.com_standoff_m` in front of the anchor plane (z = 0), and attachment
points are given from the COM in frame coordinates (their z too). Every
function takes a batch of poses, shape (N, 3) (a single (3,) pose works too,
and gives results without the batch axis).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .config import RigConfig

F64 = NDArray[np.float64]


def _poses(poses: ArrayLike) -> tuple[F64, bool]:
    p = np.asarray(poses, dtype=np.float64)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    if p.shape[-1] != 3 or p.ndim != 2:
        raise ValueError(f"poses must have shape (3,) or (N, 3), got {np.shape(poses)}")
    if not np.all(np.isfinite(p)):
        raise ValueError("poses must be finite")
    return p, single


# Each public function checks its poses once (`_poses`) and computes through the unchecked
# `_rotated` ... `_directions` below: the estimator and the planner call these thousands of
# times a minute, and the checks repeated at every layer cost as much as the arithmetic.
def _rotated(rig: RigConfig, p: F64) -> F64:
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    r = rig.attachments
    out = np.empty((p.shape[0], r.shape[0], 3))
    out[:, :, 0] = c[:, None] * r[:, 0] - s[:, None] * r[:, 1]
    out[:, :, 1] = s[:, None] * r[:, 0] + c[:, None] * r[:, 1]
    out[:, :, 2] = r[:, 2]
    return out


def _vectors(rig: RigConfig, p: F64, rotated: F64) -> F64:
    com = np.column_stack([p[:, 0], p[:, 1], np.full(p.shape[0], rig.frame.com_standoff_m)])
    return rig.anchors[None, :, :] - (rotated + com[:, None, :])


def _directions(v: F64) -> F64:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rotated_attachments(rig: RigConfig, poses: ArrayLike) -> F64:
    """Attachment points relative to the COM, rotated into the wall frame: (N, 5, 3) m."""
    p, single = _poses(poses)
    out = _rotated(rig, p)
    return out[0] if single else out


def attachment_points(rig: RigConfig, poses: ArrayLike) -> F64:
    """Attachment points in the wall frame (report eq. 4.1, plus the standoff): (N, 5, 3) m."""
    p, single = _poses(poses)
    com = np.column_stack([p[:, 0], p[:, 1], np.full(p.shape[0], rig.frame.com_standoff_m)])
    out = _rotated(rig, p) + com[:, None, :]
    return out[0] if single else out


def wire_vectors(rig: RigConfig, poses: ArrayLike) -> F64:
    """Vectors from each attachment point to its anchor: (N, 5, 3) m."""
    p, single = _poses(poses)
    out = _vectors(rig, p, _rotated(rig, p))
    return out[0] if single else out


def wire_lengths(rig: RigConfig, poses: ArrayLike) -> F64:
    """Straight-line wire lengths, attachment to anchor: (N, 5) m."""
    return np.linalg.norm(wire_vectors(rig, poses), axis=-1)


def wire_directions(rig: RigConfig, poses: ArrayLike) -> F64:
    """Unit vectors along each wire, from the frame towards the anchor (eq. 4.6): (N, 5, 3)."""
    p, single = _poses(poses)
    out = _directions(_vectors(rig, p, _rotated(rig, p)))
    return out[0] if single else out


def structure_matrix(rig: RigConfig, poses: ArrayLike) -> F64:
    """The 3x5 structure matrix A with A @ tensions = (Fx, Fy, Mz) on the frame: (N, 3, 5).

    Rows: x and y components of the unit wire directions, and the z moment about
    the COM, (r x u)_z = r_x u_y - r_y u_x. The wall takes Fz, Mx and My.
    """
    p, single = _poses(poses)
    r = _rotated(rig, p)
    u = _directions(_vectors(rig, p, r))
    a = np.stack([u[..., 0], u[..., 1], r[..., 0] * u[..., 1] - r[..., 1] * u[..., 0]], axis=1)
    return a[0] if single else a


def required_wrench(rig: RigConfig, accel: ArrayLike) -> F64:
    """Wrench the wires must supply for a COM acceleration (ax, ay, alpha): (N, 3) N, N, N m.

    Newton-Euler in the wall plane: A t = m a - F_gravity, gravity along -y.
    """
    a = np.asarray(accel, dtype=np.float64)
    m, izz = rig.frame.mass_kg, rig.frame.inertia_zz_kg_m2
    w = np.empty_like(a)
    w[..., 0] = m * a[..., 0]
    w[..., 1] = m * (a[..., 1] + rig.gravity_force_n / m)
    w[..., 2] = izz * a[..., 2]
    return w
