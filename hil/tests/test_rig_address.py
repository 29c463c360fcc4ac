"""Rig addresses and bench-only features: clear errors, nothing started (no hardware needed)."""
from __future__ import annotations

import socket

import pytest

from host_tools.session import KEY_ENV, RigError
from hil.rig import open_rig


@pytest.mark.parametrize("address", ["bogus", "sim:fast", "serial:", "tcp", "usb:0"])
def test_bad_address_is_refused_by_name(address):
    # Invariant: an address that names no rig is refused with the list of valid forms.
    with pytest.raises(RigError, match="sim|serial:PORT_OR_URL"):
        open_rig(address)


def test_bench_without_key_is_refused(monkeypatch):
    # Invariant: a bench link never runs without its provisioned key (commands are authenticated).
    monkeypatch.delenv(KEY_ENV, raising=False)
    with pytest.raises(RigError, match=KEY_ENV):
        open_rig("tcp:127.0.0.1:9")


def test_bench_key_must_be_hex(monkeypatch):
    # Invariant: a malformed key is refused before anything is sent.
    monkeypatch.setenv(KEY_ENV, "not-hex")
    with pytest.raises(RigError, match="not hex"):
        open_rig("tcp:127.0.0.1:9")


def test_unreachable_bench_is_a_rig_error(monkeypatch):
    # Invariant: a bench that does not answer gives a RigError naming the link, not a bare OSError.
    monkeypatch.setenv(KEY_ENV, "00" * 32)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]          # bound, not listening: connection refused
        with pytest.raises(RigError, match=f"tcp:127.0.0.1:{port}"):
            open_rig(f"tcp:127.0.0.1:{port}")
