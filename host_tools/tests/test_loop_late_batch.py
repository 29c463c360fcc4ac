"""ClosedLoop._submit_in_time: a batch planned too slowly (a loaded host, real time) still lands."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from host_tools.config import load_rig_config
from host_tools.link import Reason
from host_tools.loop import ClosedLoop


@dataclass
class _Ack:
    reason: Reason


@dataclass
class _Rec:
    start_tick: int
    n: int
    ack: _Ack


@dataclass
class _FakeRig:
    """The controller's clock is `tick`; the host sees `seen` (its newest telemetry)."""

    tick: int
    seen: int
    rig_config: str = "host_tools/rigs/full_scale.toml"
    sent: list[_Rec] = field(default_factory=list)

    def next_tick(self) -> int:
        return self.seen

    def submit_batch(self, start_tick: int, setpoints: np.ndarray) -> _Rec:
        ok = start_tick >= self.tick
        rec = _Rec(start_tick, len(setpoints), _Ack(Reason.OK if ok else Reason.START_TICK_PAST))
        self.sent.append(rec)
        return rec


def _loop(rig: _FakeRig) -> ClosedLoop:
    return ClosedLoop(rig, load_rig_config(rig.rig_config))  # type: ignore[arg-type]


POINTS = np.arange(100 * 5, dtype=np.float32).reshape(100, 5)


def test_a_batch_in_time_is_sent_whole() -> None:
    # Invariant: nothing is dropped from a batch whose start is still ahead (lock-step and
    # unloaded runs behave exactly as before).
    rig = _FakeRig(tick=100, seen=100)
    rec = _loop(rig)._submit_in_time(105, POINTS)
    assert (rec.start_tick, rec.n, rec.ack.reason) == (105, 100, Reason.OK) and len(rig.sent) == 1


def test_a_late_batch_drops_the_points_of_ticks_gone_by() -> None:
    # Invariant: when planning outlasted the lead, the points for ticks already run are dropped
    # and the rest starts lead_ticks from now; point k still applies at its planned tick.
    rig = _FakeRig(tick=130, seen=130)
    loop = _loop(rig)
    lead = loop.cfg.planner.lead_ticks
    rec = loop._submit_in_time(105, POINTS)
    assert rec.ack.reason == Reason.OK and rec.start_tick == 130 + lead and rec.n == 100 - (130 + lead - 105)


def test_a_batch_the_controller_still_finds_late_is_retried_once_further_on() -> None:
    # Invariant: the host's view lags the controller (telemetry in flight): a START_TICK_PAST
    # refusal is answered by one retry at least lead_ticks later, not by giving up the period.
    rig = _FakeRig(tick=112, seen=100)
    loop = _loop(rig)
    rec = loop._submit_in_time(108, POINTS)
    assert [r.ack.reason for r in rig.sent] == [Reason.START_TICK_PAST, Reason.OK]
    assert rec.start_tick >= 108 + loop.cfg.planner.lead_ticks


def test_a_batch_too_late_to_bridge_is_not_trimmed_to_nothing() -> None:
    # Invariant: a batch is never cut below what bridges to the next re-plan; it goes as it is
    # (and is refused: the move's refusal count sees it).
    rig = _FakeRig(tick=300, seen=300)
    rec = _loop(rig)._submit_in_time(105, POINTS)
    assert rec.n == 100 and rec.ack.reason == Reason.START_TICK_PAST
