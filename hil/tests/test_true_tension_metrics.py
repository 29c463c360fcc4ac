"""true_tension_metrics: the true-tension promise of reach_goal / follow_trajectory from the plant's trace."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from hil.scenarios._common import true_tension_metrics
from hil.truth import TraceTruth
from hil.virtual_rig import DEFAULT_RIG, Trace


def _truth(rows: list[tuple[tuple[float, ...], bytes, bytes]]) -> TraceTruth:
    tr = Trace()
    for k, (tension, duty, direction) in enumerate(rows):
        tr.tick.append(100 + k)
        tr.pose.append((0.0, 0.0, 0.0))
        tr.tension.append(tension)
        tr.duty.append(duty)
        tr.direction.append(direction)
        tr.state.append(0)
        tr.fault_flags.append(0)
    return TraceTruth(SimpleNamespace(trace=tr))   # the in-process trace, as the scenarios read it


def test_metrics_count_ticks_against_the_widened_band() -> None:
    # Invariant: full scale's band is [0.5 x 500, 1.1 x 2300] = [250, 2530] N for every wire; a tick
    # is in band only if all five are; slack is any wire below 50 N; the shares say what the
    # out-of-band wires were doing (direction 0 with duty > 0 = paying out, duty 0 = locked); only
    # ticks in [start, end) count.
    ok = (900.0, 900.0, 900.0, 900.0, 900.0)
    fwd, drive = bytes([1] * 5), bytes([50] * 5)
    rows = [
        (ok, drive, fwd),                                              # tick 100: in band
        ((249.0, 900.0, 900.0, 900.0, 900.0), drive, bytes([0, 1, 1, 1, 1])),   # M1 low, paying out
        ((40.0, 900.0, 900.0, 900.0, 2600.0), bytes([50, 50, 50, 50, 0]), fwd),  # M1 slack reeling, M5 high locked
        ((250.0, 900.0, 900.0, 900.0, 2530.0), drive, fwd),           # on the band's edges: in band
        ((0.0, 0.0, 0.0, 0.0, 9000.0), drive, fwd),                    # tick 104: outside [100, 104)
    ]
    m = true_tension_metrics(_truth(rows), DEFAULT_RIG, 100, 104)
    assert m["true_tension_in_band_fraction"] == pytest.approx(0.5)
    assert m["true_tension_max_n"] == pytest.approx(2600.0)
    assert m["true_slack_fraction"] == pytest.approx(0.25)
    assert m["true_low_while_paying_out_share"] == pytest.approx(0.5)     # 2 low wire-ticks, 1 paying
    assert m["true_high_while_locked_share"] == pytest.approx(1.0)


def test_no_truth_gives_none() -> None:
    # Invariant: on the bench (no virtual rig) and for an empty tick range the metrics are None,
    # not zeros that would read as a measurement.
    assert set(true_tension_metrics(None, DEFAULT_RIG, 0, 10).values()) == {None}
    assert set(true_tension_metrics(_truth([]), DEFAULT_RIG, 0, 10).values()) == {None}
