"""Elastic wires that cannot push, the frame's statics and the wall contact."""
from __future__ import annotations

import numpy as np

from hil.plant.params import GRAVITY_M_S2
from hil.tests._plant_helpers import OFF, params, plant, run
from hil.plant import Plant


def _wrench(pl: Plant) -> np.ndarray:
    ell, u, rb = pl.wire_geometry()
    t = pl.state().tension_n
    fx, fy = (t * u[:, 0]).sum(), (t * u[:, 1]).sum()
    mz = (rb[:, 0] * t * u[:, 1] - rb[:, 1] * t * u[:, 0]).sum()
    return np.array([fx, fy - pl.mass * GRAVITY_M_S2, mz])


def test_rigged_frame_is_in_static_equilibrium_within_limits():
    # Invariant: the rigged start is a real equilibrium: wires balance gravity and the
    # split respects the tension limits (else the frame would lurch at power-up).
    pl = plant(seed=4)
    told = pl.params.told
    t = pl.state().tension_n
    assert np.all(t >= told.tension_min_n - 5.0) and np.all(t <= told.tension_max_n)
    w = _wrench(pl)
    assert abs(w[0]) < 1.0 and abs(w[1]) < 1.0 and abs(w[2]) < 0.5


def test_a_slack_wire_carries_exactly_nothing():
    # Invariant: a wire cannot push: paid out past its length it goes slack at exactly zero tension
    # (never negative) while the others carry the frame.
    pl = plant(seed=4)
    duty = np.zeros(5, dtype=np.uint8)
    duty[1] = 120
    run(pl, duty, OFF, 300)                         # pay out the top centre wire
    st = pl.state()
    assert st.tension_n[1] == 0.0
    assert np.all(st.tension_n >= 0.0)
    assert st.tension_n[[0, 2]].sum() > 0.5 * pl.mass * GRAVITY_M_S2


def test_broken_wire_drops_its_load_to_the_others():
    # Invariant: a broken wire carries no tension; the frame settles on the others.
    pl = plant(seed=4)
    pl.break_wire(3)
    run(pl, OFF, OFF, 200)
    st = pl.state()
    assert st.tension_n[3] == 0.0
    assert np.all(np.isfinite(st.tension_n))


def test_stiffness_matches_ea_over_length():
    # Invariant: wire tension is EA/L0 times the stretch (steel wire), checked on the rigged state.
    pl = plant(seed=4)
    ell, _, _ = pl.wire_geometry()
    st = pl.state()
    expected = pl.ea / st.unstretched_m * (ell - st.unstretched_m)
    np.testing.assert_allclose(st.tension_n, expected, rtol=1e-3, atol=1.0)


def test_wall_friction_holds_a_small_imbalance_and_not_a_large_one():
    # Invariant: static wall friction (mu * normal force) holds a frame whose wires are a little out
    # of balance, and lets it slide when the imbalance exceeds it.
    small = Plant(params(seed=4, start_tension_n=900.0))
    x0 = small.origin()
    small.mass *= 1.02                              # +2 % weight: ~12 N, friction ~66 N
    run(small, OFF, OFF, 200)
    assert np.linalg.norm(small.origin()[:2] - x0[:2]) < 1e-6
    big = Plant(params(seed=4))
    x0 = big.origin()
    big.mass *= 1.5                                 # +50 %: far beyond friction
    run(big, OFF, OFF, 200)
    assert x0[1] - big.origin()[1] > 1e-4           # sags (stretches its wires)
