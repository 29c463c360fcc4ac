"""Property tests of host_tools.link.codec and the CAN segmentation (hypothesis)."""
from __future__ import annotations

from unittest import mock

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


@pytest.mark.parametrize("size", [0, 1, 2, 7, 9])
def test_can_frame_not_8_bytes_is_bad_length_and_changes_nothing(size):
    # Invariant: a frame of a peer id that is not 8 bytes is no segment: BAD_LENGTH, and the
    # transfer in progress completes as if it had not come (the C twin's rule, test_link_can).
    # Guards: a short frame read as a zero-padded segment 0 that abandoned the open transfer.
    wire, segs = _batch_segments(6)
    r = can_map.Reassembler()
    fid = segs[0][0]
    assert r.push(*segs[0]) is None
    with pytest.raises(LinkError) as e:
        r.push(fid, bytes(size))
    assert e.value.reason == Reason.BAD_LENGTH
    assert [r.push(f, d) for f, d in segs[1:]][-1] == wire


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
_PI = float(np.float32(3.14159265))  # the tilt limit, float32 as on the wire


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


# ---- exact edges and error paths: each refusal names its reason and says what was wrong, in one line ----

def _refusal(fn) -> LinkError:  # noqa: ANN001
    with pytest.raises(LinkError) as e:
        fn()
    return e.value


def test_unsigned_fields_round_trip_at_their_maximum() -> None:
    # Invariant: every counter is unsigned on the wire: the largest u32 / u64 values come back as
    # themselves (a signed format would turn them negative or refuse to pack them).
    big32, big64 = 2**32 - 1, 2**64 - 1
    msgs = [ForceBatch(big32, big32, np.ones((1, 5), np.float32)), Ping(big64), Pong(big64, big64, big32, big32, big32, big32),
            Ack(255, Reason.OK, big32, big32)]
    for msg in msgs:
        (frame,) = Decoder(AUTH).feed(Encoder(AUTH, 1).encode(msg))
        assert frame.message() == msg, msg


def test_force_batch_equality_compares_every_field() -> None:
    # Invariant: two batches are equal only if id, start tick, period, shape and every force match; a
    # batch never equals something that is not a batch.
    f = np.ones((2, 5), np.float32)
    b = ForceBatch(1, 10, f)
    assert b == ForceBatch(1, 10, f.copy())
    assert b != ForceBatch(2, 10, f) and b != ForceBatch(1, 11, f) and b != ForceBatch(1, 10, f, period_ms=20)
    assert b != ForceBatch(1, 10, f.reshape(10)) and b != ForceBatch(1, 10, f * 2)
    assert b != "a batch" and b != None  # noqa: E711


def test_force_limit_is_inclusive_and_travels_with_the_batch() -> None:
    # Invariant: |F| <= max_force_n passes, a float32 step above is OUT_OF_RANGE; the parsers default
    # to 3000 N and a batch parsed with another limit keeps it (it re-packs under that limit).
    above = float(np.nextafter(np.float32(3000.0), np.float32(4000.0)))
    at = Encoder(AUTH, 1).encode(ForceBatch(1, 0, np.full((1, 5), -3000.0, np.float32)))
    assert Decoder(AUTH).decode(at).message() == ForceBatch(1, 0, np.full((1, 5), -3000.0, np.float32))
    payload = ForceBatch(1, 0, np.full((1, 5), above, np.float32), max_force_n=4000.0).pack()
    assert _refusal(lambda: ForceBatch.unpack(payload)).reason == Reason.OUT_OF_RANGE
    frame = Frame(MsgType.FORCE_BATCH, 5, payload)
    e = _refusal(frame.message)
    assert (e.reason, e.msg_type, e.seq) == (Reason.OUT_OF_RANGE, MsgType.FORCE_BATCH, 5)
    assert str(e) == f"OUT_OF_RANGE: OUT_OF_RANGE: value 0 = {np.float32(above)} N beyond +-3000.0 N"
    parsed = frame.message(4000.0)
    assert isinstance(parsed, ForceBatch) and parsed.max_force_n == 4000.0 and parsed.pack() == payload
    assert ForceBatch.unpack(payload, 4000.0).pack() == payload


@pytest.mark.parametrize("payload,reason,text", [
    (b"\x00" * 11, Reason.BAD_LENGTH, "shorter than a batch header"),
    (bytes(8) + b"\x0a\x00\x00\x00", Reason.OUT_OF_RANGE, "n_points 0"),
    (bytes(8) + b"\x0a\x00\x65\x00" + bytes(101 * 20), Reason.OUT_OF_RANGE, "n_points 101"),
    (bytes(8) + b"\x0a\x00\x01\x00" + bytes(19), Reason.BAD_LENGTH, "payload 31 bytes, expected 32"),
])
def test_force_batch_parse_errors_say_what_is_wrong(payload: bytes, reason: Reason, text: str) -> None:
    # Invariant: a malformed batch payload is refused with its reason and one line naming the value.
    e = _refusal(lambda: ForceBatch.unpack(payload))
    assert (e.reason, str(e)) == (reason, f"{reason.name}: {text}")


def test_header_errors_carry_type_and_sequence_and_frame_errors_carry_none() -> None:
    # Invariant: a rejection read from a readable header names the frame's type and sequence; one
    # before the header could be read (CRC) carries type 0, sequence 0 and just the reason's name.
    bad_mac = Encoder(Auth(b"another key, 16 bytes or more", AUTH.session), 77).encode(SafeHold(1, 0))
    (e,) = Decoder(AUTH).feed(bad_mac)
    assert isinstance(e, LinkError) and (e.reason, e.msg_type, e.seq, str(e)) == (Reason.BAD_MAC, MsgType.SAFE_HOLD,
                                                                                77, "BAD_MAC")
    wire = bytearray(Encoder(AUTH, 3).encode(Ping(1)))
    wire[-2] ^= 0x01                                   # the CRC's last byte
    (e,) = Decoder(AUTH).feed(bytes(wire))
    assert isinstance(e, LinkError) and (e.reason, e.msg_type, e.seq, str(e)) == (Reason.BAD_CRC, 0, 0, "BAD_CRC")
    e = _refusal(lambda: Frame(MsgType.PING, 9, b"\x00" * 7).message())
    assert (e.reason, e.msg_type, e.seq) == (Reason.BAD_LENGTH, MsgType.PING, 9)
    assert str(e) == "BAD_LENGTH: BAD_LENGTH: payload 7 bytes, expected 8"


def test_ack_reason_must_be_known() -> None:
    # Invariant: an ACK with a reason code the protocol does not define is refused both ways.
    e = _refusal(lambda: Ack.unpack(bytes([1, 99]) + bytes(8)))
    assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, "OUT_OF_RANGE: reason 99")
    e = _refusal(lambda: Ack(1, 99, 0).pack())  # type: ignore[arg-type]
    assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, "OUT_OF_RANGE: reason 99")


def test_safe_hold_flag_is_zero_or_one() -> None:
    # Invariant: SAFE_HOLD's hold byte is 0 (leave) or 1 (enter); 2 is refused both ways, naming it.
    for hold in (0, 1):
        assert SafeHold.unpack(SafeHold(hold, 2).pack()) == SafeHold(hold, 2)
    for fn in (SafeHold(2).pack, lambda: SafeHold.unpack(b"\x02\x00")):
        e = _refusal(fn)
        assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, "OUT_OF_RANGE: hold 2")


def _telemetry(**kw: object) -> Telemetry:
    base: dict[str, object] = dict(tick=1, timestamp_us=2, current_a=(1.0,) * 5, duty=(0,) * 5, direction=(0,) * 5,
                                   target_force_n=(500.0,) * 5, batch_id=3, batch_index=0, underruns=0,
                                   state=State.RUNNING, fault_flags=0, link_flags=0)
    base.update(kw)
    return Telemetry(**base)  # type: ignore[arg-type]


def test_telemetry_field_ranges_at_their_edges() -> None:
    # Invariant: duty 0..254, direction -1/0/1, batch_index 0..99 or 0xFFFF (none), a known state and
    # finite floats; each rule refuses on its own (OUT_OF_RANGE, NaN: NON_FINITE), both ways.
    for ok in (_telemetry(duty=(254, 0, 0, 0, 0)), _telemetry(batch_index=99), _telemetry(batch_index=0xFFFF),
               _telemetry(direction=(-1, 1, 0, 0, 0))):
        assert Telemetry.unpack(ok.pack()) == ok
    nan = float("nan")
    cases = [(dict(duty=(255, 0, 0, 0, 0)), Reason.OUT_OF_RANGE), (dict(direction=(2, 0, 0, 0, 0)), Reason.OUT_OF_RANGE),
             (dict(batch_index=100), Reason.OUT_OF_RANGE), (dict(batch_index=0xFFFE), Reason.OUT_OF_RANGE),
             (dict(state=5), Reason.OUT_OF_RANGE), (dict(current_a=(nan, 0, 0, 0, 0)), Reason.NON_FINITE),
             (dict(target_force_n=(0, 0, 0, 0, nan)), Reason.NON_FINITE)]
    for kw, reason in cases:
        t = _telemetry(**kw)
        e = _refusal(t.pack)
        expect = "OUT_OF_RANGE: telemetry field out of range" if reason == Reason.OUT_OF_RANGE else "NON_FINITE"
        assert (e.reason, str(e)) == (reason, expect), kw
        with mock.patch.object(Telemetry, "_check", lambda self: None):   # the bad bytes, as a sender could
            raw = t.pack()
        assert _refusal(lambda: Telemetry.unpack(raw)).reason == reason, kw
    e = _refusal(_telemetry(duty=(0,) * 4).pack)
    assert (e.reason, str(e)) == (Reason.BAD_LENGTH, "BAD_LENGTH: per-motor fields need 5 values")


def _imu(kind: int = 0, v: tuple[float, float, float] = (1.0, 0.0, 0.0), magnitude: float = 1.0,
         node: int = 1) -> ImuSample:
    return ImuSample(node, 0, 0, kind, v, magnitude, 1)


def test_imu_sample_rules_at_their_edges() -> None:
    # Invariant: node 0..254 (0xFF is no node), kind wire direction or tilt, magnitude 0..16 g inclusive,
    # a wire direction of unit length (every component counts), tilt angles within pi; NaN is NON_FINITE.
    above16 = float(np.nextafter(np.float32(16.0), np.float32(17.0)))
    for ok in (_imu(node=254), _imu(magnitude=16.0), _imu(magnitude=0.0), _imu(v=(0.6, 0.8, 0.0)),
               _imu(v=(0.0, 0.6, 0.8)), _imu(v=(0.8, 0.0, -0.6)), _imu(v=(0.0, 0.0, -1.0)),
               _imu(kind=1, v=(_PI, -_PI, 0.0))):
        assert ImuSample.unpack(ok.pack()) == ok
    cases = [(dict(node=255), "node id or kind"), (dict(kind=2), "node id or kind"),
             (dict(magnitude=above16), "magnitude"), (dict(magnitude=-0.0001), "magnitude"),
             (dict(v=(0.5, 0.0, 0.0)), "|v| = 0.5, not a unit vector"),
             (dict(v=(0.0, 0.5, 0.0)), "|v| = 0.5, not a unit vector"),
             (dict(v=(0.0, 0.0, 0.5)), "|v| = 0.5, not a unit vector"),
             (dict(kind=1, v=(0.0, float(np.nextafter(np.float32(_PI), np.float32(4))), 0.0)), "angle beyond pi")]
    for kw, text in cases:
        e = _refusal(_imu(**kw).pack)   # type: ignore[arg-type]
        assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, f"OUT_OF_RANGE: {text}"), kw
    for kw in (dict(v=(float("nan"), 0.0, 0.0)), dict(v=(0.0, 0.0, float("nan"))), dict(magnitude=float("nan"))):
        e = _refusal(_imu(**kw).pack)   # type: ignore[arg-type]
        assert (e.reason, str(e)) == (Reason.NON_FINITE, "NON_FINITE"), kw


def test_unit_vector_check_is_float32_as_the_c_side() -> None:
    # Invariant: |v| is computed in float32 (lib/link does): these float32 components have a float32
    # norm within 0.01 of 1, so both sides accept them, although their exact norm is just beyond it.
    for v in ((0.45244476199150085, 0.890801191329956, -0.14787501096725464),
              (0.779343843460083, 0.39822933077812195, 0.4627488851547241)):
        exact = float(np.sqrt(sum(np.float64(c) ** 2 for c in v)))
        assert abs(exact - 1.0) > float(np.float32(0.01))    # the premise
        assert ImuSample.unpack(_imu(v=v).pack()).v == v


def test_parameter_ids_are_unsigned_and_named_in_the_refusal() -> None:
    # Invariant: an unknown parameter id is UNKNOWN_PARAM naming the id as sent (u16, 65535 not -1),
    # in CONFIG_GET and CONFIG_SET alike; a value outside its range names parameter, value and range.
    e = _refusal(lambda: ConfigGet.unpack(b"\xff\xff"))
    assert (e.reason, str(e)) == (Reason.UNKNOWN_PARAM, "UNKNOWN_PARAM: parameter 65535")
    e = _refusal(lambda: ConfigSet.unpack(b"\xff\xff" + bytes(4)))
    assert (e.reason, str(e)) == (Reason.UNKNOWN_PARAM, "UNKNOWN_PARAM: parameter 65535")
    lo, hi = PARAM_RANGES[Param.KP]
    e = _refusal(ConfigSet(Param.KP, hi + 1.0).pack)
    assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, f"OUT_OF_RANGE: KP = {hi + 1.0} not in [{lo}, {hi}]")
    assert ConfigSet.unpack(ConfigSet(Param.KP, hi).pack()) == ConfigSet(Param.KP, hi)


def test_key_length_limits_are_inclusive() -> None:
    # Invariant: a link key of 16..64 bytes is taken, 15 or 65 bytes is refused with one line naming both.
    for n in (16, 64):
        assert len(Auth(bytes(n)).key) == n
    for n in (15, 65):
        e = _refusal(lambda: Auth(bytes(n)))
        assert (e.reason, str(e)) == (Reason.OUT_OF_RANGE, f"OUT_OF_RANGE: link key is {n} bytes; it must be 16..64")


def test_decode_takes_exactly_one_frame() -> None:
    # Invariant: decode() accepts one frame with or without its delimiters and refuses none or two.
    wire = Encoder(AUTH, 1).encode(Ping(5))
    for form in (wire, wire[1:], wire[:-1], wire[1:-1]):
        assert Decoder(AUTH).decode(form).message() == Ping(5)
    for bad in (b"", b"\x00", b"\x00\x00", wire + wire, wire[1:-1] + b"\x00" + wire[1:-1]):
        e = _refusal(lambda: Decoder(AUTH).decode(bad))
        assert (e.reason, str(e)) == (Reason.BAD_COBS, "BAD_COBS: not exactly one frame"), bad


def test_force_batch_takes_any_numbers_as_float32_rows_of_five() -> None:
    # Invariant: forces given as a list of Python floats (float64) go on the wire as float32, 20 bytes a
    # point; forces that are not n_points x 5 are refused before packing, naming the rule.
    b = ForceBatch(1, 0, [[1.5, -2.0, 0.0, 3000.0, 0.1]])
    assert len(b.pack()) == 12 + 20 and ForceBatch.unpack(b.pack()) == b
    for shape in ((5,), (2, 4), (0, 5)):
        e = _refusal(ForceBatch(1, 0, np.zeros(shape, np.float32)).pack)
        assert e.reason == Reason.OUT_OF_RANGE
    assert str(_refusal(ForceBatch(1, 0, np.zeros(5, np.float32)).pack)) == "OUT_OF_RANGE: forces must be n_points x 5"
    assert str(_refusal(ForceBatch(1, 0, np.zeros((2, 4), np.float32)).pack)) == \
        "OUT_OF_RANGE: (2, 4) points, need 1..100 x 5"
