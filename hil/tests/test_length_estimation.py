"""Wire lengths as pose observations (host_tools.loop ClosedLoop(use_lengths=True)) on the virtual rig.

With winches whose speed model is right (mismatch_scale 0: the plant's R and Ke are the told
ones, as after `python -m host_tools calibrate`) the controller's paid-out lengths are good to
a few mm, and feeding them to the Kalman filter beside the IMU angles must make the estimate
better, or at least keep it where the IMUs alone have it, over a whole move.
"""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.loop import ClosedLoop
from hil.rig import open_rig
from hil.scenarios._goals import surveyed_start
from hil.tests._rig_helpers import FULL

pytestmark = pytest.mark.sim


def _estimate_errors(use_lengths: bool) -> np.ndarray:
    """Position error (m) of the loop's estimate against the plant, at every re-plan of a
    0.36 m move on full scale (seed 1, no motor mismatch)."""
    rig, vrig = open_rig("sim", rig_config=FULL, seed=1, mismatch_scale=0.0)
    assert vrig is not None
    with rig:
        loop = ClosedLoop(rig, use_lengths=use_lengths)
        start = surveyed_start(FULL)
        loop.start(known_pose=start)
        ests: list[tuple[int, np.ndarray]] = []
        result = loop.move_to(start[0] - 0.2, start[1] - 0.3, timeout_s=200,
                              on_step=lambda e: ests.append((e.tick, e.pose.copy())))
        assert result.reached, result.message
        if use_lengths:
            assert loop.lengths_used is not None and loop.lengths_used.all()   # every wire taut at the goal
        tr = vrig.trace.arrays()
        truth = dict(zip(tr["tick"].tolist(), tr["pose"]))
    return np.array([np.hypot(*(p[:2] - truth[t][:2])) for t, p in ests if t in truth])


def test_lengths_make_the_estimate_better_over_a_move() -> None:
    # Invariant: with the lengths the estimate's rms and worst error over the move are no larger
    # than with the IMU angles alone, and the final error stays within a few mm (the anchoring
    # of the offsets keeps it consistent). The figures are printed for docs/planner.md.
    imu_only, with_lengths = _estimate_errors(False), _estimate_errors(True)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))    # noqa: E731
    for label, e in (("IMU angles alone", imu_only), ("with wire lengths", with_lengths)):
        print(f"estimate error, {label}: rms {1000 * rms(e):.1f} mm, worst {1000 * e.max():.1f} mm,"
              f" final {1000 * e[-1]:.1f} mm")
    assert rms(with_lengths) <= rms(imu_only)
    assert with_lengths.max() <= imu_only.max()
    assert with_lengths[-1] <= 0.005
