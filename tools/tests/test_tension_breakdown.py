"""tools/tension_breakdown.py: the per-tick set-points it rebuilds and how it classifies out-of-band wires."""
from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

TOP = Path(__file__).resolve().parents[2]
FULL = TOP / "host_tools" / "rigs" / "full_scale.toml"


sys.path.insert(0, str(TOP / "tools"))
import tension_breakdown as tension_breakdown_tool  # noqa: E402



def _trace(n: int, first: int) -> SimpleNamespace:
    ticks = np.arange(first, first + n)
    arrays = {"tick": ticks, "pose": np.zeros((n, 3)), "tension": np.full((n, 5), 600.0),
              "duty": np.zeros((n, 5), np.uint8), "direction": np.zeros((n, 5), np.uint8)}
    return SimpleNamespace(trace=SimpleNamespace(arrays=lambda: arrays), rig_config=FULL)


def test_saved_setpoints_are_the_newest_batch_covering_each_tick(tmp_path: Path) -> None:
    # Invariant: a later batch replaces the rest of an earlier one from its start tick; ticks no
    # batch covers are NaN; the hold flag follows the batch that covers the tick; the drum speed
    # is the unstretched length's fall per 10 ms tick (+ = reeling in).
    tb = tension_breakdown_tool
    vrig = _trace(30, 100)
    l0 = np.tile(np.linspace(2.0, 1.99, 30)[:, None], (1, 5))
    state = {"path": tmp_path / "t.npz", "unstretched": list(l0), "legs": [(100, 130)],
             "batches": [(100, np.full((20, 5), 1.0), False), (110, np.full((5, 5), -2.0), True)]}
    tb._save(state, vrig)
    z = np.load(tmp_path / "t.npz")
    sp = z["setpoint"][:, 0]
    assert np.all(sp[:10] == 1.0) and np.all(sp[10:15] == -2.0) and np.all(np.isnan(sp[15:]))
    assert not z["hold"][:10].any() and z["hold"][10:15].all()
    assert z["line_speed"][1:, 0] == pytest.approx(np.full(29, 0.01 / 29 / 0.01))


def test_out_of_band_wires_are_classified_by_phase_and_state() -> None:
    # Invariant: only the counted moves' ticks count; a paid-out wire below the band is "paying
    # out", a tension set-point with a still drum above it "locked", one with the drum turning in
    # "reeling in"; a move tick in the last take_up ticks of a period is the take-up pause, a
    # hold batch's tick is "hold" whatever its phase; the in-band share is over all counted ticks.
    tb = tension_breakdown_tool
    n = 400
    t = np.full((n, 5), 600.0)
    sp = np.full((n, 5), 600.0)
    speed = np.zeros((n, 5))
    sp[:, 0] = -1000.0
    t[10, 0] = 100.0                       # paid out, slack-ish, in a stretch (phase 10)
    t[170, 1] = 3000.0                     # locked, too high, in the pause (phase 170 of 200)
    t[20, 2], speed[20, 2] = 100.0, 0.01   # reeling in from below the band
    t[390, 3] = 100.0                      # outside the counted move
    hold = np.zeros(n, bool)
    hold[180:200] = True
    t[185, 4] = 3000.0                     # locked, too high, while holding
    d = {"tick": np.arange(n), "tension": t, "setpoint": sp, "line_speed": speed, "hold": hold,
         "legs": np.array([[0, 300]])}
    r = tb.classify(d, 500.0, 2300.0, 200, 50)
    assert r["ticks"] == 300 and r["low_wire_ticks"] == 2 and r["high_wire_ticks"] == 2
    assert r["in_band"] == pytest.approx(296 / 300)
    assert r["low_wire"] == {"paying out": 0.5, "reeling in": 0.5, "locked": 0.0}
    assert r["high_wire"]["locked"] == 1.0
    assert r["high_phase"] == {"pay-out stretch": 0.0, "take-up pause": 0.5, "hold": 0.5}
    assert r["low_phase"]["pay-out stretch"] == 1.0
    assert r["paid_ticks"][1] == 300 and r["since_pause"]["0-0.25 s"] == pytest.approx(1 / 25)
