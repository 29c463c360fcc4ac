"""Stuck sensor: a current sensor's reading freezes at a rail; detected, latched, no drive, frame held.

The virtual rig freezes motor M3's ADC reading at 0 counts (the 0 V rail: a
broken sensor lead); on the bench a person unplugs the sensor's output. The
planner keeps streaming. Checks the STUCK_SENSOR bit of that motor and state
FAULT, duty 0 everywhere and batches refused afterwards, frame moves < 0.02 m.
"""
from __future__ import annotations

from host_tools.link import FaultBit
from hil.scenarios import Options, Report
from hil.scenarios._common import fault_case, start_holding

MOTOR = 2


def run(opts: Options) -> Report:
    rep = Report("stuck_sensor")
    rig, vrig = opts.open_rig()
    with rig:
        loop = start_holding(rig, seconds=1.0)
        fault_case(rep, rig, vrig, opts.truth(rig, vrig), loop, "stuck_sensor", int(opts.extra.get("motor", MOTOR)),
                   FaultBit.STUCK_SENSOR_BASE, max_ticks=100, value=opts.extra.get("raw", 0),
                   say=lambda line: opts.say(f"stuck_sensor: {line}"))
    return rep
