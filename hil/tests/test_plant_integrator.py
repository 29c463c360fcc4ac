"""The integrator: linearly implicit frame + exact armature current + explicit drums.

Justifies the default substep count: the trajectory with the rig file's substeps
matches one with ten times as many to well under a millimetre.
"""
from __future__ import annotations

import numpy as np

from hil.tests._plant_helpers import OFF, params
from hil.plant import Plant


def _driven_run(substeps: int) -> np.ndarray:
    pl = Plant(params(seed=11, substeps=substeps))
    duty = np.array([70, 70, 70, 50, 50], dtype=np.uint8)
    direction = np.array([1, 1, 1, 0, 0], dtype=np.uint8)
    out = []
    for k in range(300):
        pl.advance(duty if k < 200 else OFF, direction)
        out.append(pl.origin())
    return np.array(out)


def test_default_substeps_converge_to_the_fine_solution():
    # Invariant: the rig's substep count is accurate: a 3 s driven move (2 s drive, 1 s stop)
    # differs from a 10x finer integration by < 0.5 mm and < 0.05 deg.
    coarse_n = params().plant.substeps
    coarse, fine = _driven_run(coarse_n), _driven_run(10 * coarse_n)
    assert np.linalg.norm(fine[-1, :2] - fine[0, :2]) > 0.005, "the test move must actually move"
    assert np.max(np.linalg.norm(coarse[:, :2] - fine[:, :2], axis=1)) < 5e-4
    assert np.max(np.abs(coarse[:, 2] - fine[:, 2])) < np.radians(0.05)


def test_stable_with_one_substep():
    # Invariant: the implicit treatment of the stiff wires stays bounded even at h = 10 ms
    # (an explicit step would blow up: frame-on-wire mode ~50 Hz).
    one = _driven_run(1)
    assert np.all(np.isfinite(one))
    assert np.max(np.abs(one[:, :2] - one[0, :2])) < 0.5
