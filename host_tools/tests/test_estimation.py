"""Pose estimation from wire angles: exactness without noise, statistics with noise,
degenerate geometry reported, Kalman filter tracking."""
from __future__ import annotations

import numpy as np
import pytest

from host_tools.config import RigConfig
from host_tools.estimation import (DegenerateGeometryError, PoseFix, PoseKalmanFilter, least_squares_pose,
                                   two_wire_intersection, wire_plane_angles)


def _imu_angles(rig: RigConfig, pose: np.ndarray) -> np.ndarray:
    th = wire_plane_angles(rig, pose)
    return np.where([w.name in rig.imu.wire_imus for w in rig.wires], th, np.nan)


POSES = [np.array(p) for p in ([1.2, 2.1, 0.05], [2.2, 1.4, -0.1], [1.675, 2.0, 0.0], [0.9, 3.0, 0.12])]


@pytest.mark.parametrize("pose", POSES)
def test_least_squares_is_exact_without_noise(rig: RigConfig, pose: np.ndarray) -> None:
    # Invariant: two wire angles plus the rotation reproduce the pose (3-D measurement model).
    fix = least_squares_pose(rig, _imu_angles(rig, pose), pose[2])
    assert fix.pose == pytest.approx(pose, abs=1e-9)


@pytest.mark.parametrize("pose", POSES)
def test_two_wire_intersection_is_the_in_plane_answer(rig: RigConfig, pose: np.ndarray) -> None:
    # Invariant: the report's line crossing is right to the few mm the standoff's out-of-plane
    # wire component costs it (it treats the wires as lying in the wall plane).
    est = two_wire_intersection(rig, _imu_angles(rig, pose), pose[2])
    assert np.hypot(*(est[:2] - pose[:2])) < 0.005


def test_all_wires_without_rotation_determine_the_pose(rig: RigConfig) -> None:
    # Invariant: five wire angles alone fix (x, y, rotation).
    pose = np.array([1.4, 2.5, -0.07])
    assert least_squares_pose(rig, wire_plane_angles(rig, pose)).pose == pytest.approx(pose, abs=1e-9)


def test_noise_statistics_match_the_covariance(rig: RigConfig) -> None:
    # Invariant: with the configured noise, the reported covariance is honest: the mean squared
    # Mahalanobis error over many trials is about 3 (the number of unknowns).
    rng = np.random.default_rng(7)
    pose = np.array([1.5, 2.3, 0.04])
    clean = _imu_angles(rig, pose)
    d2 = []
    for _ in range(300):
        th = clean + rng.normal(0, rig.imu.wire_angle_sigma_rad, 5)
        fix = least_squares_pose(rig, th, pose[2] + rng.normal(0, rig.imu.frame_rotation_sigma_rad))
        e = fix.pose - pose
        d2.append(e @ np.linalg.solve(fix.covariance, e))
    assert 2.5 < np.mean(d2) < 3.5


def test_degenerate_geometry_is_reported(rig: RigConfig) -> None:
    # Invariant: parallel wires, too few measurements, a missing rotation or angles crossing
    # behind the anchors raise DegenerateGeometryError, never a number.
    pose = np.array([1.5, 2.3, 0.0])
    th = _imu_angles(rig, pose)
    parallel = th.copy()
    parallel[2] = parallel[0] + np.pi      # M3's wire along the same line as M1's
    with pytest.raises(DegenerateGeometryError, match="parallel"):
        two_wire_intersection(rig, parallel, 0.0)
    one = np.full(5, np.nan)
    one[0] = th[0]
    with pytest.raises(DegenerateGeometryError, match="cannot fix 3 unknowns"):
        least_squares_pose(rig, one, 0.0)
    with pytest.raises(DegenerateGeometryError, match="rotation"):
        two_wire_intersection(rig, th, float("nan"))
    behind = th.copy()
    behind[0], behind[2] = th[0] + np.pi - 0.3, th[2] + np.pi + 0.3
    with pytest.raises(DegenerateGeometryError):
        two_wire_intersection(rig, behind, 0.0)
    same = np.full(5, np.nan)
    same[0] = same[1] = th[0]              # two angles that agree with a whole family of poses
    with pytest.raises(DegenerateGeometryError):
        least_squares_pose(rig, same, float("nan"), initial=pose)


def test_wrong_input_shape_is_refused(rig: RigConfig) -> None:
    # Invariant: angles must come as one value (or NaN) per wire.
    with pytest.raises(ValueError):
        least_squares_pose(rig, np.zeros(2), 0.0)


def test_kalman_filter_tracks_position_and_velocity(rig: RigConfig) -> None:
    # Invariant: on a constant-velocity move with noisy fixes the filter's position beats the raw
    # fixes and its velocity converges to the true one.
    rng = np.random.default_rng(11)
    vel = np.array([0.02, -0.015, 0.002])
    pose = np.array([1.2, 2.4, 0.0])

    def fix_at(p: np.ndarray):  # noqa: ANN202
        th = _imu_angles(rig, p) + rng.normal(0, rig.imu.wire_angle_sigma_rad, 5)
        return least_squares_pose(rig, th, p[2] + rng.normal(0, rig.imu.frame_rotation_sigma_rad))

    kf = PoseKalmanFilter(rig, fix_at(pose), 0)
    raw_err, kf_err = [], []
    for tick in range(1, 1001):
        truth = pose + vel * tick * rig.control.dt_s
        f = fix_at(truth)
        kf.predict(tick)
        kf.update(f)
        if tick > 500:
            raw_err.append(np.hypot(*(f.pose[:2] - truth[:2])))
            kf_err.append(np.hypot(*(kf.estimate.pose[:2] - truth[:2])))
    assert np.mean(kf_err) < 0.5 * np.mean(raw_err)
    assert kf.estimate.velocity[:2] == pytest.approx(vel[:2], abs=0.004)
    with pytest.raises(ValueError):
        kf.predict(10)


def test_kalman_covariance_stays_positive_definite_over_a_long_run(wide_wall: RigConfig) -> None:
    # Invariant: thousands of fixes (2500 at 10 Hz: a 4-minute move) leave the covariance symmetric
    # and positive definite, and the estimate with the fixes (issue 13's wide wall, move 1: there the
    # short update form P = (I - K H) P went indefinite and the estimate ran away from correct fixes;
    # unsymmetrised, it fails here at the first fix). The fixes are the least-squares covariance at
    # the pose and noise drawn from it (what least_squares_pose's fixes are, to first order), so the
    # filter alone is timed here, not 2500 Gauss-Newton solves.
    rng = np.random.default_rng(1)
    have = np.array([w.name in wide_wall.imu.wire_imus for w in wide_wall.wires])
    truth = np.array([3.0, 1.6, 0.1])
    cov = least_squares_pose(wide_wall, np.where(have, wire_plane_angles(wide_wall, truth), np.nan),
                             truth[2]).covariance
    spread = np.linalg.cholesky(cov)

    def fix() -> PoseFix:
        return PoseFix(truth + spread @ rng.standard_normal(3), cov, 1.0)

    kf = PoseKalmanFilter(wide_wall, fix(), 0)
    for k in range(1, 2501):
        kf.predict(10 * k)
        kf.update(fix())
        assert np.array_equal(kf.p, kf.p.T)
        assert np.linalg.eigvalsh(kf.p).min() > 0.0, k
    assert np.abs(kf.x[:2] - truth[:2]).max() < 0.01


# -- wire lengths as observations (PoseKalmanFilter.update_lengths, WireLengthMonitor) -------------
from host_tools.estimation import WireLengthMonitor  # noqa: E402
from host_tools.kinematics import wire_lengths  # noqa: E402

TRUE_POSE = np.array([1.6, 2.1, 0.02])


def _filter_off_by(rig: RigConfig, error: np.ndarray, sigma_m: float = 0.01) -> PoseKalmanFilter:
    cov = np.diag([sigma_m ** 2, sigma_m ** 2, 0.01 ** 2])
    return PoseKalmanFilter(rig, PoseFix(TRUE_POSE + error, cov, 1.0), tick=0)


def test_length_update_improves_an_estimate_that_is_off(rig: RigConfig) -> None:
    # Invariant: exact wire lengths pull a 10 mm-off estimate to within 1 mm of the pose, and
    # the pose's variance shrinks.
    kf = _filter_off_by(rig, np.array([0.01, -0.008, 0.0]))
    before = np.trace(kf.p[:2, :2])
    used = kf.update_lengths(wire_lengths(rig, TRUE_POSE), sigma_m=0.001)
    assert used.all()
    assert np.hypot(*(kf.x[:2] - TRUE_POSE[:2])) < 0.001
    assert np.trace(kf.p[:2, :2]) < before / 10


def test_length_update_leaves_out_a_slack_wire(rig: RigConfig) -> None:
    # Invariant: a wire 50 mm longer than the geometry (slack) fails the gate and is not used;
    # the others still correct the estimate.
    kf = _filter_off_by(rig, np.array([0.005, 0.005, 0.0]))
    z = wire_lengths(rig, TRUE_POSE)
    z[3] += 0.05
    used = kf.update_lengths(z, sigma_m=0.001)
    assert list(used) == [True, True, True, False, True]
    assert np.hypot(*(kf.x[:2] - TRUE_POSE[:2])) < 0.002


def test_length_update_gate_edge_and_missing(rig: RigConfig) -> None:
    # Invariant: an innovation at exactly the gate is used, one beyond it is not; NaN is never used
    # and an update with nothing usable changes nothing.
    kf = PoseKalmanFilter(rig, PoseFix(TRUE_POSE.copy(), np.eye(3) * 1e-18, 1.0), tick=0)
    base = wire_lengths(rig, TRUE_POSE)
    z = np.full(5, np.nan)
    z[0] = base[0] + 0.003
    assert not kf.update_lengths(z, sigma_m=0.001, gate=2.99)[0]
    x0 = kf.x.copy()
    assert not kf.update_lengths(np.full(5, np.nan), sigma_m=0.001).any()
    assert np.array_equal(kf.x, x0)
    assert kf.update_lengths(z, sigma_m=0.001, gate=3.0 + 1e-6)[0]


def test_length_monitor_disagreement_and_window(rig: RigConfig) -> None:
    # Invariant: the disagreement is zero at the start pose and + by what a drum paid out that
    # the pose does not follow; the check compares the estimate's move with the lengths' over
    # the window only (an older move is forgotten); the limit is strict.
    mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.01)
    paid = np.zeros(5)
    mon.start(TRUE_POSE, paid)
    assert mon.disagreement(TRUE_POSE, paid) == pytest.approx(np.zeros(5), abs=1e-12)
    paid[2] = 0.01
    assert mon.disagreement(TRUE_POSE, paid) == pytest.approx([0, 0, 0.01, 0, 0], abs=1e-12)
    assert mon.update(0, TRUE_POSE, paid)[0] == pytest.approx(0.0, abs=1e-12)
    moved = TRUE_POSE + np.array([0.01, 0.0, 0.0])             # the estimate moves 10 mm, no wire does
    gap, _ = mon.update(50, moved, paid)
    assert gap == pytest.approx(0.01, rel=1e-3)
    assert not mon.faulty(0.01) and mon.faulty(0.0100001)
    assert mon.update(101, moved, paid)[0] == pytest.approx(0.0, abs=1e-12)   # tick 0 is out of the window
    with pytest.raises(ValueError):
        WireLengthMonitor(rig, window_ticks=0, limit_m=0.01)


def test_length_monitor_follows_a_move_its_wires_make(rig: RigConfig) -> None:
    # Invariant: a move the wires pay out and reel in for is no gap, even with one wire (M4)
    # reeling in 40 mm of slack at the same time: the lengths' fit leaves that wire out.
    mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.01)
    mon.start(TRUE_POSE, np.zeros(5))
    mon.update(0, TRUE_POSE, np.zeros(5))
    moved = TRUE_POSE + np.array([0.02, -0.015, 0.003])
    paid = wire_lengths(rig, moved) - wire_lengths(rig, TRUE_POSE)
    paid[3] -= 0.04
    gap, left_out = mon.update(50, moved, paid)
    assert gap < 0.0005 and left_out == 3                       # linearised over 25 mm: 0.15 mm


def test_length_monitor_threshold_follows_the_median_gap_before_the_newest(rig: RigConfig) -> None:
    # Invariant: with noise_ratio the threshold is the largest of limit_m, the caller's floor and
    # noise_ratio x the median gap of the last noise_ticks before the newest (the newest, a
    # break's jump, does not raise its own threshold; gaps older than noise_ticks are forgotten;
    # the noise history outlives start(), a new move); the check stays strict.
    mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.005, noise_ratio=6.0, noise_ticks=100)
    mon.start(TRUE_POSE, np.zeros(5))
    for k, dx in enumerate([0.0, 0.002, 0.004, 0.006]):     # gaps 0, 2, 4, 6 mm (window reaches tick 0)
        mon.update(10 * k, TRUE_POSE + np.array([dx, 0.0, 0.0]), np.zeros(5))
    assert mon.noise_m == pytest.approx(0.002, rel=1e-3)     # median of 0, 2, 4 mm: not the 6 mm
    assert mon.threshold() == pytest.approx(0.012, rel=1e-3)
    assert mon.threshold(floor_m=0.02) == 0.02
    assert not mon.faulty(mon.threshold()) and mon.faulty(mon.threshold() * (1 + 1e-6))
    mon.start(TRUE_POSE, np.zeros(5))                        # a new move: the noise history stays
    mon.update(40, TRUE_POSE, np.zeros(5))
    assert mon.noise_m == pytest.approx(0.003, rel=1e-3)     # median of 0, 2, 4, 6 mm
    mon.update(200, TRUE_POSE, np.zeros(5))                  # all older than noise_ticks: forgotten
    assert mon.noise_m == 0.0 and mon.threshold() == 0.005   # limit_m, the least threshold
    quiet = WireLengthMonitor(rig, window_ticks=50, limit_m=0.01)   # noise_ratio 0: the fixed limit
    quiet.start(TRUE_POSE, np.zeros(5))
    quiet.update(0, TRUE_POSE, np.zeros(5))
    quiet.update(10, TRUE_POSE + np.array([0.05, 0.0, 0.0]), np.zeros(5))
    quiet.update(20, TRUE_POSE, np.zeros(5))
    assert quiet.threshold() == 0.01
    with pytest.raises(ValueError):
        WireLengthMonitor(rig, window_ticks=50, limit_m=0.01, noise_ratio=-1.0)


def test_length_observer_reanchors_offsets_at_its_time_constant(rig: RigConfig) -> None:
    # Invariant: a used wire's offset moves by dt / anchor_s of its gap to the estimate (all of it
    # once dt >= anchor_s); a gated-out wire's offset does not move; the start offsets make the
    # start pose's lengths exact.
    from host_tools.estimation import WireLengthObserver
    kf = PoseKalmanFilter(rig, PoseFix(TRUE_POSE.copy(), np.eye(3) * 1e-18, 1.0), tick=0)
    obs = WireLengthObserver(rig, sigma_m=0.005, anchor_s=1.0)
    paid = np.array([0.1, -0.2, 0.3, 0.0, 0.05])
    obs.start(TRUE_POSE, paid, tick=0)
    assert paid + obs.offset == pytest.approx(wire_lengths(rig, TRUE_POSE), abs=1e-12)
    drifted = paid + np.array([0.002, 0.0, 0.0, 0.05, 0.0])      # M1 drifts 2 mm, M4 goes 50 mm slack
    off0 = obs.offset.copy()
    kf.predict(50)                                                # 0.5 s: half the time constant
    kf.p = np.eye(6) * 1e-18                                      # a filter that trusts itself: the offsets do the work
    used = obs.observe(kf, drifted)
    assert list(used) == [True, True, True, False, True]
    assert obs.offset[0] - off0[0] == pytest.approx(-0.001, abs=1e-6)
    assert obs.offset[3] == off0[3]
    kf.predict(250)
    kf.p = np.eye(6) * 1e-18                                      # a filter that trusts itself: the offsets do the work
    obs.observe(kf, drifted)                                      # 2 s >= anchor_s: all of the gap
    assert (drifted + obs.offset)[0] == pytest.approx(wire_lengths(rig, kf.x[:3])[0], abs=1e-6)
    with pytest.raises(ValueError):
        WireLengthObserver(rig, sigma_m=0.0, anchor_s=1.0)
