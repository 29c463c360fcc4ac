"""Sensor models of the virtual rig: Hall current sensors read by the ESP32 ADC, and IMUs.

Deliberately written apart from lib/current_sensor and lib/wire_angle (the
firmware's inverse models): the duplicates check may point at the shared
physics; that duplication is intended, so a modelling error on one side shows
up as error instead of cancelling out.
"""
from __future__ import annotations


import numpy as np

from hil.plant._kernel import (adc_read, adc_transfer, frame_sensor_axes, imu_read, softplus1,  # noqa: F401
                               wire_sensor_axes)
from hil.plant.params import GRAVITY_M_S2, PlantParams


class _NormalBlocks:
    """Standard normal draws of a generator, taken in blocks (one numpy call per 1024 reads, not one
    per read). The stream is the one single draws give: normal(0, s, n) is s x standard_normal(n)."""

    def __init__(self, rng: np.random.Generator, width: int, block: int = 1024) -> None:
        self.rng, self.width, self.block = rng, width, block
        self._buf = np.empty((0, width))
        self._next = 0

    def take(self) -> np.ndarray:
        if self._next >= len(self._buf):
            self._buf = self.rng.standard_normal((self.block, self.width))
            self._next = 0
        self._next += 1
        return self._buf[self._next - 1]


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
            self._scale[ch] = self._full / (self._w_lo * softplus1((v_top - self._v_lo[ch]) / self._w_lo)
                                            - self._w_hi * softplus1(2.0))
        self._scale_arr = np.array(self._scale)
        self._noise = _NormalBlocks(rng, 5)

    def _counts(self, v: float, ch: int) -> float:
        """Noise-free ADC transfer of channel ch for a pin voltage v (V), float counts."""
        return float(adc_transfer(v, self._v_lo[ch], self._v_hi[ch], self._w_lo, self._w_hi, self._scale[ch],
                                  self._full))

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

    def read(self, current_a: "list[float] | np.ndarray") -> np.ndarray:
        """Raw 12-bit counts (uint16, (5,)) the firmware's ADC reads for these currents (A)."""
        draws = self._noise.take() if self.noise_counts > 0.0 else _NO_DRAWS
        stuck = np.array([self.stuck.get(ch, -1) for ch in range(5)]) if self.stuck else _NOT_STUCK
        raw = np.empty(5, dtype=np.uint16)
        adc_read(np.asarray(current_a, dtype=np.float64), self.noise_counts, draws, self._v_lo, self._v_hi,
                 self._w_lo, self._w_hi, self._scale_arr, self._full, self._offset, self._v_per_a,
                 self._supply, stuck, raw)
        return raw


_NOT_STUCK = np.full(5, -1, dtype=np.int64)
_NO_DRAWS = np.zeros(9)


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
        self._draws = _NormalBlocks(rng, 9)

    def read(self, frame: np.ndarray, geo: np.ndarray, wires: tuple[int, int], accel_sum: np.ndarray,
             tick_s: float) -> np.ndarray:
        """Accelerometer vectors (3, 3) in g for the plant's frame state and the tick's velocity change
        (hil/plant/_kernel.py's layouts; IMUs on `wires` and at the frame centre)."""
        draws = self._draws.take() if self._noise > 0.0 else _NO_DRAWS
        out = np.empty((3, 3), dtype=np.float32)
        imu_read(frame, geo, wires[0], wires[1], accel_sum, tick_s, self._mount, self._bias, self._noise,
                 draws, GRAVITY_M_S2, out)
        return out
