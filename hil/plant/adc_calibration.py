"""The virtual rig's DAC-to-ADC loop-back sweep, and the table image the firmware loads.

On the bench the motor controller's calibration mode ramps the ESP32 DAC into
an ADC pin and stores the resulting table in NVS (docs/lib-adc_lut.md). The
virtual rig stands in for that station: it ramps 256 DAC levels through the
plant's ADC model (channel 0's curve and noise: the other channels keep their
own spread, as on a real board) and writes the image the sim program reads
with `--storage`. The fit is scipy's isotonic regression (the same least-squares
non-decreasing fit the firmware's builder uses), the format is adc_lut.h's.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np
from scipy.optimize import isotonic_regression

from hil.plant.sensors import CurrentSensors

DAC_LEVELS = 256
READS_PER_LEVEL = 16
KNOT_STEP = 32                      # raw counts between knots (ADC_LUT_STEP)
KNOTS = 4096 // KNOT_STEP + 1       # 129 (ADC_LUT_KNOTS)
UNIT_V = 1e-4                       # table unit, V (ADC_LUT_UNIT_V)
MAGIC = b"ALUT"
VERSION = 1
IMAGE_BYTES = 8 + 2 * KNOTS + 4     # 270 (ADC_LUT_IMAGE_BYTES)


def loopback_sweep(sensors: CurrentSensors, full_scale_v: float = 3.3) -> tuple[np.ndarray, np.ndarray]:
    """(DAC volts (256,), mean raw reading (256,)) of channel 0 over an 8-bit DAC ramp."""
    volts = np.linspace(0.0, full_scale_v, DAC_LEVELS)
    counts = sensors.adc_counts_from_volts(np.repeat(volts, READS_PER_LEVEL), channel=0)
    noisy = counts + sensors.noise_counts * sensors.rng.normal(size=counts.shape)
    raw = np.clip(np.rint(noisy), 0, 4095).reshape(DAC_LEVELS, READS_PER_LEVEL).mean(axis=1)
    return volts, raw


def table_knots(volts: np.ndarray, raw: np.ndarray) -> np.ndarray:
    """Knot voltages (V) at raw = 0, 32, ..., 4096 from a sweep (monotonic fit, held at the ends)."""
    fit = isotonic_regression(raw).x
    grid, first = np.unique(fit, return_index=True)        # merge equal fitted readings
    v_at = volts[first]
    return np.interp(np.arange(KNOTS) * KNOT_STEP, grid, v_at)


def table_image(knots_v: np.ndarray) -> bytes:
    """The adc_lut.h image: magic, version, knot count, knots (100 uV), CRC-32."""
    if knots_v.shape != (KNOTS,) or np.any(np.diff(knots_v) < 0) or knots_v.min() < 0 or knots_v.max() > 6.5535:
        raise ValueError("knots must be 129 non-decreasing voltages in 0..6.5535 V")
    units = np.rint(knots_v / UNIT_V).astype("<u2")
    body = MAGIC + struct.pack("<HH", VERSION, KNOTS) + units.tobytes()
    return body + struct.pack("<I", zlib.crc32(body))


def calibration_image(sensors: CurrentSensors, full_scale_v: float = 3.3) -> bytes:
    """Sweep, fit and serialise: what the calibration mode would store in NVS."""
    return table_image(table_knots(*loopback_sweep(sensors, full_scale_v)))
