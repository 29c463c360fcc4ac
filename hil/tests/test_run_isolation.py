"""Lock-step runs start from the same state whatever ran before them and however busy the host is.

A campaign worker (hil/campaign.py) is reused across runs, so a run must not inherit anything
from the one before it in the process, nor read the host's timing: before these were fixed,
whether tick 0's telemetry and IMU round reached the host was a race with the host opening
its end of the pty (a warm process usually won it, a cold one lost it), and the IMU clock
offset took the wall time between two frames' arrival for controller ticks.
"""
from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

import host_tools.session as session_mod
from hil import campaign
from hil.rig import open_rig

pytestmark = pytest.mark.sim

TOP = Path(__file__).resolve().parents[2]
FULL = TOP / "host_tools" / "rigs" / "full_scale.toml"
SLOW_CONNECT_S = 0.05         # ~100x the sim's time from a tick's STEP answer to its telemetry


def test_host_sees_the_first_tick_however_slowly_it_connects(monkeypatch):
    # Invariant: on the lock-step rig the host receives every frame from the controller's first
    # tick on (tick 0's telemetry and the IMU round of every node), even when it opens the link
    # long after the virtual rig started: what the host reads never depends on how fast it is.
    real_open = session_mod.open_transport

    def slow_open(address: str):  # type: ignore[no-untyped-def]
        time.sleep(SLOW_CONNECT_S)
        return real_open(address)

    monkeypatch.setattr(session_mod, "open_transport", slow_open)
    rig, vrig = open_rig("sim", rig_config=FULL, seed=1)
    with rig:
        rig.wait_ticks(1)
        assert rig.telemetry_since(0)[0].tick == 0
        first_round = sorted((s.node_id, s.timestamp_us) for s in rig.imu_since(0) if s.timestamp_us == 0)
        assert first_round == [(0, 0), (1, 0), (2, 0)]


def test_imu_ticks_ignore_the_host_clock_in_lockstep(monkeypatch):
    # Invariant: in lock-step an IMU sample is dated to the exact controller tick it was taken at
    # (the pose estimator dates its fixes by it), whatever the host's clock does between reading
    # a tick's telemetry and its IMU samples: here every clock reading is 6 ms (0.6 ticks) later
    # than the one before, as on a host that stalls between frames.
    real = time.monotonic
    calls = [0]

    def stalling() -> float:
        calls[0] += 1
        return real() + 0.006 * calls[0]

    class Clock:                  # the session module's `time`, with a stalling monotonic
        def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
            return stalling if name == "monotonic" else getattr(time, name)

    monkeypatch.setattr(session_mod, "time", Clock())
    rig, vrig = open_rig("sim", rig_config=FULL, seed=1, telemetry_every=10)
    with rig:
        rig.wait_until_tick(rig.next_tick() + 25)
        latest = rig.imu_latest()
        assert len(latest) == 3
        assert all(rig.sample_tick(s) == s.timestamp_us / session_mod.TICK_US for s in latest.values())


def _two_runs(specs: list[campaign.RunSpec], out: Path) -> list[dict]:
    return [campaign.reproducible(campaign.run_one(s, out)) for s in specs]


@pytest.mark.slow
def test_a_reused_worker_gives_the_report_of_a_fresh_one(tmp_path):
    # Invariant: a run's report depends on its rig file, seed and scenario only: run in a worker
    # process after another run (a campaign reuses its workers), it is identical, down to every
    # metric's last digit, to the same run alone in a fresh process. Two cheap closed-loop runs
    # (quick stuck_sensor on two rigs: each opens a rig, estimates the pose and streams).
    first = campaign.RunSpec("mock-up", str(TOP / "host_tools" / "rigs" / "mockup.toml"), 2, "stuck_sensor", True)
    second = campaign.RunSpec("full-scale", str(FULL), 1, "stuck_sensor", True)
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=spawn) as pool:
        after = pool.submit(_two_runs, [first, second], tmp_path / "reused").result()[1]
    with ProcessPoolExecutor(1, mp_context=spawn) as pool:
        alone = pool.submit(_two_runs, [second], tmp_path / "fresh").result()[0]
    assert after["report"]["cases"] and after["error"] is None
    assert after == alone
