"""A run of lock-step ticks of the in-process virtual rig in one compiled call.

Each tick is what VirtualRig._step_once does in Python (Plant.sense, encode_step, the
library's sim_lib_step, decode_outp, Plant.advance and the trace's entries), here with the
same numba kernels of hil/plant/_kernel.py and the firmware's own call (numba calls it through
ctypes): the same operations on the same values, so the same results bit for bit
(hil/tests/test_virtual_rig_kernel.py compares the two paths). A tick that needs Python (a
noise block used up, whose next block the generator draws; a reading encode_step refuses) is
not run here: the caller runs that one tick the Python way, which draws or raises as it always
did, and goes on.

The records' layouts are hil/sim_process.py's STEP and OUTP (little-endian); STEP_* and OUTP_*
below are element offsets into their views, checked against those structs at import.
"""
from __future__ import annotations

import struct
import sys

import numpy as np
from numba import njit

from hil.plant import _kernel as _k
from hil.sim_process import IMUS, MOTORS, OUTP, STEP

# STEP "<II5HH9f": u32 [0] magic, [1] seq; u16 [4..8] adc, [9] flags; f32 [5..13] accel.
STEP_ADC_U16, STEP_FLAGS_U16, STEP_ACCEL_F32 = 4, 9, 5
# OUTP "<III5s5sBBII": u32 [0] magic, [1] seq, [2] tick, [6] fault flags; bytes [12..16] duty,
# [17..21] dir, [22] state.
OUTP_DUTY, OUTP_DIR, OUTP_STATE, OUTP_FAULTS_U32 = 12, 17, 22, 6
ADC_MAX = 4095

# The offsets above are the structs' (a change of either layout fails here, not in a run).
_probe = STEP.pack(1, 2, *range(10, 15), 3, *[float(k) for k in range(9)])
assert (np.frombuffer(_probe, np.uint16)[STEP_ADC_U16:STEP_ADC_U16 + MOTORS].tolist() == list(range(10, 15))
        and np.frombuffer(_probe, np.uint16)[STEP_FLAGS_U16] == 3
        and np.frombuffer(_probe, np.float32)[STEP_ACCEL_F32:STEP_ACCEL_F32 + 9].tolist() == list(range(9)))
_probe = OUTP.pack(1, 2, 3, bytes(range(5)), bytes(range(5, 10)), 11, 0, 12, 0)
assert (_probe[OUTP_DUTY:OUTP_DUTY + MOTORS] == bytes(range(5)) and _probe[OUTP_DIR:OUTP_DIR + MOTORS]
        == bytes(range(5, 10)) and _probe[OUTP_STATE] == 11
        and np.frombuffer(_probe, np.uint32)[OUTP_FAULTS_U32] == 12)
del _probe
LITTLE_ENDIAN = sys.byteorder == "little"      # the records are "<": views of them need this host
assert struct.calcsize("<I") == 4 and IMUS == 3

# run_ticks' status
RAN, NEEDS_PYTHON, STEP_REFUSED, BAD_OUTP_MAGIC = 0, 1, 2, 3


@njit(cache=True)
def run_ticks(n, step_fn, rec, outp, seq0, step_magic, outp_magic,  # type: ignore[no-untyped-def]
              frame, wires, accel_sum, geo, winch, short_r, broken, volts, volt_per_step, duty_max, consts,
              substeps, imax, any_short,
              noise_counts, cur_draws, cur_next, v_lo, v_hi, w_lo, w_hi, scale, full, offset, v_per_a, supply,
              stuck,
              wire_a, wire_b, tick_s, mount, bias, imu_noise, imu_draws, imu_next, g,
              t_seq, t_tick, t_frame, t_tension, t_duty, t_dir, t_state, t_faults):
    """Runs up to n ticks; returns (ticks run, status, next current-noise row, next IMU-noise row).
    status RAN: all n; NEEDS_PYTHON: the next tick is the caller's; STEP_REFUSED / BAD_OUTP_MAGIC:
    the last tick's call failed (its sensing done, nothing applied). t_*: each tick's OUTP seq and
    tick, frame[:3], true tensions, duty, dir, state, fault flags."""
    r32, r16, rf = rec.view(np.uint32), rec.view(np.uint16), rec.view(np.float32)
    o32 = outp.view(np.uint32)
    raw = np.empty(5, dtype=np.uint16)
    acc = np.empty((3, 3), dtype=np.float32)
    cur = np.empty(5)
    no_draws = np.zeros(9)
    for i in range(n):
        # Noise rows as _NormalBlocks.take gives them; a used-up block is drawn by the caller.
        if (noise_counts > 0.0 and cur_next >= cur_draws.shape[0]) or (imu_noise > 0.0
                                                                       and imu_next >= imu_draws.shape[0]):
            return i, NEEDS_PYTHON, cur_next, imu_next
        # Plant.sensed_current
        for w in range(5):
            if any_short and short_r[w] > 0.0:
                cur[w] = np.minimum(np.maximum(volts[w] / short_r[w], -imax), imax)
            else:
                cur[w] = wires[_k.I, w]
        _k.adc_read(cur, noise_counts, cur_draws[cur_next] if noise_counts > 0.0 else no_draws, v_lo, v_hi, w_lo,
                    w_hi, scale, full, offset, v_per_a, supply, stuck, raw)
        _k.imu_read(frame, geo, wire_a, wire_b, accel_sum, tick_s, mount, bias, imu_noise,
                    imu_draws[imu_next] if imu_noise > 0.0 else no_draws, g, acc)
        # encode_step's checks: a reading it refuses is the caller's (it raises there)
        total = 0.0
        for k in range(3):
            for j in range(3):
                total += float(acc[k, j])
        bad = not np.isfinite(total)
        for ch in range(5):
            bad = bad or raw[ch] > ADC_MAX
        if bad:
            return i, NEEDS_PYTHON, cur_next, imu_next
        if noise_counts > 0.0:
            cur_next += 1
        if imu_noise > 0.0:
            imu_next += 1
        # The STEP record, the firmware's tick, its OUTP record
        r32[0] = step_magic
        r32[1] = (seq0 + i) & 0xFFFFFFFF
        for ch in range(5):
            r16[STEP_ADC_U16 + ch] = raw[ch]
        r16[STEP_FLAGS_U16] = 0
        for k in range(3):
            for j in range(3):
                rf[STEP_ACCEL_F32 + 3 * k + j] = acc[k, j]
        if step_fn(rec.ctypes, outp.ctypes) != 0:
            return i + 1, STEP_REFUSED, cur_next, imu_next
        if o32[0] != outp_magic:
            return i + 1, BAD_OUTP_MAGIC, cur_next, imu_next
        duty = outp[OUTP_DUTY:OUTP_DUTY + 5]
        direction = outp[OUTP_DIR:OUTP_DIR + 5]
        # Plant.advance, and the trace's entries
        _k.advance(frame, wires, accel_sum, geo, winch, short_r, broken, duty, direction, volts, volt_per_step,
                   duty_max, consts, substeps)
        t_seq[i] = o32[1]
        t_tick[i] = o32[2]
        for k in range(3):
            t_frame[i, k] = frame[k]
        for w in range(5):
            t_tension[i, w] = wires[_k.TENSION, w]
            t_duty[i, w] = duty[w]
            t_dir[i, w] = direction[w]
        t_state[i] = outp[OUTP_STATE]
        t_faults[i] = o32[OUTP_FAULTS_U32]
    return n, RAN, cur_next, imu_next
