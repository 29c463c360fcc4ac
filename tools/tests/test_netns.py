"""`make test` runs pytest in a private network namespace with only loopback up
(Makefile: test-py, WALLBOT_NETNS=loopback-only). Inside it, this proves the
claim: no interface but `lo`, no route at all (so no default route), any
non-loopback destination unreachable (ENETUNREACH), loopback working. Outside
that namespace (a plain `pytest` run, or where `unshare -n` is not allowed)
it is skipped with the reason.

Only UDP connect() is used towards non-loopback addresses: it asks the kernel
for a route and sends nothing.
"""
from __future__ import annotations

import errno
import os
import socket
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("WALLBOT_NETNS") != "loopback-only",
                                reason="not inside make test's loopback-only network namespace "
                                       "(WALLBOT_NETNS unset: run as today, with the host's network)")


def _interfaces() -> set[str]:
    lines = Path("/proc/net/dev").read_text().splitlines()[2:]  # per network namespace, unlike /sys/class/net
    return {ln.split(":")[0].strip() for ln in lines}


def test_only_loopback_exists() -> None:
    assert _interfaces() == {"lo"}


def test_no_route_out() -> None:
    # /proc/net/route lists this namespace's IPv4 routes (local 127/8 routes live in the local table).
    routes = Path("/proc/net/route").read_text().splitlines()[1:]
    assert routes == [], routes
    v6 = [ln for ln in Path("/proc/net/ipv6_route").read_text().splitlines()
          if not ln.rstrip().endswith("lo")] if Path("/proc/net/ipv6_route").exists() else []
    assert v6 == [], v6


@pytest.mark.parametrize("family, addr", [(socket.AF_INET, "192.0.2.1"), (socket.AF_INET, "10.0.0.1"),
                                          (socket.AF_INET6, "2001:db8::1")])
def test_non_loopback_destination_is_unreachable(family: int, addr: str) -> None:
    with socket.socket(family, socket.SOCK_DGRAM) as s:
        with pytest.raises(OSError) as e:
            s.connect((addr, 9))
    assert e.value.errno in (errno.ENETUNREACH, errno.EADDRNOTAVAIL), e.value


def test_loopback_is_up() -> None:
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen(1)
        with socket.create_connection(srv.getsockname(), timeout=5.0) as c:
            peer, _ = srv.accept()
            with peer:
                c.sendall(b"x")
                assert peer.recv(1) == b"x"
