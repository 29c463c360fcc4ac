"""Over-current: a motor cable shorts while the frame is held; detected, latched, no drive, frame held.

The virtual rig shorts motor M1's leads through 10 mOhm (`short_leads`: the
bridge drives the short, its current sensor sees V / R, the motor's brake
holds); on the bench a person shorts them through a power resistor (docs/scenarios.md).
The planner keeps streaming. Checks the OVERCURRENT bit of that motor and state
FAULT, duty 0 everywhere and batches refused afterwards, frame moves < 0.02 m.
"""
from __future__ import annotations

from host_tools.link import FaultBit
from hil.scenarios import Options, Report
from hil.scenarios._common import fault_case, start_holding

MOTOR = 0


def run(opts: Options) -> Report:
    rep = Report("overcurrent")
    rig, vrig = opts.open_rig()
    with rig:
        loop = start_holding(rig, seconds=1.0)
        fault_case(rep, rig, vrig, opts.truth(rig, vrig), loop, "short_leads", int(opts.extra.get("motor", MOTOR)),
                   FaultBit.OVERCURRENT_BASE, max_ticks=100, value=opts.extra.get("ohm"),
                   say=lambda line: opts.say(f"overcurrent: {line}"))
    return rep
