"""Sensor models of the virtual rig: Hall current sensors read by the ESP32 ADC, and IMUs.

Deliberately written apart from lib/current_sensor and lib/wire_angle (the
firmware's inverse models): the duplicates check may point at the shared
physics; that duplication is intended, so a modelling error on one side shows
up as error instead of cancelling out.
"""
from __future__ import annotations

import math

import numpy as np

from hil.plant.params import GRAVITY_M_S2, PlantParams


def _softplus1(x: float) -> float:
    """log(1 + e^x) without overflow."""
    return x + math.log1p(math.exp(-x)) if x > 0.0 else math.log1p(math.exp(x))


class CurrentSensors:
    """Five bidirectional Hall sensors (zero at half supply) into the 12-bit ESP32 ADC.

    The ADC transfer is the ESP32's well-known shape at 11 dB attenuation:
    a dead zone near 0 V, a linear middle and a compression into saturation
    (4095) around 3.1 V, modelled as a smooth double knee
    V_eff = w_lo*sp((V-v_lo)/w_lo) - w_hi*sp((V-v_hi)/w_hi), scaled to full at v_hi + 2 w_hi,
    with per-channel knee positions (seeded), Gaussian noise and quantisation.
    """

    def __init__(self, params: PlantParams, rng: np.random.Generator) -> None:
        told, section, truth = params.told, params.plant, params.truth
        self.rng = rng
        self._v_per_a = told.sensor_v_per_a
        self._supply = told.sensor_supply_v
        self._full = float((1 << told.adc_bits) - 1)
        self._v_lo = truth.adc_knee_low_v
        self._v_hi = truth.adc_knee_high_v
        self._w_lo = section.adc_knee_low_width_v
        self._w_hi = section.adc_knee_high_width_v
        self._offset = truth.sensor_offset_v
        self.noise_counts = section.adc_noise_counts
        self.stuck: dict[int, int] = {}   # channel -> raw count it is stuck at (fault injection)
        # Per channel: counts per volt of V_eff, so full scale falls two widths above the upper knee.
        self._scale = [1.0] * 5
        for ch in range(5):
            v_top = self._v_hi[ch] + 2.0 * self._w_hi
            self._scale[ch] = self._full / (self._w_lo * _softplus1((v_top - self._v_lo[ch]) / self._w_lo)
                                            - self._w_hi * _softplus1(2.0))

    def _counts(self, v: float, ch: int) -> float:
        """Noise-free ADC transfer of channel ch for a pin voltage v (V), float counts."""
        v_lo, v_hi, w_lo, w_hi = self._v_lo[ch], self._v_hi[ch], self._w_lo, self._w_hi
        c = self._scale[ch] * (w_lo * _softplus1((v - v_lo) / w_lo) - w_hi * _softplus1((v - v_hi) / w_hi))
        return 0.0 if c < 0.0 else (self._full if c > self._full else c)

    def adc_counts_from_volts(self, volts: np.ndarray, channel: int | None = None) -> np.ndarray:
        """Noise-free ADC transfer (float counts) for pin voltages (V).

        channel None: volts has the five channels last, shape (5,) or (n, 5);
        otherwise any shape, through that one channel's curve. Full scale is
        reached two knee widths above the upper knee and held (saturation).
        """
        v = np.asarray(volts, dtype=float)
        ch = np.broadcast_to(np.arange(5), v.shape) if channel is None else np.full(v.shape, channel)
        return np.vectorize(self._counts, otypes=[float])(v, ch)

    def pin_volts(self, current_a: float, ch: int) -> float:
        """Hall sensor output (V) for a motor current (A, + = reel in), clipped at its rails."""
        v = 0.5 * self._supply + self._offset[ch] + self._v_per_a * current_a
        return 0.0 if v < 0.0 else (self._supply if v > self._supply else v)

    def read(self, current_a: list[float]) -> np.ndarray:
        """Raw 12-bit counts (uint16, (5,)) the firmware's ADC reads for these currents (A)."""
        noise = self.rng.normal(0.0, self.noise_counts, 5) if self.noise_counts > 0.0 else np.zeros(5)
        raw = np.empty(5, dtype=np.uint16)
        for ch in range(5):
            c = round(self._counts(self.pin_volts(float(current_a[ch]), ch), ch) + float(noise[ch]))
            raw[ch] = self.stuck.get(ch, 0 if c < 0 else (int(self._full) if c > self._full else c))
        return raw


def wire_sensor_axes(dx: float, dy: float, dz: float) -> list[list[float]]:
    """Nominal axes (rows x, y, z, wall frame) of an IMU riding on a wire along (dx, dy, dz).

    x along the wire towards its anchor; z the wall normal made orthogonal to
    x (out of the wall); y = z cross x completes the right-handed frame.
    """
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    x0, x1, x2 = dx / n, dy / n, dz / n
    zn = math.sqrt(1.0 - x2 * x2)
    z0, z1, z2 = -x2 * x0 / zn, -x2 * x1 / zn, (1.0 - x2 * x2) / zn
    return [[x0, x1, x2], [z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0], [z0, z1, z2]]


def frame_sensor_axes(theta: float) -> list[list[float]]:
    """Nominal axes (rows, wall frame) of the frame-centre IMU: the frame's x, y and the wall normal."""
    c, s = math.cos(theta), math.sin(theta)
    return [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]


class Imus:
    """IMU 0 on the first named wire, IMU 1 on the second, IMU 2 at the frame centre.

    Each reads specific force (acceleration minus gravity, in g) in its own
    axes: nominal axes rotated by the seeded mounting error, plus bias and noise.
    """

    def __init__(self, params: PlantParams, rng: np.random.Generator) -> None:
        self._rng = rng
        self._mount = params.truth.imu_mount          # (3, 3, 3)
        self._bias = params.truth.imu_bias_g          # (3, 3)
        self._noise = params.plant.imu_noise_g

    def read(self, axes: np.ndarray, accel_m_s2: np.ndarray) -> np.ndarray:
        """Accelerometer vectors (3, 3) in g for nominal sensor axes (3, 3, 3) and accelerations (3, 3) m/s^2."""
        specific = (accel_m_s2 + np.array([0.0, GRAVITY_M_S2, 0.0])) / GRAVITY_M_S2   # (3, 3) wall frame
        true_axes = self._mount @ axes                                               # mounting error
        out = (true_axes @ specific[:, :, None])[:, :, 0] + self._bias
        if self._noise > 0.0:
            out = out + self._rng.normal(0.0, self._noise, out.shape)
        return out.astype(np.float32)
