"""Current sensors with the ESP32 ADC's nonlinearity and noise, and the IMUs."""
from __future__ import annotations

import math

import numpy as np

from hil.tests._plant_helpers import OFF, params, plant, run
from hil.plant import Plant


def test_adc_has_the_esp32_dead_zone_and_top_compression():
    # Invariant: the raw counts are NOT the ideal line: ~0 near 0 V, linear in the middle,
    # compressed towards 3.3 V (what the firmware's loop-back table must correct).
    pl = plant(seed=1)
    cs = pl.current_sensors
    v = np.linspace(0.0, 3.3, 331)
    counts = cs.adc_counts_from_volts(np.tile(v[:, None], (1, 5)))
    assert np.all(np.diff(counts, axis=0) >= 0.0), "transfer must be monotonic"
    assert np.all(counts[v < 0.04] < 10.0)
    slope = np.gradient(counts[:, 0], v)
    mid = slope[(v > 1.0) & (v < 2.3)].mean()
    assert slope[np.argmin(abs(v - 3.05))] < 0.5 * mid
    assert np.all(counts[v >= 3.2] == 4095.0), "the ESP32 ADC saturates below 3.3 V"
    ideal = 4095.0 * v / 3.3
    assert np.max(np.abs(counts[:, 0] - ideal)) > 100.0


def test_zero_current_reads_near_half_scale_and_noise_has_its_rms():
    # Invariant: zero amps reads about half scale (Hall zero at half supply, plus the ADC's offset),
    # with Gaussian noise of the configured rms: the firmware's filter has something to do.
    pl = Plant(params(seed=1, adc_noise_counts=4.0))
    samples = np.array([pl.current_sensors.read(np.zeros(5)) for _ in range(2000)], dtype=float)
    assert np.all(np.abs(samples.mean(axis=0) - 2048.0) < 250.0)
    assert np.all(np.abs(samples.std(axis=0) - 4.0) < 0.5)


def test_positive_current_reads_above_zero_point():
    # Invariant: reel-in current (+) reads above the zero point at ~40 mV/A (sign convention
    # shared with lib/current_sensor).
    pl = Plant(params(seed=1, adc_noise_counts=0.0))
    zero = pl.current_sensors.read(np.zeros(5)).astype(float)
    plus = pl.current_sensors.read(np.full(5, 10.0)).astype(float)
    per_amp = (plus - zero) / 10.0
    sec = pl.params.plant
    expected = 4095.0 * 0.040 / (sec.adc_knee_high_v - sec.adc_knee_low_v)   # the linear middle's slope
    assert np.all(np.abs(per_amp / expected - 1.0) < 0.1)


def test_stuck_sensor_reads_its_rail_regardless_of_current():
    # Invariant: an injected stuck sensor reports the fixed count whatever the current.
    pl = plant(seed=1)
    pl.stick_sensor(2, 4095)
    for amps in (0.0, 5.0, -5.0):
        assert pl.current_sensors.read(np.full(5, amps))[2] == 4095


def test_frame_imu_sees_gravity_and_its_rotation():
    # Invariant: the centre IMU at rest reads 1 g and theta = atan2(a_x, a_y) within the
    # mounting error + bias (wire_angle.h convention).
    pl = Plant(params(seed=6, imu_noise_g=0.0), start_pose=(1.675, 2.2, math.radians(3.0)))
    run(pl, OFF, OFF, 10)
    _, acc = pl.sense()
    a = acc[2].astype(float)
    assert abs(np.linalg.norm(a) - 1.0) < 0.02
    theta = math.atan2(a[0], a[1])
    assert abs(theta - pl.origin()[2]) < math.radians(1.0 + 0.6)


def test_wire_imu_gives_the_wire_angle_up_to_the_mounting_error():
    # Invariant: a wire IMU's x axis lies along its 3-D wire (frame -> anchor): with zero mismatch
    # its x reading is exactly the wire's vertical component and the in-plane angle
    # atan2(a_x, a_y) is the wire's angle up to its small out-of-plane tilt; with the declared
    # mismatch the angle is off by at most the 1 deg mounting error plus bias.
    for scale, tol_deg in ((0.0, 0.2), (1.0, 1.7)):
        pl = Plant(params(seed=6, scale=scale, imu_noise_g=0.0, imu_bias_g=0.0 if scale == 0 else 0.004))
        _, u, _ = pl.wire_geometry()
        _, acc = pl.sense()
        for imu, wire in ((0, 0), (1, 2)):
            a = acc[imu].astype(float)
            if scale == 0.0:
                assert abs(a[0] - u[wire, 1]) < 1e-6
                assert abs(np.linalg.norm(a) - 1.0) < 1e-6
            true = math.atan2(u[wire, 1], u[wire, 0])
            assert abs(math.degrees(math.atan2(a[0], a[1]) - true)) < tol_deg


def test_sensors_reproducible_from_seed():
    # Invariant: the same seed gives the same sensor stream; another seed another stream.
    def stream(seed: int) -> np.ndarray:
        pl = plant(seed=seed)
        out = []
        for _ in range(20):
            pl.advance(OFF, OFF)
            raw, acc = pl.sense()
            out.append(np.concatenate([raw.astype(float), acc.ravel()]))
        return np.array(out)
    np.testing.assert_array_equal(stream(9), stream(9))
    assert not np.array_equal(stream(9), stream(10))
