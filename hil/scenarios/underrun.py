"""Underrun: the stream stops, the link stays up; the controller holds the last point, then safe-holds.

Streams hold batches, then sends no more batches while it keeps pinging (the
link is alive). Checks the controller enters HOLDING right after the last
point, counts the underrun, enters SAFE_HOLD (flagged UNDERRUN) after its hold
timeout, that the frame moves < 0.02 m from the underrun on, and that a new
batch resumes RUNNING from its start tick.
"""
from __future__ import annotations

from host_tools.link import FaultBit, Param, State
from hil.scenarios import Options, Report
from hil.scenarios._common import frame_held, start_holding, wait_for

MAX_MOTION_M = 0.02


def run(opts: Options) -> Report:
    rep = Report("underrun")
    rig, vrig = opts.open_rig()
    with rig:
        hold_ticks = int(round(rig.config_get(Param.HOLD_TIMEOUT_MS) / 10.0))
        loop = start_holding(rig, seconds=1.0)
        last = rig.batches[-1]
        end_tick = last.start_tick + last.n_points            # first tick without a fresh point
        before = rig.latest_telemetry()
        assert before is not None
        opts.say(f"underrun: the stream stops at tick {end_tick}; waiting for hold, then safe-hold")
        holding = wait_for(rig, lambda t: t.state == State.HOLDING, end_tick - rig.next_tick() + 20,
                           keep_alive=True)
        safe = wait_for(rig, lambda t: t.state == State.SAFE_HOLD, hold_ticks + 50, keep_alive=True)
        rig.wait_ticks(200 if opts.quick else 500)
        after = rig.latest_telemetry()
        assert after is not None
        rep.add("holds the last point, then safe-holds",
                holding is not None and safe is not None and holding.tick == end_tick
                and safe.tick - holding.tick == hold_ticks and bool(safe.fault_flags & FaultBit.UNDERRUN)
                and after.state == State.SAFE_HOLD and all(d == 0 for d in after.duty),
                last_point_tick=end_tick - 1, holding_tick=holding.tick if holding else None,
                safe_hold_tick=safe.tick if safe else None, hold_ticks_configured=hold_ticks,
                hold_ticks_measured=(safe.tick - holding.tick) if holding and safe else None,
                underrun_flag=bool(safe.fault_flags & FaultBit.UNDERRUN) if safe else False,
                duty_after=str(list(after.duty)))
        rep.add("underruns counted", after.underruns > before.underruns,
                underruns_before=before.underruns, underruns_after=after.underruns)
        frame_held(rep, opts.truth(rig, vrig), "frame held", end_tick, rig.next_tick(), MAX_MOTION_M)
        # A new batch resumes from safe-hold (underrun safe-hold is not a commanded hold).
        loop.controller._next_tick = None                      # re-plan now
        batch = loop.controller.update(loop.estimate(), rig.next_tick())
        assert batch is not None
        rec = rig.submit_batch(batch.start_tick, batch.setpoints)
        resumed = wait_for(rig, lambda t: t.batch_id == rec.batch_id and t.state == State.RUNNING, 20)
        rep.add("a new batch resumes", rec.ack is not None and rec.ack.reason == 0 and resumed is not None
                and resumed.tick == rec.start_tick,
                ack=rec.ack.reason.name if rec.ack else None, start_tick=rec.start_tick,
                resumed_tick=resumed.tick if resumed else None)
    return rep
