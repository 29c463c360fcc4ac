"""Link attacks: what someone on the path or on the network tries, refused over TCP, nothing changed.

Against the controller's TCP link (the virtual rig in real time on a loopback port for `sim`, or a
`tcp:` bench address), as issue 16 found them: unsigned PINGs injected into the host's stream (no
key needed, the same bytes each time) must not keep a drive alive: safe-hold at the link timeout
while the batch has points left; a SAFE_HOLD release held back and delivered after a newer hold is
refused and the hold stays; one signed frame at sequence 0xFFFFFFFF is refused and the host's
numbers go on; floods (200 kB of minimal invalid frames and 10,000 valid unsigned PINGs in the
host's stream, 200 kB of junk from a second connection) leave the tick lateness, measured from the
firmware's own telemetry timestamps, within its normal range and get answers no larger than
themselves; a 1-byte key is refused by the host (and by the sim program on the virtual rig); a
second, unauthenticated connection gets discovery PONGs, does not drop the host and is closed
after the claim timeout; a host that takes over with the key does, and a host that reconnects
after a torn frame gets no reject for it.
"""
from __future__ import annotations

import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from host_tools.link import (Decoder, Encoder, FaultBit, ForceBatch, Param, Ping, Pong, Reason, SafeHold, State,
                             Telemetry)
from host_tools.session import RigError, Session
from hil.rig import open_rig
from hil.scenarios import Options, Report
from hil.scenarios._common import start_holding
from hil.sim_process import TICK_US, build_program
from hil.virtual_rig import VirtualRig

LINK_TIMEOUT_MS = 500.0
# The host dates its last batch by the telemetry it has read, which on a loaded machine can lag the
# controller by a few hundred ms: safe-hold may look that much later (the attack kept driving until
# the batch ran out, which the points-left check catches whatever the lag).
LATE_READ_TICKS = 40
CLAIM_TIMEOUT_S = 5.0              # the sim's and the bridge's: an unauthenticated connection is closed then
FLOOD_BYTES = 200_000
PING_FLOOD = 10_000
ACK_WIRE_BYTES = 26
# Lateness under a flood may exceed the quiet baseline by this much: a loaded 2-core machine has
# spikes of its own, and the harness sending the flood competes for the same cores (measured here
# up to +16 ms p99 with the machine shared by other jobs). The attacks made ticks 260 ms and 1.73 s
# late.
LATE_P99_SLACK_MS = 25.0
LATE_MAX_SLACK_MS = 100.0


def _open(opts: Options) -> tuple[Session, VirtualRig | None]:
    if opts.address.startswith("sim"):
        return open_rig("sim:realtime", rig_config=opts.rig_config, seed=opts.seed, sim_link="tcp:0")
    if opts.address.startswith("tcp:"):
        return opts.open_rig()
    raise RigError(f"link_attacks needs a TCP link: --rig sim or tcp:HOST:PORT, not {opts.address}")


def _host_port(rig: Session) -> tuple[str, int]:
    """The controller's TCP address (for the virtual rig, its loopback port, not `sim`)."""
    host, _, port = rig.link_address.removeprefix("tcp:").rpartition(":")
    return host, int(port)


def _lateness_ms(tel: list[Telemetry]) -> np.ndarray:
    """How late each tick started, ms, from the firmware's own stamps: timestamp minus the tick's
    place on the 10 ms schedule. Compare differences only (a board's clock offset is unknown)."""
    late = np.array([t.timestamp_us - t.tick * TICK_US for t in tel], dtype=np.float64)
    return late / 1000.0


def _signed_round_trip(rig: Session) -> int:
    """A signed PING after everything sent before it on the same stream: when its PONG is back, the
    controller has worked through what was queued. Returns the tick then."""
    rig.ping(timeout_s=20.0)
    return rig.next_tick()


def _attacker(host: str, port: int) -> socket.socket:
    s = socket.create_connection((host, port), timeout=5.0)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def _read_for(s: socket.socket, seconds: float) -> tuple[bytes, bool]:
    """What arrives on s within `seconds`, and whether the peer closed it."""
    got, end = b"", time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        s.settimeout(left)
        try:
            chunk = s.recv(65536)
        except (socket.timeout, TimeoutError):
            break
        except OSError:
            return got, True
        if not chunk:
            return got, True
        got += chunk
    return got, False


def _unsigned_pings_do_not_extend_drive(rep: Report, rig: Session, opts: Options) -> None:
    timeout_ticks = int(round(rig.config_set(Param.LINK_TIMEOUT_MS, LINK_TIMEOUT_MS) / 10.0))
    start_holding(rig, seconds=0.5 if opts.quick else 1.0)
    last = rig.batches[-1]
    ping = Encoder(None, first_seq=7).encode(Ping(0xA77AC))      # the same bytes every time
    start, safe, sent = rig.next_tick(), None, 0
    while safe is None and rig.next_tick() < start + timeout_ticks + 150:
        rig.send_raw(ping)
        sent += 1
        rig.wait_ticks(10)
        safe = next((t for t in rig.telemetry_since(start) if t.state == State.SAFE_HOLD), None)
    left = last.start_tick + last.n_points - safe.tick if safe else None
    rep.add("unsigned PINGs do not extend drive",
            safe is not None and bool(safe.fault_flags & FaultBit.LINK_LOSS)
            and -3 <= safe.tick - last.sent_tick - timeout_ticks <= LATE_READ_TICKS and left is not None and left > 0,
            link_timeout_ticks=timeout_ticks, unsigned_pings_sent=sent,
            ticks_from_last_signed_frame=(safe.tick - last.sent_tick) if safe else None,
            batch_points_left_at_safe_hold=left)


def _reordered_release_refused(rep: Report, rig: Session) -> None:
    release_seq = rig.take_seq()
    release = rig.encode(SafeHold(0, 2), seq=release_seq)      # held back by someone on the path
    hold_seq = rig.take_seq()
    rig.send_raw(rig.encode(SafeHold(1, 2), seq=hold_seq))
    hold_ack = rig.wait_ack(hold_seq)
    rig.send_raw(release)
    release_ack = rig.wait_ack(release_seq)
    after = rig.wait_ticks(20)
    held = (after.state == State.SAFE_HOLD and bool(after.fault_flags & FaultBit.COMMANDED_HOLD)
            and all(d == 0 for d in after.duty))
    rep.add("a reordered release after a hold is refused, the hold stays",
            hold_ack.reason == Reason.OK and release_ack.reason == Reason.STALE_SEQUENCE and held,
            hold=hold_ack.reason.name, late_release=release_ack.reason.name, state_after=int(after.state))
    far = rig.encode(SafeHold(0, 2), seq=0xFFFFFFFF)
    rig.send_raw(far)
    far_ack = rig.wait_ack(0xFFFFFFFF)
    still = rig.wait_ticks(5)
    release_now = rig.safe_hold(False)                          # the host's own next number
    rep.add("one frame at sequence 0xFFFFFFFF is refused, normal numbers go on",
            far_ack.reason == Reason.SEQUENCE_JUMP and still.state == State.SAFE_HOLD
            and release_now.reason == Reason.OK,
            far_frame=far_ack.reason.name, next_command=release_now.reason.name)


def _flood_case(rep: Report, rig: Session, name: str, base: np.ndarray, send) -> dict[str, float]:  # type: ignore[no-untyped-def]
    acks0 = rig.acks_received()
    t0 = rig.next_tick()
    info = send()
    t1 = _signed_round_trip(rig)
    rig.wait_ticks(10)
    tel = [t for t in rig.telemetry_since(t0) if t.tick <= t1 + 10]
    late = _lateness_ms(tel) - base.min()
    p99, worst = float(np.percentile(late, 99)), float(late.max())
    b99, bmax = float(np.percentile(base - base.min(), 99)), float((base - base.min()).max())
    answers = rig.acks_received() - acks0
    ok = (p99 <= b99 + LATE_P99_SLACK_MS and worst <= bmax + LATE_MAX_SLACK_MS
          and answers * ACK_WIRE_BYTES <= info.get("bytes_in", 0) and info.get("ok", True))
    rep.add(name, ok, ticks=len(tel), late_p99_ms=p99, late_max_ms=worst, quiet_late_p99_ms=b99,
            quiet_late_max_ms=bmax, overruns=int(np.sum(late >= 10.0)), reject_acks=answers,
            **{k: v for k, v in info.items() if k != "ok"})
    return info


def _floods(rep: Report, rig: Session) -> None:
    rig.wait_ticks(20)
    t0 = rig.next_tick()
    rig.wait_ticks(200)                                         # 2 s of quiet ticks: the baseline
    base = _lateness_ms(rig.telemetry_since(t0))
    minimal = b"\x01\x00" * (FLOOD_BYTES // 2)                  # 100,000 frames shorter than a header

    def invalid() -> dict[str, float]:
        rig.send_raw(minimal)
        return {"bytes_in": len(minimal)}
    _flood_case(rep, rig, "200 kB of invalid frames: ticks on time, no answer larger than the input", base, invalid)

    marker = 0x5EED_0000_0000

    ping_flood = b"".join(Encoder(None, first_seq=i).encode(Ping(marker + i)) for i in range(PING_FLOOD))

    def pings() -> dict[str, float]:
        wire = ping_flood                                       # built beforehand: the host's CPU is not the test
        n0 = rig.next_tick()
        rig.send_raw(wire)
        t1 = _signed_round_trip(rig)
        pongs = [p for _, p in rig._inbox.pongs if marker <= p.host_time_us < marker + PING_FLOOD]
        # at most one PONG a tick to unsigned PINGs (the deque keeps 64: more would show as 64)
        return {"bytes_in": len(wire), "pongs": len(pongs), "ticks_taken": t1 - n0,
                "ok": len(pongs) < 64 and len(pongs) <= t1 - n0 + 2}
    _flood_case(rep, rig, "10,000 unsigned PINGs: ticks on time, at most one PONG a tick", base, pings)

    host, port = _host_port(rig)

    junk = (b"\x00" + bytes([38]) + b"\x27" * 37 + b"\x00") * (FLOOD_BYTES // 40)

    def second_connection() -> dict[str, float]:
        s = _attacker(host, port)
        try:
            s.sendall(junk)
            back, closed = _read_for(s, 1.0)
        finally:
            s.close()
        return {"bytes_in": len(junk), "bytes_back": len(back), "ok": len(back) <= len(junk)}
    _flood_case(rep, rig, "200 kB of junk from a second connection: ticks on time, host kept", base,
                second_connection)


def _second_connection(rep: Report, rig: Session) -> None:
    host, port = _host_port(rig)
    s = _attacker(host, port)
    connected = time.monotonic()
    try:
        s.sendall(Encoder(None, first_seq=1).encode(Ping(4242)))
        back, _ = _read_for(s, 1.0)
        pongs = [f.message() for f in Decoder(None).feed(back) if not isinstance(f, Exception)]
        pongs = [m for m in pongs if isinstance(m, Pong) and m.host_time_us == 4242]
        before = rig.next_tick()
        rig.ping()                                              # the host is still the host
        host_ok = rig.wait_ticks(20).tick > before
        _, closed = _read_for(s, CLAIM_TIMEOUT_S + 3.0)
        closed_after = time.monotonic() - connected
    finally:
        s.close()
    rep.add("a second unauthenticated connection does not drop the host",
            bool(pongs) and pongs[0].session == rig.auth.session and host_ok,
            discovery_pong=bool(pongs), host_still_answers=host_ok)
    rep.add("an idle unauthenticated connection is closed", closed and closed_after <= CLAIM_TIMEOUT_S + 2.5,
            closed=closed, closed_after_s=round(closed_after, 2), claim_timeout_s=CLAIM_TIMEOUT_S)


def _short_key(rep: Report, rig: Session, vrig: VirtualRig | None) -> None:
    host, port = _host_port(rig)
    try:
        Session(f"tcp:{host}:{port}", b"\x01", configure=False).close()
        host_msg = None
    except RigError as exc:
        host_msg = str(exc)
    sim_msg, sim_rc = None, None
    if vrig is not None:                                        # the controller's own check
        with tempfile.TemporaryDirectory() as d:
            key = Path(d) / "k"
            key.write_text("01\n")
            p = subprocess.run([str(build_program()), "--step", str(Path(d) / "none"), "--key-file", str(key)],
                               capture_output=True, text=True, timeout=20)
            sim_rc, sim_msg = p.returncode, p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
    rep.add("a 1-byte key is refused",
            host_msg is not None and "1 bytes" in host_msg
            and (vrig is None or (sim_rc == 2 and "32..128 hex digits" in (sim_msg or ""))),
            host=host_msg, sim_exit=sim_rc, sim=sim_msg)


def _takeover_and_torn_frame(rep: Report, rig: Session) -> None:
    host, port = _host_port(rig)
    address = f"tcp:{host}:{port}"
    key = rig.auth.key
    with Session(address, key, configure=False) as second:      # pending until its first signed frame
        second.ping()
        time.sleep(0.3)
        try:
            rig.ping(timeout_s=1.0)
            first_dropped = False
        except (RigError, OSError):
            first_dropped = True
        batch = second.encode(ForceBatch(1, second.next_tick() + 50, np.full((100, 5), 600.0, np.float32)))
        second.send_raw(batch[: len(batch) // 2])               # torn: the connection goes away mid-frame
    with Session(address, key, configure=False) as third:
        third.ping()
        third.config_get(Param.KP)
        time.sleep(0.2)
        stale = [a for a in third._inbox.ack_log if a.reason != Reason.OK]
    rep.add("a host with the key takes over", first_dropped, first_host_dropped=first_dropped)
    rep.add("no stale reject for a previous connection's torn frame", not stale,
            rejects_seen=str([a.reason.name for a in stale]))


def run(opts: Options) -> Report:
    rep = Report("link_attacks")
    try:
        rig, vrig = _open(opts)
    except RigError as exc:
        rep.add("open a TCP link", False, error=str(exc))
        return rep
    with rig:
        old = rig.config_get(Param.LINK_TIMEOUT_MS)
        try:
            _unsigned_pings_do_not_extend_drive(rep, rig, opts)
            rig.safe_hold(True)                                 # configuration is refused while driving
            rig.wait_ticks(2)
            rig.config_set(Param.LINK_TIMEOUT_MS, old)
            rig.safe_hold(False)
            _reordered_release_refused(rep, rig)
            _floods(rep, rig)
            _second_connection(rep, rig)
            _short_key(rep, rig, vrig)
        finally:
            if rig.config_get(Param.LINK_TIMEOUT_MS) != old:
                rig.safe_hold(True)
                rig.wait_ticks(2)
                rig.config_set(Param.LINK_TIMEOUT_MS, old)
                rig.safe_hold(False)
        _takeover_and_torn_frame(rep, rig)
    return rep
