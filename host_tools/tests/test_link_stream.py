"""How a byte-stream transport (serial, TCP, the in-process socketpair) cuts its reads into frames.

Invariant: whatever the reads' boundaries, recv_frame returns every frame in order, each
ending at its 0x00, never an empty one (idle delimiters are skipped), and a run of bytes
without a delimiter longer than the stream cap comes out once, whole, as one frame (the
decoder then reports it TOO_LONG) with the link going on after it. Guards the transport's
one-split-per-read framing against losing, merging or reordering frames.
"""
from __future__ import annotations

import pytest

from host_tools.link.transport import _STREAM_CAP, _StreamTransport


class Scripted(_StreamTransport):
    """A stream whose reads return the scripted chunks, one a read, then nothing."""

    def __init__(self, chunks: list[bytes]) -> None:
        super().__init__()
        self.chunks = list(chunks)

    def _read(self, timeout: float) -> bytes:
        return self.chunks.pop(0) if self.chunks else b""

    def _send(self, frame: bytes) -> None:
        raise AssertionError("not used")

    def close(self) -> None:
        pass


def frames(t: Scripted) -> list[bytes]:
    out = []
    while (f := t.recv_frame(0.0)) is not None:
        out.append(f)
    return out


@pytest.mark.parametrize("cuts", [
    [b"\x00\x02a\x00\x00\x03bc\x00\x00\x02d\x00"],                     # three frames in one read
    [b"\x00\x02", b"a\x00\x00\x03", b"bc", b"\x00", b"\x00\x02d\x00"],   # cut anywhere
    [b"\x00", b"\x00", b"\x02a\x00", b"\x00\x00\x00\x03bc\x00\x00\x02d\x00"],   # extra idle delimiters
])
def test_frames_come_out_whole_and_in_order_whatever_the_reads(cuts: list[bytes]) -> None:
    t = Scripted(cuts)
    got = []
    for _ in range(len(cuts) + 1):         # a read at a time, as a reader polling with timeout 0
        got += frames(t)
    assert got == [b"\x02a\x00", b"\x03bc\x00", b"\x02d\x00"]


def test_a_frame_waits_for_its_delimiter() -> None:
    t = Scripted([b"\x00\x03b", b"c"])
    assert t.recv_frame(0.0) is None and t.recv_frame(0.0) is None   # incomplete: nothing yet
    t.chunks.append(b"\x00")
    assert t.recv_frame(0.0) == b"\x03bc\x00"


def test_garbage_beyond_the_cap_is_one_frame_and_the_link_goes_on() -> None:
    junk = b"\x01" * (_STREAM_CAP + 10)
    t = Scripted([b"\x02a\x00" + junk[:100], junk[100:], b"\x00\x02z\x00"])
    # The frame; then the junk, past the cap, all of it once; then the next frame as usual.
    assert frames(t) == [b"\x02a\x00", junk + b"\x00", b"\x02z\x00"]
