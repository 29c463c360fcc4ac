"""host_tools.estimation at its exact edges and error paths, through the public functions only
(so these tests hold whatever else the module gains, e.g. length observations)."""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.config import RigConfig
from host_tools.estimation import (DegenerateGeometryError, PoseKalmanFilter, least_squares_pose,
                                   two_wire_intersection, wire_plane_angles)


def test_crossing_rule_is_exactly_two_degrees_inclusive(rig: RigConfig) -> None:
    # Invariant: two wires at least 2 deg apart are crossed, closer ones are refused as parallel: M2 at
    # 0 and M3 at exactly 2 deg (sin of the angle between them is exactly sin(2 deg)) give a pose;
    # 1.99 deg is refused, naming both wires and their angles.
    th = np.full(5, np.nan)
    th[1], th[2] = 0.0, np.radians(2.0)
    pose = two_wire_intersection(rig, th, 0.0, wires=("M2", "M3"))
    assert np.all(np.isfinite(pose)) and pose[2] == 0.0
    th[2] = np.radians(1.99)
    with pytest.raises(DegenerateGeometryError, match=r"^wires M2 and M3 are within 2 deg of parallel "
                                                      r"\(0\.00 vs 1\.99 deg\)"):
        two_wire_intersection(rig, th, 0.0, wires=("M2", "M3"))


def test_two_wire_intersection_names_what_is_missing(rig: RigConfig) -> None:
    # Invariant: each refusal says what is missing: the wire without an angle (whichever of the two),
    # the rotation, or a second wire IMU.
    th = wire_plane_angles(rig, np.array([1.5, 2.3, 0.0]))
    for k, name in ((0, "M1"), (2, "M3")):
        gap = th.copy()
        gap[k] = np.nan
        with pytest.raises(DegenerateGeometryError, match=f"^no angle for wire {name}$"):
            two_wire_intersection(rig, gap, 0.0)
    with pytest.raises(DegenerateGeometryError, match="^two-wire intersection needs two wire IMUs, rig has"):
        two_wire_intersection(rig, th, 0.0, wires=("M1",))  # type: ignore[arg-type]
    with pytest.raises(DegenerateGeometryError, match="^two-wire intersection needs the frame rotation"):
        two_wire_intersection(rig, th, float("inf"))


def test_angles_are_one_per_wire_finite_or_nan(rig: RigConfig) -> None:
    # Invariant: NaN marks a wire without an IMU (accepted); an infinite angle or a wrong count is
    # refused with a line that says which rule.
    pose = np.array([1.4, 2.5, -0.07])
    th = wire_plane_angles(rig, pose)
    th[4] = np.nan
    assert least_squares_pose(rig, th).pose == pytest.approx(pose, abs=1e-9)
    th[4] = np.inf
    with pytest.raises(ValueError, match=r"^wire angles must be finite or NaN \(missing\)$"):
        least_squares_pose(rig, th)
    with pytest.raises(ValueError, match=r"^wire angles must have shape \(5,\) with NaN for wires without an IMU,"
                                         r" got \(4,\)$"):
        least_squares_pose(rig, th[:4])


def test_three_measurements_are_the_minimum(rig: RigConfig) -> None:
    # Invariant: two wire angles plus the rotation (3 measurements) fix the pose; two angles alone
    # (2) are refused, saying how many there were.
    pose = np.array([1.5, 2.3, 0.04])
    th = np.where([w.name in rig.imu.wire_imus for w in rig.wires], wire_plane_angles(rig, pose), np.nan)
    assert least_squares_pose(rig, th, pose[2]).pose == pytest.approx(pose, abs=1e-9)
    with pytest.raises(DegenerateGeometryError, match="^2 wire angle\\(s\\) cannot fix 3 unknowns$"):
        least_squares_pose(rig, th)


def test_kalman_filter_refuses_to_predict_backwards_and_allows_standing_still(rig: RigConfig) -> None:
    # Invariant: predicting to the filter's own tick changes nothing; to an earlier tick is refused,
    # naming both ticks.
    pose = np.array([1.5, 2.3, 0.04])
    th = np.where([w.name in rig.imu.wire_imus for w in rig.wires], wire_plane_angles(rig, pose), np.nan)
    kf = PoseKalmanFilter(rig, least_squares_pose(rig, th, pose[2]), 50)
    before = kf.estimate
    kf.predict(50)
    assert np.array_equal(kf.estimate.pose, before.pose) and np.array_equal(kf.estimate.covariance, before.covariance)
    with pytest.raises(ValueError, match=r"^cannot predict backwards \(tick 49 < 50\)$"):
        kf.predict(49)
