"""End-to-end link tests over each transport, between two processes.

A controller stand-in (`python -m hil.link.peer serve`) runs in its own process;
this side drives it through hil.link.open_transport. Each transport must carry
a full 100 x 5 batch both ways unchanged, and the peer must reject a wrong MAC
and a replayed sequence number with their reason codes.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from hil.link import Auth, open_transport
from hil.link.peer import exercise

TOP = Path(__file__).resolve().parents[2]
KEY_HEX = "c0ffee" * 10  # test key only
AUTH = Auth(bytes.fromhex(KEY_HEX))


@contextmanager
def peer(address: str, prefix: tuple[str, ...] = ()) -> Iterator[str]:
    """Starts the stand-in serving address; yields the address the host should open."""
    proc = subprocess.Popen([*prefix, sys.executable, "-m", "hil.link.peer", "serve", address,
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
            out = subprocess.run([*prefix, sys.executable, "-m", "hil.link.peer", "exercise", host_address,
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
