"""End-to-end link tests over each transport, between two processes.

A controller stand-in (`python -m hil.link_peer serve`) runs in its own process;
this side drives it through host_tools.link.open_transport. Each transport must carry
a full 100 x 5 batch both ways unchanged, the peer must reject a wrong MAC
and a replayed sequence number with their reason codes, and the transport must
work with one reader and one writer thread at once.
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from host_tools.link import Auth, Encoder, Ping, open_transport
from hil.link_peer import exercise

TOP = Path(__file__).resolve().parents[2]
KEY_HEX = "c0ffee" * 10  # test key only
AUTH = Auth(bytes.fromhex(KEY_HEX))


@contextmanager
def peer(address: str, prefix: tuple[str, ...] = ()) -> Iterator[str]:
    """Starts the stand-in serving address; yields the address the host should open."""
    proc = subprocess.Popen([*prefix, sys.executable, "-m", "hil.link_peer", "serve", address,
                             "--key-hex", KEY_HEX, "--idle", "20"],
                            cwd=TOP, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        if not line.startswith("READY "):
            proc.kill()
            raise AssertionError(f"peer did not start: {line!r} {proc.stderr.read() if proc.stderr else ''}")
        yield line.split(" ", 1)[1].strip()
    finally:
        if proc.poll() is None:
            proc.terminate()
        proc.wait(timeout=10)


def check(result: dict) -> None:
    assert result["ping"]["reason"] == "OK" and result["pong_echo_ok"]
    assert result["batch"] == {"type": 1, "seq": 1001, "reason": "OK", "batch_id": 0xB0B}
    assert result["batch_echo_equal"] and result["batch_frame_bytes"] > 2000
    assert result["wrong_mac"] == {"type": 1, "seq": 5000, "reason": "BAD_MAC", "batch_id": 0}
    assert result["replay"] == {"type": 1, "seq": 1001, "reason": "STALE_SEQUENCE", "batch_id": 0}
    assert result["untagged"] == {"type": 1, "seq": 6000, "reason": "MAC_REQUIRED", "batch_id": 0}
    # One reader and one writer thread on the same transport: no exception in either (TCP used
    # to raise BlockingIOError from a shared settimeout), every answer intact, none lost.
    th = result["threads"]
    assert th["errors"] == [] and th["writer_done"]
    assert th["acks_ok"] == th["expected_acks"] and th["rejections"] == 0
    assert th["pongs"] == th["expected_pongs"] > 0 and th["batch_echoes_equal"]


def test_tcp_loopback():
    # Invariant: over TCP a batch round-trips unchanged; wrong MAC, replay and a missing MAC are refused by reason.
    with peer("tcp-listen:127.0.0.1:0") as hostport, open_transport(f"tcp:{hostport}") as t:
        check(exercise(t, AUTH))


def test_serial_socket_url():
    # Invariant: the same over pyserial's socket:// URL (serial_for_url).
    with peer("tcp-listen:127.0.0.1:0") as hostport, open_transport(f"serial:socket://{hostport}") as t:
        check(exercise(t, AUTH))


def test_serial_pty_pair():
    # Invariant: the same over a real tty (pty pair; the peer holds the master side).
    with peer("pty") as address, open_transport(address) as t:
        check(exercise(t, AUTH))


@contextmanager
def private_netns() -> Iterator[str]:
    """A network namespace with only lo up and a multicast route on lo; removed afterwards."""
    name = f"wallbot-link-{uuid.uuid4().hex[:8]}"
    subprocess.run(["ip", "netns", "add", name], check=True)
    try:
        subprocess.run(["ip", "-n", name, "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "-n", name, "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
        yield name
    finally:
        subprocess.run(["ip", "netns", "del", name], check=True)


@pytest.mark.skipif(os.geteuid() != 0, reason="CAN test needs root to create a private network namespace "
                    "(udp_multicast must never leave it)")
def test_can_udp_multicast_in_private_netns():
    # Invariant: over python-can udp_multicast (classic CAN, segments per wallbot.dbc) between two
    # processes, a batch round-trips unchanged and bad frames are refused by reason; multicast stays
    # inside a namespace this test creates and removes.
    address = "can:udp_multicast:239.74.163.2"
    with private_netns() as ns:
        prefix = ("ip", "netns", "exec", ns)
        with peer(address, prefix) as host_address:
            out = subprocess.run([*prefix, sys.executable, "-m", "hil.link_peer", "exercise", host_address,
                                  "--key-hex", KEY_HEX], cwd=TOP, capture_output=True, text=True, timeout=120)
            assert out.returncode == 0, out.stderr
            check(json.loads(out.stdout))
        listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert ns not in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert ns in listed


def test_bad_address_is_a_clear_error():
    # Invariant: an address of no known form is refused with a message naming the forms.
    for bad in ("usb:foo", "tcp:nohost", "can:udp_multicast", "serial:"):
        with pytest.raises(ValueError, match="serial:PORT_OR_URL, tcp:HOST:PORT or can:INTERFACE:CHANNEL"):
            open_transport(bad)


@contextmanager
def echo_server() -> Iterator[int]:
    """A loopback TCP server (a thread of this process) that echoes every byte back; yields its port."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve() -> None:
        conn, _ = srv.accept()
        with conn:
            while data := conn.recv(65536):
                conn.sendall(data)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        yield srv.getsockname()[1]
    finally:
        srv.close()


@pytest.mark.parametrize("kind", ["tcp", "serial-socket-url"])
def test_one_reader_and_one_writer_thread_stress(kind):
    # Invariant: one thread may send while another receives with short timeouts (the Rig's pattern):
    # neither raises and every frame comes back intact and in order. The old TCP transport called
    # settimeout on the shared socket from both threads and raised BlockingIOError here (a race; it
    # failed 4 of 4 runs of this test: 2 s of small frames at full speed). Serial: the port's timeout
    # is no longer reconfigured per read under a concurrent write.
    with echo_server() as port, open_transport(f"tcp:127.0.0.1:{port}" if kind == "tcp"
                                               else f"serial:socket://127.0.0.1:{port}") as t:
        enc = Encoder(None, first_seq=1)
        sent: list[bytes] = []
        got: list[bytes] = []
        errors: list[str] = []
        stop = time.monotonic() + 2.0

        def writer() -> None:
            try:
                while time.monotonic() < stop:
                    if len(sent) - len(got) > 500:  # keep pace with the echo, so both threads run all along
                        time.sleep(0.0005)
                        continue
                    wire = enc.encode(Ping(len(sent)))
                    sent.append(wire[1:])  # recv_frame returns a frame without the leading delimiter
                    t.send_frame(wire)
            except Exception as e:  # noqa: BLE001 - the assertion below names it
                errors.append(f"writer: {e!r}")

        def reader() -> None:
            try:
                while time.monotonic() < stop + 2.0 and (len(got) < len(sent) or time.monotonic() < stop):
                    frame = t.recv_frame(timeout=0.0001)
                    if frame is not None:
                        got.append(frame)
            except Exception as e:  # noqa: BLE001
                errors.append(f"reader: {e!r}")

        threads = [threading.Thread(target=reader), threading.Thread(target=writer)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(10.0)
    assert errors == []
    assert len(sent) > 1000 and got == sent
