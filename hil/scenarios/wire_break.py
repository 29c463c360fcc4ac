"""Wire break mid-move: a wire snaps while the planner drives a move; detected, frame held.

The planner drives the frame towards a goal; after 3 s the virtual rig breaks
wire M2 (top centre; on the bench: a person releases its shackle, docs/scenarios.md).
The planner keeps streaming, unaware. Checks the SLACK_WIRE bit of that motor and
state FAULT (the brakes hold the other four wires), no drive afterwards, and
that the frame moves < 0.02 m from the break on.

Set-up: none; the controller runs with the fault thresholds of the rig file's
`[faults]` (Session.configure pushes them on every open), reported as metrics. They
must suit a break: `slack_current_a` above the winch's no-load current (a
free-running drum still draws its friction current and spins up: 2-4 A here,
2.5 x stall) and preferably below the current of the lowest allowed tension
(stall + min / K_tau: 8.5 A full scale, 3.9 A on the mock-up, where the two
overlap and the firmware's duty condition alone tells them apart), hence
6.75 A full scale and 5.0 A on the mock-up; `slack_force_n` at or below
tension.min_n so every commanded tension is watched (400 N, 120 N).
"""
from __future__ import annotations

import numpy as np

from host_tools.link import FaultBit, Param
from hil.scenarios import Options, Report
from hil.scenarios._common import MOTOR_NAMES, fault_case, figure, save_figure, stream
from host_tools.loop import ClosedLoop
from hil.scenarios._goals import square_points, surveyed_start

MOTOR = 1


def run(opts: Options) -> Report:
    rep = Report("wire_break")
    motor = int(opts.extra.get("motor", MOTOR))
    rig, vrig = opts.open_rig()
    with rig:
        loop = ClosedLoop(rig)
        # What the controller runs with (the rig file's [faults], set when the rig opened).
        configured = {"slack_current_a": rig.config_get(Param.SLACK_CURRENT_A),
                      "slack_force_n": rig.config_get(Param.SLACK_FORCE_N),
                      "slack_time_s": rig.config_get(Param.SLACK_TIME_MS) / 1000.0}
        loop.start(known_pose=surveyed_start(opts.rig_config))
        goal = square_points(loop.cfg, 0.15, 0.1)[2]
        loop.controller.set_goal(loop.estimate(), float(goal[0]), float(goal[1]))
        stream(loop, 3.0)
        t0 = rig.next_tick()
        # Detection must come within the configured slack time plus 3 s (the spin-up before the
        # drum's current falls below the threshold).
        wait = int(round((configured["slack_time_s"] + 3.0) * loop.cfg.control.rate_hz))
        fault_case(rep, rig, vrig, opts.truth(rig, vrig), loop, "wire_break", motor, FaultBit.SLACK_WIRE_BASE, max_ticks=wait,
                   say=lambda line: opts.say(f"wire_break: {line}"))
        if rep.cases:                                  # none when the fault cannot be injected here
            rep.cases[0].metrics.update(configured)
        if vrig is not None:
            tr = vrig.trace.arrays()
            sel = tr["tick"] >= t0 - 300
            plt, fig, ax = figure(2, 1, (8.0, 6.0))
            ticks = (tr["tick"][sel] - t0) / 100.0
            p = tr["pose"][sel]
            ax[0, 0].plot(ticks, 1000 * np.linalg.norm(p[:, :2] - p[np.argmax(ticks >= 0), :2], axis=1))
            ax[0, 0].set_ylabel("frame moved from break, mm")
            for m in range(5):
                ax[1, 0].plot(ticks, tr["tension"][sel, m], label=MOTOR_NAMES[m])
            ax[1, 0].set_ylabel("true tension, N")
            ax[1, 0].set_xlabel("s from the break")
            ax[1, 0].legend(ncol=5, fontsize=8)
            fig.tight_layout()
            save_figure(rep, opts, plt, fig, "wire_break")
    return rep
