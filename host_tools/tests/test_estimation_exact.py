"""host_tools.estimation to the last digit: the Kalman filter's prediction and correction against their
closed forms, angle wrapping by whole turns, the least-squares fit's residual figure and its default
wires, through the public API only."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from host_tools.config import RigConfig
from host_tools.estimation import PoseFix, PoseKalmanFilter, least_squares_pose, two_wire_intersection, wire_plane_angles
from host_tools.planner import speed_limit_m_s

POSE = np.array([1.5, 2.3, 0.04])


def _imu_angles(rig: RigConfig, pose: np.ndarray) -> np.ndarray:
    return np.where([w.name in rig.imu.wire_imus for w in rig.wires], wire_plane_angles(rig, pose), np.nan)


def test_filter_starts_at_the_fix_at_rest_with_the_speed_limit_as_velocity_spread(rig: RigConfig) -> None:
    # Invariant: a new filter is the fix's pose at rest, at its tick, with the fix's covariance for the
    # pose, no pose-velocity correlation and a velocity spread of twice the fastest speed the slackest
    # wires allow (1 sigma), so any real start velocity is inside it.
    cov = np.diag([1e-4, 2e-4, 3e-6]) + 1e-6
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), cov, 1.0), 17)
    est = kf.estimate
    assert est.tick == 17 and np.array_equal(est.pose, POSE) and np.array_equal(est.velocity, np.zeros(3))
    v = 2.0 * speed_limit_m_s(rig, rig.tension.min_n)
    expect = np.zeros((6, 6))
    expect[:3, :3], expect[3:, 3:] = cov, np.eye(3) * v ** 2
    assert np.array_equal(est.covariance, expect)


def test_prediction_is_the_constant_acceleration_model(rig: RigConfig) -> None:
    # Invariant: predicting dt = ticks * dt_s ahead with a commanded acceleration a moves the pose by
    # v dt + a dt^2 / 2 and the velocity by a dt, and grows the covariance by F P F^T plus the white
    # acceleration noise q [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] (q = process_accel_sigma_m_s2^2) per axis.
    c, v0 = 1e-4, 4e-4
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * c, 1.0), 100)
    kf.x[3:] = [0.01, -0.02, 0.003]
    kf.p[3:, 3:] = np.eye(3) * v0
    a = np.array([0.2, -0.1, 0.05])
    kf.predict(137, a)
    dt, q = 37 * rig.control.dt_s, rig.planner.process_accel_sigma_m_s2 ** 2
    vel = np.array([0.01, -0.02, 0.003])
    assert kf.tick == 137
    assert kf.x[:3] == pytest.approx(POSE + vel * dt + 0.5 * a * dt ** 2, rel=1e-14, abs=1e-15)
    assert kf.x[3:] == pytest.approx(vel + a * dt, rel=1e-14, abs=1e-15)
    eye = np.eye(3)
    assert kf.p[:3, :3] == pytest.approx(eye * (c + v0 * dt ** 2 + q * dt ** 4 / 4), rel=1e-12, abs=1e-18)
    assert kf.p[:3, 3:] == pytest.approx(eye * (v0 * dt + q * dt ** 3 / 2), rel=1e-12, abs=1e-18)
    assert kf.p[3:, :3] == pytest.approx(eye * (v0 * dt + q * dt ** 3 / 2), rel=1e-12, abs=1e-18)
    assert kf.p[3:, 3:] == pytest.approx(eye * (v0 + q * dt ** 2), rel=1e-12, abs=1e-18)
    still = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * c, 1.0), 0)
    still.predict(10)                                   # no acceleration given: none
    assert np.array_equal(still.x, np.concatenate([POSE, np.zeros(3)]))


def test_correction_is_the_kalman_gain_of_the_fix(rig: RigConfig) -> None:
    # Invariant: with pose variance p and fix variance r (no correlation), a fix moves the pose by
    # p / (p + r) of the innovation, leaves an uncorrelated velocity alone, and leaves a pose variance
    # p r / (p + r); the covariance stays exactly symmetric.
    p, r = 4e-4, 1e-4
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * p, 1.0), 0)
    kf.x[3:] = [0.01, 0.02, 0.0]
    kf.p[3:, 3:] = np.eye(3) * 1e-2
    seen = POSE + np.array([0.01, -0.004, 0.002])
    kf.update(PoseFix(seen, np.eye(3) * r, 1.0))
    gain = p / (p + r)
    assert kf.x[:3] == pytest.approx(POSE + gain * (seen - POSE), rel=1e-12, abs=1e-15)
    assert kf.x[3:] == pytest.approx([0.01, 0.02, 0.0], rel=1e-12, abs=1e-15)
    assert kf.p[:3, :3] == pytest.approx(np.eye(3) * p * r / (p + r), rel=1e-9, abs=1e-18)
    assert kf.p[3:, 3:] == pytest.approx(np.eye(3) * 1e-2, rel=1e-12, abs=1e-18)
    assert np.array_equal(kf.p, kf.p.T)


@pytest.mark.parametrize("turns", [1, -1, 3])
def test_a_rotation_fix_whole_turns_away_corrects_as_the_near_one(rig: RigConfig, turns: int) -> None:
    # Invariant: rotations are angles: a fix whose rotation is a whole number of turns from the
    # estimate's neighbourhood pulls the estimate exactly as the same fix given near it.
    fix = PoseFix(POSE + np.array([0.0, 0.0, 0.01]), np.eye(3) * 1e-4, 1.0)
    far = PoseFix(fix.pose + np.array([0.0, 0.0, 2 * np.pi * turns]), fix.covariance, 1.0)
    near_kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * 4e-4, 1.0), 0)
    far_kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * 4e-4, 1.0), 0)
    near_kf.update(fix)
    far_kf.update(far)
    assert far_kf.x == pytest.approx(near_kf.x, abs=1e-12)


@pytest.mark.parametrize("turns", [1, -1, 2])
def test_wire_angles_whole_turns_away_give_the_same_pose(rig: RigConfig, turns: int) -> None:
    # Invariant: a wire angle and that angle plus whole turns are the same measurement: the least-squares
    # pose (and the rotation measurement) do not change when one angle, or the rotation, is given a turn away.
    th = wire_plane_angles(rig, POSE)
    moved = th.copy()
    moved[2] += 2 * np.pi * turns
    assert least_squares_pose(rig, moved, POSE[2], initial=POSE + 0.01).pose == pytest.approx(POSE, abs=1e-9)
    assert least_squares_pose(rig, th, POSE[2] + 2 * np.pi * turns, initial=POSE + 0.01).pose == \
        pytest.approx(POSE, abs=1e-9)


def test_rms_residual_is_zero_without_noise_and_honest_with_it(rig: RigConfig) -> None:
    # Invariant: rms_residual is the RMS of the sigma-normalised residuals at the solution: 0 for exact
    # angles; with the configured noise on 5 wire angles and the rotation (6 measurements, 3 unknowns) its
    # square averages (6 - 3) / 6 = 0.5 over many fixes.
    th = wire_plane_angles(rig, POSE)
    assert least_squares_pose(rig, th, POSE[2]).rms_residual < 1e-6
    rng = np.random.default_rng(3)
    sq = [least_squares_pose(rig, th + rng.normal(0, rig.imu.wire_angle_sigma_rad, 5),
                             POSE[2] + rng.normal(0, rig.imu.frame_rotation_sigma_rad)).rms_residual ** 2
          for _ in range(300)]
    assert 0.42 < np.mean(sq) < 0.58


def test_two_wire_intersection_defaults_to_the_first_two_wire_imus(rig: RigConfig) -> None:
    # Invariant: without `wires`, the crossing uses the rig's first two wire IMUs (whatever else it
    # has), the same as naming them.
    three = dataclasses.replace(rig, imu=dataclasses.replace(rig.imu, wire_imus=("M2", "M3", "M1")))
    th = wire_plane_angles(rig, POSE)
    assert np.array_equal(two_wire_intersection(three, th, POSE[2]),
                          two_wire_intersection(three, th, POSE[2], wires=("M2", "M3")))
    assert not np.array_equal(two_wire_intersection(three, th, POSE[2]),
                              two_wire_intersection(three, th, POSE[2], wires=("M3", "M1")))


def test_length_checks_refuse_a_non_positive_limit_or_time_constant(rig: RigConfig) -> None:
    # Invariant: a wire-length monitor needs a window of at least one tick and a positive limit, an
    # observer a positive sigma and a positive re-anchoring time constant; the smallest valid values pass,
    # and a refusal names both values.
    from host_tools.estimation import WireLengthMonitor, WireLengthObserver
    WireLengthMonitor(rig, window_ticks=1, limit_m=1e-9)
    with pytest.raises(ValueError, match=r"^window_ticks must be >= 1 and limit_m > 0, got 5, 0\.0$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=0.0)
    with pytest.raises(ValueError, match=r"^window_ticks must be >= 1 and limit_m > 0, got 5, nan$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=float("nan"))
    WireLengthObserver(rig, sigma_m=1e-9, anchor_s=1e-9)
    with pytest.raises(ValueError, match=r"^sigma_m and anchor_s must be > 0, got 0\.005, 0\.0$"):
        WireLengthObserver(rig, sigma_m=0.005, anchor_s=0.0)


def test_observer_reanchors_nothing_without_time_passing(rig: RigConfig) -> None:
    # Invariant: the offsets re-anchor by elapsed time only: observing twice at the same filter tick moves
    # them the second time by nothing.
    from host_tools.estimation import WireLengthObserver
    from host_tools.kinematics import wire_lengths
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * 1e-18, 1.0), tick=0)
    obs = WireLengthObserver(rig, sigma_m=0.005, anchor_s=1.0)
    paid = np.zeros(5)
    obs.start(POSE, paid, tick=0)
    drifted = paid + np.array([0.002, 0.0, 0.0, 0.0, 0.0])
    kf.predict(50)
    kf.p = np.eye(6) * 1e-18
    obs.observe(kf, drifted)
    before = obs.offset.copy()
    assert not np.array_equal(before, wire_lengths(rig, POSE) - paid)   # the first observation moved them
    kf.p = np.eye(6) * 1e-18
    obs.observe(kf, drifted)
    assert np.array_equal(obs.offset, before)
