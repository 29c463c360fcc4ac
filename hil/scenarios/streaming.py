"""Streaming timing: batches at 1 Hz and 10 Hz splice at their stated tick with no underrun.

For each rate the planner streams hold batches (100 points, each tagged with the
tick where point 0 applies; at 10 Hz each replaces the rest of the last). Checks,
from telemetry: every batch became active exactly at its start tick at index 0,
no underrun, no missing telemetry; measures the tick period and jitter from the
firmware's timestamps, the batch period, send-to-apply and ack latency. Run it
against `sim:realtime` (or the bench) for wall-clock timing; in lock-step the
firmware clock is virtual and the jitter is zero by construction.
"""
from __future__ import annotations


from host_tools.session import Session as Rig
from hil.scenarios import Options, Report
from hil.scenarios._common import figure, save_figure, start_holding, stream

MAX_JITTER_P99_MS = 5.0     # this machine: ~0.3 ms p99 with 4 ms spikes (docs/scenarios.md)
MAX_PERIOD_ERROR_MS = 0.5


def _spliced(rig: Rig, since: int) -> tuple[int, int, list[int]]:
    """(batches checked, spliced exactly, ticks of the misses) from telemetry."""
    by_tick = {t.tick: t for t in rig.telemetry_since(since)}
    checked = exact = 0
    misses: list[int] = []
    for rec in rig.batches[1:]:
        t = by_tick.get(rec.start_tick)
        if t is None:
            continue
        checked += 1
        if t.batch_id == rec.batch_id and t.batch_index == 0:
            exact += 1
        else:
            misses.append(rec.start_tick)
    return checked, exact, misses


def run(opts: Options) -> Report:
    rep = Report("streaming")
    lat: dict[float, list[float]] = {}
    for rate, seconds in ((1.0, 3.0 if opts.quick else 6.0), (10.0, 1.5 if opts.quick else 5.0)):
        opts.say(f"streaming: hold batches at {rate:g} Hz for {seconds:g} s of controller time")
        rig, vrig = opts.open_rig()
        with rig:
            loop = start_holding(rig, replan_hz=rate, seconds=0.0)
            first = rig.next_tick()
            stream(loop, seconds)
            rig.wait_ticks(loop.cfg.planner.lead_ticks + 2)
            checked, exact, misses = _spliced(rig, first)
            tm = rig.timing(since_tick=first)
            apply_ticks = [r.applied_tick - r.start_tick for r in rig.batches if r.applied_tick is not None]
            lead = [r.start_tick - r.sent_tick for r in rig.batches]
            lat[rate] = [(r.applied_wall_s - r.sent_wall_s) * 1e3 for r in rig.batches
                         if r.applied_wall_s is not None]
            nacks = sum(1 for r in rig.batches if r.ack is not None and r.ack.reason != 0)
            realtime = vrig is None or vrig.mode == "realtime"
            ok_timing = abs(tm.tick_period_ms - 10.0) <= MAX_PERIOD_ERROR_MS and (
                not realtime or tm.tick_jitter_p99_ms <= MAX_JITTER_P99_MS)
            rep.add(f"{rate:g} Hz splices", checked >= 2 and exact == checked and tm.underruns == 0
                    and tm.missing_telemetry == 0 and nacks == 0 and max(apply_ticks) == 0,
                    rate_hz=rate, batches=len(rig.batches), splices_checked=checked, splices_exact=exact,
                    first_miss_tick=misses[0] if misses else None, rejected=nacks,
                    apply_minus_start_ticks_max=max(apply_ticks) if apply_ticks else None,
                    lead_ticks_min=min(lead), underruns=tm.underruns, missing_telemetry=tm.missing_telemetry)
            rep.add(f"{rate:g} Hz timing", ok_timing, limit_jitter_p99_ms=MAX_JITTER_P99_MS,
                    tick_period_ms=tm.tick_period_ms, tick_jitter_p99_ms=tm.tick_jitter_p99_ms,
                    tick_jitter_max_ms=tm.tick_jitter_max_ms, batch_period_ms=tm.batch_period_ms,
                    batch_period_ticks=tm.batch_period_ticks,
                    send_to_apply_ms_p50=tm.send_to_apply_ms_p50, send_to_apply_ms_max=tm.send_to_apply_ms_max,
                    ack_latency_ms_p50=tm.ack_latency_ms_p50, ping_rtt_ms=rig.ping_rtt_ms(),
                    clock="wall" if realtime else "virtual (lock-step)")
    plt, fig, ax = figure(1, 1, (7.0, 4.0))
    for rate, v in lat.items():
        if v:
            ax[0, 0].hist(v, bins=30, alpha=0.6, label=f"{rate:g} Hz")
    ax[0, 0].set_xlabel("send to first telemetry of the batch, ms (includes the lead ticks)")
    ax[0, 0].set_ylabel("batches")
    ax[0, 0].legend()
    fig.tight_layout()
    save_figure(rep, opts, plt, fig, "streaming")
    return rep
