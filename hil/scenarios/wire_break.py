"""Wire break mid-move: a wire snaps while the planner drives a move; detected, frame held.

The planner drives the frame towards a goal; after 3 s the virtual rig breaks
wire M2 (top centre; on the bench: a person releases its shackle, docs/scenarios.md).
The planner keeps streaming, unaware. Checks the SLACK_WIRE bit of that motor and
state FAULT (the brakes hold the other four wires), no drive afterwards, and
that the frame moves < 0.02 m from the break on.

A second case breaks, on a fresh rig and the same move, the wire the move lengthens most
(M5 on full scale). Losing it the frame swings at once (the other wires were pulling
against it), so the controller's current check (seconds) comes too late; the closed loop
sees the estimate move further than the paid-out lengths say (host_tools.loop,
WireLengthMonitor: further than the estimate's noise allows), stops the move, pulls the wires
paid out last and those reeling in with a probe and safe-holds on the one whose drum still
spins up (it pulls on nothing). Checks that it is detected (within the slack time plus 3 s,
as the first case), that the frame moved < 0.02 m between the break and the detection, that
nothing drives afterwards and the frame stays held.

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

from host_tools.kinematics import wire_lengths
from host_tools.link import FaultBit, Param, State
from hil.scenarios import Options, Report
from hil.scenarios._common import MOTOR_NAMES, fault_case, figure, frame_held, save_figure, stream
from hil.truth import max_motion
from host_tools.loop import ClosedLoop
from hil.scenarios._goals import square_points, surveyed_start

MOTOR = 1
BEFORE_DETECTION_LIMIT_M = 0.02     # frame motion between a lengthening wire's break and its detection


def _lengthening_case(rep: Report, opts: Options) -> None:
    """Breaks the wire the move lengthens most; the loop's length check must catch it."""
    name = "lengthening wire_break detected"
    rig, vrig = opts.open_rig()
    with rig:
        if vrig is None:                              # nothing driven: the fault cannot be injected here
            why = "fault 'wire_break' exists only on the virtual rig; on the bench a person does it (docs/scenarios.md)"
            for n in (name, "lengthening: frame motion before detection", "lengthening: no drive after",
                      "lengthening: frame held"):
                rep.skip(n, why)
            return
        loop = ClosedLoop(rig)
        start = surveyed_start(opts.rig_config)
        loop.start(known_pose=start)
        goal = square_points(loop.cfg, 0.15, 0.1)[2]
        move = loop.controller.set_goal(loop.estimate(), float(goal[0]), float(goal[1]))
        grow = wire_lengths(loop.cfg, move.goal) - wire_lengths(loop.cfg, start)
        motor = int(np.argmax(grow))
        stream(loop, 3.0)
        at = rig.next_tick()
        vrig.inject("wire_break", motor, None)
        opts.say(f"wire_break: lengthening wire {MOTOR_NAMES[motor]} breaks at tick {at}")
        # As long as the first case's wait (the slack time plus 3 s): where the frame hardly swings
        # (generated rig 1-2, seed 1: 7.5 mm) the gap grows past the limit only after 0.7 s, and
        # the probe takes 2.5 s; what counts is the motion before the detection.
        end = at + int(round((rig.config_get(Param.SLACK_TIME_MS) / 1000.0 + 3.0) * loop.cfg.control.rate_hz))
        detected_tick = seen_tick = None
        how = ""
        while rig.next_tick() < end:
            loop.step()                                   # the planner drives on until told
            tel = rig.latest_telemetry()
            if loop.wire_fault is not None:
                detected_tick, seen_tick, how = loop.wire_fault_tick, loop.wire_fault_seen_tick, loop.safe_hold_for_wire()
                break
            if tel is not None and tel.state == State.FAULT:
                detected_tick = seen_tick = tel.tick
                how = f"controller FAULT {tel.fault_flags:#x}"
                break
        rig.wait_ticks(300)
        after = rig.latest_telemetry()
        assert after is not None
        until = rig.next_tick()
        truth = opts.truth(rig, vrig)
        rep.add(name, detected_tick is not None and after.state in (State.SAFE_HOLD, State.FAULT),
                motor=MOTOR_NAMES[motor], injected_tick=at, detected_tick=detected_tick,
                detection_ticks=None if detected_tick is None else detected_tick - at, how=how,
                state_after=int(after.state), lengthened_m=float(grow[motor]), length_pauses=loop.length_pauses,
                length_events=str([(t - at, round(1000 * g, 1), round(1000 * o, 1)) for t, g, o in loop.length_events]))
        if truth is None:
            rep.skip("lengthening: frame motion before detection", "no truth")
        else:
            # Detection is where the loop saw the disagreement and stopped the move (confirmed by the
            # probe that follows, else it does not count); the swing on the four wires left goes on
            # through the probe and is reported beside it, up to the safe-hold.
            before = max_motion(truth, at, seen_tick if seen_tick is not None else until)
            rep.add("lengthening: frame motion before detection", detected_tick is not None
                    and before < BEFORE_DETECTION_LIMIT_M, motion_before_detection_m=before,
                    limit_m=BEFORE_DETECTION_LIMIT_M,
                    seen_ticks_after_break=None if seen_tick is None else seen_tick - at,
                    max_motion_until_safe_hold_m=max_motion(truth, at, detected_tick) if detected_tick is not None
                    else None)
        rep.add("lengthening: no drive after", all(d == 0 for d in after.duty), duty_after=str(list(after.duty)))
        if detected_tick is not None:
            frame_held(rep, truth, "lengthening: frame held", detected_tick, until, 0.02)


def run(opts: Options) -> Report:
    rep = Report("wire_break")
    motor = int(opts.extra.get("motor", MOTOR))
    rig, vrig = opts.open_rig()
    with rig:
        loop = ClosedLoop(rig)
        # This case is the controller's own slack check: the loop's length check (the lengthening
        # case below) would safe-hold first where it sees the break (mock-up), and then nothing
        # is driven for the controller to judge.
        loop.lengths.limit = float("inf")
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
    _lengthening_case(rep, opts)
    return rep
