"""3-D kinematics and the structure matrix, checked against direct vector algebra."""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.config import GRAVITY_M_S2, RigConfig
from host_tools.kinematics import (attachment_points, required_wrench, structure_matrix,
                                   wire_directions, wire_lengths)


def test_attachment_points_include_rotation_and_standoff(rig: RigConfig) -> None:
    # Invariant: eq. 4.1 plus the 3-D standoff: p = COM(z = standoff) + Rz(rot) r.
    pose = np.array([1.3, 2.2, np.radians(5.0)])
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    expect = np.array([1.3, 2.2, rig.frame.com_standoff_m]) + rig.attachments @ rz.T
    assert attachment_points(rig, pose) == pytest.approx(expect, abs=1e-12)
    assert attachment_points(rig, pose)[:, 2] == pytest.approx(0.120 - 0.00996)


def test_lengths_and_directions_are_consistent(rig: RigConfig) -> None:
    # Invariant: unit directions times lengths reach the anchors from the attachment points.
    poses = np.array([[1.0, 1.5, 0.0], [2.4, 3.0, -0.1]])
    p = attachment_points(rig, poses)
    u, length = wire_directions(rig, poses), wire_lengths(rig, poses)
    assert np.linalg.norm(u, axis=-1) == pytest.approx(np.ones((2, 5)))
    assert p + u * length[..., None] == pytest.approx(np.broadcast_to(rig.anchors, (2, 5, 3)))


def test_structure_matrix_matches_force_and_moment_sums(rig: RigConfig) -> None:
    # Invariant: A t = (sum F_x, sum F_y, sum (r x F)_z) for any tensions, with r from the COM.
    rng = np.random.default_rng(3)
    for _ in range(20):
        pose = np.array([rng.uniform(0.6, 2.7), rng.uniform(0.6, 3.4), rng.uniform(-0.13, 0.13)])
        t = rng.uniform(500, 3000, 5)
        u = wire_directions(rig, pose)
        r = attachment_points(rig, pose) - np.array([pose[0], pose[1], rig.frame.com_standoff_m])
        f = u * t[:, None]
        expect = np.array([f[:, 0].sum(), f[:, 1].sum(), np.cross(r, f)[:, 2].sum()])
        assert structure_matrix(rig, pose) @ t == pytest.approx(expect, rel=1e-12)


def test_required_wrench_is_gravity_plus_inertia(rig: RigConfig) -> None:
    # Invariant: A t = m a + m g (up) for the forces and I alpha for the moment.
    w = required_wrench(rig, np.array([[0.1, -0.2, 0.3]]))[0]
    m = rig.frame.mass_kg
    assert w == pytest.approx([m * 0.1, m * (GRAVITY_M_S2 - 0.2), rig.frame.inertia_zz_kg_m2 * 0.3])


def test_bad_pose_shapes_and_values_are_refused(rig: RigConfig) -> None:
    # Invariant: malformed or non-finite poses raise instead of propagating NaN.
    with pytest.raises(ValueError):
        structure_matrix(rig, np.zeros(2))
    with pytest.raises(ValueError):
        structure_matrix(rig, np.array([1.0, np.nan, 0.0]))
