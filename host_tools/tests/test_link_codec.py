"""Property tests of host_tools.link.codec and the CAN segmentation (hypothesis)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from host_tools.link import can_map
from host_tools.link.codec import (
    FLAG_MAC, MAX_ENCODED, Ack, Auth, ConfigGet, ConfigSet, ConfigValue, Decoder, Encoder, ForceBatch, Frame, ImuSample,
    LinkError, MsgType, Param, PARAM_RANGES, Ping, Pong, Reason, ReplayWindow, SafeHold, SEQ_MAX_JUMP, State, Telemetry,
    is_ordered,
)

AUTH = Auth(b"property-test key, not a secret", 0xABCD)
u32 = st.integers(0, 2**32 - 1)
u64 = st.integers(0, 2**64 - 1)
f32 = st.floats(-1e6, 1e6, width=32)  # exactly representable bounds
forces = st.integers(1, 100).flatmap(
    lambda n: hnp.arrays(np.float32, (n, 5), elements=st.floats(-3000.0, 3000.0, width=32)))


def _param_value(p: Param) -> st.SearchStrategy:
    lo, hi = PARAM_RANGES[p]
    return st.floats(lo, hi, width=32)


params = st.sampled_from(list(Param))
messages = st.one_of(
    st.builds(ForceBatch, u32, u32, forces),
    st.builds(Ack, st.integers(0, 255), st.sampled_from(list(Reason)), u32, u32),
    st.builds(Telemetry, u32, u64, st.tuples(*[f32] * 5), st.tuples(*[st.integers(0, 254)] * 5),
              st.tuples(*[st.sampled_from([-1, 0, 1])] * 5), st.tuples(*[f32] * 5), u32,
              st.one_of(st.integers(0, 99), st.just(0xFFFF)), u32, st.sampled_from(list(State)), u32,
              st.integers(0, 255), st.tuples(*[f32] * 5), st.tuples(*[f32] * 5)),
    st.builds(ImuSample, st.integers(0, 254), u32, u64, st.just(1),
              st.tuples(*[st.floats(-3.0, 3.0, width=32)] * 3), st.floats(0, 16, width=32), st.integers(0, 255)),
    st.builds(Ping, u64),
    st.builds(Pong, u64, u64, u32, u32, u32),
    st.builds(ConfigGet, params),
    params.flatmap(lambda p: st.builds(ConfigSet, st.just(p), _param_value(p))),
    params.flatmap(lambda p: st.builds(ConfigValue, st.just(p), _param_value(p))),
    st.builds(SafeHold, st.integers(0, 1), st.integers(0, 255)),
)


@settings(max_examples=300, deadline=None)
@given(messages, u32, st.booleans())
def test_round_trip(msg, seq, tagged):
    # Invariant: any valid message survives encode -> decode -> parse unchanged,
    # with its sequence number, and fits the documented maximum frame size.
    wire = Encoder(AUTH if tagged else None, seq).encode(msg)
    assert len(wire) <= MAX_ENCODED and wire[0] == 0 and wire[-1] == 0 and b"\x00" not in wire[1:-1]
    dec = Decoder(AUTH, allow_unauthenticated=True)
    if seq:  # a window just below seq, so any u32 is within the bounded jump
        dec.replay.accept(0, seq - 1)
    (frame,) = dec.feed(wire)
    assert isinstance(frame, Frame) and frame.seq == seq and frame.authenticated
    assert bool(frame.flags & FLAG_MAC) == tagged
    assert frame.message() == msg


@settings(max_examples=300, deadline=None)
@given(messages, st.binary(min_size=1, max_size=3000).map(lambda b: b.replace(b"\x00", b"\x01")), st.booleans())
def test_frame_after_undelimited_garbage_decodes(msg, garbage, tagged):
    # Invariant: a frame sent right after garbage that has no 0x00 of its own (a torn frame, line
    # noise) still decodes: the encoder's leading delimiter ends the garbage, which is reported as
    # one rejection, and the frame is not glued to it and lost.
    wire = Encoder(AUTH if tagged else None, 7).encode(msg)
    items = Decoder(AUTH, allow_unauthenticated=True).feed(garbage + wire)
    assert len(items) == 2 and isinstance(items[0], LinkError)
    assert isinstance(items[1], Frame) and items[1].seq == 7 and items[1].message() == msg


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=3000), st.booleans())
def test_arbitrary_bytes_raise_only_the_protocol_error(data, unauth):
    # Invariant: garbage never raises anything but LinkError, and never yields an
    # accepted command without a valid MAC (a random 16-byte tag cannot verify).
    dec = Decoder(AUTH, allow_unauthenticated=unauth)
    for item in dec.feed(data):
        if isinstance(item, Frame):
            assert unauth or not item.msg_type in (1, 7, 8, 10) or item.authenticated
            try:
                item.message()
            except LinkError as e:
                assert isinstance(e.reason, Reason)


@settings(max_examples=200, deadline=None)
@given(messages, st.data())
def test_any_single_byte_change_is_rejected(msg, data):
    # Invariant: flipping any bits of any byte of a tagged frame is detected (CRC, COBS or MAC).
    wire = bytearray(Encoder(AUTH, 1).encode(msg))
    i = data.draw(st.integers(0, len(wire) - 2))
    wire[i] ^= data.draw(st.integers(1, 255))
    items = Decoder(AUTH).feed(bytes(wire) + b"\x00")
    assert items and all(isinstance(x, LinkError) for x in items)


def test_batch_validation_rejects_and_names_reason():
    # Invariant: an invalid batch is refused before it is sent, with its reason.
    f = np.full((100, 5), 1000.0, np.float32)
    for bad, reason in ((np.nan, Reason.NON_FINITE), (3000.5, Reason.OUT_OF_RANGE), (-np.inf, Reason.NON_FINITE)):
        g = f.copy()
        g[50, 2] = bad
        with pytest.raises(LinkError) as e:
            Encoder(AUTH).encode(ForceBatch(1, 0, g))
        assert e.value.reason == reason
    with pytest.raises(LinkError) as e:
        Encoder(AUTH).encode(ForceBatch(1, 0, f, period_ms=20))
    assert e.value.reason == Reason.BAD_PERIOD
    with pytest.raises(LinkError) as e:
        Encoder(AUTH).encode(ForceBatch(1, 0, np.zeros((101, 5), np.float32)))
    assert e.value.reason == Reason.OUT_OF_RANGE


def _batch_segments(transfer: int = 0) -> tuple[bytes, list[tuple[int, bytes]]]:
    """(the frame as a receiver gets it: COBS + 0x00, without the stream's leading 0x00; its segments)."""
    wire = Encoder(AUTH, 1).encode(ForceBatch(9, 0, np.ones((100, 5), np.float32)))
    assert wire[0] == 0
    return wire[1:], can_map.segment("HOST", ForceBatch.TYPE, wire, transfer)


def test_can_segments_reassemble_and_use_the_dbc_ids():
    # Invariant: a full batch cut into CAN frames comes back byte-identical, every
    # frame is 8 bytes under the DBC id of Host_FORCE_BATCH.
    wire, segs = _batch_segments()
    assert {fid for fid, _ in segs} == {can_map.message_for("HOST", ForceBatch.TYPE).frame_id}
    assert all(len(d) == 8 for _, d in segs) and len(segs) == -(-len(wire) // 6)
    r = can_map.Reassembler()
    out = [r.push(fid, d) for fid, d in segs]
    assert out[:-1] == [None] * (len(segs) - 1) and out[-1] == wire


@pytest.mark.parametrize("damage", ["lose", "repeat", "swap", "other_transfer"])
def test_can_segment_loss_or_disorder_is_bad_segment(damage):
    # Invariant: a lost, repeated or reordered segment is reported as BAD_SEGMENT once, never
    # reassembled into a frame; the next complete transfer gets through.
    wire, segs = _batch_segments(3)
    segs = list(segs)
    if damage == "lose":
        del segs[10]
    elif damage == "repeat":
        segs.insert(11, segs[10])
    elif damage == "swap":
        segs[10], segs[11] = segs[11], segs[10]
    else:
        segs[10] = _batch_segments(4)[1][10]
    r = can_map.Reassembler()
    errors = []
    for fid, d in segs:
        try:
            assert r.push(fid, d) is None
        except LinkError as e:
            errors.append(e.reason)
    assert errors == [Reason.BAD_SEGMENT]  # reported once, the rest of the transfer skipped
    _, fresh = _batch_segments(5)
    assert [r.push(fid, d) for fid, d in fresh][-1] == wire


def test_can_frame_bits_stuffing():
    # Invariant: the exact bit count lies between the unstuffed length and the
    # worst case, and long runs of equal bits do cost stuff bits.
    assert can_map.frame_bits(0x555, bytes([0x55] * 8)) >= 47 + 64
    zeros = can_map.frame_bits(0x000, bytes(8))
    assert zeros > 47 + 64 + 10 and zeros <= can_map.frame_bits_worst(8)
    assert can_map.frame_bits_worst(8) == 135  # 111 stuffable-region + stuff bits bound, textbook value


class _ReferenceWindow:
    """The link's sequence rules spelled out over the sets of accepted numbers: a frame more than
    SEQ_MAX_JUMP above the highest accepted (or above 0 while none was) is a jump; an ordered
    (state-changing) type must be above every ordered frame accepted; otherwise it passes if nothing
    was accepted yet, if it is above the highest accepted one, or if it is one of the 32 just below
    the highest and was not accepted before."""

    def __init__(self) -> None:
        self.accepted: set[int] = set()
        self.ordered: set[int] = set()

    def check(self, msg_type: int, seq: int) -> Reason:
        top = max(self.accepted, default=0)
        if seq - top > SEQ_MAX_JUMP:
            return Reason.SEQUENCE_JUMP
        if is_ordered(msg_type) and self.ordered and seq <= max(self.ordered):
            return Reason.STALE_SEQUENCE
        if not self.accepted or seq > top:
            return Reason.OK
        return Reason.OK if top - 32 <= seq < top and seq not in self.accepted else Reason.STALE_SEQUENCE

    def accept(self, msg_type: int, seq: int) -> None:
        self.accepted.add(seq)
        if is_ordered(msg_type):
            self.ordered.add(seq)


PING, HOLD = int(MsgType.PING), int(MsgType.SAFE_HOLD)   # one unordered, one ordered type


def test_replay_window_edges() -> None:
    # Invariant: after accepting 100, 100 itself and 67 (33 below) are stale, 68..99 (the 32 below)
    # pass once each; a jump of exactly 32 keeps the old top marked, a jump of 33 forgets it (it is then
    # too old anyway); an out-of-order accept marks its bit. A step of SEQ_MAX_JUMP is taken, one more
    # is a jump (from empty, counted from 0), so one frame cannot exhaust the sequence space.
    w = ReplayWindow()
    ok = Reason.OK
    assert w.check(PING, 0) == ok and w.check(PING, SEQ_MAX_JUMP) == ok
    assert w.check(PING, SEQ_MAX_JUMP + 1) == Reason.SEQUENCE_JUMP and w.check(HOLD, 2**32 - 1) == Reason.SEQUENCE_JUMP
    w.accept(PING, 100)
    assert [w.check(PING, s) for s in (100, 67, 68, 99, 101)] == [Reason.STALE_SEQUENCE] * 2 + [ok] * 3
    w.accept(PING, 68)
    assert w.check(PING, 68) == Reason.STALE_SEQUENCE and w.check(PING, 69) == ok
    w.accept(PING, 132)                             # +32: 100 is now 31 below the top, still marked
    assert [w.check(PING, s) == ok for s in (100, 101, 131, 132, 133, 99)] == [False, True, True, False, True, False]
    w.accept(PING, 165)                             # +33: every old mark is out of the window
    assert [w.check(PING, s) == ok for s in (132, 133, 164, 165)] == [False, True, True, False]
    assert w.check(PING, 165 + SEQ_MAX_JUMP) == ok and w.check(PING, 166 + SEQ_MAX_JUMP) == Reason.SEQUENCE_JUMP
    # Ordered: a hold at 150 (inside the window) is taken once; then no ordered frame at or below it,
    # while an unordered one below it still passes the window.
    w.accept(HOLD, 150)
    assert w.check(HOLD, 150) == Reason.STALE_SEQUENCE and w.check(HOLD, 149) == Reason.STALE_SEQUENCE
    assert w.check(HOLD, 151) == ok and w.check(PING, 149) == ok


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([PING, HOLD]),
                          st.one_of(st.integers(0, 80), st.integers(SEQ_MAX_JUMP - 2, SEQ_MAX_JUMP + 90))),
                min_size=1, max_size=60))
def test_replay_window_matches_the_rule(frames: list[tuple[int, int]]) -> None:
    # Invariant: for any order of arrivals, ReplayWindow (the Python twin of link_replay_t) decides
    # exactly as the set-based rule at every step (so every off-by-one at the 32-frame edge, the jump
    # bound or the ordered rule fails).
    w, ref = ReplayWindow(), _ReferenceWindow()
    for t, s in frames:
        got = w.check(t, s)
        assert got == ref.check(t, s), (t, s, sorted(ref.accepted), sorted(ref.ordered))
        if got == Reason.OK:
            w.accept(t, s)
            ref.accept(t, s)
