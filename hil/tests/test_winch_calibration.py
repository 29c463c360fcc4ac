"""`host_tools calibrate`'s procedure on the virtual rig: the measured R and Ke are the plant's.

The plant's motors are off the told model by the rig file's declared mismatch (15 %, a
direction per motor from the seed: hil/plant/params.py); the calibration sees only the
link and the IMUs. The tolerances below are what the procedure promises (docs/operator.md
"calibrate"): R within 3 %, Ke within 4 % of the truth, on every winch.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from host_tools.calibration import CalibrationError, calibrate, write_winch_calibration
from host_tools.config import load_rig_config
from host_tools.loop import ClosedLoop
from hil.rig import open_rig
from hil.scenarios._goals import surveyed_start
from hil.tests._rig_helpers import FULL, MOCKUP

pytestmark = pytest.mark.sim
R_TOLERANCE = 0.03
KE_TOLERANCE = 0.04


@pytest.mark.parametrize("rig_file, seed", [(FULL, 1), (MOCKUP, 2)], ids=["full_scale-1", "mockup-2"])
def test_calibration_measures_the_plants_motors(rig_file: Path, seed: int, tmp_path: Path) -> None:
    # Invariant: every winch's calibrated R and Ke are within tolerance of the plant's true
    # (mismatched) values, so far closer than the told model (15 % off), the frame ends where it
    # started, and the written rig file carries exactly those values.
    rig, vrig = open_rig("sim", rig_config=rig_file, seed=seed)
    assert vrig is not None
    truth = vrig.plant.params.truth
    with rig:
        loop = ClosedLoop(rig)
        start = surveyed_start(rig_file)
        loop.start(known_pose=start)
        result = calibrate(loop)
        end = vrig.truth().pose
    r, ke = result.resistance.resistance_ohm, result.back_emf.back_emf_v_s_per_rad
    print(f"{rig_file.name} seed {seed}: R error {np.round(100 * (r / truth.resistance_ohm - 1), 2)} %,"
          f" Ke error {np.round(100 * (ke / truth.kt_nm_per_a - 1), 2)} %")
    assert np.abs(r / truth.resistance_ohm - 1) == pytest.approx(np.zeros(5), abs=R_TOLERANCE)
    assert np.abs(ke / truth.kt_nm_per_a - 1) == pytest.approx(np.zeros(5), abs=KE_TOLERANCE)
    told = load_rig_config(rig_file).winch
    assert np.all(np.abs(truth.resistance_ohm / told.resistance_ohm - 1) > 2 * R_TOLERANCE)   # there was an error to find
    assert float(np.hypot(*(end[:2] - start[:2]))) < 0.03
    copy = tmp_path / rig_file.name
    shutil.copy(rig_file, copy)
    write_winch_calibration(copy, r, ke)
    got = load_rig_config(copy).winch_calibration
    assert got.resistance_ohm == pytest.approx(tuple(r), rel=1e-4)
    assert got.back_emf_v_s_per_rad == pytest.approx(tuple(ke), rel=1e-4)


def test_a_frame_that_cannot_be_held_is_refused_before_any_drive() -> None:
    # Invariant: the stall stage refuses a pose outside the wrench-feasible workspace (its hold
    # tensions would leave the limits) with one line, before sending a batch.
    rig, vrig = open_rig("sim", rig_config=FULL, seed=1)
    with rig:
        loop = ClosedLoop(rig)
        loop.start(known_pose=np.array([0.2, 3.8, 0.0]))      # the IMUs told the top-left corner
        before = len(rig.batches)
        with pytest.raises(CalibrationError, match="cannot be held") as exc:
            calibrate(loop)
        assert "\n" not in str(exc.value) and len(rig.batches) == before
