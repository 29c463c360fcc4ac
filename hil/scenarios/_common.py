"""Helpers the scenarios share: hold streams, waiting on telemetry, frame motion, plots."""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from host_tools.config import load_rig_config
from host_tools.link import Telemetry
from host_tools.loop import ClosedLoop
from host_tools.session import RigError, Session as Rig
from hil.rig import need_virtual
from hil.truth import NOT_AVAILABLE, Truth, max_motion
from hil.virtual_rig import VirtualRig

if TYPE_CHECKING:
    from hil.scenarios import Options, Report

MOTOR_NAMES = ("M1", "M2", "M3", "M4", "M5")


def start_holding(rig: Rig, replan_hz: float = 10.0, seconds: float = 1.0) -> ClosedLoop:
    """Estimates the pose and streams hold batches (no goal) for `seconds`: the controller RUNNING."""
    loop = ClosedLoop(rig, replan_hz=replan_hz)
    loop.start()
    stream(loop, seconds)
    return loop


def stream(loop: ClosedLoop, seconds: float) -> None:
    """Keeps the closed loop going (hold or move) for `seconds` of controller time."""
    end = loop.rig.next_tick() + int(round(seconds * loop.cfg.control.rate_hz))
    while loop.rig.next_tick() < end:
        loop.step()


def wait_for(rig: Rig, pred: Callable[[Telemetry], bool], max_ticks: int, step: int = 1,
             keep_alive: bool = False) -> Telemetry | None:
    """First telemetry (from now) satisfying pred within max_ticks, else None.

    keep_alive pings every 10 ticks so the link stays up while no batch is sent.
    """
    start = rig.next_tick()
    seen = start
    while rig.next_tick() < start + max_ticks:
        if keep_alive and (rig.next_tick() - start) % 10 == 0:
            rig.ping()
        rig.wait_ticks(step)
        for t in rig.telemetry_since(seen):
            if pred(t):
                return t
        seen = rig.next_tick() - 1
    return None


def frame_held(rep: "Report", truth: Truth | None, name: str, since_tick: int, until_tick: int,
               limit_m: float, **metrics: object) -> float | None:
    """The "frame held" case: the frame moved less than limit_m from where it was at since_tick,
    by the truth (the virtual rig's plant or a --truth log). Without truth it is listed as not
    checked (a person measures it on the bench). Returns the motion, None without truth."""
    if truth is None:
        rep.skip(name, f"truth {NOT_AVAILABLE}; on the bench measure the frame by hand (docs/scenarios.md)")
        return None
    motion = max_motion(truth, since_tick, until_tick)
    rep.add(name, motion < limit_m, max_motion_m=motion, limit_m=limit_m, truth=truth.label, **metrics)  # type: ignore[arg-type]
    return motion


# The true-tension promise (issue 13): the band the planner commands, widened to what the winches
# and the frame tolerate: every wire within [0.5 x tension.min_n, 1.1 x tension.max_n]; below
# 50 N a wire counts as slack.
TRUE_BAND_LOW_SHARE = 0.5
TRUE_BAND_HIGH_SHARE = 1.1
TRUE_SLACK_N = 50.0


# What true_tension_metrics reports (the campaign tables add these columns wherever a scenario has them).
TRUE_TENSION_METRICS = ("true_tension_in_band_fraction", "true_tension_max_n", "true_slack_fraction",
                        "true_low_while_paying_out_share", "true_high_while_locked_share")


def true_tension_metrics(truth: Truth | None, rig_config: object, start_tick: int,
                         end_tick: int) -> dict[str, float | None]:
    """The plant's true wire tensions over the move's ticks [start_tick, end_tick) (virtual rig's
    trace, or a served rig's truth log): `true_tension_in_band_fraction` (share of samples with every
    wire in the band above), `true_tension_max_n` (largest tension of any wire) and
    `true_slack_fraction` (share of samples with any wire below TRUE_SLACK_N); where the truth has
    the drive (the in-process trace), of the wire-samples below the band the share paying out, of
    those above it the share locked (no drive). None without truth."""
    none: dict[str, float | None] = dict.fromkeys(TRUE_TENSION_METRICS)
    if truth is None:
        return none
    got = truth.samples(start_tick, end_tick)
    t = got["tension"]
    if len(t) == 0:
        return none
    lim = load_rig_config(rig_config).tension  # type: ignore[arg-type]
    low, high = t < TRUE_BAND_LOW_SHARE * lim.min_n, t > TRUE_BAND_HIGH_SHARE * lim.max_n
    out = {"true_tension_in_band_fraction": float(np.mean(~np.any(low | high, axis=1))),
           "true_tension_max_n": float(t.max()),
           "true_slack_fraction": float(np.mean(np.any(t < TRUE_SLACK_N, axis=1))),
           "true_low_while_paying_out_share": None, "true_high_while_locked_share": None}
    if "duty" in got:
        # What each out-of-band wire was doing: driven backwards (paying out) or not driven (locked).
        paying = (got["duty"] > 0) & (got["direction"] == 0)
        locked = got["duty"] == 0
        out["true_low_while_paying_out_share"] = float(np.mean(paying[low])) if low.any() else None
        out["true_high_while_locked_share"] = float(np.mean(locked[high])) if high.any() else None
    return out


def fault_bit(base: int, motor: int) -> int:
    return 1 << (base + motor)


def figure(rows: int = 1, cols: int = 1, size: tuple[float, float] = (8.0, 6.0)):  # type: ignore[no-untyped-def]
    """A matplotlib figure on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False)
    return plt, fig, axes


def save_figure(rep: "Report", opts: "Options", plt, fig, name: str) -> None:  # type: ignore[no-untyped-def]
    """Write `fig` as the scenario's PNG, free it, and list it in the report."""
    path = opts.plot_path(name)
    fig.savefig(path)
    plt.close(fig)
    rep.plots.append(path)


def fault_case(rep: "Report", rig: Rig, vrig: VirtualRig | None, truth: Truth | None, loop: ClosedLoop,
               fault: str, motor: int, bit_base: int, max_ticks: int, value: float | None = None,
               max_motion_m: float = 0.02, say: Callable[[str], None] | None = None) -> None:
    """Injects a plant fault while the loop streams, then checks it is detected and latched for
    that motor (fault bit, state FAULT), that nothing drives afterwards and the frame is held.
    Only the virtual rig in this process injects faults: elsewhere the checks are listed as not
    checked (on a bench a person causes the fault, docs/scenarios.md)."""
    from host_tools.link import State

    bit = fault_bit(bit_base, motor)
    at = rig.next_tick()
    if say is not None:
        say(f"{fault} on {MOTOR_NAMES[motor]} at tick {at}; watching telemetry for up to {max_ticks} ticks")
    try:
        need_virtual(vrig, f"fault {fault!r}").inject(fault, motor, value)
    except RigError as exc:
        for name in (f"{fault} on {MOTOR_NAMES[motor]} detected", "no drive after the fault", "frame held"):
            rep.skip(name, str(exc))
        return
    detected = None
    end = at + max_ticks
    while rig.next_tick() < end and detected is None:
        loop.step()                                   # the planner keeps streaming, unaware
        detected = next((t for t in rig.telemetry_since(at) if t.fault_flags & bit), None)
    if detected is not None:
        stream(loop, 1.0)                             # batches now refused; check they change nothing
    rig.wait_ticks(300)
    after = rig.latest_telemetry()
    assert after is not None
    until = rig.next_tick()
    refused = [r for r in rig.batches if r.start_tick > (detected.tick if detected else end)
               and r.ack is not None and r.ack.reason != 0]
    others = after.fault_flags & 0x7FFF & ~bit
    rep.add(f"{fault} on {MOTOR_NAMES[motor]} detected", detected is not None and after.state == State.FAULT,
            injected_tick=at, detected_tick=detected.tick if detected else None,
            detection_ticks=(detected.tick - at) if detected else None, state_after=int(after.state),
            fault_flags=hex(after.fault_flags), other_fault_bits=hex(others))
    rep.add("no drive after the fault", detected is not None and all(d == 0 for d in after.duty)
            and len(refused) > 0, duty_after=str(list(after.duty)), batches_refused_after=len(refused))
    after_detect = max_motion(truth, detected.tick, until) if truth is not None and detected is not None else None
    frame_held(rep, truth, "frame held", at, until, max_motion_m, max_motion_after_detection_m=after_detect)
