"""ClosedLoop's length-check probe: which wires it pulls, how hard, and when it names one broken."""
from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from host_tools.config import load_rig_config
from host_tools.loop import (LENGTH_SURE_STEPS, LENGTH_REEL_STEPS, LENGTH_VERIFY_MAX_TICKS, LENGTH_VERIFY_TICKS,
                             LENGTH_WINDOW_TICKS, ClosedLoop, probe_tension_n, reel_floor_m)

RIG = "host_tools/rigs/mockup.toml"


@dataclass
class _Tel:
    tick: int
    target_force_n: tuple[float, ...]
    paid_out_m: tuple[float, ...]
    line_speed_m_s: tuple[float, ...] = (0.0,) * 5


@dataclass
class _FakeRig:
    """Telemetry the test writes; the controller's clock is the newest telemetry's tick + 1."""

    tel: list[_Tel] = field(default_factory=list)
    rig_config: str = RIG

    def next_tick(self) -> int:
        return self.tel[-1].tick + 1 if self.tel else 0

    def telemetry_since(self, tick: int) -> list[_Tel]:
        return [t for t in self.tel if t.tick >= tick]

    def latest_telemetry(self) -> _Tel | None:
        return self.tel[-1] if self.tel else None


def _loop(rig: _FakeRig) -> ClosedLoop:
    loop = ClosedLoop(rig, load_rig_config(RIG), use_lengths=False)  # type: ignore[arg-type]
    loop.kf = SimpleNamespace(x=np.array([1.0, 1.2, 0.0, 0, 0, 0]), tick=0)  # type: ignore[assignment]
    return loop


def _probe_hold(speeds_m_s) -> tuple[_FakeRig, ClosedLoop]:
    """A probe hold of LENGTH_VERIFY_TICKS whose wires reel in at speeds_m_s(t) (t in s from its
    start, (5,) m/s, + reels in); the loop's suspicion set at its start, its end just reached."""
    rig = _FakeRig()
    dt = 0.01
    paid = np.zeros(5)
    for tick in range(LENGTH_VERIFY_TICKS + 1):
        paid = paid - np.asarray(speeds_m_s(tick * dt)) * dt
        rig.tel.append(_Tel(tick, (30.0,) * 5, tuple(paid)))
    loop = _loop(rig)
    loop._suspect = (1, np.full(5, 30.0), 0.02, 0.012)
    return rig, loop


def test_a_drum_spinning_up_all_through_the_hold_is_the_broken_wire() -> None:
    # Invariant: a drum that pulls on nothing speeds up under the probe for the whole hold (here
    # 8 mm/s per s, the mock-up's slowest measured) and is named broken even though it reels in
    # less than the 10 mm per 0.5 s the old rule asked for; the taut wires (still) are not.
    _, loop = _probe_hold(lambda t: [0.0, 0.0, 0.0, 0.0, 0.008 * t])
    loop._verify()
    assert loop.wire_fault is not None and "broken wire M5" in loop.wire_fault
    assert loop.wire_fault_seen_tick == 1 and loop.length_pauses == 0


def test_a_slack_wire_reeled_in_and_taut_again_is_no_fault() -> None:
    # Invariant: a slack wire reels in fast and slows once its slack is in (here 20 mm/s for 1.8 s,
    # then down to a 5 mm/s creep, above the floor: only its slowing down tells it from a free
    # drum): no fault, the move goes on (a pause counted).
    def speeds(t: float) -> list[float]:
        v = 0.02 if t < 1.8 else max(0.005, 0.02 - 0.05 * (t - 1.8))
        return [0.0, 0.0, v, 0.0, 0.0]
    _, loop = _probe_hold(speeds)
    loop._verify()
    assert loop.wire_fault is None and loop.length_pauses == 1 and loop._suspect is None


def test_a_drum_creeping_below_the_speed_estimates_resolution_is_no_fault() -> None:
    # Invariant: a stalled drum's speed estimate may read a few duty steps' worth of speed (R off:
    # 0.1-0.8 mm/s measured); below the floor that is no spinning drum, however steady.
    floor_speed = reel_floor_m(load_rig_config(RIG), LENGTH_WINDOW_TICKS) / (LENGTH_WINDOW_TICKS * 0.01)
    _, loop = _probe_hold(lambda t: [0.0, 0.0, 0.0, 0.0, 0.9 * floor_speed])
    loop._verify()
    assert loop.wire_fault is None and loop.length_pauses == 1


def _hold_until_verdict(speeds_m_s, loop: ClosedLoop | None = None) -> tuple[ClosedLoop, int, int]:
    """Runs a probe hold as ClosedLoop.step does (_verify every 10 ticks) on telemetry whose wires
    reel in at speeds_m_s(t) (t in s from the hold's start); returns the loop, the hold's tick of
    its verdict and the probe batches sent. On `loop`: a further hold, its telemetry after the last."""
    if loop is None:
        loop = _loop(_FakeRig())
    rig: _FakeRig = loop.rig  # type: ignore[assignment]
    t0 = rig.next_tick()
    sent: list[int] = []
    loop._submit_in_time = lambda start, sp: sent.append(start)  # type: ignore[method-assign,assignment]
    loop._suspect = (t0 + 1, np.full(5, 30.0), 0.02, 0.012)
    paid = np.asarray(rig.tel[-1].paid_out_m) if rig.tel else np.zeros(5)
    for tick in range(2 * LENGTH_VERIFY_MAX_TICKS):
        paid = paid - np.asarray(speeds_m_s(tick * 0.01)) * 0.01
        rig.tel.append(_Tel(t0 + tick, (30.0,) * 5, tuple(paid)))
        if tick % 10 == 1:
            loop._verify()
            if loop._suspect is None:
                return loop, tick, len(sent)
    raise AssertionError("no verdict")


FLOOR_M_S = reel_floor_m(load_rig_config(RIG), LENGTH_WINDOW_TICKS) / (LENGTH_WINDOW_TICKS * 0.01)
SURE_M_S = LENGTH_SURE_STEPS / LENGTH_REEL_STEPS * FLOOR_M_S     # 3 x the floor's speed


def test_a_slow_drum_still_spinning_up_is_held_longer_and_no_fault_once_taut() -> None:
    # Invariant: a drum spinning up at the end of the hold slower than LENGTH_SURE_STEPS x the
    # floor's speed (a slack wire on a weak winch: Kt -15 %, friction +15 %) is not judged yet:
    # the probe goes on a window at a time, and once its slack is in and it stops the move goes
    # on. (Judged at the hold's end it was named broken: generated rig 1-1, seed 5.)
    def speeds(t: float) -> list[float]:
        v = 0.5 * SURE_M_S * min(1.0, t / 2.5) if t < 3.0 else 0.0
        return [0.0, 0.0, 0.0, v, 0.0]
    loop, tick, sent = _hold_until_verdict(speeds)
    assert loop.wire_fault is None and loop.length_pauses == 1
    assert LENGTH_VERIFY_TICKS < tick - 1 <= LENGTH_VERIFY_MAX_TICKS
    assert sent == (tick - 1) // 10           # probe batches all through the longer hold
    # ... and the next hold is a short one again: a fast drum is judged at its first end.
    loop, tick, _ = _hold_until_verdict(lambda t: [0.0, 0.0, 0.0, 0.0, 1.2 * SURE_M_S * t / 2.5], loop)
    assert loop.wire_fault is not None and "broken wire M5" in loop.wire_fault
    assert tick - 1 == LENGTH_VERIFY_TICKS


def test_a_slow_drum_spinning_up_to_the_longest_hold_is_the_broken_wire() -> None:
    # Invariant: a slow drum that keeps speeding up through the longest hold pulls on nothing: it
    # is named broken at LENGTH_VERIFY_MAX_TICKS (not before, not never).
    loop, tick, _ = _hold_until_verdict(lambda t: [0.0, 0.0, 0.0, FLOOR_M_S * (1.0 + t / 5.0), 0.0])
    assert loop.wire_fault is not None and "broken wire M4" in loop.wire_fault
    assert tick - 1 == LENGTH_VERIFY_MAX_TICKS


def test_a_fast_drum_is_judged_at_the_end_of_the_first_hold() -> None:
    # Invariant: a drum spinning up faster than LENGTH_SURE_STEPS x the floor's speed is named
    # broken when the first hold ends (the lengthening break's detection time depends on it).
    loop, tick, _ = _hold_until_verdict(lambda t: [0.0, 0.0, 0.0, 0.0, 1.2 * SURE_M_S * t / 2.5])
    assert loop.wire_fault is not None and "broken wire M5" in loop.wire_fault
    assert tick - 1 == LENGTH_VERIFY_TICKS


def test_the_hold_probes_only_the_wires_paid_out_last_or_reeling_in() -> None:
    # Invariant: the probe pulls the wires paid out in the newest pay-out stretch, even when the
    # check fires in the take-up pause after it (every wire in tension then), and a wire reeling
    # in now (M3: slack, or broken under tension); the others, taut and held, get no set-point
    # (their drums hold: pulling them reeled slack in and moved the frame).
    rig = _FakeRig()
    for tick in range(300):
        pause = tick % 200 >= 150
        f = (300.0, 300.0, 300.0, 300.0, 300.0) if pause else (-50.0, 300.0, 300.0, 300.0, -90.0)
        rig.tel.append(_Tel(tick, f, (0.0,) * 5))
    rig.tel = rig.tel[:190]                           # in the pause after ticks 0-149's pay-out
    assert list(_loop(rig)._probe_wires()) == [True, False, False, False, True]
    rig.tel[-1].line_speed_m_s = (0.0, 0.002, 0.02, 0.0, 0.0)   # M2 below the floor's speed (3 mm/s)
    assert list(_loop(rig)._probe_wires()) == [True, False, True, False, True]


def test_the_hold_probes_every_wire_where_none_was_paid_out_or_reels() -> None:
    # Invariant: with no pay-out in the last period and nothing reeling in (a hold) every wire is
    # probed.
    rig = _FakeRig([_Tel(t, (300.0,) * 5, (0.0,) * 5) for t in range(300)])
    assert _loop(rig)._probe_wires().all()


@pytest.mark.parametrize("path", ["host_tools/rigs/full_scale.toml", "host_tools/rigs/mockup.toml"])
def test_the_probe_turns_a_free_drum_with_its_constants_15_percent_off(path: str) -> None:
    # Invariant: the probe's pull exceeds a free drum's friction with Kt 15 % low and friction
    # 15 % high (the plant's spread), and stays below the slack check's arming force (the
    # controller must not judge the probe).
    cfg = load_rig_config(path)
    friction = cfg.winch.k_tau_n_per_a * cfg.winch.stall_current_a
    f = probe_tension_n(cfg)
    assert 0.85 * (friction + f) > 1.15 * friction
    assert f < cfg.faults.slack_force_n


def test_the_reel_floor_follows_the_winch_model() -> None:
    # Invariant: the floor is the line speed ten duty steps of bridge voltage stand for: a winch
    # with twice the back-EMF constant turns half as fast for it, a longer window reels more.
    cfg = load_rig_config(RIG)
    base = reel_floor_m(cfg, 50)
    stiff = cfg.__class__(**{**cfg.__dict__, "winch": cfg.winch.__class__(
        **{**cfg.winch.__dict__, "back_emf_v_s_per_rad": 2 * cfg.winch.back_emf_v_s_per_rad})})
    assert reel_floor_m(stiff, 50) == pytest.approx(base / 2)
    assert reel_floor_m(cfg, 100) == pytest.approx(2 * base)
    assert 1e-3 < base < 2e-3          # the mock-up's winch: 1.5 mm per 0.5 s
