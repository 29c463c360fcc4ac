"""The compiled lock-step ticks (hil/virtual_rig_kernel.py) against the Python ticks they replace.

Invariant: for the same rig file and seed, a drive with every tick run through the compiled
kernel gives the same plant trace, telemetry, IMU samples and acks, bit for bit, as with every
tick run by VirtualRig._step_once, across noise blocks refilled (more than 1024 ticks), a shorted
lead, a sensor stuck at a rail and a broken wire. Guards the kernel's copy of the tick
(sensing, STEP/OUTP layouts, the noise rows, the trace's entries) drifting from the Python one.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

import hil.virtual_rig as virtual_rig
from hil.rig import open_rig
from hil.scenarios._common import start_holding
from host_tools.config import DEFAULT_RIG


def drive(compiled: bool, monkeypatch: pytest.MonkeyPatch) -> tuple[str, int]:
    monkeypatch.setattr(virtual_rig, "COMPILED_TICKS", compiled)
    rig, vrig = open_rig("sim", rig_config=Path(DEFAULT_RIG), seed=2, sim_in_process=True)
    assert vrig is not None
    with rig:
        assert vrig.compiled_ticks is compiled
        loop = start_holding(rig, seconds=0.2)
        hold = loop.controller.update(loop.estimate(), rig.next_tick() + 1000)
        assert hold is not None
        faults = {40: ("short_leads", 1, None), 60: ("stuck_sensor", 2, 4095), 90: ("wire_break", 3, None)}
        for i in range(120):                       # 1200 ticks: past the first noise block (1024)
            if i in faults:
                fault, motor, value = faults[i]
                vrig.inject(fault, motor, value)
            now = rig.next_tick()
            rig.submit_batch(now + 5, hold.setpoints)
            rig.wait_until_tick(now + 10)
        h = hashlib.sha256()
        for name, a in sorted(vrig.trace.arrays().items()):
            h.update(name.encode() + a.tobytes())
        box = rig._inbox
        for log in ([t for _, t in box.telemetry], [s for _, s in box.imu_log], list(box.ack_log)):
            h.update(repr(log).encode())
        h.update(repr((vrig.last_outputs, vrig.ticks, vrig.plant.tick, vrig.truth())).encode())
        return h.hexdigest(), vrig.ticks


def test_compiled_ticks_give_the_python_ticks_results_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    python_run, ticks = drive(False, monkeypatch)
    compiled_run, _ = drive(True, monkeypatch)
    assert ticks > 1024
    assert compiled_run == python_run
