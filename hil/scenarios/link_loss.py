"""Link loss: the host falls silent mid-batch; the controller safe-holds and nothing falls.

Shortens the link timeout (`Param.LINK_TIMEOUT_MS`, restored afterwards), streams
hold batches, then sends nothing at all (no batch, no ping) while the last batch
still has points left. Checks SAFE_HOLD flagged LINK_LOSS about one timeout after
the last frame, no drive from then on, that the frame moves < 0.02 m from the
loss on, and that a batch after the link returns resumes RUNNING.
"""
from __future__ import annotations

from host_tools.link import FaultBit, Param, State
from hil.scenarios import Options, Report
from hil.scenarios._common import frame_held, start_holding, wait_for

MAX_MOTION_M = 0.02
TIMEOUT_MS = 300.0


def run(opts: Options) -> Report:
    rep = Report("link_loss")
    rig, vrig = opts.open_rig()
    with rig:
        old = rig.config_get(Param.LINK_TIMEOUT_MS)
        timeout_ticks = int(round(rig.config_set(Param.LINK_TIMEOUT_MS, TIMEOUT_MS) / 10.0))
        try:
            loop = start_holding(rig, replan_hz=10.0, seconds=1.0)  # the last 100-point batch has ~95 left
            silent_from = rig.next_tick()                          # no frame is sent from here on
            last_frame_tick = rig.batches[-1].sent_tick            # the tick that ran right after it
            opts.say(f"link_loss: silent from tick {silent_from}; waiting for safe-hold")
            safe = wait_for(rig, lambda t: t.state == State.SAFE_HOLD, timeout_ticks + 60)
            rig.wait_ticks(300 if opts.quick else 800)
            after = rig.latest_telemetry()
            assert after is not None
            batch_left = rig.batches[-1].start_tick + rig.batches[-1].n_points - (safe.tick if safe else 0)
            rep.add("safe-hold on link loss",
                    safe is not None and bool(safe.fault_flags & FaultBit.LINK_LOSS)
                    and abs((safe.tick - last_frame_tick) - timeout_ticks) <= 2 and batch_left > 0
                    and after.state == State.SAFE_HOLD and all(d == 0 for d in after.duty),
                    link_timeout_ticks=timeout_ticks, silent_from_tick=silent_from,
                    safe_hold_tick=safe.tick if safe else None,
                    ticks_to_safe_hold=(safe.tick - last_frame_tick) if safe else None,
                    batch_points_left=batch_left,
                    link_loss_flag=bool(safe.fault_flags & FaultBit.LINK_LOSS) if safe else False)
            frame_held(rep, opts.truth(rig, vrig), "frame held", silent_from, rig.next_tick(), MAX_MOTION_M)
            loop.controller._next_tick = None
            batch = loop.controller.update(loop.estimate(), rig.next_tick())
            assert batch is not None
            rec = rig.submit_batch(batch.start_tick, batch.setpoints)
            resumed = wait_for(rig, lambda t: t.batch_id == rec.batch_id and t.state == State.RUNNING, 20)
            rep.add("resumes when the link returns", resumed is not None and resumed.tick == rec.start_tick,
                    ack=rec.ack.reason.name if rec.ack else None,
                    resumed_tick=resumed.tick if resumed else None)
        finally:
            rig.safe_hold(True)                     # configuration is refused while driving
            rig.wait_ticks(2)
            rig.config_set(Param.LINK_TIMEOUT_MS, old)
            rig.safe_hold(False)
    return rep
