"""`python -m hil serve`: the virtual rig as a black-box bench (address line, link, speed, truth, stop)."""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from host_tools.link import Reason, State
from host_tools.session import Session
from hil.tests._serve_helpers import children, served
from hil.truth import LogTruth
from hil.plant import load_plant_params
from host_tools.config import DEFAULT_RIG

pytestmark = [pytest.mark.sim, pytest.mark.bench_path]


def test_serve_is_reached_only_through_the_link_and_runs_at_its_speed(tmp_path: Path) -> None:
    # Invariants: `serving tcp:127.0.0.1:PORT` names a real port; the host's key (not the rig's
    # process) authenticates commands; at --speed 4 the firmware's clock says 10 ms per tick
    # while its ticks run ahead of the wall clock; the truth log has an entry every
    # 10 ticks, aligned with the controller's tick numbers, starting at the rig file's pose;
    # SIGTERM stops it with status 0 and no child left.
    with served(tmp_path, speed=4.0) as srv:
        assert srv.address.startswith("tcp:127.0.0.1:") and not srv.address.endswith(":0")
        sim_pids = children(srv.proc.pid)
        assert sim_pids, "the sim program runs as a child of hil serve"
        with Session.open(srv.address, key=bytes.fromhex(srv.key_hex)) as rig:   # configure() needs the key
            truth = LogTruth(srv.truth)
            p0, t0, k0 = rig.ping(), time.monotonic(), rig.next_tick()
            rig.wait_until_tick(k0 + 400, timeout_s=30.0)
            p1, wall = rig.ping(), time.monotonic() - t0
            # The firmware's clock counts ticks (10 ms each) whatever the wall clock does.
            clock_us_per_tick = (p1.device_time_us - p0.device_time_us) / (p1.device_tick - p0.device_tick)
            hold = np.tile(np.asarray(truth.samples(k0, k0 + 300)["tension"][-1], np.float32), (100, 1))
            rec = rig.submit_batch(rig.next_tick() + 20, hold)
            assert rec.ack is not None and rec.ack.reason == Reason.OK
            tel = rig.wait_until_tick(rec.start_tick + 5)
            assert tel.state == State.RUNNING and tel.batch_id == rec.batch_id
            now = rig.next_tick()
            truth.check_follows(now)
            pose = truth.pose_at(now)
        assert clock_us_per_tick == 10_000, clock_us_per_tick
        # Ticks run ahead of the wall clock (not 4x: a loaded machine makes ticks late, not stale).
        assert 400 * 0.01 / wall > 1.0, f"4 s of controller time took {wall:.1f} s wall at --speed 4"
        srv.proc.send_signal(signal.SIGTERM)
        assert srv.proc.wait(20) == 0
    for pid in sim_pids:
        assert not os.path.exists(f"/proc/{pid}"), f"child {pid} left behind"
    lines = srv.truth.read_text().splitlines()
    header = json.loads(lines[0])
    assert header["truth_log"] == 1 and header["speed"] == 4.0 and header["seed"] == 1
    ticks = [json.loads(ln)["tick"] for ln in lines[1:]]
    assert ticks[0] == 0 and all(b - a == 10 for a, b in zip(ticks, ticks[1:]))
    start = load_plant_params(DEFAULT_RIG).plant.start_m
    first = json.loads(lines[1])
    np.testing.assert_allclose(first["pose"][:2], start, atol=1e-6)
    assert len(first["tension_n"]) == 5 and len(first["wire_length_m"]) == 5
    assert np.hypot(*(pose[:2] - start)) < 0.01, "a hold batch keeps the frame where it was rigged"


def test_serve_over_tcp_is_also_a_serial_socket_url(tmp_path: Path) -> None:
    # Invariant: the served TCP port carries the bare link byte stream, so pyserial's
    # socket:// URL (a serial-over-network adapter) reaches it as serial:socket://HOST:PORT,
    # authenticated commands (configure) included.
    with served(tmp_path) as srv:
        url = "serial:socket://" + srv.address.removeprefix("tcp:")
        with Session.open(url, key=bytes.fromhex(srv.key_hex)) as rig:
            assert rig.ping().session != 0
            rig.wait_ticks(5)


def test_serve_on_a_pty_names_its_serial_device(tmp_path: Path) -> None:
    # Invariant: `--link pty` serves on a pseudo-terminal, announced as serial:/dev/pts/N, and a
    # Rig opens it as it opens a board's USB serial port.
    with served(tmp_path, link="pty") as srv:
        assert srv.address.startswith("serial:/dev/pts/")
        with Session.open(srv.address, key=bytes.fromhex(srv.key_hex)) as rig:
            assert rig.ping().session != 0


def test_a_bench_link_learns_the_telemetry_period_and_collects_imu_rounds_by_time() -> None:
    # Invariant (issue 12: `fewer than 10 IMU rounds arrived`): on a built-in link the session
    # never takes the caller's telemetry period on trust: a scenario asking for telemetry every 10
    # ticks from a controller that sends every tick (and the reverse) still lets time pass in
    # wait_ticks, and PoseSource.collect gets its rounds from a 2 Hz IMU by waiting for them.
    from host_tools.config import load_rig_config
    from host_tools.loop import PoseSource
    from hil.virtual_rig import VirtualRig

    for sent_every, assumed in ((1, 10), (5, 1)):
        with VirtualRig(mode="realtime", link="pty", speed=4.0, wait_plant=True, imu_hz=2.0,
                        telemetry_every=sent_every) as vr:
            with Session.open(vr.link_address, key=vr.key, telemetry_every=assumed, configure=False) as rig:
                rig.wait_ticks(3 * sent_every)
                assert rig.telemetry_every == sent_every
                k0 = rig.next_tick()
                rig.wait_ticks(20)
                assert rig.next_tick() - k0 >= 20 - sent_every
                if sent_every == 1:
                    rounds = PoseSource(rig, load_rig_config(vr.rig_config)).collect(3)
                    assert len(rounds) == 3
