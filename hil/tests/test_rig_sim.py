"""The session against the virtual rig: the real link, lock-step determinism, real time, faults."""
from __future__ import annotations

import math
import time
from contextlib import contextmanager
from typing import Iterator

import numpy as np
import pytest

from host_tools.link import Param, Reason, State
from host_tools.session import RigError, Session
from hil.rig import open_rig
from hil.virtual_rig import VirtualRig, VirtualRigError

pytestmark = pytest.mark.sim


@contextmanager
def _open(address: str, **kw: object) -> Iterator[tuple[Session, VirtualRig]]:
    rig, vrig = open_rig(address, **kw)
    assert vrig is not None
    with rig:
        yield rig, vrig


def _hold(vrig: VirtualRig) -> np.ndarray:
    return np.tile(vrig.truth().tension_n.astype(np.float32), (100, 1))


def test_batch_is_applied_from_its_start_tick_over_the_real_link():
    # Invariant: a batch sent through the session is acknowledged OK and the firmware's telemetry shows
    # it active from exactly its start tick, its set-points as target forces.
    with _open("sim") as (rig, vrig):
        forces = _hold(vrig)
        start = rig.next_tick() + 7
        rec = rig.submit_batch(start, forces)
        assert rec.ack is not None and rec.ack.reason == Reason.OK
        rig.wait_until_tick(start + 3)
        tel = {t.tick: t for t in rig.telemetry_since(start - 2)}
        assert tel[start - 1].batch_id != rec.batch_id
        assert tel[start].batch_id == rec.batch_id and tel[start].batch_index == 0
        assert tel[start].state == State.RUNNING
        np.testing.assert_allclose(tel[start + 1].target_force_n, forces[1], rtol=1e-6)
        assert rec.applied_tick == start


def test_bad_batch_is_rejected_with_its_reason_and_changes_nothing():
    # Invariant: the controller validates before use: an out-of-range force is refused with its
    # reason and the controller stays idle.
    with _open("sim") as (rig, vrig):
        forces = _hold(vrig)
        forces[5, 2] = 2299.0                     # just inside the rig file's 2300 N
        ok = rig.submit_batch(rig.next_tick() + 50, forces)
        assert ok.ack.reason == Reason.OK
        with pytest.raises(Exception):
            rig.send_batch(rig.next_tick() + 60, np.full((100, 5), 4000.0, np.float32))  # codec refuses
        past = rig.submit_batch(1, _hold(vrig))
        assert past.ack.reason == Reason.START_TICK_PAST
        rig.wait_ticks(20)
        assert rig.latest_telemetry().state == State.IDLE


def test_lockstep_is_reproducible_from_the_seed():
    # Invariant: lock-step runs are deterministic for a seed, with the planner in the loop reading
    # IMU samples (what the host reads never depends on pty scheduling), and differ across seeds.
    from host_tools.loop import ClosedLoop

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        with _open("sim", seed=seed, telemetry_every=10) as (rig, vrig):
            loop = ClosedLoop(rig)
            loop.start()
            goal = loop.estimate().pose[:2] + np.array([-0.1, -0.1])
            loop.controller.set_goal(loop.estimate(), float(goal[0]), float(goal[1]))
            est = np.array([loop.step().pose for _ in range(40)])
            return est, vrig.trace.arrays()["pose"]
    (ea, a), (eb, b), (_, c) = run(3), run(3), run(4)
    np.testing.assert_array_equal(ea, eb)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a[-1, :2] - a[0, :2])) > 1e-3, "the frame must move for this to mean much"
    assert not np.array_equal(a[: len(c)], c[: len(a)])


def test_realtime_mode_ticks_with_the_clock():
    # Invariant: sim:realtime follows the wall clock (100 Hz): the firmware timestamps (CLOCK_MONOTONIC)
    # give a 10 ms median tick period, and 100 ticks take at least 0.5 s of host time (a free-running sim
    # takes ~0.01 s); the harness reports jitter from them. Sized for a loaded 2-core machine: a sim that
    # was late catches up in a burst (hence 0.5, not 1.0 s), and there is no upper bound beyond
    # wait_until_tick's 10 s liveness timeout; lateness is the `make bench` figure sim.rt_tick_late_*.
    with _open("sim:realtime") as (rig, vrig):
        t0, k0 = time.monotonic(), rig.next_tick()
        rig.wait_until_tick(k0 + 100, timeout_s=10.0)
        wall = time.monotonic() - t0
        tm = rig.timing(since_tick=k0)
    assert wall > 0.5
    assert abs(tm.tick_period_ms - 10.0) < 0.5
    assert tm.tick_jitter_max_ms >= 0.0 and math.isfinite(tm.tick_jitter_p99_ms)


def test_ping_answers_with_the_controller_session():
    # Invariant: the heartbeat round trip carries the device's tick and the session the MAC uses.
    with _open("sim") as (rig, vrig):
        pong = rig.ping()
        assert pong.session == rig._auth.session
        assert pong.device_tick == rig.next_tick()


def test_config_round_trip_and_refusal_while_driving():
    # Invariant: configuration is read back as set, and refused (with its reason) while driving.
    with _open("sim") as (rig, vrig):
        assert rig.config_set(Param.HOLD_TIMEOUT_MS, 300.0) == pytest.approx(300.0)
        rig.wait_ticks(2)                       # the core applies a new configuration at its next tick
        assert rig.config_get(Param.HOLD_TIMEOUT_MS) == pytest.approx(300.0)
        rig.submit_batch(rig.next_tick() + 2, _hold(vrig))
        rig.wait_ticks(5)
        with pytest.raises(RigError, match="BUFFER_BUSY"):
            rig.config_set(Param.HOLD_TIMEOUT_MS, 400.0)


def test_unknown_fault_or_motor_is_refused():
    # Invariant: fault injection takes only the faults and motors it knows, and changes nothing else.
    with VirtualRig() as vr:
        with pytest.raises(VirtualRigError, match="unknown fault"):
            vr.inject("meteor", 0)
        with pytest.raises(VirtualRigError, match="motor must be 0..4"):
            vr.inject("wire_break", 5)
        assert not any(vr.plant._broken)


def test_adc_table_reaches_the_firmware():
    # Invariant: the calibration table of the virtual loop-back sweep is what the firmware uses:
    # with zero current the firmware reads ~0 A (the ideal line would read ~2 A off).
    with _open("sim") as (rig, vrig):
        rig.wait_ticks(120)                     # the 1 s moving average fills
        cur = np.array(rig.latest_telemetry().current_a)
    assert np.all(np.abs(cur) < 0.8), cur


def test_virtual_rig_link_over_tcp():
    # Invariant: the virtual rig exposes the same link on a loopback TCP port (as the WiFi bridge
    # does) and the session works over it unchanged.
    with _open("sim", sim_link="tcp:0") as (rig, vrig):
        assert vrig.link_address.startswith("tcp:127.0.0.1:")
        rec = rig.submit_batch(rig.next_tick() + 3, _hold(vrig))
        assert rec.ack.reason == Reason.OK
        rig.wait_until_tick(rec.start_tick + 1)
        assert rig.latest_telemetry().batch_id == rec.batch_id


def test_rig_file_configures_the_controller():
    # Invariant: opening a rig makes the controller's winch, limit and fault figures those of the rig
    # file (the mock-up's 1500 N limit and slack check armed from 200 N at 4.3 A for 3 s, not the
    # firmware's full-scale defaults).
    from hil.tests._rig_helpers import TOP
    with _open("sim", rig_config=TOP / "host_tools" / "rigs" / "mockup.toml") as (rig, vrig):
        assert rig.config_get(Param.TENSION_MAX_N) == pytest.approx(1500.0)
        assert rig.config_get(Param.OVERCURRENT_A) == pytest.approx(41.0)
        assert rig.config_get(Param.SLACK_CURRENT_A) == pytest.approx(4.3)
        assert rig.config_get(Param.SLACK_FORCE_N) == pytest.approx(200.0)
        assert rig.config_get(Param.SLACK_TIME_MS) == pytest.approx(3000.0)
        assert rig.configure() == {}            # already in force: nothing to change


def test_configure_orders_dependent_changes(tmp_path):
    # Invariant: configure() reaches the rig file's figures even when one SET is refused until
    # another went through: for a light rig (tension.max_n 300 N, slack check from 150 N), the
    # controller refuses TENSION_MAX_N 300 while its 400 N default SLACK_FORCE_N is in force (the
    # check would never arm), so SLACK_FORCE_N must go first although it comes later in the list.
    from hil.tests._rig_helpers import FULL
    text = FULL.read_text()
    for old, new in [("min_n = 500.0", "min_n = 200.0"), ("max_n = 2300.0", "max_n = 300.0"),
                     ("payout_max_n = 2000.0", "payout_max_n = 300.0"), ("slack_force_n = 400.0", "slack_force_n = 150.0")]:
        assert old in text, old
        text = text.replace(old, new, 1)
    light = tmp_path / "light.toml"
    light.write_text(text)
    with _open("sim", configure=False) as (rig, vrig):
        rig.rig_config = light
        changed = rig.configure()
        assert changed["TENSION_MAX_N"] == pytest.approx(300.0)
        assert changed["SLACK_FORCE_N"] == pytest.approx(150.0)
        assert rig.configure() == {}


def test_imu_samples_map_to_the_tick_they_were_taken_at():
    # Invariant: Session.sample_tick maps each IMU node's own timestamps onto the controller's ticks;
    # on the lock-step rig (one clock, IMU rounds every 10 ticks) it lands on the round's tick
    # within half a millisecond (the host's reading delay), however long after that tick the sample is read. The pose
    # estimator dates its fixes by it, so an error here shows as a lag at cruise speed.
    with _open("sim", telemetry_every=10) as (rig, vrig):
        rig.wait_until_tick(rig.next_tick() + 25)
        latest = rig.imu_latest()
        assert len(latest) == 3
        for s in latest.values():
            t = rig.sample_tick(s)
            assert t is not None and abs(t - round(t)) < 0.05 and round(t) % 10 == 0
            assert rig.next_tick() - 10 <= round(t) < rig.next_tick()
