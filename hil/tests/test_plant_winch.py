"""Self-locking winches with a DC motor model (docs/force-setpoints.md, 'The winch')."""
from __future__ import annotations

import numpy as np

from hil.tests._plant_helpers import OFF, plant, run


def test_no_drive_holds_every_length_and_the_frame():
    # Invariant: with no drive the brakes hold each wire length; the frame does not creep or fall.
    pl = plant(seed=2)
    before = pl.state()
    run(pl, OFF, OFF, 500)
    after = pl.state()
    np.testing.assert_array_equal(after.unstretched_m, before.unstretched_m)
    assert np.hypot(after.x_m - before.x_m, after.y_m - before.y_m) < 1e-6


def test_pull_below_tension_does_not_reel_in():
    # Invariant: driven forward with a motor pull below the wire tension, the winch is locked.
    pl = plant(seed=2)
    st = pl.state()
    k = int(np.argmax(st.tension_n))
    duty = np.zeros(5, dtype=np.uint8)
    duty[k] = 10                                   # ~2.6 A: pull far below ~1000 N of tension
    run(pl, duty, np.ones(5, dtype=np.uint8), 300)
    assert pl.state().unstretched_m[k] == st.unstretched_m[k]


def test_pull_above_tension_reels_in_until_tension_meets_pull():
    # Invariant: a forward pull larger than the tension shortens the wire and the tension rises
    # to meet the pull (the winch acts as a force source), then it stops (locks) again.
    pl = plant(seed=2)
    st = pl.state()
    k = 1                                          # top centre
    duty = np.zeros(5, dtype=np.uint8)
    duty[k] = 80
    direction = np.ones(5, dtype=np.uint8)
    run(pl, duty, direction, 400)
    mid = pl.state()
    assert mid.unstretched_m[k] < st.unstretched_m[k] - 1e-4
    assert mid.tension_n[k] > st.tension_n[k] + 100.0
    pull = pl._ppa[k] * mid.current_a[k] - pl._fric[k]
    assert abs(mid.tension_n[k] - pull) < 0.05 * pull
    assert abs(mid.line_speed_m_s[k]) < 1e-3


def test_only_driving_backwards_pays_out():
    # Invariant: the wire lengthens only under a reverse drive stronger than friction + drag;
    # a weak reverse drive leaves it locked.
    pl = plant(seed=2)
    st = pl.state()
    k = 4                                          # bottom left
    duty = np.zeros(5, dtype=np.uint8)
    duty[k] = 2                                    # ~0.5 A: below the friction-equivalent current
    run(pl, duty, OFF, 200)
    assert pl.state().unstretched_m[k] == st.unstretched_m[k]
    duty[k] = 60
    run(pl, duty, OFF, 200)
    out = pl.state()
    assert out.unstretched_m[k] > st.unstretched_m[k] + 1e-3
    assert out.line_speed_m_s[k] < 0.0


def test_locked_motor_current_follows_the_true_resistance():
    # Invariant: against a locked drum the armature current is V/R of the plant's (mismatched)
    # resistance, so the firmware's K_PWM is wrong by the declared mismatch, not by accident.
    pl = plant(seed=3)
    k = 0
    duty = np.zeros(5, dtype=np.uint8)
    duty[k] = 20
    run(pl, duty, np.ones(5, dtype=np.uint8), 50)
    expected = pl.supply_v * 20 / pl.pwm_steps / pl._res[k]
    assert pl.state().line_speed_m_s[k] == 0.0
    assert abs(pl.state().current_a[k] - expected) < 1e-6 * expected
    told = pl.params.told.k_pwm_a_per_step * 20
    assert abs(expected / told - 1.0) > 0.1


def test_no_load_speed_is_set_by_back_emf():
    # Invariant: the back-EMF limits the line speed: with the wire broken, full forward drive
    # reaches V / (Ke G / r) minus the friction share, never more.
    pl = plant(seed=3)
    k = 1
    pl.break_wire(k)
    duty = np.zeros(5, dtype=np.uint8)
    duty[k] = pl.duty_max
    run(pl, duty, np.ones(5, dtype=np.uint8), 300)
    v_full = pl.supply_v * pl.duty_max / pl.pwm_steps
    limit = v_full / (pl._kt[k] * pl._gr)
    speed = pl.state().line_speed_m_s[k]
    assert 0.8 * limit < speed < limit


def test_shorted_leads_show_in_the_sensor_not_the_motor():
    # Invariant: a lead short puts V / R (up to the supply limit) through the bridge's current
    # sensor while the motor gets nothing, so its brake holds the wire (over-current, no motion).
    pl = plant(seed=2)
    st = pl.state()
    pl.short_leads(0, 0.01)
    duty = np.zeros(5, dtype=np.uint8)
    duty[0] = 20
    run(pl, duty, np.ones(5, dtype=np.uint8), 50)
    expected = min(pl.supply_v * 20 / pl.pwm_steps / 0.01, pl._imax)
    assert pl.sensed_current()[0] == expected
    assert abs(pl.state().current_a[0]) < 1e-9
    assert pl.state().unstretched_m[0] == st.unstretched_m[0]
    with np.testing.assert_raises(ValueError):
        pl.short_leads(1, 0.0)
