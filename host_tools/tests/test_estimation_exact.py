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
    WireLengthMonitor(rig, window_ticks=1, limit_m=1e-9, noise_ratio=0.0, noise_ticks=1)
    refused = r"^window_ticks and noise_ticks must be >= 1, limit_m > 0 and noise_ratio >= 0, got "
    with pytest.raises(ValueError, match=refused + r"5, 500, 0\.0, 0\.0$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=0.0)
    with pytest.raises(ValueError, match=refused + r"5, 500, nan, 0\.0$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=float("nan"))
    with pytest.raises(ValueError, match=refused + r"0, 500, 0\.01, 0\.0$"):
        WireLengthMonitor(rig, window_ticks=0, limit_m=0.01)
    with pytest.raises(ValueError, match=refused + r"5, 0, 0\.01, 1\.0$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=0.01, noise_ratio=1.0, noise_ticks=0)
    with pytest.raises(ValueError, match=refused + r"5, 500, 0\.01, -1e-09$"):
        WireLengthMonitor(rig, window_ticks=5, limit_m=0.01, noise_ratio=-1e-9)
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


def _fd_jacobian(rig: RigConfig, pose: np.ndarray) -> np.ndarray:
    """(5, 3) d(wire length)/d(pose) by central differences (accurate to ~1e-9 relative)."""
    from host_tools.kinematics import wire_lengths
    h = 1e-5
    return np.column_stack([(wire_lengths(rig, pose + h * e) - wire_lengths(rig, pose - h * e)) / (2 * h)
                            for e in np.eye(3)])


def test_length_update_is_the_kalman_correction_of_the_wire_lengths(rig: RigConfig) -> None:
    # Invariant: wire lengths correct the pose as a Kalman update with H the lengths' Jacobian and R =
    # sigma^2 I: x += P H^T (H P H^T + R)^-1 innovation, P = (I - K H) P (I - K H)^T + K R K^T (Joseph),
    # exactly symmetric; checked against the textbook formulas (to 1e-5, the finite-difference Jacobian).
    from host_tools.kinematics import wire_lengths
    p0 = np.diag([4e-6, 9e-6, 1e-6])
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), p0, 1.0), tick=0)
    kf.p[3:, 3:] = np.eye(3) * 1e-4
    sigma = 0.002
    z = wire_lengths(rig, POSE + np.array([0.001, -0.0005, 0.0005]))
    z[[1, 4]] = np.nan
    used = kf.update_lengths(z, sigma)
    assert list(used) == [True, False, True, True, False]
    h = np.zeros((3, 6))
    h[:, :3] = _fd_jacobian(rig, POSE)[used]
    p = np.zeros((6, 6))
    p[:3, :3], p[3:, 3:] = p0, np.eye(3) * 1e-4
    r = np.eye(3) * sigma ** 2
    k = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)
    x = np.concatenate([POSE, np.zeros(3)]) + k @ (z[used] - wire_lengths(rig, POSE)[used])
    a = np.eye(6) - k @ h
    assert kf.x == pytest.approx(x, rel=1e-5, abs=1e-10)
    assert kf.p == pytest.approx(a @ p @ a.T + k @ r @ k.T, rel=1e-5, abs=1e-14)
    assert np.array_equal(kf.p, kf.p.T)


def test_length_gate_is_inclusive_at_exactly_gate_sigmas(rig: RigConfig) -> None:
    # Invariant: with no pose uncertainty a wire's gate is gate * sigma_m: an innovation of exactly that is
    # used, the next float below the gate leaves it out.
    from host_tools.kinematics import wire_lengths
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.zeros((3, 3)), 1.0), tick=0)
    sigma = 0.001
    z = np.full(5, np.nan)
    z[0] = wire_lengths(rig, POSE)[0] + 0.003
    innov = z[0] - wire_lengths(rig, POSE)[0]
    gate = innov / np.sqrt(sigma ** 2)
    for _ in range(8):
        if gate * np.sqrt(sigma ** 2) == abs(innov):
            break
        gate = np.nextafter(gate, np.inf if gate * np.sqrt(sigma ** 2) < abs(innov) else 0.0)
    assert gate * np.sqrt(sigma ** 2) == abs(innov)                    # the premise
    assert kf.update_lengths(z, sigma, gate=float(gate))[0]
    assert not kf.update_lengths(z, sigma, gate=float(np.nextafter(gate, 0.0)))[0]


def test_length_monitor_offsets_and_window_start_with_wire_already_paid_out(rig: RigConfig) -> None:
    # Invariant: the monitor works from any paid-out count: started with wire already out, the
    # disagreement there is 0; the window's move is the change since its oldest sample, not the count
    # itself; before start() the disagreement is refused ("call start() first"), while the window check
    # needs no offsets.
    from host_tools.estimation import WireLengthMonitor
    from host_tools.kinematics import wire_lengths
    mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.01)
    with pytest.raises(AssertionError, match="^call start\\(\\) first$"):
        mon.disagreement(POSE, np.zeros(5))
    paid0 = np.array([0.3, -0.2, 0.5, 1.0, -0.4])
    assert mon.update(0, POSE, paid0)[0] == pytest.approx(0.0, abs=1e-12)     # no start() needed
    mon.start(POSE, paid0)
    assert mon.disagreement(POSE, paid0) == pytest.approx(np.zeros(5), abs=1e-12)
    mon.update(0, POSE, paid0)
    moved = POSE + np.array([0.01, -0.005, 0.0])
    paid = paid0 + wire_lengths(rig, moved) - wire_lengths(rig, POSE)
    gap, _ = mon.update(20, moved, paid)
    assert gap < 0.0005                                  # the wires paid out for the move: no gap


def test_lengths_fit_leaves_out_the_inconsistent_wire_and_keeps_the_first_of_equal_fits(rig: RigConfig) -> None:
    # Invariant: the wire left out is the one whose change the other four cannot explain (here M3, 10 mm
    # of slack reeled in during a 3 mm move); when every fit is equally good (nothing changed) it is the
    # first wire.
    from host_tools.estimation import lengths_pose_change
    from host_tools.kinematics import wire_lengths
    moved = POSE + np.array([0.003, 0.002, 0.0])
    dl = wire_lengths(rig, moved) - wire_lengths(rig, POSE)
    dl[2] -= 0.010
    dp, left_out = lengths_pose_change(rig, POSE, dl)
    assert left_out == 2 and dp[:2] == pytest.approx([0.003, 0.002], abs=5e-5)
    assert lengths_pose_change(rig, POSE, np.zeros(5))[1] == 0


def test_observer_reanchors_at_its_own_time_constant_and_needs_start(rig: RigConfig) -> None:
    # Invariant: over dt a used wire's offset moves by dt / anchor_s of its gap (a quarter after 0.5 s
    # with anchor_s = 2 s); before start() observing is refused ("call start() first").
    from host_tools.estimation import WireLengthObserver
    from host_tools.kinematics import wire_lengths
    kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * 1e-18, 1.0), tick=0)
    obs = WireLengthObserver(rig, sigma_m=0.005, anchor_s=2.0)
    with pytest.raises(AssertionError, match="^call start\\(\\) first$"):
        obs.observe(kf, np.zeros(5))
    paid = np.array([0.1, -0.2, 0.3, 0.0, 0.05])
    obs.start(POSE, paid, tick=0)
    off0 = obs.offset.copy()
    kf.predict(50)
    kf.p = np.eye(6) * 1e-18
    obs.observe(kf, paid + np.array([0.002, 0.0, 0.0, 0.0, 0.0]))
    gap = wire_lengths(rig, kf.x[:3])[0] - (paid[0] + 0.002 + off0[0])
    assert obs.offset[0] - off0[0] == pytest.approx(0.25 * gap, rel=1e-6)


def test_length_monitor_takes_float32_samples_at_their_value(rig: RigConfig) -> None:
    # Invariant: poses and counts given as float32 are taken at their exact values (the window's changes
    # are computed in float64): the gap equals the one from the same values given as float64.
    from host_tools.estimation import WireLengthMonitor
    p0, p1 = np.array([0.1, 2.0, 0.0], np.float32), np.array([3.3, 2.0, 0.0], np.float32)
    c0, c1 = np.full(5, 0.1, np.float32), np.array([3.3, 1.7, 0.9, 2.5, 0.3], np.float32)
    gaps = []
    for cast in (lambda a: a, lambda a: a.astype(np.float64)):
        mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.01)
        mon.update(0, cast(p0), cast(c0))
        gaps.append(mon.update(1, cast(p1), cast(c1)))
    assert gaps[0] == gaps[1]


def test_two_wire_refusals_say_what_is_wrong_in_full(rig: RigConfig) -> None:
    # Invariant: each two-wire refusal is one exact line: the missing rotation, parallel wires (with both
    # angles) and angles that cross behind an anchor (naming both wires).
    th = wire_plane_angles(rig, POSE)
    from host_tools.estimation import DegenerateGeometryError
    with pytest.raises(DegenerateGeometryError) as e:
        two_wire_intersection(rig, th, float("nan"))
    assert str(e.value) == "two-wire intersection needs the frame rotation (frame IMU)"
    par = th.copy()
    par[2] = par[0] + np.pi
    with pytest.raises(DegenerateGeometryError) as e:
        two_wire_intersection(rig, par, 0.0)
    assert str(e.value) == (f"wires M1 and M3 are within 2 deg of parallel ({np.degrees(par[0]):.2f} vs"
                            f" {np.degrees(par[2]):.2f} deg): their crossing point is undetermined")
    behind = th.copy()
    behind[0], behind[2] = th[0] + np.pi - 0.3, th[2] + np.pi + 0.3
    with pytest.raises(DegenerateGeometryError) as e:
        two_wire_intersection(rig, behind, 0.0)
    assert str(e.value) == "wire angles of M1 and M3 cross behind an anchor: inconsistent measurements"


def test_too_few_measurements_counts_the_rotation_in_the_refusal(rig: RigConfig) -> None:
    # Invariant: the refusal says how many wire angles there were and whether the rotation was one of them.
    th = np.full(5, np.nan)
    th[0] = wire_plane_angles(rig, POSE)[0]
    from host_tools.estimation import DegenerateGeometryError
    with pytest.raises(DegenerateGeometryError) as e:
        least_squares_pose(rig, th, POSE[2])
    assert str(e.value) == "1 wire angle(s) and the rotation cannot fix 3 unknowns"


def test_prediction_takes_a_float32_acceleration_at_its_value(rig: RigConfig) -> None:
    # Invariant: a float32 commanded acceleration is converted to float64 before it meets dt, so the
    # state is bit for bit the one predicted from the same values given as float64 (under NumPy 2's
    # promotion rules a Python-float dt times a float32 array would be rounded in float32).
    a32 = np.array([0.1, 0.2, 0.3], np.float32)
    states = []
    for a in (a32, a32.astype(np.float64)):
        kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.eye(3) * 1e-4, 1.0), 0)
        kf.predict(3, a)
        states.append(kf.x)
    assert np.array_equal(states[0], states[1])


def test_float32_wire_angles_are_taken_at_their_value(rig: RigConfig) -> None:
    # Invariant: wire angles given as float32 are converted to float64 before any arithmetic (the crossing's
    # cos and sin would otherwise be rounded in float32, ~1e-7 m off): the crossing and the fit are bit for
    # bit the ones from the same values given as float64.
    th32 = wire_plane_angles(rig, POSE).astype(np.float32)
    th64 = th32.astype(np.float64)
    assert np.array_equal(two_wire_intersection(rig, th32, POSE[2]), two_wire_intersection(rig, th64, POSE[2]))
    f32, f64 = least_squares_pose(rig, th32, POSE[2]), least_squares_pose(rig, th64, POSE[2])
    assert np.array_equal(f32.pose, f64.pose) and np.array_equal(f32.covariance, f64.covariance)


@pytest.mark.parametrize("pose", [POSE, np.array([0.4, 3.5, -0.2]), np.array([2.9, 0.5, 0.3])])
def test_wire_angle_model_is_gravity_read_in_the_wire_imus_frame(rig: RigConfig, pose: np.ndarray) -> None:
    # Invariant: the model is what lib/wire_angle reads: body x along the 3-D wire (towards the anchor), body z
    # the wall normal made orthogonal to it, y = z x x, and theta = atan2(a_x, a_y) of the at-rest reading
    # a = +y_wall (1 g up). Built here from cross products, independently of the closed form; the standoff
    # (u_z ~ -0.01 .. -0.08 on this rig) makes the out-of-plane terms count well above the 1e-12 tolerance.
    from host_tools.kinematics import wire_directions
    up, normal = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    expect = []
    for ex in wire_directions(rig, pose):
        ez = normal - (normal @ ex) * ex
        ez /= np.linalg.norm(ez)
        ey = np.cross(ez, ex)
        expect.append(np.arctan2(up @ ex, up @ ey))
    assert wire_plane_angles(rig, pose) == pytest.approx(expect, abs=1e-12)
    assert wire_plane_angles(rig, np.stack([pose, POSE]))[0] == pytest.approx(expect, abs=1e-12)


def test_a_fit_without_a_crossing_starts_at_the_wall_centre(rig: RigConfig) -> None:
    # Invariant: with no initial pose and no two-wire crossing to start from, Gauss-Newton starts at the wall
    # centre, at the measured rotation if there is one (else 0): the fit is bit for bit the one given that
    # start explicitly. No rotation (the crossing needs one), and a missing first wire IMU angle (M1), each
    # leave the crossing out.
    pose = np.array([0.9, 3.1, 0.08])
    th = wire_plane_angles(rig, pose)
    centre = np.array([rig.wall.width_m / 2, rig.wall.height_m / 2, 0.0])
    no_m1 = np.where(np.arange(5) == 0, np.nan, th)
    for angles, rot, start_rot in ((th, float("nan"), 0.0), (no_m1, pose[2], pose[2])):
        start = centre + np.array([0.0, 0.0, start_rot])
        default, given = least_squares_pose(rig, angles, rot), least_squares_pose(rig, angles, rot, initial=start)
        assert np.array_equal(default.pose, given.pose) and np.array_equal(default.covariance, given.covariance)
        assert default.pose == pytest.approx(pose, abs=1e-9)


def test_a_fit_is_refused_where_its_wires_are_parallel_at_the_pose(rig: RigConfig) -> None:
    # Invariant: three measurements that leave a direction of the pose free are refused with one exact line,
    # not answered: at rotation 0 M1's and M2's attachments are at one height, so with the frame up there
    # both wires are horizontal and neither angle (0 and pi) changes when the frame moves sideways.
    from host_tools.estimation import DegenerateGeometryError
    from host_tools.kinematics import rotated_attachments
    pose = np.array([1.0, rig.anchors[0, 1] - rotated_attachments(rig, np.array([0.0, 0.0, 0.0]))[0, 1], 0.0])
    th = np.where(np.arange(5) < 2, wire_plane_angles(rig, pose), np.nan)
    with pytest.raises(DegenerateGeometryError) as e:
        least_squares_pose(rig, th, 0.0, initial=pose)
    assert str(e.value) == ("wire angles and rotation do not determine the pose"
                            " (near-parallel wires at this position)")


def test_a_fit_takes_at_most_30_gauss_newton_steps(rig: RigConfig, monkeypatch: pytest.MonkeyPatch) -> None:
    # Invariant: a fix's work is bounded (it runs in the control loop): angles that no pose explains (every
    # wire 0.2 rad off, no rotation) never converge, and the fit stops after exactly 30 steps (each step
    # evaluates the model at the point and 3 offsets, 4 poses) and says so (its last step is 0.63: it
    # returned that iterate as a fix before); consistent angles converge in a few.
    import host_tools.estimation as estimation
    steps = []
    model = estimation.wire_plane_angles

    def counted(r: RigConfig, poses: np.ndarray) -> np.ndarray:
        steps.append(len(poses) == 4)
        return model(r, poses)
    monkeypatch.setattr(estimation, "wire_plane_angles", counted)
    th = model(rig, POSE)
    with pytest.raises(estimation.UnsettledFitError):
        least_squares_pose(rig, th + 0.2)
    assert sum(steps) == 30 and len(steps) == 30          # no convergence: no final evaluation
    steps.clear()
    assert least_squares_pose(rig, th).pose == pytest.approx(POSE, abs=1e-9)
    assert sum(steps) <= 10 and len(steps) == sum(steps) + 1


@pytest.mark.parametrize("slack", range(5))
def test_lengths_fit_leaves_out_the_inconsistent_wire_whatever_its_share_of_the_move(rig: RigConfig,
                                                                                     slack: int) -> None:
    # Invariant: the wire left out is the one the other four's fit cannot explain, judged by the fit's
    # residual (fitted minus measured changes), not by how much each wire changed: in a 36 mm move (wire
    # changes 2-35 mm) 5 mm of slack reeled in on any one wire, the smallest changes included, is found.
    from host_tools.estimation import lengths_pose_change
    from host_tools.kinematics import wire_lengths
    moved = POSE + np.array([0.03, 0.02, 0.0])
    dl = wire_lengths(rig, moved) - wire_lengths(rig, POSE)
    dl[slack] -= 0.005
    dp, left_out = lengths_pose_change(rig, POSE, dl)
    assert left_out == slack and dp[:2] == pytest.approx([0.03, 0.02], abs=5e-4)


def test_a_crossing_at_an_anchor_is_refused(rig: RigConfig) -> None:
    # Invariant: each wire's crossing must lie a positive distance from its anchor along the wire (s > 0):
    # s = 0 exactly is refused as s < 0 is. At rotation 0 M1's and M2's attachments are at one height and
    # their anchors too, so a horizontal M2 (angle 0) runs through the point where M1's attachment is on its
    # anchor: it crosses M1 (straight up) there, and the solve gives s_M1 = 0.0.
    from host_tools.estimation import DegenerateGeometryError
    th = np.full(5, np.nan)
    th[0], th[1] = np.pi / 2, 0.0
    with pytest.raises(DegenerateGeometryError, match="^wire angles of M1 and M2 cross behind an anchor"):
        two_wire_intersection(rig, th, 0.0, wires=("M1", "M2"))
    th[1] = 0.05                                               # M2 rising to its anchor: the frame below the top
    assert two_wire_intersection(rig, th, 0.0, wires=("M1", "M2"))[1] < rig.anchors[0, 1]


def test_length_update_gates_at_3_sigma_by_default(rig: RigConfig) -> None:
    # Invariant: without a gate argument a wire is used up to 3 standard deviations of innovation (here,
    # with no pose uncertainty, 3 sigma_m) and left out beyond: 2.99 sigma used, 3.01 sigma not.
    from host_tools.kinematics import wire_lengths
    sigma = 0.001
    for k, expect in ((2.99, True), (3.01, False)):
        kf = PoseKalmanFilter(rig, PoseFix(POSE.copy(), np.zeros((3, 3)), 1.0), tick=0)
        z = np.full(5, np.nan)
        z[0] = wire_lengths(rig, POSE)[0] + k * sigma
        assert kf.update_lengths(z, sigma)[0] == expect


def test_length_monitor_threshold_is_the_limit_before_any_gap(rig: RigConfig) -> None:
    # Invariant: a new monitor has seen no gap, so its noise is 0 and its threshold is the largest of limit_m
    # and the floor, whatever noise_ratio is.
    from host_tools.estimation import WireLengthMonitor
    mon = WireLengthMonitor(rig, window_ticks=50, limit_m=0.005, noise_ratio=6.0, noise_ticks=100)
    assert mon.noise_m == 0.0 and mon.threshold() == 0.005 and mon.threshold(floor_m=0.008) == 0.008
    assert not mon.faulty(0.005) and mon.faulty(0.0051)


def test_length_monitor_noise_is_the_median_of_exactly_the_last_noise_ticks(rig: RigConfig) -> None:
    # Invariant: at tick t the noise is the median gap of ticks t - noise_ticks .. t - 1 (noise_ticks of them,
    # the oldest inclusive); older gaps are forgotten by their tick (not by their size). With the lengths
    # unchanged each gap is exactly the estimate's x offset from the first pose: gaps 1, 2, ... 8 mm at ticks
    # 101 .. 108, noise_ticks 3.
    from host_tools.estimation import WireLengthMonitor
    mon = WireLengthMonitor(rig, window_ticks=1000, limit_m=0.001, noise_ratio=1.0, noise_ticks=3)
    mon.update(100, POSE, np.zeros(5))
    seen = []
    for k in range(1, 9):
        gap, _ = mon.update(100 + k, POSE + np.array([0.001 * k, 0.0, 0.0]), np.zeros(5))
        assert gap == pytest.approx(0.001 * k, abs=1e-12)
        seen.append(mon.noise_m)
    # tick 101: [0] (tick 100), 102: [0, 1], 103: [0, 1, 2], from 104 the three before: [k-3, k-2, k-1]
    assert seen == pytest.approx([0.0, 0.0005, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006], abs=1e-12)


@pytest.mark.parametrize("last_step, settled", [(1e-3, False), (2e-6, False), (5e-7, True)])
def test_a_fit_that_has_not_settled_is_no_fix(rig: RigConfig, monkeypatch: pytest.MonkeyPatch,
                                              last_step: float, settled: bool) -> None:
    # Invariant: where the step budget runs out, the last iterate is passed on only if its step was
    # below a micrometre (settled: the Jacobian's noise alone keeps it from 1e-9); otherwise the fit
    # raises UnsettledFitError with one line (the loop keeps predicting), never a pose it did not find.
    import host_tools.estimation as estimation
    steps = iter([np.array([(-1) ** k * 0.01, 0.0, 0.0]) for k in range(29)] + [np.array([0.0, last_step, 0.0])])
    monkeypatch.setattr(estimation.np.linalg, "solve", lambda a, b: next(steps))
    th = wire_plane_angles(rig, POSE)
    if settled:
        assert least_squares_pose(rig, th, POSE[2], initial=POSE).pose[1] == pytest.approx(POSE[1] + last_step)
    else:
        with pytest.raises(estimation.UnsettledFitError) as e:
            least_squares_pose(rig, th, POSE[2], initial=POSE)
        assert str(e.value) == (f"the pose fit had not settled after 30 Gauss-Newton steps (last step {last_step:.2g}"
                                " m or rad): the angles fit no pose")
        assert isinstance(e.value, estimation.DegenerateGeometryError)
