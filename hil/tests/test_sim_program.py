"""End-to-end tests of the `sim` firmware program (src/sim) through its two real interfaces:
the link on a pty / TCP port (spoken with host_tools.link) and the step interface (hil.sim_process).

The program is built by `pio run -e sim` on first use (hil.sim_process.build_program).
The plant here is hil.sim_process.resistive_adc, the simplest one the current loops close on.
"""
from __future__ import annotations

import secrets
import subprocess
import threading
import time
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest

from host_tools.link import (Ack, Auth, ConfigGet, ConfigSet, ConfigValue, Decoder, Encoder, ForceBatch, ImuSample,
                      LinkError, Message, Param, Ping, Pong, Reason, SafeHold, State, Telemetry, open_transport)
from host_tools.link.transport import Transport
from hil.sim_process import (OUTP, STEP, Outputs, SimError, SimProcess, build_program, decode_outp, encode_step,
                             resistive_adc)

pytestmark = pytest.mark.sim

LEVEL = [[0.0, 1.0, 0.0]] * 3  # every IMU at rest, body y up
NO_INDEX = 0xFFFF
UNDERRUN_BIT = 1 << 16


class Peer:
    """The host end of the sim's link, read from the calling thread only (sends and reads never race)."""

    def __init__(self, address: str, key: bytes | None) -> None:
        self.t: Transport = open_transport(address)
        self.dec = Decoder(Auth(key) if key else None)
        self.enc = Encoder(first_seq=1)
        self.pending: list[Message | LinkError] = []
        if key:  # learn the session (mixed into every MAC) the way a host does: from a PONG
            pong = self.ping()
            session = pong.session
            self.enc = Encoder(Auth(key, session), first_seq=pong.seq_top + 1)
            self.dec.auth = Auth(key, session)

    def _next(self, timeout: float) -> Message | LinkError | None:
        if self.pending:
            return self.pending.pop(0)
        frame = self.t.recv_frame(timeout=timeout)
        if frame is None:
            return None
        try:
            return self.dec.decode(frame).message()
        except LinkError as e:
            return e

    def send(self, msg: Message) -> None:
        self.t.send_frame(self.enc.encode(msg))

    def wait_for(self, kind: type, timeout: float = 2.0, keep: list[Message] | None = None) -> Message:
        """Next message of that type; others go to keep (if given)."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            m = self._next(left)
            if isinstance(m, kind):
                return m
            if keep is not None and isinstance(m, Message):
                keep.append(m)
        raise AssertionError(f"no {kind.__name__} within {timeout} s")

    def drain(self, keep: list[Message]) -> None:
        """Everything that has arrived (waits at most ~1 ms for more)."""
        while (m := self._next(0.001)) is not None:
            if isinstance(m, Message):
                keep.append(m)

    def ping(self) -> Pong:
        self.send(Ping(time.monotonic_ns() // 1000))
        return self.wait_for(Pong)  # type: ignore[return-value]

    def close(self) -> None:
        self.t.close()


@pytest.fixture(scope="module")
def key_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, bytes]:
    key = secrets.token_bytes(32)
    path = tmp_path_factory.mktemp("key") / "link.key"
    path.write_text(key.hex() + "\n")
    return path, key


@pytest.fixture
def sim_and_peer(request: pytest.FixtureRequest, key_file: tuple[Path, bytes]) -> Iterator[tuple[SimProcess, Peer]]:
    mode, link = getattr(request, "param", ("lockstep", "pty"))
    with SimProcess(mode=mode, link=link, extra_args=["--key-file", str(key_file[0])]) as sim:
        if mode == "lockstep":
            sim.step([2048] * 5, LEVEL)
        peer = Peer(sim.link_address, key_file[1])
        try:
            yield sim, peer
        finally:
            peer.close()


def test_step_records_are_the_documented_layout() -> None:
    # Invariant: the records are exactly 56 and 32 bytes, little-endian, magic first, and the Python side
    # refuses a value the ADC cannot produce instead of sending it.
    rec = encode_step(7, [0, 1, 2, 3, 4095], LEVEL)
    assert len(rec) == STEP.size == 56 and rec[:4] == b"STEP" and rec[4:8] == (7).to_bytes(4, "little")
    assert rec[16:18] == (4095).to_bytes(2, "little") and rec[18:20] == b"\0\0"
    with pytest.raises(ValueError):
        encode_step(0, [4096, 0, 0, 0, 0], LEVEL)
    with pytest.raises(ValueError):
        encode_step(0, [0] * 5, [[float("nan"), 0, 0]] * 3)
    out = decode_outp(OUTP.pack(0x5054554F, 3, 9, bytes([1, 2, 3, 4, 254]), bytes([1, 0, 1, 0, 1]), 3, 0, 1 << 16, 0))
    assert (out.seq, out.tick, out.duty.tolist(), out.dir.tolist(), out.state, out.fault_flags) == (
        3, 9, [1, 2, 3, 4, 254], [1, 0, 1, 0, 1], 3, 1 << 16)
    with pytest.raises(SimError):
        decode_outp(b"STEP" + bytes(28))  # wrong magic
    with pytest.raises(SimError):
        decode_outp(b"OUTP" + bytes(27))  # short


@pytest.mark.parametrize("args, message", [
    (["--step", "/x", "--mode", "fast", "--unauthenticated"], "--mode must be lockstep or realtime"),
    (["--step", "/x"], "exactly one of --key-file"),
    (["--step", "/x", "--link", "tcp:70000", "--unauthenticated"],
     "--link must be pty, tcp:PORT (0..65535) or fd:N (a connected socket), not 'tcp:70000'"),
    (["--step", "/x", "--link", "fd:", "--unauthenticated"], "--link must be pty, tcp:PORT (0..65535) or fd:N"),
    (["--mode", "lockstep", "--unauthenticated"], "--step PATH is required"),
    (["--step", "/x", "--imu-hz", "-1", "--unauthenticated"], "--imu-hz must be"),
    (["--step", "/x", "--speed", "0", "--unauthenticated"], "--speed must be 0.1..100"),
])
def test_bad_command_line_is_refused_with_its_reason(args: list[str], message: str) -> None:
    # Invariant: a bad option stops the program before it opens anything, with a message naming the option.
    proc = subprocess.run([str(build_program()), *args], capture_output=True, text=True, timeout=10)
    assert proc.returncode == 2 and message in proc.stderr and proc.stdout == ""


def test_bad_key_file_is_refused(tmp_path: Path) -> None:
    # Invariant: a key that is not even-length hex is rejected, never truncated or used in part.
    bad = tmp_path / "k"
    bad.write_text("abc")
    proc = subprocess.run([str(build_program()), "--step", "/x", "--key-file", str(bad)], capture_output=True,
                          text=True, timeout=10)
    assert proc.returncode == 2 and "hex digits" in proc.stderr


@pytest.mark.parametrize("sim_and_peer", [("lockstep", "pty"), ("realtime", "pty"), ("lockstep", "tcp:0")],
                         indirect=True, ids=["lockstep-pty", "realtime-pty", "lockstep-tcp"])
def test_ping_is_answered_with_the_host_time(sim_and_peer: tuple[SimProcess, Peer]) -> None:
    # Invariant: every heartbeat ping is answered, in order, echoing the host time, in either mode, on a pty
    # or TCP. The round trip (issue bar: 50 ms) is a `make bench` figure (sim.ping_rtt_max_ms), not a verdict;
    # the 5 s wait is only a liveness bound, sized for a loaded 2-core machine. The sim answers even while
    # the plant is not stepping a lock-step sim.
    sim, peer = sim_and_peer
    feeder = None
    if sim.mode == "realtime":
        stop = threading.Event()

        def feed() -> None:
            while not stop.is_set():
                sim.send_step([2048] * 5, LEVEL)
                time.sleep(0.005)
        feeder = threading.Thread(target=feed, daemon=True)
        feeder.start()
    for k in range(20):
        t0 = time.monotonic_ns() // 1000 + k  # distinct even on a coarse clock
        peer.send(Ping(t0))
        pong = peer.wait_for(Pong, timeout=5.0)
        assert pong.host_time_us == t0
    if feeder:
        stop.set()
        feeder.join()


def test_lockstep_runs_one_tick_per_step() -> None:
    # Invariant: lock-step runs exactly one tick per STEP record (5000 records, tick 5000 at the end),
    # whatever the machine's load. Its speed (issue bar: >= 50x real time) is the `make bench` figure
    # sim.lockstep_realtime_factor, not a verdict here.
    with SimProcess(mode="lockstep", extra_args=["--unauthenticated"]) as sim:
        out = sim.step([2048] * 5, LEVEL)
        n = 5000
        for k in range(n):
            out = sim.step(resistive_adc(out), LEVEL)
            assert out.tick == k + 1


def test_realtime_ticks_at_100_hz_and_reports_jitter() -> None:
    # Invariant: real-time mode ticks from CLOCK_MONOTONIC at 100 Hz whatever the plant's pace (never
    # faster than the clock; one OUTP per tick) and reports its start lateness (p50 <= p99 <= max) in a
    # SIM STATS line. The lateness figures themselves (issue bar p99 < 5 ms) are `make bench` figures
    # (sim.rt_tick_late_*). Sized for a loaded 2-core machine: a starved sim may fall behind the clock
    # by any amount (how far is the bench figure), so only the clock's ceiling is a verdict: never more
    # than 15 ticks (its start-up) ahead of 100 Hz; free-running it would be hundreds ahead.
    args = ["--unauthenticated", "--stats-s", "1", "--rt-priority", "10"]  # SCHED_FIFO where permitted
    with SimProcess(mode="realtime", extra_args=args) as sim:
        sim.send_step([2048] * 5, LEVEL)
        t0 = time.monotonic()
        ticks = []
        while time.monotonic() - t0 < 2.0:
            sim.send_step([2048] * 5, LEVEL)  # plant at ~3 ms steps: faster than the sim ticks
            out = sim.recv_outputs(timeout_s=1.0)
            ticks.append(out.tick)
            time.sleep(0.003)
        elapsed = time.monotonic() - t0
    stats = sim.stats()
    assert stats["mode"] == "realtime"
    n = int(stats["ticks"])
    ceiling = 100 * elapsed + 15                  # ticks the wall clock allows
    assert 10 <= n <= ceiling, (n, ceiling)
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)  # one OUTP per tick, none repeated
    p50, p99, mx = (int(stats[k]) for k in ("late_p50_us", "late_p99_us", "late_max_us"))
    print(f"real-time tick lateness p50 {p50} us, p99 {p99} us, max {mx} us over {n} ticks")
    assert 0 <= p50 <= p99 <= mx


def test_bad_step_record_stops_the_sim_with_a_reason() -> None:
    # Invariant: a STEP record the ADC could not have produced is never ticked on; the sim stops and says why.
    with SimProcess(mode="lockstep", extra_args=["--unauthenticated"]) as sim:
        sim.step([2048] * 5, LEVEL)
        bad = bytearray(encode_step(1, [0] * 5, LEVEL))
        bad[8:10] = (5000).to_bytes(2, "little")
        sim.sock.sendall(bytes(bad))
        assert sim.proc.wait(5) == 1
    assert any("malformed STEP record" in line for line in sim.stderr_lines)


def test_commands_need_a_valid_mac(sim_and_peer: tuple[SimProcess, Peer], key_file: tuple[Path, bytes]) -> None:
    # Invariant: with a key configured, a batch without a tag or with a wrong key is rejected with its
    # reason and changes nothing; the same batch signed with the key and session is accepted.
    sim, peer = sim_and_peer
    forces = np.full((100, 5), 800.0, np.float32)
    start = sim.step([2048] * 5, LEVEL).tick + 10
    for enc, reason in ((Encoder(first_seq=100), Reason.MAC_REQUIRED),
                        (Encoder(Auth(b"wrong key, sixteen+", peer.enc.auth.session), first_seq=200), Reason.BAD_MAC)):
        peer.t.send_frame(enc.encode(ForceBatch(5, start, forces)))
        ack = peer.wait_for(Ack)
        assert ack.reason == reason
    peer.send(ForceBatch(5, start, forces))
    ack = peer.wait_for(Ack)
    assert (ack.reason, ack.batch_id) == (Reason.OK, 5)


def test_safe_hold_command_stops_drive_and_refuses_batches(sim_and_peer: tuple[SimProcess, Peer]) -> None:
    # Invariant: SAFE_HOLD takes effect at the next tick (duty 0 on every H-bridge) and later batches are
    # refused with SAFE_HOLD_ACTIVE until released.
    sim, peer = sim_and_peer
    out = sim.step([2048] * 5, LEVEL)
    peer.send(ForceBatch(1, out.tick + 2, np.full((100, 5), 1500.0, np.float32)))
    assert peer.wait_for(Ack).reason == Reason.OK
    for _ in range(30):
        out = sim.step(resistive_adc(out), LEVEL)
    assert out.duty.max() > 0
    peer.send(SafeHold(1, 2))
    assert peer.wait_for(Ack).reason == Reason.OK
    out = sim.step(resistive_adc(out), LEVEL)
    assert out.duty.max() == 0 and out.state == State.SAFE_HOLD
    peer.send(ForceBatch(2, out.tick + 5, np.full((100, 5), 1500.0, np.float32)))
    assert peer.wait_for(Ack).reason == Reason.SAFE_HOLD_ACTIVE


def test_imu_role_emits_samples_at_the_configured_rate(key_file: tuple[Path, bytes]) -> None:
    # Invariant: the IMU-node role turns the plant's accelerometer vectors into IMU-sample frames of the real
    # protocol, every 100/imu_hz ticks for each of the three IMUs: wire IMUs as a unit direction, the frame
    # IMU as (tilt, rotation); a vector far from 1 g is reported with MAGNITUDE_OK cleared.
    theta = np.deg2rad(30.0)
    acc = [[np.sin(theta), np.cos(theta), 0.0], [0.0, 1.0, 0.0], [np.sin(-0.1), np.cos(-0.1), 0.0]]
    with SimProcess(mode="lockstep", imu_hz=20, extra_args=["--key-file", str(key_file[0])]) as sim:
        sim.step([2048] * 5, acc)
        peer = Peer(sim.link_address, key_file[1])
        try:
            for _ in range(100):
                sim.step([2048] * 5, acc)
            for _ in range(20):
                sim.step([2048] * 5, [[0.0, 3.0, 0.0]] * 3)
            time.sleep(0.2)
            got: list[Message] = []
            peer.drain(got)
        finally:
            peer.close()
    imu = [m for m in got if isinstance(m, ImuSample)]
    per_node = {n: [m for m in imu if m.node_id == n] for n in range(3)}
    assert all(18 <= len(v) <= 26 for v in per_node.values()), {n: len(v) for n, v in per_node.items()}
    steady = [v[12] for v in per_node.values()]  # filter settled, before the 3 g phase
    assert np.allclose(steady[0].v, [np.cos(theta), np.sin(theta), 0.0], atol=1e-3) and steady[0].kind == 0
    assert np.allclose(steady[1].v, [1.0, 0.0, 0.0], atol=1e-3)
    assert steady[2].kind == 1 and abs(steady[2].v[1] - (-0.1)) < 1e-3 and abs(steady[2].v[0]) < 1e-3
    assert all(m.flags == 1 for m in steady)
    last = per_node[0][-1]
    assert last.flags == 0 and last.magnitude_g > 1.5  # shaken: flagged, last good direction kept
    assert np.allclose(last.v, steady[0].v, atol=1e-3)


def plant_step(sim: SimProcess, adc: object) -> Outputs:
    """One plant step in either mode: lock-step answers this record; in real time the next OUTP
    record (one per tick, read in order) is taken while the sim ticks on its own clock."""
    if sim.mode == "lockstep":
        return sim.step(adc, LEVEL)  # type: ignore[arg-type]
    sim.send_step(adc, LEVEL)  # type: ignore[arg-type]
    return sim.recv_outputs()


def waiting_outputs(sim: SimProcess) -> list[Outputs]:
    """Real time: the OUTP records already queued. On a loaded machine the host falls behind the sim's
    clock; deciding from the oldest unread record would send batches for ticks already past."""
    got: list[Outputs] = []
    while sim.mode == "realtime":
        try:
            got.append(sim.recv_outputs(timeout_s=0.0))
        except SimError:
            break
    return got


@pytest.mark.parametrize("sim_and_peer",
                         [("lockstep", "pty"), pytest.param(("realtime", "pty"), marks=pytest.mark.slow)],
                         indirect=True, ids=["lockstep", "realtime"])
def test_ten_batches_apply_at_their_ticks_then_safe_hold(sim_and_peer: tuple[SimProcess, Peer]) -> None:
    # Invariant (issue bar): ten streamed batches each apply from exactly their stated tick, point i at
    # start + i (telemetry shows batch id, index and the set-point of that point), back to back with zero
    # underruns; when streaming stops (heartbeats go on) the controller holds the last point for the
    # documented HOLD_TIMEOUT_MS (read over the link), then enters safe-hold: no drive, flagged UNDERRUN.
    # The same in real time (100 Hz on the sim's clock, ~12 s), where the harness streams as on the bench;
    # sized for a loaded 2-core machine: the host decides from the newest tick it has (waiting_outputs) and
    # sends each batch 0.9 s ahead there (0.5 s in lock-step, where the sim waits for it).
    sim, peer = sim_and_peer
    peer.send(ConfigGet(Param.HOLD_TIMEOUT_MS))
    hold_ticks = round(peer.wait_for(ConfigValue).value / 10)
    assert hold_ticks > 0
    out = plant_step(sim, [2048] * 5)
    # each batch sent ahead of its start (less than a batch: one may wait in the buffer), as the planner streams
    n_batches, lead = 10, (90 if sim.mode == "realtime" else 50)
    first = out.tick + lead + 10
    starts = [first + 100 * k for k in range(n_batches)]
    end = starts[-1] + 99
    point = np.arange(100, dtype=np.float32)[:, None]
    motor = np.arange(5, dtype=np.float32)[None, :]

    def forces(k: int) -> np.ndarray:  # every (batch, point, motor) has its own set-point, 600..1700 N
        return 600.0 + 100.0 * k + point + motor

    telemetry: list[Message] = []
    outputs: list[Outputs] = []
    sent, pinged = 0, -1
    while out.tick < end + hold_ticks + 20:
        if out.tick // 20 != pinged:  # heartbeat at 5 Hz, as a host does, so the link watchdog stays fed
            pinged = out.tick // 20
            peer.send(Ping(out.tick))
        if sent < n_batches and out.tick >= starts[sent] - lead:
            peer.send(ForceBatch(sent + 1, starts[sent], forces(sent)))
            ack = peer.wait_for(Ack, keep=telemetry)
            assert (ack.reason, ack.batch_id) == (Reason.OK, sent + 1)
            sent += 1
        out = plant_step(sim, resistive_adc(out))
        outputs.append(out)
        if (late := waiting_outputs(sim)):
            outputs.extend(late)
            out = late[-1]
        peer.drain(telemetry)
    time.sleep(0.1)
    peer.drain(telemetry)
    tel = {m.tick: m for m in telemetry if isinstance(m, Telemetry)}
    ticks = sorted(tel)
    assert ticks == list(range(ticks[0], ticks[-1] + 1)), "telemetry lost a tick"
    assert tel[first - 1].batch_index == NO_INDEX and tel[first - 1].state == State.IDLE
    for k, s in enumerate(starts):
        for i in range(100):
            t = tel[s + i]
            assert (t.batch_id, t.batch_index) == (k + 1, i), (k, i, t)
            assert np.allclose(t.target_force_n, forces(k)[i]), (k, i)
            assert t.state == State.RUNNING and t.underruns == 0 and t.fault_flags == 0, t
    assert tel[end + 1].underruns == 1 and tel[end + 1].state == State.HOLDING
    safe = [t for t in ticks if t > end and tel[t].state == State.SAFE_HOLD]
    assert safe and safe[0] <= end + hold_ticks + 1, (safe[:1], end, hold_ticks)
    assert all(tel[t].state == State.SAFE_HOLD for t in ticks if t >= safe[0])
    assert tel[safe[0]].fault_flags & UNDERRUN_BIT
    assert all(o.duty.max() == 0 and o.state == State.SAFE_HOLD for o in outputs if o.tick >= safe[0])
    assert max(o.duty.max() for o in outputs if first <= o.tick <= end) > 0  # it did drive meanwhile


def test_link_silence_ends_in_safe_hold_within_the_link_timeout(sim_and_peer: tuple[SimProcess, Peer]) -> None:
    # Invariant: with a batch still running, a link that goes silent (no frame at all) stops the drive
    # after LINK_TIMEOUT_MS (set over the link to 0.5 s, shorter than the batch), flagged LINK_LOSS,
    # before the batch would have run out.
    sim, peer = sim_and_peer
    peer.send(ConfigSet(Param.LINK_TIMEOUT_MS, 500.0))
    assert peer.wait_for(ConfigValue).value == 500.0
    sim.step([2048] * 5, LEVEL)  # a new configuration is in force from the next tick
    peer.send(ConfigGet(Param.LINK_TIMEOUT_MS))
    timeout_ticks = round(peer.wait_for(ConfigValue).value / 10)
    assert timeout_ticks == 50
    out = sim.step([2048] * 5, LEVEL)
    start = out.tick + 2
    peer.send(ForceBatch(1, start, np.full((100, 5), 900.0, np.float32)))
    assert peer.wait_for(Ack).reason == Reason.OK
    fed_at = out.tick + 1  # the first tick after the last frame
    outputs = []
    while out.tick < start + 99:
        out = sim.step(resistive_adc(out), LEVEL)
        outputs.append(out)
    stopped = [o.tick for o in outputs if o.state == State.SAFE_HOLD]
    assert stopped and stopped[0] <= fed_at + timeout_ticks + 1 and stopped[0] < start + 99, (stopped[:1], fed_at)
    assert all(o.duty.max() == 0 for o in outputs if o.tick >= stopped[0])
    assert outputs[-1].fault_flags & (1 << 15)


def test_adc_table_from_storage_is_used_and_a_corrupt_one_refused(tmp_path: Path,
                                                                  key_file: tuple[Path, bytes]) -> None:
    # Invariant: --storage stands in for NVS: a valid adc_lut image is what converts the raw readings (a
    # table reading 40 mV high shows as +1 A at mid-scale), and a corrupt image stops the program with
    # its reason instead of being applied.
    from hil.plant.adc_calibration import KNOT_STEP, KNOTS, table_image
    knots = np.arange(KNOTS) * KNOT_STEP / 4095 * 3.3 + 0.040
    image = tmp_path / "nvs.bin"
    image.write_bytes(table_image(np.minimum(knots, 6.5)))
    with SimProcess(mode="lockstep", extra_args=["--key-file", str(key_file[0]), "--storage", str(image)]) as sim:
        sim.step([2048] * 5, LEVEL)
        peer = Peer(sim.link_address, key_file[1])
        try:
            for _ in range(120):  # fill the 100-sample filters
                sim.step([2048] * 5, LEVEL)
            got: list[Message] = []
            time.sleep(0.05)
            peer.drain(got)
        finally:
            peer.close()
    tel = [m for m in got if isinstance(m, Telemetry)]
    assert np.allclose(tel[-1].current_a, 1.0, atol=0.05), tel[-1].current_a
    corrupt = bytearray(image.read_bytes())
    corrupt[20] ^= 0xFF
    image.write_bytes(bytes(corrupt))
    proc = subprocess.run([str(build_program()), "--step", str(tmp_path / "none.sock"), "--unauthenticated",
                           "--storage", str(image)], capture_output=True, text=True, timeout=10)
    assert proc.returncode == 2 and "ADC table" in proc.stderr and "rejected" in proc.stderr


def test_link_backlog_drains_while_the_plant_pauses(key_file: tuple[Path, bytes]) -> None:
    # Invariant: telemetry queued faster than the pty takes it (a burst of lock-step ticks while the host
    # is not reading) is delivered whole, in order and promptly once the host reads, although the plant
    # has stopped stepping: the sim must not wait for new input to flush. How promptly (~30 ms; a sim that
    # waited for its 100 ms poll timeouts takes ~300 ms) is the `make bench` figure sim.backlog_drain_ms;
    # the 10 s bound here is only liveness, sized for a loaded 2-core machine.
    with SimProcess(mode="lockstep", imu_hz=0, extra_args=["--key-file", str(key_file[0])]) as sim:
        sim.step([2048] * 5, LEVEL)
        peer = Peer(sim.link_address, key_file[1])
        try:
            for _ in range(600):  # ~57 kB of telemetry: more than the pty buffers, less than the sim's 64 kB
                last = sim.step([2048] * 5, LEVEL)
            got: list[Message] = []
            t0 = time.monotonic()
            while time.monotonic() - t0 < 10.0 and not any(isinstance(m, Telemetry) and m.tick == last.tick
                                                           for m in got[-5:]):
                peer.drain(got)
        finally:
            peer.close()
    ticks = [m.tick for m in got if isinstance(m, Telemetry)]
    assert ticks and ticks[-1] == last.tick, (ticks[-3:], last.tick)
    assert ticks == list(range(ticks[0], last.tick + 1))  # none lost, none reordered
