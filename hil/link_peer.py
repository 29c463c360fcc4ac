"""A link peer in its own process: a controller stand-in that answers frames,
and the host-side exercise that drives it. Used by the transport tests, and by
hand to check a cable or bridge:

    python -m hil.link_peer serve ADDRESS --key-hex HEX [--session N]
    python -m hil.link_peer exercise ADDRESS --key-hex HEX    # prints a JSON result

serve ADDRESS: tcp-listen:HOST:PORT (PORT 0 picks one), pty (creates a pty pair
and serves its master side), or can:INTERFACE:CHANNEL (as node CONTROLLER).
It prints one line `READY <address for the host>` when it can be reached.

The stand-in validates every frame as the firmware does and answers each with
an ACK naming the frame and the reason (OK or the rejection), echoes an
accepted FORCE_BATCH back as its own tagged FORCE_BATCH, answers PING with PONG,
and exits after --idle seconds without traffic.
"""
from __future__ import annotations

import argparse
import json
import os
import select
import socket
import sys
import threading
import time

import numpy as np

from host_tools.link.codec import (
    Ack, Auth, Decoder, Encoder, ForceBatch, Frame, LinkError, Ping, Pong, Reason,
)
from host_tools.link.transport import CanTransport, Transport, TcpTransport, _StreamTransport, open_transport


class FdTransport(_StreamTransport):
    """A byte stream on a file descriptor (the master side of a pty)."""

    def __init__(self, fd: int) -> None:
        super().__init__()
        self._fd = fd

    def _send(self, frame: bytes) -> None:
        view = memoryview(frame)
        while view:
            view = view[os.write(self._fd, view):]

    def _read(self, timeout: float) -> bytes:
        ready, _, _ = select.select([self._fd], [], [], timeout)
        return os.read(self._fd, 65536) if ready else b""

    def close(self) -> None:
        os.close(self._fd)


def _open_server(address: str) -> tuple[Transport, str]:
    """(transport, address the host should use); blocks for a TCP client."""
    kind, _, rest = address.partition(":")
    if kind == "tcp-listen":
        host, _, port = rest.rpartition(":")
        srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind((host, int(port)))
        srv.listen(1)
        print(f"READY {host}:{srv.getsockname()[1]}", flush=True)
        conn, _ = srv.accept()
        srv.close()
        return TcpTransport("", 0, sock=conn), ""
    if kind == "pty":
        import tty

        master, slave = os.openpty()
        tty.setraw(slave)
        name = os.ttyname(slave)
        print(f"READY serial:{name}", flush=True)
        return FdTransport(master), name
    if kind == "can":
        interface, _, channel = rest.partition(":")
        t = CanTransport(interface, channel, node="CONTROLLER")
        print(f"READY {address}", flush=True)
        return t, address
    raise ValueError(f"peer: cannot serve {address!r}")


def serve(address: str, auth: Auth, idle_s: float) -> int:
    transport, _ = _open_server(address)
    dec, enc = Decoder(auth), Encoder(auth, first_seq=1)
    last = time.monotonic()
    with transport:
        while time.monotonic() - last < idle_s:
            try:
                wire = transport.recv_frame(timeout=0.2)
            except LinkError as e:  # a broken CAN transfer: nothing to name
                transport.send_frame(enc.encode(Ack(0, e.reason, 0)))
                continue
            except ConnectionError:
                return 0
            if wire is None:
                continue
            last = time.monotonic()
            for item in dec.feed(wire):
                for reply in _answer(item, auth.session, dec.replay.reported_top):
                    transport.send_frame(enc.encode(reply))
    return 0


def _answer(item: Frame | LinkError, session: int, seq_top: int) -> list:
    if isinstance(item, LinkError):
        return [Ack(item.msg_type, item.reason, item.seq)]
    try:
        msg = item.message()
    except LinkError as e:
        return [Ack(item.msg_type, e.reason, item.seq)]
    if isinstance(msg, ForceBatch):
        return [Ack(item.msg_type, Reason.OK, item.seq, msg.batch_id), msg]
    if isinstance(msg, Ping):
        pong = Pong(msg.host_time_us, time.monotonic_ns() // 1000, 0, session, seq_top)
        return [Ack(item.msg_type, Reason.OK, item.seq), pong]
    return [Ack(item.msg_type, Reason.OK, item.seq)]


# ---- host side ---------------------------------------------------------------
def _replies(transport: Transport, dec: Decoder, count: int, timeout: float = 10.0) -> list:
    out: list = []
    deadline = time.monotonic() + timeout
    while len(out) < count and time.monotonic() < deadline:
        wire = transport.recv_frame(timeout=max(deadline - time.monotonic(), 0.01))
        if wire is None:
            break
        for item in dec.feed(wire):
            out.append(item.message() if isinstance(item, Frame) else item)
    return out


def _ack(items: list) -> dict:
    acks = [m for m in items if isinstance(m, Ack)]
    if len(acks) != 1:
        return {"error": f"expected one ACK, got {items!r}"}
    a = acks[0]
    return {"type": int(a.acked_type), "seq": a.acked_seq, "reason": Reason(a.reason).name, "batch_id": a.batch_id}


def exercise(transport: Transport, auth: Auth) -> dict:
    """Round-trips a 100 x 5 batch, then sends a wrong-MAC frame, a replay and an
    untagged batch; returns what the peer answered to each."""
    enc, dec = Encoder(auth, first_seq=1000), Decoder(auth)
    result: dict = {}
    t0 = time.monotonic_ns() // 1000
    transport.send_frame(enc.encode(Ping(t0)))
    got = _replies(transport, dec, 2)
    result["ping"] = _ack(got)
    result["pong_echo_ok"] = any(isinstance(m, Pong) and m.host_time_us == t0 for m in got)
    rng = np.random.default_rng(4)
    forces = rng.uniform(-3000.0, 3000.0, size=(100, 5)).astype(np.float32)
    batch = ForceBatch(0xB0B, 123456, forces)
    wire = enc.encode(batch)
    transport.send_frame(wire)
    got = _replies(transport, dec, 2)
    result["batch"] = _ack(got)
    echoed = [m for m in got if isinstance(m, ForceBatch)]
    result["batch_echo_equal"] = bool(echoed) and echoed[0] == batch
    result["batch_frame_bytes"] = len(wire)
    wrong = Encoder(Auth(b"an attacker's guess", auth.session), first_seq=5000)
    transport.send_frame(wrong.encode(ForceBatch(666, 0, forces)))
    result["wrong_mac"] = _ack(_replies(transport, dec, 1))
    transport.send_frame(wire)  # the same bytes again
    result["replay"] = _ack(_replies(transport, dec, 1))
    transport.send_frame(Encoder(None, first_seq=6000).encode(ForceBatch(667, 0, forces)))
    result["untagged"] = _ack(_replies(transport, dec, 1))
    result["threads"] = exercise_threads(transport, auth)
    return result


def exercise_threads(transport: Transport, auth: Auth, batches: int = 10, pings: int = 300,
                     timeout_s: float = 60.0) -> dict:
    """One writer thread sends batches and pings as fast as it can while one reader thread
    receives every answer with short recv timeouts (the Rig's pattern). Returns what arrived
    and any exception either thread raised; all answers arrive intact when the transport is
    safe for one reader and one writer."""
    enc, dec = Encoder(auth, first_seq=7000), Decoder(auth)
    forces = np.linspace(-2500.0, 2500.0, 500, dtype=np.float32).reshape(100, 5)
    sent = [ForceBatch(0xC000 + k, 1000 + k, forces) for k in range(batches)]
    plan = [m for k in range(batches) for m in (sent[k], *(Ping(k * 1000 + j) for j in range(pings // batches)))]
    expected = 2 * len(plan)  # ACK + echo per batch, ACK + PONG per ping
    errors: list[str] = []
    got: list = []
    writer_done = threading.Event()

    def writer() -> None:
        try:
            for msg in plan:
                transport.send_frame(enc.encode(msg))
        except Exception as e:  # noqa: BLE001 - reported to the caller
            errors.append(f"writer: {e!r}")
        finally:
            writer_done.set()

    def reader() -> None:
        deadline = time.monotonic() + timeout_s
        try:
            while len(got) < expected and time.monotonic() < deadline:
                wire = transport.recv_frame(timeout=0.002)
                if wire is not None:
                    got.extend(x.message() if isinstance(x, Frame) else x for x in dec.feed(wire))
        except Exception as e:  # noqa: BLE001 - reported to the caller
            errors.append(f"reader: {e!r}")

    threads = [threading.Thread(target=reader), threading.Thread(target=writer)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout_s + 5.0)
    echoes = [m for m in got if isinstance(m, ForceBatch)]
    return {"errors": errors, "writer_done": writer_done.is_set(),
            "acks_ok": sum(1 for m in got if isinstance(m, Ack) and m.reason == Reason.OK),
            "rejections": sum(1 for m in got if not isinstance(m, (Ack, ForceBatch, Pong)))
            + sum(1 for m in got if isinstance(m, Ack) and m.reason != Reason.OK),
            "pongs": sum(1 for m in got if isinstance(m, Pong)),
            "batch_echoes_equal": echoes == sent, "expected_acks": len(plan),
            "expected_pongs": sum(1 for m in plan if isinstance(m, Ping))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hil.link_peer", description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", choices=["serve", "exercise"])
    ap.add_argument("address")
    ap.add_argument("--key-hex", required=True, help="pre-shared key (test keys only; never commit real ones)")
    ap.add_argument("--session", type=int, default=0)
    ap.add_argument("--idle", type=float, default=15.0, help="serve: exit after this many idle seconds")
    args = ap.parse_args(argv)
    auth = Auth(bytes.fromhex(args.key_hex), args.session)
    if args.mode == "serve":
        return serve(args.address, auth, args.idle)
    with open_transport(args.address) as t:
        print(json.dumps(exercise(t, auth)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
